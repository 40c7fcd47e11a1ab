//! The validated world: a scene file turned once into SI, typed values. Every consumer (the
//! planners, the simulator, the renderer, the writers) takes a [`World`], never the file form.
//!
//! The file speaks millimetres, degrees and strings; here the wall is in metres, the holds are
//! numbered once and carry their world positions, every choice is an enum, and the contact
//! rules (hook cone, foot friction, force limit, capture radius) live in one place,
//! [`ContactRules`], read by both the planner and the simulator.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;

use climb_model::Model;
use climb_robot::{ContactKind, Description, HangRequest, Limb, RobotState, StartRequest};
use nalgebra::{Point3, UnitQuaternion, Vector3};

pub use crate::face::{FaceFrame, MAX_PANELS, Panel, Profile};
use crate::{
    Camera, Equilibrium, HoldKind, HoldsSource, Motion, Outputs, Planner, Planning, Robot, Scene,
    SceneError, SelfCollision, ServoIntegration, Servos, Simulation, Wall,
};

/// A hook lets go of its ring when the part of its load outside the hook cone exceeds this,
/// N: the ring sits in the hook's bend, so a load just outside the cone (a lightly loaded hook
/// pressed sideways, |F|·sin(θ − cone) small) is held by the seat and friction; a load well
/// outside it (the ring pushing the hook down off itself) unhooks it. Half a newton is a
/// thirtieth of the robot's weight; solver noise on an unloaded grip is ~1e-3 N.
pub const HOOK_SLIP_N: f64 = 0.5;
/// For this long after a grip is made the hook's load direction is not judged, s: the hook
/// seats on its ring while the arm's last motion dies out (the limb-move phases last ≥ 0.5 s).
pub const HOOK_SEAT_S: f64 = 0.3;
/// Relative weight of a foot in the servo controller's weight distribution (a hand's is 1),
/// which the planner's stance checks use too: the hooks can only pull, so the controller plans
/// for the hands to carry most of the weight and the feet to steady the body; with equal
/// weights a foot's grip at the end of a move took the load off a hook until the ring pushed
/// it off (pegboard, t = 26 s).
pub const FOOT_WEIGHT_SHARE: f64 = 0.25;
/// Before a release, the limb's share of the weight in the gravity compensation ramps from 1
/// to 0 over this time, s; after a grip it ramps back up over the same time. Set to a quarter
/// of the dissertation-style 2 s limb move so the body is unloaded well before release.
pub const LOAD_RAMP_S: f64 = 0.5;
/// Friction coefficient of a foot (aluminium sole) on a ring.
pub const FOOT_FRICTION: f64 = 0.5;
/// Where a limb presses on a jug: the point of its half-sphere this far from the face's
/// normal toward the face's up, rad (60°: near the top, where a climber presses; on a vertical
/// face its normal is 30° from up, so a friction coefficient over tan 30° holds a load straight
/// down; a slab turns the point further up, an overhang down). At 45° the hands on a 75° slab
/// needed 44–80° from the normal, outside rubber's cone.
pub const JUG_GRIP_RAD: f64 = std::f64::consts::FRAC_PI_3;
/// The planner keeps forces on pegs and jugs inside this fraction of their friction
/// coefficient, so a planned stance does not sit on the edge of the cone that slips.
pub const PLAN_FRICTION_FRACTION: f64 = 0.8;
/// The planner keeps a hook's force this far inside the simulator's hook cone, degrees, so a
/// planned stance does not sit on the edge of the rule that unhooks it.
pub const PLAN_HOOK_MARGIN_DEG: f64 = 10.0;

/// One hold: its id (numbered once), wall coordinates, world position and kind.
#[derive(Debug, Clone, PartialEq)]
pub struct Hold {
    /// `H1`, `H2`, … (or the file's own id).
    pub id: String,
    /// Wall coordinates from the top-left corner A, x right, y down, mm (eq. 6.2).
    pub wall_mm: [f64; 2],
    /// Where a limb's engagement frame grips it, world, m: a ring's centre, a point on a
    /// peg's axis at the ring's standoff, a point on a jug's surface (see [`WallGeometry::grip_point`]).
    pub world_m: Point3<f64>,
    pub kind: HoldKind,
    /// Axis of the hold's friction cone, world, unit: square to a peg's axis and up along the
    /// face; a jug's surface normal at the grip point; +z for a ring.
    pub axis: Vector3<f64>,
}

impl Hold {
    /// A ring hold at `world_m`.
    pub fn ring(id: impl Into<String>, wall_mm: [f64; 2], world_m: Point3<f64>) -> Hold {
        Hold {
            id: id.into(),
            wall_mm,
            world_m,
            kind: HoldKind::Ring,
            axis: Vector3::z(),
        }
    }
}

