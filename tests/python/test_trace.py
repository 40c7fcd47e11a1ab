"""The Python results equal the CLI's on the same scene: the trace bit for bit."""

import csv
import json

import numpy as np

import climb
from conftest import ROOT, run_cli


def read_trace_csv(path):
    """trace.csv as columns; Python's float() of Rust's shortest round-trip text is the same
    double, so equal columns mean equal bits."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    return header, {h: np.array([float(r[k]) for r in body]) for k, h in enumerate(header)}


def assert_bitwise_equal(trace, header, cols):
    assert list(trace.keys()) == header
    for h in header:
        a = trace[h]
        b = cols[h]
        if h.endswith("_active"):
            assert a.dtype == np.bool_
            a = a.astype(np.float64)
        else:
            assert a.dtype == np.float64
        assert a.shape == b.shape, h
        # Bit-for-bit: compare the raw 64-bit patterns (so -0.0 vs 0.0 or NaN would show).
        assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), h


def test_simulate_hang_equals_cli_trace(tmp_path):
    out = tmp_path / "cli"
    run_cli("run", ROOT / "scenes/hang.toml", "--out", out, "--no-frames", "--no-video")
    header, cols = read_trace_csv(out / "trace.csv")
    r = climb.simulate(ROOT / "scenes/hang.toml")
    assert len(r) == len(cols["t_s"])
    assert_bitwise_equal(r.trace, header, cols)
    cli_summary = json.load(open(out / "summary.json"))
    for k in ("sim_time_s", "steps", "fell", "max_tracking_error_rad", "max_torque_fraction", "max_demand_fraction", "saturated_s", "final_grips"):
        assert r.summary[k] == cli_summary[k], k


def test_run_climb_pegboard_equals_cli(tmp_path):
    """The whole planned climb (`climb run`): the same trace, events and plan as the CLI."""
    cli_out = tmp_path / "cli"
    py_out = tmp_path / "py"
    run_cli("run", ROOT / "scenes/pegboard_rhsa.toml", "--out", cli_out, "--no-frames", "--no-video")
    res = climb.run_climb(ROOT / "scenes/pegboard_rhsa.toml", py_out, no_frames=True, no_video=True)
    assert res.ok and res.outcome == "done", res.message
    for name in ("trace.csv", "events.jsonl", "trajectory.json"):
        assert (py_out / name).read_bytes() == (cli_out / name).read_bytes(), name
    header, cols = read_trace_csv(cli_out / "trace.csv")
    assert_bitwise_equal(res.run.trace, header, cols)
    s = res.summary
    cli_s = json.load(open(cli_out / "summary.json"))
    assert s["reached_top"] and s["route"] == cli_s["route"]
    assert set(s.keys()) == set(cli_s.keys())
    assert res.plan.route == cli_s["route"]
    assert no_times(res.plan.to_dict()) == no_times(json.load(open(cli_out / "plan.json")))
    assert no_times(json.load(open(py_out / "plan.json"))) == no_times(res.plan.to_dict())


def no_times(v):
    """A plan without its wall-clock timings (`*_ms`, `*_s` of planning time)."""
    if isinstance(v, dict):
        return {k: no_times(x) for k, x in v.items() if not (k.endswith("_ms") or k == "wall_time_s")}
    if isinstance(v, list):
        return [no_times(x) for x in v]
    return v


def test_step_loop_equals_simulate_when_holding_still():
    """Stepping from Python is the same simulation as a run: a still hang stepped 1 by 1 and
    n at once ends in the same state as `simulate` (same steps, bit for bit)."""
    world = climb.World.load(ROOT / "scenes/hang.toml")
    n = round(0.5 / world.dt_s)
    a = climb.Simulator(world)
    for _ in range(n):
        sa = a.step()
    b = climb.Simulator(world)
    sb = b.step(n)
    r = climb.simulate(world, duration_s=0.5)
    last = r.state(-1)
    for s in (sa, sb):
        assert s.steps == last.steps == n
        assert np.array_equal(s.q_rad, last.q_rad)
        assert np.array_equal(s.cog_m, last.cog_m)
        assert np.array_equal(s.grip_forces_n, last.grip_forces_n)
