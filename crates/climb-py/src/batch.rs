//! Many simulators at once: `climb.SimulatorBatch`, N worlds (each a climb-sim `Sim`) stepped
//! in one call on all cores with the GIL released, returning stacked numpy arrays. The
//! Gymnasium environments (`climb.gym`) drive it: joint targets, a grip / release command per
//! limb (a release unloads the limb over `LOAD_RAMP_S` first, as a planned release does) and
//! the fall test of a run.

use crate::convert::{self, f64_array, poses_array};
use crate::errors::{PyResultExt, value_error};
use crate::scene::{PyRobotState, world_arg};
use crate::sim::{PyEvent, PyState, events_list, model_and_start, names};
use climb_robot::{Limb, RobotState};
use climb_scene::World;
use climb_sim::replay::{LOAD_RAMP_S, fall};
use climb_sim::{Sim, SimEvent, SimEventKind, SimModel, SimState};
use nalgebra::Isometry3;
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyArrayDyn, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::sync::Arc;

/// Grip commands of `SimulatorBatch.step`, one a limb: leave the limb as it is.
pub const KEEP: i64 = 0;
/// Grip the hold nearest the limb's engagement frame (made only within the capture radius;
/// otherwise a `grip_missed` event); nothing when the limb grips already.
pub const GRIP: i64 = 1;
/// Release: the limb unloads over `LOAD_RAMP_S` and then lets go; nothing when it is free.
pub const RELEASE: i64 = 2;

/// Steps a `step(n)` call takes between two checks for Ctrl-C (the GIL released meanwhile).
const STEPS_PER_SIGNAL_CHECK: u64 = 100;

/// One world of the batch: its simulator and the grip bookkeeping of the load ramps.
struct Slot {
    world: Arc<World>,
    model: Arc<SimModel>,
    start: RobotState,
    sim: Sim,
    /// The state after the last step.
    last: SimState,
    /// When each held grip was made (`-inf`: held from the start), for the load ramp up.
    grip_time: [Option<f64>; 4],
    /// When a commanded release lets go (the limb unloads until then).
    release_at: [Option<f64>; 4],
    /// The chest's angular rate over the last step, chest frame, rad/s.
    chest_rate: [f64; 3],
    /// What the last `step` call saw.
    events: Vec<SimEvent>,
    breaks: i64,
    grips_made: i64,
    grips_missed: i64,
    max_torque_fraction: Vec<f64>,
    fell: bool,
    /// The simulator failed (a blow-up): the world stops until it is reset.
    error: Option<String>,
}

impl Slot {
    fn new(world: Arc<World>, model: Arc<SimModel>, start: RobotState) -> PyResult<Slot> {
        let sim = Sim::new(Arc::clone(&model), &start).py_err()?;
        let last = sim.state();
        let dof = model.dof();
        let mut s = Slot {
            world,
            model,
            start,
            sim,
            last,
            grip_time: [None; 4],
            release_at: [None; 4],
            chest_rate: [0.0; 3],
            events: Vec::new(),
            breaks: 0,
            grips_made: 0,
            grips_missed: 0,
            max_torque_fraction: vec![0.0; dof],
            fell: false,
            error: None,
        };
        s.grip_time = std::array::from_fn(|k| s.last.grips[k].active.then_some(f64::NEG_INFINITY));
        s.events = s.sim.take_events();
        Ok(s)
    }

    fn reset(&mut self, start: Option<RobotState>) -> PyResult<()> {
        let start = start.unwrap_or_else(|| self.start.clone());
        let fresh = Slot::new(Arc::clone(&self.world), Arc::clone(&self.model), start)?;
        *self = fresh;
        Ok(())
    }

    /// The hold nearest the limb's engagement frame.
    fn nearest_hold(&self, limb: Limb) -> Option<String> {
        let p = self.sim.limb_point(limb);
        self.model
            .holds
            .iter()
            .min_by(|a, b| (a.1 - p).norm().total_cmp(&(b.1 - p).norm()))
            .map(|(id, _)| id.clone())
    }

