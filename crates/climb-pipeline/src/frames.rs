//! Frames of a run: the sampled state at a time drawn off-screen (the snapshots
//! `frames/frame_NNNN_tTTT.TTTs.png`, the video's frames and `climb render`).

use crate::{ClimbOptions, EncodeError, PipelineError, Stage, write_atomic};
use climb_model::Model;
use climb_model::nalgebra::Isometry3;
use climb_render::{Frame, GripForce, Overlays, Pinhole};
use climb_robot::ClimbingRobot;
use climb_scene::trajectory::Trajectory;
use climb_scene::{SceneError, World};
use climb_sim::{RunRecord, SimModel, SimState};
use std::path::Path;

/// Most CoG path points drawn on a snapshot or video frame (each is an instance to
/// rasterise), so a video frame and the snapshot at the same time show the same path.
pub const PATH_POINTS: usize = 200;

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

/// The sample a frame at `t_s` shows: the first at or after it, or the last one. `samples`
/// must not be empty.
pub fn sample_index(samples: &[SimState], t_s: f64) -> usize {
    samples
        .partition_point(|s| s.t_s < t_s - 1e-9)
        .min(samples.len().saturating_sub(1))
}

/// The snapshots' overlays for sample `i`: the CoG and its path so far, thinned to at most
/// [`PATH_POINTS`] points.
pub fn overlays_at(samples: &[SimState], i: usize) -> Overlays {
    Overlays {
        cog_m: Some(samples[i].cog),
        cog_path_m: samples[..=i]
            .iter()
            .step_by((i / PATH_POINTS).max(1))
            .map(|s| s.cog)
            .collect(),
        ..Default::default()
    }
}

/// The grip forces of `sample` (the holds' pull on the robot) as arrows at their holds.
pub fn grip_forces(world: &World, sample: &SimState) -> Vec<GripForce> {
    sample
        .grips
        .iter()
        .filter(|g| g.active)
        .filter_map(|g| {
            let h = world.holds.get(g.hold.as_ref()?)?;
            Some(GripForce {
                at_m: h.world_m,
                force_n: g.force_n.into(),
            })
        })
        .collect()
}

/// A frame of `world` seen by `camera`: its wall and floor, the robot at `world_from_link`
/// (the model's link poses), and `overlays`.
pub fn robot_frame<'a>(
    world: &World,
    camera: &Pinhole,
    model: &'a Model,
    world_from_link: &'a [Isometry3<f64>],
    overlays: Overlays,
) -> Frame<'a> {
    Frame {
        camera: camera.clone(),
        wall: Some(climb_render::scene_wall(world)),
        robot: Some(climb_render::RobotView {
            model,
            world_from_link,
        }),
        floor: true,
        overlays,
    }
}

/// The frame of a run at `sample`: [`robot_frame`] at the sample's link poses.
pub fn frame_at<'a>(
    world: &World,
    camera: &Pinhole,
    model: &'a Model,
    sample: &'a SimState,
    overlays: Overlays,
) -> Frame<'a> {
    robot_frame(world, camera, model, &sample.world_from_links, overlays)
}

/// The scene's own run up to `t_s`, the state `climb render` draws: the robot at the scene's
/// start replaying `trajectory` (the scene's; a planned climb is not planned), no faults,
/// stopped early once `cancel` is set. At `t_s` = 0 it takes no step.
pub fn scene_run_to(
    world: &World,
    robot: &ClimbingRobot,
    trajectory: Option<&Trajectory>,
    t_s: f64,
    cancel: Option<climb_sim::CancelFlag>,
) -> Result<RunRecord, PipelineError> {
    let sim_model = SimModel::new(world, robot, Default::default())?.shared();
    let start = climb_robot::solve_start(robot, &world.start_request(robot.model())?)
        .map_err(|e| SceneError::robot(&world.scene_path, e))?;
    let trajectory = trajectory
        .map(|t| t.resolve(robot.model(), &world.holds))
        .transpose()?;
    let options = climb_sim::RunOptions {
        duration_s: Some(t_s),
        default_duration_s: world.sim.duration_s,
        trace_rate_hz: world.outputs.trace_rate_hz,
        cancel,
    };
    let run = climb_sim::run(
        &sim_model,
        &start,
        trajectory.as_ref(),
        &options,
        &world.name,
        &mut |_, _| {},
    )?;
    Ok(run)
}

/// The scene's `[camera]` as a pinhole camera.
pub fn scene_camera(world: &World) -> Result<Pinhole, PipelineError> {
    climb_render::scene_camera(&world.camera).map_err(|source| PipelineError::Camera {
        path: world.scene_path.clone(),
        source,
    })
}

/// Render the snapshots of a run into `DIR/frames/` (none with `options.no_frames`): the
/// sampled state nearest each of [`snapshot_times`] of a run of `duration_s`. Returns the
/// files, relative to `dir`.
pub(crate) fn write_snapshots(
    world: &World,
    model: &Model,
    samples: &[SimState],
    duration_s: f64,
    options: &ClimbOptions,
    dir: &Path,
    progress: &mut dyn FnMut(Stage, f64, f64),
) -> Result<Vec<String>, PipelineError> {
    let mut frames = Vec::new();
    let times = if options.no_frames {
        Vec::new()
    } else {
        snapshot_times(world, duration_s)
    };
    if times.is_empty() {
        return Ok(frames);
    }
    let camera = scene_camera(world)?;
    let mut renderer = climb_render::Renderer::new(&climb_render::RendererOptions::default())?;
    for (k, ts) in times.iter().enumerate() {
        progress(Stage::Rendering, k as f64, times.len() as f64);
        crate::output::check_cancel(options.cancel.as_ref(), *ts)?;
        let i = sample_index(samples, *ts);
        let state = &samples[i];
        let img = renderer.render(&frame_at(
            world,
            &camera,
            model,
            state,
            overlays_at(samples, i),
        ))?;
        let png = climb_render::encode_png(&img).map_err(EncodeError::Png)?;
        let name = format!("frames/frame_{k:04}_t{:07.3}s.png", state.t_s);
        write_atomic(&dir.join(&name), &png)?;
        frames.push(name);
    }
    Ok(frames)
}
