//! A multi-step contact planner over stances (Bretl et al., "Motion planning of multi-limbed
//! robots subject to equilibrium constraints"; `shared/notes/planning-beyond.md`).
//!
//! - A **stance** assigns the four limbs (`l_hand, r_hand, l_foot, r_foot`) to four distinct
//!   holds; neighbouring stances differ in one limb (a 4 → 3 → 4 contact move).
//! - **Search**: weighted A* from a start stance on the lowest holds to any stance with a hand
//!   on a top-row hold ([`top_row`]), with the height heuristic "remaining height of the
//!   highest hand over the largest hand gain of one move". Neighbours are generated with cheap
//!   geometric prefilters only (reach discs from the shoulders and hips, hands above feet, left
//!   and right not crossed); the whole-body stance and the move to it are checked lazily, when
//!   the search pops the neighbour, and cached by stance and by move. A wall with no climb
//!   at [`MIN_HAND_FOOT_SPAN_M`] is searched again at [`RELAXED_HAND_FOOT_SPAN_M`].
//! - **Stance feasibility** ([`Checker`]): whole-body IK over the floating base — the base
//!   placed at seeds in front of the holds (nearest the wall first, [`STANCE_SEEDS_M`],
//!   [`STANCE_SIDE_M`]) and all four limbs solved there by `climb_model::ik::solve_stance`,
//!   pulled toward the posture the simulator holds with little torque. (The solver's own free
//!   base drifts to 0.11 m off the rings, where the shoulders need 0.74–0.94 of their limit;
//!   the seeds near the wall give 0.16–0.55.) Then the simulator's own contact model: the gravity compensation's weight
//!   split (weighted least-norm forces, hands weight 1, feet 0.25, the moving limb's share
//!   ramped to zero) must keep every hook's force inside a cone about +z narrower than the
//!   simulator's, every grip force below the break limit with a margin, every servo torque
//!   `τ = G − ΣJᵀf` inside the torque–speed line at the planned speed with a margin, and every
//!   link that is not gripping clear of the wall face. The numbers are one [`ContactRules`].
//! - **Move feasibility**: the motion itself — shift (four contacts, the body moves so the
//!   moving limb can be unloaded), unload, release, back off the ring, swing clear of the wall,
//!   approach, grip, load, settle — is generated and every sample is checked with the same
//!   tests on the contacts that hold at that moment. The accepted motion is the one emitted.
//! - **Output** ([`ContactPlan`]): the stances, one joint trajectory (waypoints every ≤ 0.1 s,
//!   grip and release events) and the start pose; or a [`ContactFailure`] naming the highest
//!   stance reached and, for the limb and hold that blocked it, the test that failed.

use climb_model::nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use climb_model::{LinkId, Model, Shape, ik};
use climb_scene::Scene;
use climb_scene::trajectory::{Event, EventKind, Interpolation, Trajectory, Waypoint};
use serde::{Deserialize, Serialize};
use std::cell::RefCell;
use std::cmp::Ordering;
use std::collections::{BTreeMap, BinaryHeap, HashMap};
use std::fmt;

use crate::PlanError;

/// Limb names in the order of a [`Stance`].
pub const LIMBS: [&str; 4] = ["l_hand", "r_hand", "l_foot", "r_foot"];

/// Hold indices of the four limbs in [`LIMBS`] order.
pub type Stance = [usize; 4];

/// The contact model the planner checks, shared with the simulator's rules. The planner's
/// numbers are stricter than the simulator's by the margins named here.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactRules {
    /// Half-angle of the cone about +z a hook's force (the ring's force on the robot) must lie
    /// in, rad. The simulator lets go of a hook whose load lies outside 90° (its
    /// `hook_cone_deg`) by more than 0.5 N; the planner keeps 30° of margin inside it.
    pub hook_cone_rad: f64,
    /// Largest force on one grip, N: the simulator breaks a grip above 40 N; half of it leaves
    /// room for the dynamic loads of a move.
    pub grip_force_max_n: f64,
    /// Foot friction coefficient: a foot's force must have |f_t| ≤ μ f_n about +z with f_n ≥ 0
    /// when `Some`; `None` lets a foot pull (the simulator's feet are spherical joints).
    pub foot_mu: Option<f64>,
    /// Servo stall torque and no-load speed (the DC-motor line), N·m and rad/s.
    pub stall_torque_nm: f64,
    pub no_load_speed_rad_s: f64,
    /// Joints move at most at this fraction of the no-load speed.
    pub speed_fraction: f64,
    /// Static torques stay within this fraction of the torque the line leaves at the planned
    /// speed: the rest covers the servos' dynamic loads and the PD corrections.
    pub torque_fraction_max: f64,
    /// Weights of a hand and a foot in the gravity compensation's force split (the simulator's
    /// 1 and `FOOT_WEIGHT_SHARE` = 0.25).
    pub hand_weight: f64,
    pub foot_weight: f64,
    /// Links that do not grip keep this far in front of the wall face y = 0, m.
    pub wall_clearance_m: f64,
    /// The simulator's load ramp before a release and after a grip (`LOAD_RAMP_S`) and the
    /// hook seating time (`HOOK_SEAT_S`), s.
    pub load_ramp_s: f64,
    pub hook_seat_s: f64,
    /// Ring centres' distance in front of the wall face, m.
    pub standoff_m: f64,
    /// Gravity, m/s².
    pub gravity_m_s2: Vector3<f64>,
}

impl Default for ContactRules {
    fn default() -> Self {
        ContactRules {
            hook_cone_rad: 60f64.to_radians(),
            grip_force_max_n: 20.0,
            foot_mu: None,
            stall_torque_nm: 1.373,
            no_load_speed_rad_s: 7.48,
            speed_fraction: 0.25,
            torque_fraction_max: 0.9,
            hand_weight: 1.0,
            foot_weight: 0.25,
            wall_clearance_m: 0.003,
            load_ramp_s: 0.5,
            hook_seat_s: 0.3,
            standoff_m: 0.02,
            gravity_m_s2: Vector3::new(0.0, 0.0, -9.80665),
        }
    }
}

/// The planner keeps hooks this far inside the scene's hook cone, rad (30°).
pub const HOOK_CONE_MARGIN_RAD: f64 = std::f64::consts::FRAC_PI_6;
/// Load a hook may carry outside the planner's cone, N: a fifth of the simulator's 0.5 N
/// (`HOOK_SLIP_N`), so that an unloaded hook's residual force does not count.
pub const HOOK_SLIP_N: f64 = 0.1;
/// Fraction of the scene's grip break force the planner allows on a grip.
pub const GRIP_FORCE_FRACTION: f64 = 0.5;

impl ContactRules {
    /// The rules of a scene: its hook cone less [`HOOK_CONE_MARGIN_RAD`], its break force
    /// times [`GRIP_FORCE_FRACTION`], its servo line, gravity and ring standoff.
    pub fn from_scene(scene: &Scene) -> ContactRules {
        let d = ContactRules::default();
        ContactRules {
            hook_cone_rad: (scene.simulation.hook_cone_deg.to_radians() - HOOK_CONE_MARGIN_RAD)
                .max(0.1),
            grip_force_max_n: scene.simulation.grip_break_force_n * GRIP_FORCE_FRACTION,
            stall_torque_nm: scene.servos.stall_torque_nm,
            no_load_speed_rad_s: scene.servos.no_load_speed_rad_s,
            standoff_m: scene.wall.ring.standoff_mm / 1000.0,
            gravity_m_s2: scene.gravity(),
            ..d
        }
    }

    /// Planned joint speed, rad/s.
    pub fn speed_rad_s(&self) -> f64 {
        self.speed_fraction * self.no_load_speed_rad_s
    }

    /// Largest static torque a servo may hold, N·m.
    pub fn torque_max_nm(&self) -> f64 {
        self.torque_fraction_max * self.stall_torque_nm * (1.0 - self.speed_fraction)
    }
}

/// The top row of a wall: the holds within half a hole pitch of the highest hold, by index.
/// The planner's goal and a run's `reached_top` share this rule.
pub fn top_row(holds_z_m: &[f64], hole_pitch_m: f64) -> Vec<usize> {
    let top = holds_z_m.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    (0..holds_z_m.len())
        .filter(|&i| holds_z_m[i] >= top - 0.5 * hole_pitch_m - 1e-9)
        .collect()
}

/// [`top_row`] of a scene, as hold ids.
pub fn top_row_ids(scene: &Scene) -> Vec<String> {
    let holds = scene.holds_world();
    let z: Vec<f64> = holds.iter().map(|(_, p)| p.z).collect();
    top_row(&z, scene.wall.hole_pitch_mm / 1000.0)
        .into_iter()
        .map(|i| holds[i].0.clone())
        .collect()
}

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
    pub limb: String,
    pub hold: String,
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
    pub highest: Option<BTreeMap<String, String>>,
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

/// A hold as the contact planner sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct Hold {
    pub id: String,
    /// Ring centre, world frame, m.
    pub p: Point3<f64>,
}

/// Search settings.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchParams {
    /// Weight of the heuristic (1 = A*; more = greedier, faster).
    pub heuristic_weight: f64,
    /// Most stances the search pops before giving up.
    pub max_expansions: usize,
    /// Hole pitch, m (for the top-row rule).
    pub hole_pitch_m: f64,
    /// Longest single-limb move considered, m.
    pub max_move_m: f64,
    /// Height the highest hand gains per limb move on average, m: the heuristic's unit
    /// (four moves, one per limb, climb two 70 mm rows). Smaller is greedier.
    pub climb_per_move_m: f64,
    /// The most a limb may rise in one move, m (`None`: up to [`SearchParams::max_move_m`]);
    /// the scene's `planning.max_rise_mm`. A wall's row spacing makes the climb go row by row.
    pub max_rise_m: Option<f64>,
    /// The goal needs the right hand on a top-row hold (the goal of the dissertation's Right
    /// Hand Search, §6.4), not either hand: the scene's `planning.right_hand_goal`.
    pub right_hand_goal: bool,
}

