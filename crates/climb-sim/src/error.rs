//! The simulator's error type.

use std::path::PathBuf;

/// Everything that can go wrong building or stepping a simulation.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The robot model rejected a query (unknown link, wrong joint count, ...).
    #[error(transparent)]
    Model(#[from] climb_model::ModelError),
    /// The scene or trajectory file is unusable, or its start cannot be solved.
    #[error(transparent)]
    Scene(Box<climb_scene::SceneError>),
    /// A value fed to the simulator is not finite.
    #[error("non-finite input at t = {t_s:.4} s: {what}")]
    NonFinite { t_s: f64, what: String },
    /// A scene value the simulator cannot use, named by its key.
    #[error("{}: `{key}` = {value}: {message}", path.display())]
    BadInput {
        path: PathBuf,
        key: String,
        value: String,
        message: String,
    },
    /// A command named a limb or hold that does not exist.
    #[error("{what} `{value}` does not exist ({hint})")]
    Unknown {
        what: String,
        value: String,
        hint: String,
    },
    /// The simulation became numerically unusable.
    #[error("simulation blew up at t = {t_s:.4} s: link `{link}` {what}")]
    BlowUp {
        t_s: f64,
        link: String,
        what: String,
    },
    /// The caller's cancel flag stopped the run.
    #[error("interrupted at t = {t_s:.3} s")]
    Interrupted { t_s: f64 },
    /// Writing an output failed.
    #[error("cannot read or write `{}`", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

impl From<climb_scene::SceneError> for SimError {
    fn from(e: climb_scene::SceneError) -> SimError {
        SimError::Scene(Box::new(e))
    }
}
