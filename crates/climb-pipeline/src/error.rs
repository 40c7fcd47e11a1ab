//! The pipeline's errors.

use std::path::PathBuf;

/// Everything that can stop a climb.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error(transparent)]
    Scene(#[from] climb_scene::SceneError),
    #[error(transparent)]
    Model(#[from] climb_model::ModelError),
    #[error(transparent)]
    Plan(#[from] climb_plan::PlanError),
    /// Boxed: the simulator's error is large and this type travels through every `?`.
    #[error(transparent)]
    Sim(Box<climb_sim::SimError>),
    #[error(transparent)]
    Render(#[from] climb_render::RenderError),
    #[error(transparent)]
    Report(#[from] climb_report::ReportError),
    #[error(transparent)]
    Robot(#[from] climb_robot::RobotError),
    #[error("cannot write `{}`", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The scene's `[camera]` cannot make a camera.
    #[error("{}: [camera]", path.display())]
    Camera {
        path: PathBuf,
        #[source]
        source: climb_render::CameraError,
    },
    /// The simulated Kinect cannot be used on this wall.
    #[error("{}: {message}", path.display())]
    Kinect { path: PathBuf, message: String },
    /// An output could not be encoded.
    #[error("encoding an output")]
    Encode(#[from] EncodeError),
    /// The video encoder failed.
    #[error("video")]
    Video(#[from] crate::video::VideoError),
    /// `--out` names a folder that cannot hold a run without losing files that are not a
    /// climb run's (see [`RunDir`](crate::output::RunDir)).
    #[error("`{}` {why}", path.display())]
    NotARunFolder { path: PathBuf, why: String },
    /// The Rerun recording (`climb.rrd`) could not be written, or this build cannot write one.
    #[error("rerun recording")]
    Rerun(#[from] RerunError),
}

impl From<climb_sim::SimError> for PipelineError {
    fn from(e: climb_sim::SimError) -> Self {
        PipelineError::Sim(Box::new(e))
    }
}

/// Why an output could not be encoded.
#[derive(Debug, thiserror::Error)]
pub enum EncodeError {
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// A snapshot frame's PNG.
    #[error("a frame")]
    Png(#[source] climb_render::image::ImageError),
}

/// Why the Rerun recording (`climb.rrd`) was not written.
#[derive(Debug, thiserror::Error)]
pub enum RerunError {
    /// The scene asks for a recording and this build has no `rerun` feature.
    #[error(
        "{}: this `climb` was built without the `{feature}` feature (cargo build --release -p climb-cli --features {feature})",
        scene.display(),
        feature = crate::RERUN_FEATURE
    )]
    NotBuilt { scene: PathBuf },
    /// The run has no samples.
    #[error("{}: the run has no samples to record", path.display())]
    NoSamples { path: PathBuf },
    /// The Rerun SDK could not record or write `path`.
    #[error("{}", path.display())]
    Sdk {
        path: PathBuf,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}
