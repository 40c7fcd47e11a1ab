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

/// A hang problem.
#[derive(Debug, Clone)]
pub struct HangRequest {
    /// Limbs and the world points (ring centres) their engagement frames must reach.
    pub holds: Vec<(Limb, Point3<f64>)>,
    /// Orientation of the root (and of the seed); the description's `facing_wall_rpy_deg`
    /// for a climber.
    pub base_rotation: UnitQuaternion<f64>,
    /// Seed position of the root; `None`: in front of the holds (x at their mean, off the wall
    /// face and above the mean lower-limb hold, or below the upper ones, by the description's
    /// `stance_seed`).
    pub base_seed: Option<Vector3<f64>>,
    /// Preferred posture (and seed), rad in `q` order.
    pub posture: Vec<f64>,
    /// Convergence tolerance, m ([`STANCE_TOLERANCE_M`] unless a test wants tighter).
    pub tolerance_m: f64,
}

impl HangRequest {
    /// A request facing the wall as the robot's description says, default seed,
    /// [`STANCE_TOLERANCE_M`].
    pub fn new(
        robot: &ClimbingRobot,
        holds: Vec<(Limb, Point3<f64>)>,
        posture: Vec<f64>,
    ) -> HangRequest {
        HangRequest {
            holds,
            base_rotation: robot.facing_wall(),
            base_seed: None,
            posture,
            tolerance_m: STANCE_TOLERANCE_M,
        }
    }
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
            .filter(|(l, _)| l.is_upper())
            .map(|(_, p)| p.z)
            .collect();
        let feet: Vec<f64> = req
            .holds
            .iter()
            .filter(|(l, _)| !l.is_upper())
            .map(|(_, p)| p.z)
            .collect();
        let seed = &robot.description().stance_seed;
        let z = if !feet.is_empty() {
            mean(&feet) + seed.above_lower_m
        } else {
            mean(&hands) - seed.below_upper_m
        };
        Vector3::new(mean(&xs), -seed.wall_distance_m, z)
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
