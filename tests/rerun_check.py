#!/usr/bin/env python3
"""Check a run's Rerun recording against its trace, with the Rerun Python SDK's dataframe API.

    python3 tests/rerun_check.py DIR

DIR is a folder `climb run … --rerun` wrote: `climb.rrd`, `trace.csv`, `summary.json` (and
`plan.json` for a planned climb). The recording is loaded into a chunk store
(`rerun.experimental.RrdReader`) and queried as DataFusion dataframes on the time line
`sim_time`. Checks:

- the entities of issue 15 exist: every link under `world/robot/`, every hold under
  `world/wall/holds/`, the board, the CoG point and path, the grip arrows, the events, the
  per-joint and per-grip series, and for a planned climb the route and stances;
- the time line's range equals the run's: the first and last `t_s` of `trace.csv` and
  `summary.json`'s `sim_time_s`;
- the CoG point has one value per `trace.csv` row, at the rows' times;
- the CoG (`cog/x_m` … full precision, and `world/cog`'s `f32` positions) matches the trace.

Exit 0 when all hold, 1 with the failures listed, 3 when the SDK (rerun-sdk 0.36.3 with
datafusion) cannot be imported: the Rust driver (tests/rerun_cli.rs) skips on 3 outside CI.
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

# Must match the crate (re_sdk) that wrote the recording: a recording is read by the
# matching release.
RERUN_VERSION = "0.36.3"
TIMELINE = "sim_time"
# The time line stores integer nanoseconds: trace times (f64 seconds) round to the nearest.
TIME_TOLERANCE_S = 1e-9
# `cog/x_m` … are f64 scalars and `trace.csv` prints Rust's shortest round-trip form: equal.
COG_SCALAR_TOLERANCE_M = 1e-12
# `world/cog` positions are f32: half an f32 ulp at 1 m is 6e-8 m.
COG_POINT_TOLERANCE_M = 1e-6

try:
    import pyarrow as pa
    import rerun as rr
    from rerun.experimental import RrdReader
    import datafusion  # noqa: F401  (the dataframe API needs it)
except ImportError as e:  # pragma: no cover - reported to the driver
    print(f"rerun-sdk=={RERUN_VERSION} with datafusion is not importable: {e}", file=sys.stderr)
    sys.exit(3)


def fail(failures: list[str], msg: str) -> None:
    failures.append(msg)


def read_trace(path: Path) -> tuple[list[str], list[list[float]]]:
    with path.open() as f:
        rows = list(csv.reader(f))
    return rows[0], [[float(v) for v in r] for r in rows[1:]]


def column(table: pa.Table, entity: str, component: str) -> str | None:
    """The name of the dataframe column of `entity`'s `component` (e.g. `Scalars:scalars`)."""
    want = f"{entity}:{component}"
    for name in table.column_names:
        if name == want or name.endswith(want):
            return name
    return None


def time_column_s(table: pa.Table) -> list[float]:
    col = table.column(TIMELINE)
    # duration[ns] -> int64 nanoseconds, exactly.
    ns = col.cast(pa.int64()).to_pylist()
    return [v / 1e9 if v is not None else None for v in ns]


