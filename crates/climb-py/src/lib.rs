//! `climb` for Python: the workbench's library values (model, scenes and walls, planning,
//! simulation, rendering, the whole `climb run` job) bound with PyO3, numpy arrays in and out.
//!
//! Nothing here is a second implementation: every call goes to the Rust crates. This crate
//! converts arguments (checking shapes, dtypes and names, so a bad argument is a `ValueError`
//! or `KeyError` naming it), releases the GIL during long calls, turns Ctrl-C into the
//! library's cancel flag, and maps each crate's error to one Python exception class with the
//! message the CLI prints (the error and its sources joined by ": ", as `anyhow`'s `{:#}`).

use pyo3::prelude::*;

mod batch;
mod convert;
mod errors;
mod model;
mod pipeline;
mod plan;
mod render;
mod scene;
mod sim;

/// The native module `climb._climb`; the package `climb` re-exports it.
#[pymodule]
#[pyo3(name = "_climb")]
fn climb_native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("LIMBS", climb_robot::Limb::NAMES.to_vec())?;
    errors::register(m)?;
    model::register(m)?;
    scene::register(m)?;
    plan::register(m)?;
    sim::register(m)?;
    batch::register(m)?;
    render::register(m)?;
    pipeline::register(m)?;
    Ok(())
}
