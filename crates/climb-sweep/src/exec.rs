//! Running a sweep: local worker threads pulling run indices, one folder per run, restart
//! that skips finished runs, shards, and merging shard folders into one table.

use crate::error::{FolderError, RunFailure, ShardError, SweepError, chain};
use crate::file::{Keep, Sweep};
use crate::point;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// The manifest of a results folder: which sweep, and which slice of it.
pub const MANIFEST: &str = "sweep.json";
/// The table of one row per run.
pub const TABLE: &str = "runs.csv";
/// Written into a run's folder when the run ended in an error (no `summary.json`).
pub const FAILURE: &str = "failure.json";

/// The I-th of N slices of a sweep: the runs whose index is I modulo N.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    /// Parse `I/N` (0 ≤ I < N).
    pub fn parse(s: &str) -> Result<Shard, SweepError> {
        let bad = || SweepError::from(ShardError::Argument(s.to_string()));
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index = i.trim().parse().map_err(|_| bad())?;
        let count = n.trim().parse().map_err(|_| bad())?;
        Shard::new(index, count).ok_or_else(bad)
    }

    fn new(index: u64, count: u64) -> Option<Shard> {
        (count >= 1 && index < count).then_some(Shard { index, count })
    }

    /// The shard from a scheduler's environment: Slurm job arrays (`SLURM_ARRAY_TASK_ID`,
    /// `SLURM_ARRAY_TASK_COUNT`, less `SLURM_ARRAY_TASK_MIN`), or Kubernetes Indexed Jobs
    /// (`JOB_COMPLETION_INDEX`, with the count in `CLIMB_SHARD_COUNT`, which the Job sets to
    /// its `completions`). `None` when neither is set.
    pub fn from_env(get: impl Fn(&str) -> Option<String>) -> Result<Option<Shard>, SweepError> {
        let num = |k: &str| -> Result<Option<u64>, SweepError> {
            match get(k) {
                None => Ok(None),
                Some(v) => v.trim().parse().map(Some).map_err(|_| {
                    SweepError::from(ShardError::NotANumber {
                        name: k.to_string(),
                        value: v.clone(),
                    })
                }),
            }
        };
        if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let count = num("SLURM_ARRAY_TASK_COUNT")?.ok_or(ShardError::NoCount {
                index: "SLURM_ARRAY_TASK_ID",
                count: "SLURM_ARRAY_TASK_COUNT",
            })?;
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let index = id.checked_sub(min).unwrap_or(u64::MAX);
            return Shard::new(index, count)
                .map(Some)
                .ok_or(ShardError::SlurmTask { id, min, count }.into());
        }
        if let Some(index) = num("JOB_COMPLETION_INDEX")? {
            let count = num("CLIMB_SHARD_COUNT")?.ok_or(ShardError::NoCount {
                index: "JOB_COMPLETION_INDEX",
                count: "CLIMB_SHARD_COUNT (the Job's completions)",
            })?;
            return Shard::new(index, count)
                .map(Some)
                .ok_or(ShardError::JobIndex { index, count }.into());
        }
        Ok(None)
    }
}

/// How to run a sweep.
#[derive(Debug, Clone)]
pub struct SweepOptions {
    /// The results folder.
    pub out_dir: PathBuf,
    /// Worker threads (at least 1).
    pub jobs: usize,
    /// Run only this slice.
    pub shard: Option<Shard>,
    /// Test hook: start no more than this many runs, as if the sweep were killed after them.
    pub stop_after: Option<u64>,
}

/// One row of `runs.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub index: u64,
    pub draw: u64,
    /// The parameters' values, in the sweep file's order.
    pub values: Vec<f64>,
    pub reached_top: bool,
    pub fell: bool,
    pub limb_moves: u64,
    pub max_torque_fraction: f64,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    /// Empty for a successful run; otherwise why it failed.
    pub failure: String,
}

impl Row {
    /// Whether the run reached its goal.
    pub fn success(&self) -> bool {
        self.failure.is_empty()
    }
}

/// What [`run_sweep`] did.
#[derive(Debug)]
pub struct Outcome {
    /// A row for every finished run of the slice, in index order.
    pub rows: Vec<Row>,
    /// Runs of the slice in all.
    pub total: u64,
    /// Runs made by this call.
    pub executed: u64,
    /// Runs found finished in the folder and skipped.
    pub skipped: u64,
}

#[derive(Serialize, Deserialize)]
struct Manifest {
    sweep: Sweep,
    shard: Option<Shard>,
}

#[derive(Serialize, Deserialize)]
struct FailureFile {
    failure: String,
    wall_time_s: f64,
}

