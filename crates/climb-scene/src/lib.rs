//! Scene files: the TOML description of a climb (robot, wall and ring holds, servos,
//! simulation, planning, camera, outputs), read with serde and validated once.
//!
//! Units in the file are the ones a user speaks: millimetres on the wall, degrees for joint
//! angles and camera angles, seconds for time. [`Scene`] converts them to SI once
//! ([`Scene::holds_world`], [`Wall::wall_to_world`]).
//!
//! World frame: Z up; the wall's climbing face is the plane y = 0 and the robot climbs on the
//! y < 0 side, facing +Y (a face of `incline_deg` ≠ 90 turns about its bottom edge, see
//! [`WallGeometry`]). Wall coordinates (x_mm, y_mm) have their origin at the top-left
//! corner A of the board as the climber sees it, x to the right, y downwards (eq. 6.2);
//! the board's left edge is at world x = 0 and its bottom edge at world z = `bottom_mm`.

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

pub mod depth;
pub mod dotted;
mod error;
pub mod face;
pub mod limits;
pub mod rng;
pub mod sensors;
pub mod trajectory;
pub mod walls;
pub mod world;
pub use climb_robot::Limb;
pub use error::{
    SceneError, line_col, num, read_file_bytes, read_text_file, shorten, text_from_bytes,
};
pub use sensors::Sensors;
pub use world::{
    BoardBox, ContactRules, FaceFrame, GripRule, Hold as WorldHold, HoldFault, Holds, Panel,
    PlanSettings, Profile, SimSettings, StartSpec, WallGeometry, World,
};

/// The names of the four limbs in files, in [`Limb`] order (LH, RH, LF, RF).
pub const LIMBS: [&str; 4] = Limb::NAMES;

/// A whole scene as written in the file (units as written), after validation.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Free-text name shown in summaries.
    #[serde(default)]
    pub name: String,
    pub robot: Robot,
    pub wall: Wall,
    #[serde(default)]
    pub servos: Servos,
    #[serde(default)]
    pub simulation: Simulation,
    #[serde(default)]
    pub planning: Planning,
    #[serde(default)]
    pub camera: Camera,
    #[serde(default)]
    pub outputs: Outputs,
    /// The robot's simulated sensors (`[sensors]`; none without the table).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensors: Option<Sensors>,
    /// Feedback on the robot's sensors (`[control]`; none: open loop).
    #[serde(default, skip_serializing_if = "Control::is_open_loop")]
    pub control: Control,
    /// The file the scene was read from (not a key of the file).
    #[serde(skip)]
    pub path: PathBuf,
    /// The robot's climbing description (`robot.description`, else `<urdf stem>.climb.toml`
    /// beside the URDF, else the KHR-3HV's), read with the scene (not a key of the file).
    #[serde(skip, default = "climb_robot::khr3hv::description")]
    pub description: Arc<climb_robot::Description>,
}

/// `[robot]`: which URDF, and where it starts.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Robot {
    /// URDF path, relative to the scene file.
    pub urdf: PathBuf,
    /// The robot's climbing description, relative to the scene file (default:
    /// `<urdf stem>.climb.toml` beside the URDF when there is one, else the KHR-3HV's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<PathBuf>,
    /// Initial joint angles, degrees, by joint name; joints not named start at 0.
    #[serde(default)]
    pub joints_deg: BTreeMap<String, f64>,
    /// Holds gripped at the start, by limb (the description's limb names, or the slots'
    /// `l_hand`, `r_hand`, `l_foot`, `r_foot`) → hold id.
    /// The simulator solves the initial pose from these when given.
    #[serde(default)]
    pub start_holds: BTreeMap<String, String>,
    /// Initial position of the root link in the world, m (optional: derived from the start holds).
    #[serde(default)]
    pub base_position_m: Option<[f64; 3]>,
    /// Initial orientation of the root link as roll, pitch, yaw in degrees (default: facing
    /// the wall as the description says; the KHR-3HV's yaw 90°).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_rpy_deg: Option<[f64; 3]>,
    /// The hands: `hooks` (the default, §3.1.3: they hang on rings and pegs) or `rubber`
    /// (§7.2: hooks wrapped in rubber, which press on jugs as well).
    #[serde(default, skip_serializing_if = "Hands::is_hooks")]
    pub hands: Hands,
}

