//! The simulator (climb-sim): `climb.Simulator` stepped from Python, its `State` and `Event`
//! values, and `climb.simulate`, a whole run returning its trace as numpy columns.

use crate::convert::{self, f64_vec, limb_in, pose_array, poses_array, to_py_value, vector};
use crate::errors::{PyResultExt, key_error, run_cancellable, value_error};
use crate::scene::{PyRobotState, PyTrajectory, scene_start, world_arg};
use climb_model::Model;
use climb_robot::{LimbNames, RobotState};
use climb_sim::{RunRecord, Sim, SimEvent, SimModel, SimOptions, SimState};
use numpy::{PyArray1, PyArray2, PyArray3};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Arc;

/// Steps `Simulator.step(n)` takes between two checks for Ctrl-C (the GIL is released while
/// they run): at about 0.1–0.3 ms a step, a check every 20–60 ms.
const STEPS_PER_SIGNAL_CHECK: u64 = 200;

/// The simulator's state after a step: plain values in SI units and the world frame.
#[pyclass(name = "State", module = "climb", frozen)]
pub struct PyState {
    pub s: SimState,
    pub names: Arc<Vec<String>>,
    /// The robot's names for its limbs.
    pub limbs: LimbNames,
}

#[pymethods]
impl PyState {
    /// Simulated time, s.
    #[getter]
    fn t_s(&self) -> f64 {
        self.s.t_s
    }

    /// Steps taken since the start.
    #[getter]
    fn steps(&self) -> u64 {
        self.s.steps
    }

    /// Joint names, the order of every per-joint array.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.names.as_ref().clone()
    }

    /// Joint positions, rad: shape (dof,).
    #[getter]
    fn q_rad<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.s.q.clone())
    }

    /// Joint velocities, rad/s: shape (dof,).
    #[getter]
    fn qd_rad_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.s.qd.clone())
    }

    /// Servo setpoints (after rate limiting), rad: shape (dof,).
    #[getter]
    fn setpoints_rad<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.s.setpoints.clone())
    }

    /// Torque each servo applied during the last step, N·m: shape (dof,).
    #[getter]
    fn torques_nm<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.s.torques_nm.clone())
    }

    /// |applied torque| / available torque per servo (≤ 1; 1 when saturated): shape (dof,).
    #[getter]
    fn torque_fraction<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.s.torque_fraction.clone())
    }

    /// |commanded torque| / available torque per servo, before the clamp (> 1: the law asked
    /// for more than the motor had): shape (dof,).
    #[getter]
    fn demand_fraction<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.s.demand_fraction.clone())
    }

    /// Pose of the root link (``pelvis``): shape (4, 4).
    #[getter]
    fn root_pose<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        pose_array(py, &self.s.world_from_root)
    }

    /// Root position, m: shape (3,).
    #[getter]
    fn root_position_m<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let b = self.s.world_from_root.translation.vector;
        vector(py, vec![b.x, b.y, b.z])
    }

    /// Root orientation as roll, pitch, yaw, rad (``trace.csv``'s ``base_*_rad``): shape (3,).
    #[getter]
    fn root_rpy_rad<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let (r, p, y) = self.s.world_from_root.rotation.euler_angles();
        vector(py, vec![r, p, y])
    }

    /// World poses of every model link: shape (links, 4, 4).
    #[getter]
    fn link_poses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        poses_array(py, &self.s.world_from_links)
    }

    /// Whole-body centre of mass, m: shape (3,).
    #[getter]
    fn cog_m<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, vec![self.s.cog.x, self.s.cog.y, self.s.cog.z])
    }

    /// Force of each hold on the robot, world frame, N, rows in ``limb_names`` order (the
    /// slots of ``climb.LIMBS``; zero when not gripping): shape (4, 3).
    #[getter]
    fn grip_forces_n<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let v = self.s.grips.iter().flat_map(|g| g.force_n).collect();
        convert::matrix(py, 4, 3, v)
    }

    /// The robot's names for its limbs, the order of every per-limb array (``l_hand``,
    /// ``r_hand``, ``l_foot``, ``r_foot`` for the KHR-3HV; ``lf``, ``rf``, ``lh``, ``rh`` for
    /// the quadruped).
    #[getter]
    fn limb_names(&self) -> Vec<String> {
        self.limbs.all().to_vec()
    }

    /// Whether each limb grips, ``limb_names`` order: shape (4,), bool.
    #[getter]
    fn grips_active<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        PyArray1::from_vec(py, self.s.grips.iter().map(|g| g.active).collect())
    }

    /// The hold each limb grips (``None`` when free), ``limb_names`` order.
    #[getter]
    fn grip_holds(&self) -> Vec<Option<String>> {
        self.s.grips.iter().map(|g| g.hold.clone()).collect()
    }

    /// What the robot's sensors read (the scene's ``[sensors]``), or ``None`` when it has
    /// none: a dict of numpy arrays, ``encoders_rad`` (dof,), ``limb_force_n`` and
    /// ``limb_torque_nm`` (4, 3; each limb's engagement-link frame, ``limb_names`` order),
    /// ``imu_quat_wxyz`` (4,), ``imu_rate_rad_s`` (3,) and ``imu_accel_m_s2`` (3,; specific
    /// force, +9.81 up at rest), the last two in the IMU's frame.
    #[getter]
    fn sensors<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(r) = &self.s.sensors else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        d.set_item("encoders_rad", vector(py, r.encoders_rad.clone()))?;
        let rows = |a: &[[f64; 3]; 4]| a.iter().flatten().copied().collect::<Vec<f64>>();
        d.set_item(
            "limb_force_n",
            convert::matrix(py, 4, 3, rows(&r.limb_force_n)),
        )?;
        d.set_item(
            "limb_torque_nm",
            convert::matrix(py, 4, 3, rows(&r.limb_torque_nm)),
        )?;
        let q = r.imu_orientation.quaternion();
        d.set_item("imu_quat_wxyz", vector(py, vec![q.w, q.i, q.j, q.k]))?;
        d.set_item("imu_rate_rad_s", vector(py, r.imu_rate_rad_s.to_vec()))?;
        d.set_item("imu_accel_m_s2", vector(py, r.imu_accel_m_s2.to_vec()))?;
        Ok(Some(d))
    }

    /// The robot state this sample describes (a simulator can start from it).
    fn robot_state(&self) -> PyRobotState {
        PyRobotState {
            state: self.s.robot_state(),
            joint_names: self.names.as_ref().clone(),
            limbs: self.limbs.clone(),
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "<climb.State t = {:.4} s, CoG ({:.4}, {:.4}, {:.4}) m, grips [{}]>",
            self.s.t_s,
            self.s.cog.x,
            self.s.cog.y,
            self.s.cog.z,
            self.s
                .grips
                .iter()
                .map(|g| g.hold.as_deref().unwrap_or("-"))
                .collect::<Vec<_>>()
                .join(", ")
        )
    }
}