impl Default for SearchParams {
    fn default() -> Self {
        SearchParams {
            heuristic_weight: 2.0,
            max_expansions: 4000,
            hole_pitch_m: 0.035,
            max_move_m: 0.2,
            climb_per_move_m: 0.035,
            max_rise_m: None,
            right_hand_goal: false,
        }
    }
}

/// The start of a planned climb: what a scene copy needs to start there.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartPose {
    /// Hold id by limb.
    pub start_holds: BTreeMap<String, String>,
    pub base_position_m: [f64; 3],
    pub base_rpy_deg: [f64; 3],
    /// Joint angles in model order, rad, and by joint name in degrees (`robot.joints_deg`).
    pub q_rad: Vec<f64>,
    pub joints_deg: BTreeMap<String, f64>,
}

/// One stance of the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannedStance {
    pub holds: BTreeMap<String, String>,
    /// When the settled stance is reached in the trajectory, s.
    pub t_s: f64,
    pub base_position_m: [f64; 3],
    pub q_rad: Vec<f64>,
    /// Contact forces (ring on robot) the gravity compensation plans, N, in [`LIMBS`] order.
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

// ---------------------------------------------------------------------------------------
// The robot and its checks.

/// The posture the stance search is pulled toward: the robot's hang posture
/// ([`climb_robot::khr3hv::HANG_POSTURE`], the one the simulator's start and the motion
/// generation use). The servos hold it with little torque.
pub use climb_robot::khr3hv::HANG_POSTURE as PREFERRED_POSTURE;

/// Limb frames reach their targets within this distance, m: the simulator's own stance
/// tolerance (`climb_sim::stance::STANCE_TOLERANCE_M`), so the start pose is used as is.
pub const IK_TOL_M: f64 = 1e-5;
/// Iteration caps of the fixed-base IK: along a move (seeded by the last sample) and for a
/// stance's base seeds (from the posture; a reachable stance converges in a few tens).
pub const IK_ITERATIONS: usize = 200;
pub const STANCE_IK_ITERATIONS: usize = 60;
/// Where a free limb goes from its ring before swinging (and comes from onto the new one),
/// tried in order: (out from the wall, up), m. Straight out by the ring radius (12 mm) plus
/// the hook first; a foot folded under the hip goes up and out.
pub const BACK_OFF_M: [(f64, f64); 3] = [(0.025, 0.0), (0.02, 0.012), (0.015, 0.018)];
/// A swinging limb's frame keeps this far in front of the rings' centre plane, m (ring
/// radius 12 mm plus its 2.5 mm wire).
pub const SWING_CLEAR_M: f64 = 0.008;
/// The swing's midpoint: (extra distance off the wall, distance out to the limb's side), m,
/// tried in order.
pub const SWING_MIDS_M: [(f64, f64); 5] = [
    (0.01, 0.0),
    (0.01, 0.04),
    (0.0, 0.07),
    (0.02, 0.07),
    (0.0, 0.1),
];
/// Samples of a phase are at most this far apart along the free limb's path, m, and in any
/// joint, rad.
pub const SAMPLE_STEP_M: f64 = 0.02;
pub const SAMPLE_STEP_RAD: f64 = 0.15;
/// Largest change of a joint between two samples of a phase, rad: the samples step
/// [`SAMPLE_STEP_RAD`] along the seed line, [`ease`]'s steepest slope (1.5) makes that
/// 0.225 rad; more is a jump to another IK branch with the same limb frames.
pub const MAX_SAMPLE_JUMP_RAD: f64 = 2.0 * SAMPLE_STEP_RAD;
/// How far the limb frames may leave their points on the joint-space line between two
/// poses a phase joins ([`Checker::joins`]), m: the 1.8 mm the grips of executed climbs
/// engaged off their rings (see [`GRIP_DWELL_S`]), rounded down.
pub const JOIN_TOL_M: f64 = 0.001;
/// Joint-space step of [`MoveBuilder::rejoin`], rad: a third of [`SAMPLE_STEP_RAD`], so the
/// limb frames leave their points by well under [`JOIN_TOL_M`] between projections.
pub const REJOIN_STEP_RAD: f64 = 0.05;
/// Waypoints are at most this far apart in time, s.
pub const MAX_WAYPOINT_DT_S: f64 = 0.1;
/// Shortest duration of a moving phase, s (the servos lag their setpoints under load).
pub const MIN_PHASE_S: f64 = 0.4;
/// Time the free limb waits on its new ring before the grip event, s. The simulator anchors a
/// grip where the limb is when it engages, so a limb still short of its ring stays off
/// centre and the body carries the offset into every later move. On a perturbed pegboard
/// (seed 7) after a fast swing the hand was still 13.3, 7.9 and 6.2 mm short of the ring
/// 0.3, 0.1 and 0 s before a 0.3 s dwell ended (joint errors decaying from 0.015 to
/// 0.007 rad, a time constant of about 0.3 s); the offsets of the later grips added up
/// to a 16.1 mm miss (capture radius 15 mm). With three time constants (and the slower
/// approach, [`APPROACH_MIN_S`]) the grips of that climb engaged 0.0–1.8 mm off their rings.
pub const GRIP_DWELL_S: f64 = 0.9;
/// Shortest duration of the approach onto the new ring, s: twice [`MIN_PHASE_S`], so that
/// the last millimetres come in slowly and the servos end it with little lag (see
/// [`GRIP_DWELL_S`]).
pub const APPROACH_MIN_S: f64 = 0.8;
/// Margin on the simulator's load ramps, s.
pub const RAMP_MARGIN_S: f64 = 0.1;

/// Base seeds of a stance's free-base IK, tried in order: pelvis distance in front of the
/// rings' plane and height offset from where the posture puts it, m. Near the wall first: the
/// hooks' pull then points up, and the shoulders and hips carry less torque.
pub const STANCE_SEEDS_M: [(f64, f64); 25] = [
    (0.04, 0.0),
    (0.04, -0.02),
    (0.04, 0.02),
    (0.04, -0.04),
    (0.04, 0.04),
    (0.05, 0.0),
    (0.05, -0.02),
    (0.05, 0.02),
    (0.05, -0.04),
    (0.05, 0.04),
    (0.06, 0.0),
    (0.06, -0.02),
    (0.06, 0.02),
    (0.06, -0.04),
    (0.06, 0.04),
    (0.075, 0.0),
    (0.075, -0.02),
    (0.075, 0.02),
    (0.075, -0.04),
    (0.075, 0.04),
    (0.09, 0.0),
    (0.09, -0.02),
    (0.09, 0.02),
    (0.09, -0.04),
    (0.09, 0.04),
];

/// Offsets (toward the wall, up) of the base tried for the shift and reach poses, m: nearer
/// the wall the hooks pull more nearly straight up and the one-hand hang costs less torque.
pub const BASE_NUDGES_M: [(f64, f64); 7] = [
    (0.0, 0.0),
    (0.01, 0.0),
    (0.02, 0.0),
    (0.0, 0.02),
    (0.0, -0.02),
    (0.01, 0.02),
    (0.01, -0.02),
];

/// The lower hand stays at least this far above the higher foot, m: below it the hands sit
/// at or under the shoulders, where the hooks' pull loads the shoulder servos past their
/// line (1.3 N·m with the hands 140 mm over the feet, 0.4 N·m at 350 mm) and a hand backing
/// off its ring comes within the arm's shortest reach of its shoulder.
pub const MIN_HAND_FOOT_SPAN_M: f64 = 0.25;

/// The lower hand's least height above the higher foot in the search's second pass, m, run
/// when no climb keeps [`MIN_HAND_FOOT_SPAN_M`]: on sparse random walls (CI seeds 3 and 10)
/// the next foot holds lie a few mm inside that span. Only the second pass uses it, since
/// climbs through such stances execute less reliably (with it in a single pass, one random
/// wall and one staggered ladder that plan at the full span took plans whose grips missed
/// their rings in the simulator, the body twisting 0.3 rad about the vertical while a foot
/// swung); the stance, torque and clearance tests still judge each stance in full.
pub const RELAXED_HAND_FOOT_SPAN_M: f64 = 0.21;

/// Sideways offsets of a stance's base seeds from the holds' centroid, m, tried in order
/// (a wall's holds need not sit symmetric about the body).
pub const STANCE_SIDE_M: [f64; 3] = [0.0, -0.025, 0.025];

/// A stance is given up after this many base seeds reached the holds but failed the contact
/// tests (the rest rarely pass when these did not).
pub const STANCE_MAX_TESTED: usize = 8;

/// Smallest singular value the position Jacobian (its own joints) of a limb being unloaded
/// for its release may have, m/rad. On a random wall (seed 3) a foot released from a nearly
/// stretched leg (0.0097 m/rad) set the three remaining grips chattering in the simulator
/// (a hook pulled out of its cone within 0.2 s); the released limbs of the climbs that
/// executed stayed above 0.017 m/rad.
pub const MIN_LIMB_SIGMA_M: f64 = 0.014;

/// Base orientations of a stance's seeds, (roll, pitch, yaw) in the robot frame (x toward the
/// wall, y left, z up), rad, tried in order; tilted ones give up sooner
/// ([`TILT_MAX_TESTED`]). Only the upright, wall-facing base is listed: pitched (±0.15,
/// 0.25 rad), rolled and yawed bases, and postures with the elbows or knees turned out, were
/// tried on the generated walls and dropped. They found stances on two more random walls,
/// but three of the climbs through them broke a hook in the simulator (the hands squeezed
/// 8–12 N sideways during a swing, a load the planner's weight split does not see), where
/// the same walls climbed through upright stances.
pub const STANCE_TILTS_RAD: [[f64; 3]; 1] = [[0.0, 0.0, 0.0]];

/// A stance pose failing the clearance test is moved out from the wall by its depth plus
/// this, m, and solved again, up to [`CLEARANCE_REPAIRS`] times.
pub const CLEARANCE_REPAIR_M: f64 = 0.002;
pub const CLEARANCE_REPAIRS: usize = 2;
/// How many poses that failed the clearance test are kept for repair, first found first.
pub const CLEARANCE_REPAIR_POSES: usize = 4;