/// The holds of a wall, sorted by id number, with lookup by id.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Holds {
    list: Vec<Hold>,
    by_id: BTreeMap<String, usize>,
}

impl Holds {
    /// Index the holds (ids must be unique; the scene validator ensures it).
    pub fn new(list: Vec<Hold>) -> Holds {
        let by_id = list
            .iter()
            .enumerate()
            .map(|(i, h)| (h.id.clone(), i))
            .collect();
        Holds { list, by_id }
    }

    /// Every hold, sorted by id number.
    pub fn all(&self) -> &[Hold] {
        &self.list
    }

    /// A hold by id.
    pub fn get(&self, id: &str) -> Option<&Hold> {
        self.by_id.get(id).map(|&i| &self.list[i])
    }

    pub fn len(&self) -> usize {
        self.list.len()
    }

    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }

    /// The top row: every hold within half a hole pitch of the highest one. This is the goal of
    /// a planned climb: [`top_row`](Holds::top_row) is the one definition the planners' goal and
    /// `reached_top` in the summary share.
    pub fn top_row(&self, hole_pitch_m: f64) -> Vec<String> {
        let top = self
            .list
            .iter()
            .map(|h| h.world_m.z)
            .fold(f64::NEG_INFINITY, f64::max);
        self.list
            .iter()
            .filter(|h| h.world_m.z >= top - hole_pitch_m / 2.0)
            .map(|h| h.id.clone())
            .collect()
    }
}

/// The board, m. World frame: the climbing surface is hinged at its bottom edge (left edge
/// x = 0, bottom edge z = `bottom_m`, y = 0). One panel leans `incline_deg` from the horizontal:
/// at 90° it is the plane y = 0 with the climber at y < 0; below 90 a slab leaning away (toward
/// +Y), above an overhang over the climber. Several panels stack from the bottom up, each
/// hinged on the top edge of the one below ([`Profile`]). Wall coordinates are measured along
/// the faces from corner A, as if the panels were unfolded flat.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallGeometry {
    pub width_m: f64,
    /// Length of the surface from its bottom edge to its top edge, along the faces, m.
    pub height_m: f64,
    pub thickness_m: f64,
    pub bottom_m: f64,
    pub hole_pitch_m: f64,
    /// Offset of the first hole from the top-left corner along x and y, m.
    pub hole_offset_m: [f64; 2],
    /// Radius of a ring's centre line, m.
    pub ring_radius_m: f64,
    /// Radius of a ring's wire, m.
    pub wire_radius_m: f64,
    /// Distance of a ring's centre in front of its face (along its normal), m.
    pub standoff_m: f64,
    /// A peg's radius and length out of the face, m.
    pub peg_radius_m: f64,
    pub peg_length_m: f64,
    /// A jug's radius (a half-sphere on the face), m.
    pub jug_radius_m: f64,
    /// The panels' faces, bottom first.
    pub profile: Profile,
}

impl WallGeometry {
    /// World z of the board's top edge, m.
    pub fn top_m(&self) -> f64 {
        if self.is_vertical() {
            self.bottom_m + self.height_m
        } else {
            self.face_point([0.0, 0.0]).z
        }
    }

    /// Whether the wall is one vertical panel.
    pub fn is_vertical(&self) -> bool {
        self.profile.single().is_some_and(|f| f.vertical)
    }

    /// The one face of a single-panel wall, else `None`.
    pub fn single_face(&self) -> Option<&FaceFrame> {
        self.profile.single()
    }

    /// How the wall leans, for messages: `90°`, `110°`, or the panels' inclines bottom first
    /// (`120° under 90°`).
    pub fn incline_text(&self) -> String {
        let parts: Vec<String> = self
            .profile
            .panels()
            .iter()
            .map(|p| format!("{}°", crate::num(p.incline_deg)))
            .collect();
        parts.join(" under ")
    }

    /// World point on the surface at wall coordinates (mm from the top-left corner A, y down
    /// along the faces), m.
    pub fn face_point(&self, wall_mm: [f64; 2]) -> Point3<f64> {
        if self.is_vertical() {
            return Point3::new(
                wall_mm[0] / 1000.0,
                0.0,
                self.bottom_m + self.height_m - wall_mm[1] / 1000.0,
            );
        }
        let along = self.height_m - wall_mm[1] / 1000.0;
        self.profile.point_at(wall_mm[0] / 1000.0, along).0
    }

    /// The frame of the panel that wall coordinates (mm) lie on (a point on a panel edge
    /// belongs to the panel above).
    pub fn face_of(&self, wall_mm: [f64; 2]) -> &FaceFrame {
        let i = self
            .profile
            .panel_at_along(self.height_m - wall_mm[1] / 1000.0);
        &self.profile.faces()[i]
    }

