//! The scene driver: replays a trajectory (or holds the start pose), executes its grip and
//! release events, detects falls, samples the trace, and writes the three outputs.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use climb_model::Model;
use climb_scene::trajectory::{EventKind, Trajectory};
use climb_scene::{LIMBS, Scene};

use crate::error::SimError;
use crate::sim::{Sim, SimEvent, SimOptions, SimState};

/// Before a release, the limb's share of the weight in the gravity compensation ramps from 1
/// to 0 over this time, s; after a grip it ramps back up over the same time. Set to a quarter
/// of the dissertation-style 2 s limb move so the body is unloaded well before release.
pub const LOAD_RAMP_S: f64 = 0.5;
/// A fall: the centre of gravity this far below the lowest held hold, m (the CoG of the
/// hanging robot is never more than about 0.25 m below its hands).
pub const FALL_DROP_M: f64 = 0.30;
/// A fall: fewer grips than this hold the robot.
pub const MIN_GRIPS: usize = 2;

/// Options of a run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Trajectory to replay instead of the scene's own.
    pub trajectory: Option<PathBuf>,
    /// Simulated duration; `None`: the scene's, extended to the trajectory's end.
    pub duration_s: Option<f64>,
    /// Options passed to the simulator.
    pub sim: SimOptions,
}

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Summary {
    pub scene: String,
    pub sim_time_s: f64,
    pub steps: u64,
    pub dt_s: f64,
    pub substeps: usize,
    pub wall_time_s: f64,
    /// Wall time per simulated second, ms.
    pub ms_per_sim_s: f64,
    pub fell: bool,
    /// Why the run ended early, if it did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fall_reason: Option<String>,
    /// Largest |setpoint − position| over all joints and samples, rad.
    pub max_tracking_error_rad: f64,
    /// Largest |commanded torque| / available torque at the joint's speed.
    pub max_torque_fraction: f64,
    /// Largest CoG distance from its start, m.
    pub max_cog_drift_m: f64,
    /// Grips holding at the end, limb → hold.
    pub final_grips: std::collections::BTreeMap<String, String>,
    pub events: usize,
}

/// Everything a run produced, in memory.
#[derive(Debug, Clone)]
pub struct RunOutput {
    pub trace_csv: String,
    pub events_jsonl: String,
    pub summary: Summary,
    /// Every sampled state (the rows of the trace).
    pub samples: Vec<SimState>,
    pub events: Vec<SimEvent>,
}

