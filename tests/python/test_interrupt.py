"""Ctrl-C stops a long run with KeyboardInterrupt and leaves no half-written output."""

import os
import signal
import subprocess
import sys
import threading
import time
import _thread

import pytest

import climb
from conftest import ROOT

HANG = ROOT / "scenes/hang.toml"


def interrupt_after(seconds):
    """Simulate Ctrl-C (SIGINT's Python handler) in the main thread after `seconds`."""
    t = threading.Timer(seconds, _thread.interrupt_main)
    t.start()
    return t


def test_simulate_interrupted():
    t0 = time.monotonic()
    interrupt_after(0.3)
    with pytest.raises(KeyboardInterrupt):
        climb.simulate(HANG, duration_s=600.0)
    # 600 s of hang take minutes; the interrupt ends it within a fraction of a second.
    assert time.monotonic() - t0 < 10.0


def test_step_interrupted_keeps_the_steps_done():
    sim = climb.Simulator(HANG)
    interrupt_after(0.3)
    with pytest.raises(KeyboardInterrupt):
        sim.step(10_000_000)
    t = sim.time_s
    assert 0 < t < 10_000_000 * sim.dt_s
    assert sim.step(1).steps == round(t / sim.dt_s) + 1  # the simulator is still usable


SCRIPT = r"""
import sys, climb
print("started", flush=True)
try:
    climb.run_climb(sys.argv[1], sys.argv[2], duration_s=600.0, no_frames=True, no_video=True)
except KeyboardInterrupt:
    print("interrupted", flush=True)
    sys.exit(130)
print("finished", flush=True)
"""


def test_real_sigint_on_run_climb_leaves_no_summary(tmp_path):
    out = tmp_path / "out"
    p = subprocess.Popen(
        [sys.executable, "-c", SCRIPT, str(HANG), str(out)],
        stdout=subprocess.PIPE,
        text=True,
        env=dict(os.environ, NODEVICE_SELECT="1"),
    )
    assert p.stdout.readline().strip() == "started"
    time.sleep(1.5)
    p.send_signal(signal.SIGINT)
    rest, _ = p.communicate(timeout=60)
    assert p.returncode == 130, rest
    assert "interrupted" in rest
    # No summary.json (its presence means the outputs are complete), no trace, no temp files.
    names = sorted(os.listdir(out)) if out.exists() else []
    assert "summary.json" not in names and "trace.csv" not in names, names
    assert not [n for n in names if n.startswith(".") or n.endswith(".tmp")], names
