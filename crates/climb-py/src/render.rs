//! Rendering (climb-render): a frame as an (H, W, 3) uint8 array and the simulated Kinect's
//! depth image as an (H, W) uint16 array. The GIL is released while the GPU (or Mesa's CPU
//! driver) works.

use crate::convert::{self, to_py_value};
use crate::errors::{PyResultExt, RenderError, value_error};
use crate::scene::{PyRobotState, scene_start, world_arg};
use crate::sim::PyState;
use climb_render::{
    BackendPreference, Frame, GripForce, KinectCamera, Overlays, Renderer, RendererOptions,
    RobotView,
};
use nalgebra::{Isometry3, Point3};
use numpy::ndarray::{Array2, Array3};
use numpy::{IntoPyArray, PyArray2, PyArray3};
use pyo3::prelude::*;

/// Frames and the Kinect render through wgpu: keep Mesa's device-select layer quiet, as the CLI
/// does (set once, before the renderer's threads exist; an explicit setting is kept).
fn quiet_device_select() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        if std::env::var_os("NODEVICE_SELECT").is_none() {
            // SAFETY: the first render call of the process, before the renderer starts threads;
            // Python code reading the environment concurrently would need another native
            // thread doing so at this instant, which the GIL-holding caller excludes.
            unsafe { std::env::set_var("NODEVICE_SELECT", "1") };
        }
    });
}

fn backend(name: &str) -> PyResult<BackendPreference> {
    name.parse::<BackendPreference>()
        .map_err(|e| value_error(format!("`backend`: {e}")))
}

/// What to draw of the robot: link poses, CoG and grip forces.
struct Drawn {
    links: Vec<Isometry3<f64>>,
    cog: Point3<f64>,
    forces: Vec<GripForce>,
}

/// Render a frame of a world with the scene's ``[camera]`` (or ``width_px`` × ``height_px``):
/// the robot at ``state`` (a ``State`` from the simulator, a ``RobotState``, or ``None`` for the
/// scene's start), optionally with its centre of gravity (``cog``) and grip forces
/// (``forces``, a ``State`` only). Returns an (H, W, 3) uint8 RGB array.
#[pyfunction]
#[pyo3(signature = (world, state = None, width_px = None, height_px = None, cog = false, forces = false, msaa = 4, shadows = true, backend = "auto"))]
#[allow(clippy::too_many_arguments)]
pub fn render_frame<'py>(
    py: Python<'py>,
    world: &Bound<'py, PyAny>,
    state: Option<&Bound<'py, PyAny>>,
    width_px: Option<u32>,
    height_px: Option<u32>,
    cog: bool,
    forces: bool,
    msaa: u32,
    shadows: bool,
    backend: &str,
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    quiet_device_select();
    let w = world_arg(world)?;
    let backend = self::backend(backend)?;
    if !(1..=4).contains(&msaa) {
        return Err(value_error(format!("`msaa` = {msaa}: use 1 or 4")));
    }
    for (name, v) in [("width_px", width_px), ("height_px", height_px)] {
        if v == Some(0) {
            return Err(value_error(format!(
                "`{name}` = 0: must be at least 1 pixel"
            )));
        }
    }
    let robot = py.detach(|| climb_pipeline::load_robot(&w).py_err())?;
    let model = robot.model();
    let drawn = drawn(py, &w, &robot, state)?;
    let mut cam = w.camera.clone();
    cam.width_px = width_px.unwrap_or(cam.width_px);
    cam.height_px = height_px.unwrap_or(cam.height_px);
    let camera = climb_render::scene_camera(&cam).py_err()?;
    let overlays = Overlays {
        cog_m: cog.then_some(drawn.cog),
        grip_forces: if forces { drawn.forces } else { Vec::new() },
        ..Default::default()
    };
    let img = py.detach(|| {
        let frame = climb_pipeline::frames::robot_frame(&w, &camera, model, &drawn.links, overlays);
        let mut renderer = Renderer::new(&RendererOptions {
            backend,
            msaa_samples: msaa,
            shadows,
            ..Default::default()
        })?;
        renderer.render(&frame)
    });
    let img = img.py_err()?;
    let (wd, ht) = (img.width() as usize, img.height() as usize);
    let rgb: Vec<u8> = img
        .pixels()
        .flat_map(|p| [p.0[0], p.0[1], p.0[2]])
        .collect();
    let arr = Array3::from_shape_vec((ht, wd, 3), rgb)
        .map_err(|e| RenderError::new_err(format!("cannot read the rendered image back: {e}")))?;
    Ok(arr.into_pyarray(py))
}

