//! The KHR-3HV as a rapier multibody on the pegboard wall, driven by simulated servos,
//! replaying joint trajectories.
//!
//! This is the only crate that uses rapier. Callers build a [`Sim`] from a
//! [`climb_model::Model`] and a [`climb_scene::Scene`], step it and read [`SimState`] (plain
//! data), or let [`run_scene`] drive a whole scene and write `trace.csv`, `events.jsonl` and
//! `summary.json`. See `docs/simulation.md` for the model, its parameters and its limits.

pub mod error;
pub mod run;
pub mod servo;
pub mod sim;
pub mod stance;

pub use error::SimError;

pub use run::{RunOptions, RunOutput, Summary, run_scene};
pub use servo::ServoParams;
pub use sim::{GripState, Sim, SimEvent, SimOptions, SimState, StepProfile};
