//! The one error type of the sweep crate.

use std::path::PathBuf;

/// A sweep that cannot be read, run, merged or reported, with the place at fault.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    #[error("cannot read `{}`: {source}", path.display())]
    Read {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot write `{}`: {source}", path.display())]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A syntax error, an unknown key, or a value of the wrong type in a sweep file.
    #[error("{}:{line}:{column}: {message}", path.display())]
    Syntax {
        path: PathBuf,
        line: usize,
        column: usize,
        message: String,
    },
    /// A well-formed sweep file with a value that makes no sense; `key` is its dotted path.
    #[error("{}:{line}:{column}: `{key}` = {value}: {message}", path.display())]
    Invalid {
        path: PathBuf,
        line: usize,
        column: usize,
        key: String,
        value: String,
        message: String,
    },
    /// The base scene itself is bad.
    #[error(transparent)]
    Scene(#[from] climb_scene::SceneError),
    /// A bad `--shard`, or shard environment variables that make no sense.
    #[error("{0}")]
    Shard(String),
    /// Folders to merge or report that do not belong together or are incomplete.
    #[error("{0}")]
    Folder(String),
    /// Drawing the report's plot.
    #[error("drawing `{}`: {message}", path.display())]
    Plot { path: PathBuf, message: String },
}

pub(crate) use climb_scene::line_col;
