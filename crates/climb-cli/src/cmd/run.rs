//! `climb run SCENE --out DIR [--trajectory FILE] [--duration S] [--no-frames]`: the whole
//! climb (climb-pipeline). A scene without a trajectory is planned first (with its
//! `planning.planner`: the contact planner by default, or RHSA and the local planner; on the
//! scene's holds or on those detected by the simulated Kinect), then
//! simulated with the rapier model replaying the plan; snapshots, the CoG plot and the
//! summary are written into DIR.
//!
//! Exit codes: 0 the run finished on the wall (and, for a planned climb, with the right hand
//! on a top-row hold); 1 the robot fell, did not reach the top, or no plan exists (the
//! outputs of the run replace the folder's earlier run); 2 bad input or a numerical blow-up;
//! 130 Ctrl-C. On 2 and 130 nothing is written: the outputs are staged beside DIR and moved
//! in only at the end (`climb_pipeline::output::RunDir`).

use anyhow::Context;
use climb_pipeline::{ClimbOptions, Outcome, Stage};
use climb_scene::Equilibrium;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use crate::cmd::Failure;

#[derive(clap::Args)]
pub struct Args {
    /// The scene file (TOML).
    scene: PathBuf,
    /// Folder for the outputs (created if missing).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Trajectory (JSON, or joints-only CSV) to replay instead of planning.
    #[arg(long, value_name = "FILE")]
    trajectory: Option<PathBuf>,
    /// Simulated duration in seconds (default: the scene's, extended to the trajectory's end).
    #[arg(long, value_name = "S")]
    duration: Option<f64>,
    /// Do not render snapshot frames.
    #[arg(long)]
    no_frames: bool,
    /// Do not write the video `climb.mp4` (default: written when the scene's `outputs.video`
    /// is true and `ffmpeg` is on the PATH).
    #[arg(long)]
    no_video: bool,
    /// Also write the Rerun recording `climb.rrd` (open it with `rerun DIR/climb.rrd`).
    #[arg(long)]
    rerun: bool,
    /// Equilibrium test of the local planner: `paper` (chapter 5) or `spatial` (3-D);
    /// default: the scene's `planning.equilibrium`.
    #[arg(long, value_parser = ["paper", "spatial"])]
    equilibrium: Option<String>,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    // Frames and the Kinect render through wgpu: keep Mesa's device-select layer quiet.
    super::render::quiet_device_select();
    let nothing_written = || {
        format!(
            "climb run `{}`: nothing written to `{}` (an earlier run there is unchanged)",
            args.scene.display(),
            args.out.display()
        )
    };
    let world = climb_scene::World::from_file(&args.scene)
        .map_err(climb_pipeline::PipelineError::from)
        .with_context(nothing_written)?;
    // The trajectory, the outputs and the messages name the limbs by the robot's names.
    let _names = world.description.limb_names().scope();
    let options = climb_options(&args)?;
    let mut bar = Bar::new();
    let result = climb_pipeline::run_world(&world, &options, &mut |stage, done, total| {
        bar.show(stage, done, total)
    });
    bar.finish();
    let climb = result.with_context(nothing_written)?;
    let dir = args.out.display();
    let Some(out) = &climb.run else {
        let why = match &climb.outcome {
            Outcome::NoPlan(m) => m.clone(),
            other => format!("{other:?}"),
        };
        return Err(anyhow::Error::new(Failure(why)));
    };
    if let Some(v) = &climb.summary.video {
        print_video(v);
    }
    if let Outcome::Fell(m) = &climb.outcome {
        return Err(anyhow::Error::new(Failure(format!(
            "{m}; outputs in `{dir}`"
        ))));
    }
    print_ok(&out.summary, &climb.summary, &dir.to_string());
    if let Outcome::MissedTop(m) = &climb.outcome {
        return Err(anyhow::Error::new(Failure(m.clone())));
    }
    Ok(ExitCode::SUCCESS)
}

