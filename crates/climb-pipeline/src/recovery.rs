//! The simulation of a prepared run, and the recovery loop: a missed or broken grip re-planned
//! from the simulated state.

use crate::PipelineError;
use crate::prepare::Prepared;
use climb_plan::contact::Hold;
use climb_plan::replan::{ReplanStart, Replanned};
use climb_robot::{ClimbingRobot, HoldId, Limb};
use climb_scene::World;
use climb_scene::trajectory::{Interpolation, Resolved, Trajectory, Waypoint};
use climb_sim::{HoldBreak, Replayer, RunRecord, SimEvent, SimEventKind, SimModel, Stop};
use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

/// Most re-plans of one run: each is a search of the wall (up to about a second on a 3 m
/// wall); more than this many faults in one climb means the plan's model of the wall is wrong.
pub const MAX_REPLANS: usize = 8;
/// Most re-plans after corrected grips in one run (a grip made where the head camera saw its
/// hold far from the plan, `climb_sim::feedback::REPLAN_CORRECTION_M`): at most one a grip,
/// and a climb of the 3 m ladder makes about 40 grips. Past it the plan goes on as it is.
pub const MAX_CORRECTION_REPLANS: usize = 64;

/// A simulated run and what its recovery did.
pub(crate) struct Simulated {
    pub run: RunRecord,
    /// Why recovery stopped, if it did.
    pub recovery_failed: Option<String>,
    /// Wall time spent re-planning, s.
    pub replanning_s: f64,
    /// The re-plans replayed, in order.
    pub replans: Vec<Replan>,
}

/// A re-plan that was replayed: one of `plan.json`'s `replans`.
#[derive(Debug, Clone, Serialize)]
pub struct Replan {
    /// Simulated time the re-plan took over, s.
    pub t_s: f64,
    /// What made it: the missed or broken grip.
    pub reason: String,
    /// The holds held when it was made, limb → hold (free limbs absent).
    pub start_grips: BTreeMap<Limb, HoldId>,
    /// The free limb's new hold, when three contacts were held: `[limb, hold]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub regrip: Option<(Limb, HoldId)>,
    /// The four-contact stance it climbs from, limb → hold.
    pub stance: BTreeMap<Limb, HoldId>,
    /// The right hand's holds of the re-plan, in order.
    pub route: Vec<String>,
    /// Limb moves of the re-plan (the re-grip included).
    pub limb_moves: usize,
    /// The contact planner's stances from the four-contact stance on.
    pub stances: Vec<climb_plan::contact::PlannedStance>,
}

/// The simulation of a prepared run. Open loop (the dissertation's, `planning.recovery =
/// false`, or a run that was not planned): the trajectory replayed as it is. Closed loop (a
/// planned climb with `planning.recovery`): whenever a grip is missed or breaks, the holds
/// still held and the current pose become the start of a new plan to the top
/// (`climb_plan::replan`), replayed from the current time; a `replan` event records the
/// reason, the new stance and route, or why no re-plan exists (the robot then holds still for
/// `SETTLE_AFTER_S` and the run ends). The scene's hold faults act in both.
pub(crate) fn simulate(
    world: &World,
    robot: &ClimbingRobot,
    sim_model: &Arc<SimModel>,
    prepared: &Prepared,
    run_options: &climb_sim::RunOptions,
    progress: &mut dyn FnMut(f64, f64),
) -> Result<Simulated, PipelineError> {
    let mut replayer = Replayer::new(
        sim_model,
        &prepared.start,
        prepared.trajectory.as_ref(),
        run_options,
        &world.name,
    )?;
    replayer.set_breaks(hold_breaks(world))?;
    let recover = prepared.plan.is_some() && world.planning.recovery;
    let mut recovery = Recovery {
        world,
        robot,
        sim_model,
        belief: believed_holds(world),
        replans: Vec::new(),
        correction_replans: 0,
        failed: None,
        replanning_s: 0.0,
    };
    loop {
        let stop = replayer.advance(recover && recovery.failed.is_none(), progress)?;
        let Stop::Trigger(trigger) = stop else {
            break;
        };
        recovery.respond(&mut replayer, &trigger)?;
    }
    Ok(Simulated {
        run: replayer.finish(),
        recovery_failed: recovery.failed,
        replanning_s: recovery.replanning_s,
        replans: recovery.replans,
    })
}

