//! The Rerun recording of a run (`DIR/climb.rrd`, issue 15): the run's values — samples,
//! events, plan, world and the robot's visual meshes — logged with the Rerun SDK on the
//! timeline `sim_time` (simulated time, s) for `rerun DIR/climb.rrd` to play back.
//!
//! Entities (every name that holds a number carries its unit):
//!
//! | entity | what | when |
//! |---|---|---|
//! | `world` | view coordinates: right-handed, Z up | static |
//! | `world/wall/board` | the board, a box | static |
//! | `world/wall/holds/<id>` | each ring, a circle labelled with its id | static |
//! | `world/robot/<link>` | the link's pose (`Transform3D`) | every sample |
//! | `world/robot/<link>/visual_<k>` | its visuals in the link frame (meshes, boxes, cylinders, spheres, capsules) | static |
//! | `world/cog` | the centre of gravity, a point | every sample |
//! | `world/cog_path/<kkkk>` | the CoG's path, one strip per [`COG_PATH_SEGMENT_S`] of simulated time | at the segment's end |
//! | `world/grips/<limb>` | the hold's force on the robot, an arrow at the hold labelled in N (none while the limb is free) | every sample |
//! | `world/plan/route` | the planned right-hand route, a line through its holds | static |
//! | `world/plan/stance` | the holds of the planned stance, labelled `limb hold` | at each planned stance |
//! | `plan/stances` | the planned stances as text | at each planned stance |
//! | `events` | the simulator's events (grip, release, break, fall, …) as a text log | at each event |
//! | `joints/<joint>/{q_rad, setpoint_rad, qd_rad_s, tau_nm, torque_fraction}` | per-joint time series | every sample |
//! | `joints/max_torque_fraction` | the largest servo torque fraction | every sample |
//! | `grips/<limb>/{fx_n, fy_n, fz_n, force_n}` | grip force components and magnitude, N | every sample |
//! | `cog/{x_m, y_m, z_m}` | the CoG, m (full precision; `world/cog` is `f32`) | every sample |
//!
//! Meshes are logged once; per sample only transforms and values are sent, column-wise
//! (`send_columns`), so the pegboard climb's 3,860 samples cost a fraction of a second.
//! The file is written under a temporary name and renamed into place.

use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::{PipelineError, RerunError, RerunReport};
use climb_model::mesh::TriMesh;
use climb_model::nalgebra::{self, Isometry3, Translation3, Vector3};
use climb_model::{Model, Shape};
use climb_plan::Plan;
use climb_robot::Limb;
use climb_scene::World;
use climb_sim::{SimEvent, SimEventKind, SimState};
use re_sdk::log::TimeColumn;
use re_sdk::{RecordingStream, RecordingStreamBuilder};
use re_sdk_types::archetypes::{
    Arrows3D, Boxes3D, Capsules3D, Cylinders3D, Ellipsoids3D, LineStrips3D, Mesh3D, Points3D,
    Scalars, TextLog, Transform3D, ViewCoordinates,
};
use re_sdk_types::components::TextLogLevel;
use re_sdk_types::datatypes::Quaternion;

/// File name of the recording in a run's folder.
pub const RERUN_FILE: &str = "climb.rrd";
/// Application id of the recording (the viewer groups recordings by it).
pub const APPLICATION_ID: &str = "climb";
/// Name of the timeline: simulated time, s.
pub const TIMELINE: &str = "sim_time";
/// Simulated time covered by one piece of the CoG path, s: the path is logged in pieces so
/// that it grows with time at a cost linear in the samples (a growing strip logged every
/// sample would be quadratic); 0.5 s lags the CoG marker by at most half a second.
pub const COG_PATH_SEGMENT_S: f64 = 0.5;
/// Grip-force arrow length per newton, m/N: the renderer's (10 N draws 0.1 m).
pub const ARROW_M_PER_N: f64 = climb_render::frame::ARROW_M_PER_N;
/// Facets of a ring's circle.
const RING_SEGMENTS: usize = 24;
/// Radius of the CoG marker, m (the renderer's).
const COG_RADIUS_M: f32 = climb_render::frame::COG_MARKER_RADIUS_M as f32;
/// Radius of the CoG path's line, m (the renderer's).
const COG_PATH_RADIUS_M: f32 = climb_render::frame::COG_PATH_RADIUS_M as f32;
/// Radius of the route line and of the planned stance's hold markers, m.
const PLAN_RADIUS_M: f32 = 0.004;

