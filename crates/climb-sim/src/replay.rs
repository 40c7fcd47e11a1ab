//! Driving a simulation: replay a trajectory value (or hold the start pose), execute its grip
//! and release events at their times, ramp each limb's load share around them, detect falls,
//! and collect the samples, events and summary of the run as values. Writing them is the
//! pipeline's job.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use climb_robot::{Limb, RobotState};
use climb_scene::trajectory::{EventKind, Trajectory};

use crate::error::SimError;
use crate::model::SimModel;
use crate::sim::{Sim, SimEvent, SimEventKind, SimState};

/// Before a release, the limb's share of the weight in the gravity compensation ramps from 1
/// to 0 over this time, s; after a grip it ramps back up over the same time. Set to a quarter
/// of the dissertation-style 2 s limb move so the body is unloaded well before release.
pub const LOAD_RAMP_S: f64 = 0.5;
/// A fall: the centre of gravity this far below the lowest held hold, m (the CoG of the
/// hanging robot is never more than about 0.25 m below its hands).
pub const FALL_DROP_M: f64 = 0.30;
/// A fall: fewer grips than this hold the robot.
pub const MIN_GRIPS: usize = 2;
/// The replay holds the last pose this long after the trajectory's last waypoint or event, s.
pub const SETTLE_AFTER_S: f64 = 1.0;

/// Options of a run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Simulated duration; `None`: `default_duration_s`, extended to the trajectory's end plus
    /// [`SETTLE_AFTER_S`].
    pub duration_s: Option<f64>,
    /// Duration when no other is given, s (the scene's `simulation.duration_s`).
    pub default_duration_s: f64,
    /// Trace sampling rate, Hz.
    pub trace_rate_hz: f64,
    /// When set (by a signal handler, another thread or a Python `KeyboardInterrupt`), the run
    /// stops at the next trace sample with [`SimError::Interrupted`].
    pub cancel: Option<CancelFlag>,
}

/// A flag another thread sets to stop a long call ([`run`], the pipeline's stages).
pub type CancelFlag = Arc<AtomicBool>;

/// Whether `flag` asks the caller to stop.
pub fn cancelled(flag: Option<&CancelFlag>) -> bool {
    flag.is_some_and(|f| f.load(Ordering::Relaxed))
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            duration_s: None,
            default_duration_s: 10.0,
            trace_rate_hz: 100.0,
            cancel: None,
        }
    }
}

/// The summary of a run (the simulator's part of `summary.json`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunSummary {
    pub scene: String,
    pub sim_time_s: f64,
    pub steps: u64,
    pub dt_s: f64,
    pub substeps: usize,
    /// Wall time of the simulation, s.
    pub wall_time_s: f64,
    /// Wall time per simulated second, ms.
    pub ms_per_sim_s: f64,
    pub fell: bool,
    /// Why the run ended early, if it did.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fall_reason: Option<String>,
    /// Largest |setpoint − position| over all joints and samples, rad.
    pub max_tracking_error_rad: f64,
    /// Largest |commanded torque| / available torque at the joint's speed, before the clamp
    /// (see `SimState::torque_fraction`).
    pub max_torque_fraction: f64,
    /// Largest CoG distance from its start, m.
    pub max_cog_drift_m: f64,
    /// Grips holding at the end, limb → hold.
    pub final_grips: BTreeMap<String, String>,
    pub events: usize,
}

/// Everything a run produced, as values.
#[derive(Debug, Clone)]
pub struct RunRecord {
    /// Every sampled state (the rows of the trace).
    pub samples: Vec<SimState>,
    pub events: Vec<SimEvent>,
    pub summary: RunSummary,
}

/// A trajectory mapped onto the model's `q` indices.
struct Replay<'a> {
    traj: &'a Trajectory,
    dofs: Vec<usize>,
    /// Events in time order (stable for equal times), limbs parsed.
    events: Vec<(f64, EventKind, Limb, Option<String>)>,
}