/// What the robot's hands are (`[robot] hands`).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Hands {
    /// Bare hooks: rings and pegs.
    #[default]
    Hooks,
    /// Hooks wrapped in rubber: rings, pegs and jugs (friction contact, §7.2).
    Rubber,
}

impl Hands {
    pub fn is_hooks(&self) -> bool {
        *self == Hands::Hooks
    }
}

/// What a hold is (`kind` of a `[[wall.holds]]` entry).
#[derive(
    Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default, PartialOrd, Ord, Hash,
)]
#[serde(rename_all = "snake_case")]
pub enum HoldKind {
    /// A metal ring standing out of the board (`[wall.ring]`): a hook hangs in it, a foot
    /// stands in it.
    #[default]
    Ring,
    /// A horizontal cylinder square to the face (`[wall.peg]`): a hook hangs on it and a foot
    /// stands on it, both by friction along the peg.
    Peg,
    /// A rounded hold (`[wall.jug]`, a half-sphere on the face): a limb presses on its upper
    /// surface inside a friction cone; it cannot be pulled.
    Jug,
}

impl HoldKind {
    pub const ALL: [HoldKind; 3] = [HoldKind::Ring, HoldKind::Peg, HoldKind::Jug];

    pub fn is_ring(&self) -> bool {
        *self == HoldKind::Ring
    }

    /// The name in files: `ring`, `peg` or `jug`.
    pub fn name(&self) -> &'static str {
        match self {
            HoldKind::Ring => "ring",
            HoldKind::Peg => "peg",
            HoldKind::Jug => "jug",
        }
    }
}

impl std::str::FromStr for HoldKind {
    type Err = String;
    fn from_str(s: &str) -> Result<HoldKind, String> {
        HoldKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("unknown hold kind {s:?} (use ring, peg or jug)"))
    }
}

impl std::fmt::Display for HoldKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// `[wall]`: the pegboard and its ring holds.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Wall {
    /// Board width (side AB), mm.
    pub width_mm: f64,
    /// Board height (side AC), mm.
    pub height_mm: f64,
    /// Board thickness, mm (behind the face).
    #[serde(default = "default_thickness")]
    pub thickness_mm: f64,
    /// The face's angle from the horizontal, degrees: 90 (the default) vertical, below 90 a
    /// slab leaning away from the climber, above 90 an overhang. The face turns about its bottom
    /// edge; hold coordinates are measured along the face.
    #[serde(default = "default_incline")]
    pub incline_deg: f64,
    /// Flat panels stacked from the bottom up instead of one face of `incline_deg`: a
    /// vertical wall over an overhang, a slab under a headwall, a kicker. Their heights sum to
    /// `height_mm`; hold coordinates run along the faces as if they were unfolded flat.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub panels: Vec<PanelSpec>,
    /// Height of the board's bottom edge above the floor, mm.
    #[serde(default)]
    pub bottom_mm: f64,
    /// Spacing of the drilled hole grid, mm; holds must sit on it (within `hole_tolerance_mm`).
    pub hole_pitch_mm: f64,
    /// Offset of the first hole from the top-left corner along x and y, mm.
    #[serde(default)]
    pub hole_offset_mm: [f64; 2],
    /// How far a hold may sit off the hole grid, mm.
    #[serde(default = "default_hole_tolerance")]
    pub hole_tolerance_mm: f64,
    /// Ring geometry shared by all holds.
    #[serde(default)]
    pub ring: Ring,
    /// Peg geometry and friction, shared by the holds of kind `peg`.
    #[serde(default, skip_serializing_if = "Peg::is_default")]
    pub peg: Peg,
    /// Jug geometry and friction, shared by the holds of kind `jug`.
    #[serde(default, skip_serializing_if = "Jug::is_default")]
    pub jug: Jug,
    /// Numbering of holds without an explicit id: `distance` (§6.3.3: by distance from the
    /// top-left corner, nearest is H1) or `file` (in the order written).
    #[serde(default)]
    pub numbering: Numbering,
    /// The ring holds.
    #[serde(default)]
    pub holds: Vec<HoldSpec>,
}

/// `[[wall.panels]]`: one flat panel of the wall, from the bottom up.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PanelSpec {
    /// Length from its bottom edge to its top edge, along the face, mm.
    pub height_mm: f64,
    /// Angle from the horizontal, degrees (90 vertical, below a slab, above an overhang).
    #[serde(default = "default_incline")]
    pub incline_deg: f64,
}

