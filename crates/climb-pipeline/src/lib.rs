//! The whole climb: holds (from the scene, or detected in the simulated Kinect's depth
//! image), the dissertation's planner, the simulation replaying the plan, snapshot frames,
//! the CoG plot and the summary. `climb run` is a thin layer over [`run`].

use climb_model::{LoadOptions, Model};
use climb_plan::{NoPlan, Plan};
use climb_robot::ClimbingRobot;
use climb_scene::trajectory::Trajectory;
use climb_scene::{Equilibrium, World};
use climb_sim::{RunRecord, SimModel, SimOptions};
use std::path::{Path, PathBuf};
use std::time::Instant;

pub mod error;
pub mod frames;
pub mod output;
pub mod prepare;
pub mod recovery;
#[cfg(feature = "rerun")]
pub mod rerun;
pub mod summary;
pub mod video;
pub use error::{EncodeError, PipelineError, RerunError};
pub use frames::{frame_at, snapshot_times};
pub use output::write_atomic;
pub use prepare::{Prepared, kinect_holds, prepare};
pub use recovery::{MAX_REPLANS, Replan};
pub use summary::{Climb, ClimbSummary, Outcome, RerunReport, SUMMARY_FILE, SummaryFile, Timings};

/// Options of a climb.
#[derive(Debug, Clone, Default)]
pub struct ClimbOptions {
    /// Folder for all outputs.
    pub out_dir: PathBuf,
    /// Replay this trajectory instead of planning (or of the scene's own trajectory).
    pub trajectory: Option<Trajectory>,
    /// Simulated duration (default: the scene's, extended to the trajectory's end).
    pub duration_s: Option<f64>,
    /// Skip snapshot frames (the CoG plot and traces are still written).
    pub no_frames: bool,
    /// Equilibrium test of the local planner (default: the scene's `planning.equilibrium`).
    pub test: Option<Equilibrium>,
    /// Skip the video (`climb.mp4`) even when the scene's `outputs.video` asks for it.
    pub no_video: bool,
    /// Write the Rerun recording `climb.rrd` even when the scene's `outputs.rerun` is false.
    pub rerun: bool,
    /// Set by another thread (a SIGINT handler, Python's Ctrl-C) to stop the run early with
    /// `SimError::Interrupted`.
    pub cancel: Option<climb_sim::CancelFlag>,
}

/// A stage of a climb, as [`run`] reports it to its progress callback.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Detecting holds and planning (reported once, at the start).
    Planning,
    /// Simulating: done and total in simulated seconds.
    Simulating,
    /// Rendering snapshot frames: done and total in frames.
    Rendering,
    /// Rendering and encoding the video: done and total in frames.
    Video,
    /// Writing the Rerun recording (reported once).
    Rerun,
}

impl Stage {
    /// The stage's name: `planning`, `simulating`, `rendering`, `video` or `rerun`.
    pub const fn name(self) -> &'static str {
        match self {
            Stage::Planning => "planning",
            Stage::Simulating => "simulating",
            Stage::Rendering => "rendering",
            Stage::Video => "video",
            Stage::Rerun => "rerun",
        }
    }
}

impl std::fmt::Display for Stage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The progress callback of a climb: `(stage, done, total)`.
pub type Progress<'a> = dyn FnMut(Stage, f64, f64) + 'a;

/// Name of the cargo feature that writes `climb.rrd`.
pub const RERUN_FEATURE: &str = "rerun";

/// Whether this build can write the Rerun recording (the `rerun` cargo feature).
pub const fn rerun_available() -> bool {
    cfg!(feature = "rerun")
}

/// The top-row holds (the one definition the summary's `reached_top` uses):
/// [`World::top_row`].
pub fn top_row(world: &World) -> Vec<String> {
    world.top_row()
}

