"""The example scripts run (non-interactive matplotlib backend) and write their PNGs."""

import os
import subprocess
import sys

from conftest import ROOT

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def run(script, *args, cwd):
    env = dict(os.environ, MPLBACKEND="Agg", NODEVICE_SELECT="1")
    p = subprocess.run(
        [sys.executable, str(ROOT / "examples/python" / script), *map(str, args)],
        capture_output=True,
        text=True,
        cwd=cwd,
        env=env,
        timeout=600,
    )
    assert p.returncode == 0, p.stdout + p.stderr
    return p.stdout


def test_perturbed_pegboard_example(tmp_path):
    out = run("perturbed_pegboard.py", "--runs", 2, "--out", tmp_path / "p", cwd=tmp_path)
    assert "success" in out
    png = tmp_path / "p" / "perturbed_pegboard.png"
    assert png.read_bytes()[:8] == PNG_MAGIC


def test_grip_forces_example(tmp_path):
    out = run("grip_forces.py", "--out", tmp_path / "g.png", cwd=tmp_path)
    assert "release l_foot" in out and "grip l_foot" in out
    assert (tmp_path / "g.png").read_bytes()[:8] == PNG_MAGIC


def test_bench_runs(tmp_path):
    out = run("bench_step.py", "--steps", 50, "--repeats", 1, cwd=tmp_path)
    assert "climb step(1) loop" in out and "climb step(n)" in out


def test_bench_batch_runs(tmp_path):
    out = run("bench_batch.py", "--worlds", 1, 2, "--steps", 20, "--repeats", 1, cwd=tmp_path)
    assert "climb SimulatorBatch" in out


def test_learn_reach_improves(tmp_path):
    # A tiny search (3 iterations of 6 policies, a few seconds): deterministic for its seed,
    # so the rise of the population's mean return is a fixed fact, not a flaky speed.
    out = run("learn_reach.py", "--iterations", 3, "--population", 6, "--elite", 2,
              "--out", tmp_path / "curve.png", cwd=tmp_path)
    line = [x for x in out.splitlines() if x.startswith("first iteration mean")][0]
    first, last = (float(v) for v in line.split("mean ")[1].split("; ")[0].split(" → last "))
    assert last > first, out
    assert (tmp_path / "curve.png").read_bytes()[:8] == PNG_MAGIC
