//! Driving a simulation: replay a trajectory value (or hold the start pose), execute its grip
//! and release events at their times, ramp each limb's load share around them, detect falls,
//! and collect the samples, events and summary of the run as values. Writing them is the
//! pipeline's job.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use climb_robot::{Limb, RobotState};
use climb_scene::trajectory::{EventKind, Resolved};

use crate::error::SimError;
use crate::feedback::{
    Correction, LOOK_LEAD_S, MAX_CORRECTION_M, MIN_CORRECTION_M, REPLAN_CORRECTION_M,
    reach_correction,
};
use crate::model::SimModel;
use crate::sim::{Sim, SimEvent, SimEventKind, SimState};
use crate::summary::{FinalGrips, RunSummary};
use climb_scene::rng::SplitMix64;
use nalgebra::Point3;

/// The limb's load ramp before a release and after a grip, s; one definition, in climb-scene,
/// read by the planner too.
pub use climb_scene::world::LOAD_RAMP_S;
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

impl RunOptions {
    /// How long a run replaying `trajectory` lasts: the given duration, or the default extended
    /// to the trajectory's end plus [`SETTLE_AFTER_S`].
    pub fn duration_of(&self, trajectory: Option<&Resolved>) -> f64 {
        self.duration_s.unwrap_or_else(|| {
            let end = trajectory.map_or(0.0, |t| t.end_time() + SETTLE_AFTER_S);
            self.default_duration_s.max(end)
        })
    }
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

/// Everything a run produced, as values.
#[derive(Debug, Clone)]
pub struct RunRecord {
    /// Every sampled state (the rows of the trace).
    pub samples: Vec<SimState>,
    pub events: Vec<SimEvent>,
    pub summary: RunSummary,
}

/// A hold that breaks off the wall at a time (a fault injected by the scene's
/// `[[simulation.faults]]`): a grip on it breaks then, and it cannot be gripped afterwards.
#[derive(Debug, Clone, PartialEq)]
pub struct HoldBreak {
    pub hold: String,
    pub at_s: f64,
}

/// Why [`Replayer::advance`] returned.
#[derive(Debug, Clone, PartialEq)]
pub enum Stop {
    /// The run reached its end time (the trajectory's end plus [`SETTLE_AFTER_S`], or the
    /// given duration).
    End,
    /// The robot fell (a `fall` event was recorded; the run cannot go on).
    Fell,
    /// A recovery trigger: a grip commanded but not made (`grip_missed`), a held grip that
    /// broke (`break`), or a grip made where the head camera saw its hold far from the plan
    /// (`grip`, see [`REPLAN_CORRECTION_M`]). The simulation stopped right after the step that
    /// recorded it.
    Trigger(SimEvent),
}

/// A replay that can be continued: the simulator, the trajectory being replayed and
/// everything recorded so far. [`run`] is one [`Replayer::advance`] to the end; a closed loop
/// (`climb run` with `planning.recovery`) advances until a [`Stop::Trigger`], gives the
/// replayer a new trajectory that starts at the current time ([`Replayer::replace_trajectory`])
/// and advances again, so the samples, events and summary accumulate over the segments and
/// the trace is continuous.
pub struct Replayer {
    model: Arc<SimModel>,
    sim: Sim,
    replay: Option<Resolved>,
    /// Targets of the joints a trajectory does not name: the start pose.
    q0: Vec<f64>,
    next_event: usize,
    /// When each held grip was made (`-inf`: held from the start), for the load ramps.
    grip_time: [Option<f64>; 4],
    fixed_duration: bool,
    duration: f64,
    total_steps: u64,
    rate: f64,
    next_sample: u64,
    step: u64,
    cog0: nalgebra::Point3<f64>,
    max_err: f64,
    max_frac: f64,
    max_demand: f64,
    saturated_steps: u64,
    max_drift: f64,
    fell: bool,
    fall_reason: Option<String>,
    samples: Vec<SimState>,
    events: Vec<SimEvent>,
    breaks: Vec<HoldBreak>,
    broken: Vec<String>,
    replans: usize,
    cancel: Option<CancelFlag>,
    default_duration_s: f64,
    scene: String,
    started: std::time::Instant,
    /// Feedback's changes of each limb's targets (`[control] feedback`), the grip events of
    /// the trajectory already looked at, and the camera's noise stream.
    corrections: [Option<Correction>; 4],
    looked: Vec<usize>,
    camera_rng: SplitMix64,
}

impl Replayer {
    /// A replayer at `start`, replaying `trajectory` (or holding the start pose), for the
    /// duration of `options`.
    pub fn new(
        model: &Arc<SimModel>,
        start: &RobotState,
        trajectory: Option<&Resolved>,
        options: &RunOptions,
        scene_name: &str,
    ) -> Result<Replayer, SimError> {
        let started = std::time::Instant::now();
        let replay = trajectory.cloned();
        let mut sim = Sim::new(Arc::clone(model), start)?;
        let dt = sim.dt();
        let duration = options.duration_of(replay.as_ref());
        let total_steps = (duration / dt).round() as u64;
        let grip_time: [Option<f64>; 4] =
            std::array::from_fn(|k| start.grips[k].as_ref().map(|_| f64::NEG_INFINITY));
        let first = sim.state();
        let cog0 = first.cog;
        let events = sim.take_events();
        Ok(Replayer {
            model: Arc::clone(model),
            sim,
            replay,
            q0: start.q.clone(),
            next_event: 0,
            grip_time,
            fixed_duration: options.duration_s.is_some(),
            duration,
            total_steps,
            // Trace rows at the first step at or after each multiple of the sampling period.
            rate: options.trace_rate_hz,
            next_sample: 1,
            step: 0,
            cog0,
            max_err: 0.0,
            max_frac: 0.0,
            max_demand: 0.0,
            saturated_steps: 0,
            max_drift: 0.0,
            fell: false,
            fall_reason: None,
            samples: vec![first],
            events,
            breaks: Vec::new(),
            broken: Vec::new(),
            replans: 0,
            cancel: options.cancel.clone(),
            default_duration_s: options.default_duration_s,
            scene: scene_name.to_string(),
            started,
            corrections: Default::default(),
            looked: Vec::new(),
            camera_rng: SplitMix64::new(model.head_camera.as_ref().map_or(0, |c| c.seed)),
        })
    }

