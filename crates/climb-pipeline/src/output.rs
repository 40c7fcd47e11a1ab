//! The one writer of a run's files: `trace.csv`, `events.jsonl`, `summary.json` and `plan.json`
//! (one schema, also written by `climb plan`), each written to a temporary file and renamed.

use std::fmt::Write as _;
use std::path::Path;

use climb_model::Model;
use climb_robot::Limb;
use climb_sim::{SimEvent, SimState};
use serde::Serialize;

use crate::PipelineError;

/// Write `bytes` to `path` atomically: a temporary file beside it (its folder created), then a
/// rename, so an interrupted run never leaves a truncated file that looks complete.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), PipelineError> {
    let io = |source| PipelineError::Io {
        path: path.to_path_buf(),
        source,
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io)?;
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp{}", std::process::id()));
    std::fs::write(&tmp, bytes).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// Pretty JSON with a final newline.
pub fn pretty<T: Serialize>(v: &T) -> Result<String, PipelineError> {
    serde_json::to_string_pretty(v)
        .map(|s| s + "\n")
        .map_err(|e| PipelineError::Encode(e.to_string()))
}

/// The header of `trace.csv`.
pub fn trace_header(model: &Model) -> String {
    let mut h = String::from(
        "t_s,cog_x_m,cog_y_m,cog_z_m,base_x_m,base_y_m,base_z_m,base_roll_rad,base_pitch_rad,base_yaw_rad",
    );
    for j in model.dof_names() {
        write!(h, ",{j}_q_rad,{j}_set_rad,{j}_qd_rad_s,{j}_tau_nm").expect("string write");
    }
    for g in Limb::NAMES {
        write!(h, ",{g}_active,{g}_fx_n,{g}_fy_n,{g}_fz_n").expect("string write");
    }
    h.push('\n');
    h
}

/// One row of `trace.csv` (floats in Rust's shortest round-trip form, so equal states give
/// equal text).
pub fn trace_row(s: &SimState) -> String {
    let mut r = String::with_capacity(2048);
    let (roll, pitch, yaw) = s.world_from_root.rotation.euler_angles();
    let b = s.world_from_root.translation.vector;
    write!(
        r,
        "{},{},{},{},{},{},{},{},{},{}",
        s.t_s, s.cog.x, s.cog.y, s.cog.z, b.x, b.y, b.z, roll, pitch, yaw
    )
    .expect("string write");
    for d in 0..s.q.len() {
        write!(
            r,
            ",{},{},{},{}",
            s.q[d], s.setpoints[d], s.qd[d], s.torques_nm[d]
        )
        .expect("string write");
    }
    for g in &s.grips {
        write!(
            r,
            ",{},{},{},{}",
            g.active as u8, g.force_n[0], g.force_n[1], g.force_n[2]
        )
        .expect("string write");
    }
    r.push('\n');
    r
}

/// `trace.csv` of a run.
pub fn trace_csv(model: &Model, samples: &[SimState]) -> String {
    let mut t = trace_header(model);
    for s in samples {
        t.push_str(&trace_row(s));
    }
    t
}

/// `events.jsonl`: one JSON object a line.
pub fn events_jsonl(events: &[SimEvent]) -> Result<String, PipelineError> {
    let mut out = String::new();
    for e in events {
        out.push_str(&serde_json::to_string(e).map_err(|e| PipelineError::Encode(e.to_string()))?);
        out.push('\n');
    }
    Ok(out)
}

/// `plan.json` of a plan (the same schema from `climb plan` and `climb run`).
pub fn plan_json(plan: &climb_plan::Plan) -> Result<String, PipelineError> {
    pretty(plan)
}
