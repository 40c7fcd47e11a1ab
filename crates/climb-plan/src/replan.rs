//! Re-planning from a simulated state: when a grip is missed or breaks during `climb run`, the
//! holds still held and the current pose become the start of a new contact plan to the same
//! goal (a hand on a top-row hold).
//!
//! - **Four contacts held**: the new plan starts at that stance (the contact planner's
//!   [`contact::plan_from`]), after a blend from the simulated joint angles to the stance's
//!   solved pose.
//! - **Three contacts held** (a grip missed, or one broke): the free limb first takes a hold —
//!   the one it went for, at its re-detected position, then the other holds nearest it — with
//!   the contact planner's own checked move ([`contact::Checker::plan_move`]) from a stance in
//!   which the free limb stands on a virtual hold where its frame is now; from the four-contact
//!   stance so made the contact planner plans on. The first candidate from which a climb
//!   exists is taken.
//! - Fewer than three: no re-plan (two limbs cannot free a third to climb).
//!
//! The new trajectory is in simulated time: it starts at the state's time from its joint
//! angles (no jump), so the simulator replays it from where it is.

use climb_model::nalgebra::{Isometry3, Point3};
use climb_robot::{ClimbingRobot, HoldId, Limb};
use climb_scene::trajectory::{Event, EventKind, Interpolation, Trajectory, Waypoint};
use std::collections::BTreeMap;

use crate::PlanError;
use crate::contact::{
    self, ContactError, ContactPlan, ContactRules, Hold, Pose, SearchParams, Stance,
};

/// Candidate holds tried for a free limb before giving up (each costs a move check and, when
/// the move passes, a whole search).
pub const MAX_REGRIP_CANDIDATES: usize = 6;
/// Shortest blend from the simulated joint angles onto a four-contact stance's pose, s
/// (the contact planner's shortest moving phase, `contact::MIN_PHASE_S`).
pub const BLEND_MIN_S: f64 = 0.4;

/// The simulated state a re-plan starts from.
#[derive(Debug, Clone)]
pub struct ReplanStart {
    /// Simulated time, s: the new trajectory starts here.
    pub t_s: f64,
    /// The hold each limb grips now (`Limb::index` order: l_hand, r_hand, l_foot, r_foot).
    pub grips: [Option<String>; 4],
    /// Root pose and joint angles (model order, rad) now.
    pub world_from_root: Isometry3<f64>,
    pub q: Vec<f64>,
    /// The hold the free limb went for (a missed grip): tried first.
    pub target: Option<String>,
    /// The goal: the wall's top-row hold ids (`World::top_row`, the one definition the
    /// summary's `reached_top` uses), which may no longer all be among the holds.
    pub top_row: Vec<String>,
}

impl ReplanStart {
    /// Whether a hold is on the wall's top row.
    pub fn on_top_row(&self, id: &HoldId) -> bool {
        self.top_row.iter().any(|t| t == id.as_str())
    }
}

/// A re-plan.
#[derive(Debug, Clone)]
pub struct Replanned {
    /// The motion from the state's time on, in simulated time.
    pub trajectory: Trajectory,
    /// The four-contact stance the new plan climbs from, limb → hold.
    pub stance: BTreeMap<Limb, HoldId>,
    /// The free limb's new hold, when three contacts were held: (limb, hold).
    pub regrip: Option<(Limb, HoldId)>,
    /// The right hand's holds of the new plan, in order.
    pub route: Vec<String>,
    /// Limb moves of the new plan (the re-grip included).
    pub limb_moves: usize,
    /// The contact plan from the four-contact stance.
    pub plan: ContactPlan,
}

/// Why no re-plan exists: a value (the run goes on without one and reports it).
#[derive(Debug, Clone, PartialEq)]
pub struct NoReplan(pub String);

impl std::fmt::Display for NoReplan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

fn round_us(t: f64) -> f64 {
    (t * 1e6).round() / 1e6
}

/// Re-plan a climb on `holds` (the planner's belief of the wall now: re-detected positions,
/// broken holds left out) from `start`. `Ok(Err(NoReplan))`: no climb from this state.
pub fn replan(
    robot: &ClimbingRobot,
    holds: &[Hold],
    rules: &ContactRules,
    sp: &SearchParams,
    start: &ReplanStart,
) -> Result<Result<Replanned, NoReplan>, PlanError> {
    if start.q.len() != robot.model().dof() {
        return Err(PlanError::arg(
            "q",
            start.q.len(),
            "the state's joint angles must have the model's DOF",
        ));
    }
    if !holds.iter().any(|h| start.on_top_row(&h.id)) {
        return Ok(Err(NoReplan(format!(
            "no top-row hold is left ({} broke off)",
            start.top_row.join(", ")
        ))));
    }
    let index = |id: &str| holds.iter().position(|h| h.id.as_str() == id);
    let held: [Option<usize>; 4] =
        std::array::from_fn(|l| start.grips[l].as_deref().and_then(index));
    let n_held = held.iter().flatten().count();
    let pose_now = Pose {
        base: start.world_from_root,
        q: start.q.clone(),
    };
    match n_held {
        4 => {
            let s: Stance = std::array::from_fn(|l| held[l].expect("four held"));
            from_stance(robot, holds, rules, sp, start, s, None)
        }
        3 => {
            let free = Limb::ALL
                .into_iter()
                .find(|&l| held[l].is_none())
                .expect("one free");
            regrip(robot, holds, rules, sp, start, &held, free, &pose_now)
        }
        n => Ok(Err(NoReplan(format!(
            "only {n} limb(s) hold the robot; a re-plan needs three"
        )))),
    }
}

