//! The one whole-body stance solver: hang the robot with some limbs on given world points
//! (ring centres), free-floating base, pulled toward a preferred posture in the null space of
//! the targets (`climb_model::ik::solve_stance`). The simulator's start, the planner's motion
//! and the renderer's initial frame all use it.

use climb_model::ik::{self, StanceRequest, StanceTarget};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use crate::{ClimbingRobot, Limb, RobotError};

/// The solver stops when every limb frame is this close to its target, m: far below the
/// simulator's 15 mm capture radius, well above f32 rounding of 0.5 m coordinates (3e-8 m).
pub const STANCE_TOLERANCE_M: f64 = 1e-5;
/// Iteration cap (the solver converges in tens of iterations when the stance is reachable).
pub const STANCE_MAX_ITERATIONS: usize = 500;
/// Default seed distance of the pelvis from the wall face y = 0, m (the torso's half depth is
/// 0.033 m).
const SEED_WALL_DISTANCE_M: f64 = 0.075;
/// Default seed height of the pelvis above the mean foot hold, m (thigh + shank bent).
const SEED_ABOVE_FEET_M: f64 = 0.14;
/// Default seed depth of the pelvis below the mean hand hold when no foot holds, m.
const SEED_BELOW_HANDS_M: f64 = 0.33;

/// A hang problem.
#[derive(Debug, Clone)]
pub struct HangRequest {
    /// Limbs and the world points (ring centres) their engagement frames must reach.
    pub holds: Vec<(Limb, Point3<f64>)>,
    /// Orientation of the root (and of the seed); [`facing_wall`] for a climber.
    pub base_rotation: UnitQuaternion<f64>,
    /// Seed position of the root; `None`: in front of the holds (x at their mean, the pelvis
    /// 75 mm off the wall face, 0.14 m above the mean foot hold or 0.33 m below the hands).
    pub base_seed: Option<Vector3<f64>>,
    /// Preferred posture (and seed), rad in `q` order.
    pub posture: Vec<f64>,
    /// Convergence tolerance, m ([`STANCE_TOLERANCE_M`] unless a test wants tighter).
    pub tolerance_m: f64,
}

impl HangRequest {
    /// A request facing the wall, default seed, [`STANCE_TOLERANCE_M`].
    pub fn new(holds: Vec<(Limb, Point3<f64>)>, posture: Vec<f64>) -> HangRequest {
        HangRequest {
            holds,
            base_rotation: facing_wall(),
            base_seed: None,
            posture,
            tolerance_m: STANCE_TOLERANCE_M,
        }
    }
}

/// The orientation of a root facing the wall (+Y world) upright: yaw 90°.
pub fn facing_wall() -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2)
}

/// Solve a hang: the root pose and joint angles that put each limb frame on its point.
pub fn hang(robot: &ClimbingRobot, req: &HangRequest) -> Result<ik::Stance, RobotError> {
    let describe = || {
        req.holds
            .iter()
            .map(|(l, p)| format!("{l} at ({:.3}, {:.3}, {:.3}) m", p.x, p.y, p.z))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if req.holds.is_empty() {
        return Err(RobotError::Stance {
            holds: "no holds".into(),
            source: Box::new(climb_model::ModelError::Kinematics(
                "a stance needs at least one limb target".into(),
            )),
        });
    }
    let targets: Vec<StanceTarget> = req
        .holds
        .iter()
        .map(|(l, p)| StanceTarget {
            link: robot.frame(*l),
            point_in_link: Point3::origin(),
            world_target: *p,
        })
        .collect();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let seed = req.base_seed.unwrap_or_else(|| {
        let xs: Vec<f64> = req.holds.iter().map(|(_, p)| p.x).collect();
        let hands: Vec<f64> = req
            .holds
            .iter()
            .filter(|(l, _)| l.is_hand())
            .map(|(_, p)| p.z)
            .collect();
        let feet: Vec<f64> = req
            .holds
            .iter()
            .filter(|(l, _)| !l.is_hand())
            .map(|(_, p)| p.z)
            .collect();
        let z = if !feet.is_empty() {
            mean(&feet) + SEED_ABOVE_FEET_M
        } else {
            mean(&hands) - SEED_BELOW_HANDS_M
        };
        Vector3::new(mean(&xs), -SEED_WALL_DISTANCE_M, z)
    });
    let stance_req = StanceRequest {
        targets,
        world_from_root_seed: Isometry3::from_parts(Translation3::from(seed), req.base_rotation),
        q_seed: req.posture.clone(),
        q_preferred: req.posture.clone(),
        locked_dofs: robot.locked_dofs(),
        free_base: true,
        tolerance_m: req.tolerance_m,
        max_iterations: STANCE_MAX_ITERATIONS,
    };
    ik::solve_stance(robot.model(), &stance_req).map_err(|source| RobotError::Stance {
        holds: describe(),
        source: Box::new(source),
    })
}