/// Tilted orientations ([`STANCE_TILTS_RAD`] after the first) give up after this many of their
/// seeds reached the holds but failed the contact tests.
pub const TILT_MAX_TESTED: usize = 3;

/// Iteration cap of the free-base whole-body IK tried when no seeded base passes: the base's
/// six coordinates and the joints solved together, from the best seed.
pub const FREE_BASE_IK_ITERATIONS: usize = 150;

/// A solved whole-body pose.
#[derive(Debug, Clone)]
pub struct Pose {
    pub base: Isometry3<f64>,
    pub q: Vec<f64>,
}

/// The outcome of the contact tests of a pose.
#[derive(Debug, Clone)]
pub struct Verdict {
    pub forces_n: Vec<[f64; 3]>,
    pub torque_ratio: f64,
}

/// The robot, the holds and the rules: IK and the contact tests.
pub struct Checker<'a> {
    pub model: &'a Model,
    pub holds: &'a [Hold],
    pub rules: ContactRules,
    frames: [LinkId; 4],
    engaging: Vec<LinkId>,
    locked: Vec<usize>,
    posture: Vec<f64>,
    /// Posture limb frames relative to the root (facing the wall), for base seeds.
    frame_offsets: [Vector3<f64>; 4],
    /// Shoulder and hip points relative to the root, and reaches, m.
    pub joint_offsets: [Vector3<f64>; 4],
    pub reach_m: [f64; 4],
    pub stance_checks: RefCell<usize>,
    /// Iteration cap of [`Checker::solve_fixed`] (lower while searching stance seeds).
    ik_iterations: std::cell::Cell<usize>,
}

/// The simulator's gravity-compensation force split: weighted least-norm contact forces that
/// carry the weight with no moment about the centre of mass (one implementation, shared with
/// `climb_sim`'s controller).
pub use climb_model::kinematics::distribute_weight;

/// A contact held during a check: limb index and its load share (0 = being unloaded).
pub type Held = (usize, f64);

impl<'a> Checker<'a> {
    pub fn new(
        model: &'a Model,
        holds: &'a [Hold],
        rules: ContactRules,
    ) -> Result<Checker<'a>, ContactError> {
        let mut frames = [LinkId(0); 4];
        for (i, l) in climb_robot::Limb::ALL.iter().enumerate() {
            frames[i] = model.link_id(l.frame_link())?;
        }
        let engaging = frames
            .iter()
            .filter_map(|&l| model.parent_link(l))
            .collect();
        let locked = ["neck_yaw", "waist_yaw"]
            .iter()
            .filter_map(|n| model.dof_index(n).ok())
            .collect();
        let mut posture = model.zero_q();
        for (name, v) in PREFERRED_POSTURE {
            if let Ok(d) = model.dof_index(name) {
                posture[d] = v;
            }
        }
        let root =
            Isometry3::from_parts(Translation3::identity(), climb_robot::stance::facing_wall());
        let poses = model.link_poses(&root, &posture)?;
        let frame_offsets = frames.map(|f| poses[f.0].translation.vector);
        let zero = model.link_poses(&root, &model.zero_q())?;
        let at = |n: &str| -> Result<Vector3<f64>, ContactError> {
            Ok(zero[model.link_id(n)?.0].translation.vector)
        };
        let joint_offsets = [
            at("l_shoulder_link")?,
            at("r_shoulder_link")?,
            at("l_thigh_link")?,
            at("r_thigh_link")?,
        ];
        let mut reach_m = [0.0; 4];
        for i in 0..4 {
            reach_m[i] = (zero[frames[i].0].translation.vector - joint_offsets[i]).norm();
        }
        Ok(Checker {
            model,
            holds,
            rules,
            frames,
            engaging,
            locked,
            posture,
            frame_offsets,
            joint_offsets,
            reach_m,
            stance_checks: RefCell::new(0),
            ik_iterations: std::cell::Cell::new(IK_ITERATIONS),
        })
    }

    fn hold(&self, h: usize) -> Point3<f64> {
        self.holds[h].p
    }

    /// The contact tests of a pose (see the module docs) with the `held` limbs on their rings.
    pub fn test(&self, pose: &Pose, held: &[Held]) -> Result<Verdict, Check> {
        let r = &self.rules;
        let poses = self
            .model
            .link_poses(&pose.base, &pose.q)
            .map_err(|e| Check {
                test: FailedTest::Reach,
                detail: e.to_string(),
            })?;
        // Clearance of the links that do not grip.
        if let Some((depth, i)) = self.deepest_link(&poses)
            && depth >= 0.0
        {
            return Err(Check {
                test: FailedTest::Clearance,
                detail: format!(
                    "link `{}` {:.1} mm into the wall face",
                    self.model.links[i].name,
                    depth * 1000.0
                ),
            });
        }
        let com = self
            .model
            .center_of_mass_from_poses(&poses)
            .map_err(|e| Check {
                test: FailedTest::Reach,
                detail: e.to_string(),
            })?;
        let points: Vec<Point3<f64>> = held
            .iter()
            .map(|&(l, _)| poses[self.frames[l].0] * Point3::origin())
            .collect();
        let weights: Vec<f64> = held
            .iter()
            .map(|&(l, s)| {
                let w = if l < 2 { r.hand_weight } else { r.foot_weight };
                (s * w).max(1e-3)
            })
            .collect();
        let weight = r.gravity_m_s2 * self.model.total_mass();
        let forces = distribute_weight(&points, &weights, &com, &weight);
        for (&(l, _), f) in held.iter().zip(&forces) {
            let mag = f.norm();
            if mag > r.grip_force_max_n {
                return Err(Check {
                    test: FailedTest::GripForce,
                    detail: format!(
                        "{} carries {mag:.1} N (limit {:.1} N)",
                        LIMBS[l], r.grip_force_max_n
                    ),
                });
            }
            if l < 2 {
                // The simulator's rule (`hook_excess` over 0.5 N lets go) with the narrower
                // cone and a fifth of its slip allowance.
                let theta = (f.z / mag.max(1e-12)).clamp(-1.0, 1.0).acos();
                let excess = if theta > r.hook_cone_rad {
                    mag * (theta - r.hook_cone_rad)
                        .min(std::f64::consts::FRAC_PI_2)
                        .sin()
                } else {
                    0.0
                };
                if excess > HOOK_SLIP_N {
                    return Err(Check {
                        test: FailedTest::Balance,
                        detail: format!(
                            "{} hook force {mag:.2} N at {:.0}° from up (cone {:.0}°)",
                            LIMBS[l],
                            theta.to_degrees(),
                            r.hook_cone_rad.to_degrees()
                        ),
                    });
                }
            } else if let Some(mu) = r.foot_mu {
                let ft = f.x.hypot(f.y);
                if f.z < 0.0 || ft > mu * f.z + 0.05 {
                    return Err(Check {
                        test: FailedTest::Balance,
                        detail: format!(
                            "{} force ({:.2}, {:.2}, {:.2}) N outside its friction cone",
                            LIMBS[l], f.x, f.y, f.z
                        ),
                    });
                }
            }
        }
        let mut tau = self
            .model
            .gravity_torques_from_poses(&poses, &r.gravity_m_s2);
        for (&(l, share), f) in held.iter().zip(&forces) {
            let jac = self
                .model
                .jacobian_from_poses(&poses, self.frames[l], &Point3::origin());
            let j3 = jac.rows(0, 3);
            // A limb being unloaded for its release near a singular (stretched) posture.
            let sigma = if share < 1.0 {
                j3.clone_owned().svd(false, false).singular_values.min()
            } else {
                f64::INFINITY
            };
            if sigma < MIN_LIMB_SIGMA_M {
                return Err(Check {
                    test: FailedTest::Reach,
                    detail: format!(
                        "{} near a singular posture (smallest singular value {:.4} m/rad, needs {:.4})",
                        LIMBS[l], sigma, MIN_LIMB_SIGMA_M
                    ),
                });
            }
            tau -= j3.transpose() * f;
        }
        let tmax = r.torque_max_nm();
        let (j, worst) =
            tau.iter().enumerate().fold(
                (0, 0.0f64),
                |a, (j, t)| if t.abs() > a.1 { (j, t.abs()) } else { a },
            );
        if worst > tmax {
            return Err(Check {
                test: FailedTest::Torque,
                detail: format!(
                    "joint `{}` needs {worst:.3} N·m (limit {tmax:.3} N·m)",
                    self.model.dof_names()[j]
                ),
            });
        }
        Ok(Verdict {
            forces_n: forces.iter().map(|f| [f.x, f.y, f.z]).collect(),
            torque_ratio: worst / tmax,
        })
    }

    fn targets(&self, pts: &[(usize, Point3<f64>)]) -> Vec<ik::StanceTarget> {
        pts.iter()
            .map(|&(l, p)| ik::StanceTarget {
                link: self.frames[l],
                point_in_link: Point3::origin(),
                world_target: p,
            })
            .collect()
    }

    /// Joint angles putting the limbs on `pts` with the base fixed at `base`, from `seed`,
    /// pulled toward `pref`.
    pub fn solve_fixed(
        &self,
        base: &Isometry3<f64>,
        pts: &[(usize, Point3<f64>)],
        seed: &[f64],
        pref: &[f64],
    ) -> Option<Vec<f64>> {
        let req = ik::StanceRequest {
            targets: self.targets(pts),
            world_from_root_seed: *base,
            q_seed: seed.to_vec(),
            q_preferred: pref.to_vec(),
            locked_dofs: self.locked.clone(),
            free_base: false,
            tolerance_m: IK_TOL_M,
            max_iterations: self.ik_iterations.get(),
        };
        ik::solve_stance(self.model, &req).ok().map(|s| s.q)
    }

    /// [`Checker::solve_fixed`] with the short iteration cap (candidate poses).
    fn solve_quick(
        &self,
        base: &Isometry3<f64>,
        pts: &[(usize, Point3<f64>)],
        seed: &[f64],
        pref: &[f64],
    ) -> Option<Vec<f64>> {
        self.ik_iterations.set(STANCE_IK_ITERATIONS);
        let q = self.solve_fixed(base, pts, seed, pref);
        self.ik_iterations.set(IK_ITERATIONS);
        q
    }

    /// The whole-body pose of a four-contact stance: the base at seeds in front of the holds
    /// (skipping seeds out of a limb's reach), the limbs solved there, the first pose that
    /// passes the contact tests (all four loaded).
    pub fn stance_pose(&self, s: &Stance) -> Result<(Pose, Verdict), Check> {
        *self.stance_checks.borrow_mut() += 1;
        let pts: Vec<(usize, Point3<f64>)> = (0..4).map(|l| (l, self.hold(s[l]))).collect();
        // The base where the posture's limb frames best match the holds.
        let mut c = Vector3::zeros();
        for (l, p) in &pts {
            c += p.coords - self.frame_offsets[*l];
        }
        c /= 4.0;
        let mut last = Check {
            test: FailedTest::Reach,
            detail: "no base pose puts the four limbs on their holds".into(),
        };
        let wall_y = -self.rules.standoff_m;
        let facing = climb_robot::stance::facing_wall();
        let all4: [Held; 4] = [(0, 1.0), (1, 1.0), (2, 1.0), (3, 1.0)];
        // The seed nearest the wall that the reach discs allow, for the free-base fallback.
        let mut first_seed: Option<Isometry3<f64>> = None;
        let mut clearance_failed: Vec<Pose> = Vec::new();
        for (k, tilt) in STANCE_TILTS_RAD.iter().enumerate() {
            let posture = &self.posture;
            let rot = facing * UnitQuaternion::from_euler_angles(tilt[0], tilt[1], tilt[2]);
            let turn = rot * facing.inverse();
            let offsets = self.joint_offsets.map(|o| turn * o);
            let cap = if k == 0 {
                STANCE_MAX_TESTED
            } else {
                TILT_MAX_TESTED
            };
            let mut tested = 0;
            let seeds = STANCE_SIDE_M
                .iter()
                .flat_map(|&dx| STANCE_SEEDS_M.iter().map(move |&(y, z)| (dx, y, z)));
            for (dx, off_y, dz) in seeds {
                let mut seed = c;
                seed.x += dx;
                seed.y = wall_y - off_y;
                seed.z += dz;
                // Out of a limb's reach from this base: no IK needed.
                if pts
                    .iter()
                    .any(|(l, p)| (p.coords - seed - offsets[*l]).norm() > self.reach_m[*l])
                {
                    continue;
                }
                let base = Isometry3::from_parts(Translation3::from(seed), rot);
                first_seed.get_or_insert(base);
                self.ik_iterations.set(STANCE_IK_ITERATIONS);
                let q = self.solve_fixed(&base, &pts, posture, posture);
                self.ik_iterations.set(IK_ITERATIONS);
                let Some(q) = q else {
                    continue;
                };
                let pose = Pose { base, q };
                match self.test(&pose, &all4) {
                    Ok(v) => return Ok((pose, v)),
                    Err(e) => {
                        if e.test == FailedTest::Clearance
                            && clearance_failed.len() < CLEARANCE_REPAIR_POSES
                        {
                            clearance_failed.push(pose);
                        }
                        tested += 1;
                        if last.test == FailedTest::Reach {
                            last = e
                        }
                        if tested >= cap {
                            break;
                        }
                    }
                }
            }
        }
        // No seeded base passed: the poses that failed only by touching the wall, moved out.
        for pose in &clearance_failed {
            if let Some(p2) = self.repair_clearance(pose, &pts)
                && let Ok(v) = self.test(&p2, &all4)
            {
                return Ok((p2, v));
            }
        }
        // No seeded base passed: the base solved with the joints (six more unknowns), from
        // the first seed in reach, then tested as any other pose.
        if let Some(seed) = first_seed {
            let req = ik::StanceRequest {
                targets: self.targets(&pts),
                world_from_root_seed: seed,
                q_seed: self.posture.clone(),
                q_preferred: self.posture.clone(),
                locked_dofs: self.locked.clone(),
                free_base: true,
                tolerance_m: IK_TOL_M,
                max_iterations: FREE_BASE_IK_ITERATIONS,
            };
            if let Ok(st) = ik::solve_stance(self.model, &req) {
                let mut pose = Pose {
                    base: st.world_from_root,
                    q: st.q,
                };
                if let Some(p2) = self.repair_clearance(&pose, &pts) {
                    pose = p2;
                }
                match self.test(&pose, &all4) {
                    Ok(v) => return Ok((pose, v)),
                    Err(e) => {
                        if last.test == FailedTest::Reach {
                            last = e
                        }
                    }
                }
            }
        }
        Err(last)
    }

    /// Cheap geometric test of a stance: distinct holds, hands above feet, left and right not
    /// crossed, and one pelvis position (on a 1 cm grid) inside all four reach discs.
    pub fn prefilter(&self, s: &Stance) -> bool {
        self.prefilter_span(s, MIN_HAND_FOOT_SPAN_M)
    }

    /// [`Checker::prefilter`] with the lower hand at least `span` m above the higher foot.
    pub fn prefilter_span(&self, s: &Stance, span: f64) -> bool {
        for i in 0..4 {
            for j in i + 1..4 {
                if s[i] == s[j] {
                    return false;
                }
            }
        }
        let p: Vec<Point3<f64>> = s.iter().map(|&h| self.hold(h)).collect();
        let min_hand = p[0].z.min(p[1].z);
        let max_foot = p[2].z.max(p[3].z);
        if min_hand < max_foot + span {
            return false;
        }
        if p[0].x > p[1].x - 0.02 || p[2].x > p[3].x - 0.02 {
            return false;
        }
        // Pelvis candidates: in the wall plane (x, z), the limb root offsets from the root.
        let c = (0..4)
            .map(|l| p[l].coords - self.joint_offsets[l])
            .sum::<Vector3<f64>>()
            / 4.0;
        let reach = |l: usize, x: f64, z: f64| {
            let o = self.joint_offsets[l];
            let dx = p[l].x - (x + o.x);
            let dz = p[l].z - (z + o.z);
            dx * dx + dz * dz <= (self.reach_m[l] * 0.98).powi(2)
        };
        for ix in -10..=10 {
            for iz in -10..=10 {
                let (x, z) = (c.x + ix as f64 * 0.01, c.z + iz as f64 * 0.01);
                if (0..4).all(|l| reach(l, x, z)) {
                    return true;
                }
            }
        }
        false
    }
}

