//! Where a run starts: a [`StartRequest`] says what the scene asks for (a fixed pose, or a hang
//! on holds), [`solve_start`] turns it into a [`RobotState`] (the hang through the stance
//! solver). A scene builds the request without any IK; whoever needs the state solves it.

use crate::{ClimbingRobot, HangRequest, RobotError, RobotState, hang};

/// The robot's start, as asked for: either given outright or to be solved.
#[derive(Debug, Clone)]
pub enum StartRequest {
    /// A free pose, used as it is (no limb on a hold).
    Pose(RobotState),
    /// Hang the robot by [`hang`]; the solved state carries `grips`.
    Hang {
        request: HangRequest,
        /// The hold each limb grips (index = [`crate::Limb::index`]), by id.
        grips: [Option<String>; 4],
    },
}

/// The state a [`StartRequest`] asks for: the pose itself, or the hang's stance with its grips.
pub fn solve_start(robot: &ClimbingRobot, req: &StartRequest) -> Result<RobotState, RobotError> {
    match req {
        StartRequest::Pose(state) => Ok(state.clone()),
        StartRequest::Hang { request, grips } => {
            let s = hang(robot, request)?;
            Ok(RobotState {
                world_from_root: s.world_from_root,
                q: s.q,
                grips: grips.clone(),
            })
        }
    }
}