/// The pipeline's options from the command line (the trajectory read, the duration checked).
fn climb_options(args: &Args) -> anyhow::Result<ClimbOptions> {
    if let Some(d) = args.duration
        && !(d.is_finite() && d > 0.0)
    {
        anyhow::bail!("--duration {d}: must be a positive number of seconds");
    }
    let trajectory = args
        .trajectory
        .as_deref()
        .map(climb_scene::trajectory::Trajectory::from_file)
        .transpose()?;
    Ok(ClimbOptions {
        out_dir: args.out.clone(),
        trajectory,
        duration_s: args.duration,
        no_frames: args.no_frames,
        no_video: args.no_video,
        rerun: args.rerun,
        test: args.equilibrium.as_deref().map(|e| {
            if e == "spatial" {
                Equilibrium::Spatial
            } else {
                Equilibrium::Paper
            }
        }),
        cancel: Some(crate::interrupt::install()),
    })
}

/// The progress bar: it appears only once the run has taken more than a second.
struct Bar {
    started: Instant,
    bar: Option<indicatif::ProgressBar>,
}

impl Bar {
    fn new() -> Bar {
        Bar {
            started: Instant::now(),
            bar: None,
        }
    }

    /// Show `done` of `total` in `stage`.
    fn show(&mut self, stage: Stage, done: f64, total: f64) {
        if self.bar.is_none() && self.started.elapsed() > Duration::from_secs(1) {
            let b = indicatif::ProgressBar::new(1000);
            b.set_style(
                indicatif::ProgressStyle::with_template("{bar:40} {msg}, {elapsed} elapsed")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            self.bar = Some(b);
        }
        if let Some(b) = &self.bar {
            b.set_position((1000.0 * done / total.max(1e-9)).round() as u64);
            b.set_message(match stage {
                Stage::Simulating => format!("simulating {done:.2}/{total:.2} s"),
                Stage::Rendering => {
                    format!("rendering frame {}/{}", done as usize + 1, total as usize)
                }
                Stage::Video => format!("video frame {}/{}", done as usize + 1, total as usize),
                other => other.to_string(),
            });
        }
    }

    fn finish(&mut self) {
        if let Some(b) = self.bar.take() {
            b.finish_and_clear();
        }
    }
}

/// The video's line on stderr: what it cost, or why it was skipped.
fn print_video(v: &climb_pipeline::video::VideoReport) {
    match &v.skipped {
        Some(why) => eprintln!("warning: {why}"),
        None => eprintln!(
            "video      {} frames at {} fps in {:.2} s ({:.1} frames/s, {:.3} s per simulated s; MSAA {}x, shadows {}, {})",
            v.frames,
            v.fps,
            v.wall_time_s,
            v.frames_per_s,
            v.s_per_sim_s,
            v.msaa,
            if v.shadows { "on" } else { "off" },
            v.adapter
        ),
    }
}

/// The route and the run's figures on stdout.
fn print_ok(s: &climb_sim::RunSummary, c: &climb_pipeline::ClimbSummary, dir: &str) {
    let grips: Vec<String> = s
        .final_grips
        .iter()
        .map(|(l, h)| format!("{l}@{h}"))
        .collect();
    if !c.route.is_empty() {
        println!(
            "route      {} ({} limb moves, holds from the {})",
            c.route.join(" → "),
            c.limb_moves,
            c.holds_source
        );
    }
    println!(
        "ok: {:.2} s simulated in {:.2} s ({:.1} ms per simulated s, {} steps of {} ms); grips {}; max tracking error {:.2e} rad; max torque fraction {:.3} (demand {:.3}, saturated {:.2} s); {} frames; total {:.2} s -> {dir}",
        s.sim_time_s,
        s.wall_time_s,
        s.ms_per_sim_s,
        s.steps,
        s.dt_s * 1000.0,
        grips.join(" "),
        s.max_tracking_error_rad,
        s.max_torque_fraction,
        s.max_demand_fraction,
        s.saturated_s,
        c.frames.len(),
        c.timings.total_s,
    );
}