/// Load a world's robot: the URDF (`package://` resolved against `ROS_PACKAGE_PATH` as well, as
/// every command does) with the world's climbing description checked against it.
pub fn load_robot(world: &World) -> Result<ClimbingRobot, PipelineError> {
    let model = Model::from_urdf_file(&world.urdf_path, &LoadOptions::from_env())?;
    Ok(ClimbingRobot::with_description(
        std::sync::Arc::new(model),
        world.description.clone(),
    )?)
}

/// Run a climb and write its outputs into `options.out_dir`: `trace.csv`, `events.jsonl`,
/// `summary.json` (last: its presence means the others are complete), `cog.png`,
/// `frames/frame_NNNN_tTTT.TTTs.png`, and for a planned climb `plan.json` and `trajectory.json`.
pub fn run(
    scene_path: &Path,
    options: &ClimbOptions,
    progress: &mut Progress<'_>,
) -> Result<Climb, PipelineError> {
    let world = World::from_file(scene_path)?;
    run_world(&world, options, progress)
}

/// [`run`] on a world value. Its files, events and messages name the limbs by the robot's
/// names ([`climb_robot::LimbNames::scope`]).
pub fn run_world(
    world: &World,
    options: &ClimbOptions,
    progress: &mut Progress<'_>,
) -> Result<Climb, PipelineError> {
    let _names = world.description.limb_names().scope();
    // Everything is written into a staging folder and moved into `out_dir` only when the run
    // ends without an error or an interrupt (output::RunDir): runs never mix.
    let run_dir = output::RunDir::begin(&options.out_dir)?;
    let staged = ClimbOptions {
        out_dir: run_dir.staging().to_path_buf(),
        ..options.clone()
    };
    // The simulated time reached, for the message of an interrupt.
    let mut reached_s = 0.0;
    let result = run_staged(world, &staged, &mut |stage, done, total| {
        if stage == Stage::Simulating {
            reached_s = done;
        }
        progress(stage, done, total)
    });
    // Once interrupted, any error (ffmpeg, in the same process group, also got the Ctrl-C) and
    // a finished run alike end as the interrupt: nothing is committed.
    match result {
        Err(PipelineError::Sim(e)) if matches!(*e, climb_sim::SimError::Interrupted { .. }) => {
            Err(PipelineError::Sim(e))
        }
        _ if climb_sim::cancelled(options.cancel.as_ref()) => {
            Err(climb_sim::SimError::Interrupted { t_s: reached_s }.into())
        }
        Err(e) => Err(e),
        Ok(climb) => {
            run_dir.commit()?;
            Ok(climb)
        }
    }
}

/// [`run_world`] into `options.out_dir` as it is (the staging folder).
fn run_staged(
    world: &World,
    options: &ClimbOptions,
    progress: &mut Progress<'_>,
) -> Result<Climb, PipelineError> {
    let started = Instant::now();
    let want_rerun = options.rerun || world.outputs.rerun;
    if want_rerun && !rerun_available() {
        let scene = world.scene_path.clone();
        return Err(RerunError::NotBuilt { scene }.into());
    }
    let mut timings = Timings::default();
    let robot = load_robot(world)?;
    let dir = &options.out_dir;
    std::fs::create_dir_all(dir).map_err(|source| PipelineError::Io {
        path: dir.clone(),
        source,
    })?;

    progress(Stage::Planning, 0.0, 1.0);
    let prepared = match prepare(world, &robot, options, &mut timings)? {
        Ok(p) => p,
        Err(NoPlan(why)) => return Ok(summary::no_plan(world, timings, why)),
    };
    let sim_started = Instant::now();
    let sim = simulate(world, &robot, &prepared, options, progress)?;
    timings.planning_s += sim.replanning_s;
    timings.simulation_s = sim_started.elapsed().as_secs_f64() - sim.replanning_s;
    if let Some(plan) = &prepared.plan {
        write_plan(plan, &sim.replans, dir)?;
    }
    let out = sim.run;

    let t = Instant::now();
    let samples = &out.samples;
    let frames = frames::write_snapshots(
        world,
        robot.model(),
        samples,
        out.summary.sim_time_s,
        options,
        dir,
        progress,
    )?;
    timings.rendering_s = t.elapsed().as_secs_f64();
    let mut summary = summary::climb_summary(world, &prepared, &out, &sim.replans, timings);
    summary.recovery_failed = sim.recovery_failed;
    summary.frames = frames;
    summary.video = (world.outputs.video && !options.no_video)
        .then(|| {
            let path = dir.join(video::VIDEO_FILE);
            video::write_video(
                world,
                robot.model(),
                samples,
                &path,
                options.cancel.as_ref(),
                progress,
            )
        })
        .transpose()?;
    if want_rerun {
        progress(Stage::Rerun, 0.0, 1.0);
        summary.rerun = write_rerun(world, &robot, &out, prepared.plan.as_ref(), dir)?;
    }

    let t = Instant::now();
    summary::write_run_files(world, robot.model(), &out, &summary, dir)?;
    summary.timings.writing_s = t.elapsed().as_secs_f64();
    summary.timings.total_s = started.elapsed().as_secs_f64();
    summary::write_summary(&out.summary, &summary, dir)?;
    Ok(Climb {
        outcome: summary::outcome(&out.summary, &summary),
        planned: summary.planned,
        run: Some(out),
        summary,
        plan: prepared.plan,
        replans: sim.replans,
    })
}

