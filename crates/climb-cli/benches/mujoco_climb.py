#!/usr/bin/env python3
"""The pegboard climb of scenes/pegboard_rhsa.toml in MuJoCo, open-loop, for
`cargo bench -p climb-cli --bench pegboard`.

The bench logs climb's replay at the scene's dt (5 ms) and writes it as JSON: the robot (URDF
path, start root pose and joint angles, per joint the servo gains, stall torque, no-load speed,
armature, damping), per control step every joint's position target with climb's gravity
compensation folded in and its velocity target (climb's speed feed-forward), the grip events
(time, limb, engage with the anchor where climb's limb frame was / release), and climb's CoG
trace. This builds the same model as mujoco_hang.py (`robot_spec`: free pelvis, the URDF's
hinges and limits, position actuators kp / kv; implicitfast, Newton; contacts off, or with
--contacts on climb's: its links' collision boxes against the board, friction 0.5) with one
`connect` equality per limb (to a site on a mocap body), inactive until its first engagement; at
each event (applied before the first step at or after its time) the mocap body moves to the
event's anchor and `eq_active` switches the grip on or off. The command is held over each 5 ms
sample (zero-order hold, as climb's servo holds a step's command); the velocity target is
folded into the position target, kp (p + kd v / kp − q) − kd q̇ = kp (p − q) + kd (v − q̇);
once per sample the
actuator's force range is climb's torque–speed clamp at MuJoCo's own joint speed (symmetric,
bounded by the DC-motor line when the PD law drives the motion, the stall torque when it
brakes). Only mj_step is timed (thread CPU time around each call: one call per 5 ms sample or
per step when dt is larger, ~0.4 µs of timer each).

Prints per dt one row, "dt_ms cpu_us_per_step cpu_ms_per_s cog_dev_ref_mm cog_dev_climb_mm
final_dz_climb_mm max_engage_gap_mm max_grip_gap_mm on_wall contacts": the largest CoG deviation
from MuJoCo's own dt = 0.25 ms run and from climb's 5 ms trace (CoG every --sample s), the final
CoG height minus climb's, the largest distance between a limb frame and the anchor it engages
(how far the grip snaps the limb), the largest stretch of an engaged grip over the run, and 1
when the robot stays on the wall, else 0: climb's fall rule (at least two grips on, the CoG
never more than 0.30 m below the lowest engaged anchor) and no grip stretched beyond climb's
capture radius (a limb frame that far from its ring could not hold it), checked every --sample
s, and 1 with contacts on (--contacts on: climb's link-board contacts, see `robot_spec`).
Other lines are comments.
"""

import argparse
import json
import math
import os
import sys
import time

import mujoco
import numpy as np

# The hang script's model builder, imported without leaving a __pycache__ in the tree.
sys.dont_write_bytecode = True
sys.path.insert(
    0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "../../climb-sim/benches")
)
from mujoco_hang import add_grip, robot_spec, start_data  # noqa: E402

# climb-sim's fall rule (replay.rs FALL_DROP_M, MIN_GRIPS).
FALL_DROP_M = 0.30
MIN_GRIPS = 2


def build(climb, dt, contacts):
    spec = robot_spec(climb, dt, climb["contacts"] if contacts else None)
    grips = {}
    for limb in climb["limbs"]:
        link = next((e["link"] for e in climb["events"] if e["limb"] == limb), None)
        if link is None:
            continue
        eq = add_grip(spec, limb, link, [0.0, 0.0, 0.0])
        eq.active = False
        grips[limb] = eq.name
    model = spec.compile()
    data = start_data(climb, model)
    mujoco.mj_forward(model, data)
    return model, data, grips


class Servos:
    """Per-joint arrays in actuator order."""

    def __init__(self, climb, model):
        joints = climb["joints"]
        self.act = np.array([model.actuator(j["name"]).id for j in joints])
        self.qadr = np.array([model.jnt_qposadr[model.joint(j["name"]).id] for j in joints])
        self.vadr = np.array([model.jnt_dofadr[model.joint(j["name"]).id] for j in joints])
        self.kp = np.array([j["kp_nm_per_rad"] for j in joints])
        self.kd = np.array([j["kd_nm_s_per_rad"] for j in joints])
        self.stall = np.array([j["force_limit_nm"] for j in joints])
        self.w0 = np.array([j["no_load_speed_rad_s"] for j in joints])
        p = np.array(climb["position_rad"])
        v = np.array(climb["velocity_rad_s"])
        self.ctrl = p + self.kd / self.kp * v

    def apply(self, model, data, k):
        """Sample k's targets, and the torque-speed clamp at the current state."""
        ctrl = self.ctrl[k]
        data.ctrl[self.act] = ctrl
        q = data.qpos[self.qadr]
        qd = data.qvel[self.vadr]
        law = self.kp * (ctrl - q) - self.kd * qd
        line = self.stall * np.maximum(0.0, 1.0 - np.abs(qd) / self.w0)
        bound = np.where(law * qd >= 0.0, line, self.stall)
        model.actuator_forcerange[self.act, 0] = -bound
        model.actuator_forcerange[self.act, 1] = bound


