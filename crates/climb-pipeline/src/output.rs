//! The one writer of a run's files: `trace.csv`, `events.jsonl`, `summary.json` and `plan.json`
//! (one schema, also written by `climb plan`), each written to a temporary file and renamed.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use climb_model::Model;
use climb_robot::LimbNames;
use climb_sim::{SimEvent, SimState};
use serde::Serialize;

use crate::{EncodeError, PipelineError, Replan};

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
    let s = serde_json::to_string_pretty(v).map_err(EncodeError::from)?;
    Ok(s + "\n")
}

/// The header of `trace.csv`; with `sensors`, the sensor columns follow the simulator's (see
/// [`trace_values`]). Limb columns take the limb names in force ([`LimbNames::scope`]).
pub fn trace_header(model: &Model, sensors: bool) -> String {
    let limbs = LimbNames::current();
    let mut h = String::from(
        "t_s,cog_x_m,cog_y_m,cog_z_m,base_x_m,base_y_m,base_z_m,base_roll_rad,base_pitch_rad,base_yaw_rad",
    );
    for j in model.dof_names() {
        write!(h, ",{j}_q_rad,{j}_set_rad,{j}_qd_rad_s,{j}_tau_nm").expect("string write");
    }
    for g in limbs.all() {
        write!(h, ",{g}_active,{g}_fx_n,{g}_fy_n,{g}_fz_n").expect("string write");
    }
    if sensors {
        for j in model.dof_names() {
            write!(h, ",{j}_enc_rad").expect("string write");
        }
        for g in limbs.all() {
            for a in ["fx_n", "fy_n", "fz_n", "tx_nm", "ty_nm", "tz_nm"] {
                write!(h, ",{g}_ft_{a}").expect("string write");
            }
        }
        h.push_str(",imu_qw,imu_qx,imu_qy,imu_qz,imu_wx_rad_s,imu_wy_rad_s,imu_wz_rad_s");
        h.push_str(",imu_ax_m_s2,imu_ay_m_s2,imu_az_m_s2");
    }
    h.push('\n');
    h
}

/// One sample's values in `trace.csv`'s column order: time, CoG, base pose, per joint (q,
/// setpoint, q̇, τ), per limb (active as 0/1, the hold's force, world); then, when the sample
/// has sensor readings, per joint its encoder angle, per limb its force/torque sensor (N, N·m,
/// engagement-link frame), and the IMU (orientation quaternion w x y z, rate, specific force).
pub fn trace_values(s: &SimState) -> Vec<f64> {
    let (roll, pitch, yaw) = s.world_from_root.rotation.euler_angles();
    let b = s.world_from_root.translation.vector;
    let mut v = vec![
        s.t_s, s.cog.x, s.cog.y, s.cog.z, b.x, b.y, b.z, roll, pitch, yaw,
    ];
    for d in 0..s.q.len() {
        v.extend([s.q[d], s.setpoints[d], s.qd[d], s.torques_nm[d]]);
    }
    for g in &s.grips {
        v.push(if g.active { 1.0 } else { 0.0 });
        v.extend(g.force_n);
    }
    if let Some(r) = &s.sensors {
        v.extend(&r.encoders_rad);
        for k in 0..4 {
            v.extend(r.limb_force_n[k]);
            v.extend(r.limb_torque_nm[k]);
        }
        let q = r.imu_orientation.quaternion();
        v.extend([q.w, q.i, q.j, q.k]);
        v.extend(r.imu_rate_rad_s);
        v.extend(r.imu_accel_m_s2);
    }
    v
}

/// One row of `trace.csv` (floats in Rust's shortest round-trip form, so equal states give
/// equal text).
pub fn trace_row(s: &SimState) -> String {
    let mut r = String::with_capacity(2048);
    for (i, x) in trace_values(s).iter().enumerate() {
        if i > 0 {
            r.push(',');
        }
        write!(r, "{x}").expect("string write");
    }
    r.push('\n');
    r
}

