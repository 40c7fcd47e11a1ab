//! `climb`: the command-line front end of the climbing-robot workbench. Each subcommand is a
//! thin layer over library calls: parse arguments, call, print.
//!
//! Exit codes: 0 success, 1 the job ran but failed its goal (for example the robot fell),
//! 2 bad input (the error names the file, place and value), 130 stopped by Ctrl-C
//! (`climb run`, `climb render`; see [`interrupt`]).

use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod cmd;
mod interrupt;

#[derive(Parser)]
#[command(
    name = "climb",
    version,
    about = "Physics workbench for the KHR-3HV climbing humanoid"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Summarise a URDF: DOF, mass, centre of mass, height and the joint table.
    Inspect(cmd::inspect::Args),
    /// Validate a scene file and print a short summary.
    Check(cmd::check::Args),
    /// Solve the four-limb statics of §5.2 (grip forces and equilibrium line).
    Statics(cmd::statics::Args),
    /// Detect ring holds in a Kinect depth image (§6.3).
    Detect(cmd::detect::Args),
    /// Plan a climb with the scene's planner: the contact planner (default) or RHSA (§6.4) and
    /// the 4-3-4 local planner (§6.5).
    Plan(cmd::plan::Args),
    /// Simulate a scene and write the trace, events and summary.
    Run(cmd::run::Args),
    /// Render a frame of a scene to PNG.
    Render(cmd::render::Args),
    /// Render the simulated Kinect depth image of a scene.
    Depth(cmd::depth::Args),
    /// Write a seeded wall scene: a perturbed pegboard, a random wall, a ladder, or from holds.
    Wall(cmd::wall::Args),
    /// Monte Carlo sweeps: run (locally or as one shard), `merge` shard folders, `report`.
    Sweep(cmd::sweep::Args),
    /// How to open a run's Rerun recording (climb.rrd) and video (climb.mp4).
    View(cmd::view::Args),
}

fn main() -> ExitCode {
    // Like other Unix tools, end quietly when the reader of stdout goes away (`climb … | head`).
    // SAFETY: called first thing, before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Inspect(a) => cmd::inspect::run(a),
        Command::Check(a) => cmd::check::run(a),
        Command::Statics(a) => cmd::statics::run(a),
        Command::Detect(a) => cmd::detect::run(a),
        Command::Plan(a) => cmd::plan::run(a),
        Command::Run(a) => cmd::run::run(a),
        Command::Render(a) => cmd::render::run(a),
        Command::Depth(a) => cmd::depth::run(a),
        Command::Wall(a) => cmd::wall::run(a),
        Command::Sweep(a) => cmd::sweep::run(a),
        Command::View(a) => cmd::view::run(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            if interrupt::is_interrupt(&e) {
                eprintln!("interrupted: {e:#}");
                return ExitCode::from(interrupt::EXIT_INTERRUPTED);
            }
            eprintln!("error: {e:#}");
            match e.downcast_ref::<cmd::Failure>() {
                Some(_) => ExitCode::from(1),
                None => ExitCode::from(2),
            }
        }
    }
}