def run(climb, dt, sample, contacts):
    model, data, grips = build(climb, dt, contacts)
    servos = Servos(climb, model)
    period = climb["control_dt_s"]
    n_samples = len(servos.ctrl)
    duration = n_samples * period
    n_steps = int(round(duration / dt))
    per_cog = round(sample / dt)
    if per_cog < 1 or abs(per_cog * dt - sample) > 1e-9:
        raise SystemExit(f"dt {dt} s must divide the sampling interval {sample} s")
    # Group the steps by the control sample in effect at each step's start.
    step_sample = np.floor(np.arange(n_steps) * dt / period + 1e-9).astype(int)
    step_sample = np.minimum(step_sample, n_samples - 1)
    events = sorted(climb["events"], key=lambda e: e["t_s"])
    eq_id = {limb: model.equality(name).id for limb, name in grips.items()}
    ring_mocap = {limb: model.body_mocapid[model.body(limb + "_ring").id] for limb in grips}
    frame_site = {limb: model.site(limb + "_frame").id for limb in grips}
    active = {}
    next_event = 0
    cog = [data.subtree_com[0].copy()]
    engage_gap = 0.0
    grip_gap = 0.0
    on_wall = True
    cpu = 0.0
    k = 0
    while k < n_steps:
        s = step_sample[k]
        t = k * dt
        while next_event < len(events) and events[next_event]["t_s"] <= t + 0.5 * dt:
            e = events[next_event]
            limb = e["limb"]
            if e["kind"] == "engage":
                anchor = np.array(e["world_m"])
                data.mocap_pos[ring_mocap[limb]] = anchor
                mujoco.mj_kinematics(model, data)
                engage_gap = max(
                    engage_gap, np.linalg.norm(data.site_xpos[frame_site[limb]] - anchor)
                )
                data.eq_active[eq_id[limb]] = 1
                active[limb] = anchor
            else:
                data.eq_active[eq_id[limb]] = 0
                active.pop(limb, None)
            next_event += 1
        servos.apply(model, data, s)
        # The run of steps with the same sample, cut at the next CoG sample.
        end = k + 1
        while end < n_steps and step_sample[end] == s and end % per_cog != 0:
            end += 1
        t0 = time.thread_time()
        mujoco.mj_step(model, data, nstep=end - k)
        cpu += time.thread_time() - t0
        k = end
        if k % per_cog == 0 or k == n_steps:
            # The state after the last step (mj_step leaves the positions' kinematics a step
            # behind).
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            if k % per_cog == 0:
                cog.append(data.subtree_com[0].copy())
            for limb in active:
                grip_gap = max(
                    grip_gap,
                    np.linalg.norm(data.site_xpos[frame_site[limb]] - active[limb]),
                )
            lowest = min((a[2] for a in active.values()), default=math.inf)
            if (
                len(active) < MIN_GRIPS
                or data.subtree_com[0][2] < lowest - FALL_DROP_M
                or grip_gap > climb["capture_radius_m"]
            ):
                on_wall = False
    final = data.subtree_com[0].copy()
    return np.array(cog), final, cpu, n_steps, duration, engage_gap, grip_gap, on_wall


def climb_cog_at(climb, times):
    """climb's CoG at `times` (its trace's nearest samples)."""
    trace = np.array(climb["climb_cog"])
    idx = np.clip(np.searchsorted(trace[:, 0], times - 1e-6), 0, len(trace) - 1)
    return trace[idx, 1:], trace[idx, 0]


