//! What the contact planner hands out: the plan, or why none was found, and the assembly of
//! a found path of stances into the plan.

use climb_model::nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use climb_robot::{ClimbingRobot, HoldId, Limb, RobotState};
use climb_scene::trajectory::{Event, EventKind, Trajectory, Waypoint};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::fmt;

use super::checker::{Pose, Verdict};
use super::moves::{MAX_WAYPOINT_DT_S, Move};
use super::rules::{Hold, Stance, hold_ids};
use super::search::moved_limb;
use crate::PlanError;

/// Which test stopped a stance or a move.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailedTest {
    /// The limbs cannot reach the holds (IK or the reach prefilter).
    Reach,
    /// The contacts cannot carry the body: a hook's force outside its cone, or a foot's
    /// outside its friction cone.
    Balance,
    /// A grip force above the limit.
    GripForce,
    /// A servo torque outside the torque–speed line's margin.
    Torque,
    /// A link in the wall face.
    Clearance,
}

impl fmt::Display for FailedTest {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            FailedTest::Reach => "reach",
            FailedTest::Balance => "balance",
            FailedTest::GripForce => "grip force",
            FailedTest::Torque => "torque",
            FailedTest::Clearance => "clearance",
        })
    }
}

/// A failed check: which test, and a readable detail.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Check {
    pub test: FailedTest,
    pub detail: String,
}

/// The limb and hold that blocked the climb and why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Blocked {
    pub limb: Limb,
    pub hold: HoldId,
    /// The phase of the move (`stance`, `shift`, `unload`, `back off`, `swing`, `approach`,
    /// `load`, `settle`).
    pub phase: String,
    pub test: FailedTest,
    pub detail: String,
}

/// Why no plan was found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactFailure {
    /// The highest stance reached (hold ids by limb), if a start stance was found.
    pub highest: Option<BTreeMap<Limb, HoldId>>,
    /// Its highest hand, m above the floor.
    pub highest_hand_z_m: f64,
    /// The top row's height, m.
    pub top_z_m: f64,
    /// For the highest stance: the move upward that failed, if one was tried.
    pub blocked: Option<Blocked>,
    /// Stances expanded by the search.
    pub expanded: usize,
    /// Extra words (no start stance, search limit).
    pub note: String,
    /// How many stance and move checks failed, by `phase: test`.
    pub failures: BTreeMap<String, usize>,
}

impl fmt::Display for ContactFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "contact planner: no climb to the top row: {}", self.note)?;
        if let Some(h) = &self.highest {
            let s: Vec<String> = h.iter().map(|(l, id)| format!("{l} {id}")).collect();
            write!(
                f,
                "; highest stance {} (hand at {:.3} m, top row at {:.3} m)",
                s.join(", "),
                self.highest_hand_z_m,
                self.top_z_m
            )?;
        }
        if let Some(b) = &self.blocked {
            write!(
                f,
                "; {} to {} failed the {} test during {}: {}",
                b.limb, b.hold, b.test, b.phase, b.detail
            )?;
        }
        let c: Vec<String> = self
            .failures
            .iter()
            .map(|(k, n)| format!("{k} ×{n}"))
            .collect();
        write!(
            f,
            " ({} stances expanded; failed checks: {})",
            self.expanded,
            c.join(", ")
        )
    }
}

/// Errors of the contact planner.
#[derive(Debug, thiserror::Error)]
pub enum ContactError {
    /// The search found no climb (not a bad input).
    #[error("{0}")]
    NoPlan(Box<ContactFailure>),
    /// The model or the inputs cannot be used.
    #[error(transparent)]
    Plan(#[from] PlanError),
}

impl From<climb_model::ModelError> for ContactError {
    fn from(e: climb_model::ModelError) -> Self {
        ContactError::Plan(PlanError::Model(e))
    }
}

/// The start of a planned climb, SI: the pose the simulator starts from as it is.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartPose {
    /// Hold id by limb.
    pub start_holds: BTreeMap<Limb, HoldId>,
    /// Root position, m, and orientation as a unit quaternion (x, y, z, w).
    pub base_position_m: [f64; 3],
    pub base_quaternion_xyzw: [f64; 4],
    /// Joint angles in model order, rad, and by joint name in degrees (a scene's
    /// `robot.joints_deg`).
    pub q_rad: Vec<f64>,
    pub joints_deg: BTreeMap<String, f64>,
}

impl StartPose {
    /// Pose of the root link.
    pub fn world_from_root(&self) -> Isometry3<f64> {
        let [x, y, z, w] = self.base_quaternion_xyzw;
        Isometry3::from_parts(
            Translation3::from(self.base_position_m),
            UnitQuaternion::new_unchecked(Quaternion::new(w, x, y, z)),
        )
    }

