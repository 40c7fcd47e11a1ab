//! The whole climb: holds (from the scene, or detected in the simulated Kinect's depth
//! image), the dissertation's planner, the simulation replaying the plan, snapshot frames,
//! the CoG plot and the summary. `climb run` is a thin layer over [`run`].

use climb_model::{LoadOptions, Model};
use climb_plan::local::{self, LocalPlan, Test};
use climb_plan::rhsa;
use climb_report::{CogTrace, PlotContext};
use climb_scene::{HoldSpec, HoldsSource, Scene};
use climb_sim::{RunOptions, RunOutput};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

pub mod motion;
pub mod video;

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
    /// The planner found no route or no stance: the climb cannot be attempted (exit 1).
    #[error("{0}")]
    NoPlan(String),
    #[error("cannot write `{}`: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{0}")]
    Other(String),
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
    pub trajectory: Option<PathBuf>,
    /// Simulated duration (default: the scene's, extended to the trajectory's end).
    pub duration_s: Option<f64>,
    /// Skip snapshot frames (the CoG plot and traces are still written).
    pub no_frames: bool,
    /// Equilibrium test of the local planner (default: the scene's `planning.equilibrium`).
    pub test: Option<Test>,
    /// Skip the video (`climb.mp4`) even when the scene's `outputs.video` asks for it.
    pub no_video: bool,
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
}

/// The result of a climb.
pub struct Climb {
    pub run: RunOutput,
    pub summary: ClimbSummary,
    /// Whether this run was planned (so reaching the top is its goal).
    pub planned: bool,
}

/// A run's summary: the simulator's fields, then the climb's.
#[derive(Serialize)]
struct FullSummary<'a> {
    #[serde(flatten)]
    sim: &'a climb_sim::Summary,
    #[serde(flatten)]
    climb: &'a ClimbSummary,
}

/// Write `bytes` to `path` atomically: a temporary file beside it (its folder created), then a
/// rename, so an interrupted run never leaves a truncated file that looks complete.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), PipelineError> {
    let io = |source| PipelineError::Io {
        path: path.to_path_buf(),
        source,
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io)?;
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp{}", std::process::id()));
    std::fs::write(&tmp, bytes).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// The holds nearest the top edge: every hold within half a hole pitch of the highest one.
pub fn top_row(scene: &Scene) -> Vec<String> {
    let holds = scene.holds();
    let top = holds.iter().map(|h| h.y_mm).fold(f64::INFINITY, f64::min);
    holds
        .into_iter()
        .filter(|h| h.y_mm <= top + scene.wall.hole_pitch_mm / 2.0)
        .map(|h| h.id)
        .collect()
}

/// Holds detected in the simulated Kinect's depth image of the bare wall (§6.3), as scene
/// holds. Each keeps the id of the scene hold it lands on (within half a hole pitch) so
/// plans read in the scene's names; a detection with no scene hold there is an error.
pub fn kinect_holds(scene: &Scene) -> Result<Vec<HoldSpec>, PipelineError> {
    let mut kinect = climb_render::KinectCamera::from_scene(&scene.camera)
        .map_err(|e| PipelineError::Other(format!("{}: [camera]: {e}", scene.path.display())))?;
    kinect.mirror_x = true;
    let info = kinect.info(&scene.wall).ok_or_else(|| {
        PipelineError::Other(format!(
            "{}: [camera]: the Kinect does not see the whole board",
            scene.path.display()
        ))
    })?;
    let frame = climb_render::Frame {
        camera: kinect.pinhole.clone(),
        wall: Some(climb_render::scene_wall(scene)),
        robot: None,
        floor: true,
        overlays: Default::default(),
    };
    let mut renderer = climb_render::Renderer::new(&climb_render::RendererOptions::default())?;
    let img = renderer.depth_image(&frame, &kinect)?;
    let depth = climb_plan::detect::DepthImage {
        width: img.width,
        height: img.height,
        depth_mm: img.mm.clone(),
    };
    let c = &info.corners_px;
    let corners = climb_plan::detect::Corners {
        a: c.a,
        b: c.b,
        c: c.c,
        d: c.d,
    };
    let mut opt = climb_plan::detect::DetectOptions::new(scene.wall.width_mm);
    opt.height_mm = scene.wall.height_mm;
    opt.snap_pitch_mm = Some(scene.wall.hole_pitch_mm);
    let found = climb_plan::detect::detect(&depth, &corners, &opt)?;
    let truth = scene.holds();
    let mut out = Vec::new();
    for d in &found.holds {
        let near = truth
            .iter()
            .find(|h| (h.x_mm - d.x_mm).hypot(h.y_mm - d.y_mm) <= scene.wall.hole_pitch_mm / 2.0);
        let Some(h) = near else {
            return Err(PipelineError::Other(format!(
                "the Kinect detection found a hold at ({:.0}, {:.0}) mm where the scene has none",
                d.x_mm, d.y_mm
            )));
        };
        out.push(HoldSpec {
            id: Some(h.id.clone()),
            x_mm: d.x_mm,
            y_mm: d.y_mm,
        });
    }
    Ok(out)
}

