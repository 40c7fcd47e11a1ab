//! The whole climb: holds (from the scene, or detected in the simulated Kinect's depth
//! image), the dissertation's planner, the simulation replaying the plan, snapshot frames,
//! the CoG plot and the summary. `climb run` is a thin layer over [`run`].

use climb_model::{LoadOptions, Model};
use climb_plan::{NoPlan, Plan};
use climb_report::{CogTrace, PlotContext};
use climb_robot::{ClimbingRobot, Limb, RobotState};
use climb_scene::trajectory::Trajectory;
use climb_scene::{Equilibrium, HoldsSource, World, WorldHold};
use climb_sim::{RunRecord, SimEventKind, SimModel, SimOptions};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

pub mod output;
#[cfg(feature = "rerun")]
pub mod rerun;
pub mod video;
pub use output::write_atomic;

/// Everything that can stop a climb.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    #[error(transparent)]
    Scene(#[from] climb_scene::SceneError),
    #[error(transparent)]
    Model(#[from] climb_model::ModelError),
    #[error(transparent)]
    Plan(#[from] climb_plan::PlanError),
    /// Boxed: the simulator's error is large and this type travels through every `?`.
    #[error(transparent)]
    Sim(Box<climb_sim::SimError>),
    #[error(transparent)]
    Render(#[from] climb_render::RenderError),
    #[error(transparent)]
    Report(#[from] climb_report::ReportError),
    #[error(transparent)]
    Robot(#[from] climb_robot::RobotError),
    #[error("cannot write `{}`", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The scene's `[camera]` cannot make a camera.
    #[error("{}: [camera]", path.display())]
    Camera {
        path: PathBuf,
        #[source]
        source: climb_render::CameraError,
    },
    /// The simulated Kinect cannot be used on this wall.
    #[error("{}: {message}", path.display())]
    Kinect { path: PathBuf, message: String },
    /// An output could not be encoded.
    #[error("encoding an output: {0}")]
    Encode(String),
    /// The video encoder failed.
    #[error("video: {0}")]
    Video(String),
    /// `--out` names a folder that cannot hold a run without losing files that are not a
    /// climb run's (see [`output::RunDir`]).
    #[error("`{}` {why}", path.display())]
    NotARunFolder { path: PathBuf, why: String },
    /// The Rerun recording (`climb.rrd`) could not be written, or this build cannot write one.
    #[error("rerun recording: {0}")]
    Rerun(String),
}

impl From<climb_sim::SimError> for PipelineError {
    fn from(e: climb_sim::SimError) -> Self {
        PipelineError::Sim(Box::new(e))
    }
}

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

/// Wall time of each stage, s.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Timings {
    pub holds_s: f64,
    pub planning_s: f64,
    pub simulation_s: f64,
    pub rendering_s: f64,
    pub writing_s: f64,
    pub total_s: f64,
}

/// The extra summary of a planned climb, written beside the simulator's fields.
#[derive(Debug, Clone, Serialize)]
pub struct ClimbSummary {
    /// Whether the right hand ends on a top-row hold, gripping, with no fall.
    pub reached_top: bool,
    /// The right-hand holds of the route, in order (empty when nothing was planned).
    pub route: Vec<String>,
    /// Every hold gripped at some time, sorted by number.
    pub holds_used: Vec<String>,
    /// Number of limb moves (grips made after t = 0).
    pub limb_moves: usize,
    /// Whether the climb was planned (no trajectory and no start holds in the scene).
    pub planned: bool,
    /// Where the planner's holds came from: `scene` or `kinect`.
    pub holds_source: String,
    /// Holds the planner saw (after detection, when from the Kinect).
    pub holds_seen: usize,
    /// Top-row holds (the row nearest the top edge).
    pub top_row: Vec<String>,
    pub frames: Vec<String>,
    pub timings: Timings,
    /// The video (`climb.mp4`): what was written and what it cost, or why it was skipped.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub video: Option<video::VideoReport>,
    /// Why recovery stopped (a missed or broken grip with no re-plan from the simulated
    /// state, or [`MAX_REPLANS`] reached); absent when it never had to stop.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recovery_failed: Option<String>,
    /// The Rerun recording (`climb.rrd`), when one was written.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rerun: Option<RerunReport>,
}

/// What the Rerun recording (`climb.rrd`) holds and cost: `summary.json`'s `rerun`.
#[derive(Debug, Clone, Serialize)]
pub struct RerunReport {
    /// The file, relative to the run's folder.
    pub file: String,
    /// Samples on the time line `sim_time` (the rows of `trace.csv`).
    pub samples: usize,
    /// First and last simulated time on the time line, s.
    pub t_start_s: f64,
    pub t_end_s: f64,
    pub bytes: u64,
    /// Wall time of logging and writing, s.
    pub wall_time_s: f64,
}

/// Name of the cargo feature that writes `climb.rrd`.
pub const RERUN_FEATURE: &str = "rerun";

/// Whether this build can write the Rerun recording (the `rerun` cargo feature).
pub const fn rerun_available() -> bool {
    cfg!(feature = "rerun")
}

/// How a climb ended: the outcome a script acts on (exit 0 or 1), not an error.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// The run finished on the wall (and a planned climb reached a top-row hold).
    Done,
    /// The planner found no route or no stance sequence: nothing was simulated.
    NoPlan(String),
    /// The robot fell.
    Fell(String),
    /// A planned climb ended without a hand on a top-row hold.
    MissedTop(String),
}

/// The result of a climb.
pub struct Climb {
    pub outcome: Outcome,
    /// The simulation (absent when there was no plan).
    pub run: Option<RunRecord>,
    pub summary: ClimbSummary,
    /// The plan, when the climb was planned.
    pub plan: Option<Plan>,
    /// Whether this run was planned (so reaching the top is its goal).
    pub planned: bool,
}

/// A run's summary: the simulator's fields, then the climb's.
#[derive(Serialize)]
struct FullSummary<'a> {
    #[serde(flatten)]
    sim: &'a climb_sim::RunSummary,
    #[serde(flatten)]
    climb: &'a ClimbSummary,
}

/// The top-row holds (the one definition the summary's `reached_top` uses):
/// [`World::top_row`].
pub fn top_row(world: &World) -> Vec<String> {
    world.top_row()
}

/// Holds detected in the simulated Kinect's depth image of the bare wall (§6.3). Each keeps
/// the id of the world's hold it lands on (within half a hole pitch) so plans read in the
/// scene's names; a detection with no hold there is an error.
pub fn kinect_holds(world: &World) -> Result<Vec<WorldHold>, PipelineError> {
    let path = world.scene_path.clone();
    let mut kinect = climb_render::KinectCamera::from_scene(&world.camera).map_err(|source| {
        PipelineError::Camera {
            path: path.clone(),
            source,
        }
    })?;
    kinect.mirror_x = true;
    let info = kinect
        .info(&world.wall)
        .ok_or_else(|| PipelineError::Kinect {
            path: path.clone(),
            message: "[camera]: the Kinect does not see the whole board".into(),
        })?;
    let frame = climb_render::Frame {
        camera: kinect.pinhole.clone(),
        wall: Some(climb_render::scene_wall(world)),
        robot: None,
        floor: true,
        overlays: Default::default(),
    };
    let mut renderer = climb_render::Renderer::new(&climb_render::RendererOptions::default())?;
    let img = renderer.depth_image(&frame, &kinect)?;
    let mut opt = climb_plan::detect::DetectOptions::new(world.wall.width_m * 1000.0);
    opt.height_mm = world.wall.height_m * 1000.0;
    opt.snap_pitch_mm = Some(world.wall.hole_pitch_m * 1000.0);
    let found = climb_plan::detect::detect(&img, &info.corners_px, &opt)?;
    let half_pitch_mm = world.wall.hole_pitch_m * 500.0;
    let mut out = Vec::new();
    for d in &found.holds {
        let near = world
            .holds
            .all()
            .iter()
            .find(|h| (h.wall_mm[0] - d.x_mm).hypot(h.wall_mm[1] - d.y_mm) <= half_pitch_mm);
        let Some(h) = near else {
            return Err(PipelineError::Kinect {
                path: path.clone(),
                message: format!(
                    "the Kinect detection found a hold at ({:.0}, {:.0}) mm where the scene has none",
                    d.x_mm, d.y_mm
                ),
            });
        };
        out.push(WorldHold {
            id: h.id.clone(),
            wall_mm: [d.x_mm, d.y_mm],
            world_m: world.wall_to_world([d.x_mm, d.y_mm]),
        });
    }
    Ok(out)
}

/// Most CoG path points drawn on a snapshot frame (each is an instance to rasterise).
const PATH_POINTS: usize = 200;

/// Snapshot times of a run lasting `duration`: the scene's list plus its interval.
pub fn snapshot_times(world: &World, duration: f64) -> Vec<f64> {
    let o = &world.outputs;
    let mut t: Vec<f64> = o
        .snapshots_s
        .iter()
        .copied()
        .filter(|t| *t <= duration + 1e-9)
        .collect();
    if o.snapshot_every_s > 0.0 {
        let n = (duration / o.snapshot_every_s + 1e-9).floor() as usize;
        t.extend((0..=n).map(|k| k as f64 * o.snapshot_every_s));
    }
    t.sort_by(f64::total_cmp);
    t.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    t
}

/// Load a world's robot: the URDF (`package://` resolved against `ROS_PACKAGE_PATH` as well, as
/// every command does) checked for the climbing robot's engagement frames.
pub fn load_robot(world: &World) -> Result<ClimbingRobot, PipelineError> {
    let model = Model::from_urdf_file(&world.urdf_path, &LoadOptions::from_env())?;
    Ok(ClimbingRobot::new(model)?)
}

/// What a run simulates: where it starts, what it replays, and the plan behind it.
pub struct Prepared {
    pub start: RobotState,
    pub trajectory: Option<Trajectory>,
    pub plan: Option<Plan>,
    /// Where the planner's holds came from, and how many it saw.
    pub holds_source: HoldsSource,
    pub holds_seen: usize,
}

/// Decide what to simulate: the given or the scene's trajectory from the scene's start, or,
/// for a scene with neither a trajectory nor start holds, a plan (on the scene's holds or on
/// those the simulated Kinect detects). `Ok(Err(NoPlan))`: the wall has no plan.
pub fn prepare(
    world: &World,
    robot: &ClimbingRobot,
    options: &ClimbOptions,
    timings: &mut Timings,
) -> Result<Result<Prepared, NoPlan>, PipelineError> {
    let given = match &options.trajectory {
        Some(t) => Some(t.clone()),
        None => world
            .trajectory_path
            .as_deref()
            .map(Trajectory::from_file)
            .transpose()?,
    };
    let planned = given.is_none() && !world.start.has_holds();
    if !planned {
        return Ok(Ok(Prepared {
            start: world.start_state(robot)?,
            trajectory: given,
            plan: None,
            holds_source: HoldsSource::Scene,
            holds_seen: world.holds.len(),
        }));
    }
    let test = options.test.unwrap_or(world.planning.equilibrium);
    let (seen, source) = if world.planning.holds_from == HoldsSource::Kinect {
        let t = Instant::now();
        let detected = kinect_holds(world)?;
        timings.holds_s = t.elapsed().as_secs_f64();
        (world.with_holds(detected), HoldsSource::Kinect)
    } else {
        // The holds as the planner believes them (`[[simulation.faults]]` offsets).
        (world.believed(), HoldsSource::Scene)
    };
    let t = Instant::now();
    let plan = climb_plan::plan(&seen, robot, test)?;
    timings.planning_s = t.elapsed().as_secs_f64();
    Ok(plan.map(|p| Prepared {
        start: p.start.clone(),
        trajectory: Some(p.trajectory.clone()),
        holds_source: source,
        holds_seen: seen.holds.len(),
        plan: Some(p),
    }))
}

/// Run a climb and write its outputs into `options.out_dir`: `trace.csv`, `events.jsonl`,
/// `summary.json` (last: its presence means the others are complete), `cog.png`,
/// `frames/frame_NNNN_tTTT.TTTs.png`, and for a planned climb `plan.json` and `trajectory.json`.
pub fn run(
    scene_path: &Path,
    options: &ClimbOptions,
    progress: &mut dyn FnMut(&str, f64, f64),
) -> Result<Climb, PipelineError> {
    let world = World::from_file(scene_path)?;
    run_world(&world, options, progress)
}

/// [`run`] on a world value.
pub fn run_world(
    world: &World,
    options: &ClimbOptions,
    progress: &mut dyn FnMut(&str, f64, f64),
) -> Result<Climb, PipelineError> {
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
        if stage == "simulating" {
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
    progress: &mut dyn FnMut(&str, f64, f64),
) -> Result<Climb, PipelineError> {
    let started = Instant::now();
    let want_rerun = options.rerun || world.outputs.rerun;
    if want_rerun && !rerun_available() {
        return Err(PipelineError::Rerun(format!(
            "{}: this `climb` was built without the `{RERUN_FEATURE}` feature (cargo build --release -p climb-cli --features {RERUN_FEATURE})",
            world.scene_path.display()
        )));
    }
    let mut timings = Timings::default();
    let robot = load_robot(world)?;
    let dir = &options.out_dir;
    std::fs::create_dir_all(dir).map_err(|source| PipelineError::Io {
        path: dir.clone(),
        source,
    })?;

    progress("planning", 0.0, 1.0);
    let prepared = match prepare(world, &robot, options, &mut timings)? {
        Ok(p) => p,
        Err(NoPlan(why)) => {
            let summary = ClimbSummary {
                reached_top: false,
                route: Vec::new(),
                holds_used: Vec::new(),
                limb_moves: 0,
                planned: true,
                holds_source: holds_source_name(world.planning.holds_from).into(),
                holds_seen: world.holds.len(),
                top_row: world.top_row(),
                frames: Vec::new(),
                timings,
                video: None,
                recovery_failed: None,
                rerun: None,
            };
            return Ok(Climb {
                outcome: Outcome::NoPlan(why),
                run: None,
                summary,
                plan: None,
                planned: true,
            });
        }
    };
    let planned = prepared.plan.is_some();
    if let Some(plan) = &prepared.plan {
        write_atomic(&dir.join("plan.json"), output::plan_json(plan)?.as_bytes())?;
        write_atomic(
            &dir.join("trajectory.json"),
            output::pretty(&plan.trajectory)?.as_bytes(),
        )?;
    }

    let sim_model = SimModel::new(world, &robot, SimOptions::default())?.shared();
    let run_options = climb_sim::RunOptions {
        duration_s: options.duration_s,
        default_duration_s: world.sim.duration_s,
        trace_rate_hz: world.outputs.trace_rate_hz,
        cancel: options.cancel.clone(),
    };
    let sim_started = Instant::now();
    let (out, recovery_failed, replanning_s) = simulate(
        world,
        &robot,
        &sim_model,
        &prepared,
        &run_options,
        &mut |t, total| progress("simulating", t, total),
    )?;
    timings.planning_s += replanning_s;
    timings.simulation_s = sim_started.elapsed().as_secs_f64() - replanning_s;

    // Snapshots from the sampled states nearest each time.
    let t = Instant::now();
    let mut frames = Vec::new();
    let times = if options.no_frames {
        Vec::new()
    } else {
        snapshot_times(world, out.summary.sim_time_s)
    };
    if !times.is_empty() {
        let camera =
            climb_render::scene_camera(&world.camera).map_err(|source| PipelineError::Camera {
                path: world.scene_path.clone(),
                source,
            })?;
        let mut renderer = climb_render::Renderer::new(&climb_render::RendererOptions::default())?;
        for (k, ts) in times.iter().enumerate() {
            progress("rendering", k as f64, times.len() as f64);
            output::check_cancel(options.cancel.as_ref(), *ts)?;
            let i = out
                .samples
                .partition_point(|s| s.t_s < ts - 1e-9)
                .min(out.samples.len() - 1);
            let state = &out.samples[i];
            let overlays = climb_render::Overlays {
                cog_m: Some(state.cog),
                // The path so far, thinned to at most PATH_POINTS points (each is drawn).
                cog_path_m: out.samples[..=i]
                    .iter()
                    .step_by((i / PATH_POINTS).max(1))
                    .map(|s| s.cog)
                    .collect(),
                ..Default::default()
            };
            let frame = climb_render::Frame {
                camera: camera.clone(),
                wall: Some(climb_render::scene_wall(world)),
                robot: Some(climb_render::RobotView {
                    model: robot.model(),
                    world_from_link: &state.world_from_links,
                }),
                floor: true,
                overlays,
            };
            let img = renderer.render(&frame)?;
            let png = climb_render::encode_png(&img)
                .map_err(|e| PipelineError::Encode(format!("a frame: {e}")))?;
            let name = format!("frames/frame_{k:04}_t{:07.3}s.png", state.t_s);
            write_atomic(&dir.join(&name), &png)?;
            frames.push(name);
        }
    }
    timings.rendering_s = t.elapsed().as_secs_f64();
    let video = (world.outputs.video && !options.no_video)
        .then(|| {
            video::write_video(
                world,
                robot.model(),
                &out.samples,
                &dir.join(video::VIDEO_FILE),
                options.cancel.as_ref(),
                progress,
            )
        })
        .transpose()?;
    let rerun = if want_rerun {
        progress("rerun", 0.0, 1.0);
        write_rerun(world, &robot, &out, prepared.plan.as_ref(), dir)?
    } else {
        None
    };

    // The climb's own summary.
    let top = world.top_row();
    let mut used: std::collections::BTreeSet<String> =
        prepared.start.grips.iter().flatten().cloned().collect();
    let mut limb_moves = 0;
    for e in &out.events {
        if e.kind == SimEventKind::Grip && e.t_s > 0.0 {
            if let Some(h) = &e.hold {
                used.insert(h.clone());
            }
            limb_moves += 1;
        }
    }
    let mut holds_used: Vec<String> = used.into_iter().collect();
    holds_used.sort_by_key(|h| climb_scene::hold_number(h));
    let hand_on_top = [Limb::LHand, Limb::RHand].iter().find_map(|l| {
        out.summary
            .final_grips
            .get(l.name())
            .filter(|h| top.contains(h))
            .cloned()
    });
    let reached_top = !out.summary.fell && hand_on_top.is_some();
    let route = prepared
        .plan
        .as_ref()
        .map(|p| p.route.clone())
        .unwrap_or_default();
    let mut summary = ClimbSummary {
        reached_top,
        route,
        holds_used,
        limb_moves,
        planned,
        holds_source: holds_source_name(prepared.holds_source).into(),
        holds_seen: prepared.holds_seen,
        top_row: top,
        frames,
        timings,
        video,
        recovery_failed,
        rerun,
    };

    let t = Instant::now();
    if world.outputs.cog_plot {
        let trace = CogTrace {
            t_s: out.samples.iter().map(|s| s.t_s).collect(),
            cog_m: out.samples.iter().map(|s| s.cog.coords.into()).collect(),
        };
        let title = format!(
            "{}: centre of gravity",
            if world.name.is_empty() {
                "scene"
            } else {
                &world.name
            }
        );
        // Highlight the route's right-hand holds, or for an unplanned run every hold used.
        let highlight = if summary.route.is_empty() {
            &summary.holds_used
        } else {
            &summary.route
        };
        let ctx = PlotContext {
            title: &title,
            wall: &world.wall,
            holds: world.holds.all(),
            highlight,
        };
        let png = climb_report::cog_plot_png(&trace, &ctx, &dir.join("cog.png"))?;
        write_atomic(&dir.join("cog.png"), &png)?;
    }
    write_atomic(
        &dir.join("trace.csv"),
        output::trace_csv(robot.model(), &out.samples).as_bytes(),
    )?;
    write_atomic(
        &dir.join("events.jsonl"),
        output::events_jsonl(&out.events)?.as_bytes(),
    )?;
    summary.timings.writing_s = t.elapsed().as_secs_f64();
    summary.timings.total_s = started.elapsed().as_secs_f64();
    let full = FullSummary {
        sim: &out.summary,
        climb: &summary,
    };
    write_atomic(&dir.join("summary.json"), output::pretty(&full)?.as_bytes())?;
    let outcome = if out.summary.fell {
        Outcome::Fell(format!(
            "the robot fell at t = {:.3} s ({})",
            out.summary.sim_time_s,
            out.summary.fall_reason.as_deref().unwrap_or("fall")
        ))
    } else if planned && !reached_top {
        Outcome::MissedTop(format!(
            "{}no hand reached a top-row hold ({}); the hands end on {} and {}",
            summary
                .recovery_failed
                .as_ref()
                .map(|r| format!("{r}; "))
                .unwrap_or_default(),
            summary.top_row.join(", "),
            out.summary
                .final_grips
                .get("l_hand")
                .map(String::as_str)
                .unwrap_or("nothing"),
            out.summary
                .final_grips
                .get("r_hand")
                .map(String::as_str)
                .unwrap_or("nothing"),
        ))
    } else {
        Outcome::Done
    };
    Ok(Climb {
        outcome,
        run: Some(out),
        summary,
        plan: prepared.plan,
        planned,
    })
}

/// Most re-plans of one run: each is a search of the wall (up to about a second on a 3 m
/// wall); more than this many faults in one climb means the plan's model of the wall is wrong.
pub const MAX_REPLANS: usize = 8;

/// The simulation of a prepared run. Open loop (the dissertation's, `planning.recovery =
/// false`, or a run that was not planned): the trajectory replayed as it is. Closed loop (a
/// planned climb with `planning.recovery`): whenever a grip is missed or breaks, the holds
/// still held and the current pose become the start of a new plan to the top
/// (`climb_plan::replan`), replayed from the current time; a `replan` event records the
/// reason, the new stance and route, or why no re-plan exists (the robot then holds still for
/// `SETTLE_AFTER_S` and the run ends). The scene's hold faults act in both. Returns the run,
/// why recovery stopped (if it did) and the wall time spent re-planning, s.
fn simulate(
    world: &World,
    robot: &ClimbingRobot,
    sim_model: &std::sync::Arc<SimModel>,
    prepared: &Prepared,
    run_options: &climb_sim::RunOptions,
    progress: &mut dyn FnMut(f64, f64),
) -> Result<(RunRecord, Option<String>, f64), PipelineError> {
    use climb_sim::{HoldBreak, Replayer, SimEvent, Stop};
    let mut replayer = Replayer::new(
        sim_model,
        &prepared.start,
        prepared.trajectory.as_ref(),
        run_options,
        &world.name,
    )?;
    replayer.set_breaks(
        world
            .sim
            .faults
            .iter()
            .filter_map(|f| {
                f.breaks_at_s.map(|at_s| HoldBreak {
                    hold: f.hold.clone(),
                    at_s,
                })
            })
            .collect(),
    )?;
    let recover = prepared.plan.is_some() && world.planning.recovery;
    // The planner's belief of the wall: the holds it planned on (belief errors included).
    let mut belief: Vec<climb_plan::contact::Hold> = world
        .believed()
        .holds
        .all()
        .iter()
        .map(|h| climb_plan::contact::Hold {
            id: h.id.clone(),
            p: h.world_m,
        })
        .collect();
    let mut replans = 0;
    let mut failed: Option<String> = None;
    let mut replanning_s = 0.0;
    loop {
        let stop = replayer.advance(recover && failed.is_none(), progress)?;
        let Stop::Trigger(trigger) = stop else {
            break;
        };
        let now = replayer.time();
        let state = replayer.state();
        let limb = trigger.limb.map(|l| l.name()).unwrap_or("a limb");
        let hold = trigger.hold.clone().unwrap_or_default();
        let mut reason = match trigger.kind {
            SimEventKind::GripMissed => format!("the {limb} missed {hold}"),
            _ => format!("the {limb}'s grip on {hold} broke"),
        };
        // A missed ring has been felt: the planner now has it where it is.
        if trigger.kind == SimEventKind::GripMissed
            && let (Some(b), Some(p)) = (
                belief.iter_mut().find(|b| b.id == hold),
                sim_model.holds.get(&hold),
            )
        {
            let err = (b.p - p).norm();
            if err > 1e-9 {
                reason.push_str(&format!(
                    " (re-detected {:.1} mm from where it was planned)",
                    err * 1000.0
                ));
            }
            b.p = *p;
        }
        let broken = replayer.broken_holds().to_vec();
        let holds: Vec<climb_plan::contact::Hold> = belief
            .iter()
            .filter(|h| !broken.contains(&h.id))
            .cloned()
            .collect();
        let give_up = |why: String, replayer: &mut Replayer| -> Result<String, PipelineError> {
            replayer.record(SimEvent {
                t_s: now,
                kind: SimEventKind::Replan,
                limb: trigger.limb,
                hold: trigger.hold.clone(),
                detail: Some(format!("{reason}: no re-plan: {why}")),
            });
            // Hold the pose reached until the run ends.
            replayer.replace_trajectory(&Trajectory {
                joints: robot
                    .model()
                    .dof_names()
                    .iter()
                    .map(|s| s.to_string())
                    .collect(),
                interpolation: climb_scene::trajectory::Interpolation::Linear,
                waypoints: vec![climb_scene::trajectory::Waypoint {
                    t_s: now,
                    q_rad: state.q.clone(),
                }],
                events: Vec::new(),
                source: None,
            })?;
            Ok(format!(
                "no re-plan from the simulated state at t = {now:.3} s after {reason}: {why}"
            ))
        };
        if replans >= MAX_REPLANS {
            failed = Some(give_up(
                format!("{MAX_REPLANS} re-plans already (MAX_REPLANS)"),
                &mut replayer,
            )?);
            continue;
        }
        let start = climb_plan::replan::ReplanStart {
            t_s: now,
            grips: std::array::from_fn(|k| {
                state.grips[k]
                    .active
                    .then(|| state.grips[k].hold.clone())
                    .flatten()
            }),
            world_from_root: state.world_from_root,
            q: state.q.clone(),
            target: (trigger.kind == SimEventKind::GripMissed).then(|| hold.clone()),
            top_row: world.top_row(),
        };
        let t = Instant::now();
        let r = climb_plan::replan::replan_world(robot.model(), world, &holds, &start)?;
        replanning_s += t.elapsed().as_secs_f64();
        match r {
            Ok(r) => {
                replans += 1;
                let stance = r
                    .stance
                    .iter()
                    .map(|(l, h)| format!("{l} {h}"))
                    .collect::<Vec<_>>()
                    .join(", ");
                let regrip = r
                    .regrip
                    .as_ref()
                    .map(|(l, h)| format!("the {l} takes {h}, then "))
                    .unwrap_or_default();
                let event = SimEvent {
                    t_s: now,
                    kind: SimEventKind::Replan,
                    limb: trigger.limb,
                    hold: r.regrip.as_ref().map(|(_, h)| h.clone()),
                    detail: Some(format!(
                        "{reason}: re-planned from the simulated state ({}): {regrip}stance {stance}; route {} ({} limb moves, planned in {:.2} s)",
                        start_grips_text(&start.grips),
                        r.route.join(" → "),
                        r.limb_moves,
                        t.elapsed().as_secs_f64()
                    )),
                };
                replayer.replan(event, &r.trajectory)?;
            }
            Err(no) => {
                failed = Some(give_up(no.0, &mut replayer)?);
            }
        }
    }
    Ok((replayer.finish(), failed, replanning_s))
}

/// "l_hand H3, r_hand free, …" for a re-plan's event.
fn start_grips_text(grips: &[Option<String>; 4]) -> String {
    Limb::ALL
        .iter()
        .map(|l| {
            format!(
                "{} {}",
                l.name(),
                grips[l.index()].as_deref().unwrap_or("free")
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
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

fn holds_source_name(s: HoldsSource) -> &'static str {
    match s {
        HoldsSource::Scene => "scene",
        HoldsSource::Kinect => "kinect",
    }
}
