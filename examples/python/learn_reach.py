#!/usr/bin/env python3
"""A policy found by search: the cross-entropy method (numpy) on climb/Reach-v0.

    python examples/python/learn_reach.py [--iterations 12] [--population 16] [--elite 4]
                                          [--seed 0] [--out out/learn_reach.png]

The sub-task: the hang of `scenes/hang.toml` with the right hand free (a three-limb stance);
bring it onto the nearest other hold the arm's IK reaches (H18, 78 mm away) and grip it,
within 2 s. The policy is open
loop: offsets of the four right-arm joints from the start pose at 0.5, 1.0 and 1.5 s (12
numbers, linear in between), the arm then held, and a grip command every env step from
`GRIP_FROM_S` on. Each iteration draws a population of policies from a Gaussian, scores each by
its episode return (10 a metre of approach to the ring, 10 for the grip, the env's penalties)
in one `ClimbVectorEnv` (all of them stepped together by `SimulatorBatch`), and refits the
Gaussian to the elite. Prints a line an iteration and writes the learning curve as a PNG.
"""

import argparse
import os
import pathlib
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]
os.environ.setdefault("CLIMB_ROOT", str(ROOT))

import climb.gym as cg  # noqa: E402

ARM = ["r_shoulder_pitch", "r_shoulder_roll", "r_upper_arm_yaw", "r_elbow_pitch"]
KEYFRAMES_S = np.array([0.5, 1.0, 1.5])
# Grip commands from this time on (before, the free hand is still on its old ring and would
# take it again).
GRIP_FROM_S = 1.5
EPISODE_S = 2.0
# The search's initial spread of the joint offsets, rad, and the floor it never shrinks below.
SIGMA0_RAD = 0.5
SIGMA_MIN_RAD = 0.02


def offsets_at(params, t):
    """The arm offsets at time t of each policy: params (pop, keyframes, joints) → (pop, joints)."""
    knots = np.concatenate([[0.0], KEYFRAMES_S])
    full = np.concatenate([np.zeros_like(params[:, :1]), params], axis=1)
    k = np.clip(np.searchsorted(knots, t, side="right") - 1, 0, len(knots) - 2)
    if t >= knots[-1]:
        return full[:, -1]
    w = (t - knots[k]) / (knots[k + 1] - knots[k])
    return (1 - w) * full[:, k] + w * full[:, k + 1]


def evaluate(env, params, seed):
    """Episode returns and successes of each policy (one world each)."""
    core = env._core
    cols = [core.batch.joint_names.index(j) for j in ARM]
    obs, _ = env.reset(seed=seed)
    q0 = obs["targets_rad"].astype(np.float64)
    n = len(params)
    ret, done, success = np.zeros(n), np.zeros(n, bool), np.zeros(n, bool)
    steps = int(round(EPISODE_S / core.control_dt_s))
    for i in range(steps):
        t = (i + 1) * core.control_dt_s
        want = q0.copy()
        want[:, cols] += offsets_at(params, t)
        joints = np.clip((want - core.targets) / core.max_delta, -1.0, 1.0)
        grip = np.zeros((n, 4), np.int64)
        if t > GRIP_FROM_S:
            grip[:, 1] = cg.GRIP_GRIP
        obs, r, term, trunc, info = env.step({"joints": joints.astype(np.float32), "grip": grip})
        ret += np.where(done, 0.0, r)
        success |= ~done & info["reached_top"]
        done |= term | trunc
        if done.all():
            break
    return ret, success


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=12)
    ap.add_argument("--population", type=int, default=16)
    ap.add_argument("--elite", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="out/learn_reach.png")
    a = ap.parse_args()
    if not 1 <= a.elite <= a.population:
        raise SystemExit(f"--elite {a.elite}: use 1 to --population ({a.population})")
    env = cg.ReachVectorEnv(a.population, max_episode_s=EPISODE_S)
    print(f"# reach {env.limb} → {env.target_hold}: population {a.population}, elite {a.elite}, "
          f"{env.batch.threads} threads")
    rng = np.random.default_rng(a.seed)
    shape = (len(KEYFRAMES_S), len(ARM))
    mu, sigma = np.zeros(shape), np.full(shape, SIGMA0_RAD)
    curve = []
    t0 = time.perf_counter()
    for it in range(a.iterations):
        params = mu + sigma * rng.standard_normal((a.population, *shape))
        params[0] = mu  # the current mean is always scored
        ret, ok = evaluate(env, params, a.seed)
        elite = np.argsort(-ret)[: a.elite]
        mu = params[elite].mean(axis=0)
        sigma = np.maximum(params[elite].std(axis=0), SIGMA_MIN_RAD)
        curve.append((ret.mean(), ret[0], ret.max(), ok.mean()))
        print(f"iteration {it:3d}: mean return {ret.mean():7.3f}, mean policy {ret[0]:7.3f}, "
              f"best {ret.max():7.3f}, grips the hold {100 * ok.mean():5.1f} %  "
              f"({time.perf_counter() - t0:.1f} s)")
    c = np.array(curve)
    print(f"first iteration mean {c[0, 0]:.3f} → last {c[-1, 0]:.3f}; "
          f"successes {100 * c[0, 3]:.0f} % → {100 * c[-1, 3]:.0f} %")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = pathlib.Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(c[:, 0], label="population mean")
    ax.plot(c[:, 1], label="mean policy")
    ax.plot(c[:, 2], label="best")
    ax.set_xlabel("CEM iteration")
    ax.set_ylabel("episode return")
    ax2 = ax.twinx()
    ax2.plot(100 * c[:, 3], "k:", label="grips the hold, %")
    ax2.set_ylabel("grips the hold, %")
    ax2.set_ylim(0, 105)
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(f"climb/Reach-v0: {env.limb} onto {env.target_hold}")
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