    /// Log every step's servo commands from now on ([`Sim::enable_command_log`]).
    pub fn enable_command_log(&mut self) {
        self.sim.enable_command_log();
    }

    /// The steps logged so far ([`Sim::take_command_log`]).
    pub fn take_command_log(&mut self) -> Vec<crate::sim::LoggedStep> {
        self.sim.take_command_log()
    }

    /// Holds that break off the wall at their times (see [`HoldBreak`]).
    pub fn set_breaks(&mut self, mut breaks: Vec<HoldBreak>) -> Result<(), SimError> {
        for b in &breaks {
            if !self.model.holds.contains_key(&b.hold) {
                return Err(SimError::Unknown {
                    what: "hold of a fault".into(),
                    value: b.hold.clone(),
                    hint: format!("the wall has {} holds, H1…", self.model.holds.len()),
                });
            }
        }
        breaks.sort_by(|a, b| a.at_s.total_cmp(&b.at_s));
        self.breaks = breaks;
        Ok(())
    }

    /// The holds that have broken off so far.
    pub fn broken_holds(&self) -> &[String] {
        &self.broken
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.sim.time()
    }

    /// The run's end time as it stands, s.
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// The current simulated state (the start of a re-plan).
    pub fn state(&self) -> SimState {
        self.sim.state()
    }

    /// The simulation model.
    pub fn model(&self) -> &Arc<SimModel> {
        &self.model
    }

    /// Record an event the driver decided (a re-plan), at the current time.
    pub fn record(&mut self, event: SimEvent) {
        self.events.push(event);
    }

    /// A re-plan: record its `replan` event (now) and replay its `trajectory` from now on
    /// ([`Replayer::replace_trajectory`]); the summary counts these.
    pub fn replan(&mut self, event: SimEvent, trajectory: &Resolved) -> Result<(), SimError> {
        self.replace_trajectory(trajectory)?;
        self.events.push(event);
        self.replans += 1;
        Ok(())
    }

    /// Replay `trajectory` from now on instead of the current one: its times are simulated
    /// times (it should start at [`Replayer::time`] from the current pose), its events not
    /// yet due are executed at their times, and the run's end moves to its end plus
    /// [`SETTLE_AFTER_S`] (unless the run's duration was given).
    pub fn replace_trajectory(&mut self, trajectory: &Resolved) -> Result<(), SimError> {
        let r = trajectory.clone();
        if !self.fixed_duration {
            let end = (r.end_time() + SETTLE_AFTER_S).max(self.default_duration_s);
            self.duration = end;
            self.total_steps = (end / self.sim.dt()).round() as u64;
        }
        self.next_event = 0;
        self.replay = Some(r);
        // The new trajectory starts from the simulated pose, corrections included.
        self.corrections = Default::default();
        self.looked.clear();
        Ok(())
    }