def main() -> int:
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    run = Path(sys.argv[1])
    failures: list[str] = []
    if rr.__version__ != RERUN_VERSION:
        fail(failures, f"rerun-sdk is {rr.__version__}, the recording needs {RERUN_VERSION}")

    header, rows = read_trace(run / "trace.csv")
    summary = json.loads((run / "summary.json").read_text())
    plan_path = run / "plan.json"
    plan = json.loads(plan_path.read_text()) if plan_path.exists() else None
    t_idx = header.index("t_s")
    cog_idx = [header.index(f"cog_{a}_m") for a in "xyz"]
    joints = [h[: -len("_q_rad")] for h in header if h.endswith("_q_rad")]
    trace_t = [r[t_idx] for r in rows]

    store = RrdReader(run / "climb.rrd").stream().collect()
    schema_entities = {str(c.entity_path) for c in store.schema().component_columns()}
    entities = {e.lstrip("/") for e in schema_entities}

    # --- The entities.
    required = [
        "world/wall/board",
        "world/cog",
        "events",
        "joints/max_torque_fraction",
        "cog/x_m",
        "cog/y_m",
        "cog/z_m",
    ]
    required += [f"world/grips/{g}" for g in ("l_hand", "r_hand", "l_foot", "r_foot")]
    for g in ("l_hand", "r_hand", "l_foot", "r_foot"):
        required += [f"grips/{g}/{c}" for c in ("fx_n", "fy_n", "fz_n", "force_n")]
    for j in joints:
        required += [
            f"joints/{j}/{q}"
            for q in ("q_rad", "setpoint_rad", "qd_rad_s", "tau_nm", "torque_fraction")
        ]
    if plan is not None:
        required += ["world/plan/route", "world/plan/stance", "plan/stances"]
    for e in required:
        if e not in entities:
            fail(failures, f"entity `{e}` missing")
    links = {e.split("/")[2] for e in entities if e.startswith("world/robot/")}
    for must in ("pelvis", "r_hand_hook", "l_foot_sole"):
        if must not in links:
            fail(failures, f"link `world/robot/{must}` missing")
    visuals = [e for e in entities if e.startswith("world/robot/") and "/visual_" in e]
    if not visuals:
        fail(failures, "no robot visuals under world/robot/<link>/visual_<k>")
    holds = [e for e in entities if e.startswith("world/wall/holds/")]
    if not holds:
        fail(failures, "no holds under world/wall/holds/")
    if not any(e.startswith("world/cog_path/") for e in entities):
        fail(failures, "no CoG path under world/cog_path/")
    if plan is not None:
        for h in plan["route"]:
            if f"world/wall/holds/{h}" not in entities:
                fail(failures, f"route hold `world/wall/holds/{h}` missing")

    # --- The time line and the CoG, through the dataframe API.
    df = store.reader(index=TIMELINE, contents=["/world/cog", "/cog/**"])
    table = df.to_arrow_table()
    times = time_column_s(table)
    pos_col = column(table, "/world/cog", "Points3D:positions")
    if pos_col is None:
        fail(failures, f"no Points3D:positions column for /world/cog in {table.column_names}")
        positions = []
    else:
        positions = table.column(pos_col).to_pylist()
    scal = {}
    for a in "xyz":
        name = column(table, f"/cog/{a}_m", "Scalars:scalars")
        if name is None:
            fail(failures, f"no Scalars column for /cog/{a}_m")
        else:
            scal[a] = table.column(name).to_pylist()
    # Rows where the CoG point was logged, in time order.
    cog_rows = sorted(
        (t, i) for i, t in enumerate(times) if positions and positions[i] is not None
    )
    if len(cog_rows) != len(rows):
        fail(failures, f"{len(cog_rows)} CoG samples in the recording, {len(rows)} rows in trace.csv")
    if times:
        t0 = min(t for t in times if t is not None)
        t1 = max(t for t in times if t is not None)
        if abs(t0 - trace_t[0]) > TIME_TOLERANCE_S or abs(t1 - trace_t[-1]) > TIME_TOLERANCE_S:
            fail(failures, f"time range {t0}..{t1} s, trace {trace_t[0]}..{trace_t[-1]} s")
        if abs(t1 - summary["sim_time_s"]) > TIME_TOLERANCE_S:
            fail(failures, f"time line ends at {t1} s, summary.json's sim_time_s {summary['sim_time_s']}")
        rng = store.reader(index=TIMELINE).to_arrow_table().column(TIMELINE)
        all_t = [v / 1e9 for v in rng.cast(pa.int64()).to_pylist() if v is not None]
        if min(all_t) < trace_t[0] - TIME_TOLERANCE_S or max(all_t) > trace_t[-1] + TIME_TOLERANCE_S:
            fail(failures, f"some data lies outside the run: {min(all_t)}..{max(all_t)} s")
    else:
        fail(failures, "the time line is empty")
    worst_scalar = worst_point = 0.0
    for k, (t, i) in enumerate(cog_rows[: len(rows)]):
        row = rows[k]
        if abs(t - row[t_idx]) > TIME_TOLERANCE_S:
            fail(failures, f"CoG sample {k} at {t} s, trace row at {row[t_idx]} s")
            break
        p = positions[i][0]
        for a, (ax, ci) in enumerate(zip("xyz", cog_idx)):
            worst_point = max(worst_point, abs(p[a] - row[ci]))
            s = scal.get(ax)
            if s is not None and s[i] is not None:
                worst_scalar = max(worst_scalar, abs(s[i][0] - row[ci]))
    if worst_scalar > COG_SCALAR_TOLERANCE_M:
        fail(failures, f"cog/*_m differ from trace.csv by up to {worst_scalar:.3e} m")
    if worst_point > COG_POINT_TOLERANCE_M:
        fail(failures, f"world/cog differs from trace.csv by up to {worst_point:.3e} m")

    # --- The events: one text-log row per line of events.jsonl (counted in the chunks: the
    # dataframe keeps one row per time, and events can share a step), at the events' times.
    events = [json.loads(l) for l in (run / "events.jsonl").read_text().splitlines() if l.strip()]
    n_ev = sum(
        c.num_rows for c in RrdReader(run / "climb.rrd").stream() if c.entity_path == "/events"
    )
    if n_ev != len(events):
        fail(failures, f"{n_ev} events in the recording, {len(events)} in events.jsonl")
    ev = store.reader(index=TIMELINE, contents="/events").to_arrow_table()
    ev_t = sorted(time_column_s(ev)) if ev.num_rows else []
    want_t = sorted({e["t_s"] for e in events})
    if len(ev_t) != len(want_t) or any(abs(a - b) > TIME_TOLERANCE_S for a, b in zip(ev_t, want_t)):
        fail(failures, f"event times {ev_t[:5]}… differ from events.jsonl's {want_t[:5]}…")

    print(
        f"climb.rrd: {len(entities)} entities ({len(links)} links, {len(holds)} holds, "
        f"{len(visuals)} visuals), {len(cog_rows)} samples on {TIMELINE} "
        f"{times and min(times)}..{times and max(times)} s, {n_ev} events; "
        f"CoG vs trace: scalars {worst_scalar:.1e} m, f32 point {worst_point:.1e} m"
    )
    for f in failures:
        print(f"FAIL {f}", file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