/// `trace.csv` of a run (with sensor columns when its samples have readings).
pub fn trace_csv(model: &Model, samples: &[SimState]) -> String {
    let sensors = samples.first().is_some_and(|s| s.sensors.is_some());
    let mut t = trace_header(model, sensors);
    for s in samples {
        t.push_str(&trace_row(s));
    }
    t
}

/// `events.jsonl`: one JSON object a line.
pub fn events_jsonl(events: &[SimEvent]) -> Result<String, PipelineError> {
    let mut out = String::new();
    for e in events {
        out.push_str(&serde_json::to_string(e).map_err(EncodeError::from)?);
        out.push('\n');
    }
    Ok(out)
}

/// `plan.json` of a plan (the same schema from `climb plan` and `climb run`).
pub fn plan_json(plan: &climb_plan::Plan) -> Result<String, PipelineError> {
    pretty(plan)
}

/// `plan.json` of a climb: [`plan_json`] of its plan, and after re-plans the plan's fields
/// followed by `replans`, every re-plan replayed in order ([`Replan`]).
pub fn executed_plan_json(
    plan: &climb_plan::Plan,
    replans: &[Replan],
) -> Result<String, PipelineError> {
    /// The plan and the re-plans that took over from it.
    #[derive(Serialize)]
    struct Executed<'a> {
        #[serde(flatten)]
        plan: &'a climb_plan::Plan,
        replans: &'a [Replan],
    }
    if replans.is_empty() {
        return plan_json(plan);
    }
    pretty(&Executed { plan, replans })
}

// ---------------------------------------------------------------------------------------------
// Run folders: a run never mixes with an earlier one.
// ---------------------------------------------------------------------------------------------

/// The marker (and manifest) of a climb run folder: a JSON object whose `files` lists every
/// file the run wrote, relative to the folder. Only files a marker lists (or, for folders
/// written before markers existed, the fixed output names) are ever removed from a run folder.
pub const RUN_MARKER: &str = ".climb-run";

/// The marker inside a staging folder (a folder is only removed recursively as a stale
/// staging folder when it carries this file).
pub const STAGING_MARKER: &str = ".climb-staging";

/// Stale temporaries of another host (on a shared file system, where its pids cannot be
/// checked) or of a live pid on this host (a reused pid) are removed only once they are this
/// old, s. A day: longer than any single run writes into one staging folder without touching
/// it (each file written refreshes nothing, but the longest runs measured take minutes).
pub const STALE_AGE_S: u64 = 24 * 3600;

/// The names `climb run` writes into a run folder (besides `frames/`): a folder with no marker
/// and none of these is not a run, and may be used (its other files are left alone).
pub const OUTPUT_NAMES: &[&str] = &[
    "summary.json",
    "trace.csv",
    "events.jsonl",
    "cog.png",
    "plan.json",
    "trajectory.json",
    "climb.mp4",
    "climb.rrd",
    RUN_MARKER,
];

/// The folder of run outputs: `frames/`.
const FRAMES_DIR: &str = "frames";

/// A run's output folder while the run writes it: every output goes into a fresh hidden
/// staging folder beside the target (`.NAME.climb-staging-HOST-PID`, same file system), and
/// [`RunDir::commit`] moves them in: the target's `summary.json` is removed first, the earlier
/// run's files (those its marker lists) next, then the new files are renamed in with
/// `summary.json` last. At every moment the target holds one complete run or no
/// `summary.json`. Dropped without a commit (an error, an interrupt), the staging folder is
/// removed and the target is untouched; a killed process leaves the staging folder for the
/// next run beside it to remove ([`remove_stale`]).
///
/// The target may be missing, empty, an earlier climb run (a [`RUN_MARKER`], or a
/// `summary.json` of a run from before markers), or a folder holding none of the
/// [`OUTPUT_NAMES`] (its files are kept: a sweep's `scene.toml`). Anything else is refused with
/// [`PipelineError::NotARunFolder`]: a folder that is not a climb output is never emptied.
#[derive(Debug)]
pub struct RunDir {
    target: PathBuf,
    staging: PathBuf,
    committed: bool,
}