fn default_thickness() -> f64 {
    18.0
}
fn default_incline() -> f64 {
    90.0
}
fn default_hole_tolerance() -> f64 {
    0.5
}

/// Hold numbering rule.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Numbering {
    #[default]
    Distance,
    File,
}

/// Ring hold geometry (a metal ring standing out of the board on a bolt).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Ring {
    /// Radius of the ring's centre line, mm.
    pub radius_mm: f64,
    /// Radius of the ring's wire, mm.
    pub wire_radius_mm: f64,
    /// Distance of the ring's centre in front of the wall face, mm.
    pub standoff_mm: f64,
}

impl Default for Ring {
    fn default() -> Self {
        Ring {
            radius_mm: 12.0,
            wire_radius_mm: 2.5,
            standoff_mm: 20.0,
        }
    }
}

/// Peg geometry (a steel or wooden dowel square to the face) and the friction along it.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Peg {
    /// Radius, mm.
    pub radius_mm: f64,
    /// Length out of the face, mm; a limb grips it on its axis at the ring's `standoff_mm`.
    pub length_mm: f64,
    /// Coulomb friction of a hook or a foot along the peg (aluminium on a wooden dowel).
    pub friction: f64,
    /// Largest force the peg holds, N.
    pub max_force_n: f64,
}

impl Default for Peg {
    fn default() -> Self {
        Peg {
            radius_mm: 6.0,
            length_mm: 40.0,
            friction: 0.5,
            max_force_n: 40.0,
        }
    }
}

impl Peg {
    pub fn is_default(&self) -> bool {
        *self == Peg::default()
    }
}

/// Jug geometry (a half-sphere on the face) and the friction of a limb pressing on it.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Jug {
    /// Radius of the half-sphere, mm. A limb presses on it near its top, where its surface
    /// faces 60° from the face's normal toward the face's up (`world::JUG_GRIP_RAD`).
    pub radius_mm: f64,
    /// Coulomb friction of a limb on it (rubber on a resin hold, §7.2).
    pub friction: f64,
    /// Largest force the jug takes, N.
    pub max_force_n: f64,
}

impl Default for Jug {
    fn default() -> Self {
        Jug {
            radius_mm: 30.0,
            friction: 1.0,
            max_force_n: 40.0,
        }
    }
}

impl Jug {
    pub fn is_default(&self) -> bool {
        *self == Jug::default()
    }
}

/// One `[[wall.holds]]` entry.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct HoldSpec {
    /// Identifier such as `H17`; assigned by the numbering rule when absent.
    #[serde(default)]
    pub id: Option<String>,
    /// Position from the top-left corner, x to the right, mm.
    pub x_mm: f64,
    /// Position from the top-left corner, y downwards, mm.
    pub y_mm: f64,
    /// `ring` (the default), `peg` or `jug`.
    #[serde(default, skip_serializing_if = "HoldKind::is_ring")]
    pub kind: HoldKind,
}

/// A validated hold: id, wall position in mm (top-left origin, y down) and kind.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Hold {
    pub id: String,
    pub x_mm: f64,
    pub y_mm: f64,
    #[serde(default, skip_serializing_if = "HoldKind::is_ring")]
    pub kind: HoldKind,
}

/// `[servos]`: the servo model (§4.4.3.2) and its gains, for every joint unless overridden.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Servos {
    /// Stall torque, N·m (KRS-2552HV: 14 kgf·cm = 1.373 N·m).
    pub stall_torque_nm: f64,
    /// No-load speed, rad/s (0.14 s/60° = 7.48 rad/s).
    pub no_load_speed_rad_s: f64,
    /// Proportional gain, N·m/rad.
    pub kp_nm_per_rad: f64,
    /// Derivative gain, N·m·s/rad.
    pub kd_nm_s_per_rad: f64,
    /// Gravity compensation on/off.
    pub gravity_compensation: bool,
    /// Angular-speed feed-forward on/off.
    pub speed_feed_forward: bool,
    /// Reflected rotor inertia added to each joint, kg·m² (KRS-2552HV: not published; 5e-4 is
    /// an estimate, see docs/simulation.md).
    pub armature_kg_m2: f64,
    /// Per-joint gain overrides by joint name.
    pub overrides: BTreeMap<String, ServoOverride>,
}