/// Something that happened in a simulation: a grip, a missed grip, a release, a break, a fall.
#[pyclass(name = "Event", module = "climb", frozen)]
pub struct PyEvent {
    pub e: SimEvent,
    /// The robot's names for its limbs.
    pub limbs: LimbNames,
}

#[pymethods]
impl PyEvent {
    /// Simulated time, s.
    #[getter]
    fn t_s(&self) -> f64 {
        self.e.t_s
    }

    /// ``grip``, ``grip_missed``, ``release``, ``break``, ``fall`` or ``replan``.
    #[getter]
    fn kind(&self) -> String {
        serde_json::to_value(self.e.kind)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default()
    }

    /// The limb, when the event has one.
    #[getter]
    fn limb(&self) -> Option<String> {
        self.e.limb.map(|l| self.limbs.name(l).to_string())
    }

    /// The hold, when the event has one.
    #[getter]
    fn hold(&self) -> Option<String> {
        self.e.hold.clone()
    }

    /// Human-readable detail (distance, force), when any.
    #[getter]
    fn detail(&self) -> Option<String> {
        self.e.detail.clone()
    }

    /// The event as the dict ``events.jsonl`` holds.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.limbs.within(|| to_py_value(py, &self.e))
    }

    fn __repr__(&self) -> String {
        format!(
            "<climb.Event t = {:.3} s {} {} {}>",
            self.e.t_s,
            self.kind(),
            self.limb().as_deref().unwrap_or("-"),
            self.e.hold.as_deref().unwrap_or("-")
        )
    }
}

pub fn events_list(events: Vec<SimEvent>, limbs: &LimbNames) -> Vec<PyEvent> {
    events
        .into_iter()
        .map(|e| PyEvent {
            e,
            limbs: limbs.clone(),
        })
        .collect()
}

/// The names a simulator model's robot gives its limbs.
pub fn limb_names(model: &SimModel) -> LimbNames {
    model.robot.description().limb_names()
}