    /// Apply a call's commands: targets (already checked) and one grip command a limb.
    fn command(&mut self, targets: Option<&[f64]>, grips: Option<&[i64]>) -> PyResult<()> {
        self.events.clear();
        self.breaks = 0;
        self.grips_made = 0;
        self.grips_missed = 0;
        self.max_torque_fraction.iter_mut().for_each(|f| *f = 0.0);
        self.fell = false;
        if self.error.is_some() {
            return Ok(());
        }
        if let Some(t) = targets {
            self.sim.set_targets(t).py_err()?;
        }
        let Some(g) = grips else { return Ok(()) };
        let now = self.sim.time();
        for l in Limb::ALL {
            let k = l.index();
            match g[k] {
                GRIP if self.sim.gripping(l).is_none() => {
                    if let Some(h) = self.nearest_hold(l)
                        && self.sim.command_grip(l, &h).py_err()?
                    {
                        self.grip_time[k] = Some(now);
                        self.release_at[k] = None;
                    }
                }
                // Gripping already: a grip command cancels a pending release.
                GRIP => self.release_at[k] = None,
                RELEASE if self.sim.gripping(l).is_some() && self.release_at[k].is_none() => {
                    self.release_at[k] = Some(now + LOAD_RAMP_S);
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// Advance `n` steps: the releases due, the load ramps, the physics, the events, the fall
    /// test. A simulator error stops the world (`error`).
    fn advance(&mut self, n: u64, chest: usize) {
        if self.error.is_some() {
            return;
        }
        let dt = self.sim.dt();
        for _ in 0..n {
            let now = self.sim.time();
            for l in Limb::ALL {
                let k = l.index();
                if self.release_at[k].is_some_and(|t| t <= now + 0.5 * dt) {
                    self.sim.release(l);
                    self.release_at[k] = None;
                    self.grip_time[k] = None;
                }
                let mut share: f64 = 1.0;
                if let Some(tg) = self.grip_time[k] {
                    share = share.min(((now - tg) / LOAD_RAMP_S).clamp(0.0, 1.0));
                }
                if let Some(tr) = self.release_at[k] {
                    share = share.min(((tr - now) / LOAD_RAMP_S).clamp(0.0, 1.0));
                }
                self.sim.set_load_share(l, share);
            }
            let before = self.last.world_from_links.get(chest).copied();
            let s = match self.sim.step() {
                Ok(s) => s,
                Err(e) => {
                    self.error = Some(crate::errors::chain(&e));
                    return;
                }
            };
            for e in self.sim.take_events() {
                match e.kind {
                    SimEventKind::Break => {
                        self.breaks += 1;
                        if let Some(l) = e.limb {
                            self.grip_time[l.index()] = None;
                            self.release_at[l.index()] = None;
                        }
                    }
                    SimEventKind::Grip => self.grips_made += 1,
                    SimEventKind::GripMissed => self.grips_missed += 1,
                    _ => {}
                }
                self.events.push(e);
            }
            for (m, f) in self.max_torque_fraction.iter_mut().zip(&s.torque_fraction) {
                *m = m.max(*f);
            }
            if let (Some(b), Some(a)) = (before, s.world_from_links.get(chest)) {
                let w = (b.rotation.inverse() * a.rotation).scaled_axis() / dt;
                self.chest_rate = [w.x, w.y, w.z];
            }
            if let Some(reason) = fall(&self.model, &s) {
                if !self.fell {
                    self.events.push(SimEvent {
                        t_s: s.t_s,
                        kind: SimEventKind::Fall,
                        limb: None,
                        hold: None,
                        detail: Some(reason),
                    });
                }
                self.fell = true;
            }
            self.last = s;
        }
    }
}

/// Run `f` on every slot, the slots split over `threads` scoped threads.
fn each_parallel(slots: &mut [Slot], threads: usize, f: impl Fn(&mut Slot) + Sync) {
    if threads <= 1 || slots.len() <= 1 {
        slots.iter_mut().for_each(f);
        return;
    }
    let chunk = slots.len().div_ceil(threads.min(slots.len()));
    std::thread::scope(|scope| {
        let f = &f;
        for part in slots.chunks_mut(chunk) {
            scope.spawn(move || part.iter_mut().for_each(f));
        }
    });
}

/// An int array (any integer or bool dtype) of the given shape, as int64 values.
fn int_array(obj: &Bound<'_, PyAny>, name: &str, shape: &[usize]) -> PyResult<Vec<i64>> {
    let np = obj.py().import("numpy")?;
    let arr = np.call_method1("asarray", (obj,)).map_err(|_| {
        value_error(format!(
            "`{name}`: expected an integer array of shape {shape:?}, got {}",
            convert::short_repr(obj)
        ))
    })?;
    let un = arr
        .cast::<PyUntypedArray>()
        .map_err(|_| value_error(format!("`{name}`: expected an integer array")))?;
    let kind: String = un.dtype().getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "i" | "u" | "b") {
        return Err(value_error(format!(
            "`{name}`: expected an integer array, got dtype {}",
            un.dtype().str().map(|s| s.to_string()).unwrap_or_default()
        )));
    }
    if un.shape() != shape {
        return Err(value_error(format!(
            "`{name}`: expected shape {shape:?}, got {:?}",
            un.shape()
        )));
    }
    let typed = arr.call_method1("astype", ("int64",))?;
    let typed = typed
        .cast::<PyArrayDyn<i64>>()
        .map_err(|_| value_error(format!("`{name}`: expected an integer array")))?;
    Ok(typed.readonly().as_array().iter().copied().collect())
}

/// N simulated worlds of one robot, stepped together: ``SimulatorBatch(worlds, starts=None,
/// threads=None)`` with ``worlds`` a list of ``World``/``Scene``/scene paths (the same object
/// repeated shares one model), ``starts`` a list of ``RobotState`` or ``None`` (each world's
/// scene start), ``threads`` the worker threads (default: every core).
#[pyclass(name = "SimulatorBatch", module = "climb")]
pub struct PyBatch {
    slots: Vec<Slot>,
    names: Arc<Vec<String>>,
    threads: usize,
    chest: usize,
}

impl PyBatch {
    fn index(&self, i: isize) -> PyResult<usize> {
        let n = self.slots.len() as isize;
        let k = if i < 0 { n + i } else { i };
        if !(0..n).contains(&k) {
            return Err(pyo3::exceptions::PyIndexError::new_err(format!(
                "world {i}: the batch has {n} worlds"
            )));
        }
        Ok(k as usize)
    }

    /// The batch's arrays after a step, every world's stacked along the first axis.
    fn arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let n = self.slots.len();
        let dof = self.names.len();
        let d = PyDict::new(py);
        let per_joint = |f: &dyn Fn(&Slot) -> &[f64]| {
            let v: Vec<f64> = self
                .slots
                .iter()
                .flat_map(|s| f(s).iter().copied())
                .collect();
            Array2::from_shape_vec((n, dof), v).expect("n x dof")
        };
        d.set_item(
            "t_s",
            Array1::from_iter(self.slots.iter().map(|s| s.last.t_s)).into_pyarray(py),
        )?;
        d.set_item("q_rad", per_joint(&|s| &s.last.q).into_pyarray(py))?;
        d.set_item("qd_rad_s", per_joint(&|s| &s.last.qd).into_pyarray(py))?;
        d.set_item(
            "setpoints_rad",
            per_joint(&|s| &s.last.setpoints).into_pyarray(py),
        )?;
        d.set_item(
            "targets_rad",
            per_joint(&|s| &s.sim.controller().targets).into_pyarray(py),
        )?;
        d.set_item(
            "torques_nm",
            per_joint(&|s| &s.last.torques_nm).into_pyarray(py),
        )?;
        d.set_item(
            "torque_fraction",
            per_joint(&|s| &s.last.torque_fraction).into_pyarray(py),
        )?;
        d.set_item(
            "max_torque_fraction",
            per_joint(&|s| &s.max_torque_fraction).into_pyarray(py),
        )?;
        let poses = |f: &dyn Fn(&Slot) -> Isometry3<f64>| {
            let v: Vec<f64> = self
                .slots
                .iter()
                .flat_map(|s| convert::pose_matrix(&f(s)))
                .collect();
            Array3::from_shape_vec((n, 4, 4), v).expect("n x 4 x 4")
        };
        let chest = self.chest;
        d.set_item(
            "root_pose",
            poses(&|s| s.last.world_from_root).into_pyarray(py),
        )?;
        d.set_item(
            "chest_pose",
            poses(&|s| {
                s.last
                    .world_from_links
                    .get(chest)
                    .copied()
                    .unwrap_or(s.last.world_from_root)
            })
            .into_pyarray(py),
        )?;
        let rows3 = |f: &dyn Fn(&Slot) -> [f64; 3]| {
            let v: Vec<f64> = self.slots.iter().flat_map(f).collect();
            Array2::from_shape_vec((n, 3), v).expect("n x 3")
        };
        d.set_item(
            "chest_rate_rad_s",
            rows3(&|s| s.chest_rate).into_pyarray(py),
        )?;
        d.set_item(
            "cog_m",
            rows3(&|s| [s.last.cog.x, s.last.cog.y, s.last.cog.z]).into_pyarray(py),
        )?;
        let per_limb3 = |f: &dyn Fn(&Slot, usize) -> [f64; 3]| {
            let v: Vec<f64> = self
                .slots
                .iter()
                .flat_map(|s| (0..4).flat_map(move |k| f(s, k)))
                .collect();
            Array3::from_shape_vec((n, 4, 3), v).expect("n x 4 x 3")
        };
        d.set_item(
            "grip_forces_n",
            per_limb3(&|s, k| s.last.grips[k].force_n).into_pyarray(py),
        )?;
        d.set_item(
            "limb_points_m",
            per_limb3(&|s, k| {
                let p = s.sim.limb_point(Limb::ALL[k]);
                [p.x, p.y, p.z]
            })
            .into_pyarray(py),
        )?;
        let per_limb = |f: &dyn Fn(&Slot, usize) -> bool| {
            let v: Vec<bool> = self
                .slots
                .iter()
                .flat_map(|s| (0..4).map(move |k| f(s, k)))
                .collect();
            Array2::from_shape_vec((n, 4), v).expect("n x 4")
        };
        d.set_item(
            "grips_active",
            per_limb(&|s, k| s.last.grips[k].active).into_pyarray(py),
        )?;
        d.set_item(
            "releasing",
            per_limb(&|s, k| s.release_at[k].is_some()).into_pyarray(py),
        )?;
        let hold_index: Vec<i64> = self
            .slots
            .iter()
            .flat_map(|s| {
                s.last.grips.iter().map(|g| {
                    g.hold
                        .as_ref()
                        .filter(|_| g.active)
                        .and_then(|h| s.model.holds.keys().position(|k| k == h))
                        .map_or(-1, |i| i as i64)
                })
            })
            .collect();
        d.set_item(
            "grip_hold",
            Array2::from_shape_vec((n, 4), hold_index)
                .expect("n x 4")
                .into_pyarray(py),
        )?;
        let counts =
            |f: &dyn Fn(&Slot) -> i64| Array1::from_iter(self.slots.iter().map(f)).into_pyarray(py);
        d.set_item("breaks", counts(&|s| s.breaks))?;
        d.set_item("grips_made", counts(&|s| s.grips_made))?;
        d.set_item("grips_missed", counts(&|s| s.grips_missed))?;
        let flags = |f: &dyn Fn(&Slot) -> bool| {
            Array1::from_iter(self.slots.iter().map(f)).into_pyarray(py)
        };
        d.set_item("fell", flags(&|s| s.fell))?;
        d.set_item("failed", flags(&|s| s.error.is_some()))?;
        Ok(d)
    }
}

/// Whether a start fits a world's model: its joint count and its holds.
fn check_start(world: &World, model: &SimModel, s: &RobotState) -> Result<(), String> {
    if s.q.len() != model.dof() {
        return Err(format!(
            "q_rad has {} values, the robot has {} movable joints",
            s.q.len(),
            model.dof()
        ));
    }
    for h in s.grips.iter().flatten() {
        if world.holds.get(h).is_none() {
            return Err(format!(
                "unknown hold `{h}` (the wall has {} holds)",
                world.holds.len()
            ));
        }
    }
    Ok(())
}

/// A list (or tuple) argument's entries; a `ValueError` naming it otherwise.
fn list_of<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<Vec<Bound<'py, PyAny>>> {
    if obj.cast::<PyList>().is_err() && obj.cast::<pyo3::types::PyTuple>().is_err() {
        return Err(value_error(format!(
            "`{name}`: expected a list, got {}",
            convert::short_repr(obj)
        )));
    }
    obj.try_iter()?.collect()
}

#[pymethods]
impl PyBatch {
    #[new]
    #[pyo3(signature = (worlds, starts = None, threads = None))]
    fn new(
        py: Python<'_>,
        worlds: &Bound<'_, PyAny>,
        starts: Option<&Bound<'_, PyAny>>,
        threads: Option<usize>,
    ) -> PyResult<PyBatch> {
        let ws = list_of(worlds, "worlds")?;
        if ws.is_empty() {
            return Err(value_error(
                "`worlds`: an empty list (give at least one world)",
            ));
        }
        let starts: Vec<Option<RobotState>> = match starts {
            None => vec![None; ws.len()],
            Some(s) => {
                let s = list_of(s, "starts")?;
                if s.len() != ws.len() {
                    return Err(value_error(format!(
                        "`starts`: {} entries for {} worlds",
                        s.len(),
                        ws.len()
                    )));
                }
                s.iter()
                    .enumerate()
                    .map(|(i, x)| {
                        if x.is_none() {
                            return Ok(None);
                        }
                        let r = x.cast::<PyRobotState>().map_err(|_| {
                            value_error(format!(
                                "`starts[{i}]`: expected a climb.RobotState or None, got {}",
                                convert::short_repr(x)
                            ))
                        })?;
                        Ok(Some(r.get().state.clone()))
                    })
                    .collect::<PyResult<_>>()?
            }
        };
        if threads == Some(0) {
            return Err(value_error("`threads` = 0: use at least 1"));
        }
        let threads =
            threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
        // One model per distinct world object (a repeated World shares it).
        let mut models: Vec<(Arc<World>, Arc<SimModel>)> = Vec::new();
        let mut slots = Vec::with_capacity(ws.len());
        let mut names_all: Option<Arc<Vec<String>>> = None;
        for (i, (w, start)) in ws.iter().zip(starts).enumerate() {
            let world = world_arg(w).map_err(|e| {
                if e.is_instance_of::<pyo3::exceptions::PyValueError>(py) {
                    value_error(format!("`worlds[{i}]`: {}", e.value(py)))
                } else {
                    e
                }
            })?;
            let cached = models
                .iter()
                .find(|(a, _)| Arc::ptr_eq(a, &world))
                .map(|(_, m)| Arc::clone(m));
            let (model, start) = match (cached, start) {
                (Some(m), Some(s)) => {
                    check_start(&world, &m, &s)
                        .map_err(|e| value_error(format!("`starts[{i}]`: {e}")))?;
                    (m, s)
                }
                (_, start) => {
                    let (m, st) = py.detach(|| model_and_start(&world, start.as_ref()))?;
                    models.push((Arc::clone(&world), Arc::clone(&m)));
                    (m, st)
                }
            };
            if start.q.len() != model.dof() {
                return Err(value_error(format!(
                    "`starts[{i}]`: q_rad has {} values, the robot has {} movable joints",
                    start.q.len(),
                    model.dof()
                )));
            }
            let n = names(model.model());
            match &names_all {
                None => names_all = Some(n),
                Some(first) if **first != *n => {
                    return Err(value_error(format!(
                        "`worlds[{i}]`: its robot's joints differ from world 0's (a batch steps one robot)"
                    )));
                }
                _ => {}
            }
            slots.push(py.detach(|| Slot::new(world, model, start))?);
        }
        let robot = &slots[0].model.robot;
        let chest = robot
            .model()
            .link_id(&robot.description().imu_link)
            .map_or(0, |l| l.0);
        Ok(PyBatch {
            slots,
            names: names_all.expect("one world at least"),
            threads,
            chest,
        })
    }