// ---------------------------------------------------------------------------------------
// Moves.

/// A sample of a move: time step from the previous one, pose, contacts held.
#[derive(Debug, Clone)]
struct Sample {
    dt: f64,
    q: Vec<f64>,
}

/// A checked move: samples (relative times) and its events (relative time, kind).
#[derive(Debug, Clone)]
pub struct Move {
    samples: Vec<Sample>,
    release_t: f64,
    grip_t: f64,
    duration: f64,
}

impl Move {
    /// The move's joint targets: (time step from the previous sample, q), s and rad, from
    /// its start pose (not included).
    pub fn samples(&self) -> impl Iterator<Item = (f64, &[f64])> {
        self.samples.iter().map(|s| (s.dt, s.q.as_slice()))
    }

    /// When the moving limb is released and grips its new hold, from the move's start, s.
    pub fn release_t_s(&self) -> f64 {
        self.release_t
    }

    pub fn grip_t_s(&self) -> f64 {
        self.grip_t
    }

    /// Length of the move, s.
    pub fn duration_s(&self) -> f64 {
        self.duration
    }
}

fn ease(s: f64) -> f64 {
    0.5 - 0.5 * (std::f64::consts::PI * s).cos()
}

fn lerp_base(a: &Isometry3<f64>, b: &Isometry3<f64>, s: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(a.translation.vector.lerp(&b.translation.vector, s)),
        a.rotation.slerp(&b.rotation, s),
    )
}

fn lerp_q(a: &[f64], b: &[f64], s: f64) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x + (y - x) * s).collect()
}

fn max_dq(a: &[f64], b: &[f64]) -> f64 {
    max_dq_at(a, b).1
}

/// The joint that differs most between `a` and `b`, and by how much, rad.
fn max_dq_at(a: &[f64], b: &[f64]) -> (usize, f64) {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .enumerate()
        .fold((0, 0.0), |m, d| if d.1 > m.1 { d } else { m })
}

struct MoveBuilder<'c, 'a> {
    c: &'c Checker<'a>,
    limb: usize,
    hold: String,
    base: Isometry3<f64>,
    q: Vec<f64>,
    t: f64,
    samples: Vec<Sample>,
    /// A limb moving free in joint space (no target) during the phase.
    free: Option<usize>,
    /// Shortest duration of the next phases, s ([`MIN_PHASE_S`] but for the approach). A
    /// longer phase is not sampled more densely: its waypoints between the checked samples
    /// are interpolated (the checks cost planning time).
    min_phase_s: f64,
}

impl MoveBuilder<'_, '_> {
    fn fail(&self, phase: &str, e: Check) -> Blocked {
        Blocked {
            limb: LIMBS[self.limb].into(),
            hold: self.hold.clone(),
            phase: phase.into(),
            test: e.test,
            detail: e.detail,
        }
    }

