//! The immutable robot model: links, joints, inertials, geometry, in `Vec`s addressed by ids.

use nalgebra::{Isometry3, Matrix3, Point3, Unit, Vector3};
use std::path::PathBuf;

use crate::error::ModelError;

/// Index of a link in [`Model::links`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct LinkId(pub usize);

/// Index of a joint in [`Model::joints`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct JointId(pub usize);

/// The kind of a joint, as URDF spells it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    Revolute,
    Continuous,
    Prismatic,
    Fixed,
}

impl JointKind {
    /// The URDF spelling (`revolute`, `continuous`, `prismatic`, `fixed`).
    pub fn as_str(self) -> &'static str {
        match self {
            JointKind::Revolute => "revolute",
            JointKind::Continuous => "continuous",
            JointKind::Prismatic => "prismatic",
            JointKind::Fixed => "fixed",
        }
    }

    /// Whether the joint has one degree of freedom.
    pub fn is_movable(self) -> bool {
        self != JointKind::Fixed
    }

    /// Whether the joint rotates (revolute or continuous).
    pub fn is_rotary(self) -> bool {
        matches!(self, JointKind::Revolute | JointKind::Continuous)
    }
}

/// Mass properties of a link, in the link frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Inertial {
    /// Mass in kg; 0 for a massless frame link (one without `<inertial>`).
    pub mass_kg: f64,
    /// Centre of mass in the link frame, m.
    pub com_in_link: Point3<f64>,
    /// Rotational inertia about the centre of mass, in the link frame's axes, kg·m².
    pub inertia_kg_m2: Matrix3<f64>,
}

/// A shape of a visual or collision element.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Full edge lengths along x, y, z, m.
    Box {
        size_m: Vector3<f64>,
    },
    /// A cylinder along the element's z axis.
    Cylinder {
        radius_m: f64,
        length_m: f64,
    },
    /// A capsule along the element's z axis (`length_m` between the hemisphere centres).
    Capsule {
        radius_m: f64,
        length_m: f64,
    },
    Sphere {
        radius_m: f64,
    },
    /// A mesh file, resolved to a path that exists, with the URDF's scale.
    Mesh {
        uri: String,
        path: PathBuf,
        scale: Vector3<f64>,
    },
}

/// One `<visual>` or `<collision>` element.
#[derive(Debug, Clone, PartialEq)]
pub struct Geometry {
    pub link_from_geometry: Isometry3<f64>,
    pub shape: Shape,
    /// RGBA colour of a visual's material, when the URDF gives one.
    pub rgba: Option<[f64; 4]>,
}

/// A rigid link.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    pub name: String,
    pub inertial: Inertial,
    pub visuals: Vec<Geometry>,
    pub collisions: Vec<Geometry>,
    /// The joint that connects this link to its parent; `None` for the root.
    pub parent_joint: Option<JointId>,
    /// Joints whose parent is this link.
    pub child_joints: Vec<JointId>,
}

/// Position limits and actuator limits of a joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Lower position limit (rad or m); `-inf` for a continuous joint.
    pub lower: f64,
    /// Upper position limit (rad or m); `+inf` for a continuous joint.
    pub upper: f64,
    /// Maximum actuator effort, N·m (rotary) or N (prismatic).
    pub effort: f64,
    /// Maximum speed, rad/s or m/s.
    pub velocity: f64,
}

/// A joint between a parent and a child link.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    pub parent: LinkId,
    pub child: LinkId,
    /// Pose of the joint frame (= child link frame at q = 0) in the parent link frame.
    pub parent_from_joint: Isometry3<f64>,
    /// Unit axis in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    pub limits: Limits,
    /// Viscous damping, N·m·s/rad (URDF `<dynamics damping>`).
    pub damping: f64,
    /// Coulomb friction, N·m (URDF `<dynamics friction>`).
    pub friction: f64,
    /// Index into the joint-position vector `q`; `None` for fixed joints.
    pub dof: Option<usize>,
}