    /// The robot at the start, gripping its start holds.
    pub fn state(&self) -> RobotState {
        RobotState {
            world_from_root: self.world_from_root(),
            q: self.q_rad.clone(),
            grips: Limb::ALL.map(|l| self.start_holds.get(&l).map(|h| h.to_string())),
        }
    }
}

/// One stance of the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannedStance {
    pub holds: BTreeMap<Limb, HoldId>,
    /// When the settled stance is reached in the trajectory, s.
    pub t_s: f64,
    pub base_position_m: [f64; 3],
    pub q_rad: Vec<f64>,
    /// Contact forces (ring on robot) the gravity compensation plans, N, in [`Limb`] order.
    pub forces_n: Vec<[f64; 3]>,
    /// Largest static servo torque over its limit ([`ContactRules::torque_max_nm`]).
    pub torque_ratio: f64,
}

/// A contact plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactPlan {
    pub start: StartPose,
    pub stances: Vec<PlannedStance>,
    pub trajectory: Trajectory,
    /// Stances the search popped, and stance/move checks run.
    pub expanded: usize,
    pub stance_checks: usize,
    pub move_checks: usize,
    /// Planning time, s.
    pub planning_s: f64,
}

#[allow(clippy::too_many_arguments)]
pub(super) fn assemble(
    robot: &ClimbingRobot,
    holds: &[Hold],
    path: &[Stance],
    stances: &HashMap<Stance, Result<(Pose, Verdict), Check>>,
    moves: &HashMap<(Stance, Stance), Result<Move, Blocked>>,
    expanded: usize,
    stance_checks: usize,
    move_checks: usize,
    started: std::time::Instant,
) -> Result<ContactPlan, ContactError> {
    let get = |s: &Stance| stances[s].as_ref().expect("path stances are feasible");
    let ids = |s: &Stance| hold_ids(holds, s);
    let (p0, v0) = get(&path[0]);
    let mut t = 0.0;
    let mut waypoints = vec![Waypoint {
        t_s: 0.0,
        q_rad: p0.q.clone(),
    }];
    let push = |t: f64, q: &[f64], w: &mut Vec<Waypoint>| {
        w.push(Waypoint {
            t_s: (t * 1e6).round() / 1e6,
            q_rad: q.to_vec(),
        })
    };
    for _ in 0..5 {
        t += MAX_WAYPOINT_DT_S;
        push(t, &p0.q, &mut waypoints);
    }
    let mut events = Vec::new();
    let record = |s: &Stance, t: f64, pose: &Pose, v: &Verdict| PlannedStance {
        holds: ids(s),
        t_s: t,
        base_position_m: pose.base.translation.vector.into(),
        q_rad: pose.q.clone(),
        forces_n: v.forces_n.clone(),
        torque_ratio: v.torque_ratio,
    };
    let mut out = vec![record(&path[0], t, p0, v0)];
    for w in path.windows(2) {
        let m = moves[&(w[0], w[1])]
            .as_ref()
            .expect("path moves are feasible");
        let limb = moved_limb(&w[0], &w[1]);
        events.push(Event {
            t_s: ((t + m.release_t) * 1e6).round() / 1e6,
            kind: EventKind::Release,
            limb,
            hold: None,
        });
        events.push(Event {
            t_s: ((t + m.grip_t) * 1e6).round() / 1e6,
            kind: EventKind::Grip,
            limb,
            hold: Some(holds[w[1][limb]].id.clone()),
        });
        let mut tt = t;
        for s in &m.samples {
            tt += s.dt;
            push(tt, &s.q, &mut waypoints);
        }
        t += m.duration;
        let (pb, vb) = get(&w[1]);
        out.push(record(&w[1], t, pb, vb));
    }
    let last_q = waypoints.last().unwrap().q_rad.clone();
    for _ in 0..10 {
        t += MAX_WAYPOINT_DT_S;
        push(t, &last_q, &mut waypoints);
    }
    let model = robot.model();
    let names = model.dof_names();
    let r = p0.base.rotation.quaternion().coords;
    let start = StartPose {
        start_holds: ids(&path[0]),
        base_position_m: p0.base.translation.vector.into(),
        base_quaternion_xyzw: [r.x, r.y, r.z, r.w],
        q_rad: p0.q.clone(),
        joints_deg: names
            .iter()
            .zip(&p0.q)
            .map(|(n, q)| (n.to_string(), q.to_degrees()))
            .collect(),
    };
    Ok(ContactPlan {
        start,
        stances: out,
        trajectory: crate::linear_trajectory(model, waypoints, events),
        expanded,
        stance_checks,
        move_checks,
        planning_s: started.elapsed().as_secs_f64(),
    })
}