/// The folder of run `index`.
pub fn run_dir(out_dir: &Path, index: u64) -> PathBuf {
    out_dir.join("runs").join(index.to_string())
}

/// The one call into the pipeline: a whole climb of `scene` into `out_dir`, frames and the
/// video only when everything is kept. (Kept alone so a change of the pipeline's signature touches one place.)
fn climb(scene: &Path, out_dir: &Path, keep_all: bool) -> Result<(), RunFailure> {
    let options = climb_pipeline::ClimbOptions {
        out_dir: out_dir.to_path_buf(),
        no_frames: !keep_all,
        no_video: !keep_all,
        ..Default::default()
    };
    let climb = climb_pipeline::run(scene, &options, &mut |_, _, _| {})
        .map_err(|e| RunFailure::Climb(Box::new(e)))?;
    match climb.outcome {
        // No plan: nothing was simulated and no summary written; the row carries the cause.
        climb_pipeline::Outcome::NoPlan(why) => Err(RunFailure::NoPlan(why)),
        _ => Ok(()),
    }
}

/// Make run `index`: its scene, the climb, and a failure file if it ended in an error.
fn run_one(sweep: &Sweep, out_dir: &Path, index: u64) -> Result<(), SweepError> {
    let dir = run_dir(out_dir, index);
    let _ = std::fs::remove_file(dir.join(FAILURE));
    let keep_all = sweep.outputs.keep == Keep::All || index < sweep.outputs.keep_first;
    let started = Instant::now();
    let scene_path = dir.join("scene.toml");
    let result = match point::scene_text(sweep, index, keep_all) {
        Err(e) => Err(RunFailure::Derive(e)),
        Ok(text) => {
            write_atomic(&scene_path, text.as_bytes())?;
            // A panic in a run is that run's failure, not the end of the sweep.
            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                climb(&scene_path, &dir, keep_all)
            }))
            .unwrap_or_else(|p| {
                let msg = p
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| p.downcast_ref::<String>().cloned())
                    .unwrap_or_default();
                Err(RunFailure::Panic(msg))
            })
        }
    };
    if !keep_all {
        // Summaries only: drop the large per-sample files.
        for f in ["trace.csv", "trajectory.json"] {
            let _ = std::fs::remove_file(dir.join(f));
        }
    }
    if let Err(failure) = result {
        let f = FailureFile {
            // The whole chain of causes, as `climb run` prints it.
            failure: one_line(&chain(&failure)),
            wall_time_s: started.elapsed().as_secs_f64(),
        };
        let json = serde_json::to_string_pretty(&f).unwrap_or_default();
        write_atomic(&dir.join(FAILURE), json.as_bytes())?;
    }
    Ok(())
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// A finished run's `summary.json`, typed; `None` when the folder has none.
fn read_summary(dir: &Path) -> Result<Option<climb_pipeline::SummaryFile>, SweepError> {
    let path = dir.join(climb_pipeline::SUMMARY_FILE);
    let text = match std::fs::read_to_string(&path) {
        Ok(text) => text,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(source) => return Err(SweepError::Read { path, source }),
    };
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|error| FolderError::NotASummary { path, error }.into())
}

/// The row of a finished run, from its folder; `None` when the run has not finished. A
/// `summary.json` that is not a climb's is an error.
pub fn read_row(sweep: &Sweep, out_dir: &Path, index: u64) -> Result<Option<Row>, SweepError> {
    let dir = run_dir(out_dir, index);
    let (_, draw) = point::point_and_draw(sweep, index);
    let mut row = Row {
        index,
        draw,
        values: point::values(sweep, index),
        reached_top: false,
        fell: false,
        limb_moves: 0,
        max_torque_fraction: 0.0,
        sim_time_s: 0.0,
        wall_time_s: 0.0,
        failure: String::new(),
    };
    if let Some(s) = read_summary(&dir)? {
        row.reached_top = s.climb.reached_top;
        row.fell = s.sim.fell;
        row.limb_moves = s.climb.limb_moves as u64;
        row.max_torque_fraction = s.sim.max_torque_fraction;
        row.sim_time_s = s.sim.sim_time_s;
        row.wall_time_s = s.climb.timings.total_s;
        row.failure = if row.fell {
            format!("fell: {}", s.sim.fall_reason.as_deref().unwrap_or("fall"))
        } else if s.climb.planned && !row.reached_top {
            "did not reach the top row".into()
        } else {
            String::new()
        };
        return Ok(Some(row));
    }
    let Ok(text) = std::fs::read_to_string(dir.join(FAILURE)) else {
        return Ok(None);
    };
    let Ok(f) = serde_json::from_str::<FailureFile>(&text) else {
        return Ok(None);
    };
    row.failure = f.failure;
    row.wall_time_s = f.wall_time_s;
    Ok(Some(row))
}