/// The climb from four-contact stance `s`: a blend from the state onto its pose, then the
/// contact planner's plan (`lead`: a re-grip move before the blend's place, see [`regrip`]).
fn from_stance(
    robot: &ClimbingRobot,
    holds: &[Hold],
    rules: &ContactRules,
    sp: &SearchParams,
    start: &ReplanStart,
    s: Stance,
    lead: Option<Lead>,
) -> Result<Result<Replanned, NoReplan>, PlanError> {
    let plan = match contact::plan_from(robot, holds, rules, sp, Some(s)) {
        Ok(p) => p,
        Err(ContactError::NoPlan(f)) => return Ok(Err(NoReplan(f.to_string()))),
        Err(ContactError::Plan(e)) => return Err(e),
    };
    // The planner's goal is the top row of the holds it was given: with holds gone that may
    // be lower than the wall's.
    let last = plan.stances.last().map(|st| &st.holds);
    let on_top = last.is_some_and(|h| {
        [Limb::LHand, Limb::RHand]
            .iter()
            .any(|l| h.get(l).is_some_and(|id| start.on_top_row(id)))
    });
    if !on_top {
        return Ok(Err(NoReplan(format!(
            "the holds left lead no hand to the top row ({})",
            start.top_row.join(", ")
        ))));
    }
    let (mut waypoints, mut events, t, regrip) = lead_in(start, holds, rules, &s, lead, &plan);
    let moves = plan.stances.len().saturating_sub(1) + usize::from(regrip.is_some());
    let last = waypoints.last().map_or(t, |w| w.t_s);
    for w in &plan.trajectory.waypoints {
        let tw = round_us(t + w.t_s);
        if tw > last {
            waypoints.push(Waypoint {
                t_s: tw,
                q_rad: w.q_rad.clone(),
            });
        }
    }
    for e in &plan.trajectory.events {
        events.push(Event {
            t_s: round_us(t + e.t_s),
            ..e.clone()
        });
    }
    let mut route: Vec<String> = Vec::new();
    for st in &plan.stances {
        if let Some(h) = st.holds.get(&Limb::RHand)
            && route.last().map(String::as_str) != Some(h.as_str())
        {
            route.push(h.to_string());
        }
    }
    let stance = contact::hold_ids(holds, &s);
    Ok(Ok(Replanned {
        trajectory: Trajectory {
            joints: plan.trajectory.joints.clone(),
            interpolation: Interpolation::Linear,
            waypoints,
            events,
            source: None,
        },
        stance,
        regrip,
        route,
        limb_moves: moves,
        plan,
    }))
}

/// A lead-in's waypoints and events, the time the plan starts at, and the re-grip.
type LeadIn = (Vec<Waypoint>, Vec<Event>, f64, Option<(Limb, HoldId)>);

/// The motion from the state onto the new plan's start: the re-grip move `lead` when there
/// is one, else a blend onto the plan's first pose at its joint speed. Its waypoints and
/// events in simulated time, the time the plan starts at, and the re-grip (limb, hold).
fn lead_in(
    start: &ReplanStart,
    holds: &[Hold],
    rules: &ContactRules,
    s: &Stance,
    lead: Option<Lead>,
    plan: &ContactPlan,
) -> LeadIn {
    let t0 = start.t_s;
    let mut waypoints = vec![Waypoint {
        t_s: round_us(t0),
        q_rad: start.q.clone(),
    }];
    let mut events = Vec::new();
    let mut t = t0;
    let mut regrip = None;
    match lead {
        Some(lead) => {
            for (dt, q) in &lead.samples {
                t += dt;
                waypoints.push(Waypoint {
                    t_s: round_us(t),
                    q_rad: q.clone(),
                });
            }
            events.push(Event {
                t_s: round_us(t0 + lead.grip_t_s),
                kind: EventKind::Grip,
                limb: lead.limb,
                hold: Some(holds[s[lead.limb]].id.clone()),
            });
            regrip = Some((lead.limb, holds[s[lead.limb]].id.clone()));
        }
        None => {
            // Blend onto the stance's pose at the planner's joint speed.
            let first = &plan.trajectory.waypoints[0].q_rad;
            let dq = start
                .q
                .iter()
                .zip(first)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            t += (dq / rules.speed_rad_s()).max(BLEND_MIN_S);
            waypoints.push(Waypoint {
                t_s: round_us(t),
                q_rad: first.clone(),
            });
        }
    }
    (waypoints, events, t, regrip)
}