impl Default for Servos {
    fn default() -> Self {
        Servos {
            stall_torque_nm: 1.373,
            no_load_speed_rad_s: 7.48,
            kp_nm_per_rad: 6.0,
            kd_nm_s_per_rad: 0.08,
            gravity_compensation: true,
            speed_feed_forward: true,
            armature_kg_m2: 5e-4,
            overrides: BTreeMap::new(),
        }
    }
}

/// Per-joint servo override.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ServoOverride {
    #[serde(default)]
    pub kp_nm_per_rad: Option<f64>,
    #[serde(default)]
    pub kd_nm_s_per_rad: Option<f64>,
    #[serde(default)]
    pub stall_torque_nm: Option<f64>,
    /// Reflected rotor inertia, kg·m².
    #[serde(default)]
    pub armature_kg_m2: Option<f64>,
    /// Passive viscous damping, N·m·s/rad (default: the URDF's `<dynamics damping>`).
    #[serde(default)]
    pub damping_nm_s_per_rad: Option<f64>,
}

/// `[simulation]`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Simulation {
    /// Simulated duration, s (a trajectory may extend it).
    pub duration_s: f64,
    /// Physics time step, s.
    pub dt_s: f64,
    /// Solver substeps per step.
    pub substeps: usize,
    /// Gravity, m/s² (world frame).
    pub gravity_m_s2: [f64; 3],
    /// When a commanded grip engages: `capture` (the default, the dissertation's idealised
    /// grip: the limb's frame within `capture_radius_mm` of the grip point) or `geometric` (a
    /// hook inside a ring's opening, a sole resting on the hold).
    pub grip_engagement: GripEngagement,
    /// With `grip_engagement = "capture"`, a grip engages when the limb's frame is within this
    /// distance of the hold's grip point, mm.
    pub capture_radius_mm: f64,
    /// A grip breaks when its pull exceeds this force, N.
    pub grip_break_force_n: f64,
    /// A hand hook lets go when the ring's force on it points more than this far from straight
    /// up, degrees (90: any force with a downward component unhooks it).
    pub hook_cone_deg: f64,
    /// Trajectory JSON to replay, relative to the scene file.
    pub trajectory: Option<PathBuf>,
    /// Whether the robot's own links collide with each other (`none`, `non_adjacent`).
    pub self_collision: SelfCollision,
    /// How a step integrates the servos' PD force (`backward_euler`, `trapezoidal`).
    pub servo_integration: ServoIntegration,
    /// Faults injected into the run (`[[simulation.faults]]`), to test recovery.
    pub faults: Vec<Fault>,
}

/// One `[[simulation.faults]]` entry: something the plan does not know about one hold.
///
/// - `offset_mm = [dx, dy]`: a belief error. The planner sees the hold this far (wall mm, x
///   right, y down) from where it is, as a mis-detection would place it; the simulator has it
///   where it is, so a grip planned there misses when the offset exceeds the capture radius.
///   After a miss the robot has felt the ring: a re-plan uses its true position.
/// - `breaks_at_s = T`: the hold breaks off the wall at simulated time T: a grip on it breaks
///   then, and it cannot be gripped afterwards (a re-plan avoids it).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Fault {
    /// The hold's id (`H7`).
    pub hold: String,
    /// Where the planner believes the hold is, relative to where it is, wall mm.
    #[serde(default)]
    pub offset_mm: [f64; 2],
    /// When the hold breaks off the wall, s.
    #[serde(default)]
    pub breaks_at_s: Option<f64>,
}

impl Default for Simulation {
    fn default() -> Self {
        Simulation {
            duration_s: 10.0,
            dt_s: 0.001,
            substeps: 4,
            gravity_m_s2: [0.0, 0.0, -9.80665],
            grip_engagement: GripEngagement::Capture,
            capture_radius_mm: 15.0,
            grip_break_force_n: 40.0,
            hook_cone_deg: 90.0,
            trajectory: None,
            self_collision: SelfCollision::None,
            servo_integration: ServoIntegration::BackwardEuler,
            faults: Vec::new(),
        }
    }
}

/// Self-collision policy.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum SelfCollision {
    #[default]
    None,
    NonAdjacent,
}

