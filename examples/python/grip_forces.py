#!/usr/bin/env python3
"""Step the simulator from Python and plot the grip forces against time.

    python examples/python/grip_forces.py [--scene scenes/hang.toml] [--out out/grip_forces.png]

The robot hangs on its four start holds (`scenes/hang.toml`). At 1 s the left foot lets go,
at 2 s it grips its ring again; the script steps one time step at a time, reads each state's
grip forces (numpy, N, world frame) and plots |F| per limb and the vertical sum against the
robot's weight. Writes a PNG (non-interactive backend).
"""

import argparse
import os
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import climb  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default=str(ROOT / "scenes/hang.toml"))
    ap.add_argument("--seconds", type=float, default=3.0)
    ap.add_argument("--out", default="out/grip_forces.png")
    a = ap.parse_args()

    world = climb.World.load(a.scene)
    mass_kg = world.model().total_mass_kg
    sim = climb.Simulator(world)
    foot_hold = sim.gripping("l_foot")
    steps = round(a.seconds / sim.dt_s)
    t = np.empty(steps)
    forces = np.empty((steps, 4, 3))
    for k in range(steps):
        if foot_hold and k == round(1.0 / sim.dt_s):
            sim.release("l_foot")
        if foot_hold and k == round(2.0 / sim.dt_s):
            sim.grip("l_foot", foot_hold)
        s = sim.step()
        t[k] = s.t_s
        forces[k] = s.grip_forces_n
    for e in sim.take_events():
        print(f"t = {e.t_s:.3f} s: {e.kind} {e.limb} {e.hold} {e.detail or ''}")

    fig, (ax0, ax1) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for i, limb in enumerate(climb.LIMBS):
        ax0.plot(t, np.linalg.norm(forces[:, i], axis=1), label=limb)
    ax0.set_ylabel("|grip force| (N)")
    ax0.legend(ncol=4, fontsize=8)
    ax0.set_title(f"{world.name}: grip forces, left foot released at 1 s, re-gripped at 2 s")
    ax1.plot(t, forces[:, :, 2].sum(axis=1), label="Σ Fz of the holds")
    ax1.axhline(mass_kg * 9.80665, color="k", ls="--", lw=0.8, label="m g")
    ax1.set_xlabel("t (s)")
    ax1.set_ylabel("vertical force (N)")
    ax1.legend(fontsize=8)
    fig.tight_layout()
    out = pathlib.Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name("." + out.name + ".tmp")
    fig.savefig(tmp, dpi=110, format="png")
    os.replace(tmp, out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
