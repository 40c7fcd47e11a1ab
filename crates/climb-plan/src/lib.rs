//! The dissertation's statics, Kinect hold detection and climbing planners (RHSA + 4-3-4
//! local planner), with a 3-D friction-cone equilibrium test beside them.
//!
//! Pure computation: no physics engine, no GPU. Units are SI inside; wall positions in mm
//! (top-left origin, y down, eq. 6.2) only where the dissertation speaks them.

pub mod contact;
pub mod detect;
pub mod equilibrium;
pub mod error;
pub mod local;
pub mod rhsa;
pub mod statics;

pub use error::PlanError;

use climb_model::Model;
use climb_scene::Scene;

/// The scene's holds as the planners see them (ids and wall mm).
pub fn wall_holds(scene: &Scene) -> Vec<rhsa::WallHold> {
    scene
        .holds()
        .into_iter()
        .map(|h| rhsa::WallHold {
            id: h.id,
            x_mm: h.x_mm,
            y_mm: h.y_mm,
        })
        .collect()
}

/// RHSA settings of a scene: its board, `[planning]` scan step and goal margin, and the limb
/// reach measured on the model (or the scene's override).
pub fn rhsa_params(model: &Model, scene: &Scene) -> Result<rhsa::RhsaParams, PlanError> {
    let pl = &scene.planning;
    Ok(rhsa::RhsaParams {
        width_mm: scene.wall.width_mm,
        height_mm: scene.wall.height_mm,
        scan_step_mm: pl.scan_step_mm,
        top_margin_mm: pl.top_margin_mm,
        body: rhsa::BodyGeometry::from_model(model, pl.arm_reach_mm, pl.leg_reach_mm)?,
    })
}

/// Local-planner settings of a scene with the given equilibrium test.
pub fn local_params(scene: &Scene, test: local::Test) -> local::LocalParams {
    local::LocalParams {
        move_duration_s: scene.planning.move_duration_s,
        test,
        gravity_m_s2: scene.gravity(),
        tau_max_nm: scene.servos.stall_torque_nm,
        speed_max_rad_s: scene.servos.no_load_speed_rad_s,
        wall_bottom_mm: scene.wall.bottom_mm,
        wall_height_mm: scene.wall.height_mm,
        standoff_mm: scene.wall.ring.standoff_mm,
    }
}