/// `[control]`: feedback that closes the loop on the robot's sensors (docs/simulation.md,
/// "Feedback"). The default is the dissertation's open loop.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Control {
    /// The feedback in use: `head_camera` (before each grip the head camera sees the hold and
    /// the reach is re-solved to where it is seen). Empty: open loop.
    pub feedback: Vec<Feedback>,
    /// The link the head camera is fixed to (its origin is the camera's centre; default: the
    /// description's `camera_link`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub head_camera_link: Option<String>,
    /// The head camera's noise σ at 1 m, per axis, mm; it grows with the square of the
    /// distance (the Kinect's law, Khoshelham & Oude Elberink 2012: about 1.6 mm at 1 m).
    pub camera_sigma_mm_at_1m: f64,
    /// Seed of the camera's noise.
    pub seed: u64,
}

impl Default for Control {
    fn default() -> Self {
        Control {
            feedback: Vec::new(),
            head_camera_link: None,
            camera_sigma_mm_at_1m: depth::KINECT_SIGMA_MM_AT_1M,
            seed: 0,
        }
    }
}

impl Control {
    /// Whether this is the default, open-loop table (not written back).
    pub fn is_open_loop(&self) -> bool {
        *self == Control::default()
    }

    /// Whether the head camera's feedback is on.
    pub fn head_camera(&self) -> bool {
        self.feedback.contains(&Feedback::HeadCamera)
    }
}

/// One kind of feedback (`control.feedback`).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Feedback {
    /// Re-solve each reach to the hold as the head camera sees it.
    HeadCamera,
}

/// When a commanded grip engages (`simulation.grip_engagement`; docs/simulation.md, "Grips").
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum GripEngagement {
    /// The dissertation's idealised grip: the limb's frame within `capture_radius_mm` of the
    /// grip point, whatever the geometry. The default while the climb is open loop: a grip
    /// anchors where the limb is, offsets add up over a climb, and without feedback a later
    /// reach can end beside its ring (docs/simulation.md, "Grips").
    #[default]
    Capture,
    /// By the hold's and the limb's geometry: a hook whose engagement point is inside a ring's
    /// opening (its radius less the hook's half-thickness) and has entered it from above, a
    /// sole resting on the ring's wire, a limb seated on a peg or on a jug's surface; a limb
    /// not there yet seeks the hold for a short window.
    Geometric,
}

/// How a step integrates a servo's PD force `kp (q* − q) + kd (q̇* − q̇)` (docs/simulation.md,
/// "Servos").
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum ServoIntegration {
    /// At the end of the step (rapier's implicit motor): first order, strongly damped. The
    /// default, and what the CoG goldens were recorded with.
    #[default]
    BackwardEuler,
    /// The mean of the law at the step's start and at its end (the trapezoidal rule on the
    /// force), with the trajectory sampled at mid-step: a quarter to a half of the time-step
    /// error of `backward_euler` on a moving climb.
    Trapezoidal,
}

/// `[planning]`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Planning {
    /// Planner: `contact` (the stance-graph planner, default) or `rhsa` (the dissertation's
    /// Right Hand Search Algorithm with its 4-3-4 local planner).
    pub planner: Planner,
    /// Spacing of the scan grid O, mm.
    pub scan_step_mm: f64,
    /// Reach of a hand from its shoulder, mm (defaults from the robot when 0).
    pub arm_reach_mm: f64,
    /// Reach of a foot from its hip, mm (defaults from the robot when 0).
    pub leg_reach_mm: f64,
    /// Duration of one limb move, s.
    pub move_duration_s: f64,
    /// Goal: the route must end on a hold at most this far below the top edge, mm.
    pub top_margin_mm: f64,
    /// Contact planner: the most a limb may rise in one move, mm (0: no limit beyond its
    /// reach). A row's spacing makes the climb go row by row instead of skipping rows.
    pub max_rise_mm: f64,
    /// Contact planner: the goal needs the right hand on a top-row hold (the goal of the
    /// dissertation's Right Hand Search, §6.4) instead of either hand.
    pub right_hand_goal: bool,
    /// Where `climb run` takes the holds from when it plans: `scene` (the `[[wall.holds]]`)
    /// or `kinect` (detected in the simulated Kinect's depth image, §6.3).
    pub holds_from: HoldsSource,
    /// Equilibrium test every planned stance must pass: `paper` (the planar test of
    /// chapter 5) or `spatial` (also the 3-D friction-cone and servo-torque test).
    pub equilibrium: Equilibrium,
    /// How `climb run` turns the plan into joint motion: `paper` (the trajectory of the
    /// dissertation's 4-3-4 local planner, as `climb plan` writes it) or `whole_body`
    /// (whole-body stances pulled toward the simulator's climbing posture).
    pub motion: Motion,
    /// When a grip is missed or breaks during `climb run`, re-plan from the simulated state
    /// (the holds still held, the current pose) and go on (`true`, default); `false` replays
    /// the plan open loop, as the dissertation does.
    pub recovery: bool,
}