    /// World position of a ring at wall coordinates (mm from the top-left corner, y down along
    /// the faces), m: the surface point moved `standoff_m` out along its panel's normal.
    pub fn wall_to_world(&self, wall_mm: [f64; 2]) -> Point3<f64> {
        if self.is_vertical() {
            return Point3::new(
                wall_mm[0] / 1000.0,
                -self.standoff_m,
                self.top_m() - wall_mm[1] / 1000.0,
            );
        }
        self.face_point(wall_mm) + self.face_of(wall_mm).normal * self.standoff_m
    }

    /// Where a limb grips a hold of `kind` at wall coordinates (mm), and the axis of its
    /// friction cone (see [`Hold`]), given the point `standoff` the hold's wall coordinates
    /// put at the ring's standoff. A jug's grip point lies on its surface [`JUG_GRIP_RAD`] from
    /// the face's normal toward the face's up.
    pub fn grip_point(
        &self,
        wall_mm: [f64; 2],
        kind: HoldKind,
        standoff: Point3<f64>,
    ) -> (Point3<f64>, Vector3<f64>) {
        match kind {
            HoldKind::Ring => (standoff, Vector3::z()),
            HoldKind::Peg => (standoff, self.face_of(wall_mm).up),
            HoldKind::Jug => {
                let f = self.face_of(wall_mm);
                let n = f.normal * JUG_GRIP_RAD.cos() + f.up * JUG_GRIP_RAD.sin();
                (self.face_point(wall_mm) + n * self.jug_radius_m, n)
            }
        }
    }

    /// The centre of a jug's half-sphere (on its face) from its grip point and axis.
    pub fn jug_centre(&self, hold: &Hold) -> Point3<f64> {
        hold.world_m - hold.axis * self.jug_radius_m
    }

    /// Each panel's board as a box: on a vertical panel as it stands, else the vertical box
    /// turned about the panel's hinge. One box for a single-panel wall.
    pub fn boards(&self) -> Vec<BoardBox> {
        self.profile
            .faces()
            .iter()
            .zip(self.profile.panels())
            .map(|(f, p)| BoardBox {
                corner_m: Point3::new(0.0, f.origin_m.y, f.origin_m.z),
                size_m: Vector3::new(self.width_m, self.thickness_m, p.length_m),
                tilt: (!f.vertical).then(|| {
                    let hinge = nalgebra::Translation3::from(f.origin_m.coords);
                    hinge * f.tilt() * hinge.inverse()
                }),
            })
            .collect()
    }

    /// Wall coordinates (mm) of a world point's projection onto its nearest panel.
    pub fn world_to_wall(&self, p: &Point3<f64>) -> [f64; 2] {
        let along = if self.is_vertical() {
            p.z - self.bottom_m
        } else {
            self.profile.along_of(p)
        };
        [p.x * 1000.0, (self.height_m - along) * 1000.0]
    }
}

/// One panel's board: the box of a vertical board from `corner_m` (its face's bottom-left
/// corner: x across, y back through the thickness, z up) spanning `size_m`, then turned by
/// `tilt` (about the panel's hinge, the box's bottom front edge) onto the panel's incline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoardBox {
    pub corner_m: Point3<f64>,
    /// Width (x), thickness (y) and length up the face (z), m.
    pub size_m: Vector3<f64>,
    /// `None` on a vertical panel.
    pub tilt: Option<nalgebra::Isometry3<f64>>,
}

impl BoardBox {
    /// The box's centre before the tilt.
    pub fn upright_centre_m(&self) -> Point3<f64> {
        self.corner_m + self.size_m * 0.5
    }

    /// The box's pose in the world (its centre and turn).
    pub fn pose(&self) -> nalgebra::Isometry3<f64> {
        let c = nalgebra::Translation3::from(self.upright_centre_m().coords);
        match self.tilt {
            Some(t) => t * c,
            None => c.into(),
        }
    }

    /// The world corners of the box's climbing face (the y = corner side), bottom-left,
    /// bottom-right, top-left, top-right.
    pub fn face_corners_m(&self) -> [Point3<f64>; 4] {
        let (c, s) = (self.corner_m, self.size_m);
        let up = [
            c,
            c + Vector3::new(s.x, 0.0, 0.0),
            c + Vector3::new(0.0, 0.0, s.z),
            c + Vector3::new(s.x, 0.0, s.z),
        ];
        up.map(|p| self.tilt.map_or(p, |t| t * p))
    }
}