/// A checked move of the free limb onto a hold, before the new plan.
struct Lead {
    limb: Limb,
    samples: Vec<(f64, Vec<f64>)>,
    grip_t_s: f64,
}

/// Three contacts held: put the free limb on a hold, then plan on.
#[allow(clippy::too_many_arguments)]
fn regrip(
    robot: &ClimbingRobot,
    holds: &[Hold],
    rules: &ContactRules,
    sp: &SearchParams,
    start: &ReplanStart,
    held: &[Option<usize>; 4],
    free: Limb,
    pose_now: &Pose,
) -> Result<Result<Replanned, NoReplan>, PlanError> {
    // The free limb stands on a virtual hold where its frame is now.
    let mut with_virtual = holds.to_vec();
    let poses = robot.model().link_poses(&pose_now.base, &pose_now.q)?;
    let here: Point3<f64> = robot.limb_point(&poses, free);
    with_virtual.push(Hold::ring("(free limb)", here));
    let virt = holds.len();
    let c = contact::Checker::new(robot, &with_virtual, rules.clone()).map_err(|e| match e {
        ContactError::Plan(e) => e,
        ContactError::NoPlan(f) => PlanError::arg("holds", virt, f.to_string()),
    })?;
    let mut a: Stance = held.map(|h| h.unwrap_or(virt));
    a[free] = virt;
    // Candidates: the hold it went for, then the nearest within a move's reach.
    let mut cands: Vec<(f64, usize)> = holds
        .iter()
        .enumerate()
        .filter(|(h, _)| !held.contains(&Some(*h)))
        .map(|(h, hold)| {
            let first = start.target.as_deref() == Some(hold.id.as_str());
            (if first { -1.0 } else { (hold.p - here).norm() }, h)
        })
        .filter(|(d, _)| *d <= sp.max_move_m)
        .collect();
    cands.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut why: Vec<String> = Vec::new();
    let mut tried = 0;
    for (_, h) in cands {
        let mut b = a;
        b[free] = h;
        if !c.prefilter(&b) {
            continue;
        }
        if tried >= MAX_REGRIP_CANDIDATES {
            break;
        }
        tried += 1;
        let id = &holds[h].id;
        let pb = match c.stance_pose(&b) {
            Ok((p, _)) => p,
            Err(e) => {
                why.push(format!("{} to {id}: stance {}: {}", free, e.test, e.detail));
                continue;
            }
        };
        let mv = match c.plan_move(&a, pose_now, &b, &pb) {
            Ok(m) => m,
            Err(e) => {
                why.push(format!(
                    "{} to {id}: {} {}: {}",
                    free, e.phase, e.test, e.detail
                ));
                continue;
            }
        };
        let lead = Lead {
            limb: free,
            samples: mv.samples().map(|(dt, q)| (dt, q.to_vec())).collect(),
            grip_t_s: mv.grip_t_s(),
        };
        match from_stance(robot, holds, rules, sp, start, b, Some(lead))? {
            Ok(r) => return Ok(Ok(r)),
            Err(no) => why.push(format!("from {} on {id}: {no}", free)),
        }
    }
    if why.is_empty() {
        why.push(format!(
            "no free hold within {:.0} mm of the {} that a stance allows",
            sp.max_move_m * 1000.0,
            free
        ));
    }
    Ok(Err(NoReplan(format!(
        "the {} holds nothing and no hold takes it on to a climb ({})",
        free,
        why.join("; ")
    ))))
}

/// [`replan`] under a world's rules and search settings, the ones `contact::plan_world`
/// plans with.
pub fn replan_world(
    robot: &ClimbingRobot,
    world: &climb_scene::World,
    holds: &[Hold],
    start: &ReplanStart,
) -> Result<Result<Replanned, NoReplan>, PlanError> {
    let (rules, sp) = world_settings(world);
    replan(robot, holds, &rules, &sp, start)
}

/// The contact rules and search settings a re-plan of `world` uses: the first plan's.
fn world_settings(world: &climb_scene::World) -> (ContactRules, SearchParams) {
    (
        ContactRules::from_world(world),
        SearchParams::from_world(world),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_replan_searches_under_the_first_plans_settings() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let mut scene = climb_scene::Scene::from_file(root.join("scenes/pegboard.toml")).unwrap();
        scene.planning.max_rise_mm = 80.0;
        scene.planning.right_hand_goal = true;
        let world = climb_scene::World::from_scene(&scene);
        let first = SearchParams::from_world(&world);
        assert_eq!(first.max_rise_m, Some(0.08));
        assert!(first.right_hand_goal);
        assert_eq!(first.hole_pitch_m, world.wall.hole_pitch_m);
        let (rules, sp) = world_settings(&world);
        assert_eq!(sp, first);
        assert_eq!(rules, ContactRules::from_world(&world));
        assert_eq!(rules, ContactRules::from_scene(&scene));
    }
}
