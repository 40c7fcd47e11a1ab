//! One module per subcommand; each has an `Args` struct and a `run` function.

pub mod check;
pub mod depth;
pub mod detect;
pub mod inspect;
pub mod plan;
pub mod render;
pub mod run;
pub mod statics;
pub mod sweep;
pub mod view;
pub mod wall;

/// An error meaning "the job ran but did not reach its goal": exit code 1, not 2.
#[derive(Debug)]
pub struct Failure(pub String);

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Failure {}

/// Write `bytes` to `path` atomically: a temporary file beside it, then a rename. Stale
/// temporaries of killed commands in that folder are removed first.
pub fn write_atomic(path: &std::path::Path, bytes: &[u8]) -> anyhow::Result<()> {
    if let Some(dir) = path.parent() {
        let dir = if dir.as_os_str().is_empty() {
            std::path::Path::new(".")
        } else {
            dir
        };
        climb_pipeline::output::remove_stale(dir);
    }
    Ok(climb_pipeline::write_atomic(path, bytes)?)
}