/// Global and local planning of a scene: the route's right-hand hold ids and the local plan.
pub fn plan(
    model: &Model,
    scene: &Scene,
    test: Test,
) -> Result<(Vec<String>, LocalPlan), PipelineError> {
    let pl = &scene.planning;
    let holds = climb_plan::wall_holds(scene);
    let params = climb_plan::rhsa_params(model, scene)?;
    let map = rhsa::scan(&holds, &params)?;
    let route = rhsa::query(&map).ok_or_else(|| {
        PipelineError::NoPlan(format!(
            "{}: no route from the start set to a hold within {} mm of the top ({} right-hand reachable holds)",
            scene.path.display(),
            pl.top_margin_mm,
            map.v.len()
        ))
    })?;
    let lp = climb_plan::local_params(scene, test);
    let plan = local::plan(model, &holds, &params, &map, &route, &lp)
        .map_err(|e| PipelineError::NoPlan(format!("local planner: {e}")))?;
    let ids = route
        .nodes
        .iter()
        .map(|&i| holds[map.v[i].hold].id.clone())
        .collect();
    Ok((ids, plan))
}

/// Most CoG path points drawn on a snapshot frame (each is an instance to rasterise).
const PATH_POINTS: usize = 200;

/// Snapshot times of a run lasting `duration`: the scene's list plus its interval.
pub fn snapshot_times(scene: &Scene, duration: f64) -> Vec<f64> {
    let o = &scene.outputs;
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

/// Run a climb and write its outputs into `options.out_dir`: `trace.csv`, `events.jsonl`,
/// `summary.json` (last: its presence means the others are complete), `cog.png`,
/// `frames/frame_NNNN_tTTT.TTTs.png`, and for a planned climb `plan.json` and `trajectory.json`.
pub fn run(
    scene_path: &Path,
    options: &ClimbOptions,
    progress: &mut dyn FnMut(&str, f64, f64),
) -> Result<Climb, PipelineError> {
    let started = Instant::now();
    let mut timings = Timings::default();
    let mut scene = Scene::from_file(scene_path)?;
    let model = Model::from_urdf_file(scene.urdf_path(), &LoadOptions::default())?;
    let dir = &options.out_dir;
    std::fs::create_dir_all(dir).map_err(|source| PipelineError::Io {
        path: dir.clone(),
        source,
    })?;
    let _ = std::fs::remove_file(dir.join("summary.json"));

    // Plan only when the scene says neither what to replay nor where to hang.
    let planned = options.trajectory.is_none()
        && scene.simulation.trajectory.is_none()
        && scene.robot.start_holds.is_empty();
    let mut route = Vec::new();
    let mut trajectory = options.trajectory.clone();
    let mut holds_source = "scene".to_string();
    let mut holds_seen = scene.holds().len();
    if planned {
        progress("planning", 0.0, 1.0);
        let test = options
            .test
            .unwrap_or(if scene.planning.equilibrium == "spatial" {
                Test::Spatial
            } else {
                Test::Paper
            });
        if scene.planning.holds_from == HoldsSource::Kinect {
            let t = Instant::now();
            let detected = kinect_holds(&scene)?;
            holds_seen = detected.len();
            let mut seen = scene.clone();
            seen.wall.holds = detected;
            holds_source = "kinect".into();
            timings.holds_s = t.elapsed().as_secs_f64();
            let t = Instant::now();
            let (r, p) = plan(&model, &seen, test)?;
            route = r;
            motion_for_plan(&model, &mut scene, &p, dir)?;
            write_plan(dir, &route, &p)?;
            timings.planning_s = t.elapsed().as_secs_f64();
        } else {
            holds_source = "scene".into();
            let t = Instant::now();
            let (r, p) = plan(&model, &scene, test)?;
            route = r;
            motion_for_plan(&model, &mut scene, &p, dir)?;
            write_plan(dir, &route, &p)?;
            timings.planning_s = t.elapsed().as_secs_f64();
        }
        trajectory = Some(dir.join("trajectory.json"));
    }

    let t = Instant::now();
    let run_options = RunOptions {
        trajectory,
        duration_s: options.duration_s,
        ..Default::default()
    };
    let out = climb_sim::run_scene(&model, &scene, &run_options, &mut |t, total| {
        progress("simulating", t, total)
    })?;
    timings.simulation_s = t.elapsed().as_secs_f64();

    // Snapshots from the sampled states nearest each time.
    let t = Instant::now();
    let mut frames = Vec::new();
    let times = if options.no_frames {
        Vec::new()
    } else {
        snapshot_times(&scene, out.summary.sim_time_s)
    };
    if !times.is_empty() {
        let camera = climb_render::scene_camera(&scene.camera).map_err(|e| {
            PipelineError::Other(format!("{}: [camera]: {e}", scene.path.display()))
        })?;
        let mut renderer = climb_render::Renderer::new(&climb_render::RendererOptions::default())?;
        for (k, ts) in times.iter().enumerate() {
            progress("rendering", k as f64, times.len() as f64);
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
                wall: Some(climb_render::scene_wall(&scene)),
                robot: Some(climb_render::RobotView {
                    model: &model,
                    world_from_link: &state.world_from_links,
                }),
                floor: true,
                overlays,
            };
            let img = renderer.render(&frame)?;
            let png = climb_render::encode_png(&img)
                .map_err(|e| PipelineError::Other(format!("encoding a frame: {e}")))?;
            let name = format!("frames/frame_{k:04}_t{:07.3}s.png", state.t_s);
            write_atomic(&dir.join(&name), &png)?;
            frames.push(name);
        }
    }
    timings.rendering_s = t.elapsed().as_secs_f64();
    let video = (scene.outputs.video && !options.no_video)
        .then(|| {
            video::write_video(
                &scene,
                &model,
                &out.samples,
                &dir.join(video::VIDEO_FILE),
                progress,
            )
        })
        .transpose()?;

    // The climb's own summary.
    let top = top_row(&scene);
    let mut used: std::collections::BTreeSet<String> =
        scene.robot.start_holds.values().cloned().collect();
    let mut limb_moves = 0;
    for e in &out.events {
        if e.kind == "grip" && e.t_s > 0.0 {
            if let Some(h) = &e.hold {
                used.insert(h.clone());
            }
            limb_moves += 1;
        }
    }
    let mut holds_used: Vec<String> = used.into_iter().collect();
    holds_used.sort_by_key(|h| climb_scene::hold_number(h));
    let right = out.summary.final_grips.get("r_hand");
    let reached_top = !out.summary.fell && right.is_some_and(|h| top.contains(h));
    let mut summary = ClimbSummary {
        reached_top,
        route,
        holds_used,
        limb_moves,
        planned,
        holds_source,
        holds_seen,
        top_row: top,
        frames,
        timings,
        video,
    };

    let t = Instant::now();
    if scene.outputs.cog_plot {
        let trace = CogTrace {
            t_s: out.samples.iter().map(|s| s.t_s).collect(),
            cog_m: out.samples.iter().map(|s| s.cog.coords.into()).collect(),
        };
        let holds = scene.holds();
        let title = format!(
            "{}: centre of gravity",
            if scene.name.is_empty() {
                "scene"
            } else {
                &scene.name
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
            wall: &scene.wall,
            holds: &holds,
            highlight,
        };
        let png = climb_report::cog_plot_png(&trace, &ctx, &dir.join("cog.png"))?;
        write_atomic(&dir.join("cog.png"), &png)?;
    }
    write_atomic(&dir.join("trace.csv"), out.trace_csv.as_bytes())?;
    write_atomic(&dir.join("events.jsonl"), out.events_jsonl.as_bytes())?;
    summary.timings.writing_s = t.elapsed().as_secs_f64();
    summary.timings.total_s = started.elapsed().as_secs_f64();
    let full = FullSummary {
        sim: &out.summary,
        climb: &summary,
    };
    write_atomic(&dir.join("summary.json"), pretty(&full)?.as_bytes())?;
    Ok(Climb {
        run: out,
        summary,
        planned,
    })
}

/// Put the plan's motion in place: the start holds of its first configuration, and
/// `trajectory.json` from the whole-body generator or the dissertation's local planner.
fn motion_for_plan(
    model: &Model,
    scene: &mut Scene,
    plan: &LocalPlan,
    dir: &Path,
) -> Result<(), PipelineError> {
    match scene.planning.motion {
        climb_scene::Motion::WholeBody => {
            scene.robot.start_holds =
                plan.configs.first().cloned().ok_or_else(|| {
                    PipelineError::NoPlan("the plan has no configurations".into())
                })?;
            let traj = motion::whole_body_trajectory(model, scene, &plan.configs)?;
            write_atomic(&dir.join("trajectory.json"), pretty(&traj)?.as_bytes())
        }
        climb_scene::Motion::Paper => {
            start_from_plan(model, scene, plan)?;
            let traj = motion::consistent_paper_trajectory(model, scene, plan)?;
            write_atomic(&dir.join("trajectory.json"), pretty(&traj)?.as_bytes())
        }
    }
}

/// Start the simulation where the plan starts: its first stance's holds, root pose and joint
/// angles (the simulator's stance solver then only polishes the plan's 0.1 mm IK tolerance).
fn start_from_plan(
    model: &Model,
    scene: &mut Scene,
    plan: &LocalPlan,
) -> Result<(), PipelineError> {
    let first = plan
        .stances
        .first()
        .ok_or_else(|| PipelineError::NoPlan("the plan has no stances".into()))?;
    scene.robot.start_holds = first.holds.clone();
    scene.robot.base_position_m = Some(first.base_position_m);
    let [x, y, z, w] = first.base_quaternion_xyzw;
    let rot = climb_model::nalgebra::UnitQuaternion::from_quaternion(
        climb_model::nalgebra::Quaternion::new(w, x, y, z),
    );
    let (r, p, yaw) = rot.euler_angles();
    scene.robot.base_rpy_deg = [r.to_degrees(), p.to_degrees(), yaw.to_degrees()];
    scene.robot.joints_deg = model
        .dof_names()
        .iter()
        .zip(&first.q_rad)
        .map(|(n, q)| (n.to_string(), q.to_degrees()))
        .collect();
    Ok(())
}

/// `plan.json`: route, family groups, and the local planner's stances and trajectory.
fn write_plan(dir: &Path, route: &[String], plan: &LocalPlan) -> Result<(), PipelineError> {
    let json = serde_json::json!({
        "route": route,
        "family_groups": plan.configs,
        "start_holds": plan.configs.first().cloned().unwrap_or_else(BTreeMap::new),
        "stances": plan.stances,
        "trajectory": plan.trajectory,
    });
    write_atomic(&dir.join("plan.json"), pretty(&json)?.as_bytes())
}

/// Pretty JSON with a final newline.
fn pretty<T: Serialize>(v: &T) -> Result<String, PipelineError> {
    serde_json::to_string_pretty(v)
        .map(|s| s + "\n")
        .map_err(|e| PipelineError::Other(e.to_string()))
}