/// The run's values the recording is made of.
pub struct RecordingInput<'a> {
    pub world: &'a World,
    pub model: &'a Model,
    pub samples: &'a [SimState],
    pub events: &'a [SimEvent],
    pub plan: Option<&'a Plan>,
}

fn err(path: &Path, source: impl Into<Box<dyn std::error::Error + Send + Sync>>) -> PipelineError {
    RerunError::Sdk {
        path: path.to_path_buf(),
        source: source.into(),
    }
    .into()
}

/// Write the recording of a run to `path` (atomically: a temporary file beside it, then a
/// rename).
pub fn write_recording(
    input: &RecordingInput<'_>,
    path: &Path,
) -> Result<RerunReport, PipelineError> {
    let started = Instant::now();
    let samples = input.samples;
    let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
        let path = path.to_path_buf();
        return Err(RerunError::NoSamples { path }.into());
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|source| PipelineError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp: PathBuf = path.with_file_name(format!(".{name}.tmp{}", std::process::id()));
    let scene_name = if input.world.name.is_empty() {
        "scene".to_string()
    } else {
        input.world.name.clone()
    };
    let rec = RecordingStreamBuilder::new(APPLICATION_ID)
        .recording_name(scene_name)
        // The recording is an output the user asked for: the `RERUN` environment variable
        // (which can switch SDK logging off) does not apply.
        .enabled(true)
        .save(&tmp)
        .map_err(|e| err(&tmp, e))?;
    let logged = log_all(&rec, input).map_err(|e| err(path, e));
    // Dropping the last handle flushes the batcher and joins the file writer, which writes
    // the footer: the file is complete once `rec` is gone.
    let flushed = rec.flush_blocking().map_err(|e| err(&tmp, e));
    drop(rec);
    if let Err(e) = logged.and(flushed) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    let bytes = std::fs::metadata(&tmp)
        .map_err(|source| PipelineError::Io {
            path: tmp.clone(),
            source,
        })?
        .len();
    std::fs::rename(&tmp, path).map_err(|source| PipelineError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(RerunReport {
        file: name,
        samples: samples.len(),
        t_start_s: first.t_s,
        t_end_s: last.t_s,
        bytes,
        wall_time_s: started.elapsed().as_secs_f64(),
    })
}

type LogResult = Result<(), Box<dyn std::error::Error + Send + Sync>>;

fn log_all(rec: &RecordingStream, input: &RecordingInput<'_>) -> LogResult {
    rec.log_static("world", &ViewCoordinates::RIGHT_HAND_Z_UP())?;
    log_wall(rec, input.world)?;
    log_robot_meshes(rec, input.model)?;
    let times = || TimeColumn::new_duration_secs(TIMELINE, input.samples.iter().map(|s| s.t_s));
    log_link_poses(rec, input.model, input.samples, &times)?;
    log_cog(rec, input.samples, &times)?;
    log_grips(rec, input.world, input.samples, &times)?;
    log_joints(rec, input.model, input.samples, &times)?;
    log_events(rec, input.events)?;
    if let Some(plan) = input.plan {
        // Stances past the run's end (a fall, `--duration`) are not logged: the time line
        // spans the run exactly.
        let t_end_s = input.samples.last().map_or(0.0, |s| s.t_s);
        log_plan(rec, input.world, plan, t_end_s)?;
    }
    Ok(())
}

fn f32x3(v: &Vector3<f64>) -> [f32; 3] {
    [v.x as f32, v.y as f32, v.z as f32]
}

/// A pose as a Rerun transform (translation and unit quaternion, `f32`).
fn transform(pose: &Isometry3<f64>) -> Transform3D {
    let q = pose.rotation.coords; // (i, j, k, w)
    Transform3D::from_translation_rotation(
        f32x3(&pose.translation.vector),
        Quaternion::from_xyzw([q.x as f32, q.y as f32, q.z as f32, q.w as f32]),
    )
}

/// sRGB 0–1 components to 8-bit RGBA.
fn rgba8(c: [f64; 4]) -> [u8; 4] {
    c.map(|v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
}

/// Linear RGB (the renderer's palette) to 8-bit sRGB.
fn srgb8(linear: [f32; 3]) -> [u8; 4] {
    let f = |c: f32| {
        let c = c.clamp(0.0, 1.0);
        let s = if c <= 0.003_130_8 {
            12.92 * c
        } else {
            1.055 * c.powf(1.0 / 2.4) - 0.055
        };
        (s * 255.0).round() as u8
    };
    [f(linear[0]), f(linear[1]), f(linear[2]), 255]
}

fn log_wall(rec: &RecordingStream, world: &World) -> LogResult {
    let w = &world.wall;
    // Each panel's board, turned about its hinge as the renderer draws it.
    let (mut centres, mut sizes, mut turns) = (Vec::new(), Vec::new(), Vec::new());
    for b in w.boards() {
        let pose = b.pose();
        let (c, q) = (pose.translation.vector, pose.rotation.coords); // q: (i, j, k, w)
        centres.push([c.x as f32, c.y as f32, c.z as f32]);
        sizes.push([b.size_m.x as f32, b.size_m.y as f32, b.size_m.z as f32]);
        turns.push(Quaternion::from_xyzw([
            q.x as f32, q.y as f32, q.z as f32, q.w as f32,
        ]));
    }
    let board = Boxes3D::from_centers_and_sizes(centres, sizes).with_quaternions(turns);
    rec.log_static(
        "world/wall/board",
        &board
            .with_colors([srgb8(climb_render::frame::BOARD_RGB)])
            .with_fill_mode(re_sdk_types::components::FillMode::Solid),
    )?;
    let ring_rgb = srgb8(climb_render::frame::RING_RGB);
    for h in world.holds.all() {
        // The ring lies level (axis z), as the renderer draws it.
        let c = h.world_m;
        let r = w.ring_radius_m;
        let circle: Vec<[f32; 3]> = (0..=RING_SEGMENTS)
            .map(|k| {
                let a = std::f64::consts::TAU * k as f64 / RING_SEGMENTS as f64;
                [
                    (c.x + r * a.cos()) as f32,
                    (c.y + r * a.sin()) as f32,
                    c.z as f32,
                ]
            })
            .collect();
        rec.log_static(
            format!("world/wall/holds/{}", h.id),
            &LineStrips3D::new([circle])
                .with_radii([w.wire_radius_m as f32])
                .with_colors([ring_rgb])
                .with_labels([h.id.as_str()]),
        )?;
    }
    Ok(())
}

/// Per-vertex normals: the area-weighted mean of the faces around each vertex.
fn vertex_normals(mesh: &TriMesh) -> Vec<[f32; 3]> {
    let mut n = vec![nalgebra::Vector3::<f32>::zeros(); mesh.vertices.len()];
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
        let face = (b - a).cross(&(c - a));
        for i in t {
            n[*i as usize] += face;
        }
    }
    n.into_iter()
        .map(|v| {
            let v = v.try_normalize(1e-12).unwrap_or(nalgebra::Vector3::z());
            [v.x, v.y, v.z]
        })
        .collect()
}

fn mesh3d(mesh: &TriMesh, scale: &Vector3<f64>) -> Mesh3D {
    let s = scale.cast::<f32>();
    let positions: Vec<[f32; 3]> = mesh
        .vertices
        .iter()
        .map(|p| [p.x * s.x, p.y * s.y, p.z * s.z])
        .collect();
    let scaled = TriMesh {
        vertices: positions.iter().map(|p| (*p).into()).collect(),
        triangles: mesh.triangles.clone(),
    };
    Mesh3D::new(positions)
        .with_triangle_indices(mesh.triangles.iter().copied())
        .with_vertex_normals(vertex_normals(&scaled))
}

/// Every link's visuals, in the link frame, under `world/robot/<link>/visual_<k>`.
fn log_robot_meshes(rec: &RecordingStream, model: &Model) -> LogResult {
    let default_rgb = srgb8(climb_render::frame::DEFAULT_LINK_RGB);
    for link in &model.links {
        for (k, g) in link.visuals.iter().enumerate() {
            let entity = format!("world/robot/{}/visual_{k}", link.name);
            let color = g.rgba.map(rgba8).unwrap_or(default_rgb);
            let mut pose = g.link_from_geometry;
            match &g.shape {
                Shape::Mesh { path, scale, .. } => {
                    let mesh = TriMesh::read(path)?;
                    rec.log_static(
                        entity.as_str(),
                        &mesh3d(&mesh, scale).with_albedo_factor(color),
                    )?;
                }
                Shape::Box { size_m } => {
                    let mut mesh = TriMesh {
                        vertices: Vec::new(),
                        triangles: Vec::new(),
                    };
                    climb_model::mesh::push_box([0.0; 3], (*size_m).into(), &mut mesh);
                    rec.log_static(
                        entity.as_str(),
                        &mesh3d(&mesh, &Vector3::repeat(1.0)).with_albedo_factor(color),
                    )?;
                }
                Shape::Cylinder { radius_m, length_m } => rec.log_static(
                    entity.as_str(),
                    &Cylinders3D::from_lengths_and_radii([*length_m as f32], [*radius_m as f32])
                        .with_colors([color])
                        .with_fill_mode(re_sdk_types::components::FillMode::Solid),
                )?,
                Shape::Sphere { radius_m } => rec.log_static(
                    entity.as_str(),
                    &Ellipsoids3D::from_radii([*radius_m as f32])
                        .with_colors([color])
                        .with_fill_mode(re_sdk_types::components::FillMode::Solid),
                )?,
                Shape::Capsule { radius_m, length_m } => {
                    // Rerun's capsule starts at the origin; the model's is centred.
                    pose *= Translation3::new(0.0, 0.0, -0.5 * length_m);
                    rec.log_static(
                        entity.as_str(),
                        &Capsules3D::from_lengths_and_radii([*length_m as f32], [*radius_m as f32])
                            .with_colors([color]),
                    )?
                }
            }
            rec.log_static(entity.as_str(), &transform(&pose))?;
        }
    }
    Ok(())
}

/// Each link's pose at every sample: `world/robot/<link>`.
fn log_link_poses(
    rec: &RecordingStream,
    model: &Model,
    samples: &[SimState],
    times: &dyn Fn() -> TimeColumn,
) -> LogResult {
    for (i, link) in model.links.iter().enumerate() {
        let mut translations = Vec::with_capacity(samples.len());
        let mut quaternions = Vec::with_capacity(samples.len());
        for s in samples {
            let pose = s.world_from_links.get(i).ok_or_else(|| {
                format!(
                    "sample at t = {} s has no pose of link `{}`",
                    s.t_s, link.name
                )
            })?;
            let q = pose.rotation.coords;
            translations.push(f32x3(&pose.translation.vector));
            quaternions.push(Quaternion::from_xyzw([
                q.x as f32, q.y as f32, q.z as f32, q.w as f32,
            ]));
        }
        rec.send_columns(
            format!("world/robot/{}", link.name),
            [times()],
            Transform3D::update_fields()
                .with_many_translation(translations)
                .with_many_quaternion(quaternions)
                .columns_of_unit_batches()?,
        )?;
    }
    Ok(())
}

/// Scalars of one series at every sample.
fn send_series(
    rec: &RecordingStream,
    entity: String,
    values: impl IntoIterator<Item = f64>,
    times: &dyn Fn() -> TimeColumn,
) -> LogResult {
    rec.send_columns(
        entity,
        [times()],
        Scalars::new(values).columns_of_unit_batches()?,
    )?;
    Ok(())
}

fn log_cog(
    rec: &RecordingStream,
    samples: &[SimState],
    times: &dyn Fn() -> TimeColumn,
) -> LogResult {
    let cog_rgb = srgb8(climb_render::frame::COG_RGB);
    rec.log_static(
        "world/cog",
        &Points3D::update_fields()
            .with_radii([COG_RADIUS_M])
            .with_colors([cog_rgb]),
    )?;
    rec.send_columns(
        "world/cog",
        [times()],
        Points3D::update_fields()
            .with_positions(samples.iter().map(|s| f32x3(&s.cog.coords)))
            .columns_of_unit_batches()?,
    )?;
    send_series(
        rec,
        "cog/x_m".into(),
        samples.iter().map(|s| s.cog.x),
        times,
    )?;
    send_series(
        rec,
        "cog/y_m".into(),
        samples.iter().map(|s| s.cog.y),
        times,
    )?;
    send_series(
        rec,
        "cog/z_m".into(),
        samples.iter().map(|s| s.cog.z),
        times,
    )?;

    // The path, in pieces of COG_PATH_SEGMENT_S, each logged at its last sample's time and
    // starting at the previous piece's last point (so the pieces join).
    let path_rgb = srgb8(climb_render::frame::COG_PATH_RGB);
    let t0 = samples.first().map_or(0.0, |s| s.t_s);
    let mut start = 0;
    let mut piece = 0;
    while start + 1 < samples.len() {
        let t_end = t0 + (piece + 1) as f64 * COG_PATH_SEGMENT_S;
        let end = samples[start + 1..]
            .iter()
            .position(|s| s.t_s > t_end + 1e-9)
            .map_or(samples.len() - 1, |k| start + k);
        let end = end.max(start + 1);
        let strip: Vec<[f32; 3]> = samples[start..=end]
            .iter()
            .map(|s| f32x3(&s.cog.coords))
            .collect();
        rec.set_duration_secs(TIMELINE, samples[end].t_s);
        rec.log(
            format!("world/cog_path/{piece:04}"),
            &LineStrips3D::new([strip])
                .with_radii([COG_PATH_RADIUS_M])
                .with_colors([path_rgb]),
        )?;
        start = end;
        piece += 1;
    }
    Ok(())
}

fn log_grips(
    rec: &RecordingStream,
    world: &World,
    samples: &[SimState],
    times: &dyn Fn() -> TimeColumn,
) -> LogResult {
    let arrow_rgb = srgb8(climb_render::frame::ARROW_RGB);
    for limb in Limb::ALL {
        let k = limb.index();
        let name = limb.label();
        // Arrows at the hold, one per sample while the limb grips (none while it is free).
        let mut lengths = Vec::with_capacity(samples.len());
        let (mut origins, mut vectors, mut labels) = (Vec::new(), Vec::new(), Vec::new());
        for s in samples {
            let g = &s.grips[k];
            let at = g
                .hold
                .as_deref()
                .filter(|_| g.active)
                .and_then(|h| world.holds.get(h));
            match at {
                Some(h) => {
                    let f = Vector3::from(g.force_n);
                    origins.push(f32x3(&h.world_m.coords));
                    vectors.push(f32x3(&(f * ARROW_M_PER_N)));
                    labels.push(format!("{:.1} N", f.norm()));
                    lengths.push(1);
                }
                None => lengths.push(0),
            }
        }
        let entity = format!("world/grips/{name}");
        rec.log_static(
            entity.as_str(),
            &Arrows3D::update_fields().with_colors([arrow_rgb]),
        )?;
        rec.send_columns(
            entity.as_str(),
            [times()],
            Arrows3D::update_fields()
                .with_origins(origins)
                .with_vectors(vectors)
                .with_labels(labels)
                .columns(lengths)?,
        )?;
        let f = |c: usize| samples.iter().map(move |s| s.grips[k].force_n[c]);
        send_series(rec, format!("grips/{name}/fx_n"), f(0), times)?;
        send_series(rec, format!("grips/{name}/fy_n"), f(1), times)?;
        send_series(rec, format!("grips/{name}/fz_n"), f(2), times)?;
        send_series(
            rec,
            format!("grips/{name}/force_n"),
            samples
                .iter()
                .map(|s| Vector3::from(s.grips[k].force_n).norm()),
            times,
        )?;
    }
    Ok(())
}

fn log_joints(
    rec: &RecordingStream,
    model: &Model,
    samples: &[SimState],
    times: &dyn Fn() -> TimeColumn,
) -> LogResult {
    for (d, joint) in model.dof_names().iter().enumerate() {
        let series = |get: fn(&SimState) -> &Vec<f64>| {
            samples
                .iter()
                .map(move |s| get(s).get(d).copied().unwrap_or(f64::NAN))
        };
        send_series(
            rec,
            format!("joints/{joint}/q_rad"),
            series(|s| &s.q),
            times,
        )?;
        send_series(
            rec,
            format!("joints/{joint}/setpoint_rad"),
            series(|s| &s.setpoints),
            times,
        )?;
        send_series(
            rec,
            format!("joints/{joint}/qd_rad_s"),
            series(|s| &s.qd),
            times,
        )?;
        send_series(
            rec,
            format!("joints/{joint}/tau_nm"),
            series(|s| &s.torques_nm),
            times,
        )?;
        send_series(
            rec,
            format!("joints/{joint}/torque_fraction"),
            series(|s| &s.torque_fraction),
            times,
        )?;
    }
    send_series(
        rec,
        "joints/max_torque_fraction".into(),
        samples
            .iter()
            .map(|s| s.torque_fraction.iter().copied().fold(0.0, f64::max)),
        times,
    )
}

fn event_kind(k: SimEventKind) -> &'static str {
    match k {
        SimEventKind::Grip => "grip",
        SimEventKind::GripMissed => "grip_missed",
        SimEventKind::Release => "release",
        SimEventKind::Break => "break",
        SimEventKind::Fall => "fall",
        SimEventKind::Replan => "replan",
        SimEventKind::Correction => "correction",
    }
}

