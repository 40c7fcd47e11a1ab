#!/usr/bin/env python3
"""Check a run's Rerun recording against the run's own files, with the Rerun Python SDK.

    python3 tests/rerun_check.py DIR [--urdf FILE]

DIR is a folder `climb run … --rerun` wrote: `climb.rrd`, `trace.csv`, `events.jsonl`,
`summary.json` (and `plan.json` for a planned climb); FILE is the robot the run used (default
the repository's `urdf/khr3hv.urdf`). The recording is loaded into a chunk store
(`rerun.experimental.RrdReader`) and its per-sample series are read as one DataFusion
dataframe on the time line `sim_time`. Every check compares the recording with an independent
source (the trace, the events, the plan, the summary or the URDF):

- entities: `world` (view coordinates), `world/wall/board`, one `world/wall/holds/<id>` per
  hold of the scene (`summary.json`'s `holds_seen`, labelled with its id, every hold a file
  names among them), `world/robot/<link>` for every URDF link with its `visual_<k>` per URDF
  visual (shape and pose static, logged once), the CoG point and path, the grip arrows, the
  events, the route and stances of a planned climb, and exactly the trace's joints and limbs
  as series (`joints/<joint>/{q_rad,setpoint_rad,qd_rad_s,tau_nm,torque_fraction}`,
  `grips/<limb>/{fx_n,fy_n,fz_n,force_n}`, `cog/{x,y,z}_m`, `joints/max_torque_fraction`);
- the time line: one row per `trace.csv` row at the rows' times, and every temporal value of
  the recording between the run's first and last sample (`summary.json`'s `sim_time_s`);
- values: the CoG, joint and grip series equal the trace's; the CoG point, the pelvis
  transform (against `base_*`) and the grip arrows (force × ARROW_M_PER_N, at a hold, only
  while the trace says the limb grips) equal it to f32 precision; every link has a pose at
  every sample; the CoG path's pieces join into the CoG samples in order; the torque fraction
  series are consistent with their maximum and the summary's;
- the events (kind, limb, hold, time) are those of `events.jsonl`, the stances those of
  `plan.json` up to the run's end, the route line passes through the route's holds.

Exit 0 when all hold, 1 with every failure listed, 2 on bad usage, 3 when the SDK (rerun-sdk
0.36.3 with datafusion) cannot be imported: the Rust driver (tests/rerun_cli.rs) skips on 3
outside CI and fails under CI.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

# Must match the crate (re_sdk) that wrote the recording: a recording is read by the
# matching release.
RERUN_VERSION = "0.36.3"
TIMELINE = "sim_time"
# The time line stores integer nanoseconds: an f64 time in seconds becomes the nearest or the
# next lower nanosecond (2.11 s is 2109999999.99… ns), so it is off by less than one; the
# half nanosecond on top covers the f64 arithmetic of the comparison.
TIME_TOLERANCE_S = 1.5e-9
# Times as sort keys, to the microsecond (the simulation's times are multiples of its 5 ms step,
# so this merges only the nanosecond rounding above).
TIME_KEY_DIGITS = 6
# f64 series (`cog/*`, `joints/*`, `grips/*/f?_n`) hold the simulator's values and
# `trace.csv` prints Rust's shortest round-trip form of the same f64: they are equal.
F64_TOLERANCE = 0.0
# `grips/<limb>/force_n` is |F| computed in Rust; Python's hypot may differ in the last bits.
NORM_REL_TOLERANCE = 1e-12
# f32 positions (`world/cog`, link translations, arrows): half an f32 ulp at 2 m is 1.2e-7 m.
F32_TOLERANCE_M = 1e-6
# Quaternion components in f32 after the trace's roll/pitch/yaw round trip: 1e-6.
QUAT_TOLERANCE = 1e-5
# The grip arrow's length per newton, m/N (climb_render::frame::ARROW_M_PER_N).
ARROW_M_PER_N = 0.01
# The arrow label prints |F| to 0.1 N.
LABEL_TOLERANCE_N = 0.05 + 1e-9
# The CoG path is logged in pieces of this much simulated time (rerun::COG_PATH_SEGMENT_S).
COG_PATH_SEGMENT_S = 0.5
LIMBS = ("l_hand", "r_hand", "l_foot", "r_foot")
JOINT_SERIES = ("q_rad", "setpoint_rad", "qd_rad_s", "tau_nm", "torque_fraction")
# Trace column suffix of each joint series (torque_fraction is not in the trace).
TRACE_SUFFIX = {"q_rad": "q_rad", "setpoint_rad": "set_rad", "qd_rad_s": "qd_rad_s", "tau_nm": "tau_nm"}
# Components a link visual may carry for its shape (rerun::log_robot_meshes).
SHAPE_COMPONENTS = (
    "Mesh3D:vertex_positions",
    "Cylinders3D:lengths",
    "Ellipsoids3D:half_sizes",
    "Capsules3D:lengths",
)

try:
    import pyarrow as pa
    import rerun as rr
    from rerun.experimental import RrdReader
    import datafusion  # noqa: F401  (the dataframe API needs it)
except ImportError as e:  # pragma: no cover - reported to the driver
    print(f"rerun-sdk=={RERUN_VERSION} with datafusion is not importable: {e}", file=sys.stderr)
    sys.exit(3)


class Checks:
    def __init__(self) -> None:
        self.failures: list[str] = []

    def fail(self, msg: str) -> None:
        self.failures.append(msg)

    def expect(self, ok: bool, msg: str) -> bool:
        if not ok:
            self.fail(msg)
        return ok


def read_trace(path: Path) -> tuple[list[str], list[list[float]]]:
    with path.open() as f:
        rows = list(csv.reader(f))
    return rows[0], [[float(v) for v in r] for r in rows[1:]]


def urdf_links(path: Path) -> dict[str, int]:
    """Link name -> number of <visual> elements."""
    root = ET.parse(path).getroot()
    return {l.get("name"): len(l.findall("visual")) for l in root.findall("link")}


def ns_to_s(col: pa.ChunkedArray | pa.Array) -> list[float | None]:
    # duration[ns] -> int64 nanoseconds, exactly.
    return [v / 1e9 if v is not None else None for v in col.cast(pa.int64()).to_pylist()]


def rpy_quaternion(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of Rz(yaw) Ry(pitch) Rx(roll), nalgebra's `euler_angles` convention."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )


def timed(pairs) -> list[tuple[float, object]]:
    """(time, value) pairs in time order (then value order, for values at one time)."""
    return sorted(((t, v) for t, v in pairs), key=lambda p: (round(p[0], TIME_KEY_DIGITS), repr(p[1])))


def same_timed(a: list, b: list) -> bool:
    return len(a) == len(b) and all(
        abs(x[0] - y[0]) <= TIME_TOLERANCE_S and x[1] == y[1] for x, y in zip(a, b)
    )


def first_difference(a: list, b: list):
    return next(
        ((x, y) for x, y in zip(a, b) if abs(x[0] - y[0]) > TIME_TOLERANCE_S or x[1] != y[1]), None
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=Path)
    ap.add_argument(
        "--urdf", type=Path, default=Path(__file__).resolve().parent.parent / "urdf/khr3hv.urdf"
    )
    args = ap.parse_args()
    run: Path = args.dir
    c = Checks()
    c.expect(
        rr.__version__ == RERUN_VERSION,
        f"rerun-sdk is {rr.__version__}, the recording needs {RERUN_VERSION}",
    )

    header, rows = read_trace(run / "trace.csv")
    col = {h: i for i, h in enumerate(header)}
    summary = json.loads((run / "summary.json").read_text())
    plan_path = run / "plan.json"
    plan = json.loads(plan_path.read_text()) if plan_path.exists() else None
    events = [json.loads(l) for l in (run / "events.jsonl").read_text().splitlines() if l.strip()]
    links = urdf_links(args.urdf)
    joints = [h[: -len("_q_rad")] for h in header if h.endswith("_q_rad")]
    trace_t = [r[col["t_s"]] for r in rows]
    t_first, t_last = trace_t[0], trace_t[-1]
    c.expect(
        abs(t_last - summary["sim_time_s"]) <= TIME_TOLERANCE_S,
        f"trace.csv ends at {t_last} s, summary.json's sim_time_s is {summary['sim_time_s']}",
    )

    rrd = run / "climb.rrd"
    store = RrdReader(rrd).stream().collect()
    # entity -> component -> is_static
    comps: dict[str, dict[str, bool]] = {}
    for cc in store.schema().component_columns():
        comps.setdefault(str(cc.entity_path), {})[cc.component] = cc.is_static
    # Every chunk, by entity: the static and the temporal ones apart.
    chunks: dict[str, list] = {}
    for ch in RrdReader(rrd).stream():
        chunks.setdefault(str(ch.entity_path), []).append(ch)

    def has(entity: str, component: str, static: bool | None = None) -> bool:
        s = comps.get(entity, {}).get(component)
        if s is None:
            c.fail(f"`{entity}` has no {component}")
            return False
        if static is not None and s != static:
            c.fail(f"`{entity}`'s {component} is {'static' if s else 'temporal'}, "
                   f"expected {'static' if static else 'temporal'}")
            return False
        return True

    def chunk_rows(entity: str, component: str) -> list[tuple[float | None, object]]:
        """(sim_time or None when static, value) of every row of `entity` holding `component`."""
        out = []
        for ch in chunks.get(entity, []):
            b = ch.to_record_batch()
            names = b.schema.names
            if component not in names:
                continue
            vals = b.column(names.index(component)).to_pylist()
            if TIMELINE in names:
                ts = ns_to_s(b.column(names.index(TIMELINE)))
            else:
                ts = [None] * len(vals)
            out += [(t, v) for t, v in zip(ts, vals) if v is not None]
        return out

    # --- World and wall (static).
    has("/world", "ViewCoordinates:xyz", static=True)
    has("/world/wall/board", "Boxes3D:half_sizes", static=True)
    hold_entities = sorted(e for e in comps if e.startswith("/world/wall/holds/"))
    hold_ids = {e.rsplit("/", 1)[1] for e in hold_entities}
    if "holds_seen" in summary:
        c.expect(
            len(hold_ids) == summary["holds_seen"],
            f"{len(hold_ids)} holds under world/wall/holds/, the scene has {summary['holds_seen']}",
        )
    hold_centre: dict[str, tuple[float, float, float]] = {}
    for e in hold_entities:
        h = e.rsplit("/", 1)[1]
        if not has(e, "LineStrips3D:strips", static=True):
            continue
        labels = [v for _, v in chunk_rows(e, "LineStrips3D:labels")]
        c.expect(labels == [[h]], f"`{e}` is labelled {labels}, expected [{h!r}]")
        strip = chunk_rows(e, "LineStrips3D:strips")[0][1][0]
        ring = strip[:-1]  # closed: the last point repeats the first
        hold_centre[h] = tuple(sum(p[k] for p in ring) / len(ring) for k in range(3))
    named = set(summary.get("holds_used", [])) | set(summary.get("final_grips", {}).values())
    named |= {e["hold"] for e in events if e.get("hold")}
    if plan is not None:
        named |= set(plan["route"])
    for h in sorted(named - hold_ids):
        c.fail(f"hold `{h}` (named by the run's files) missing under world/wall/holds/")

    # --- The robot: every URDF link posed each sample, its visuals logged once (static).
    link_entities = {e.split("/")[3] for e in comps if e.startswith("/world/robot/")}
    for name in sorted(set(links) - link_entities):
        c.fail(f"link `world/robot/{name}` missing")
    for name in sorted(link_entities - set(links)):
        c.fail(f"`world/robot/{name}` is not a link of {args.urdf.name}")
    n_visuals = 0
    for name, count in links.items():
        e = f"/world/robot/{name}"
        has(e, "Transform3D:translation", static=False)
        has(e, "Transform3D:quaternion", static=False)
        vis = sorted(v for v in comps if v.startswith(e + "/visual_"))
        c.expect(
            vis == [f"{e}/visual_{k}" for k in range(count)],
            f"`{e}` has visuals {vis}, the URDF {count}",
        )
        for v in vis:
            n_visuals += 1
            shapes = [s for s in SHAPE_COMPONENTS if s in comps[v]]
            c.expect(len(shapes) == 1, f"`{v}` has shape components {shapes}")
            temporal = [k for k, s in comps[v].items() if not s]
            c.expect(not temporal, f"`{v}` is not logged once: temporal {temporal}")
            has(v, "Transform3D:translation", static=True)
            if "Mesh3D:vertex_positions" in comps[v]:
                has(v, "Mesh3D:triangle_indices", static=True)
                has(v, "Mesh3D:vertex_normals", static=True)
                tris = chunk_rows(v, "Mesh3D:triangle_indices")
                c.expect(bool(tris) and len(tris[0][1]) > 0, f"`{v}`'s mesh has no triangles")

    # --- The series: exactly the trace's joints and limbs.
    for prefix, kids, want in (
        ("/joints/", set(JOINT_SERIES), set(joints)),
        ("/grips/", {"fx_n", "fy_n", "fz_n", "force_n"}, set(LIMBS)),
    ):
        got = {e[len(prefix):].split("/")[0] for e in comps if e.startswith(prefix)}
        got.discard("max_torque_fraction")
        for g in sorted(want - got):
            c.fail(f"`{prefix[1:]}{g}` missing")
        for g in sorted(got - want):
            c.fail(f"`{prefix[1:]}{g}` is not in trace.csv")
        for g in sorted(want):
            for k in sorted(kids):
                has(f"{prefix}{g}/{k}", "Scalars:scalars", static=False)
    for e in ("/joints/max_torque_fraction", "/cog/x_m", "/cog/y_m", "/cog/z_m"):
        has(e, "Scalars:scalars", static=False)
    has("/world/cog", "Points3D:positions", static=False)
    for g in LIMBS:
        has(f"/world/grips/{g}", "Arrows3D:vectors", static=False)

    # --- One dataframe of every per-sample entity on sim_time: one row per sample.
    # (`/world/robot/<link>` one by one: `/world/robot/**` would add the static visuals.)
    per_sample = ["/world/cog", "/world/grips/**", "/cog/**", "/joints/**", "/grips/**"]
    per_sample += [f"/world/robot/{name}" for name in links]
    table = store.reader(index=TIMELINE, contents=per_sample).to_arrow_table()
    names = table.column_names
    times = ns_to_s(table.column(TIMELINE))
    order = sorted(range(len(times)), key=lambda i: times[i])

    def series(entity: str, component: str) -> list | None:
        name = f"{entity}:{component}"
        if name not in names:
            c.fail(f"no dataframe column {name}")
            return None
        v = table.column(name).to_pylist()
        return [v[i] for i in order]

    times = [times[i] for i in order]
    if c.expect(len(times) == len(rows),
                f"{len(times)} samples on {TIMELINE} in the recording, {len(rows)} rows in trace.csv"):
        bad = [k for k, (t, r) in enumerate(zip(times, trace_t)) if abs(t - r) > TIME_TOLERANCE_S]
        c.expect(not bad, f"{len(bad)} sample times differ from trace.csv's, first at row "
                          f"{bad[:1] and bad[0]}: {bad and times[bad[0]]} s vs {bad and trace_t[bad[0]]} s")
    n = min(len(times), len(rows))
    worst: dict[str, float] = {}

    def compare(label: str, got: list | None, want: list[float], tol: float, rel: bool = False):
        if got is None:
            return
        d = 0.0
        missing = 0
        for g, w in zip(got[:n], want[:n]):
            if g is None or len(g) != 1:
                missing += 1
                continue
            e = abs(g[0] - w)
            if rel:
                e /= max(abs(w), 1.0)
            d = max(d, e) if not math.isnan(e) else math.inf
        worst[label] = max(worst.get(label, 0.0), d)
        c.expect(missing == 0, f"{label}: {missing} samples have no single value")
        c.expect(d <= tol, f"{label} differs from trace.csv by up to {d:.3e} (tolerance {tol:g})")

    for a in "xyz":
        compare(f"cog/{a}_m", series(f"/cog/{a}_m", "Scalars:scalars"),
                [r[col[f"cog_{a}_m"]] for r in rows], F64_TOLERANCE)
    for j in joints:
        for s, suffix in TRACE_SUFFIX.items():
            compare(f"joints/{j}/{s}", series(f"/joints/{j}/{s}", "Scalars:scalars"),
                    [r[col[f"{j}_{suffix}"]] for r in rows], F64_TOLERANCE)
    for g in LIMBS:
        f = [[r[col[f"{g}_f{a}_n"]] for a in "xyz"] for r in rows]
        for k, a in enumerate("xyz"):
            compare(f"grips/{g}/f{a}_n", series(f"/grips/{g}/f{a}_n", "Scalars:scalars"),
                    [v[k] for v in f], F64_TOLERANCE)
        compare(f"grips/{g}/force_n", series(f"/grips/{g}/force_n", "Scalars:scalars"),
                [math.hypot(*v) for v in f], NORM_REL_TOLERANCE, rel=True)

    # The CoG point (f32).
    pos = series("/world/cog", "Points3D:positions")
    if pos is not None:
        d = 0.0
        for k in range(n):
            p = pos[k]
            if not c.expect(p is not None and len(p) == 1, f"world/cog at row {k}: {p}"):
                break
            d = max(d, max(abs(p[0][a] - rows[k][col[f"cog_{x}_m"]]) for a, x in enumerate("xyz")))
        worst["world/cog"] = d
        c.expect(d <= F32_TOLERANCE_M, f"world/cog differs from trace.csv by up to {d:.3e} m")

    # Every link has a pose at every sample; the pelvis's is the trace's base pose.
    for name in sorted(links):
        tr = series(f"/world/robot/{name}", "Transform3D:translation")
        qu = series(f"/world/robot/{name}", "Transform3D:quaternion")
        if tr is None or qu is None:
            continue
        gaps = sum(1 for k in range(n) if not tr[k] or not qu[k])
        c.expect(gaps == 0, f"world/robot/{name} has no pose at {gaps} samples")
        if name == "pelvis" and gaps == 0:
            dt = dq = 0.0
            for k in range(n):
                r = rows[k]
                dt = max(dt, max(abs(tr[k][0][a] - r[col[f"base_{x}_m"]]) for a, x in enumerate("xyz")))
                want = rpy_quaternion(r[col["base_roll_rad"]], r[col["base_pitch_rad"]],
                                      r[col["base_yaw_rad"]])
                got = qu[k][0]
                sign = 1.0 if sum(g * w for g, w in zip(got, want)) >= 0 else -1.0
                dq = max(dq, max(abs(sign * g - w) for g, w in zip(got, want)))
            worst["pelvis translation"], worst["pelvis quaternion"] = dt, dq
            c.expect(dt <= F32_TOLERANCE_M, f"world/robot/pelvis translation differs from base_* by {dt:.3e} m")
            c.expect(dq <= QUAT_TOLERANCE, f"world/robot/pelvis rotation differs from base_roll/pitch/yaw by {dq:.3e}")

    # Grip arrows: one while the trace says the limb grips, none otherwise; at a hold; F × scale.
    for g in LIMBS:
        e = f"/world/grips/{g}"
        vec = series(e, "Arrows3D:vectors")
        org = series(e, "Arrows3D:origins")
        lab = series(e, "Arrows3D:labels")
        if vec is None or org is None or lab is None:
            continue
        wrong_count = wrong_vec = wrong_origin = wrong_label = 0
        for k in range(n):
            r = rows[k]
            active = r[col[f"{g}_active"]] == 1.0
            vk = vec[k] or []
            if len(vk) != (1 if active else 0) or len(org[k] or []) != len(vk) or len(lab[k] or []) != len(vk):
                wrong_count += 1
                continue
            if not active:
                continue
            f = [r[col[f"{g}_f{a}_n"]] for a in "xyz"]
            if max(abs(vk[0][a] - ARROW_M_PER_N * f[a]) for a in range(3)) > F32_TOLERANCE_M:
                wrong_vec += 1
            o = org[k][0]
            if not any(max(abs(o[a] - h[a]) for a in range(3)) <= F32_TOLERANCE_M
                       for h in hold_centre.values()):
                wrong_origin += 1
            try:
                ok = lab[k][0].endswith(" N") and abs(float(lab[k][0][:-2]) - math.hypot(*f)) <= LABEL_TOLERANCE_N
            except ValueError:
                ok = False
            wrong_label += not ok
        c.expect(wrong_count == 0, f"world/grips/{g}: {wrong_count} samples where the arrow count "
                                   "disagrees with trace.csv's {g}_active")
        c.expect(wrong_vec == 0, f"world/grips/{g}: {wrong_vec} arrows differ from force × {ARROW_M_PER_N} m/N")
        c.expect(wrong_origin == 0, f"world/grips/{g}: {wrong_origin} arrows start away from every hold")
        c.expect(wrong_label == 0, f"world/grips/{g}: {wrong_label} labels differ from |F| in N")

    # Torque fraction: the maximum series is the maximum of the joints', bounded by the summary's
    # (which is over every simulation step, the recording over the samples).
    fr = {j: series(f"/joints/{j}/torque_fraction", "Scalars:scalars") for j in joints}
    mx = series("/joints/max_torque_fraction", "Scalars:scalars")
    if mx is not None and all(v is not None for v in fr.values()):
        bad = 0
        for k in range(n):
            vals = [fr[j][k][0] for j in joints if fr[j][k]]
            if len(vals) != len(joints) or not mx[k] or min(vals) < 0.0 or mx[k][0] != max(vals):
                bad += 1
        c.expect(bad == 0, f"joints/*/torque_fraction: {bad} samples negative, missing or not "
                           "matching joints/max_torque_fraction")
        top = max((m[0] for m in mx if m), default=-1.0)
        c.expect(0.0 < top <= summary["max_torque_fraction"],
                 f"joints/max_torque_fraction peaks at {top}, summary.json's max_torque_fraction "
                 f"is {summary['max_torque_fraction']}")

    # --- Every temporal value lies within the run.
    all_t = [t for t in ns_to_s(store.reader(index=TIMELINE).to_arrow_table().column(TIMELINE))
             if t is not None]
    if c.expect(bool(all_t), "the time line is empty"):
        c.expect(
            abs(min(all_t) - t_first) <= TIME_TOLERANCE_S and abs(max(all_t) - t_last) <= TIME_TOLERANCE_S,
            f"the time line spans {min(all_t)}..{max(all_t)} s, the run {t_first}..{t_last} s",
        )

    # --- The CoG path: its pieces, in order, join into the CoG samples.
    path_entities = sorted(e for e in comps if e.startswith("/world/cog_path/"))
    pieces = math.ceil((t_last - t_first) / COG_PATH_SEGMENT_S - 1e-9)
    c.expect(len(path_entities) == pieces,
             f"{len(path_entities)} CoG path pieces, {pieces} expected for {t_last - t_first:.2f} s")
    joined: list[list[float]] = []
    ok = True
    for e in path_entities:
        got = chunk_rows(e, "LineStrips3D:strips")
        if not c.expect(len(got) == 1 and got[0][0] is not None and len(got[0][1]) == 1,
                        f"`{e}` is not one strip at one time: {len(got)} rows"):
            ok = False
            break
        t, strips = got[0]
        strip = strips[0]
        if joined:
            ok &= c.expect(strip[0] == joined[-1], f"`{e}` does not start where the previous piece ends")
            strip = strip[1:]
        joined += strip
        last = len(joined) - 1
        if last < len(rows):
            ok &= c.expect(abs(t - trace_t[last]) <= TIME_TOLERANCE_S,
                           f"`{e}` is logged at {t} s, its last point is the sample at {trace_t[last]} s")
    if ok:
        d = max((max(abs(p[a] - rows[k][col[f"cog_{x}_m"]]) for a, x in enumerate("xyz"))
                 for k, p in enumerate(joined[: len(rows)])), default=math.inf)
        c.expect(len(joined) == len(rows) and d <= F32_TOLERANCE_M,
                 f"the CoG path has {len(joined)} points (trace: {len(rows)}), off by up to {d:.3e} m")

    # --- The events, one text-log row each (counted in the chunks: events can share a time).
    def event_text(e: dict) -> str:
        t = e["kind"]
        if e.get("limb"):
            t += f" {e['limb']}"
        if e.get("hold"):
            t += f" {e['hold']}"
        if e.get("detail"):
            t += f" ({e['detail']})"
        return t

    logged = timed(chunk_rows("/events", "TextLog:text"))
    want_ev = timed((e["t_s"], [event_text(e)]) for e in events)
    c.expect(same_timed(logged, want_ev), f"{len(logged)} events logged, {len(want_ev)} in events.jsonl; "
                                          f"first difference: {first_difference(logged, want_ev)}")
    has("/events", "TextLog:level", static=False)

    # --- The plan: the route through its holds, the stances up to the run's end.
    n_stances = 0
    if plan is not None:
        if has("/world/plan/route", "LineStrips3D:strips", static=True):
            strip = chunk_rows("/world/plan/route", "LineStrips3D:strips")[0][1][0]
            want = [hold_centre.get(h) for h in plan["route"]]
            c.expect(
                len(strip) == len(want) and all(
                    w is not None and max(abs(p[a] - w[a]) for a in range(3)) <= F32_TOLERANCE_M
                    for p, w in zip(strip, want)),
                f"world/plan/route has {len(strip)} points, not the {len(want)} holds of {plan['route']}",
            )
        contact = (plan.get("contact") or {}).get("stances") or []
        stances = contact or plan["stances"]
        stances = [s for s in stances if s["t_s"] <= t_last + TIME_TOLERANCE_S]
        n_stances = len(stances)
        want_st = timed((s["t_s"], sorted(f"{l} {h}" for l, h in s["holds"].items())) for s in stances)
        got_st = timed((t, sorted(v)) for t, v in chunk_rows("/world/plan/stance", "Points3D:labels"))
        c.expect(same_timed(got_st, want_st), f"world/plan/stance: {len(got_st)} stances logged, plan.json "
                                              f"has {len(want_st)} by the run's end; first difference: "
                                              f"{first_difference(got_st, want_st)}")
        texts = timed((t, None) for t, _ in chunk_rows("/plan/stances", "TextLog:text"))
        c.expect(same_timed(texts, [(t, None) for t, _ in want_st]),
                 f"plan/stances: {len(texts)} texts, {len(want_st)} stances in plan.json")

    print(
        f"climb.rrd: {len(comps)} entities ({len(link_entities)} links, {n_visuals} visuals, "
        f"{len(hold_ids)} holds, {len(path_entities)} CoG path pieces), {len(times)} samples on "
        f"{TIMELINE} {times[:1] and times[0]}..{times[-1:] and times[-1]} s, {len(logged)} events, "
        f"{n_stances} stances; worst differences from trace.csv: "
        + ", ".join(f"{k} {v:.1e}" for k, v in sorted(worst.items()) if v > 0 or k.startswith("world"))
    )
    for f in c.failures:
        print(f"FAIL {f}", file=sys.stderr)
    return 1 if c.failures else 0


if __name__ == "__main__":
    sys.exit(main())
