//! `climb run SCENE --out DIR [--trajectory FILE] [--duration S]`: simulate a scene with the
//! rapier multibody model (climb-sim) and write `trace.csv`, `events.jsonl` and `summary.json`.
//!
//! Exit codes: 0 the run finished with the robot on the wall; 1 the robot fell (the outputs are
//! still written); 2 bad input or a numerical blow-up (the error names the time and the link).

use anyhow::Context;
use climb_model::{LoadOptions, Model};
use climb_scene::Scene;
use climb_sim::{RunOptions, run_scene};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use crate::cmd::{Failure, write_atomic};

#[derive(clap::Args)]
pub struct Args {
    /// The scene file (TOML).
    scene: PathBuf,
    /// Folder to write trace.csv, events.jsonl and summary.json into (created if missing).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Trajectory JSON to replay instead of the scene's `simulation.trajectory`.
    #[arg(long, value_name = "FILE")]
    trajectory: Option<PathBuf>,
    /// Simulated duration in seconds (default: the scene's, extended to the trajectory's end).
    #[arg(long, value_name = "S")]
    duration: Option<f64>,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let scene = Scene::from_file(&args.scene)?;
    let model = Model::from_urdf_file(scene.urdf_path(), &LoadOptions::default())
        .with_context(|| format!("cannot load the robot of scene `{}`", args.scene.display()))?;
    if let Some(d) = args.duration {
        if !(d.is_finite() && d > 0.0) {
            anyhow::bail!("--duration {d}: must be a positive number of seconds");
        }
    }
    let options = RunOptions {
        trajectory: args.trajectory.clone(),
        duration_s: args.duration,
        ..RunOptions::default()
    };

    // A progress bar appears only once the run has taken more than a second.
    let started = Instant::now();
    let mut bar: Option<indicatif::ProgressBar> = None;
    let mut progress = |t: f64, total: f64| {
        if bar.is_none() && started.elapsed() > Duration::from_secs(1) {
            let b = indicatif::ProgressBar::new((total * 1000.0).round() as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:40} {msg} simulated, {elapsed} elapsed",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            bar = Some(b);
        }
        if let Some(b) = &bar {
            b.set_position((t * 1000.0).round() as u64);
            b.set_message(format!("{t:.2}/{total:.2} s"));
        }
    };
    let out = run_scene(&model, &scene, &options, &mut progress)?;
    if let Some(b) = bar.take() {
        b.finish_and_clear();
    }

    // The summary goes last: when it is present the other two files are complete.
    let dir = &args.out;
    let _ = std::fs::remove_file(dir.join("summary.json"));
    write_atomic(&dir.join("trace.csv"), out.trace_csv.as_bytes())?;
    write_atomic(&dir.join("events.jsonl"), out.events_jsonl.as_bytes())?;
    let summary = serde_json::to_string_pretty(&out.summary)? + "\n";
    write_atomic(&dir.join("summary.json"), summary.as_bytes())?;

    let s = &out.summary;
    let grips: Vec<String> = s
        .final_grips
        .iter()
        .map(|(l, h)| format!("{l}@{h}"))
        .collect();
    if s.fell {
        return Err(anyhow::Error::new(Failure(format!(
            "the robot fell at t = {:.3} s ({}); outputs in `{}`",
            s.sim_time_s,
            s.fall_reason.as_deref().unwrap_or("fall"),
            dir.display()
        ))));
    }
    println!(
        "ok: {:.2} s simulated in {:.2} s ({:.1} ms per simulated s, {} steps of {} ms); grips {}; max tracking error {:.2e} rad; max torque fraction {:.3}; CoG drift {:.3} mm -> {}",
        s.sim_time_s,
        s.wall_time_s,
        s.ms_per_sim_s,
        s.steps,
        s.dt_s * 1000.0,
        grips.join(" "),
        s.max_tracking_error_rad,
        s.max_torque_fraction,
        s.max_cog_drift_m * 1000.0,
        dir.display()
    );
    Ok(ExitCode::SUCCESS)
}