fn log_events(rec: &RecordingStream, events: &[SimEvent]) -> LogResult {
    for e in events {
        let level = match e.kind {
            SimEventKind::Fall => TextLogLevel::ERROR,
            SimEventKind::Break | SimEventKind::GripMissed => TextLogLevel::WARN,
            _ => TextLogLevel::INFO,
        };
        let mut text = event_kind(e.kind).to_string();
        if let Some(l) = e.limb {
            text.push_str(&format!(" {l}"));
        }
        if let Some(h) = &e.hold {
            text.push_str(&format!(" {h}"));
        }
        if let Some(d) = &e.detail {
            text.push_str(&format!(" ({d})"));
        }
        rec.set_duration_secs(TIMELINE, e.t_s);
        rec.log("events", &TextLog::new(text).with_level(level))?;
    }
    Ok(())
}

/// One planned stance: when it is reached, its holds by limb, and a description.
struct StanceView {
    t_s: f64,
    holds: Vec<(String, String)>,
    text: String,
}

impl StanceView {
    /// The stance reached at `t_s` on `holds` (limb name, hold); `text` makes its description
    /// from the holds' ([`describe`]).
    fn new<'a>(
        t_s: f64,
        holds: impl Iterator<Item = (&'a Limb, &'a str)>,
        text: impl FnOnce(&str) -> String,
    ) -> StanceView {
        let holds: Vec<(String, String)> = holds.map(|(l, h)| (l.label(), h.to_string())).collect();
        let text = text(&describe(&holds));
        StanceView { t_s, holds, text }
    }
}