/// Build the simulator's model of a world and the start state (given, or the scene's).
pub fn model_and_start(
    world: &climb_scene::World,
    start: Option<&RobotState>,
) -> PyResult<(Arc<SimModel>, RobotState)> {
    let robot = climb_pipeline::load_robot(world).py_err()?;
    let model = SimModel::new(world, &robot, SimOptions::default())
        .py_err()?
        .shared();
    let start = match start {
        Some(s) => {
            if s.q.len() != robot.model().dof() {
                return Err(value_error(format!(
                    "`start`: q_rad has {} values, the robot `{}` has {} movable joints",
                    s.q.len(),
                    robot.model().name,
                    robot.model().dof()
                )));
            }
            for h in s.grips.iter().flatten() {
                if world.holds.get(h).is_none() {
                    return Err(key_error(format!(
                        "`start`: unknown hold `{h}` (the wall has {} holds)",
                        world.holds.len()
                    )));
                }
            }
            s.clone()
        }
        None => scene_start(world, &robot).py_err()?,
    };
    Ok((model, start))
}

pub fn names(model: &Model) -> Arc<Vec<String>> {
    Arc::new(model.dof_names().iter().map(|s| s.to_string()).collect())
}

/// A running simulation of a world (the rapier multibody, the servos and the grips), built
/// from the scene's start state or a given ``RobotState``, stepped from Python.
#[pyclass(name = "Simulator", module = "climb")]
pub struct PySim {
    sim: Sim,
    names: Arc<Vec<String>>,
    limbs: LimbNames,
}

#[pymethods]
impl PySim {
    /// ``world``: a ``World``, ``Scene`` or scene path; ``start``: a ``RobotState`` (default:
    /// the scene's start, hung on its start holds).
    #[new]
    #[pyo3(signature = (world, start = None))]
    fn new(
        py: Python<'_>,
        world: &Bound<'_, PyAny>,
        start: Option<PyRef<'_, PyRobotState>>,
    ) -> PyResult<PySim> {
        let w = world_arg(world)?;
        let start = start.map(|s| s.state.clone());
        let (model, start) = py.detach(|| model_and_start(&w, start.as_ref()))?;
        let names = names(model.model());
        let limbs = limb_names(&model);
        let sim = py.detach(|| Sim::new(model, &start)).py_err()?;
        Ok(PySim { sim, names, limbs })
    }

    /// Time step, s.
    #[getter]
    fn dt_s(&self) -> f64 {
        self.sim.dt()
    }

    /// Simulated time, s.
    #[getter]
    fn time_s(&self) -> f64 {
        self.sim.time()
    }