/// The scene's `[[simulation.faults]]` that break a hold off the wall.
fn hold_breaks(world: &World) -> Vec<HoldBreak> {
    world
        .sim
        .faults
        .iter()
        .filter_map(|f| {
            f.breaks_at_s.map(|at_s| HoldBreak {
                hold: f.hold.clone(),
                at_s,
            })
        })
        .collect()
}

/// The planner's belief of the wall: the holds it planned on (belief errors included).
fn believed_holds(world: &World) -> Vec<Hold> {
    Hold::of_world(&world.believed())
}

/// The state of the recovery loop across the triggers of one run.
struct Recovery<'a> {
    world: &'a World,
    robot: &'a ClimbingRobot,
    sim_model: &'a Arc<SimModel>,
    /// Where the planner believes the holds are (a missed ring moves to where it was felt).
    belief: Vec<Hold>,
    replans: Vec<Replan>,
    /// How many of them followed a corrected grip.
    correction_replans: usize,
    failed: Option<String>,
    replanning_s: f64,
}

impl Recovery<'_> {
    /// Answer a trigger (a missed or broken grip): a re-plan from the simulated state, or the
    /// reason there is none (the robot then holds its pose). A grip made on a hold the head
    /// camera saw off the plan re-plans from the grip with the hold where it was seen; when
    /// that finds nothing, the plan goes on.
    fn respond(
        &mut self,
        replayer: &mut Replayer,
        trigger: &SimEvent,
    ) -> Result<(), PipelineError> {
        let corrected = trigger.kind == SimEventKind::Grip;
        let reason = match corrected {
            true => self.seen(replayer, trigger),
            false => self.reason(trigger),
        };
        if corrected && self.correction_replans >= MAX_CORRECTION_REPLANS {
            return Ok(());
        }
        let replans = self.replans.len() - self.correction_replans;
        if !corrected && replans >= MAX_REPLANS {
            let why = format!("{MAX_REPLANS} re-plans already (MAX_REPLANS)");
            self.failed = Some(self.give_up(replayer, trigger, &reason, why)?);
            return Ok(());
        }
        let broken = replayer.broken_holds().to_vec();
        let holds: Vec<Hold> = self
            .belief
            .iter()
            .filter(|h| !broken.iter().any(|b| b == h.id.as_str()))
            .cloned()
            .collect();
        let start = self.replan_start(replayer, trigger);
        let t = Instant::now();
        let r = climb_plan::replan::replan_world(self.robot, self.world, &holds, &start)?;
        self.replanning_s += t.elapsed().as_secs_f64();
        match r {
            Ok(r) => {
                self.correction_replans += usize::from(corrected);
                let event = replan_event(trigger, &reason, &start, &r, t.elapsed().as_secs_f64());
                replayer.replan(event, &Resolved::in_model_order(r.trajectory))?;
                self.replans.push(Replan {
                    t_s: start.t_s,
                    reason,
                    start_grips: Limb::ALL
                        .iter()
                        .filter_map(|&l| Some((l, HoldId::from(start.grips[l].clone()?))))
                        .collect(),
                    regrip: r.regrip,
                    stance: r.stance,
                    route: r.route,
                    limb_moves: r.limb_moves,
                    stances: r.plan.stances,
                });
            }
            Err(no) if corrected => replayer.record(SimEvent {
                t_s: replayer.time(),
                kind: SimEventKind::Replan,
                limb: trigger.limb,
                hold: trigger.hold.clone(),
                detail: Some(format!("{reason}: no re-plan, the plan goes on: {}", no.0)),
            }),
            Err(no) => {
                self.failed = Some(self.give_up(replayer, trigger, &reason, no.0)?);
            }
        }
        Ok(())
    }

    /// What a corrected grip saw, for the `replan` event; the planner now has the hold where
    /// the camera saw it.
    fn seen(&mut self, replayer: &Replayer, trigger: &SimEvent) -> String {
        let limb = trigger.limb.map_or("a limb".to_string(), Limb::label);
        let hold = trigger.hold.clone().unwrap_or_default();
        let Some((seen, size)) = trigger.limb.and_then(|l| replayer.seen_hold(l)) else {
            return format!("the {limb} gripped {hold}");
        };
        if let Some(b) = self.belief.iter_mut().find(|b| b.id.as_str() == hold) {
            b.p = seen;
        }
        format!(
            "the {limb} gripped {hold}, seen by the head camera {:.1} mm from where it was planned",
            size * 1000.0
        )
    }

    /// What happened, for the `replan` event; a missed ring has been felt, so the planner now
    /// has it where it is.
    fn reason(&mut self, trigger: &SimEvent) -> String {
        let limb = trigger.limb.map_or("a limb".to_string(), Limb::label);
        let hold = trigger.hold.clone().unwrap_or_default();
        let mut reason = match trigger.kind {
            SimEventKind::GripMissed => format!("the {limb} missed {hold}"),
            _ => format!("the {limb}'s grip on {hold} broke"),
        };
        if trigger.kind == SimEventKind::GripMissed
            && let (Some(b), Some(p)) = (
                self.belief.iter_mut().find(|b| b.id.as_str() == hold),
                self.sim_model.holds.get(&hold),
            )
        {
            let err = (b.p - p).norm();
            if err > 1e-9 {
                reason.push_str(&format!(
                    " (re-detected {:.1} mm from where it was planned)",
                    err * 1000.0
                ));
            }
            b.p = *p;
        }
        reason
    }

    /// The start of a re-plan: the simulated state, its held grips, and the missed hold.
    fn replan_start(&self, replayer: &Replayer, trigger: &SimEvent) -> ReplanStart {
        let state = replayer.state();
        ReplanStart {
            t_s: replayer.time(),
            grips: std::array::from_fn(|k| {
                state.grips[k]
                    .active
                    .then(|| state.grips[k].hold.clone())
                    .flatten()
            }),
            world_from_root: state.world_from_root,
            q: state.q.clone(),
            target: (trigger.kind == SimEventKind::GripMissed)
                .then(|| trigger.hold.clone().unwrap_or_default()),
            top_row: self.world.top_row(),
        }
    }

    /// Record that no re-plan exists and hold the pose reached until the run ends; returns the
    /// summary's `recovery_failed`.
    fn give_up(
        &self,
        replayer: &mut Replayer,
        trigger: &SimEvent,
        reason: &str,
        why: String,
    ) -> Result<String, PipelineError> {
        let now = replayer.time();
        let q = replayer.state().q;
        replayer.record(SimEvent {
            t_s: now,
            kind: SimEventKind::Replan,
            limb: trigger.limb,
            hold: trigger.hold.clone(),
            detail: Some(format!("{reason}: no re-plan: {why}")),
        });
        replayer.replace_trajectory(&Resolved::in_model_order(Trajectory {
            joints: self
                .robot
                .model()
                .dof_names()
                .iter()
                .map(|s| s.to_string())
                .collect(),
            interpolation: Interpolation::Linear,
            waypoints: vec![Waypoint { t_s: now, q_rad: q }],
            events: Vec::new(),
            source: None,
        }))?;
        Ok(format!(
            "no re-plan from the simulated state at t = {now:.3} s after {reason}: {why}"
        ))
    }
}