/// What ``render_frame`` draws of the robot at ``state``: a simulator ``State`` as it is (its
/// grip forces too), a ``RobotState`` or the scene's start through forward kinematics.
fn drawn(
    py: Python<'_>,
    w: &climb_scene::World,
    robot: &climb_robot::ClimbingRobot,
    state: Option<&Bound<'_, PyAny>>,
) -> PyResult<Drawn> {
    let model = robot.model();
    if let Some(s) = state
        && let Ok(st) = s.cast::<PyState>()
    {
        let st = st.get();
        if st.s.world_from_links.len() != model.links.len() {
            return Err(value_error(format!(
                "`state`: {} link poses, the world's robot has {} links",
                st.s.world_from_links.len(),
                model.links.len()
            )));
        }
        return Ok(Drawn {
            links: st.s.world_from_links.clone(),
            cog: st.s.cog,
            forces: climb_pipeline::frames::grip_forces(w, &st.s),
        });
    }
    let rs = match state {
        Some(s) => s
            .cast::<PyRobotState>()
            .map_err(|_| {
                value_error(format!(
                    "`state`: expected a climb.State, a climb.RobotState or None, got {}",
                    convert::short_repr(s)
                ))
            })?
            .get()
            .state
            .clone(),
        None => py.detach(|| scene_start(w, robot)).py_err()?,
    };
    if rs.q.len() != model.dof() {
        return Err(value_error(format!(
            "`state`: q_rad has {} values, the robot has {} movable joints",
            rs.q.len(),
            model.dof()
        )));
    }
    let links = model.link_poses(&rs.world_from_root, &rs.q).py_err()?;
    let cog = model.center_of_mass_from_poses(&links).py_err()?;
    Ok(Drawn {
        links,
        cog,
        forces: Vec::new(),
    })
}

/// The simulated Kinect's depth image of the world (``climb depth``): 640 × 480 readings in
/// mm (0 = none), mirrored left–right as the Kinect delivers it unless ``mirror=False``;
/// ``with_robot`` draws the robot at the scene's start. Returns ``(depth_mm, info)``: an
/// (H, W) uint16 array and a dict with the board's corner pixels (``corners_px``: a, b, c, d),
/// ``side_mm`` and the intrinsics, the input of ``detect_holds``.
#[pyfunction]
#[pyo3(signature = (world, with_robot = false, mirror = true, backend = "auto"))]
pub fn render_depth<'py>(
    py: Python<'py>,
    world: &Bound<'py, PyAny>,
    with_robot: bool,
    mirror: bool,
    backend: &str,
) -> PyResult<(Bound<'py, PyArray2<u16>>, Bound<'py, PyAny>)> {
    quiet_device_select();
    let w = world_arg(world)?;
    let backend = self::backend(backend)?;
    let mut kinect = KinectCamera::from_scene(&w.camera).py_err()?;
    kinect.mirror_x = mirror;
    let info = kinect.info(&w.wall).ok_or_else(|| {
        RenderError::new_err(format!(
            "{}: [camera] the Kinect at {:?} has a board corner behind it; put `kinect_eye_m` on the climber's side (y < 0) looking at the wall",
            w.scene_path.display(),
            w.camera.kinect_eye_m
        ))
    })?;
    let img = py.detach(|| kinect_image(&w, &kinect, with_robot, backend).py_err())?;
    let arr = Array2::from_shape_vec((img.height as usize, img.width as usize), img.depth_mm)
        .map_err(|e| RenderError::new_err(format!("cannot read the depth image back: {e}")))?;
    Ok((arr.into_pyarray(py), to_py_value(py, &info)?))
}

/// The simulated Kinect's image of a world (the pipeline's error type: every stage can fail).
#[allow(clippy::result_large_err)]
fn kinect_image(
    w: &climb_scene::World,
    kinect: &KinectCamera,
    with_robot: bool,
    backend: BackendPreference,
) -> Result<climb_render::DepthImage, climb_pipeline::PipelineError> {
    let robot_links = if with_robot {
        let robot = climb_pipeline::load_robot(w)?;
        let start = scene_start(w, &robot)?;
        let links = robot.model().link_poses(&start.world_from_root, &start.q)?;
        Some((robot, links))
    } else {
        None
    };
    let frame = Frame {
        camera: kinect.pinhole.clone(),
        wall: Some(climb_render::scene_wall(w)),
        robot: robot_links.as_ref().map(|(r, l)| RobotView {
            model: r.model(),
            world_from_link: l,
        }),
        floor: true,
        overlays: Overlays::default(),
    };
    let mut renderer = Renderer::new(&RendererOptions {
        backend,
        ..Default::default()
    })?;
    Ok(renderer.depth_image(&frame, kinect)?)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(render_frame, m)?)?;
    m.add_function(wrap_pyfunction!(render_depth, m)?)?;
    Ok(())
}