    /// A phase: the base goes to `base_end`, the joints from the current pose toward
    /// `q_end` (the seed), the limbs re-solved on `pts(s)` at every sample, the `held`
    /// contacts tested.
    #[allow(clippy::too_many_arguments)]
    fn phase(
        &mut self,
        phase: &str,
        base_end: Isometry3<f64>,
        q_end: &[f64],
        path_len_m: f64,
        pts: &dyn Fn(f64) -> Vec<(usize, Point3<f64>)>,
        held: &[Held],
    ) -> Result<(), Blocked> {
        let (b0, q0) = (self.base, self.q.clone());
        let n = ((path_len_m / SAMPLE_STEP_M).ceil() as usize)
            .max((max_dq(&q0, q_end) / SAMPLE_STEP_RAD).ceil() as usize)
            .max((MIN_PHASE_S / MAX_WAYPOINT_DT_S).ceil() as usize);
        let speed = self.c.rules.speed_rad_s();
        for k in 1..=n {
            let s = ease(k as f64 / n as f64);
            let base = lerp_base(&b0, &base_end, s);
            let seed = lerp_q(&q0, q_end, s);
            // The phase ends on `q_end` itself when the joint-space line from the last sample
            // keeps the limbs on their holds ([`Checker::joins`]); another IK branch with
            // the same limb frames is not jumped to: the line between two branches leaves
            // the holds.
            let q = if k == n
                && max_dq(&seed, q_end) == 0.0
                && self.c.test_ik(&base, &pts(s), q_end)
                && self.c.joins((&self.base, &self.q), (&base, q_end), &pts(s))
            {
                q_end.to_vec()
            } else {
                let p = pts(s);
                self.c
                    .solve_fixed(&base, &p, &self.q, &seed)
                    .or_else(|| self.c.solve_fixed(&base, &p, &seed, &seed))
                    .or_else(|| self.c.solve_fixed(&base, &p, &self.c.posture, &self.q))
                    .ok_or_else(|| {
                        self.fail(
                            phase,
                            Check {
                                test: FailedTest::Reach,
                                detail: format!(
                                    "IK fails at {:.0} % of the phase ({} to {:.3?}, base at {:.3?})",
                                    s * 100.0,
                                    LIMBS[self.limb],
                                    p.last().map(|x| x.1.coords.as_slice().to_vec()),
                                    base.translation.vector.as_slice()
                                ),
                            },
                        )
                    })?
            };
            // A sample on another IK branch than the last one: the servos would cross
            // between them on the joint-space line, which leaves the held rings.
            let (j, jump) = max_dq_at(&q, &self.q);
            if jump > MAX_SAMPLE_JUMP_RAD {
                return Err(self.fail(
                    phase,
                    Check {
                        test: FailedTest::Reach,
                        detail: format!(
                            "the IK jumps {jump:.2} rad at `{}` at {:.0} % of the phase (another branch)",
                            self.c.model.dof_names()[j],
                            s * 100.0
                        ),
                    },
                ));
            }
            let pose = Pose { base, q };
            if let Some(l) = self.free {
                let y = self.c.frame_point(&pose, l).y;
                let limit = -self.c.rules.standoff_m - SWING_CLEAR_M;
                if y > limit {
                    return Err(self.fail(
                        phase,
                        Check {
                            test: FailedTest::Clearance,
                            detail: format!(
                                "{} passes {:.1} mm from the rings' plane (needs {:.1} mm)",
                                LIMBS[l],
                                (-self.c.rules.standoff_m - y) * 1000.0,
                                SWING_CLEAR_M * 1000.0
                            ),
                        },
                    ));
                }
            }
            self.c.test(&pose, held).map_err(|e| self.fail(phase, e))?;
            let dt = (self.min_phase_s / n as f64).max(max_dq(&self.q, &pose.q) / speed);
            self.t += dt;
            // Waypoints at most MAX_WAYPOINT_DT_S apart (on the linear segment replayed).
            let parts = (dt / MAX_WAYPOINT_DT_S - 1e-9).ceil().max(1.0) as usize;
            for j in 1..=parts {
                self.samples.push(Sample {
                    dt: dt / parts as f64,
                    q: lerp_q(&self.q, &pose.q, j as f64 / parts as f64),
                });
            }
            self.base = base;
            self.q = pose.q;
        }
        Ok(())
    }

    /// From the current pose to `q_end` with the limbs kept on `pts` at the current base (a
    /// walk in the IK's null space, e.g. the elbow's swivel): joint-space steps of at most
    /// [`REJOIN_STEP_RAD`], each projected back onto the holds by the IK from its own
    /// point on the line, the `held` contacts tested; fails where a projection jumps.
    fn rejoin(
        &mut self,
        phase: &str,
        q_end: &[f64],
        pts: &[(usize, Point3<f64>)],
        held: &[Held],
    ) -> Result<(), Blocked> {
        let q0 = self.q.clone();
        let n = (max_dq(&q0, q_end) / REJOIN_STEP_RAD).ceil() as usize;
        let speed = self.c.rules.speed_rad_s();
        for k in 1..=n {
            let line = lerp_q(&q0, q_end, k as f64 / n as f64);
            let q = if k == n {
                Some(q_end.to_vec())
            } else {
                self.c.solve_fixed(&self.base, pts, &line, &line)
            };
            let q = q
                .filter(|q| max_dq(q, &self.q) <= 2.0 * REJOIN_STEP_RAD)
                .ok_or_else(|| {
                    self.fail(
                        phase,
                        Check {
                            test: FailedTest::Reach,
                            detail: format!(
                                "the limbs cannot turn into the stance's pose ({:.2} rad away) on their holds",
                                max_dq(&q0, q_end)
                            ),
                        },
                    )
                })?;
            let pose = Pose { base: self.base, q };
            self.c.test(&pose, held).map_err(|e| self.fail(phase, e))?;
            let dt = (max_dq(&self.q, &pose.q) / speed).max(MAX_WAYPOINT_DT_S / 4.0);
            self.t += dt;
            self.samples.push(Sample {
                dt,
                q: pose.q.clone(),
            });
            self.q = pose.q;
        }
        Ok(())
    }

    fn hold_still(&mut self, dur: f64) {
        let n = (dur / MAX_WAYPOINT_DT_S).ceil().max(1.0) as usize;
        for _ in 0..n {
            self.t += dur / n as f64;
            self.samples.push(Sample {
                dt: dur / n as f64,
                q: self.q.clone(),
            });
        }
    }
}