/// How holds and limbs interact: the simulator enforces these rules and the planner plans
/// inside them. One definition, read from the scene's `[simulation]` keys.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactRules {
    /// When a commanded grip engages (`simulation.grip_engagement`).
    pub engagement: crate::GripEngagement,
    /// With [`crate::GripEngagement::Capture`], a grip engages when the limb's frame is within
    /// this distance of the hold's grip point, m.
    pub capture_radius_m: f64,
    /// A grip breaks when its pull exceeds this force, N.
    pub break_force_n: f64,
    /// A hook lets go when the ring's force on it points more than this far from straight up,
    /// rad (π/2: it can only hang).
    pub hook_cone_rad: f64,
    /// See [`HOOK_SLIP_N`].
    pub hook_slip_n: f64,
    /// See [`HOOK_SEAT_S`].
    pub hook_seat_s: f64,
    /// Coulomb friction of a foot on a ring or a peg.
    pub foot_friction: f64,
    /// See [`PLAN_HOOK_MARGIN_DEG`], rad.
    pub plan_hook_margin_rad: f64,
    /// Coulomb friction of a hook along a peg (`[wall.peg] friction`).
    pub peg_friction: f64,
    /// Coulomb friction of a limb on a jug (`[wall.jug] friction`).
    pub jug_friction: f64,
    /// Largest force a peg and a jug hold, N (a ring's is `break_force_n`).
    pub peg_force_n: f64,
    pub jug_force_n: f64,
    /// The hands are wrapped in rubber (`[robot] hands = "rubber"`): they press on jugs too.
    pub rubber_hands: bool,
    /// How each limb holds (the description's `contact`), in [`Limb`] order.
    pub limb_contacts: [ContactKind; 4],
}

/// The rule a grip of one limb on one hold obeys: the simulator lets go of a grip that breaks
/// it, and the planner keeps every planned force inside it with a margin. The force is the
/// hold's on the limb.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GripRule {
    /// A hook in a ring: within `hook_cone_rad` of +z (it can only hang).
    Hook,
    /// A foot in a ring: the ring holds it (the simulator's ball joint); only the force limit.
    Seated,
    /// Coulomb friction: within atan(`mu`) of `axis` (a hook or a foot on a peg, any limb on a
    /// jug); a force outside slips.
    Friction { axis: Vector3<f64>, mu: f64 },
}

impl GripRule {
    /// How far a force `f` lies outside a friction cone of coefficient `mu` about `axis`, N:
    /// |f|·sin(θ − atan μ) for a force at θ from the axis beyond the cone (|f| past 90° more).
    pub fn friction_excess(f: &Vector3<f64>, axis: &Vector3<f64>, mu: f64) -> f64 {
        let mag = f.norm();
        if mag == 0.0 {
            return 0.0;
        }
        let theta = (f.dot(axis) / mag).clamp(-1.0, 1.0).acos();
        let cone = mu.atan();
        if theta <= cone {
            0.0
        } else {
            mag * (theta - cone).min(std::f64::consts::FRAC_PI_2).sin()
        }
    }
}

impl ContactRules {
    /// The rule of `limb` on `hold`, or `None` where the limb cannot use it (a bare hook on a
    /// jug). Hooks hang in rings and on pegs; feet stand in rings, on pegs and on jugs; rubber
    /// hands press on jugs as well.
    pub fn grip_rule(&self, limb: Limb, hold: &Hold) -> Option<GripRule> {
        let contact = self.limb_contacts[limb.index()];
        match (hold.kind, contact) {
            (HoldKind::Ring, ContactKind::Hook) => Some(GripRule::Hook),
            (HoldKind::Ring, ContactKind::Foot) => Some(GripRule::Seated),
            (HoldKind::Ring, ContactKind::Pad) => None,
            (HoldKind::Peg, _) => Some(GripRule::Friction {
                axis: hold.axis,
                mu: if contact == ContactKind::Foot {
                    self.foot_friction
                } else {
                    self.peg_friction
                },
            }),
            (HoldKind::Jug, ContactKind::Hook) if !self.rubber_hands => None,
            (HoldKind::Jug, _) => Some(GripRule::Friction {
                axis: hold.axis,
                mu: self.jug_friction,
            }),
        }
    }

    /// Largest force a hold of `kind` takes, N.
    pub fn force_limit_n(&self, kind: HoldKind) -> f64 {
        match kind {
            HoldKind::Ring => self.break_force_n,
            HoldKind::Peg => self.peg_force_n,
            HoldKind::Jug => self.jug_force_n,
        }
    }
}

impl ContactRules {
    /// The hook's force cone the planner uses: it spans from straight up to
    /// `hook_cone − margin` toward the wall (the ring pushes the hook up and, when the hook pulls
    /// back on it, toward the wall), with the same allowance sideways. Returns the cone's axis
    /// (unit, world) and the tangent of its half-angle.
    pub fn plan_hook_cone(&self) -> (Vector3<f64>, f64) {
        let span = (self.hook_cone_rad - self.plan_hook_margin_rad).max(1e-3);
        let half = span / 2.0;
        (Vector3::new(0.0, half.sin(), half.cos()), half.tan())
    }
}