    /// Joint names, the order of ``set_targets`` and of every per-joint array.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.names.as_ref().clone()
    }

    /// The robot's names for its limbs (any method taking a limb takes one of them or a
    /// slot's name from ``climb.LIMBS``), the order of every per-limb array.
    #[getter]
    fn limb_names(&self) -> Vec<String> {
        self.limbs.all().to_vec()
    }

    /// Hold ids of the wall.
    #[getter]
    fn hold_ids(&self) -> Vec<String> {
        self.sim.model().holds.keys().cloned().collect()
    }

    /// Advance ``n`` time steps (the GIL released; Ctrl-C raises ``KeyboardInterrupt`` after
    /// at most a few hundred steps, the steps done so far kept) and return the state after the
    /// last. ``n = 0`` returns the current state.
    #[pyo3(signature = (n = 1))]
    fn step(&mut self, py: Python<'_>, n: u64) -> PyResult<PyState> {
        let mut done = 0;
        let mut last = None;
        while done < n {
            let chunk = (n - done).min(STEPS_PER_SIGNAL_CHECK);
            let sim = &mut self.sim;
            let s = py
                .detach(move || {
                    let mut s = None;
                    for _ in 0..chunk {
                        s = Some(sim.step()?);
                    }
                    Ok::<_, climb_sim::SimError>(s)
                })
                .py_err()?;
            last = s;
            done += chunk;
            if done < n {
                py.check_signals()?;
            }
        }
        Ok(PyState {
            s: last.unwrap_or_else(|| self.sim.state()),
            names: Arc::clone(&self.names),
            limbs: self.limbs.clone(),
        })
    }

    /// The current state.
    #[getter]
    fn state(&self) -> PyState {
        PyState {
            s: self.sim.state(),
            names: Arc::clone(&self.names),
            limbs: self.limbs.clone(),
        }
    }

    /// Set every joint target, rad (shape (dof,)); setpoints follow at most at the servo's
    /// no-load speed.
    fn set_targets(&mut self, q_rad: &Bound<'_, PyAny>) -> PyResult<()> {
        let q = f64_vec(q_rad, "q_rad", Some(self.names.len()))?;
        self.sim.set_targets(&q).py_err()
    }

    /// Set one joint's target, rad; ``KeyError`` for an unknown joint.
    fn set_target(&mut self, joint: &str, q_rad: f64) -> PyResult<()> {
        let d = self.names.iter().position(|n| n == joint).ok_or_else(|| {
            key_error(format!(
                "unknown joint `{joint}` (the robot has {} movable joints)",
                self.names.len()
            ))
        })?;
        let mut q = self.sim.controller().targets.clone();
        q[d] = q_rad;
        self.sim.set_targets(&q).py_err()
    }

    /// The current joint targets, rad: shape (dof,).
    #[getter]
    fn targets_rad<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.sim.controller().targets.clone())
    }

    /// Grip ``hold`` with ``limb``; returns whether it engaged now (a ``grip`` or
    /// ``grip_missed`` event is recorded). With ``simulation.grip_engagement = "capture"`` (the
    /// default) it engages within the capture radius; with ``"geometric"`` a limb not inside
    /// the hold yet seeks it for 0.3 s of steps, then engages or misses.
    /// ``KeyError`` for an unknown limb or hold.
    fn grip(&mut self, limb_name: &str, hold: &str) -> PyResult<bool> {
        let l = limb_in(&self.limbs, limb_name)?;
        self.sim.command_grip(l, hold).py_err()
    }

    /// Release a limb's grip (nothing when it holds nothing).
    fn release(&mut self, limb_name: &str) -> PyResult<()> {
        self.sim.release(limb_in(&self.limbs, limb_name)?);
        Ok(())
    }

    /// A limb's share of the weight in the gravity compensation (1 normal, 0 unloaded).
    fn set_load_share(&mut self, limb_name: &str, share: f64) -> PyResult<()> {
        if !share.is_finite() {
            return Err(value_error(format!("`share` = {share}: not finite")));
        }
        self.sim
            .set_load_share(limb_in(&self.limbs, limb_name)?, share);
        Ok(())
    }

    /// The hold a limb grips, or ``None``.
    fn gripping(&self, limb_name: &str) -> PyResult<Option<String>> {
        Ok(self
            .sim
            .gripping(limb_in(&self.limbs, limb_name)?)
            .map(str::to_string))
    }

    /// World position of a limb's engagement frame, m: shape (3,).
    fn limb_point<'py>(
        &self,
        py: Python<'py>,
        limb_name: &str,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let p = self.sim.limb_point(limb_in(&self.limbs, limb_name)?);
        Ok(vector(py, vec![p.x, p.y, p.z]))
    }

    /// The events recorded since the last call.
    fn take_events(&mut self) -> Vec<PyEvent> {
        events_list(self.sim.take_events(), &self.limbs)
    }

    fn __repr__(&self) -> String {
        format!(
            "<climb.Simulator t = {:.4} s, dt {} s, {} joints>",
            self.sim.time(),
            self.sim.dt(),
            self.names.len()
        )
    }
}

/// A whole run: its samples (``trace``), events and summary.
#[pyclass(name = "RunResult", module = "climb", frozen)]
pub struct PyRunResult {
    pub record: RunRecord,
    pub model: Arc<Model>,
    pub names: Arc<Vec<String>>,
    /// The robot's names for its limbs.
    pub limbs: LimbNames,
}

/// The columns of `trace.csv` for a run's samples: its header's names, each with one value a
/// sample, in the order and form the pipeline's writer uses.
pub fn trace_columns(model: &Model, samples: &[SimState]) -> (Vec<String>, Vec<Vec<f64>>) {
    let sensors = samples.first().is_some_and(|s| s.sensors.is_some());
    let header = climb_pipeline::output::trace_header(model, sensors);
    let names: Vec<String> = header.trim_end().split(',').map(str::to_string).collect();
    let mut cols: Vec<Vec<f64>> = vec![Vec::with_capacity(samples.len()); names.len()];
    for s in samples {
        let row = climb_pipeline::output::trace_values(s);
        for (c, v) in cols.iter_mut().zip(row) {
            c.push(v);
        }
    }
    (names, cols)
}

/// The trace as a dict of numpy columns named as in `trace.csv` (`*_active` as bool).
pub fn trace_dict<'py>(
    py: Python<'py>,
    model: &Model,
    samples: &[SimState],
) -> PyResult<Bound<'py, PyDict>> {
    let (names, cols) = trace_columns(model, samples);
    let d = PyDict::new(py);
    for (n, c) in names.into_iter().zip(cols) {
        if n.ends_with("_active") {
            let b: Vec<bool> = c.iter().map(|v| *v != 0.0).collect();
            d.set_item(n, PyArray1::from_vec(py, b))?;
        } else {
            d.set_item(n, PyArray1::from_vec(py, c))?;
        }
    }
    Ok(d)
}

