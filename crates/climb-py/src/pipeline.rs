//! `climb run`'s whole job as one call (climb-pipeline): holds, plan, simulation, frames,
//! video, CoG plot and the files, written as the CLI writes them.

use crate::convert::to_py_value;
use crate::errors::{PyResultExt, run_cancellable, value_error};
use crate::plan::{PyPlan, equilibrium};
use crate::scene::{PyTrajectory, world_arg};
use crate::sim::PyRunResult;
use climb_pipeline::{ClimbOptions, Outcome};
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::Arc;

/// The result of ``run_climb``: how it ended, the summary written to ``summary.json``, the run
/// (``None`` when there was no plan) and the plan (``None`` when nothing was planned).
#[pyclass(name = "ClimbResult", module = "climb", frozen)]
pub struct PyClimbResult {
    outcome: Outcome,
    summary_json: serde_json::Value,
    run: Option<Py<PyRunResult>>,
    plan: Option<Py<PyPlan>>,
    out_dir: PathBuf,
}

#[pymethods]
impl PyClimbResult {
    /// ``done``, ``no_plan``, ``fell`` or ``missed_top``: ``done`` is the CLI's exit 0.
    #[getter]
    fn outcome(&self) -> &'static str {
        match self.outcome {
            Outcome::Done => "done",
            Outcome::NoPlan(_) => "no_plan",
            Outcome::Fell(_) => "fell",
            Outcome::MissedTop(_) => "missed_top",
        }
    }

    /// Whether the climb reached its goal (the CLI's exit 0).
    #[getter]
    fn ok(&self) -> bool {
        self.outcome == Outcome::Done
    }

    /// Why it did not (the CLI's message), or ``None``.
    #[getter]
    fn message(&self) -> Option<String> {
        match &self.outcome {
            Outcome::Done => None,
            Outcome::NoPlan(m) | Outcome::Fell(m) | Outcome::MissedTop(m) => Some(m.clone()),
        }
    }

    /// The summary: ``summary.json``'s keys (the simulator's, then the climb's).
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py_value(py, &self.summary_json)
    }

    /// The simulation (trace, events, summary), or ``None`` when there was no plan.
    #[getter]
    fn run(&self, py: Python<'_>) -> Option<Py<PyRunResult>> {
        self.run.as_ref().map(|r| r.clone_ref(py))
    }

    /// The plan, when the climb was planned.
    #[getter]
    fn plan(&self, py: Python<'_>) -> Option<Py<PyPlan>> {
        self.plan.as_ref().map(|p| p.clone_ref(py))
    }

    /// The folder the outputs were written to.
    #[getter]
    fn out_dir(&self) -> PathBuf {
        self.out_dir.clone()
    }

    fn __repr__(&self) -> String {
        format!(
            "<climb.ClimbResult {}{} -> {:?}>",
            self.outcome(),
            self.message().map(|m| format!(": {m}")).unwrap_or_default(),
            self.out_dir.display().to_string()
        )
    }
}

/// ``climb run``'s whole job: plan a scene without a trajectory or start holds (on its holds or
/// the simulated Kinect's), simulate it, render frames and the video, and write ``trace.csv``,
/// ``events.jsonl``, ``summary.json``, ``cog.png``, ``plan.json`` … into ``out_dir``, the same
/// files as the CLI. The GIL is released; Ctrl-C raises ``KeyboardInterrupt`` and leaves no
/// ``summary.json`` (the outputs of a run are complete when ``summary.json`` exists).
/// Failing the goal is an outcome (``ClimbResult.outcome``), not an exception.
#[pyfunction]
#[pyo3(signature = (world, out_dir, trajectory = None, duration_s = None, no_frames = false, no_video = false, equilibrium = None))]
#[allow(clippy::too_many_arguments)]
pub fn run_climb(
    py: Python<'_>,
    world: &Bound<'_, PyAny>,
    out_dir: PathBuf,
    trajectory: Option<PyRef<'_, PyTrajectory>>,
    duration_s: Option<f64>,
    no_frames: bool,
    no_video: bool,
    equilibrium: Option<&str>,
) -> PyResult<PyClimbResult> {
    let w = world_arg(world)?;
    if let Some(d) = duration_s
        && !(d.is_finite() && d > 0.0)
    {
        return Err(value_error(format!(
            "`duration_s` = {d}: must be a positive number of seconds"
        )));
    }
    let test = self::equilibrium(equilibrium)?;
    let trajectory = trajectory.map(|t| t.traj.clone());
    let dir = out_dir.clone();
    let (climb, model) = run_cancellable(py, move |cancel| {
        let options = ClimbOptions {
            out_dir: dir,
            trajectory,
            duration_s,
            no_frames,
            test,
            no_video,
            cancel: Some(cancel),
            rerun: false,
        };
        let climb = climb_pipeline::run_world(&w, &options, &mut |_, _, _| {}).py_err()?;
        let model = climb_pipeline::load_robot(&w).py_err()?;
        Ok((climb, model))
    })?;
    // The summary's final grips, as `summary.json` has them, by the robot's limb names.
    let limbs = model.description().limb_names();
    let _names = limbs.scope();
    let mut summary = serde_json::Map::new();
    if let Some(r) = &climb.run
        && let Ok(serde_json::Value::Object(m)) = serde_json::to_value(&r.summary)
    {
        summary.extend(m);
    }
    if let Ok(serde_json::Value::Object(m)) = serde_json::to_value(&climb.summary) {
        summary.extend(m);
    }
    let names: Vec<String> = model
        .model()
        .dof_names()
        .iter()
        .map(|s| s.to_string())
        .collect();
    let run = climb
        .run
        .map(|record| {
            Py::new(
                py,
                PyRunResult {
                    record,
                    model: Arc::clone(model.shared_model()),
                    names: Arc::new(names.clone()),
                    limbs: limbs.clone(),
                },
            )
        })
        .transpose()?;
    let plan = climb
        .plan
        .map(|plan| {
            Py::new(
                py,
                PyPlan {
                    plan,
                    names: names.clone(),
                    limbs: limbs.clone(),
                },
            )
        })
        .transpose()?;
    Ok(PyClimbResult {
        outcome: climb.outcome,
        summary_json: serde_json::Value::Object(summary),
        run,
        plan,
        out_dir,
    })
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyClimbResult>()?;
    m.add_function(wrap_pyfunction!(run_climb, m)?)?;
    Ok(())
}