/// `[simulation]` in SI.
#[derive(Debug, Clone, PartialEq)]
pub struct SimSettings {
    /// Simulated duration, s (a trajectory may extend it).
    pub duration_s: f64,
    /// Physics time step, s.
    pub dt_s: f64,
    /// Solver substeps per step.
    pub substeps: usize,
    /// Gravity, m/s², world frame.
    pub gravity_m_s2: Vector3<f64>,
    pub self_collision: SelfCollision,
    /// How a step integrates the servos' PD force.
    pub servo_integration: ServoIntegration,
    /// Faults injected into the run (`[[simulation.faults]]`).
    pub faults: Vec<HoldFault>,
}

/// A fault of one hold (`[[simulation.faults]]`, see [`crate::Fault`]), in SI.
#[derive(Debug, Clone, PartialEq)]
pub struct HoldFault {
    pub hold: String,
    /// Where the planner believes the ring centre is, minus where it is, world frame, m
    /// (zero: no belief error).
    pub belief_offset_m: Vector3<f64>,
    /// When the hold breaks off the wall, s.
    pub breaks_at_s: Option<f64>,
}

/// `[planning]` in SI.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanSettings {
    pub planner: Planner,
    pub equilibrium: Equilibrium,
    pub motion: Motion,
    pub holds_from: HoldsSource,
    /// RHSA scan grid spacing, m.
    pub scan_step_m: f64,
    /// Reach of a hand from its shoulder, m (`None`: measured on the model).
    pub arm_reach_m: Option<f64>,
    /// Reach of a foot from its hip, m (`None`: measured on the model).
    pub leg_reach_m: Option<f64>,
    /// Duration of one limb move, s.
    pub move_duration_s: f64,
    /// Goal margin of RHSA: the route ends on a hold at most this far below the top edge, m.
    pub top_margin_m: f64,
    /// Re-plan from the simulated state after a missed or broken grip (`planning.recovery`).
    pub recovery: bool,
    /// Contact planner: the most a limb rises in one move, m (`None`: no limit).
    pub max_rise_m: Option<f64>,
    /// Contact planner: the goal needs the right hand on a top-row hold.
    pub right_hand_goal: bool,
}

/// Where the robot starts.
#[derive(Debug, Clone, PartialEq)]
pub struct StartSpec {
    /// Hold gripped by each limb at t = 0 (index = `Limb::index`).
    pub holds: [Option<String>; 4],
    /// Root position, m (`None`: solved from the holds, or in front of the board).
    pub base_position_m: Option<Vector3<f64>>,
    /// Root orientation.
    pub base_rotation: UnitQuaternion<f64>,
    /// Initial joint angles by name, rad (others from the posture, or 0).
    pub joints_rad: BTreeMap<String, f64>,
}

impl StartSpec {
    /// Whether any limb starts on a hold.
    pub fn has_holds(&self) -> bool {
        self.holds.iter().any(Option::is_some)
    }

    /// The start holds as (limb, hold id) pairs, in limb order.
    pub fn hold_pairs(&self) -> Vec<(Limb, String)> {
        Limb::ALL
            .iter()
            .filter_map(|l| self.holds[l.index()].clone().map(|h| (*l, h)))
            .collect()
    }
}

/// A validated scene in SI units: what every part of the workbench takes.
#[derive(Debug, Clone, PartialEq)]
pub struct World {
    pub name: String,
    /// The scene file (for messages and relative paths).
    pub scene_path: PathBuf,
    /// The robot's URDF.
    pub urdf_path: PathBuf,
    pub start: StartSpec,
    pub wall: WallGeometry,
    pub holds: Holds,
    pub contact: ContactRules,
    pub servos: Servos,
    pub sim: SimSettings,
    pub planning: PlanSettings,
    pub camera: Camera,
    pub outputs: Outputs,
    /// The robot's simulated sensors, when the scene has them.
    pub sensors: Option<crate::Sensors>,
    /// Feedback on the sensors (`[control]`).
    pub control: crate::Control,
    /// The trajectory to replay, when the scene names one.
    pub trajectory_path: Option<PathBuf>,
    /// How the robot climbs (the scene's climbing description).
    pub description: Arc<Description>,
}

impl World {
    /// Read, validate and convert a scene file.
    pub fn from_file(path: impl AsRef<std::path::Path>) -> Result<World, SceneError> {
        Ok(World::from_scene(&Scene::from_file(path)?))
    }