    /// Number of worlds.
    fn __len__(&self) -> usize {
        self.slots.len()
    }

    /// Worker threads of ``step``.
    #[getter]
    fn threads(&self) -> usize {
        self.threads
    }

    /// Time step of world 0, s (every world steps at its own scene's dt).
    #[getter]
    fn dt_s(&self) -> f64 {
        self.slots[0].sim.dt()
    }

    /// Joint names, the column order of every per-joint array.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.names.as_ref().clone()
    }

    /// Joint limits, rad: shape (dof, 2), lower and upper.
    #[getter]
    fn limits_rad<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray2<f64>> {
        let l = &self.slots[0].model.limits;
        convert::matrix(
            py,
            l.len(),
            2,
            l.iter().flat_map(|(a, b)| [*a, *b]).collect(),
        )
    }

    /// Servo no-load speeds, rad/s (the setpoints move at most this fast): shape (dof,).
    #[getter]
    fn max_speed_rad_s<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray1<f64>> {
        let s = &self.slots[0].model.servos;
        convert::vector(py, s.iter().map(|p| p.no_load_speed_rad_s).collect())
    }

    /// The grip capture radius, m: a grip engages only this close to the ring centre.
    #[getter]
    fn capture_radius_m(&self) -> f64 {
        self.slots[0].model.contact.capture_radius_m
    }