/// The climbing planner.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Planner {
    /// The dissertation's Right Hand Search Algorithm (§6.4) and 4-3-4 local planner (§6.5).
    Rhsa,
    /// The multi-step contact planner over stances (A* with whole-body feasibility of every
    /// stance and of the motion between them; `climb_plan::contact`): it climbs walls the
    /// dissertation's planner does not.
    #[default]
    Contact,
}

/// The equilibrium test every planned stance must pass.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Equilibrium {
    /// The planar test of chapter 5.
    #[default]
    Paper,
    /// The planar test and the 3-D friction-cone and servo-torque test.
    Spatial,
}

/// Motion generation for a planned climb.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Motion {
    #[default]
    Paper,
    WholeBody,
}

/// Source of the holds the planner sees.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum HoldsSource {
    #[default]
    Scene,
    Kinect,
}

impl Default for Planning {
    fn default() -> Self {
        Planning {
            planner: Planner::Contact,
            scan_step_mm: 10.0,
            arm_reach_mm: 0.0,
            leg_reach_mm: 0.0,
            move_duration_s: 2.0,
            top_margin_mm: 200.0,
            max_rise_mm: 0.0,
            right_hand_goal: false,
            holds_from: HoldsSource::Scene,
            equilibrium: Equilibrium::Paper,
            motion: Motion::Paper,
            recovery: true,
        }
    }
}

/// `[camera]`: the render camera and the simulated Kinect.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Camera {
    /// Eye position, m (world).
    pub eye_m: [f64; 3],
    /// Point looked at, m (world).
    pub target_m: [f64; 3],
    /// World direction shown upwards in the image (default +Z; need not be perpendicular to
    /// the view direction, must not be parallel to it).
    pub up: [f64; 3],
    /// Vertical field of view, degrees.
    pub fov_deg: f64,
    /// Image size, pixels.
    pub width_px: u32,
    pub height_px: u32,
    /// Kinect pose (looks at the wall from the climber's side), m.
    pub kinect_eye_m: [f64; 3],
    pub kinect_target_m: [f64; 3],
    /// The Kinect's depth noise σ at 1 m, mm, growing with the square of the depth (0, the
    /// default: exact readings). Khoshelham & Oude Elberink 2012 measured about 1.6 mm at 1 m.
    #[serde(skip_serializing_if = "is_zero")]
    pub kinect_sigma_mm_at_1m: f64,
    /// The Kinect's depth step at 1 m, mm, coarsening with the square of the depth (0: 1 mm
    /// everywhere); the same paper: about 2.8 mm at 1 m (7 cm at 5 m).
    #[serde(skip_serializing_if = "is_zero")]
    pub kinect_step_mm_at_1m: f64,
    /// Seed of the Kinect's noise.
    #[serde(skip_serializing_if = "is_zero_u64")]
    pub kinect_seed: u64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn is_zero_u64(v: &u64) -> bool {
    *v == 0
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            eye_m: [0.455, -1.6, 0.75],
            target_m: [0.455, 0.0, 0.45],
            fov_deg: 40.0,
            width_px: 640,
            height_px: 480,
            kinect_eye_m: [0.455, -1.25, 0.455],
            kinect_target_m: [0.455, 0.0, 0.455],
            up: [0.0, 0.0, 1.0],
            kinect_sigma_mm_at_1m: 0.0,
            kinect_step_mm_at_1m: 0.0,
            kinect_seed: 0,
        }
    }
}