impl<'a> Replay<'a> {
    fn new(m: &SimModel, traj: &'a Trajectory) -> Result<Replay<'a>, SimError> {
        let model = m.model();
        let path: std::path::PathBuf = traj
            .source
            .clone()
            .unwrap_or_else(|| "the planned trajectory".into());
        let mut dofs = Vec::with_capacity(traj.joints.len());
        for (i, name) in traj.joints.iter().enumerate() {
            let d = model.dof_index(name).map_err(|_| SimError::BadInput {
                path: path.clone(),
                key: format!("joints[{i}]"),
                value: format!("{name:?}"),
                message: "the robot has no movable joint of this name".into(),
            })?;
            dofs.push(d);
        }
        let mut events = Vec::with_capacity(traj.events.len());
        for (i, e) in traj.events.iter().enumerate() {
            let limb = Limb::from_name(&e.limb).ok_or_else(|| SimError::BadInput {
                path: path.clone(),
                key: format!("events[{i}].limb"),
                value: format!("{:?}", e.limb),
                message: "unknown limb (use l_hand, r_hand, l_foot or r_foot)".into(),
            })?;
            if let Some(h) = &e.hold
                && e.kind == EventKind::Grip
                && !m.holds.contains_key(h)
            {
                return Err(SimError::BadInput {
                    path: path.clone(),
                    key: format!("events[{i}].hold"),
                    value: format!("{h:?}"),
                    message: "the wall has no hold of this id".into(),
                });
            }
            events.push((e.t_s, e.kind, limb, e.hold.clone()));
        }
        events.sort_by(|a, b| a.0.total_cmp(&b.0));
        Ok(Replay { traj, dofs, events })
    }
}

/// Check a trajectory against a simulation model without simulating: its joints, limbs and
/// grip holds must exist.
pub fn check_trajectory(model: &SimModel, trajectory: &Trajectory) -> Result<(), SimError> {
    Replay::new(model, trajectory).map(|_| ())
}

/// Simulate from `start`: hold the start pose, or replay `trajectory`, executing its events at
/// their times. `progress(t, duration)` is called now and then. A fall ends the run early with
/// `summary.fell` set; a blow-up is an error.
pub fn run(
    model: &Arc<SimModel>,
    start: &RobotState,
    trajectory: Option<&Trajectory>,
    options: &RunOptions,
    scene_name: &str,
    progress: &mut dyn FnMut(f64, f64),
) -> Result<RunRecord, SimError> {
    let started = std::time::Instant::now();
    let replay = trajectory.map(|t| Replay::new(model, t)).transpose()?;
    let mut sim = Sim::new(Arc::clone(model), start)?;
    let dt = sim.dt();
    let duration = options.duration_s.unwrap_or_else(|| {
        let end = replay
            .as_ref()
            .map(|r| r.traj.end_time() + SETTLE_AFTER_S)
            .unwrap_or(0.0);
        options.default_duration_s.max(end)
    });
    let total_steps = (duration / dt).round() as u64;
    // Trace rows at the first step at or after each multiple of the sampling period.
    let rate = options.trace_rate_hz;
    let mut next_sample = 1u64;

    let mut next_event = 0;
    let mut grip_time: [Option<f64>; 4] =
        std::array::from_fn(|k| start.grips[k].as_ref().map(|_| f64::NEG_INFINITY));

    let q0 = start.q.clone();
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
    samples.push(first);

    let mut step = 0u64;
    while step < total_steps {
        let t_next = (step + 1) as f64 * dt;
        if let Some(r) = &replay {
            // Targets of this step.
            let mut q = q0.clone();
            for (v, &d) in r.traj.sample(t_next).iter().zip(&r.dofs) {
                q[d] = *v;
            }
            sim.set_targets(&q)?;
            // Trajectory events due by now.
            while next_event < r.events.len() && r.events[next_event].0 <= sim.time() + 0.5 * dt {
                let (_, kind, limb, hold) = &r.events[next_event];
                match kind {
                    EventKind::Grip => {
                        let hold = hold.as_deref().expect("grip events name a hold");
                        if sim.command_grip(*limb, hold)? {
                            grip_time[limb.index()] = Some(sim.time());
                        }
                    }
                    EventKind::Release => {
                        sim.release(*limb);
                        grip_time[limb.index()] = None;
                    }
                }
                next_event += 1;
            }
            // Load shares: ramp down before a pending release, ramp up after a grip.
            for l in Limb::ALL {
                let k = l.index();
                let mut share: f64 = 1.0;
                if let Some(tg) = grip_time[k] {
                    share = share.min(((sim.time() - tg) / LOAD_RAMP_S).clamp(0.0, 1.0));
                }
                if let Some(e) = r.events[next_event..]
                    .iter()
                    .find(|e| e.1 == EventKind::Release && e.2 == l)
                {
                    share = share.min(((e.0 - sim.time()) / LOAD_RAMP_S).clamp(0.0, 1.0));
                }
                sim.set_load_share(l, share);
            }
        }

        let s = sim.step()?;
        step += 1;
        let evs = sim.take_events();
        for e in &evs {
            if let (SimEventKind::Break, Some(l)) = (e.kind, e.limb) {
                grip_time[l.index()] = None;
            }
        }
        events_all.extend(evs);

        for d in 0..s.q.len() {
            max_err = max_err.max((s.setpoints[d] - s.q[d]).abs());
            max_frac = max_frac.max(s.torque_fraction[d]);
        }
        max_drift = max_drift.max((s.cog - cog0).norm());
        fall_reason = fall(model, &s);
        let last = step == total_steps;
        let due = s.t_s * rate >= next_sample as f64 - 1e-9;
        if due {
            next_sample = (s.t_s * rate + 1e-9).floor() as u64 + 1;
        }
        if due || last || fall_reason.is_some() {
            samples.push(s);
            if cancelled(options.cancel.as_ref()) {
                return Err(SimError::Interrupted { t_s: sim.time() });
            }
        }
        if let Some(reason) = &fall_reason {
            fell = true;
            events_all.push(SimEvent {
                t_s: sim.time(),
                kind: SimEventKind::Fall,
                limb: None,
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
    // The last step is always sampled, so the last sample is the end state.
    let end = samples.last().expect("the first state is sampled").clone();
    let wall = started.elapsed().as_secs_f64();
    let summary = RunSummary {
        scene: scene_name.to_string(),
        sim_time_s: end.t_s,
        steps: end.steps,
        dt_s: dt,
        substeps: model.substeps,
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
        final_grips: Limb::ALL
            .iter()
            .zip(&end.grips)
            .filter_map(|(l, g)| g.hold.clone().map(|h| (l.name().to_string(), h)))
            .collect(),
        events: events_all.len(),
    };
    Ok(RunRecord {
        samples,
        events: events_all,
        summary,
    })
}

/// Why the robot in state `s` has fallen, if it has: fewer than [`MIN_GRIPS`] grips, or the
/// centre of gravity [`FALL_DROP_M`] below the lowest held hold.
pub fn fall(model: &SimModel, s: &SimState) -> Option<String> {
    let held: Vec<f64> = s
        .grips
        .iter()
        .filter(|g| g.active)
        .filter_map(|g| {
            g.hold
                .as_ref()
                .and_then(|h| model.holds.get(h))
                .map(|p| p.z)
        })
        .collect();
    if held.len() < MIN_GRIPS {
        return Some(format!("only {} grip(s) hold the robot", held.len()));
    }
    let lowest = held.iter().cloned().fold(f64::INFINITY, f64::min);
    (s.cog.z < lowest - FALL_DROP_M).then(|| {
        format!(
            "the centre of gravity is {:.3} m below the lowest held hold",
            lowest - s.cog.z
        )
    })
}
