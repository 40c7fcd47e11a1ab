//! A standing pose for previews, tests and benchmarks of a robot *in front of* the board (not
//! a start pose: `climb render` draws the world's start state, `World::start_request` solved
//! by `climb_robot::solve_start`, the one the simulator starts from).

use climb_model::Model;
use climb_model::bounds::GeometrySet;
use climb_scene::World;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::RenderError;

/// Gap between the robot's front and the wall face when it stands in front of the board, m
/// (clear of the rings, whose fronts stand 34.5 mm out on the pegboard).
pub const STAND_OFF_WALL_M: f64 = 0.06;

/// A robot configuration: the root link's world pose and the joint positions (rad).
#[derive(Debug, Clone, PartialEq)]
pub struct RobotPose {
    pub world_from_root: Isometry3<f64>,
    pub q: Vec<f64>,
}

/// A preview pose from the world's `robot.joints_deg`, `robot.base_rpy_deg` and
/// `robot.base_position_m` (other joints 0). Without a base position the robot stands on the
/// floor in front of the board's middle, facing it, its front [`STAND_OFF_WALL_M`] from the face.
pub fn initial_pose(world: &World, model: &Model) -> Result<RobotPose, RenderError> {
    let mut q = model.zero_q();
    for (name, rad) in &world.start.joints_rad {
        let i = model.dof_index(name).map_err(|_| RenderError::Scene {
            path: world.scene_path.clone(),
            message: format!("`robot.joints_deg.{name}`: the robot has no movable joint `{name}`"),
        })?;
        q[i] = *rad;
    }
    let rot: UnitQuaternion<f64> = world.start.base_rotation;
    if let Some(p) = world.start.base_position_m {
        return Ok(RobotPose {
            world_from_root: Isometry3::from_parts(Translation3::from(p), rot),
            q,
        });
    }
    let at_origin = Isometry3::from_parts(Translation3::identity(), rot);
    let (lo, hi) = model
        .geometry_bounds(&at_origin, &q, GeometrySet::Visual)?
        .or(model.geometry_bounds(&at_origin, &q, GeometrySet::Collision)?)
        .unwrap_or((nalgebra::Point3::origin(), nalgebra::Point3::origin()));
    let x = 0.5 * world.wall.width_m - 0.5 * (lo.x + hi.x);
    let y = -STAND_OFF_WALL_M - hi.y;
    let z = -lo.z;
    Ok(RobotPose {
        world_from_root: Isometry3::from_parts(Translation3::from(Vector3::new(x, y, z)), rot),
        q,
    })
}