/// The file names a run marker lists.
#[derive(Debug, Default, Serialize, serde::Deserialize)]
struct Manifest {
    files: Vec<String>,
}

impl RunDir {
    /// Check `target`, remove stale temporaries beside and inside it, and make a fresh staging
    /// folder for the run's outputs.
    pub fn begin(target: &Path) -> Result<RunDir, PipelineError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| PipelineError::Io { path, source }
        };
        // `.` or `..`: the folder it names, so its staging folder can sit beside it.
        let named;
        let target = if target.file_name().is_none() {
            named = std::fs::canonicalize(target).unwrap_or_else(|_| target.to_path_buf());
            named.as_path()
        } else {
            target
        };
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .filter(|n| !n.is_empty() && n != "." && n != "..")
            .ok_or_else(|| PipelineError::NotARunFolder {
                path: target.to_path_buf(),
                why: "name a folder (not `.`, `..` or `/`) for the outputs".into(),
            })?;
        let parent = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent).map_err(io(&parent))?;
        remove_stale(&parent);
        match std::fs::metadata(target) {
            Ok(m) if !m.is_dir() => {
                return Err(PipelineError::NotARunFolder {
                    path: target.to_path_buf(),
                    why: "is a file, not a folder".into(),
                });
            }
            Ok(_) => {
                previous_run_files(target)?;
                remove_stale(target);
                remove_stale(&target.join(FRAMES_DIR));
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(io(target)(e)),
        }
        let staging = parent.join(format!(
            ".{name}.climb-staging-{}-{}",
            host_name(),
            std::process::id()
        ));
        if staging.exists() {
            // Left by an earlier RunDir of this process (a sweep's retry): ours to replace.
            std::fs::remove_dir_all(&staging).map_err(io(&staging))?;
        }
        std::fs::create_dir(&staging).map_err(io(&staging))?;
        std::fs::write(
            staging.join(STAGING_MARKER),
            target.to_string_lossy().as_bytes(),
        )
        .map_err(io(&staging))?;
        Ok(RunDir {
            target: target.to_path_buf(),
            staging,
            committed: false,
        })
    }

    /// The folder the run writes into.
    pub fn staging(&self) -> &Path {
        &self.staging
    }

    /// The folder the outputs end up in.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Move the staged outputs into the target (see [`RunDir`] for the order) and remove the
    /// staging folder. Returns the files moved, relative to the target.
    pub fn commit(mut self) -> Result<Vec<String>, PipelineError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| PipelineError::Io { path, source }
        };
        let mut new_files = Vec::new();
        list_files(&self.staging, Path::new(""), &mut new_files).map_err(io(&self.staging))?;
        new_files.retain(|f| f != STAGING_MARKER && f != RUN_MARKER);
        new_files.sort();
        std::fs::create_dir_all(&self.target).map_err(io(&self.target))?;
        let old_files = previous_run_files(&self.target)?;
        // A file that is not the earlier run's but has a new output's name: never overwrite it.
        if let Some(f) = new_files
            .iter()
            .find(|f| !old_files.contains(f) && self.target.join(f).exists())
        {
            return Err(PipelineError::NotARunFolder {
                path: self.target.clone(),
                why: format!("holds `{f}`, which is not a climb output; move it away"),
            });
        }
        // 1. The earlier run stops looking complete.
        remove_if_present(&self.target.join("summary.json"))?;
        // 2. The marker covers every run file the folder may hold from now on.
        let mut all: Vec<String> = old_files.iter().chain(&new_files).cloned().collect();
        all.sort();
        all.dedup();
        write_marker(&self.target, all)?;
        // 3. The earlier run's files that the new run does not replace.
        for f in old_files.iter().filter(|f| !new_files.contains(f)) {
            remove_if_present(&self.target.join(f))?;
        }
        let frames = self.target.join(FRAMES_DIR);
        if frames.is_dir() && !new_files.iter().any(|f| f.starts_with("frames/")) {
            // Removed only when empty: a folder of someone else's files stays.
            let _ = std::fs::remove_dir(&frames);
        }
        // 4. The new files, summary.json last, the exact marker just before it.
        for f in new_files.iter().filter(|f| *f != "summary.json") {
            let to = self.target.join(f);
            if let Some(dir) = to.parent() {
                std::fs::create_dir_all(dir).map_err(io(dir))?;
            }
            std::fs::rename(self.staging.join(f), &to).map_err(io(&to))?;
        }
        write_marker(&self.target, new_files.clone())?;
        if new_files.iter().any(|f| f == "summary.json") {
            let to = self.target.join("summary.json");
            std::fs::rename(self.staging.join("summary.json"), &to).map_err(io(&to))?;
        }
        self.committed = true;
        std::fs::remove_dir_all(&self.staging).map_err(io(&self.staging))?;
        Ok(new_files)
    }
}

