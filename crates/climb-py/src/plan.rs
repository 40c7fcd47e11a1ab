//! Planning (climb-plan): the four-limb statics of §5.2, hold detection in a depth image
//! (§6.3) and the climb planner (`climb plan`), returning a `climb.Plan`.

use crate::convert::{self, f64_array, f64_vec, to_py_value};
use crate::errors::{NoPlan, PyResultExt, value_error};
use crate::scene::{PyRobotState, PyTrajectory, world_arg};
use climb_plan::detect::{Corners, DepthImage, DetectOptions, Method};
use climb_plan::statics::PlanarLimb;
use climb_scene::Equilibrium;
use numpy::{PyArrayDyn, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use std::path::PathBuf;

/// A planned climb: the route, the stances, the start state and the motion to replay
/// (``plan.json``'s content).
#[pyclass(name = "Plan", module = "climb", frozen)]
pub struct PyPlan {
    pub plan: climb_plan::Plan,
    pub names: Vec<String>,
    /// The robot's names for its limbs (those of its dicts and ``plan.json``).
    pub limbs: climb_robot::LimbNames,
}

#[pymethods]
impl PyPlan {
    /// ``contact`` or ``rhsa``.
    #[getter]
    fn planner(&self) -> String {
        serde_json::to_value(self.plan.planner)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default()
    }

    /// The right hand's holds, in order.
    #[getter]
    fn route(&self) -> Vec<String> {
        self.plan.route.clone()
    }

    /// The configurations walked (holds by limb), one per limb move plus the start.
    #[getter]
    fn stances<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.limbs
            .within(|| to_py_value(py, &self.plan.family_groups))
    }

    /// Number of limb moves.
    #[getter]
    fn limb_moves(&self) -> usize {
        self.plan.family_groups.len().saturating_sub(1)
    }

    /// Where the robot starts.
    #[getter]
    fn start(&self) -> PyRobotState {
        PyRobotState {
            state: self.plan.start.clone(),
            joint_names: self.names.clone(),
            limbs: self.limbs.clone(),
        }
    }

    /// The motion the simulator replays (``trajectory.json``).
    #[getter]
    fn trajectory(&self) -> PyTrajectory {
        PyTrajectory {
            traj: self.plan.trajectory.clone(),
            limbs: self.limbs.clone(),
        }
    }

    /// The whole plan as a dict: ``plan.json``'s keys and values.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.limbs.within(|| to_py_value(py, &self.plan))
    }

    /// ``plan.json``'s text.
    fn to_json(&self) -> PyResult<String> {
        let _names = self.limbs.scope();
        climb_pipeline::output::plan_json(&self.plan).py_err()
    }

    fn __repr__(&self) -> String {
        format!(
            "<climb.Plan {} route {} ({} limb moves, trajectory to {:.2} s)>",
            self.planner(),
            self.plan.route.join(" → "),
            self.limb_moves(),
            self.plan.trajectory.end_time()
        )
    }
}

/// An equilibrium test by name.
pub fn equilibrium(name: Option<&str>) -> PyResult<Option<Equilibrium>> {
    match name {
        None => Ok(None),
        Some("paper") => Ok(Some(Equilibrium::Paper)),
        Some("spatial") => Ok(Some(Equilibrium::Spatial)),
        Some(other) => Err(value_error(format!(
            "`equilibrium` = {other:?}: use \"paper\" or \"spatial\""
        ))),
    }
}

/// Plan the climb of a world with its ``planning.planner`` (``climb plan``): raises
/// ``climb.NoPlan`` when the wall has no route or stance sequence. ``equilibrium``:
/// ``"paper"`` or ``"spatial"`` (default: the scene's). The GIL is released.
#[pyfunction]
#[pyo3(signature = (world, equilibrium = None))]
pub fn plan(
    py: Python<'_>,
    world: &Bound<'_, PyAny>,
    equilibrium: Option<&str>,
) -> PyResult<PyPlan> {
    let w = world_arg(world)?;
    let test = self::equilibrium(equilibrium)?.unwrap_or(w.planning.equilibrium);
    py.detach(|| {
        let robot = climb_pipeline::load_robot(&w).py_err()?;
        let names = robot
            .model()
            .dof_names()
            .iter()
            .map(|s| s.to_string())
            .collect();
        match climb_plan::plan(&w, &robot, test).py_err()? {
            Ok(plan) => Ok(PyPlan {
                plan,
                names,
                limbs: w.description.limb_names(),
            }),
            Err(no) => Err(NoPlan::new_err(no.0)),
        }
    })
}