    /// Convert a validated scene (units as written) into the world (SI).
    pub fn from_scene(scene: &Scene) -> World {
        let w = &scene.wall;
        let wall = WallGeometry::from_wall(w);
        let holds = Holds::new(
            scene
                .holds()
                .into_iter()
                .map(|h| {
                    let at = w.wall_to_world(h.x_mm, h.y_mm);
                    let (world_m, axis) = wall.grip_point([h.x_mm, h.y_mm], h.kind, at);
                    Hold {
                        world_m,
                        wall_mm: [h.x_mm, h.y_mm],
                        id: h.id,
                        kind: h.kind,
                        axis,
                    }
                })
                .collect(),
        );
        World {
            sim: SimSettings::from_simulation(&scene.simulation, &wall, &holds),
            name: scene.name.clone(),
            scene_path: scene.path.clone(),
            urdf_path: scene.urdf_path(),
            start: StartSpec::from_robot(&scene.robot, &scene.description),
            description: scene.description.clone(),
            wall,
            holds,
            contact: ContactRules::from_scene(scene),
            servos: scene.servos.clone(),
            planning: PlanSettings::from_planning(&scene.planning),
            camera: scene.camera.clone(),
            outputs: scene.outputs.clone(),
            sensors: scene.sensors.clone(),
            control: scene.control.clone(),
            trajectory_path: scene.trajectory_path(),
        }
    }

    /// The same world with other holds (e.g. those the simulated Kinect detected).
    pub fn with_holds(&self, holds: Vec<Hold>) -> World {
        World {
            holds: Holds::new(holds),
            ..self.clone()
        }
    }

    /// The world as the planner believes it: every hold with a `[[simulation.faults]]` belief
    /// offset moved by it (the simulator keeps the true positions).
    pub fn believed(&self) -> World {
        let moved = self
            .sim
            .faults
            .iter()
            .any(|f| f.belief_offset_m != Vector3::zeros());
        if !moved {
            return self.clone();
        }
        let holds = self
            .holds
            .all()
            .iter()
            .map(|h| {
                let d: Vector3<f64> = self
                    .sim
                    .faults
                    .iter()
                    .filter(|f| f.hold == h.id)
                    .map(|f| f.belief_offset_m)
                    .sum();
                // Wall y runs down the face, world z up.
                let down_mm = if self.wall.is_vertical() {
                    -d.z * 1000.0
                } else {
                    -d.dot(&self.wall.face_of(h.wall_mm).up) * 1000.0
                };
                Hold {
                    id: h.id.clone(),
                    wall_mm: [h.wall_mm[0] + d.x * 1000.0, h.wall_mm[1] + down_mm],
                    world_m: h.world_m + d,
                    ..h.clone()
                }
            })
            .collect();
        self.with_holds(holds)
    }

    /// World position of wall coordinates (mm from the top-left corner, y down), m.
    pub fn wall_to_world(&self, wall_mm: [f64; 2]) -> Point3<f64> {
        self.wall.wall_to_world(wall_mm)
    }

    /// The robot's start as the scene asks for it, for [`climb_robot::solve_start`]: a hang on
    /// `robot.start_holds` (pulled toward the description's hang posture with `robot.joints_deg` on
    /// top, the root seeded at `robot.base_position_m` when given), or, without start holds, the
    /// scene's base pose (default: in front of the board's middle, 0.15 m off the face, 0.3 m
    /// up) and joint angles. Checks the joint names against `model` and the hold ids against
    /// the wall; solves nothing. A solver error belongs to the scene: [`SceneError::robot`].
    pub fn start_request(&self, model: &Model) -> Result<StartRequest, SceneError> {
        let mut q = self.description.hang_q(model);
        for (name, v) in &self.start.joints_rad {
            let d = model.dof_index(name).map_err(|_| SceneError::Invalid {
                path: self.scene_path.clone(),
                at: None,
                key: format!("robot.joints_deg.{name}"),
                value: format!("{}", v.to_degrees()),
                message: format!(
                    "the robot `{}` has no movable joint of this name",
                    model.name
                ),
            })?;
            q[d] = *v;
        }
        let grips = self.start.holds.clone();
        if !self.start.has_holds() {
            let face = self.wall.profile.faces()[0];
            let p = self.start.base_position_m.unwrap_or_else(|| {
                if face.vertical {
                    Vector3::new(self.wall.width_m / 2.0, -0.15, 0.3)
                } else {
                    face.origin_m.coords + face.offset(self.wall.width_m / 2.0, 0.15, 0.3)
                }
            });
            return Ok(StartRequest::Pose(RobotState {
                world_from_root: nalgebra::Isometry3::from_parts(p.into(), self.base_rotation()),
                q,
                grips,
            }));
        }
        let mut holds = Vec::new();
        for (limb, id) in self.start.hold_pairs() {
            let h = self.holds.get(&id).ok_or_else(|| SceneError::Invalid {
                path: self.scene_path.clone(),
                at: None,
                key: format!("robot.start_holds.{limb}"),
                value: format!("{id:?}"),
                message: "no hold has this id".into(),
            })?;
            holds.push((limb, h.world_m));
        }
        let base_seed = self
            .start
            .base_position_m
            .or_else(|| self.hang_seed(&holds));
        Ok(StartRequest::Hang {
            request: HangRequest {
                base_rotation: self.base_rotation(),
                base_seed,
                holds,
                posture: q,
                tolerance_m: climb_robot::STANCE_TOLERANCE_M,
            },
            grips,
        })
    }