impl Checker<'_> {
    /// The hover pose of `limb` off the ring at `at`: the first [`BACK_OFF_M`] offset the
    /// limbs reach with `stay` held and the contact tests pass on `held`.
    fn hover(
        &self,
        base: &Isometry3<f64>,
        stay: &[(usize, Point3<f64>)],
        limb: usize,
        at: Point3<f64>,
        q: &[f64],
        held: &[Held],
    ) -> Result<(Vector3<f64>, Vec<f64>), Check> {
        let mut last = Check {
            test: FailedTest::Reach,
            detail: format!("{} cannot back off its ring", LIMBS[limb]),
        };
        for (out, up) in BACK_OFF_M {
            let d = Vector3::new(0.0, -out, up);
            let mut pts = stay.to_vec();
            pts.push((limb, at + d));
            let Some(q2) = self.solve_quick(base, &pts, q, q) else {
                continue;
            };
            match self.test(
                &Pose {
                    base: *base,
                    q: q2.clone(),
                },
                held,
            ) {
                Ok(_) => return Ok((d, q2)),
                Err(e) => last = e,
            }
        }
        Err(last)
    }

    /// How far the deepest corner of a link that does not grip comes into the clearance
    /// margin in front of the wall face, m (≤ 0: clear).
    pub fn wall_depth_m(&self, pose: &Pose) -> f64 {
        let Ok(poses) = self.model.link_poses(&pose.base, &pose.q) else {
            return f64::INFINITY;
        };
        self.deepest_link(&poses)
            .map_or(f64::NEG_INFINITY, |(depth, _)| depth)
    }

    /// The deepest box corner of a link that does not grip, measured into the clearance
    /// margin in front of the wall face (m, ≤ 0: clear), and that link's index.
    fn deepest_link(&self, poses: &[Isometry3<f64>]) -> Option<(f64, usize)> {
        let mut deepest: Option<(f64, usize)> = None;
        for (i, link) in self.model.links.iter().enumerate() {
            if self.engaging.contains(&LinkId(i)) {
                continue;
            }
            for g in &link.collisions {
                let Shape::Box { size_m } = g.shape else {
                    continue;
                };
                let t = poses[i] * g.link_from_geometry;
                for k in 0..8 {
                    let c = Point3::new(
                        if k & 1 == 0 { -0.5 } else { 0.5 } * size_m.x,
                        if k & 2 == 0 { -0.5 } else { 0.5 } * size_m.y,
                        if k & 4 == 0 { -0.5 } else { 0.5 } * size_m.z,
                    );
                    let depth = (t * c).y + self.rules.wall_clearance_m;
                    if deepest.is_none_or(|(d, _)| depth > d) {
                        deepest = Some((depth, i));
                    }
                }
            }
        }
        deepest
    }

    /// A pose whose links come into the wall's clearance margin, repaired: the base moved
    /// straight out from the wall by the depth plus [`CLEARANCE_REPAIR_M`] and the limbs
    /// solved again there (at most [`CLEARANCE_REPAIRS`] times).
    fn repair_clearance(&self, pose: &Pose, pts: &[(usize, Point3<f64>)]) -> Option<Pose> {
        let mut pose = pose.clone();
        for _ in 0..CLEARANCE_REPAIRS {
            let d = self.wall_depth_m(&pose);
            if d < 0.0 {
                return Some(pose);
            }
            let mut base = pose.base;
            base.translation.vector.y -= d + CLEARANCE_REPAIR_M;
            let q = self.solve_quick(&base, pts, &pose.q, &pose.q)?;
            pose = Pose { base, q };
        }
        (self.wall_depth_m(&pose) < 0.0).then_some(pose)
    }

    /// World position of a limb frame in a pose.
    pub fn frame_point(&self, pose: &Pose, limb: usize) -> Point3<f64> {
        self.model
            .link_poses(&pose.base, &pose.q)
            .map(|p| p[self.frames[limb].0] * Point3::origin())
            .unwrap_or_else(|_| Point3::origin())
    }

    /// Whether the servos can go from pose `a` to pose `b` (base, joints; `b` solving `pts`,
    /// `a` the phase's last sample, which solved points as near) on the joint-space line, the
    /// base moving with it: no joint moves more than [`MAX_SAMPLE_JUMP_RAD`] and the limb
    /// frames stay within [`JOIN_TOL_M`] of `pts` along it.
    fn joins(
        &self,
        a: (&Isometry3<f64>, &[f64]),
        b: (&Isometry3<f64>, &[f64]),
        pts: &[(usize, Point3<f64>)],
    ) -> bool {
        max_dq(a.1, b.1) <= MAX_SAMPLE_JUMP_RAD
            && [0.25, 0.5, 0.75].iter().all(|&s| {
                let q = lerp_q(a.1, b.1, s);
                let base = lerp_base(a.0, b.0, s);
                self.model.link_poses(&base, &q).is_ok_and(|poses| {
                    pts.iter().all(|(l, p)| {
                        (poses[self.frames[*l].0] * Point3::origin() - p).norm() <= JOIN_TOL_M
                    })
                })
            })
    }

    fn test_ik(&self, base: &Isometry3<f64>, pts: &[(usize, Point3<f64>)], q: &[f64]) -> bool {
        let Ok(poses) = self.model.link_poses(base, q) else {
            return false;
        };
        pts.iter()
            .all(|(l, p)| (poses[self.frames[*l].0] * Point3::origin() - p).norm() <= IK_TOL_M)
    }

    /// The move of one limb from stance `a` (pose `pa`) to stance `b` (pose `pb`), checked
    /// at every sample.
    pub fn plan_move(&self, a: &Stance, pa: &Pose, b: &Stance, pb: &Pose) -> Result<Move, Blocked> {
        let limb = (0..4).find(|&l| a[l] != b[l]).expect("stances differ");
        let others: Vec<usize> = (0..4).filter(|&l| l != limb).collect();
        let (old, new) = (self.hold(a[limb]), self.hold(b[limb]));
        let stay: Vec<(usize, Point3<f64>)> =
            others.iter().map(|&l| (l, self.hold(a[l]))).collect();
        let with = |p: Point3<f64>| {
            let mut v = stay.clone();
            v.push((limb, p));
            v
        };
        let all4: Vec<Held> = (0..4).map(|l| (l, 1.0)).collect();
        let three: Vec<Held> = (0..4)
            .map(|l| (l, if l == limb { 0.0 } else { 1.0 }))
            .collect();
        let half: Vec<Held> = (0..4)
            .map(|l| (l, if l == limb { 0.5 } else { 1.0 }))
            .collect();
        let held3: Vec<Held> = others.iter().map(|&l| (l, 1.0)).collect();
        let mut mb = MoveBuilder {
            c: self,
            limb,
            hold: self.holds[b[limb]].id.clone(),
            base: pa.base,
            q: pa.q.clone(),
            t: 0.0,
            samples: Vec::new(),
            free: None,
            min_phase_s: MIN_PHASE_S,
        };
        let fail = |phase: &str, test: FailedTest, detail: String| Blocked {
            limb: LIMBS[limb].into(),
            hold: self.holds[b[limb]].id.clone(),
            phase: phase.into(),
            test,
            detail,
        };
        // 1. The shift pose: a base from which the three others carry the body.
        let ba = pa.base.translation.vector;
        let bb = pb.base.translation.vector;
        let stay_c = stay.iter().map(|(_, p)| p.coords).sum::<Vector3<f64>>() / 3.0;
        let mut toward = stay_c - ba;
        toward.y = 0.0;
        toward.z = 0.0;
        let mut cands: Vec<Vector3<f64>> = Vec::new();
        for (dy, dz) in BASE_NUDGES_M {
            for f in [0.0, 0.3, 0.6] {
                cands.push(ba + toward * f + Vector3::new(0.0, dy, dz));
            }
            cands.push(ba + (bb - ba) * 0.5 + Vector3::new(0.0, dy, dz));
        }
        let mut last = Check {
            test: FailedTest::Reach,
            detail: "no shift pose".into(),
        };
        let mut shift = None;
        for cand in cands {
            let base = Isometry3::from_parts(Translation3::from(cand), pa.base.rotation);
            let Some(q) = self.solve_quick(&base, &with(old), &pa.q, &pa.q) else {
                if last.test == FailedTest::Reach {
                    last.detail = "the four limbs cannot stay on their holds".into();
                }
                continue;
            };
            let pose = Pose { base, q };
            // Unloaded on its ring, and free just off it.
            let r = self
                .test(&pose, &three)
                .and_then(|_| self.test(&pose, &half))
                .and_then(|_| self.hover(&pose.base, &stay, limb, old, &pose.q, &held3));
            match r {
                Ok(h) => {
                    shift = Some((pose, h));
                    break;
                }
                // The first candidate that reached its holds tells why (the later ones are
                // farther from the stance pose).
                Err(e) if last.test == FailedTest::Reach => last = e,
                Err(_) => {}
            }
        }
        let (shift, (back_old, off_old)) =
            shift.ok_or_else(|| fail("shift", last.test, last.detail.clone()))?;
        // 2. The reach pose: the limb on its new ring, unloaded.
        let bs = shift.base.translation.vector;
        let mut last = Check {
            test: FailedTest::Reach,
            detail: "no reach pose".into(),
        };
        let mut reach = None;
        let mut cands = Vec::new();
        for (dy, dz) in BASE_NUDGES_M {
            for f in [0.0, 0.5, 1.0] {
                cands.push((f, Vector3::new(0.0, dy, dz)));
            }
        }
        for (f, nudge) in cands {
            let base = Isometry3::from_parts(
                Translation3::from(bs + (bb - bs) * f + nudge),
                pa.base.rotation.slerp(&pb.base.rotation, f),
            );
            let seed = lerp_q(&shift.q, &pb.q, 0.5 + 0.5 * f);
            let Some(q) = self.solve_quick(&base, &with(new), &seed, &seed) else {
                continue;
            };
            let pose = Pose { base, q };
            let r = self
                .test(&pose, &three)
                .and_then(|_| self.test(&pose, &half))
                .and_then(|_| self.hover(&pose.base, &stay, limb, new, &pose.q, &held3));
            match r {
                Ok(h) => {
                    reach = Some((pose, h));
                    break;
                }
                Err(e) if last.test == FailedTest::Reach => last = e,
                Err(_) => {}
            }
        }
        let (reach, (back_new, off_new)) =
            reach.ok_or_else(|| fail("approach", last.test, last.detail.clone()))?;
        // Shift (four contacts loaded), then unload while still.
        mb.phase("shift", shift.base, &shift.q, 0.0, &|_| with(old), &all4)?;
        mb.hold_still(self.rules.load_ramp_s + RAMP_MARGIN_S);
        let release_t = mb.t;
        // Back off, swing, approach (three contacts).
        mb.phase(
            "back off",
            shift.base,
            &off_old,
            back_old.norm(),
            &|s| with(old + back_old * s),
            &held3,
        )?;
        // The swing: the free limb's joints interpolated between the two hover poses (its
        // frame checked to stay off the rings' plane), the three others re-solved.
        // The swing: through a midpoint off the wall, first straight in Cartesian space (the
        // midpoint also tried out to the limb's side, so the hand passes beside the shoulder),
        // else with the free limb's joints interpolated; the three others re-solved.
        let mid_base = lerp_base(&shift.base, &reach.base, 0.5);
        let (p0, p1) = (old + back_old, new + back_new);
        let mid_p = Point3::from(p0.coords.lerp(&p1.coords, 0.5));
        let side = if LIMBS[limb].starts_with('l') {
            -1.0
        } else {
            1.0
        };
        let snap = (mb.base, mb.q.clone(), mb.t, mb.samples.len());
        let mut last = None;
        let mut done = false;
        for (out, lateral) in SWING_MIDS_M {
            let m = mid_p + Vector3::new(side * lateral, -out, 0.0);
            let seg = |a: Point3<f64>, b: Point3<f64>| {
                let stay = stay.clone();
                move |s: f64| {
                    let mut v = stay.clone();
                    v.push((limb, a + (b - a) * s));
                    v
                }
            };
            let Some(qm) = self.solve_fixed(
                &mid_base,
                &with(m),
                &off_old,
                &lerp_q(&off_old, &off_new, 0.5),
            ) else {
                continue;
            };
            let r = mb
                .phase("swing", mid_base, &qm, (m - p0).norm(), &seg(p0, m), &held3)
                .and_then(|_| {
                    mb.phase(
                        "swing",
                        reach.base,
                        &off_new,
                        (p1 - m).norm(),
                        &seg(m, p1),
                        &held3,
                    )
                });
            match r {
                Ok(()) => {
                    done = true;
                    break;
                }
                Err(e) => {
                    last.get_or_insert(e);
                    mb.base = snap.0;
                    mb.q = snap.1.clone();
                    mb.t = snap.2;
                    mb.samples.truncate(snap.3);
                }
            }
        }
        if !done {
            let mid_seed = lerp_q(&off_old, &off_new, 0.5);
            mb.free = Some(limb);
            let half_len = 0.5 * (new - old).norm();
            let r = mb
                .phase(
                    "swing",
                    mid_base,
                    &mid_seed,
                    half_len,
                    &|_| stay.clone(),
                    &held3,
                )
                .and_then(|_| {
                    mb.phase(
                        "swing",
                        reach.base,
                        &off_new,
                        half_len,
                        &|_| stay.clone(),
                        &held3,
                    )
                });
            mb.free = None;
            if let Err(e) = r {
                return Err(last.unwrap_or(e));
            }
        }
        mb.min_phase_s = APPROACH_MIN_S;
        mb.phase(
            "approach",
            reach.base,
            &reach.q,
            back_new.norm(),
            &|s| with(new + back_new * (1.0 - s)),
            &held3,
        )?;
        mb.min_phase_s = MIN_PHASE_S;
        mb.hold_still(GRIP_DWELL_S);
        let grip_t = mb.t;
        mb.hold_still(self.rules.load_ramp_s.max(self.rules.hook_seat_s) + RAMP_MARGIN_S);
        // Settle onto the target stance's pose (four contacts loaded).
        let all_new: Vec<(usize, Point3<f64>)> = (0..4).map(|l| (l, self.hold(b[l]))).collect();
        mb.phase("settle", pb.base, &pb.q, 0.0, &|_| all_new.clone(), &all4)?;
        // The next move starts from the stance's pose: the settle ends on it, walked to on
        // the holds, not jumped to (on a perturbed pegboard, seed 31, a settle ended with the
        // right arm raised by its shoulder roll, the stance's pose by its pitch: the servos
        // crossed the 2.3 rad between them on the joint-space line and tore the hand off its
        // ring).
        mb.rejoin("settle", &pb.q, &all_new, &all4)?;
        Ok(Move {
            duration: mb.t,
            samples: mb.samples,
            release_t,
            grip_t,
        })
    }
}