impl RunOutput {
    /// Write `trace.csv`, `events.jsonl` and `summary.json` into `dir`, each to a temporary
    /// file first and then renamed, so an interrupted run leaves no truncated file. The
    /// summary is written last: its presence means the other two are complete.
    pub fn write(&self, dir: &Path) -> Result<(), SimError> {
        std::fs::create_dir_all(dir).map_err(|source| SimError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        let summary =
            serde_json::to_string_pretty(&self.summary).expect("summary serialises") + "\n";
        let _ = std::fs::remove_file(dir.join("summary.json"));
        write_atomic(&dir.join("trace.csv"), self.trace_csv.as_bytes())?;
        write_atomic(&dir.join("events.jsonl"), self.events_jsonl.as_bytes())?;
        write_atomic(&dir.join("summary.json"), summary.as_bytes())
    }
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SimError> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp{}", std::process::id()));
    std::fs::write(&tmp, bytes).map_err(|source| SimError::Io {
        path: tmp.clone(),
        source,
    })?;
    std::fs::rename(&tmp, path).map_err(|source| SimError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Trajectory joints mapped onto the model's `q` indices.
struct Replay {
    traj: Trajectory,
    dofs: Vec<usize>,
}

/// A joints-only trajectory as CSV (see [`Trajectory::from_csv_str_at`], where the parser
/// lives now).
pub fn trajectory_from_csv(text: &str, path: &Path) -> Result<Trajectory, SimError> {
    Ok(Trajectory::from_csv_str_at(text, path)?)
}

fn load_trajectory(model: &Model, path: &Path) -> Result<Replay, SimError> {
    // JSON or CSV by the file's extension.
    let traj = Trajectory::from_file(path)?;
    let mut dofs = Vec::with_capacity(traj.joints.len());
    for (i, name) in traj.joints.iter().enumerate() {
        let d = model.dof_index(name).map_err(|_| SimError::BadInput {
            path: path.to_path_buf(),
            key: format!("joints[{i}]"),
            value: format!("{name:?}"),
            message: "the robot has no movable joint of this name".into(),
        })?;
        dofs.push(d);
    }
    Ok(Replay { traj, dofs })
}

/// The header of `trace.csv`.
pub fn trace_header(model: &Model) -> String {
    let mut h = String::from(
        "t_s,cog_x_m,cog_y_m,cog_z_m,base_x_m,base_y_m,base_z_m,base_roll_rad,base_pitch_rad,base_yaw_rad",
    );
    for j in model.dof_names() {
        write!(h, ",{j}_q_rad,{j}_set_rad,{j}_qd_rad_s,{j}_tau_nm").expect("string write");
    }
    for g in LIMBS {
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

/// Simulate a scene: hold the start pose, or replay the trajectory (the one in `options`, else
/// the scene's), executing its events at their times. `progress(t, duration)` is called now and
/// then. A fall ends the run early with `summary.fell` set; a blow-up is an error.
pub fn run_scene(
    model: &Model,
    scene: &Scene,
    options: &RunOptions,
    progress: &mut dyn FnMut(f64, f64),
) -> Result<RunOutput, SimError> {
    let started = std::time::Instant::now();
    let traj_path = options
        .trajectory
        .clone()
        .or_else(|| scene.trajectory_path());
    let replay = traj_path
        .as_deref()
        .map(|p| load_trajectory(model, p))
        .transpose()?;
    let mut sim = Sim::with_options(model, scene, options.sim.clone())?;
    let dt = sim.dt();
    let duration = options.duration_s.unwrap_or_else(|| {
        let end = replay
            .as_ref()
            .map(|r| r.traj.end_time() + 1.0)
            .unwrap_or(0.0);
        scene.simulation.duration_s.max(end)
    });
    let total_steps = (duration / dt).round() as u64;
    // Trace rows at the first step at or after each multiple of the sampling period.
    let rate = scene.outputs.trace_rate_hz;
    let mut next_sample = 1u64;

    // Events of the trajectory, in time order (stable for equal times).
    let mut traj_events = replay
        .as_ref()
        .map(|r| r.traj.events.clone())
        .unwrap_or_default();
    traj_events.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    let mut next_event = 0;
    let mut grip_time: [Option<f64>; 4] = [None; 4];
    for limb in scene.robot.start_holds.keys() {
        if let Some(k) = Sim::limb_index(limb) {
            grip_time[k] = Some(f64::NEG_INFINITY);
        }
    }

    let q0 = sim.state().q;
    let mut trace = trace_header(model);
    let mut events_all: Vec<SimEvent> = Vec::new();
    let mut samples = Vec::new();
    let first = sim.state();
    let cog0 = first.cog;
    let mut max_err: f64 = 0.0;
    let mut max_frac: f64 = 0.0;
    let mut max_drift: f64 = 0.0;
    let mut fell = false;
    let mut fall_reason = None;
    events_all.extend(sim.take_events());
    trace.push_str(&trace_row(&first));
    samples.push(first);

    let mut step = 0u64;
    while step < total_steps {
        let t_next = (step + 1) as f64 * dt;
        // Targets of this step.
        if let Some(r) = &replay {
            let mut q = q0.clone();
            for (v, &d) in r.traj.sample(t_next).iter().zip(&r.dofs) {
                q[d] = *v;
            }
            sim.set_targets(&q)?;
        }
        // Trajectory events due by now.
        while next_event < traj_events.len() && traj_events[next_event].t_s <= sim.time() + 0.5 * dt
        {
            let e = &traj_events[next_event];
            let k = Sim::limb_index(&e.limb).expect("trajectory limbs are validated");
            match e.kind {
                EventKind::Grip => {
                    let hold = e.hold.as_deref().expect("grip events name a hold");
                    if !sim.holds().contains_key(hold) {
                        return Err(SimError::BadInput {
                            path: traj_path.clone().unwrap_or_default(),
                            key: format!("events[{next_event}].hold"),
                            value: format!("{hold:?}"),
                            message: "the scene has no hold of this id".into(),
                        });
                    }
                    if sim.command_grip(&e.limb, hold)? {
                        grip_time[k] = Some(sim.time());
                    }
                }
                EventKind::Release => {
                    sim.release(&e.limb);
                    grip_time[k] = None;
                }
            }
            next_event += 1;
        }
        // Load shares: ramp down before a pending release, ramp up after a grip.
        for k in 0..4 {
            let mut share: f64 = 1.0;
            if let Some(tg) = grip_time[k] {
                share = share.min(((sim.time() - tg) / LOAD_RAMP_S).clamp(0.0, 1.0));
            }
            if let Some(e) = traj_events[next_event..]
                .iter()
                .find(|e| e.kind == EventKind::Release && e.limb == LIMBS[k])
            {
                share = share.min(((e.t_s - sim.time()) / LOAD_RAMP_S).clamp(0.0, 1.0));
            }
            sim.set_load_share(k, share);
        }

        sim.step()?;
        step += 1;
        let evs = sim.take_events();
        for e in &evs {
            if let (true, Some(k)) = (e.kind == "break", Sim::limb_index(&e.limb)) {
                grip_time[k] = None;
            }
        }
        events_all.extend(evs);

        let s = sim.state();
        for d in 0..s.q.len() {
            max_err = max_err.max((s.setpoints[d] - s.q[d]).abs());
            max_frac = max_frac.max(s.torque_fraction[d]);
        }
        max_drift = max_drift.max((s.cog - cog0).norm());
        // Falls.
        let held: Vec<f64> = s
            .grips
            .iter()
            .filter(|g| g.active)
            .filter_map(|g| {
                g.hold
                    .as_ref()
                    .and_then(|h| sim.holds().get(h))
                    .map(|p| p.z)
            })
            .collect();
        if held.len() < MIN_GRIPS {
            fall_reason = Some(format!("only {} grip(s) hold the robot", held.len()));
        } else {
            let lowest = held.iter().cloned().fold(f64::INFINITY, f64::min);
            if s.cog.z < lowest - FALL_DROP_M {
                fall_reason = Some(format!(
                    "the centre of gravity is {:.3} m below the lowest held hold",
                    lowest - s.cog.z
                ));
            }
        }
        let last = step == total_steps;
        let due = s.t_s * rate >= next_sample as f64 - 1e-9;
        if due {
            next_sample = (s.t_s * rate + 1e-9).floor() as u64 + 1;
        }
        if due || last || fall_reason.is_some() {
            trace.push_str(&trace_row(&s));
            samples.push(s);
        }
        if let Some(reason) = &fall_reason {
            fell = true;
            events_all.push(SimEvent {
                t_s: sim.time(),
                kind: "fall".into(),
                limb: String::new(),
                hold: None,
                detail: Some(reason.clone()),
            });
            break;
        }
        if step.is_multiple_of(500) {
            progress(sim.time(), duration);
        }
    }
    progress(sim.time(), duration);

    let mut events_jsonl = String::new();
    for e in &events_all {
        let mut v = serde_json::to_value(e).expect("event serialises");
        if e.limb.is_empty() {
            v.as_object_mut().expect("object").remove("limb");
        }
        events_jsonl.push_str(&serde_json::to_string(&v).expect("json"));
        events_jsonl.push('\n');
    }
    let end = sim.state();
    let wall = started.elapsed().as_secs_f64();
    let summary = Summary {
        scene: scene.name.clone(),
        sim_time_s: end.t_s,
        steps: end.steps,
        dt_s: dt,
        substeps: scene.simulation.substeps,
        wall_time_s: wall,
        ms_per_sim_s: if end.t_s > 0.0 {
            1000.0 * wall / end.t_s
        } else {
            0.0
        },
        fell,
        fall_reason,
        max_tracking_error_rad: max_err,
        max_torque_fraction: max_frac,
        max_cog_drift_m: max_drift,
        final_grips: LIMBS
            .iter()
            .zip(&end.grips)
            .filter_map(|(l, g)| g.hold.clone().map(|h| (l.to_string(), h)))
            .collect(),
        events: events_all.len(),
    };
    Ok(RunOutput {
        trace_csv: trace,
        events_jsonl,
        summary,
        samples,
        events: events_all,
    })
}