/// Write `plan.json` (the plan, and the re-plans replayed) and `trajectory.json` (the plan's)
/// of a planned climb.
fn write_plan(plan: &Plan, replans: &[Replan], dir: &Path) -> Result<(), PipelineError> {
    let json = output::executed_plan_json(plan, replans)?;
    write_atomic(&dir.join("plan.json"), json.as_bytes())?;
    write_atomic(
        &dir.join("trajectory.json"),
        output::pretty(&plan.trajectory)?.as_bytes(),
    )
}

/// The simulator's model and options of a run, and [`recovery::simulate`] on them.
fn simulate(
    world: &World,
    robot: &ClimbingRobot,
    prepared: &Prepared,
    options: &ClimbOptions,
    progress: &mut Progress<'_>,
) -> Result<recovery::Simulated, PipelineError> {
    let sim_model = SimModel::new(world, robot, SimOptions::default())?.shared();
    let run_options = climb_sim::RunOptions {
        duration_s: options.duration_s,
        default_duration_s: world.sim.duration_s,
        trace_rate_hz: world.outputs.trace_rate_hz,
        cancel: options.cancel.clone(),
    };
    if !options.no_video {
        // The video's work over the run's length as the replay sets it (re-plans may extend
        // it), checked before the simulation spends its time.
        world.check_video_work(run_options.duration_of(prepared.trajectory.as_ref()))?;
    }
    recovery::simulate(
        world,
        robot,
        &sim_model,
        prepared,
        &run_options,
        &mut |t, total| progress(Stage::Simulating, t, total),
    )
}

/// Write `DIR/climb.rrd` from the run's values.
#[cfg(feature = "rerun")]
fn write_rerun(
    world: &World,
    robot: &ClimbingRobot,
    out: &RunRecord,
    plan: Option<&Plan>,
    dir: &Path,
) -> Result<Option<RerunReport>, PipelineError> {
    let input = rerun::RecordingInput {
        world,
        model: robot.model(),
        samples: &out.samples,
        events: &out.events,
        plan,
    };
    rerun::write_recording(&input, &dir.join(rerun::RERUN_FILE)).map(Some)
}

/// Without the `rerun` feature no recording is asked for ([`run_world`] refuses first).
#[cfg(not(feature = "rerun"))]
fn write_rerun(
    _: &World,
    _: &ClimbingRobot,
    _: &RunRecord,
    _: Option<&Plan>,
    _: &Path,
) -> Result<Option<RerunReport>, PipelineError> {
    Ok(None)
}