impl Drop for RunDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.staging);
        }
    }
}

fn remove_if_present(path: &Path) -> Result<(), PipelineError> {
    match std::fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(PipelineError::Io {
            path: path.to_path_buf(),
            source: e,
        }),
        _ => Ok(()),
    }
}

fn write_marker(dir: &Path, files: Vec<String>) -> Result<(), PipelineError> {
    write_atomic(
        &dir.join(RUN_MARKER),
        pretty(&Manifest { files })?.as_bytes(),
    )
}

/// Every file under `dir` (recursively), as `prefix/name` with `/` separators.
fn list_files(dir: &Path, prefix: &Path, out: &mut Vec<String>) -> std::io::Result<()> {
    for e in std::fs::read_dir(dir)? {
        let e = e?;
        let rel = prefix.join(e.file_name());
        if e.file_type()?.is_dir() {
            list_files(&e.path(), &rel, out)?;
        } else {
            out.push(rel.to_string_lossy().replace('\\', "/"));
        }
    }
    Ok(())
}

/// The files of the earlier run in `dir` that a new run replaces: those its marker lists, or
/// for a run from before markers (a `summary.json` with the simulator's fields) the fixed
/// output names and `frames/frame_*.png`. A folder that holds none of the output names gives
/// an empty list; one that holds some of them but is not a run is refused.
fn previous_run_files(dir: &Path) -> Result<Vec<String>, PipelineError> {
    let not_run = |why: String| PipelineError::NotARunFolder {
        path: dir.to_path_buf(),
        why,
    };
    let marker = dir.join(RUN_MARKER);
    if marker.exists() {
        let text = read_small(&marker).and_then(|b| String::from_utf8(b).ok());
        let m: Option<Manifest> = text.and_then(|t| serde_json::from_str(&t).ok());
        let Some(m) = m else {
            return Err(not_run(format!(
                "its `{RUN_MARKER}` is not a climb run marker (a JSON object with `files`)"
            )));
        };
        // Only plain relative names inside the folder: a marker cannot point elsewhere.
        let files = m
            .files
            .into_iter()
            .filter(|f| {
                let p = Path::new(f);
                p.is_relative()
                    && p.components()
                        .all(|c| matches!(c, std::path::Component::Normal(_)))
            })
            .collect();
        return Ok(files);
    }
    let summary = dir.join("summary.json");
    if summary.exists() {
        let legacy = read_small(&summary)
            .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
            .is_some_and(|v| {
                ["sim_time_s", "steps", "dt_s"]
                    .iter()
                    .all(|k| v.get(k).is_some())
            });
        if !legacy {
            return Err(not_run(
                "holds a `summary.json` that is not a climb run's; choose another folder".into(),
            ));
        }
        let mut files: Vec<String> = OUTPUT_NAMES
            .iter()
            .filter(|n| dir.join(n).exists())
            .map(|n| n.to_string())
            .collect();
        if let Ok(rd) = std::fs::read_dir(dir.join(FRAMES_DIR)) {
            for e in rd.flatten() {
                let n = e.file_name().to_string_lossy().into_owned();
                if n.starts_with("frame_") && n.ends_with(".png") {
                    files.push(format!("{FRAMES_DIR}/{n}"));
                }
            }
        }
        return Ok(files);
    }
    if let Some(n) = OUTPUT_NAMES.iter().find(|n| dir.join(n).exists()) {
        return Err(not_run(format!(
            "holds `{n}` but is not a climb run (no `{RUN_MARKER}`, no run summary): \
             choose another folder or move its files away"
        )));
    }
    Ok(Vec::new())
}

