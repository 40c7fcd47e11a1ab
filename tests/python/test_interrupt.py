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


def interrupt_repeatedly(first_s, every_s=0.5):
    """Simulate Ctrl-C (SIGINT's Python handler) in the main thread after `first_s`, then every
    `every_s` until the returned `stop()` is called; `stop()` also takes a pending interrupt
    that arrived after the call under test ended. One interrupt is enough when it lands; the
    repeats keep a test from running its whole long call if one lands before that call starts
    looking for it (seen once, on a slowed machine)."""
    done = threading.Event()

    def fire():
        if not done.wait(first_s):
            _thread.interrupt_main()
            while not done.wait(every_s):
                _thread.interrupt_main()

    t = threading.Thread(target=fire, daemon=True)
    t.start()

    def stop():
        done.set()
        t.join()
        try:
            time.sleep(0.05)
        except KeyboardInterrupt:
            pass

    return stop


def test_simulate_interrupted():
    # 600 s of hang take minutes; only an interrupt ends the call with KeyboardInterrupt.
    stop = interrupt_repeatedly(0.3)
    try:
        with pytest.raises(KeyboardInterrupt):
            climb.simulate(HANG, duration_s=600.0)
    finally:
        stop()


def test_step_interrupted_keeps_the_steps_done():
    sim = climb.Simulator(HANG)
    stop = interrupt_repeatedly(0.3)
    try:
        with pytest.raises(KeyboardInterrupt):
            # About 200 s of stepping (1e-4 s each) when no interrupt lands.
            sim.step(2_000_000)
    finally:
        stop()
    t = sim.time_s
    assert 0 < t < 2_000_000 * sim.dt_s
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