/// The rows of the finished runs among `indices`, in their order.
fn finished_rows(sweep: &Sweep, out_dir: &Path, indices: &[u64]) -> Result<Vec<Row>, SweepError> {
    let mut rows = Vec::new();
    for &i in indices {
        rows.extend(read_row(sweep, out_dir, i)?);
    }
    Ok(rows)
}

/// The indices of a slice of the sweep.
pub fn slice(sweep: &Sweep, shard: Option<Shard>) -> Vec<u64> {
    let (i, n) = shard.map(|s| (s.index, s.count)).unwrap_or((0, 1));
    (i..sweep.runs()).step_by(n as usize).collect()
}

/// Run a sweep (or one shard of it) into `options.out_dir`: `sweep.json` (the manifest),
/// `runs/<index>/` (`scene.toml`, `summary.json` or `failure.json`, …) and `runs.csv`.
/// Runs whose folder already holds a result are skipped, so a killed sweep restarted with the
/// same command finishes the rest. `progress(done, total)` is called from the workers.
pub fn run_sweep(
    sweep: &Sweep,
    options: &SweepOptions,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Outcome, SweepError> {
    let out = &options.out_dir;
    let manifest_path = out.join(MANIFEST);
    if let Ok(text) = std::fs::read_to_string(&manifest_path) {
        let m: Manifest =
            serde_json::from_str(&text).map_err(|error| FolderError::NotAManifest {
                path: manifest_path.clone(),
                error,
            })?;
        if !m.sweep.same_runs(sweep) || m.shard != options.shard {
            return Err(FolderError::OtherSweep {
                out: out.clone(),
                sweep: m.sweep.path,
            }
            .into());
        }
    }
    let manifest = Manifest {
        sweep: sweep.clone(),
        shard: options.shard,
    };
    let json = serde_json::to_string_pretty(&manifest).unwrap_or_default();
    write_atomic(&manifest_path, json.as_bytes())?;

    let all = slice(sweep, options.shard);
    let mut pending = Vec::new();
    for &i in &all {
        if read_row(sweep, out, i)?.is_none() {
            pending.push(i);
        }
    }
    let total = all.len() as u64;
    let skipped = total - pending.len() as u64;
    let limit = options
        .stop_after
        .unwrap_or(u64::MAX)
        .min(pending.len() as u64);
    let next = AtomicU64::new(0);
    let done = AtomicU64::new(skipped);
    progress(skipped, total);
    let errors = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..options.jobs.max(1) {
            s.spawn(|| {
                loop {
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    if k >= limit {
                        break;
                    }
                    if let Err(e) = run_one(sweep, out, pending[k as usize]) {
                        // A folder that cannot be written stops the sweep: nothing can be kept.
                        errors.lock().unwrap_or_else(|p| p.into_inner()).push(e);
                        next.store(limit, Ordering::SeqCst);
                        break;
                    }
                    progress(done.fetch_add(1, Ordering::SeqCst) + 1, total);
                }
            });
        }
    });
    if let Some(e) = errors
        .into_inner()
        .unwrap_or_else(|p| p.into_inner())
        .into_iter()
        .next()
    {
        return Err(e);
    }
    let rows = finished_rows(sweep, out, &all)?;
    write_atomic(&out.join(TABLE), csv(sweep, &rows).as_bytes())?;
    Ok(Outcome {
        rows,
        total,
        executed: limit,
        skipped,
    })
}

/// Read a results folder's manifest.
pub fn read_manifest(dir: &Path) -> Result<(Sweep, Option<Shard>), SweepError> {
    let path = dir.join(MANIFEST);
    let text = std::fs::read_to_string(&path).map_err(|source| SweepError::Read {
        path: path.clone(),
        source,
    })?;
    let m: Manifest =
        serde_json::from_str(&text).map_err(|error| FolderError::NotAManifest { path, error })?;
    Ok((m.sweep, m.shard))
}

/// Every finished run in a results folder, in index order.
pub fn read_rows(dir: &Path) -> Result<(Sweep, Vec<Row>), SweepError> {
    let (sweep, shard) = read_manifest(dir)?;
    let rows = finished_rows(&sweep, dir, &slice(&sweep, shard))?;
    Ok((sweep, rows))
}

/// What [`merge`] did.
#[derive(Debug)]
pub struct Merged {
    pub rows: Vec<Row>,
    /// Indices of the sweep with no finished run in any input folder.
    pub missing: Vec<u64>,
}