/// `[outputs]`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Outputs {
    /// Trace sampling rate, Hz.
    pub trace_rate_hz: f64,
    /// Times at which to render snapshot PNGs, s.
    pub snapshots_s: Vec<f64>,
    /// Also render a snapshot every this many seconds, s (0: none).
    pub snapshot_every_s: f64,
    /// Whether to draw the CoG plot.
    pub cog_plot: bool,
    /// Whether `climb run` writes `climb.mp4` (needs `ffmpeg` on the PATH).
    pub video: bool,
    /// Frame rate of the video, frames per simulated second.
    pub video_fps: f64,
    /// Whether `climb run` writes the Rerun recording `climb.rrd` (as `--rerun` does; needs a
    /// `climb` built with the `rerun` feature).
    pub rerun: bool,
}

impl Default for Outputs {
    fn default() -> Self {
        Outputs {
            trace_rate_hz: 100.0,
            snapshots_s: Vec::new(),
            snapshot_every_s: 0.0,
            cog_plot: true,
            video: true,
            video_fps: 30.0,
            rerun: false,
        }
    }
}

impl Scene {
    /// Read and validate a scene file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Scene, SceneError> {
        let path = path.as_ref();
        let text = read_text_file(path, "a scene", limits::SCENE_FILE_BYTES)?;
        Scene::from_str_at(&text, path)
    }

    /// Parse and validate scene text; `path` names it in errors and anchors relative paths.
    pub fn from_str_at(text: &str, path: &Path) -> Result<Scene, SceneError> {
        let mut scene: Scene =
            toml::from_str(text).map_err(|e| SceneError::from_toml(path, text, &e))?;
        scene.path = path.to_path_buf();
        scene.description = scene.read_description()?;
        scene.take_robot_servos(text);
        scene.validate(text)?;
        Ok(scene)
    }

    /// The robot's servo figures (its description's `[servos]`) for the `[servos]` keys the
    /// scene's text does not set.
    fn take_robot_servos(&mut self, text: &str) {
        let given: Vec<String> = toml::from_str::<toml::Table>(text)
            .ok()
            .and_then(|t| t.get("servos").and_then(|v| v.as_table()).cloned())
            .map(|t| t.keys().cloned().collect())
            .unwrap_or_default();
        let d = self.description.clone();
        for (key, v) in d.servos.values() {
            if given.iter().any(|g| g == key) {
                continue;
            }
            let s = &mut self.servos;
            match key {
                "stall_torque_nm" => s.stall_torque_nm = v,
                "no_load_speed_rad_s" => s.no_load_speed_rad_s = v,
                "kp_nm_per_rad" => s.kp_nm_per_rad = v,
                "kd_nm_s_per_rad" => s.kd_nm_s_per_rad = v,
                "armature_kg_m2" => s.armature_kg_m2 = v,
                _ => unreachable!("ServoDefaults::values names these keys"),
            }
        }
    }

    /// The climbing description the scene names, or the one beside its URDF, or the KHR-3HV's.
    pub fn read_description(&self) -> Result<Arc<climb_robot::Description>, SceneError> {
        let path = match &self.robot.description {
            Some(p) => self.resolve(p),
            None => {
                let beside = climb_robot::Description::path_for_urdf(&self.urdf_path());
                if !beside.is_file() {
                    return Ok(climb_robot::khr3hv::description());
                }
                beside
            }
        };
        climb_robot::Description::from_file(&path)
            .map(Arc::new)
            .map_err(|e| SceneError::Description(Box::new(e)))
    }

    /// The URDF path resolved against the scene's folder.
    pub fn urdf_path(&self) -> PathBuf {
        self.resolve(&self.robot.urdf)
    }

    /// The trajectory path resolved against the scene's folder, if one is given.
    pub fn trajectory_path(&self) -> Option<PathBuf> {
        self.simulation.trajectory.as_ref().map(|p| self.resolve(p))
    }

    /// A path from the file, relative to the scene's folder.
    pub fn resolve(&self, p: &Path) -> PathBuf {
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            self.path.parent().unwrap_or(Path::new("")).join(p)
        }
    }

    /// The holds with ids assigned (explicit ids kept; the rest numbered by the wall's rule),
    /// sorted by id number.
    pub fn holds(&self) -> Vec<Hold> {
        self.wall.numbered_holds()
    }

    /// A hold by id.
    pub fn hold(&self, id: &str) -> Option<Hold> {
        self.holds().into_iter().find(|h| h.id == id)
    }

    /// Ring centres in the world frame, m, with their ids.
    pub fn holds_world(&self) -> Vec<(String, Point3<f64>)> {
        self.holds()
            .into_iter()
            .map(|h| {
                let p = self.wall.wall_to_world(h.x_mm, h.y_mm);
                (h.id, p)
            })
            .collect()
    }

    /// Gravity as a vector, m/s².
    pub fn gravity(&self) -> Vector3<f64> {
        Vector3::from(self.simulation.gravity_m_s2)
    }
}

