#!/usr/bin/env python3
"""Many worlds at once: `climb.SimulatorBatch.step` beside `mujoco.rollout` on the same hang.

    python examples/python/bench_batch.py [--scene scenes/hang.toml] [--worlds 1 8 64]
                                          [--steps 4000] [--repeats 3]

Both step N copies of the four-grip hang of `scenes/hang.toml` (dt = 5 ms) for `--steps` / N
steps each (at least 50), on every core: climb's batch (the worlds split over scoped threads,
the GIL released, stacked numpy arrays back) and MuJoCo's own multi-threaded batch stepping
(`mujoco.rollout.Rollout(nthread=cores)`, the same hang built from the same URDF by
`crates/climb-sim/benches/mujoco_hang.py` through `bench_step.py`: free pelvis, position
servos with the scene's gains and torque limit, the grips as connect equalities, no contacts).
climb is also timed on one thread, for the scaling. Wall time, median of the repeats; steps per
second counts world steps (N × steps), per core divides by the threads that ran; CPU µs a step
is the process's CPU time (every thread) over the world steps: the per-core cost, which other
load on the machine changes less than the wall time. MuJoCo is
optional (`pip install mujoco`): without it only climb's rows print.
"""

import argparse
import importlib.util
import os
import pathlib
import time

import numpy as np

import climb

ROOT = pathlib.Path(__file__).resolve().parents[2]


def median(v):
    return sorted(v)[len(v) // 2]


def bench_climb(world, n, steps, threads, repeats):
    walls = []
    for _ in range(repeats):
        b = climb.SimulatorBatch([world] * n, threads=threads)
        b.step(None, 5)
        t0, c0 = time.perf_counter(), time.process_time()
        b.step(None, steps)
        walls.append((time.perf_counter() - t0, time.process_time() - c0))
    return median(walls)


def bench_mujoco(world, scene, n, steps, threads, repeats):
    import mujoco
    from mujoco import rollout

    spec = importlib.util.spec_from_file_location("bench_step", ROOT / "examples/python/bench_step.py")
    bs = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bs)
    model, data = bs.build_mujoco(world, scene, world.dt_s)
    full = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.empty(mujoco.mj_stateSize(model, full))
    mujoco.mj_getState(model, data, state0, full)
    ctrl = np.array(data.ctrl).reshape(1, 1, -1)
    walls = []
    with rollout.Rollout(nthread=threads) as r:
        datas = [mujoco.MjData(model) for _ in range(max(1, threads))]
        r.rollout([model] * n, datas, state0[None, :], ctrl, nstep=5)
        for _ in range(repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            r.rollout([model] * n, datas, state0[None, :], ctrl, nstep=steps)
            walls.append((time.perf_counter() - t0, time.process_time() - c0))
    return median(walls), mujoco.__version__


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default=str(ROOT / "scenes/hang.toml"))
    ap.add_argument("--worlds", type=int, nargs="+", default=[1, 8, 64])
    ap.add_argument("--steps", type=int, default=4000, help="world steps per row (split over the worlds)")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    scene = climb.Scene.load(a.scene)
    world = scene.validate()
    cores = os.cpu_count() or 1
    try:
        import mujoco  # noqa: F401

        have_mujoco = True
    except ImportError:
        have_mujoco = False
    print(f"# {world.name}: dt = {world.dt_s * 1000:g} ms, {cores} cores, wall time, median of {a.repeats}")
    print(f"{'engine':<28}{'worlds':>7}{'threads':>8}{'steps/world':>12}{'steps/s':>11}{'steps/s/core':>14}{'CPU µs/step':>13}")

    def row(name, n, threads, steps, times):
        wall, cpu = times
        sps = n * steps / wall
        used = min(threads, n)
        print(f"{name:<28}{n:>7}{used:>8}{steps:>12}{sps:>11.0f}{sps / used:>14.0f}{1e6 * cpu / (n * steps):>13.1f}")

    for n in a.worlds:
        steps = max(50, a.steps // n)
        row("climb SimulatorBatch", n, 1, steps, bench_climb(world, n, steps, 1, a.repeats))
        if cores > 1 and n > 1:
            row("climb SimulatorBatch", n, cores, steps, bench_climb(world, n, steps, cores, a.repeats))
        if have_mujoco:
            times, version = bench_mujoco(world, scene, n, steps, cores, a.repeats)
            row(f"mujoco {version} rollout", n, cores, steps, times)
    if not have_mujoco:
        print("mujoco: not importable (pip install mujoco); climb's rows only")


if __name__ == "__main__":
    main()