    /// The face the robot starts on: the panel nearest the start holds' mean, else the bottom
    /// panel.
    pub fn start_face(&self) -> FaceFrame {
        let ps: Vec<Vector3<f64>> = self
            .start
            .hold_pairs()
            .iter()
            .filter_map(|(_, id)| self.holds.get(id).map(|h| h.world_m.coords))
            .collect();
        if ps.is_empty() {
            return self.wall.profile.faces()[0];
        }
        let mean = ps.iter().sum::<Vector3<f64>>() / ps.len() as f64;
        *self.wall.profile.face_near(&Point3::from(mean))
    }

    /// The start's root orientation: the scene's, tilted to lie along the start's face
    /// ([`FaceFrame::tilt`]; exactly the scene's on a vertical face).
    pub fn base_rotation(&self) -> UnitQuaternion<f64> {
        let face = self.start_face();
        if face.vertical {
            self.start.base_rotation
        } else {
            face.tilt() * self.start.base_rotation
        }
    }

    /// The hang solver's root seed on an inclined face: the holds' mean moved out in front of
    /// the face and up along it by the description's `stance_seed` (the stance solver's
    /// vertical default, in the face's frame); `None` on a vertical face (the solver's own
    /// default).
    fn hang_seed(&self, holds: &[(Limb, Point3<f64>)]) -> Option<Vector3<f64>> {
        if self.wall.is_vertical() || holds.is_empty() {
            return None;
        }
        let mean = |ps: Vec<Vector3<f64>>| ps.iter().sum::<Vector3<f64>>() / ps.len() as f64;
        let x = mean(holds.iter().map(|(_, p)| p.coords).collect()).x;
        let feet: Vec<_> = holds.iter().filter(|(l, _)| !l.is_upper()).collect();
        let seed = &self.description.stance_seed;
        let (mut c, up) = if feet.is_empty() {
            (
                mean(holds.iter().map(|(_, p)| p.coords).collect()),
                -seed.below_upper_m,
            )
        } else {
            (
                mean(feet.iter().map(|(_, p)| p.coords).collect()),
                seed.above_lower_m,
            )
        };
        c.x = x;
        let face = self.wall.profile.face_near(&Point3::from(c));
        Some(face.at_distance(c + face.up * up, seed.wall_distance_m))
    }

    /// The top-row hold ids ([`Holds::top_row`]).
    pub fn top_row(&self) -> Vec<String> {
        self.holds.top_row(self.wall.hole_pitch_m)
    }

    /// Whether a video of a run of `duration_s` stays within [`limits::VIDEO_PIXELS`] (the
    /// scene validator checks the scene's own duration; a planned climb's is known later).
    pub fn check_video_work(&self, duration_s: f64) -> Result<(), SceneError> {
        let (c, fps) = (&self.camera, self.outputs.video_fps);
        let pixels = crate::limits::video_pixels(c.width_px, c.height_px, fps, duration_s);
        if !self.outputs.video || pixels <= crate::limits::value(crate::limits::VIDEO_PIXELS) {
            return Ok(());
        }
        Err(SceneError::Invalid {
            path: self.scene_path.clone(),
            at: None,
            key: "outputs.video_fps".into(),
            value: crate::num(fps),
            message: format!(
                "a {} s run implies {} video pixels (camera.width_px × camera.height_px × frames), {}",
                crate::num(duration_s),
                crate::num(pixels),
                crate::limits::above(crate::limits::VIDEO_PIXELS)
            ),
        })
    }
}

/// Millimetres to metres.
fn mm(v: f64) -> f64 {
    v / 1000.0
}

