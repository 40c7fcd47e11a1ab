//! The one error type of the sweep crate, and the typed reasons under it.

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
    /// A syntax error, an unknown key, or a value of the wrong type in a sweep file: a
    /// [`SceneError::Syntax`](climb_scene::SceneError::Syntax) naming the sweep file (the
    /// scene crate's, so both files' syntax errors read alike).
    #[error(transparent)]
    Syntax(climb_scene::SceneError),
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
    #[error(transparent)]
    Shard(#[from] ShardError),
    /// Folders to merge or report that do not belong together or are incomplete.
    #[error(transparent)]
    Folder(#[from] FolderError),
    /// Drawing the report's plot.
    #[error("drawing `{}`: {message}", path.display())]
    Plot { path: PathBuf, message: String },
}

/// A shard that cannot be taken from `--shard` or the scheduler's environment.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ShardError {
    /// `--shard` is not `I/N` with 0 ≤ I < N.
    #[error("--shard `{0}`: expected I/N with 0 <= I < N, e.g. 0/4")]
    Argument(String),
    /// A scheduler variable that is not a whole number.
    #[error("environment variable {name} = `{value}`: not a whole number")]
    NotANumber { name: String, value: String },
    /// A task index whose count variable is not set.
    #[error("{index} is set but {count} is not")]
    NoCount {
        index: &'static str,
        count: &'static str,
    },
    /// A Slurm task id outside `min..min + count`.
    #[error("SLURM_ARRAY_TASK_ID {id} (min {min}) is not one of {count} contiguous tasks: submit with --array=0-{}", count.saturating_sub(1))]
    SlurmTask { id: u64, min: u64, count: u64 },
    /// A Kubernetes completion index not below the count.
    #[error("JOB_COMPLETION_INDEX {index} is not below CLIMB_SHARD_COUNT {count}")]
    JobIndex { index: u64, count: u64 },
}

/// Results folders that cannot be used together, or are not results folders.
#[derive(Debug, thiserror::Error)]
pub enum FolderError {
    /// A `sweep.json` that does not parse.
    #[error("`{}`: not a sweep manifest: {error}", path.display())]
    NotAManifest {
        path: PathBuf,
        error: serde_json::Error,
    },
    /// A folder of another sweep or shard given as the output of this one.
    #[error("`{}` holds the results of another sweep or shard (`{}`); use a fresh --out folder", out.display(), sweep.display())]
    OtherSweep { out: PathBuf, sweep: PathBuf },
    /// Two folders to merge of different sweeps.
    #[error("`{}` holds another sweep than `{}`", dir.display(), first.display())]
    MergeMismatch { dir: PathBuf, first: PathBuf },
    /// `merge` without folders.
    #[error("nothing to merge: give shard folders")]
    NothingToMerge,
    /// A run's `summary.json` that does not parse as a climb's summary.
    #[error("`{}`: not a run summary: {error}", path.display())]
    NotASummary {
        path: PathBuf,
        error: serde_json::Error,
    },
    /// A file that the pipeline's writer refused otherwise than by an I/O error.
    #[error("{0}")]
    Write(Box<climb_pipeline::PipelineError>),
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

/// Why one run of a sweep failed. The row's `failure` is its text with every cause
/// ([`chain`]).
#[derive(Debug, thiserror::Error)]
pub enum RunFailure {
    /// The run's scene could not be derived.
    #[error("deriving the scene")]
    Derive(#[source] DeriveError),
    /// The climb ended in an error.
    #[error(transparent)]
    Climb(Box<climb_pipeline::PipelineError>),
    /// The planner found no plan (nothing was simulated).
    #[error("no plan: {0}")]
    NoPlan(String),
    /// The climb panicked, with the panic's message.
    #[error("panic: {0}")]
    Panic(String),
}

/// An error and every cause under it, joined by ": " (as `climb` prints errors).
pub fn chain(e: &dyn std::error::Error) -> String {
    let mut msg = e.to_string();
    let mut src = e.source();
    while let Some(s) = src {
        msg.push_str(&format!(": {s}"));
        src = s.source();
    }
    msg
}

pub(crate) use climb_scene::line_col;