/// Largest run marker or legacy summary read to recognise a run folder, bytes (a marker of
/// 100,000 frames is about 4 MB).
const MARKER_MAX_BYTES: u64 = 64 << 20;

/// A regular file of at most [`MARKER_MAX_BYTES`], or `None`.
fn read_small(path: &Path) -> Option<Vec<u8>> {
    let m = std::fs::metadata(path).ok()?;
    (m.is_file() && m.len() <= MARKER_MAX_BYTES)
        .then(|| std::fs::read(path).ok())
        .flatten()
}

/// This machine's name, for staging folder names on shared file systems.
fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|s| {
            s.trim()
                .chars()
                .filter(|c| c.is_ascii_alphanumeric() || *c == '.')
                .collect::<String>()
        })
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "localhost".into())
}

/// Whether process `pid` is alive on this machine. Without `/proc` (not Linux) every pid
/// counts as alive, so only the age rule removes temporaries.
fn pid_alive(pid: u32) -> bool {
    if !Path::new("/proc/self").exists() {
        return true;
    }
    if pid == std::process::id() {
        return true;
    }
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        // A zombie (`Z`: dead, not yet reaped) holds nothing open.
        Ok(stat) => !stat
            .rsplit_once(')')
            .is_some_and(|(_, rest)| rest.trim_start().starts_with('Z')),
        Err(_) => false,
    }
}

/// What a hidden name in a folder is, when it is a temporary of ours.
#[derive(Debug, PartialEq)]
enum Temporary {
    /// `.NAME.tmpPID`: a file [`write_atomic`] was writing.
    File { pid: u32 },
    /// `.NAME.climb-staging-HOST-PID`: a run's staging folder.
    Staging { host: String, pid: u32 },
}

fn parse_temporary(name: &str) -> Option<Temporary> {
    if !name.starts_with('.') {
        return None;
    }
    if let Some((_, rest)) = name.rsplit_once(".climb-staging-") {
        let (host, pid) = rest.rsplit_once('-')?;
        return Some(Temporary::Staging {
            host: host.to_string(),
            pid: pid.parse().ok()?,
        });
    }
    let (_, pid) = name.rsplit_once(".tmp")?;
    Some(Temporary::File {
        pid: pid.parse().ok()?,
    })
}

/// Remove the stale temporaries in `dir` (not recursively): `.NAME.tmpPID` files and
/// `.NAME.climb-staging-HOST-PID` folders whose process is dead (this host) or that are older
/// than [`STALE_AGE_S`] (another host, or a reused pid). A staging folder is removed only when
/// it carries [`STAGING_MARKER`] or is empty. Returns how many were removed; errors are
/// ignored (a temporary that cannot be removed is left for the next run).
pub fn remove_stale(dir: &Path) -> usize {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return 0;
    };
    let me = host_name();
    let mut removed = 0;
    for e in rd.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(t) = parse_temporary(&name) else {
            continue;
        };
        let Ok(meta) = e.metadata() else { continue };
        let old = meta
            .modified()
            .ok()
            .and_then(|m| m.elapsed().ok())
            .is_some_and(|a| a.as_secs() > STALE_AGE_S);
        let path = e.path();
        let ok = match t {
            Temporary::File { pid } if meta.is_file() => {
                (old || !pid_alive(pid)) && std::fs::remove_file(&path).is_ok()
            }
            Temporary::Staging { host, pid } if meta.is_dir() => {
                let stale = old || (host == me && !pid_alive(pid));
                stale
                    && if path.join(STAGING_MARKER).is_file() {
                        std::fs::remove_dir_all(&path).is_ok()
                    } else {
                        std::fs::remove_dir(&path).is_ok()
                    }
            }
            _ => false,
        };
        removed += ok as usize;
    }
    removed
}

