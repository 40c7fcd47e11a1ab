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

/// Why the scene of one run cannot be derived from the base scene.
#[derive(Debug, thiserror::Error)]
pub enum DeriveError {
    /// The base scene does not load.
    #[error(transparent)]
    Scene(#[from] climb_scene::SceneError),
    /// The scene cannot be written as TOML.
    #[error(transparent)]
    Toml(#[from] toml::ser::Error),
    /// A dotted key that cannot be set.
    #[error(transparent)]
    Key(#[from] climb_scene::dotted::DottedKeyError),
    /// A parameter names a key the scene does not have.
    #[error("the scene has no key `{0}`")]
    NoKey(String),
    /// A fractional value for a key that takes a whole number.
    #[error("`{key}` = {value}: the scene key takes a whole number")]
    NotWhole { key: String, value: f64 },
    /// A value to scale that is not a number (the TOML type's name).
    #[error("expected a number, found a {0}")]
    NotANumber(&'static str),
}

pub(crate) use climb_scene::line_col;