    /// Break the holds due by now (faults): the grips on them break, and they are gone.
    fn break_holds(&mut self) {
        let dt = self.sim.dt();
        while let Some(b) = self.breaks.first()
            && b.at_s <= self.sim.time() + 0.5 * dt
        {
            let b = self.breaks.remove(0);
            for l in Limb::ALL {
                if self.sim.gripping(l) == Some(b.hold.as_str()) {
                    self.sim.release(l);
                    self.grip_time[l.index()] = None;
                    for mut e in self.sim.take_events() {
                        if e.kind == SimEventKind::Release && e.limb == Some(l) {
                            e.kind = SimEventKind::Break;
                            e.detail =
                                Some("the hold broke off the wall (simulation.faults)".into());
                        }
                        self.sim.record(e);
                    }
                }
            }
            self.broken.push(b.hold);
        }
    }

    /// Simulate until the run's end, a fall, or (with `stop_on_trigger`) a missed or broken
    /// grip. `progress(t, duration)` is called now and then. A blow-up is an error; a set
    /// cancel flag stops it at the next trace sample with [`SimError::Interrupted`].
    pub fn advance(
        &mut self,
        stop_on_trigger: bool,
        progress: &mut dyn FnMut(f64, f64),
    ) -> Result<Stop, SimError> {
        if self.fell {
            return Ok(Stop::Fell);
        }
        let model = Arc::clone(&self.model);
        let dt = self.sim.dt();
        let theta = crate::sim::servo_theta(model.servo_integration);
        while self.step < self.total_steps {
            let t_next = (self.step + 1) as f64 * dt;
            if !self.breaks.is_empty() {
                self.break_holds();
            }
            self.drive_replay(t_next, dt, theta)?;
            let s = self.sim.step()?;
            self.step += 1;
            let events = self.sim.take_events();
            let trigger = self.take_step_events(events).filter(|_| stop_on_trigger);

            self.track_extremes(&s);
            self.fall_reason = fall(&model, &s);
            let last = self.step == self.total_steps;
            let due = s.t_s * self.rate >= self.next_sample as f64 - 1e-9;
            if due {
                self.next_sample = (s.t_s * self.rate + 1e-9).floor() as u64 + 1;
            }
            if due || last || self.fall_reason.is_some() || trigger.is_some() {
                self.samples.push(s);
                if cancelled(self.cancel.as_ref()) {
                    return Err(SimError::Interrupted {
                        t_s: self.sim.time(),
                    });
                }
            }
            if let Some(reason) = &self.fall_reason {
                self.fell = true;
                self.events.push(SimEvent {
                    t_s: self.sim.time(),
                    kind: SimEventKind::Fall,
                    limb: None,
                    hold: None,
                    detail: Some(reason.clone()),
                });
                progress(self.sim.time(), self.duration);
                return Ok(Stop::Fell);
            }
            if self.step.is_multiple_of(500) {
                progress(self.sim.time(), self.duration);
            }
            if let Some(e) = trigger {
                return Ok(Stop::Trigger(e));
            }
        }
        progress(self.sim.time(), self.duration);
        Ok(Stop::End)
    }