def table(climb, a, contacts):
    """The reference run and one row per dt, with contacts on or off."""
    ref, ref_final, ref_cpu, _, duration, ref_gap, ref_stretch, ref_wall = run(
        climb, a.reference_dt, a.sample, contacts
    )
    model, _, grips = build(climb, a.reference_dt, contacts)
    times = np.arange(len(ref)) * a.sample
    climb_at, climb_t = climb_cog_at(climb, times)
    matched = np.abs(climb_t - times) < 1e-3
    climb_final = np.array(climb["climb_cog"][-1][1:])
    # Where MuJoCo's reference leaves climb's CoG: in or out of the spans where a link of
    # climb's robot touched the board.
    off = np.where(matched, np.linalg.norm(ref - climb_at, axis=1), 0.0)
    touching = np.zeros(len(times), dtype=bool)
    for a0, a1 in climb["contact_spans_s"]:
        touching |= (times >= a0) & (times <= a1)
    worst = int(np.argmax(off))
    print(
        f"# mujoco reference vs climb's CoG: largest {1000 * off[worst]:.2f} mm at t = "
        f"{times[worst]:.2f} s; {1000 * off[touching].max(initial=0):.2f} mm at most while a "
        f"link of climb's touched the wall ({len(climb['contact_spans_s'])} spans, "
        f"{sum(b - a for a, b in climb['contact_spans_s']):.2f} s), "
        f"{1000 * off[~touching].max(initial=0):.2f} mm at most otherwise"
    )
    print(
        f"# mujoco {mujoco.__version__}, contacts {'on' if contacts else 'off'} "
        f"({model.ngeom} geoms): {model.nv} dofs, {model.nu} actuators, "
        f"{len(grips)} connect equalities (one per limb), mass {sum(model.body_mass):.4f} kg; "
        f"{len(climb['events'])} grip events, {duration:.2f} s simulated (climb fell: "
        f"{climb['climb_fell']}); reference dt = {a.reference_dt * 1000} ms: "
        f"{1000 * ref_cpu / duration:.1f} ms CPU per simulated s, CoG "
        f"{1000 * np.linalg.norm(ref[matched] - climb_at[matched], axis=1).max():.2f} mm from "
        f"climb's at most, final CoG {1000 * (ref_final[2] - climb_final[2]):+.2f} mm in z from "
        f"climb's, engage gap {1000 * ref_gap:.2f} mm, grip stretch {1000 * ref_stretch:.2f} mm, "
        f"on the wall: {ref_wall}"
    )
    print(
        "# dt_ms cpu_us_per_step cpu_ms_per_s cog_dev_ref_mm cog_dev_climb_mm "
        "final_dz_climb_mm max_engage_gap_mm max_grip_gap_mm on_wall contacts"
    )
    for dt in a.dt:
        cpus = []
        for _ in range(a.repeats):
            cog, final, cpu, steps, _, gap, stretch, wall = run(climb, dt, a.sample, contacts)
            cpus.append(cpu)
        cpu = sorted(cpus)[len(cpus) // 2]
        n = min(len(cog), len(ref))
        dev = np.linalg.norm(cog[:n] - ref[:n], axis=1).max()
        m = matched[:n]
        dev_climb = np.linalg.norm(cog[:n][m] - climb_at[:n][m], axis=1).max()
        print(
            f"{dt * 1000:g} {1e6 * cpu / steps:.2f} {1000 * cpu / duration:.3f} "
            f"{dev * 1000:.4f} {dev_climb * 1000:.3f} {1000 * (final[2] - climb_final[2]):.3f} "
            f"{gap * 1000:.3f} {stretch * 1000:.3f} {int(wall)} {int(contacts)}"
        )


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("climb")
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--reference-dt", type=float, default=0.00025)
    ap.add_argument("--sample", type=float, default=0.04)
    ap.add_argument("--dt", type=float, nargs="+", required=True)
    ap.add_argument("--contacts", choices=["off", "on"], nargs="+", default=["off"])
    # Only the CPU time of one replay per (contacts, dt): "time DT_MS CONTACTS CPU_MS_PER_S"
    # lines, for the bench's head-to-head timing beside climb's (no reference run).
    ap.add_argument("--time-only", action="store_true")
    a = ap.parse_args()
    # MuJoCo's warnings (a blow-up at a coarse dt) as comment lines, not mixed into a row.
    mujoco.set_mju_user_warning(lambda msg: print(f"# mujoco warning: {msg.strip()}", flush=True))
    climb = json.load(open(a.climb))
    if climb["contacts"]["self_collision"]:
        print("# climb's scene has self-contact on; the MuJoCo model has none")
    for mode in a.contacts:
        if a.time_only:
            for dt in a.dt:
                _, _, cpu, _, duration, _, _, _ = run(climb, dt, a.sample, mode == "on")
                print(f"time {dt * 1000:g} {int(mode == 'on')} {1000 * cpu / duration:.3f}")
        else:
            table(climb, a, mode == "on")
    return 0


if __name__ == "__main__":
    sys.exit(main())