/// An immutable robot model built once from a URDF.
///
/// Links are stored parent-before-child (the root is `LinkId(0)`), joints in the order of
/// their child links, and the generalized coordinates `q` are the movable joints in the
/// order the URDF file lists them.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    pub name: String,
    pub links: Vec<Link>,
    pub joints: Vec<Joint>,
    /// `dof_joints[i]` is the joint that `q[i]` drives.
    pub dof_joints: Vec<JointId>,
    /// The URDF file the model came from, if any.
    pub source: Option<PathBuf>,
    /// Problems that do not stop the model from loading (e.g. placeholder inertias).
    pub warnings: Vec<String>,
}

impl Model {
    /// The root link (the one without a parent joint).
    pub fn root(&self) -> LinkId {
        LinkId(0)
    }

    /// Number of degrees of freedom (movable joints).
    pub fn dof(&self) -> usize {
        self.dof_joints.len()
    }

    /// Sum of the link masses, kg.
    pub fn total_mass(&self) -> f64 {
        self.links.iter().map(|l| l.inertial.mass_kg).sum()
    }

    pub fn link(&self, id: LinkId) -> &Link {
        &self.links[id.0]
    }

    pub fn joint(&self, id: JointId) -> &Joint {
        &self.joints[id.0]
    }

    /// Look a link up by name.
    pub fn link_id(&self, name: &str) -> Result<LinkId, ModelError> {
        self.links
            .iter()
            .position(|l| l.name == name)
            .map(LinkId)
            .ok_or_else(|| ModelError::UnknownLink(name.to_string()))
    }

    /// Look a joint up by name.
    pub fn joint_id(&self, name: &str) -> Result<JointId, ModelError> {
        self.joints
            .iter()
            .position(|j| j.name == name)
            .map(JointId)
            .ok_or_else(|| ModelError::UnknownJoint(name.to_string()))
    }

    /// The index in `q` of the named movable joint.
    pub fn dof_index(&self, joint_name: &str) -> Result<usize, ModelError> {
        let id = self.joint_id(joint_name)?;
        self.joints[id.0]
            .dof
            .ok_or_else(|| ModelError::Kinematics(format!("joint `{joint_name}` is fixed")))
    }

    /// Names of the movable joints in `q` order.
    pub fn dof_names(&self) -> Vec<&str> {
        self.dof_joints
            .iter()
            .map(|j| self.joints[j.0].name.as_str())
            .collect()
    }

    /// The parent link of a link, if any.
    pub fn parent_link(&self, id: LinkId) -> Option<LinkId> {
        self.links[id.0]
            .parent_joint
            .map(|j| self.joints[j.0].parent)
    }

    /// Movable joints from the root down to `link` (root first), as joint ids.
    pub fn chain_to(&self, link: LinkId) -> Vec<JointId> {
        let mut chain = Vec::new();
        let mut cur = link;
        while let Some(j) = self.links[cur.0].parent_joint {
            if self.joints[j.0].kind.is_movable() {
                chain.push(j);
            }
            cur = self.joints[j.0].parent;
        }
        chain.reverse();
        chain
    }

    /// Whether `ancestor` lies on the path from the root to `link` (a link is its own ancestor).
    pub fn is_ancestor(&self, ancestor: LinkId, link: LinkId) -> bool {
        let mut cur = Some(link);
        while let Some(c) = cur {
            if c == ancestor {
                return true;
            }
            cur = self.parent_link(c);
        }
        false
    }

    /// The all-zero joint vector.
    pub fn zero_q(&self) -> Vec<f64> {
        vec![0.0; self.dof()]
    }

    /// Check a joint vector's length.
    pub fn check_q(&self, q: &[f64]) -> Result<(), ModelError> {
        if q.len() == self.dof() {
            Ok(())
        } else {
            Err(ModelError::WrongDof {
                expected: self.dof(),
                got: q.len(),
            })
        }
    }

    /// Position limits of every DOF, `(lower, upper)` in `q` order.
    pub fn position_limits(&self) -> Vec<(f64, f64)> {
        self.dof_joints
            .iter()
            .map(|j| {
                let l = &self.joints[j.0].limits;
                (l.lower, l.upper)
            })
            .collect()
    }
}
