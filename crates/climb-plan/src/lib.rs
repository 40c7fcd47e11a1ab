//! The dissertation's statics, Kinect hold detection and climbing planners (RHSA + 4-3-4
//! local planner), with a 3-D friction-cone equilibrium test beside them.
//!
//! Pure computation: no physics engine, no GPU. Units are SI inside; wall positions in mm
//! (top-left origin, y down, eq. 6.2) only where the dissertation speaks them.

pub mod detect;
pub mod equilibrium;
pub mod error;
pub mod local;
pub mod rhsa;
pub mod statics;

pub use error::PlanError;
