//! The climbing robot on top of the generic URDF model: its four limbs and their engagement
//! frames, the kinematic chains of the limbs, the KHR-3HV's generator and climbing postures,
//! and the one whole-body stance solver that hangs the robot on holds (used by the planner, the
//! simulator's start and the renderer; a scene's start is a [`StartRequest`] that
//! [`solve_start`] solves).
//!
//! Needs neither a physics engine nor a GPU. SI units and radians.

use std::fmt;
use std::sync::Arc;

use climb_model::{LinkId, Model, ModelError, ik};
use nalgebra::{Isometry3, Point3};
use serde::{Deserialize, Serialize};

pub mod description;
pub mod khr3hv;
pub mod names;
pub mod quadruped;
pub mod stance;
pub mod start;

pub use description::{Description, DescriptionError, LimbSpec, PlanningScale, ServoDefaults};
pub use names::{LimbNames, NamesScope};
pub use stance::{HangRequest, STANCE_TOLERANCE_M, hang};
pub use start::{StartRequest, solve_start};

/// A limb slot. A robot's [`Description`] fills the four slots with its limbs: upper left,
/// upper right, lower left, lower right (the dissertation's LH, RH, LF, RF; a quadruped's
/// front and hind limbs). The order is that of every per-limb array in the workspace (`[T; 4]`
/// indexed by [`Limb::index`]). Files and messages name a limb by its robot's name for it inside
/// that robot's [`LimbNames::scope`], by its slot name (`l_hand`, …) otherwise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Limb {
    LHand,
    RHand,
    LFoot,
    RFoot,
}

/// How a limb holds (a robot's description says it per limb): a hook hangs in rings and on
/// pegs (it can only pull), a foot stands in rings and on pegs and jugs, a pad presses on
/// pegs and jugs inside their friction cones (it cannot use rings).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ContactKind {
    Hook,
    Foot,
    Pad,
}

impl ContactKind {
    /// The kind as a description writes it (`hook`, `foot`, `pad`).
    pub fn name(self) -> &'static str {
        match self {
            ContactKind::Hook => "hook",
            ContactKind::Foot => "foot",
            ContactKind::Pad => "pad",
        }
    }
}

impl Limb {
    /// Every limb, in index order.
    pub const ALL: [Limb; 4] = [Limb::LHand, Limb::RHand, Limb::LFoot, Limb::RFoot];
    /// Their names in files (`l_hand`, `r_hand`, `l_foot`, `r_foot`), in index order.
    pub const NAMES: [&'static str; 4] = ["l_hand", "r_hand", "l_foot", "r_foot"];

    /// Position in [`Limb::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The slot's name (`l_hand`, …): every robot's files accept it; outside a robot's
    /// [`LimbNames::scope`] files and messages use it (see [`names`]).
    pub fn name(self) -> &'static str {
        Limb::NAMES[self.index()]
    }

    /// A limb by its file name.
    pub fn from_name(name: &str) -> Option<Limb> {
        Limb::NAMES
            .iter()
            .position(|n| *n == name)
            .map(|i| Limb::ALL[i])
    }

    /// Whether the limb is in an upper slot (a humanoid's hands, a quadruped's front limbs).
    pub fn is_upper(self) -> bool {
        matches!(self, Limb::LHand | Limb::RHand)
    }

    /// Whether the limb is on the robot's left.
    pub fn is_left(self) -> bool {
        matches!(self, Limb::LHand | Limb::LFoot)
    }
}

/// Per-limb data is a `[T; 4]` indexed by the limb.
impl<T> std::ops::Index<Limb> for [T; 4] {
    type Output = T;
    fn index(&self, limb: Limb) -> &T {
        &self[limb.index()]
    }
}

impl<T> std::ops::IndexMut<Limb> for [T; 4] {
    fn index_mut(&mut self, limb: Limb) -> &mut T {
        &mut self[limb.index()]
    }
}

/// A hold's id (`H1`, `H2`, … or a scene file's own), as written in scene, trajectory and
/// output files.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct HoldId(pub String);

impl HoldId {
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for HoldId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl From<&str> for HoldId {
    fn from(s: &str) -> HoldId {
        HoldId(s.to_string())
    }
}

impl From<String> for HoldId {
    fn from(s: String) -> HoldId {
        HoldId(s)
    }
}

impl From<HoldId> for String {
    fn from(h: HoldId) -> String {
        h.0
    }
}

impl std::borrow::Borrow<str> for HoldId {
    fn borrow(&self) -> &str {
        &self.0
    }
}

impl std::str::FromStr for Limb {
    type Err = RobotError;
    fn from_str(s: &str) -> Result<Limb, RobotError> {
        Limb::from_name(s).ok_or_else(|| RobotError::UnknownLimb(s.to_string()))
    }
}

/// A robot configuration with its grips, in the world: where a simulation starts, where a plan
/// begins. Plain data, SI.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotState {
    /// Pose of the root link.
    pub world_from_root: Isometry3<f64>,
    /// Joint positions in the model's `q` order, rad.
    pub q: Vec<f64>,
    /// The hold each limb grips (index = [`Limb::index`]), by id.
    pub grips: [Option<String>; 4],
}