impl Wall {
    /// World position (m) of the ring centre of a hold at wall coordinates (mm, top-left
    /// origin, y down): on a vertical face x = x_mm, z = bottom + height − y_mm, y = −standoff;
    /// on an inclined one [`WallGeometry::wall_to_world`].
    pub fn wall_to_world(&self, x_mm: f64, y_mm: f64) -> Point3<f64> {
        if !self.is_vertical() {
            return WallGeometry::from_wall(self).wall_to_world([x_mm, y_mm]);
        }
        Point3::new(
            x_mm / 1000.0,
            -self.ring.standoff_mm / 1000.0,
            (self.bottom_mm + self.height_mm - y_mm) / 1000.0,
        )
    }

    /// Wall coordinates (mm) of a world point's projection onto the wall face.
    pub fn world_to_wall(&self, p: &Point3<f64>) -> (f64, f64) {
        if !self.is_vertical() {
            let [x, y] = WallGeometry::from_wall(self).world_to_wall(p);
            return (x, y);
        }
        (p.x * 1000.0, self.bottom_mm + self.height_mm - p.z * 1000.0)
    }

    /// Whether the wall is one vertical face (`incline_deg` 90 and no panels but at most one
    /// vertical one).
    pub fn is_vertical(&self) -> bool {
        self.incline_deg == 90.0
            && self.panels.iter().all(|p| p.incline_deg == 90.0)
            && self.panels.len() <= 1
    }

    /// The panels in metres, bottom first: `[[wall.panels]]`, else one face of the board's
    /// height at `incline_deg`.
    pub fn panels_m(&self) -> Vec<Panel> {
        if self.panels.is_empty() {
            return vec![Panel {
                length_m: self.height_mm / 1000.0,
                incline_deg: self.incline_deg,
            }];
        }
        self.panels
            .iter()
            .map(|p| Panel {
                length_m: p.height_mm / 1000.0,
                incline_deg: p.incline_deg,
            })
            .collect()
    }

    /// Holds with ids: explicit ids kept, the others numbered H1, H2, … by the numbering rule
    /// skipping numbers already taken; the result is sorted by hold number.
    pub fn numbered_holds(&self) -> Vec<Hold> {
        let mut order: Vec<usize> = (0..self.holds.len()).collect();
        if self.numbering == Numbering::Distance {
            // §6.3.3: a hold nearer the top-left corner gets a smaller index; ties by x then y.
            order.sort_by(|&a, &b| {
                let (ha, hb) = (&self.holds[a], &self.holds[b]);
                let da = ha.x_mm.hypot(ha.y_mm);
                let db = hb.x_mm.hypot(hb.y_mm);
                da.total_cmp(&db)
                    .then(ha.x_mm.total_cmp(&hb.x_mm))
                    .then(ha.y_mm.total_cmp(&hb.y_mm))
            });
        }
        let taken: std::collections::BTreeSet<String> =
            self.holds.iter().filter_map(|h| h.id.clone()).collect();
        let mut next = 1usize;
        let mut out = Vec::with_capacity(self.holds.len());
        for i in order {
            let h = &self.holds[i];
            let id = match &h.id {
                Some(id) => id.clone(),
                None => loop {
                    let cand = format!("H{next}");
                    next += 1;
                    if !taken.contains(&cand) {
                        break cand;
                    }
                },
            };
            out.push(Hold {
                id,
                x_mm: h.x_mm,
                y_mm: h.y_mm,
                kind: h.kind,
            });
        }
        out.sort_by(|a, b| {
            hold_number(&a.id)
                .cmp(&hold_number(&b.id))
                .then(a.id.cmp(&b.id))
        });
        out
    }
}

/// The number of an id like `H17` (ids without a number sort last).
pub fn hold_number(id: &str) -> u64 {
    id.trim_start_matches(|c: char| !c.is_ascii_digit())
        .parse()
        .unwrap_or(u64::MAX)
}

mod validate;