// ---------------------------------------------------------------------------------------
// Search.

#[derive(Debug, Clone, Copy, PartialEq)]
struct Open {
    f: f64,
    g: f64,
    node: Stance,
    parent: Option<Stance>,
}

impl Eq for Open {}
impl Ord for Open {
    fn cmp(&self, o: &Self) -> Ordering {
        o.f.total_cmp(&self.f).then(self.g.total_cmp(&o.g))
    }
}
impl PartialOrd for Open {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// The holds of a scene as the contact planner sees them.
pub fn scene_holds(scene: &Scene) -> Vec<Hold> {
    scene
        .holds_world()
        .into_iter()
        .map(|(id, p)| Hold { id, p })
        .collect()
}

/// The rules of a validated world (as [`ContactRules::from_scene`]).
pub fn rules_of_world(world: &climb_scene::World) -> ContactRules {
    let d = ContactRules::default();
    ContactRules {
        hook_cone_rad: (world.contact.hook_cone_rad - HOOK_CONE_MARGIN_RAD).max(0.1),
        grip_force_max_n: world.contact.break_force_n * GRIP_FORCE_FRACTION,
        stall_torque_nm: world.servos.stall_torque_nm,
        no_load_speed_rad_s: world.servos.no_load_speed_rad_s,
        standoff_m: world.wall.standoff_m,
        gravity_m_s2: world.sim.gravity_m_s2,
        ..d
    }
}

/// Plan a climb on a world's holds with the world's rules.
pub fn plan_world(model: &Model, world: &climb_scene::World) -> Result<ContactPlan, ContactError> {
    let holds: Vec<Hold> = world
        .holds
        .all()
        .iter()
        .map(|h| Hold {
            id: h.id.clone(),
            p: h.world_m,
        })
        .collect();
    let sp = SearchParams {
        hole_pitch_m: world.wall.hole_pitch_m,
        max_rise_m: world.planning.max_rise_m,
        right_hand_goal: world.planning.right_hand_goal,
        ..SearchParams::default()
    };
    plan(model, &holds, &rules_of_world(world), &sp)
}

/// Plan a climb on a scene's holds with the scene's rules.
pub fn plan_scene(model: &Model, scene: &Scene) -> Result<ContactPlan, ContactError> {
    let holds = scene_holds(scene);
    let sp = SearchParams {
        hole_pitch_m: scene.wall.hole_pitch_mm / 1000.0,
        max_rise_m: (scene.planning.max_rise_mm > 0.0)
            .then_some(scene.planning.max_rise_mm / 1000.0),
        right_hand_goal: scene.planning.right_hand_goal,
        ..SearchParams::default()
    };
    plan(model, &holds, &ContactRules::from_scene(scene), &sp)
}

/// Plan a climb: start stance, search, motion (see the module docs).
pub fn plan(
    model: &Model,
    holds: &[Hold],
    rules: &ContactRules,
    sp: &SearchParams,
) -> Result<ContactPlan, ContactError> {
    plan_from(model, holds, rules, sp, None)
}

/// [`plan`] from a given start stance (a re-plan from the simulated state,
/// `crate::replan`) instead of one on the lowest holds; `None` searches for one.
pub fn plan_from(
    model: &Model,
    holds: &[Hold],
    rules: &ContactRules,
    sp: &SearchParams,
    given_start: Option<Stance>,
) -> Result<ContactPlan, ContactError> {
    let started = std::time::Instant::now();
    if holds.len() < 4 {
        return Err(
            PlanError::arg("holds", holds.len(), "a climb needs at least four holds").into(),
        );
    }
    let c = Checker::new(model, holds, rules.clone())?;
    let z: Vec<f64> = holds.iter().map(|h| h.p.z).collect();
    let top: Vec<usize> = top_row(&z, sp.hole_pitch_m);
    let top_z = z.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let is_goal = |s: &Stance| top.contains(&s[1]) || (!sp.right_hand_goal && top.contains(&s[0]));
    let hand_z = |s: &Stance| {
        if sp.right_hand_goal {
            z[s[1]]
        } else {
            z[s[0]].max(z[s[1]])
        }
    };
    let gain = sp.climb_per_move_m;
    let heur = |s: &Stance| ((top_z - 0.5 * sp.hole_pitch_m - hand_z(s)).max(0.0)) / gain;

    let mut stances: HashMap<Stance, Result<(Pose, Verdict), Check>> = HashMap::new();
    let mut moves: HashMap<(Stance, Stance), Result<Move, Blocked>> = HashMap::new();
    let mut move_checks = 0;
    let stance_time = std::cell::Cell::new(0.0);
    let stance_of = |s: &Stance, stances: &mut HashMap<Stance, Result<(Pose, Verdict), Check>>| {
        stances
            .entry(*s)
            .or_insert_with(|| {
                let t = std::time::Instant::now();
                let r = c.stance_pose(s);
                stance_time.set(stance_time.get() + t.elapsed().as_secs_f64());
                r
            })
            .clone()
    };
    let mut move_time = 0.0;

    // Start stances: feet on the lowest holds, hands on the lowest holds they reach.
    let mut order: Vec<usize> = (0..holds.len()).collect();
    order.sort_by(|&a, &b| {
        z[a].total_cmp(&z[b])
            .then(holds[a].p.x.total_cmp(&holds[b].p.x))
    });
    let mut starts: Vec<Stance> = Vec::new();
    let low: Vec<usize> = order.iter().copied().take(12).collect();
    let mut foot_pairs: Vec<(f64, usize, usize)> = Vec::new();
    for &lf in &low {
        for &rf in &low {
            let (pl, pr) = (holds[lf].p, holds[rf].p);
            let dx = pr.x - pl.x;
            if (0.03..=0.16).contains(&dx) && (pl.z - pr.z).abs() < 0.05 {
                foot_pairs.push((pl.z + pr.z + 0.2 * (dx - 0.07).abs(), lf, rf));
            }
        }
    }
    foot_pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut start_fail = None;
    if let Some(s) = given_start {
        foot_pairs.clear();
        match stance_of(&s, &mut stances) {
            Ok(_) => starts.push(s),
            Err(e) => start_fail = Some(e),
        }
    }
    'feet: for &(_, lf, rf) in foot_pairs.iter().take(4) {
        let mut hand_pairs: Vec<(f64, usize, usize)> = Vec::new();
        for &lh in &order {
            for &rh in &order {
                let s = [lh, rh, lf, rf];
                if c.prefilter(&s) {
                    hand_pairs.push((z[lh] + z[rh], lh, rh));
                }
            }
        }
        hand_pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        for &(_, lh, rh) in hand_pairs.iter().take(12) {
            let s = [lh, rh, lf, rf];
            match stance_of(&s, &mut stances) {
                Ok(_) => {
                    starts.push(s);
                    break 'feet;
                }
                Err(e) => start_fail = Some(e),
            }
        }
    }
    let Some(&start) = starts.first() else {
        return Err(ContactError::NoPlan(Box::new(ContactFailure {
            highest: None,
            highest_hand_z_m: f64::NAN,
            top_z_m: top_z,
            blocked: None,
            expanded: 0,
            failures: BTreeMap::new(),
            note: format!(
                "no start stance on the lowest holds{}",
                start_fail
                    .map(|e| format!(" (last: {} test, {})", e.test, e.detail))
                    .unwrap_or_default()
            ),
        })));
    };

