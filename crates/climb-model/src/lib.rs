//! The robot model: a URDF loaded into an immutable model, with forward and inverse kinematics,
//! centre of mass, Jacobians and gravity torques. Needs neither a physics engine nor a GPU.
//!
//! Conventions: SI units and radians, Z up. The model's root frame is the URDF's root link.

pub mod bounds;
mod collada;
pub mod error;
pub mod ik;
pub mod kinematics;
pub mod load;
pub mod mesh;
pub mod model;

pub use error::{Location, ModelError};
pub use kinematics::{STANDARD_GRAVITY, Twist, gravity_z_down};
pub use load::LoadOptions;
pub use model::{
    Geometry, Inertial, Joint, JointId, JointKind, Limits, Link, LinkId, Model, Shape,
};
pub use nalgebra;
