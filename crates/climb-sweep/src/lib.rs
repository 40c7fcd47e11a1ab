//! Monte Carlo sweeps over scenes: sweep files, deterministic points, local workers, shards,
//! merge and report.
//!
//! A sweep file names a base scene and the parameters to vary (a list, a grid, or a normal or
//! uniform draw). Run `index` gets its values from [`point::values`], a pure function of the
//! sweep and the index (counter-based SplitMix64 streams keyed by seed, index and parameter),
//! so the table of results is the same whatever the worker count, the sharding, or how often
//! the sweep was killed and restarted. Each run is a whole climb through `climb_pipeline`,
//! in its own folder `runs/<index>/` beside the derived `scene.toml` that reproduces it.

mod error;
pub mod exec;
pub mod file;
pub mod point;
pub mod report;
/// The counter-based random streams of the runs (climb-scene's generators).
pub use climb_scene::rng;

pub use error::{DeriveError, FolderError, RunFailure, ShardError, SweepError};
pub use exec::{Outcome, Row, Shard, SweepOptions, merge, read_rows, run_sweep};
pub use file::{Keep, Parameter, Sweep, Variation};