#[pymethods]
impl PyRunResult {
    /// The trace: a dict of numpy arrays, one per ``trace.csv`` column (same names and
    /// values; ``*_active`` columns are bool), one value per sample.
    #[getter]
    fn trace<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.limbs
            .within(|| trace_dict(py, &self.model, &self.record.samples))
    }

    /// The events, in order.
    #[getter]
    fn events(&self) -> Vec<PyEvent> {
        events_list(self.record.events.clone(), &self.limbs)
    }

    /// The simulator's summary as a dict (``summary.json``'s simulator keys).
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.limbs.within(|| to_py_value(py, &self.record.summary))
    }

    /// Number of samples.
    fn __len__(&self) -> usize {
        self.record.samples.len()
    }

    /// Sample ``i`` as a ``State`` (negative counts from the end).
    fn state(&self, i: isize) -> PyResult<PyState> {
        let n = self.record.samples.len() as isize;
        let k = if i < 0 { n + i } else { i };
        if !(0..n).contains(&k) {
            return Err(pyo3::exceptions::PyIndexError::new_err(format!(
                "sample {i} of {n}"
            )));
        }
        Ok(PyState {
            s: self.record.samples[k as usize].clone(),
            names: Arc::clone(&self.names),
            limbs: self.limbs.clone(),
        })
    }

    fn __repr__(&self) -> String {
        let s = &self.record.summary;
        format!(
            "<climb.RunResult {:.2} s simulated, {} samples, {} events, fell {}>",
            s.sim_time_s,
            self.record.samples.len(),
            self.record.events.len(),
            s.fell
        )
    }
}

/// Simulate a world from its start (or ``start``): hold still, or replay ``trajectory`` (a
/// ``Trajectory``; default the scene's own), for ``duration_s`` (default: the scene's, extended
/// to the trajectory's end). The run ``climb run`` simulates, without planning or files. The
/// GIL is released; Ctrl-C stops it with ``KeyboardInterrupt``.
#[pyfunction]
#[pyo3(signature = (world, start = None, trajectory = None, duration_s = None, trace_rate_hz = None))]
pub fn simulate(
    py: Python<'_>,
    world: &Bound<'_, PyAny>,
    start: Option<PyRef<'_, PyRobotState>>,
    trajectory: Option<PyRef<'_, PyTrajectory>>,
    duration_s: Option<f64>,
    trace_rate_hz: Option<f64>,
) -> PyResult<PyRunResult> {
    let w = world_arg(world)?;
    if let Some(d) = duration_s
        && !(d.is_finite() && d > 0.0)
    {
        return Err(value_error(format!(
            "`duration_s` = {d}: must be a positive number of seconds"
        )));
    }
    if let Some(r) = trace_rate_hz
        && !(r.is_finite() && r > 0.0)
    {
        return Err(value_error(format!(
            "`trace_rate_hz` = {r}: must be a positive rate"
        )));
    }
    let start = start.map(|s| s.state.clone());
    let given = trajectory.map(|t| t.traj.clone());
    run_cancellable(py, move |cancel| {
        let traj = match given {
            Some(t) => Some(t),
            None => w
                .trajectory_path
                .as_deref()
                .map(climb_scene::trajectory::Trajectory::from_file)
                .transpose()
                .py_err()?,
        };
        let (model, start) = model_and_start(&w, start.as_ref())?;
        // A trajectory that does not fit the robot or the wall is the simulation's error
        // (`SimError`), as for `climb run`.
        let traj = traj
            .map(|t| t.resolve(model.model(), &w.holds))
            .transpose()
            .map_err(climb_sim::SimError::from)
            .py_err()?;
        let options = climb_sim::RunOptions {
            duration_s,
            default_duration_s: w.sim.duration_s,
            trace_rate_hz: trace_rate_hz.unwrap_or(w.outputs.trace_rate_hz),
            cancel: Some(cancel),
        };
        let record = climb_sim::run(
            &model,
            &start,
            traj.as_ref(),
            &options,
            &w.name,
            &mut |_, _| {},
        )
        .py_err()?;
        Ok(PyRunResult {
            record,
            model: Arc::clone(model.robot.shared_model()),
            names: names(model.model()),
            limbs: limb_names(&model),
        })
    })
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyState>()?;
    m.add_class::<PyEvent>()?;
    m.add_class::<PySim>()?;
    m.add_class::<PyRunResult>()?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    Ok(())
}