    // Weighted A* with lazy stance and move checks, first with the hands at least
    // MIN_HAND_FOOT_SPAN_M above the feet, then (if that finds no climb) with the relaxed
    // span; the checks made in the first pass are kept for the second.
    let mut closed: HashMap<Stance, (f64, Option<Stance>)> = HashMap::new();
    let mut expanded = 0;
    let mut best: (f64, Stance) = (hand_z(&start), start);
    let mut best_block: HashMap<Stance, Blocked> = HashMap::new();
    let mut goal = None;
    let mut failures: BTreeMap<String, usize> = BTreeMap::new();
    let debug = std::env::var_os("CLIMB_CONTACT_DEBUG").is_some();
    // Whether the span kept out a neighbour the relaxed span lets in (else a second pass
    // would search the same graph again).
    let mut span_pruned = false;
    for move_span in [MIN_HAND_FOOT_SPAN_M, RELAXED_HAND_FOOT_SPAN_M] {
        let mut open = BinaryHeap::new();
        closed.clear();
        best_block.clear();
        failures.clear();
        expanded = 0;
        best = (hand_z(&start), start);
        open.push(Open {
            f: sp.heuristic_weight * heur(&start),
            g: 0.0,
            node: start,
            parent: None,
        });
        while let Some(o) = open.pop() {
            if closed.contains_key(&o.node) {
                continue;
            }
            // Lazy checks: the stance, then the move from its parent.
            if let Some(par) = o.parent {
                let st = stance_of(&o.node, &mut stances);
                let limb = (0..4).find(|&l| par[l] != o.node[l]).unwrap_or(0);
                let blocked = match st {
                    Err(e) => Some(Blocked {
                        limb: LIMBS[limb].into(),
                        hold: holds[o.node[limb]].id.clone(),
                        phase: "stance".into(),
                        test: e.test,
                        detail: e.detail,
                    }),
                    Ok((pb, _)) => {
                        let pa = stances[&par].as_ref().expect("parent feasible").0.clone();
                        let m = moves.entry((par, o.node)).or_insert_with(|| {
                            move_checks += 1;
                            let t = std::time::Instant::now();
                            let r = c.plan_move(&par, &pa, &o.node, &pb);
                            move_time += t.elapsed().as_secs_f64();
                            r
                        });
                        m.as_ref().err().cloned()
                    }
                };
                if let Some(b) = blocked {
                    *failures
                        .entry(format!("{}: {}", b.phase, b.test))
                        .or_insert(0) += 1;
                    if debug {
                        eprintln!(
                            "{:?} -> {:?}: {} {} {}: {}",
                            par, o.node, b.limb, b.phase, b.test, b.detail
                        );
                    }
                    // Keep the most promising failure (the highest target) per parent.
                    let e = best_block.entry(par).or_insert_with(|| b.clone());
                    let hz = |id: &str| holds.iter().find(|h| h.id == id).map_or(0.0, |h| h.p.z);
                    if hz(&b.hold) > hz(&e.hold) {
                        *e = b;
                    }
                    continue;
                }
            }
            closed.insert(o.node, (o.g, o.parent));
            expanded += 1;
            if hand_z(&o.node) > best.0 {
                best = (hand_z(&o.node), o.node);
            }
            if is_goal(&o.node) {
                goal = Some(o.node);
                break;
            }
            if expanded >= sp.max_expansions {
                break;
            }
            // Neighbours: one limb to another hold nearby, geometric prefilter only.
            for l in 0..4 {
                let cur = holds[o.node[l]].p;
                for (h, hold) in holds.iter().enumerate() {
                    if h == o.node[l] {
                        continue;
                    }
                    let d = (hold.p - cur).norm();
                    if d > sp.max_move_m || sp.max_rise_m.is_some_and(|r| hold.p.z - cur.z > r) {
                        continue;
                    }
                    let mut n = o.node;
                    n[l] = h;
                    if closed.contains_key(&n) {
                        continue;
                    }
                    if !c.prefilter_span(&n, move_span) {
                        span_pruned |= move_span > RELAXED_HAND_FOOT_SPAN_M
                            && c.prefilter_span(&n, RELAXED_HAND_FOOT_SPAN_M);
                        continue;
                    }
                    // Cost: one move, plus a little for its length and for going down.
                    let down = (cur.z - hold.p.z).max(0.0);
                    let g = o.g + 1.0 + d + 2.0 * down;
                    open.push(Open {
                        f: g + sp.heuristic_weight * heur(&n),
                        g,
                        node: n,
                        parent: Some(o.node),
                    });
                }
            }
        }
        if goal.is_some() || !span_pruned {
            break;
        }
    }
    let stance_checks = *c.stance_checks.borrow();
    if std::env::var_os("CLIMB_CONTACT_DEBUG").is_some() {
        eprintln!(
            "contact planner: {:.3} s in stance checks, {move_time:.3} s in move checks, {:.3} s in all",
            stance_time.get(),
            started.elapsed().as_secs_f64()
        );
    }
    let Some(goal) = goal else {
        let ids = |s: &Stance| -> BTreeMap<String, String> {
            (0..4)
                .map(|l| (LIMBS[l].to_string(), holds[s[l]].id.clone()))
                .collect()
        };
        return Err(ContactError::NoPlan(Box::new(ContactFailure {
            highest: Some(ids(&best.1)),
            highest_hand_z_m: best.0,
            top_z_m: top_z,
            blocked: best_block.get(&best.1).cloned(),
            expanded,
            failures,
            note: if expanded >= sp.max_expansions {
                format!("search limit of {} stances reached", sp.max_expansions)
            } else {
                "every reachable stance was tried".into()
            },
        })));
    };
    // The path, start to goal.
    let mut path = vec![goal];
    while let Some(p) = closed[path.last().unwrap()].1 {
        path.push(p);
    }
    path.reverse();
    assemble(
        model,
        holds,
        &path,
        &stances,
        &moves,
        expanded,
        stance_checks,
        move_checks,
        started,
    )
}

#[allow(clippy::too_many_arguments)]
fn assemble(
    model: &Model,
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
    let ids = |s: &Stance| -> BTreeMap<String, String> {
        (0..4)
            .map(|l| (LIMBS[l].to_string(), holds[s[l]].id.clone()))
            .collect()
    };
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
        let limb = (0..4).find(|&l| w[0][l] != w[1][l]).unwrap();
        events.push(Event {
            t_s: ((t + m.release_t) * 1e6).round() / 1e6,
            kind: EventKind::Release,
            limb: LIMBS[limb].into(),
            hold: None,
        });
        events.push(Event {
            t_s: ((t + m.grip_t) * 1e6).round() / 1e6,
            kind: EventKind::Grip,
            limb: LIMBS[limb].into(),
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
    let names = model.dof_names();
    let (roll, pitch, yaw) = p0.base.rotation.euler_angles();
    let start = StartPose {
        start_holds: ids(&path[0]),
        base_position_m: p0.base.translation.vector.into(),
        base_rpy_deg: [roll.to_degrees(), pitch.to_degrees(), yaw.to_degrees()],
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
        trajectory: Trajectory {
            joints: names.iter().map(|s| s.to_string()).collect(),
            interpolation: Interpolation::Linear,
            waypoints,
            events,
            source: None,
        },
        expanded,
        stance_checks,
        move_checks,
        planning_s: started.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ladder_holds() -> Vec<Hold> {
        let mut v = Vec::new();
        for k in 0..10 {
            for x in [0.42, 0.49] {
                v.push(Hold {
                    id: format!("H{}", v.len() + 1),
                    p: Point3::new(x, -0.02, 0.075 + 0.07 * k as f64),
                });
            }
        }
        v
    }

    fn model() -> Model {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        Model::from_urdf_file(
            root.join("urdf/khr3hv.urdf"),
            &climb_model::LoadOptions::default(),
        )
        .unwrap()
    }

    #[test]
    fn stance_tests_follow_the_physics() {
        let m = model();
        let holds = ladder_holds();
        let c = Checker::new(&m, &holds, ContactRules::default()).unwrap();
        // Hands 350 mm over the feet: reachable, the weight on the hooks pointing up.
        let (pose, v) = c.stance_pose(&[10, 11, 0, 1]).unwrap();
        let total: f64 = v.forces_n.iter().map(|f| f[2]).sum();
        assert!((total - m.total_mass() * 9.80665).abs() < 1e-6, "{total}");
        for f in &v.forces_n[..2] {
            assert!(f[2] > 0.0 && f[1].hypot(f[0]) < f[2], "hook force {f:?}");
        }
        assert!(v.torque_ratio < 1.0);
        // Hanging from one hand in the same pose loads its shoulder more than both do.
        let one = c.test(&pose, &[(0, 1.0), (1, 0.0), (2, 1.0), (3, 1.0)]);
        assert!(
            one.as_ref()
                .map_or(true, |w| w.torque_ratio > v.torque_ratio)
        );
        // Servos ten times weaker cannot hold it.
        let weak = ContactRules {
            stall_torque_nm: 0.1373,
            ..ContactRules::default()
        };
        let cw = Checker::new(&m, &holds, weak).unwrap();
        assert_eq!(
            cw.test(&pose, &[(0, 1.0), (1, 1.0), (2, 1.0), (3, 1.0)])
                .unwrap_err()
                .test,
            FailedTest::Torque
        );
        // Hands out of reach, and crossed hands, fail the prefilter.
        assert!(!c.prefilter(&[18, 19, 0, 1]));
        assert!(!c.prefilter(&[11, 10, 0, 1]));
        assert!(c.prefilter(&[10, 11, 0, 1]));
    }

    #[test]
    fn plans_a_short_ladder_to_its_top_row() {
        let m = model();
        let holds = ladder_holds();
        let plan = plan(
            &m,
            &holds,
            &ContactRules::default(),
            &SearchParams::default(),
        )
        .unwrap();
        let last = plan.stances.last().unwrap();
        let top: Vec<&str> = ["H19", "H20"].to_vec();
        assert!(
            top.contains(&last.holds["l_hand"].as_str())
                || top.contains(&last.holds["r_hand"].as_str())
        );
        // One limb per move; waypoints at most 0.1 s apart and joint speeds at most a quarter
        // of the no-load speed.
        for w in plan.stances.windows(2) {
            let d = LIMBS
                .iter()
                .filter(|l| w[0].holds[**l] != w[1].holds[**l])
                .count();
            assert_eq!(d, 1);
        }
        let speed = ContactRules::default().speed_rad_s();
        for w in plan.trajectory.waypoints.windows(2) {
            let dt = w[1].t_s - w[0].t_s;
            assert!(dt > 0.0 && dt <= MAX_WAYPOINT_DT_S + 1e-6, "dt {dt}");
            let dq = max_dq(&w[0].q_rad, &w[1].q_rad);
            assert!(
                dq <= speed * (dt + 2e-6),
                "{dq} rad in {dt} s at t = {}",
                w[0].t_s
            );
        }
        assert_eq!(plan.trajectory.events.len(), 2 * (plan.stances.len() - 1));
    }

    #[test]
    fn failure_names_the_highest_stance_and_the_test() {
        let m = model();
        // Rows 210 mm apart: no hand reaches the next row from a stance that holds.
        let holds: Vec<Hold> = ladder_holds()
            .into_iter()
            .enumerate()
            .filter(|(i, _)| (i / 2) % 3 == 0)
            .map(|(_, h)| h)
            .collect();
        let err = plan(
            &m,
            &holds,
            &ContactRules::default(),
            &SearchParams::default(),
        )
        .unwrap_err();
        let ContactError::NoPlan(f) = err else {
            panic!("expected no plan")
        };
        let text = f.to_string();
        assert!(text.contains("no climb to the top row"), "{text}");
    }

    #[test]
    fn top_row_is_within_half_a_pitch_of_the_highest_hold() {
        let z = [0.1, 0.5, 0.49, 0.47, 0.3];
        assert_eq!(top_row(&z, 0.035), vec![1, 2]);
    }

    #[test]
    fn weight_split_carries_the_weight() {
        let pts = [Point3::new(-0.05, 0.0, 0.2), Point3::new(0.05, 0.0, 0.2)];
        let f = distribute_weight(
            &pts,
            &[1.0, 1.0],
            &Point3::new(0.0, 0.0, 0.0),
            &Vector3::new(0.0, 0.0, -10.0),
        );
        assert!((f[0].z + f[1].z - 10.0).abs() < 1e-9);
        assert!((f[0].z - f[1].z).abs() < 1e-9);
    }
}