/// Merge the folders of shards (or partial runs) of one sweep into `out`: their run folders
/// are copied in (a run already finished in `out` is kept) and `runs.csv` is written for
/// every run found. Folders of different sweeps are refused.
pub fn merge(dirs: &[PathBuf], out: &Path) -> Result<Merged, SweepError> {
    let mut sweep: Option<Sweep> = None;
    for d in dirs {
        let (s, _) = read_manifest(d)?;
        match &sweep {
            None => sweep = Some(s),
            Some(first) if !first.same_runs(&s) => {
                return Err(FolderError::MergeMismatch {
                    dir: d.clone(),
                    first: dirs[0].clone(),
                }
                .into());
            }
            Some(_) => {}
        }
    }
    let sweep = sweep.ok_or(FolderError::NothingToMerge)?;
    let out_canon = std::fs::canonicalize(out).ok();
    for d in dirs {
        if out_canon.is_some() && std::fs::canonicalize(d).ok() == out_canon {
            continue;
        }
        let (_, shard) = read_manifest(d)?;
        for i in slice(&sweep, shard) {
            if read_row(&sweep, d, i)?.is_none() || read_row(&sweep, out, i)?.is_some() {
                continue;
            }
            let to = run_dir(out, i);
            let tmp = out.join("runs").join(format!(".{i}.merging"));
            let _ = std::fs::remove_dir_all(&tmp);
            copy_dir(&run_dir(d, i), &tmp)?;
            let _ = std::fs::remove_dir_all(&to);
            std::fs::rename(&tmp, &to).map_err(|source| SweepError::Write {
                path: to.clone(),
                source,
            })?;
        }
    }
    let manifest = Manifest {
        sweep: sweep.clone(),
        shard: None,
    };
    let json = serde_json::to_string_pretty(&manifest).unwrap_or_default();
    write_atomic(&out.join(MANIFEST), json.as_bytes())?;
    let mut rows = Vec::new();
    let mut missing = Vec::new();
    for i in 0..sweep.runs() {
        match read_row(&sweep, out, i)? {
            Some(r) => rows.push(r),
            None => missing.push(i),
        }
    }
    write_atomic(&out.join(TABLE), csv(&sweep, &rows).as_bytes())?;
    Ok(Merged { rows, missing })
}

fn copy_dir(from: &Path, to: &Path) -> Result<(), SweepError> {
    let w = |source| SweepError::Write {
        path: to.to_path_buf(),
        source,
    };
    std::fs::create_dir_all(to).map_err(w)?;
    let entries = std::fs::read_dir(from).map_err(|source| SweepError::Read {
        path: from.to_path_buf(),
        source,
    })?;
    for e in entries {
        let e = e.map_err(|source| SweepError::Read {
            path: from.to_path_buf(),
            source,
        })?;
        let target = to.join(e.file_name());
        if e.path().is_dir() {
            copy_dir(&e.path(), &target)?;
        } else {
            std::fs::copy(e.path(), &target).map_err(|source| SweepError::Write {
                path: target.clone(),
                source,
            })?;
        }
    }
    Ok(())
}

/// The columns of `runs.csv`: index and draw, one per parameter, then the results.
pub fn csv_header(sweep: &Sweep) -> Vec<String> {
    let mut h = vec!["index".to_string(), "draw".to_string()];
    h.extend(sweep.parameters.iter().map(|p| p.name.clone()));
    for c in [
        "reached_top",
        "fell",
        "limb_moves",
        "max_torque_fraction",
        "sim_time_s",
        "wall_time_s",
        "failure",
    ] {
        h.push(c.to_string());
    }
    h
}

/// `runs.csv` text for these rows.
pub fn csv(sweep: &Sweep, rows: &[Row]) -> String {
    let mut s = csv_header(sweep).join(",");
    s.push('\n');
    for r in rows {
        let mut cells = vec![r.index.to_string(), r.draw.to_string()];
        cells.extend(r.values.iter().map(|v| v.to_string()));
        cells.push(r.reached_top.to_string());
        cells.push(r.fell.to_string());
        cells.push(r.limb_moves.to_string());
        cells.push(format!("{:.6}", r.max_torque_fraction));
        cells.push(format!("{:.3}", r.sim_time_s));
        cells.push(format!("{:.3}", r.wall_time_s));
        cells.push(csv_cell(&r.failure));
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    s
}

fn csv_cell(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Write `bytes` to `path` atomically (the pipeline's temp-file-and-rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SweepError> {
    climb_pipeline::write_atomic(path, bytes).map_err(|e| match e {
        climb_pipeline::PipelineError::Io { path, source } => SweepError::Write { path, source },
        other => FolderError::Write(Box::new(other)).into(),
    })
}
