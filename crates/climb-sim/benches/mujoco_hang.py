#!/usr/bin/env python3
"""The four-grip hang of scenes/hang.toml in MuJoCo, for `cargo bench -p climb-sim --bench hang`.

The bench writes the hang as JSON (URDF path, initial root pose and joint angles, per joint the
servo gains, torque limit, armature, damping and the target with climb's gravity feed-forward
folded in, the grips' engagement links and ring centres). This builds the same model from the
same URDF (free pelvis, the URDF's hinges and limits, position actuators kp / kv with climb's
torque limit, the grips as `connect` equalities between a site at the engagement frame and one
at the ring centre, solimp 0.9999; gravity 9.80665; implicitfast, Newton; contacts off — the
hang touches nothing), and prints per dt: CPU µs per step, CPU ms per simulated second and the
largest CoG deviation from its own dt = 0.25 ms run (CoG sampled every --sample s), one row a line:
"dt_ms cpu_us_per_step cpu_ms_per_s max_cog_dev_mm". Other lines are comments.
"""

import argparse
import json
import re
import sys
import time

import mujoco
import numpy as np


def robot_spec(robot, dt, contacts=None):
    """The robot of a climb export (`climb_sim::mujoco::model_json`) as an MjSpec, before the
    grips: free pelvis, the URDF's hinges and limits, per joint climb's armature and passive
    damping and a position actuator kp / kv with climb's stall torque as its force limit;
    gravity, implicitfast, Newton. Contacts off, or with `contacts` (`climb_sim::mujoco::
    contacts_json`) climb's: the collision boxes of its contact links (massless) against the
    board, friction 0.5, no self-contact. Shared with crates/climb-cli/benches/mujoco_climb.py."""
    text = open(robot["urdf"]).read()
    # Visuals are not needed (meshes are package://); collisions only where climb has them.
    text = re.sub(r"<visual>.*?</visual>", "", text, flags=re.S)
    keep = set(contacts["contact_links"]) if contacts else set()

    def link(m):
        if m.group(1) in keep:
            return m.group(0)
        return re.sub(r"<collision>.*?</collision>", "", m.group(0), flags=re.S)

    text = re.sub(r'<link\s+name="([^"]+)"[^>]*?(?:/>|>.*?</link>)', link, text, flags=re.S)
    # Keep the engagement frames (fixed links) as bodies for the grip sites.
    text = re.sub(
        r"(<robot[^>]*>)",
        r'\1<mujoco><compiler fusestatic="false" discardvisual="true" balanceinertia="true"/></mujoco>',
        text,
        count=1,
    )
    spec = mujoco.MjSpec.from_string(text)
    spec.option.timestep = dt
    spec.option.gravity = robot["gravity_m_s2"]
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
    if contacts:
        mu = contacts["friction"]
        for g in spec.geoms:
            # Robot geoms touch only the board (contype 1 against its conaffinity 1).
            g.contype, g.conaffinity = 1, 0
            g.friction = [mu, 0.005, 0.0001]
            g.density = 0.0
        spec.worldbody.add_geom(
            name="board",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[x / 2 for x in contacts["board_size_m"]],
            pos=contacts["board_centre_m"],
            contype=0,
            conaffinity=1,
            friction=[mu, 0.005, 0.0001],
        )
    else:
        spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    root = spec.worldbody.first_body()
    root.add_freejoint(name="root")
    for j in robot["joints"]:
        js = spec.joint(j["name"])
        js.armature = j["armature_kg_m2"]
        js.damping = [j["damping_nm_s_per_rad"], 0.0, 0.0]
        act = spec.add_actuator(name=j["name"], target=j["name"])
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_position(kp=j["kp_nm_per_rad"], kv=j["kd_nm_s_per_rad"])
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-j["force_limit_nm"], j["force_limit_nm"]]
    return spec


def add_grip(spec, limb, link, world_m):
    """A grip: a `connect` equality (named LIMB_grip, solimp 0.9999) between a site at the limb's
    engagement frame (the origin of `link`) and one at the origin of a mocap body LIMB_ring at
    `world_m` (fixed in the dynamics like the world; `data.mocap_pos` moves the anchor at run
    time, which a site on the world body does not follow). Returns the equality."""
    spec.body(link).add_site(name=limb + "_frame", pos=[0, 0, 0])
    ring = spec.worldbody.add_body(name=limb + "_ring", pos=world_m, mocap=True)
    ring.add_site(name=limb + "_ring", pos=[0, 0, 0])
    return spec.add_equality(
        name=limb + "_grip",
        type=mujoco.mjtEq.mjEQ_CONNECT,
        objtype=mujoco.mjtObj.mjOBJ_SITE,
        name1=limb + "_frame",
        name2=limb + "_ring",
        solimp=[0.9999, 0.9999, 0.001, 0.5, 2],
    )


def start_data(robot, model):
    """MjData at the export's root pose and joint angles, at rest."""
    data = mujoco.MjData(model)
    data.joint("root").qpos[:] = robot["root_pos_m"] + robot["root_quat_wxyz"]
    for j in robot["joints"]:
        data.joint(j["name"]).qpos[0] = j["q0_rad"]
    return data


def build(hang, dt):
    spec = robot_spec(hang, dt)
    for g in hang["grips"]:
        add_grip(spec, g["limb"], g["link"], g["world_m"])
    model = spec.compile()
    data = start_data(hang, model)
    for j in hang["joints"]:
        data.actuator(j["name"]).ctrl[0] = j["target_rad"]
    mujoco.mj_forward(model, data)
    return model, data


def run(hang, dt, seconds, sample):
    model, data = build(hang, dt)
    per_sample = round(sample / dt)
    if per_sample < 1 or abs(per_sample * dt - sample) > 1e-9:
        raise SystemExit(f"dt {dt} s must divide the sampling interval {sample} s")
    samples = round(seconds / sample)
    cog = [data.subtree_com[0].copy()]
    t0 = time.thread_time()
    for _ in range(samples):
        mujoco.mj_step(model, data, nstep=per_sample)
        cog.append(data.subtree_com[0].copy())
    cpu = time.thread_time() - t0
    return np.array(cog), cpu


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("hang")
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--reference-dt", type=float, default=0.00025)
    ap.add_argument("--sample", type=float, default=0.04)
    ap.add_argument("--dt", type=float, nargs="+", required=True)
    a = ap.parse_args()
    hang = json.load(open(a.hang))
    ref, ref_cpu = run(hang, a.reference_dt, a.seconds, a.sample)
    model, data = build(hang, a.reference_dt)
    print(
        f"# mujoco {mujoco.__version__}: {model.nv} dofs, {model.nu} actuators, "
        f"{model.neq} connect equalities, mass {sum(model.body_mass):.4f} kg; "
        f"reference dt = {a.reference_dt * 1000} ms: {1000 * ref_cpu / a.seconds:.1f} ms CPU per simulated s"
    )
    print("# dt_ms cpu_us_per_step cpu_ms_per_s max_cog_dev_vs_ref_mm")
    for dt in a.dt:
        cpus = []
        for _ in range(a.repeats):
            cog, cpu = run(hang, dt, a.seconds, a.sample)
            cpus.append(cpu)
        cpu = sorted(cpus)[len(cpus) // 2]
        n = min(len(cog), len(ref))
        dev = np.linalg.norm(cog[:n] - ref[:n], axis=1).max()
        steps = a.seconds / dt
        print(f"{dt * 1000:g} {1e6 * cpu / steps:.2f} {1000 * cpu / a.seconds:.3f} {dev * 1000:.4f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