    /// Drive the step ending at `t_next` from the trajectory being replayed: its targets,
    /// the grips and releases due by now, and the limbs' load shares.
    fn drive_replay(&mut self, t_next: f64, dt: f64, theta: f64) -> Result<(), SimError> {
        if self.model.head_camera.is_some() {
            self.look_ahead(self.sim.time());
        }
        let Some(r) = &self.replay else {
            return Ok(());
        };
        let sim = &mut self.sim;
        // Targets of this step, sampled where the servo scheme centres its force
        // (`target_sample_time`: the step's end for backward Euler, its middle for
        // the trapezoidal force).
        let mut q = self.q0.clone();
        let t_target = crate::sim::target_sample_time(t_next, dt, theta);
        for (v, &d) in r.sample(t_target).iter().zip(r.dofs()) {
            q[d] = *v;
        }
        for c in self.corrections.iter().flatten() {
            let w = c.weight(t_target);
            for (&d, dq) in c.dofs.iter().zip(&c.dq) {
                q[d] += w * dq;
            }
        }
        sim.set_targets(&q)?;
        // Trajectory events due by now.
        let events = r.events();
        while self.next_event < events.len() && events[self.next_event].t_s <= sim.time() + 0.5 * dt
        {
            let e = &events[self.next_event];
            let (kind, limb) = (&e.kind, &e.limb);
            match kind {
                EventKind::Grip => {
                    let hold = e.hold.as_ref().map_or("", |h| h.as_str());
                    if self.broken.iter().any(|b| b == hold) {
                        sim.record(SimEvent {
                            t_s: sim.time(),
                            kind: SimEventKind::GripMissed,
                            limb: Some(*limb),
                            hold: Some(hold.into()),
                            detail: Some("the hold broke off the wall".into()),
                        });
                    } else if sim.command_grip(*limb, hold)? {
                        self.grip_time[limb.index()] = Some(sim.time());
                    }
                }
                EventKind::Release => {
                    sim.release(*limb);
                    self.grip_time[limb.index()] = None;
                    if let Some(c) = &mut self.corrections[limb.index()] {
                        c.fade_from_s = Some(sim.time());
                    }
                }
            }
            self.next_event += 1;
        }
        // Load shares: ramp down before a pending release, ramp up after a grip.
        for l in Limb::ALL {
            let k = l.index();
            let mut share: f64 = 1.0;
            if let Some(tg) = self.grip_time[k] {
                share = share.min(((sim.time() - tg) / LOAD_RAMP_S).clamp(0.0, 1.0));
            }
            if let Some(e) = events[self.next_event..]
                .iter()
                .find(|e| e.kind == EventKind::Release && e.limb == l)
            {
                share = share.min(((e.t_s - sim.time()) / LOAD_RAMP_S).clamp(0.0, 1.0));
            }
            sim.set_load_share(l, share);
        }
        Ok(())
    }

    /// The head camera's look at each grip due within [`LOOK_LEAD_S`] of `t_s` (once a grip):
    /// the hold as it is seen, the limb's reach re-solved to it from the encoders and the plan,
    /// and a `correction` event.
    fn look_ahead(&mut self, t_s: f64) {
        let (Some(cam), Some(r)) = (&self.model.head_camera, &self.replay) else {
            return;
        };
        let due: Vec<(usize, f64, Limb, String, Vec<f64>)> = r.events()[self.next_event..]
            .iter()
            .enumerate()
            .map(|(i, e)| (i + self.next_event, e))
            .take_while(|(_, e)| e.t_s - LOOK_LEAD_S <= t_s)
            .filter(|(i, e)| e.kind == EventKind::Grip && !self.looked.contains(i))
            .filter_map(|(i, e)| {
                let mut q = self.q0.clone();
                for (v, &d) in r.sample(e.t_s).iter().zip(r.dofs()) {
                    q[d] = *v;
                }
                Some((i, e.t_s, e.limb, e.hold.as_ref()?.as_str().to_string(), q))
            })
            .collect();
        if due.is_empty() {
            return;
        }
        let cam = cam.clone();
        let state = self.sim.state();
        let Some(enc) = state.sensors.as_ref().map(|s| s.encoders_rad.clone()) else {
            return;
        };
        self.corrections
            .iter_mut()
            .for_each(|c| *c = c.take().filter(|c| !c.done(t_s)));
        for (i, grip_s, limb, hold, q_plan) in due {
            self.looked.push(i);
            let Some(truth) = self.model.holds.get(&hold) else {
                continue;
            };
            let camera = &state.world_from_links[cam.link.0];
            let seen = cam.see(&mut self.camera_rng, camera, truth);
            let robot = &self.model.robot;
            let fix = reach_correction(robot, limb, cam.link, &enc, &seen, &q_plan);
            let detail = match fix {
                Some((dofs, dq, size)) => {
                    let most = dq.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                    self.corrections[limb.index()] = Some(Correction {
                        dofs,
                        dq,
                        from_s: t_s,
                        to_s: grip_s,
                        fade_from_s: None,
                        seen_m: camera * Point3::from(seen),
                        size_m: size,
                    });
                    format!(
                        "head camera: {hold} seen {:.1} mm from the {limb}'s planned end; reach re-solved (largest joint change {:.2}°)",
                        size * 1000.0,
                        most.to_degrees()
                    )
                }
                None => {
                    format!(
                        "head camera: {hold} seen outside {:.1}–{:.0} mm of the {limb}'s planned end; reach left as planned",
                        MIN_CORRECTION_M * 1000.0,
                        MAX_CORRECTION_M * 1000.0
                    )
                }
            };
            self.sim.record(SimEvent {
                t_s: self.sim.time(),
                kind: SimEventKind::Correction,
                limb: Some(limb),
                hold: Some(hold),
                detail: Some(detail),
            });
        }
    }