/// The `replan` event of a re-plan found in `planned_s` of wall time.
fn replan_event(
    trigger: &SimEvent,
    reason: &str,
    start: &ReplanStart,
    r: &Replanned,
    planned_s: f64,
) -> SimEvent {
    let stance = r
        .stance
        .iter()
        .map(|(l, h)| format!("{l} {h}"))
        .collect::<Vec<_>>()
        .join(", ");
    let regrip = r
        .regrip
        .as_ref()
        .map(|(l, h)| format!("the {l} takes {h}, then "))
        .unwrap_or_default();
    SimEvent {
        t_s: start.t_s,
        kind: SimEventKind::Replan,
        limb: trigger.limb,
        hold: r.regrip.as_ref().map(|(_, h)| h.to_string()),
        detail: Some(format!(
            "{reason}: re-planned from the simulated state ({}): {regrip}stance {stance}; route {} ({} limb moves, planned in {:.2} s)",
            start_grips_text(&start.grips),
            r.route.join(" → "),
            r.limb_moves,
            planned_s
        )),
    }
}

/// "l_hand H3, r_hand free, …" for a re-plan's event.
fn start_grips_text(grips: &[Option<String>; 4]) -> String {
    Limb::ALL
        .iter()
        .map(|l| format!("{} {}", l, grips[l.index()].as_deref().unwrap_or("free")))
        .collect::<Vec<_>>()
        .join(", ")
}
