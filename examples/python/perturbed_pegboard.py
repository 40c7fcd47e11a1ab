#!/usr/bin/env python3
"""Perturb the pegboard's holds, climb each wall, and plot the success and the CoG paths.

    python examples/python/perturbed_pegboard.py [--runs 8] [--p-move 0.3] [--max-holes 1] [--out out/perturbed]

Each wall is `climb wall pegboard-perturbed` of the shipped board `scenes/pegboard.toml`
(every hold moved with probability P by up to MAX_HOLES grid holes, seeded), keeping that
scene's planning: the contact planner (the default), climbing from the feet on the bottom row,
row by row, to the right hand on a top-row hold. Each climb is `climb run` as one call
(`climb.run_climb`: plan, simulate, write the run's files into OUT/seed_N/). Writes
OUT/perturbed_pegboard.png: the outcome of each seed and the centre-of-gravity paths on the
wall (non-interactive backend). With the defaults, 7 of the 8 walls are climbed (seed 3 has no
plan).
"""

import argparse
import os
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import climb  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[2]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=8, help="number of seeds (walls)")
    ap.add_argument("--p-move", type=float, default=0.3, help="probability a hold moves")
    ap.add_argument("--max-holes", type=int, default=1, help="largest move, grid holes")
    ap.add_argument("--base", default=str(ROOT / "scenes/pegboard.toml"), help="scene to perturb")
    ap.add_argument("--out", default="out/perturbed")
    a = ap.parse_args()
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    base = climb.Scene.load(a.base)

    results = []
    for seed in range(a.runs):
        scene = climb.Scene.perturbed_pegboard(base, a.p_move, a.max_holes, seed)
        world = scene.validate()
        r = climb.run_climb(world, out / f"seed_{seed}", no_frames=True, no_video=True)
        cog = None
        if r.run is not None:
            t = r.run.trace
            cog = (t["cog_x_m"], t["cog_z_m"])
        results.append((seed, world, r, cog))
        print(f"seed {seed}: {r.outcome}" + (f" ({r.message})" if r.message else ""))

    ok = sum(r.ok for _, _, r, _ in results)
    print(f"success {ok}/{len(results)}")

    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 5), gridspec_kw={"width_ratios": [1, 1.4]})
    colours = {"done": "tab:green", "no_plan": "tab:grey", "fell": "tab:red", "missed_top": "tab:orange"}
    ax0.bar(
        [s for s, *_ in results],
        [1] * len(results),
        color=[colours[r.outcome] for _, _, r, _ in results],
    )
    ax0.set_yticks([])
    ax0.set_xlabel("seed")
    ax0.set_title(f"outcome per wall: {ok}/{len(results)} reached the top")
    for name, c in colours.items():
        ax0.bar([], [], color=c, label=name)
    ax0.legend(loc="lower right", fontsize=8)

    w, h, _, bottom = results[0][1].wall_size_m
    ax1.add_patch(plt.Rectangle((0, bottom), w, h, fill=False, color="k", lw=0.8))
    for seed, world, r, cog in results:
        holds = world.holds_world_m
        ax1.scatter(holds[:, 0], holds[:, 2], s=6, color="0.7", zorder=1)
        if cog is not None:
            ax1.plot(cog[0], cog[1], color=colours[r.outcome], lw=1, alpha=0.8, label=f"seed {seed}")
    ax1.set_aspect("equal")
    ax1.set_xlabel("world x (m)")
    ax1.set_ylabel("world z (m)")
    ax1.set_title("centre of gravity paths (holds of every wall in grey)")
    fig.tight_layout()
    png = out / "perturbed_pegboard.png"
    tmp = png.with_name("." + png.name + ".tmp")
    fig.savefig(tmp, dpi=110, format="png")
    os.replace(tmp, png)
    print(f"wrote {png}")


if __name__ == "__main__":
    main()