    /// Hold ids of world ``i``, the order of ``holds_m(i)`` and of the ``grip_hold`` indices.
    fn hold_ids(&self, i: isize) -> PyResult<Vec<String>> {
        Ok(self.slots[self.index(i)?]
            .model
            .holds
            .keys()
            .cloned()
            .collect())
    }

    /// Ring centres of world ``i``'s holds, world frame, m: shape (holds, 3).
    fn holds_m<'py>(
        &self,
        py: Python<'py>,
        i: isize,
    ) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        let h = &self.slots[self.index(i)?].model.holds;
        Ok(convert::matrix(
            py,
            h.len(),
            3,
            h.values().flat_map(|p| [p.x, p.y, p.z]).collect(),
        ))
    }

    /// World ``i``'s top-row hold ids (the goal of a climb).
    fn top_row(&self, i: isize) -> PyResult<Vec<String>> {
        Ok(self.slots[self.index(i)?].world.top_row())
    }

    /// Step every world ``n`` times (the GIL released, the worlds split over the threads):
    /// ``targets_rad`` (N, dof) joint targets or ``None`` (keep), ``grips`` (N, 4) integers per
    /// limb in ``climb.LIMBS`` order, 0 keep, 1 grip the nearest hold, 2 release (the limb
    /// unloads over 0.5 s, then lets go), or ``None``. Returns a dict of stacked arrays:
    /// ``t_s`` (N,), ``q_rad``, ``qd_rad_s``, ``setpoints_rad``, ``targets_rad``,
    /// ``torques_nm``, ``torque_fraction``, ``max_torque_fraction`` (the call's largest)
    /// (N, dof), ``root_pose``, ``chest_pose`` (N, 4, 4), ``chest_rate_rad_s`` (N, 3, chest
    /// frame, over the last step), ``cog_m`` (N, 3), ``grip_forces_n``, ``limb_points_m``
    /// (N, 4, 3), ``grips_active``, ``releasing`` (N, 4) bool, ``grip_hold`` (N, 4) index into
    /// ``hold_ids`` (-1 free), ``breaks``, ``grips_made``, ``grips_missed`` (N,) counts of the
    /// call, ``fell`` (N,) (the run's fall test failed during the call), ``failed`` (N,) (the
    /// simulator failed: see ``error(i)``; the world stays still until ``reset``).
    #[pyo3(signature = (targets_rad = None, n = 1, grips = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        targets_rad: Option<&Bound<'py, PyAny>>,
        n: u64,
        grips: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (nw, dof) = (self.slots.len(), self.names.len());
        let targets = match targets_rad {
            None => None,
            Some(t) => {
                let (shape, v) = f64_array(t, "targets_rad")?;
                if shape != [nw, dof] {
                    return Err(value_error(format!(
                        "`targets_rad`: expected shape ({nw}, {dof}) (worlds, joints), got {shape:?}"
                    )));
                }
                if let Some(k) = v.iter().position(|x| !x.is_finite()) {
                    return Err(value_error(format!(
                        "`targets_rad[{}, {}]` = {}: not a finite number",
                        k / dof,
                        k % dof,
                        v[k]
                    )));
                }
                Some(v)
            }
        };
        let grips = match grips {
            None => None,
            Some(g) => {
                let v = int_array(g, "grips", &[nw, 4])?;
                if let Some(k) = v.iter().position(|x| !(KEEP..=RELEASE).contains(x)) {
                    return Err(value_error(format!(
                        "`grips[{}, {}]` = {}: use 0 (keep), 1 (grip) or 2 (release)",
                        k / 4,
                        k % 4,
                        v[k]
                    )));
                }
                Some(v)
            }
        };
        for (i, s) in self.slots.iter_mut().enumerate() {
            s.command(
                targets.as_ref().map(|t| &t[i * dof..(i + 1) * dof]),
                grips.as_ref().map(|g| &g[i * 4..(i + 1) * 4]),
            )?;
        }
        let (threads, chest) = (self.threads, self.chest);
        let mut done = 0;
        while done < n {
            let chunk = (n - done).min(STEPS_PER_SIGNAL_CHECK);
            let slots = &mut self.slots;
            py.detach(|| each_parallel(slots, threads, |s| s.advance(chunk, chest)));
            done += chunk;
            if done < n {
                py.check_signals()?;
            }
        }
        self.arrays(py)
    }

    /// Rebuild worlds at their starts (``indices``: a list, default every world; ``starts``: a
    /// ``RobotState`` a world, default the batch's starts).
    #[pyo3(signature = (indices = None, starts = None))]
    fn reset(
        &mut self,
        py: Python<'_>,
        indices: Option<Vec<isize>>,
        starts: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let idx: Vec<usize> = match indices {
            None => (0..self.slots.len()).collect(),
            Some(v) => v
                .into_iter()
                .map(|i| self.index(i))
                .collect::<PyResult<_>>()?,
        };
        let st: Vec<Option<RobotState>> = match starts {
            None => vec![None; idx.len()],
            Some(s) => {
                let s = list_of(s, "starts")?;
                if s.len() != idx.len() {
                    return Err(value_error(format!(
                        "`starts`: {} entries for {} worlds",
                        s.len(),
                        idx.len()
                    )));
                }
                s.iter()
                    .enumerate()
                    .map(|(j, x)| {
                        let r = x.cast::<PyRobotState>().map_err(|_| {
                            value_error(format!(
                                "`starts[{j}]`: expected a climb.RobotState, got {}",
                                convert::short_repr(x)
                            ))
                        })?;
                        Ok(Some(r.get().state.clone()))
                    })
                    .collect::<PyResult<_>>()?
            }
        };
        for (k, s) in idx.into_iter().zip(st) {
            let slot = &mut self.slots[k];
            if let Some(r) = &s {
                check_start(&slot.world, &slot.model, r)
                    .map_err(|e| value_error(format!("`starts` (world {k}): {e}")))?;
            }
            py.detach(|| slot.reset(s))?;
        }
        Ok(())
    }

    /// World ``i``'s state after its last step (a ``State``: render it with ``render_frame``).
    fn state(&self, i: isize) -> PyResult<PyState> {
        let slot = &self.slots[self.index(i)?];
        Ok(PyState {
            s: slot.last.clone(),
            names: Arc::clone(&self.names),
            limbs: crate::sim::limb_names(&slot.model),
        })
    }

    /// The events of world ``i`` during the last ``step`` call (or since its reset).
    fn events(&self, i: isize) -> PyResult<Vec<PyEvent>> {
        let slot = &self.slots[self.index(i)?];
        Ok(events_list(
            slot.events.clone(),
            &crate::sim::limb_names(&slot.model),
        ))
    }

    /// Why world ``i``'s simulator failed, or ``None``.
    fn error(&self, i: isize) -> PyResult<Option<String>> {
        Ok(self.slots[self.index(i)?].error.clone())
    }

    /// World ``i``'s link poses after its last step: shape (links, 4, 4).
    fn link_poses<'py>(
        &self,
        py: Python<'py>,
        i: isize,
    ) -> PyResult<Bound<'py, numpy::PyArray3<f64>>> {
        Ok(poses_array(
            py,
            &self.slots[self.index(i)?].last.world_from_links,
        ))
    }

    fn __repr__(&self) -> String {
        format!(
            "<climb.SimulatorBatch {} worlds, {} joints, {} threads>",
            self.slots.len(),
            self.names.len(),
            self.threads
        )
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyBatch>()?;
    m.add("GRIP_KEEP", KEEP)?;
    m.add("GRIP_GRIP", GRIP)?;
    m.add("GRIP_RELEASE", RELEASE)?;
    Ok(())
}