fn stances(plan: &Plan) -> Vec<StanceView> {
    if let Some(c) = plan.contact.as_ref().filter(|c| !c.stances.is_empty()) {
        return c
            .stances
            .iter()
            .enumerate()
            .map(|(k, s)| {
                let holds = s.holds.iter().map(|(l, h)| (l, h.as_str()));
                StanceView::new(s.t_s, holds, |holds| {
                    format!(
                        "stance {k}: {holds} (static torque ratio {:.2})",
                        s.torque_ratio
                    )
                })
            })
            .collect();
    }
    plan.stances
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let phase = serde_json::to_value(s.phase)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_else(|| format!("{:?}", s.phase));
            let free = s.free_limb.map_or(String::new(), |l| format!(", {l} free"));
            let holds = s.holds.iter().map(|(l, h)| (l, h.as_str()));
            StanceView::new(s.t_s, holds, |holds| {
                format!(
                    "stance {k} ({phase}, {} contacts{free}): {holds}",
                    s.contacts
                )
            })
        })
        .collect()
}

fn describe(holds: &[(String, String)]) -> String {
    holds
        .iter()
        .map(|(l, h)| format!("{l} {h}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn log_plan(rec: &RecordingStream, world: &World, plan: &Plan, t_end_s: f64) -> LogResult {
    let plan_rgb: [u8; 4] = [80, 140, 255, 255];
    let route: Vec<[f32; 3]> = plan
        .route
        .iter()
        .filter_map(|h| world.holds.get(h))
        .map(|h| f32x3(&h.world_m.coords))
        .collect();
    if !route.is_empty() {
        rec.log_static(
            "world/plan/route",
            &LineStrips3D::new([route])
                .with_radii([PLAN_RADIUS_M])
                .with_colors([plan_rgb])
                .with_labels([format!("route {}", plan.route.join(" → "))]),
        )?;
    }
    for s in stances(plan)
        .into_iter()
        .filter(|s| s.t_s <= t_end_s + 1e-9)
    {
        let (positions, labels): (Vec<[f32; 3]>, Vec<String>) = s
            .holds
            .iter()
            .filter_map(|(l, h)| {
                world
                    .holds
                    .get(h)
                    .map(|w| (f32x3(&w.world_m.coords), format!("{l} {h}")))
            })
            .unzip();
        rec.set_duration_secs(TIMELINE, s.t_s);
        rec.log(
            "world/plan/stance",
            &Points3D::new(positions)
                .with_labels(labels)
                .with_radii([2.0 * PLAN_RADIUS_M])
                .with_colors([plan_rgb]),
        )?;
        rec.log("plan/stances", &TextLog::new(s.text))?;
    }
    Ok(())
}