    /// The hold `limb`'s correction aimed at, as the camera saw it (world frame, m), and the
    /// correction's size (m), while the limb has one.
    pub fn seen_hold(&self, limb: Limb) -> Option<(Point3<f64>, f64)> {
        self.corrections[limb.index()]
            .as_ref()
            .map(|c| (c.seen_m, c.size_m))
    }

    /// Keep a step's events, clearing the grip time of broken grips; the first trigger among
    /// them is returned: a break, a missed grip, or a grip made on a hold the camera saw at
    /// least [`REPLAN_CORRECTION_M`] from where the plan put the limb.
    fn take_step_events(&mut self, evs: Vec<SimEvent>) -> Option<SimEvent> {
        let mut trigger = None;
        for e in &evs {
            let corrected = match (e.kind, e.limb) {
                (SimEventKind::Break, Some(l)) => {
                    self.grip_time[l.index()] = None;
                    false
                }
                // A geometric grip that engaged after seeking its hold.
                (SimEventKind::Grip, Some(l)) => {
                    self.grip_time[l.index()] = Some(e.t_s);
                    self.seen_hold(l)
                        .is_some_and(|(_, size)| size >= REPLAN_CORRECTION_M)
                }
                _ => false,
            };
            if trigger.is_none()
                && (corrected || matches!(e.kind, SimEventKind::Break | SimEventKind::GripMissed))
            {
                trigger = Some(e.clone());
            }
        }
        self.events.extend(evs);
        trigger
    }

    /// Fold a step's state into the run's extremes: tracking error, torque fractions,
    /// saturated steps and CoG drift.
    fn track_extremes(&mut self, s: &SimState) {
        for d in 0..s.q.len() {
            self.max_err = self.max_err.max((s.setpoints[d] - s.q[d]).abs());
            self.max_frac = self.max_frac.max(s.torque_fraction[d]);
            self.max_demand = self.max_demand.max(s.demand_fraction[d]);
        }
        if s.demand_fraction.iter().any(|&f| f > 1.0) {
            self.saturated_steps += 1;
        }
        self.max_drift = self.max_drift.max((s.cog - self.cog0).norm());
    }

    /// Everything recorded, and the summary of the run.
    pub fn finish(self) -> RunRecord {
        // The last step is always sampled, so the last sample is the end state.
        let end = self
            .samples
            .last()
            .expect("the first state is sampled")
            .clone();
        let wall = self.started.elapsed().as_secs_f64();
        let dt = self.sim.dt();
        let summary = RunSummary {
            scene: self.scene,
            sim_time_s: end.t_s,
            steps: end.steps,
            dt_s: dt,
            substeps: self.model.substeps,
            wall_time_s: wall,
            ms_per_sim_s: if end.t_s > 0.0 {
                1000.0 * wall / end.t_s
            } else {
                0.0
            },
            fell: self.fell,
            fall_reason: self.fall_reason,
            max_tracking_error_rad: self.max_err,
            max_torque_fraction: self.max_frac,
            max_demand_fraction: self.max_demand,
            saturated_s: self.saturated_steps as f64 * self.model.dt_s,
            max_cog_drift_m: self.max_drift,
            final_grips: FinalGrips::new(end.grips.each_ref().map(|g| g.hold.clone())),
            events: self.events.len(),
            replans: self.replans,
        };
        RunRecord {
            samples: self.samples,
            events: self.events,
            summary,
        }
    }
}

/// Simulate from `start`: hold the start pose, or replay `trajectory`, executing its events at
/// their times (open loop: a missed or broken grip does not stop it). `progress(t, duration)`
/// is called now and then. A fall ends the run early with `summary.fell` set; a blow-up is an
/// error.
pub fn run(
    model: &Arc<SimModel>,
    start: &RobotState,
    trajectory: Option<&Resolved>,
    options: &RunOptions,
    scene_name: &str,
    progress: &mut dyn FnMut(f64, f64),
) -> Result<RunRecord, SimError> {
    let mut r = Replayer::new(model, start, trajectory, options, scene_name)?;
    r.advance(false, progress)?;
    Ok(r.finish())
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
