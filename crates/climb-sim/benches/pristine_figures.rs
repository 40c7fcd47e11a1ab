//! Prints the figures `tests/patched_multibody.rs` holds the patched multibody to, as the Rust
//! constants that file commits: the CoG of `scenes/hang.toml` and `scenes/reach.toml` at
//! `FIGURE_TIMES_S` and the hang's grip forces at 2 s, at `SOLVER_PGS_ITERATIONS`.
//!
//! The committed constants come from pristine rapier3d 0.36.1: run this in a checkout without
//! the root `Cargo.toml`'s `[patch.crates-io]`, with main's Cargo.lock (the test file's
//! `fallback` module compiled out). On the patched workspace it prints the patch's figures.
//! Asserts nothing.
//!
//! `cargo bench -p climb-sim --bench pristine_figures`

#[path = "../tests/common/mod.rs"]
mod common;

use climb_sim::engine::SOLVER_PGS_ITERATIONS;

/// Rows of three numbers as a Rust array literal's body.
fn rust_rows(rows: impl Iterator<Item = [f64; 3]>) -> String {
    rows.map(|r| format!("[{:e}, {:e}, {:e}]", r[0], r[1], r[2]))
        .collect::<Vec<_>>()
        .join(", ")
}

fn main() {
    let (hang, grips) = common::figures_on("scenes/hang.toml", false, SOLVER_PGS_ITERATIONS);
    let (reach, _) = common::figures_on("scenes/reach.toml", false, SOLVER_PGS_ITERATIONS);
    println!(
        "const PRISTINE_HANG_COG_M: [[f64; 3]; 6] = [{}];",
        rust_rows(hang.iter().map(|p| [p.x, p.y, p.z]))
    );
    println!(
        "const PRISTINE_HANG_GRIPS_N: [[f64; 3]; 4] = [{}];",
        rust_rows(grips.iter().map(|f| [f.x, f.y, f.z]))
    );
    println!(
        "const PRISTINE_REACH_COG_M: [[f64; 3]; 6] = [{}];",
        rust_rows(reach.iter().map(|p| [p.x, p.y, p.z]))
    );
}
