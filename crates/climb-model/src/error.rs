//! The one error type of the robot-model crate.

use std::path::PathBuf;

/// Where in a URDF file a problem was found (1-based line and column), when known.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Location {
    pub line: usize,
    pub column: usize,
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}", self.line, self.column)
    }
}

/// Everything that can go wrong while loading a robot model or asking it a question.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    #[error("cannot read `{}`: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: not a valid URDF: {message}", path.display())]
    Parse { path: PathBuf, message: String },
    #[error("{}: {message}", at(path, location))]
    Invalid {
        path: PathBuf,
        location: Option<Location>,
        message: String,
    },
    #[error("{}: mesh `{uri}` of link `{link}` not found (looked for {})", at(path, location), looked.iter().map(|p| format!("`{}`", p.display())).collect::<Vec<_>>().join(", "))]
    MissingMesh {
        path: PathBuf,
        location: Option<Location>,
        link: String,
        uri: String,
        looked: Vec<PathBuf>,
    },
    #[error("cannot read mesh `{}`: {message}", path.display())]
    Mesh { path: PathBuf, message: String },
    #[error("no link named `{0}` in the model")]
    UnknownLink(String),
    #[error("no joint named `{0}` in the model")]
    UnknownJoint(String),
    #[error("expected {expected} joint positions, got {got}")]
    WrongDof { expected: usize, got: usize },
    #[error("{0}")]
    Kinematics(String),
}

fn at(path: &std::path::Path, l: &Option<Location>) -> String {
    match l {
        Some(l) => format!("{}:{l}", path.display()),
        None => path.display().to_string(),
    }
}
