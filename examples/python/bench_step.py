#!/usr/bin/env python3
"""The cost of stepping from Python: `Simulator.step(1)` in a loop against `step(n)`.

    python examples/python/bench_step.py [--scene scenes/hang.toml] [--steps 2000] [--repeats 5]

Both step the same four-grip hang at the scene's dt; `step(n)` stays in Rust for all n steps,
so the difference is the Python overhead of a call (argument handling, releasing the GIL, the
returned `State`). When the `mujoco` package imports, the same hang is built in MuJoCo from the
same URDF with `crates/climb-sim/benches/mujoco_hang.py` (free pelvis, position servos with the
scene's gains and torque limit, the grips as connect equalities; no gravity feed-forward, no passive damping) and
`mujoco.mj_step` is timed the same two ways. CPU time of this thread, median of the repeats.
"""

import argparse
import importlib.util
import pathlib
import time

import numpy as np

import climb

ROOT = pathlib.Path(__file__).resolve().parents[2]


def median(v):
    return sorted(v)[len(v) // 2]


def bench_climb(world, steps, repeats):
    loop, batch = [], []
    for _ in range(repeats):
        sim = climb.Simulator(world)
        sim.step(10)
        t0 = time.thread_time()
        for _ in range(steps):
            sim.step(1)
        loop.append((time.thread_time() - t0) / steps)
        sim = climb.Simulator(world)
        sim.step(10)
        t0 = time.thread_time()
        sim.step(steps)
        batch.append((time.thread_time() - t0) / steps)
    return median(loop), median(batch)


def build_mujoco(world, scene, dt):
    spec = importlib.util.spec_from_file_location(
        "mujoco_hang", ROOT / "crates/climb-sim/benches/mujoco_hang.py"
    )
    mh = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mh)
    sim = climb.Simulator(world)
    st = sim.state
    servos = scene.get("servos")
    R = st.root_pose[:3, :3]
    # Rotation matrix to a unit quaternion (w, x, y, z).
    w = np.sqrt(max(0.0, 1.0 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    x = np.copysign(np.sqrt(max(0.0, 1.0 + R[0, 0] - R[1, 1] - R[2, 2])) / 2, R[2, 1] - R[1, 2])
    y = np.copysign(np.sqrt(max(0.0, 1.0 - R[0, 0] + R[1, 1] - R[2, 2])) / 2, R[0, 2] - R[2, 0])
    z = np.copysign(np.sqrt(max(0.0, 1.0 - R[0, 0] - R[1, 1] + R[2, 2])) / 2, R[1, 0] - R[0, 1])
    ids = world.hold_ids
    frames = {"l_hand": "l_hand_hook", "r_hand": "r_hand_hook", "l_foot": "l_foot_sole", "r_foot": "r_foot_sole"}
    grips = []
    for limb, hold in world.start_holds:
        grips.append({"limb": limb, "link": frames[limb], "world_m": list(world.holds_world_m[ids.index(hold)])})
    hang = {
        "urdf": str(world.urdf_path),
        "root_pos_m": list(st.root_position_m),
        "root_quat_wxyz": [w, x, y, z],
        "gravity_m_s2": [0.0, 0.0, -9.80665],
        "joints": [
            {
                "name": name,
                "q0_rad": float(st.q_rad[d]),
                "target_rad": float(st.setpoints_rad[d]),
                "kp_nm_per_rad": servos["kp_nm_per_rad"],
                "kd_nm_s_per_rad": servos["kd_nm_s_per_rad"],
                "force_limit_nm": servos["stall_torque_nm"],
                "armature_kg_m2": servos["armature_kg_m2"],
                "damping_nm_s_per_rad": 0.0,
            }
            for d, name in enumerate(st.joint_names)
        ],
        "grips": grips,
    }
    return mh.build(hang, dt)


def bench_mujoco(world, scene, dt, steps, repeats):
    import mujoco

    loop, batch = [], []
    for _ in range(repeats):
        model, data = build_mujoco(world, scene, dt)
        t0 = time.thread_time()
        for _ in range(steps):
            mujoco.mj_step(model, data)
        loop.append((time.thread_time() - t0) / steps)
        model, data = build_mujoco(world, scene, dt)
        t0 = time.thread_time()
        mujoco.mj_step(model, data, nstep=steps)
        batch.append((time.thread_time() - t0) / steps)
    return median(loop), median(batch), mujoco.__version__


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default=str(ROOT / "scenes/hang.toml"))
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    scene = climb.Scene.load(a.scene)
    world = scene.validate()
    loop, batch = bench_climb(world, a.steps, a.repeats)
    print(f"# {world.name}: dt = {world.dt_s * 1000:g} ms, {a.steps} steps, median of {a.repeats}; CPU µs per step")
    print(f"climb step(1) loop  {loop * 1e6:9.2f}")
    print(f"climb step(n)       {batch * 1e6:9.2f}")
    print(f"climb Python overhead per step(1) call {(loop - batch) * 1e6:.2f} µs ({100 * (loop - batch) / batch:.1f} % of a step)")
    try:
        import mujoco  # noqa: F401
    except ImportError:
        print("mujoco: not importable (pip install mujoco); climb's figures only")
        return
    mloop, mbatch, version = bench_mujoco(world, scene, world.dt_s, a.steps, a.repeats)
    print(f"mujoco {version} mj_step loop       {mloop * 1e6:9.2f}")
    print(f"mujoco {version} mj_step(nstep=n)   {mbatch * 1e6:9.2f}")
    print(f"mujoco Python overhead per mj_step call {(mloop - mbatch) * 1e6:.2f} µs")


if __name__ == "__main__":
    main()