/// The four-limb statics of §5.2 (``climb statics``): hold positions ``holds_m`` (n, 2) in
/// the wall plane (x right, y up, m), force directions ``phi_rad`` (n,), weight ``mg_n``,
/// free vector ``w`` (n,; default zeros) and reach radii ``reach_m`` (a number or (n,)).
/// Returns the solution as a dict (``forces_n``, ``equilibrium_x_m``, ``segment_y_m``, …).
#[pyfunction]
#[pyo3(signature = (holds_m, phi_rad, mg_n, reach_m, w = None))]
pub fn statics<'py>(
    py: Python<'py>,
    holds_m: &Bound<'py, PyAny>,
    phi_rad: &Bound<'py, PyAny>,
    mg_n: f64,
    reach_m: &Bound<'py, PyAny>,
    w: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let (shape, xy) = f64_array(holds_m, "holds_m")?;
    if shape.len() != 2 || shape[1] != 2 {
        return Err(value_error(format!(
            "`holds_m`: expected shape (n, 2), got {shape:?}"
        )));
    }
    let n = shape[0];
    let phi = f64_vec(phi_rad, "phi_rad", Some(n))?;
    let reach = match reach_m.extract::<f64>() {
        Ok(r) => vec![r; n],
        Err(_) => f64_vec(reach_m, "reach_m", Some(n))?,
    };
    let wv = match w {
        Some(w) => f64_vec(w, "w", Some(n))?,
        None => vec![0.0; n],
    };
    if !mg_n.is_finite() {
        return Err(value_error(format!("`mg_n` = {mg_n}: not finite")));
    }
    let limbs: Vec<PlanarLimb> = (0..n)
        .map(|k| PlanarLimb {
            name: format!("P{}", k + 1),
            x_m: xy[2 * k],
            y_m: xy[2 * k + 1],
            phi_rad: phi[k],
            reach_m: reach[k],
        })
        .collect();
    let sol = climb_plan::statics::solve(&limbs, mg_n, &wv).py_err()?;
    to_py_value(py, &sol)
}

/// ``climb statics FILE.toml``: read a statics problem file and solve it (a dict).
#[pyfunction]
pub fn statics_file<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyAny>> {
    let p = climb_plan::statics::StaticsProblem::from_file(&path).py_err()?;
    let sol = p.solve().py_err()?;
    to_py_value(py, &sol)
}

/// Ring holds in a Kinect depth image (§6.3, ``climb detect``): ``depth_mm`` a (H, W)
/// uint16 array (0 = no reading), ``corners_px`` the board's corners A, B, C, D as (4, 2)
/// pixels (x, y), ``width_mm`` the side AB (``height_mm``: AC, default the same),
/// ``method`` ``"components"`` or ``"cells"``, ``snap_pitch_mm`` rounds to a hole grid.
/// Returns a list of dicts (``id``, ``x_mm``, ``y_mm``, ``pixel``, ``depth_mm``, ``pixels``),
/// numbered by distance from A.
#[pyfunction]
#[pyo3(signature = (depth_mm, corners_px, width_mm = 910.0, height_mm = None, method = "components", snap_pitch_mm = None))]
pub fn detect_holds<'py>(
    py: Python<'py>,
    depth_mm: &Bound<'py, PyAny>,
    corners_px: &Bound<'py, PyAny>,
    width_mm: f64,
    height_mm: Option<f64>,
    method: &str,
    snap_pitch_mm: Option<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let arr = depth_mm.cast::<PyUntypedArray>().map_err(|_| {
        value_error(format!(
            "`depth_mm`: expected a numpy uint16 array of shape (H, W), got {}",
            convert::short_repr(depth_mm)
        ))
    })?;
    let shape = arr.shape().to_vec();
    let typed = depth_mm.cast::<PyArrayDyn<u16>>().map_err(|_| {
        value_error(format!(
            "`depth_mm`: expected dtype uint16, got {} with shape {shape:?}",
            arr.dtype().str().map(|s| s.to_string()).unwrap_or_default()
        ))
    })?;
    if shape.len() != 2 || shape[0] == 0 || shape[1] == 0 {
        return Err(value_error(format!(
            "`depth_mm`: expected shape (H, W), got {shape:?}"
        )));
    }
    let (height, width) = (
        u32::try_from(shape[0]).map_err(|_| value_error("`depth_mm`: too many rows"))?,
        u32::try_from(shape[1]).map_err(|_| value_error("`depth_mm`: too many columns"))?,
    );
    let img = DepthImage {
        width,
        height,
        depth_mm: typed.readonly().as_array().iter().copied().collect(),
    };
    let (cs, c) = f64_array(corners_px, "corners_px")?;
    if cs != [4, 2] {
        return Err(value_error(format!(
            "`corners_px`: expected shape (4, 2) (corners A, B, C, D), got {cs:?}"
        )));
    }
    let corners = Corners {
        a: [c[0], c[1]],
        b: [c[2], c[3]],
        c: [c[4], c[5]],
        d: [c[6], c[7]],
    };
    let mut opt = DetectOptions::new(width_mm);
    opt.height_mm = height_mm.unwrap_or(width_mm);
    opt.method = match method {
        "components" => Method::Components,
        "cells" => Method::Cells,
        other => {
            return Err(value_error(format!(
                "`method` = {other:?}: use \"components\" or \"cells\""
            )));
        }
    };
    opt.snap_pitch_mm = snap_pitch_mm;
    let found = py
        .detach(|| climb_plan::detect::detect(&img, &corners, &opt))
        .py_err()?;
    to_py_value(py, &found.holds)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyPlan>()?;
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(statics, m)?)?;
    m.add_function(wrap_pyfunction!(statics_file, m)?)?;
    m.add_function(wrap_pyfunction!(detect_holds, m)?)?;
    Ok(())
}