/// Why a model cannot be used as a climbing robot, or a stance cannot be found.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error("unknown limb `{0}` (use l_hand, r_hand, l_foot or r_foot)")]
    UnknownLimb(String),
    /// The climbing description does not fit the model (or cannot be read).
    #[error(transparent)]
    Description(Box<DescriptionError>),
    /// A limb's kinematic chain cannot be built.
    #[error("limb `{limb}`")]
    Chain {
        limb: Limb,
        #[source]
        source: Box<ModelError>,
    },
    /// No stance puts the limb frames on the given holds.
    #[error("cannot hang the robot on {holds}")]
    Stance {
        holds: String,
        #[source]
        source: Box<ModelError>,
    },
    #[error(transparent)]
    Model(Box<ModelError>),
}

impl From<DescriptionError> for RobotError {
    fn from(e: DescriptionError) -> RobotError {
        RobotError::Description(Box::new(e))
    }
}

impl From<ModelError> for RobotError {
    fn from(e: ModelError) -> RobotError {
        RobotError::Model(Box::new(e))
    }
}

/// A URDF model with its climbing [`Description`] checked and the limbs' engagement frames
/// resolved. Cheap to clone (model and description are shared).
#[derive(Debug, Clone)]
pub struct ClimbingRobot {
    model: Arc<Model>,
    description: Arc<Description>,
    frames: [LinkId; 4],
}

impl ClimbingRobot {
    /// `model` with the KHR-3HV's description ([`khr3hv::description`]), the default of a
    /// URDF that has no description of its own.
    pub fn new(model: Model) -> Result<ClimbingRobot, RobotError> {
        ClimbingRobot::with_description(Arc::new(model), khr3hv::description())
    }

    /// [`ClimbingRobot::new`] for an already shared model.
    pub fn from_shared(model: Arc<Model>) -> Result<ClimbingRobot, RobotError> {
        ClimbingRobot::with_description(model, khr3hv::description())
    }

    /// `model` with the description beside its URDF (`<stem>.climb.toml`) when there is one,
    /// else the KHR-3HV's.
    pub fn for_model(model: Arc<Model>) -> Result<ClimbingRobot, RobotError> {
        let beside = model
            .source
            .as_deref()
            .map(Description::path_for_urdf)
            .filter(|p| p.is_file());
        let description = match beside {
            Some(p) => Arc::new(Description::from_file(&p)?),
            None => khr3hv::description(),
        };
        ClimbingRobot::with_description(model, description)
    }

    /// `model` climbing as `description` says, once [`Description::check`] passes.
    pub fn with_description(
        model: Arc<Model>,
        description: Arc<Description>,
    ) -> Result<ClimbingRobot, RobotError> {
        description.check(&model)?;
        let frames = Limb::ALL.map(|l| {
            model
                .link_id(&description.limb(l).frame)
                .expect("checked by Description::check")
        });
        Ok(ClimbingRobot {
            model,
            description,
            frames,
        })
    }

    /// How the robot climbs.
    pub fn description(&self) -> &Description {
        &self.description
    }

    /// The shared description.
    pub fn shared_description(&self) -> &Arc<Description> {
        &self.description
    }

    /// How a limb holds.
    pub fn contact(&self, limb: Limb) -> ContactKind {
        self.description.limb(limb).contact
    }

    /// The robot's own name for a limb.
    pub fn limb_name(&self, limb: Limb) -> &str {
        &self.description.limb(limb).name
    }

    /// The link whose origin centres a limb's reach disc (§6.4).
    pub fn reach_origin(&self, limb: Limb) -> LinkId {
        self.model
            .link_id(&self.description.limb(limb).reach_origin)
            .expect("checked by Description::check")
    }

    /// The hang posture as a joint vector.
    pub fn hang_q(&self) -> Vec<f64> {
        self.description.hang_q(&self.model)
    }

    /// The root's orientation facing the wall, upright.
    pub fn facing_wall(&self) -> nalgebra::UnitQuaternion<f64> {
        self.description.facing_wall
    }

    /// The URDF model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The shared model.
    pub fn shared_model(&self) -> &Arc<Model> {
        &self.model
    }

    /// The link of a limb's engagement frame.
    pub fn frame(&self, limb: Limb) -> LinkId {
        self.frames[limb.index()]
    }

    /// World position of a limb's engagement point, given the link poses of
    /// `Model::link_poses`.
    pub fn limb_point(&self, poses: &[Isometry3<f64>], limb: Limb) -> Point3<f64> {
        poses[self.frame(limb).0] * Point3::origin()
    }

    /// The kinematic chain of a limb, from its root to its engagement frame (for the limb IK).
    pub fn chain(&self, limb: Limb) -> Result<ik::Chain, RobotError> {
        let spec = self.description.limb(limb);
        ik::Chain::new(&self.model, &spec.name, &spec.root, &spec.frame).map_err(|source| {
            RobotError::Chain {
                limb,
                source: Box::new(source),
            }
        })
    }

    /// The movable joints the stance solver keeps still (the description's `locked_joints`).
    pub fn locked_dofs(&self) -> Vec<usize> {
        self.description
            .locked_joints
            .iter()
            .filter_map(|n| self.model.dof_index(n).ok())
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limb_order_names_and_kinds() {
        for (i, l) in Limb::ALL.iter().enumerate() {
            assert_eq!(l.index(), i);
            assert_eq!(Limb::from_name(l.name()), Some(*l));
            assert_eq!(l.name().parse::<Limb>().unwrap(), *l);
        }
        assert!(Limb::LHand.is_upper() && Limb::RHand.is_upper());
        assert!(!Limb::LFoot.is_upper() && !Limb::RFoot.is_upper());
        assert!("left_hand".parse::<Limb>().is_err());
        assert_eq!(serde_json::to_string(&Limb::RHand).unwrap(), "\"r_hand\"");
    }
}