/// `Err(Interrupted)` once `cancel` is set: the render and video loops call it each frame.
pub fn check_cancel(cancel: Option<&climb_sim::CancelFlag>, t_s: f64) -> Result<(), PipelineError> {
    if climb_sim::cancelled(cancel) {
        Err(climb_sim::SimError::Interrupted { t_s }.into())
    } else {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temporaries_are_recognised_by_name_only() {
        assert_eq!(
            parse_temporary(".trace.csv.tmp1234"),
            Some(Temporary::File { pid: 1234 })
        );
        assert_eq!(
            parse_temporary(".out.climb-staging-node-1.lan-77"),
            Some(Temporary::Staging {
                host: "node-1.lan".into(),
                pid: 77
            })
        );
        assert_eq!(parse_temporary("trace.csv.tmp1234"), None);
        assert_eq!(parse_temporary(".trace.csv.tmpx"), None);
        assert_eq!(parse_temporary(".hidden"), None);
    }

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("climb_output_{name}_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn stage(dir: &RunDir, files: &[&str]) {
        for f in files {
            write_atomic(&dir.staging().join(f), f.as_bytes()).unwrap();
        }
    }

    #[test]
    fn a_commit_replaces_the_earlier_run_and_keeps_other_files() {
        let d = scratch("commit");
        let out = d.join("run");
        let first = RunDir::begin(&out).unwrap();
        stage(
            &first,
            &[
                "summary.json",
                "trace.csv",
                "frames/frame_0000.png",
                "plan.json",
            ],
        );
        first.commit().unwrap();
        std::fs::write(out.join("frames/mine.txt"), "mine").unwrap();
        let second = RunDir::begin(&out).unwrap();
        // Until the commit the earlier run is whole.
        stage(&second, &["summary.json", "trace.csv"]);
        assert!(out.join("plan.json").exists());
        let moved = second.commit().unwrap();
        assert_eq!(moved, ["summary.json", "trace.csv"]);
        assert_eq!(
            std::fs::read_to_string(out.join("trace.csv")).unwrap(),
            "trace.csv"
        );
        assert!(!out.join("plan.json").exists());
        assert!(!out.join("frames/frame_0000.png").exists());
        assert!(out.join("frames/mine.txt").exists(), "not the run's: kept");
        let hidden: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
            .collect();
        assert!(hidden.is_empty(), "the staging folder is gone");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn an_uncommitted_run_leaves_nothing_and_a_foreign_file_is_never_overwritten() {
        let d = scratch("drop");
        let out = d.join("run");
        {
            let r = RunDir::begin(&out).unwrap();
            stage(&r, &["summary.json"]);
        }
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 0);
        // A folder of someone else's (no output names) may take a run, but a file of theirs
        // under a name the run writes is not replaced.
        std::fs::create_dir_all(out.join("frames")).unwrap();
        std::fs::write(out.join("frames/frame_0000.png"), "theirs").unwrap();
        let r = RunDir::begin(&out).unwrap();
        stage(&r, &["summary.json", "frames/frame_0000.png"]);
        assert!(matches!(
            r.commit(),
            Err(PipelineError::NotARunFolder { .. })
        ));
        assert_eq!(
            std::fs::read_to_string(out.join("frames/frame_0000.png")).unwrap(),
            "theirs"
        );
        assert!(!out.join("summary.json").exists());
        std::fs::remove_dir_all(&d).unwrap();
    }
}