impl StartSpec {
    /// The start of `[robot]`: limbs on holds, base pose in SI, joint angles in radians.
    fn from_robot(robot: &Robot, description: &Description) -> StartSpec {
        let mut holds: [Option<String>; 4] = Default::default();
        for (limb, hold) in &robot.start_holds {
            if let Some(l) = description.limb_named(limb) {
                holds[l.index()] = Some(hold.clone());
            }
        }
        let base_rotation = match robot.base_rpy_deg {
            Some([r, p, y]) => {
                UnitQuaternion::from_euler_angles(r.to_radians(), p.to_radians(), y.to_radians())
            }
            None => description.facing_wall,
        };
        StartSpec {
            holds,
            base_position_m: robot.base_position_m.map(Vector3::from),
            base_rotation,
            joints_rad: robot
                .joints_deg
                .iter()
                .map(|(j, d)| (j.clone(), d.to_radians()))
                .collect(),
        }
    }
}

impl WallGeometry {
    /// `[wall]` and its ring in metres.
    pub fn from_wall(w: &Wall) -> WallGeometry {
        WallGeometry {
            width_m: mm(w.width_mm),
            height_m: mm(w.height_mm),
            thickness_m: mm(w.thickness_mm),
            bottom_m: mm(w.bottom_mm),
            hole_pitch_m: mm(w.hole_pitch_mm),
            hole_offset_m: [mm(w.hole_offset_mm[0]), mm(w.hole_offset_mm[1])],
            ring_radius_m: mm(w.ring.radius_mm),
            wire_radius_m: mm(w.ring.wire_radius_mm),
            standoff_m: mm(w.ring.standoff_mm),
            peg_radius_m: mm(w.peg.radius_mm),
            peg_length_m: mm(w.peg.length_mm),
            jug_radius_m: mm(w.jug.radius_mm),
            profile: Profile::new(mm(w.bottom_mm), &w.panels_m()),
        }
    }
}

impl ContactRules {
    /// The contact rules: the scene's capture radius, break force and hook cone, its pegs',
    /// jugs' and hands' friction, and the constants of this module.
    fn from_scene(scene: &crate::Scene) -> ContactRules {
        let (sim, w) = (&scene.simulation, &scene.wall);
        ContactRules {
            peg_friction: w.peg.friction,
            jug_friction: w.jug.friction,
            peg_force_n: w.peg.max_force_n,
            jug_force_n: w.jug.max_force_n,
            rubber_hands: scene.robot.hands == crate::Hands::Rubber,
            limb_contacts: Limb::ALL.map(|l| scene.description.limb(l).contact),
            engagement: sim.grip_engagement,
            capture_radius_m: mm(sim.capture_radius_mm),
            break_force_n: sim.grip_break_force_n,
            hook_cone_rad: sim.hook_cone_deg.to_radians(),
            hook_slip_n: HOOK_SLIP_N,
            hook_seat_s: HOOK_SEAT_S,
            foot_friction: FOOT_FRICTION,
            plan_hook_margin_rad: PLAN_HOOK_MARGIN_DEG.to_radians(),
        }
    }
}

impl SimSettings {
    /// `[simulation]` in SI, with its faults.
    /// A fault's belief offset is along the face of its hold's panel.
    fn from_simulation(sim: &Simulation, wall: &WallGeometry, holds: &Holds) -> SimSettings {
        SimSettings {
            duration_s: sim.duration_s,
            dt_s: sim.dt_s,
            substeps: sim.substeps,
            gravity_m_s2: Vector3::from(sim.gravity_m_s2),
            self_collision: sim.self_collision,
            servo_integration: sim.servo_integration,
            faults: sim
                .faults
                .iter()
                .map(|f| HoldFault {
                    belief_offset_m: holds
                        .get(&f.hold)
                        .map_or_else(
                            || *wall.face_of([0.0, wall.height_m * 1000.0]),
                            |h| *wall.face_of(h.wall_mm),
                        )
                        .offset(mm(f.offset_mm[0]), 0.0, -mm(f.offset_mm[1])),
                    hold: f.hold.clone(),
                    breaks_at_s: f.breaks_at_s,
                })
                .collect(),
        }
    }
}

impl PlanSettings {
    /// `[planning]` in SI; a reach or rise of 0 becomes `None`.
    fn from_planning(pl: &Planning) -> PlanSettings {
        let reach = |v: f64| (v > 0.0).then(|| mm(v));
        PlanSettings {
            planner: pl.planner,
            equilibrium: pl.equilibrium,
            motion: pl.motion,
            holds_from: pl.holds_from,
            scan_step_m: mm(pl.scan_step_mm),
            arm_reach_m: reach(pl.arm_reach_mm),
            leg_reach_m: reach(pl.leg_reach_mm),
            move_duration_s: pl.move_duration_s,
            top_margin_m: mm(pl.top_margin_mm),
            recovery: pl.recovery,
            max_rise_m: (pl.max_rise_mm > 0.0).then(|| mm(pl.max_rise_mm)),
            right_hand_goal: pl.right_hand_goal,
        }
    }
}
