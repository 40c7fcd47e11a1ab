//! The one error type of the planner crate.

use std::path::PathBuf;

/// Why a planner input cannot be used or a planning step cannot run.
#[derive(Debug, thiserror::Error)]
pub enum PlanError {
    /// A bad argument to a library call (no file behind it).
    #[error("`{key}` = {value}: {message}")]
    Argument {
        key: String,
        value: String,
        message: String,
    },
    /// A depth image that cannot be decoded or has the wrong format.
    #[error("`{}`: {message}", path.display())]
    Image { path: PathBuf, message: String },
    /// The robot model cannot answer a question the planner asks.
    #[error(transparent)]
    Model(#[from] climb_model::ModelError),
    /// The robot cannot be used as a climber (missing frames), or a stance cannot be solved.
    #[error(transparent)]
    Robot(Box<climb_robot::RobotError>),
    /// An input file (scene, statics file, corner file) that cannot be read or used: the
    /// scene crate's error, naming the file, the place and the value.
    #[error(transparent)]
    Scene(Box<climb_scene::SceneError>),
}

impl From<climb_robot::RobotError> for PlanError {
    fn from(e: climb_robot::RobotError) -> PlanError {
        PlanError::Robot(Box::new(e))
    }
}

impl From<climb_scene::SceneError> for PlanError {
    fn from(e: climb_scene::SceneError) -> PlanError {
        PlanError::Scene(Box::new(e))
    }
}

impl PlanError {
    pub(crate) fn arg(
        key: &str,
        value: impl std::fmt::Display,
        message: impl Into<String>,
    ) -> PlanError {
        PlanError::Argument {
            key: key.into(),
            value: value.to_string(),
            message: message.into(),
        }
    }
}
