//! Scenes as written (`climb.Scene`: read, change in code, validate, save; the wall
//! generators), the validated world (`climb.World`, SI), robot states and trajectories.

use crate::convert::{self, f64_array, pose, pose_array, to_py_value, vector};
use crate::errors::{PyResultExt, SceneError, key_error, value_error};
use climb_robot::{Limb, LimbNames, RobotState};
use climb_scene::trajectory::Trajectory;
use climb_scene::walls::{self, HoldCount, LadderPattern, RandomWall};
use climb_scene::{HoldSpec, Scene, World};
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A scene as its TOML file says it (mm and degrees), editable: holds, wall and every setting.
///
/// Changes are checked by the scene file's own validator when ``validate()`` (or ``save``,
/// or anything that needs a ``World``) runs, with the messages ``climb check`` prints.
#[pyclass(name = "Scene", module = "climb")]
#[derive(Clone)]
pub struct PyScene {
    pub scene: Scene,
}

/// A path made absolute against the current folder (relative paths in a scene resolve against
/// the scene's folder, so an edited or generated scene keeps its files wherever it is saved).
fn absolute(p: &Path) -> PathBuf {
    std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())
}

impl PyScene {
    /// The scene's TOML text, paths absolute (so it reads the same from any folder).
    fn text_absolute(&self) -> PyResult<String> {
        let mut s = self.scene.clone();
        s.robot.urdf = absolute(&s.urdf_path());
        s.simulation.trajectory = s.trajectory_path().map(|p| absolute(&p));
        walls::to_toml(&s).py_err()
    }

    /// Validate through the scene file's own reader.
    pub fn validated(&self) -> PyResult<Scene> {
        let text = self.text_absolute()?;
        let path = if self.scene.path.as_os_str().is_empty() {
            PathBuf::from("<scene>")
        } else {
            self.scene.path.clone()
        };
        let mut s = Scene::from_str_at(&text, &path).py_err()?;
        // Keep the paths as the user wrote them.
        s.robot.urdf = self.scene.robot.urdf.clone();
        s.simulation.trajectory = self.scene.simulation.trajectory.clone();
        Ok(s)
    }

    /// Give every hold its current id, so edits do not renumber the others.
    fn pin_ids(&mut self) {
        let numbered = self.scene.holds();
        // Numbered entries already named by an explicit id are not candidates.
        let explicit: std::collections::BTreeSet<String> = self
            .scene
            .wall
            .holds
            .iter()
            .filter_map(|h| h.id.clone())
            .collect();
        let mut used: Vec<bool> = numbered.iter().map(|h| explicit.contains(&h.id)).collect();
        for spec in &mut self.scene.wall.holds {
            if spec.id.is_some() {
                continue;
            }
            if let Some(k) = numbered.iter().enumerate().position(|(k, h)| {
                !used[k] && h.x_mm == spec.x_mm && h.y_mm == spec.y_mm && !h.id.is_empty()
            }) {
                used[k] = true;
                spec.id = Some(numbered[k].id.clone());
            }
        }
    }

    fn hold_index(&mut self, id: &str) -> PyResult<usize> {
        self.pin_ids();
        self.scene
            .wall
            .holds
            .iter()
            .position(|h| h.id.as_deref() == Some(id))
            .ok_or_else(|| {
                key_error(format!(
                    "unknown hold `{id}` (the wall has {} holds)",
                    self.scene.wall.holds.len()
                ))
            })
    }

    fn table(&self) -> PyResult<toml::Value> {
        toml::Value::try_from(&self.scene)
            .map_err(|e| SceneError::new_err(format!("cannot write the scene as TOML: {e}")))
    }
}

/// A Python value as a TOML value (bool, int, float, str, lists and dicts of them).
fn toml_value(obj: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    let text = convert::to_json_text(obj, key)?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| value_error(format!("`{key}`: {e}")))?;
    fn conv(v: serde_json::Value, key: &str) -> PyResult<toml::Value> {
        Ok(match v {
            serde_json::Value::Bool(b) => toml::Value::Boolean(b),
            serde_json::Value::Number(n) => match n.as_i64() {
                Some(i) => toml::Value::Integer(i),
                None => toml::Value::Float(n.as_f64().unwrap_or(f64::NAN)),
            },
            serde_json::Value::String(s) => toml::Value::String(s),
            serde_json::Value::Array(a) => toml::Value::Array(
                a.into_iter()
                    .map(|x| conv(x, key))
                    .collect::<PyResult<_>>()?,
            ),
            serde_json::Value::Object(o) => {
                let mut t = toml::Table::new();
                for (k, x) in o {
                    t.insert(k, conv(x, key)?);
                }
                toml::Value::Table(t)
            }
            serde_json::Value::Null => {
                return Err(value_error(format!(
                    "`{key}`: None cannot be written to a scene (leave the key out instead)"
                )));
            }
        })
    }
    conv(v, key)
}

#[pymethods]
impl PyScene {
    /// Read and validate a scene file (TOML), as ``climb check`` does.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<PyScene> {
        Ok(PyScene {
            scene: Scene::from_file(&path).py_err()?,
        })
    }

    /// Parse and validate scene text; ``path`` names it in messages and anchors relative paths.
    #[staticmethod]
    #[pyo3(signature = (text, path = "<scene>.toml".into()))]
    fn from_toml(text: &str, path: PathBuf) -> PyResult<PyScene> {
        Ok(PyScene {
            scene: Scene::from_str_at(text, &path).py_err()?,
        })
    }

    /// The scene as TOML text (keys equal to the defaults left out).
    fn to_toml(&self) -> PyResult<String> {
        walls::to_toml(&self.scene).py_err()
    }

    /// The whole scene as a dict, every key as the file would spell it (defaults included).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py_value(py, &self.scene)
    }

    /// Validate the scene (the scene file's checks) and write it atomically to ``path``; the
    /// URDF and trajectory paths are rewritten relative to the new file's folder.
    fn save(&mut self, path: PathBuf) -> PyResult<()> {
        let mut s = self.validated()?;
        let dir = absolute(&path)
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default();
        let rel = |p: PathBuf| walls::relative_path(&dir, &absolute(&p)).unwrap_or(p);
        let urdf = self.scene.urdf_path();
        let traj = self.scene.trajectory_path();
        s.robot.urdf = rel(urdf);
        s.simulation.trajectory = traj.map(rel);
        let text = walls::to_toml(&s).py_err()?;
        climb_pipeline::write_atomic(&path, text.as_bytes()).py_err()?;
        s.path = path;
        self.scene = s;
        Ok(())
    }

    /// Check every value (the scene file's validator) and return the world it describes.
    fn validate(&self) -> PyResult<PyWorld> {
        let s = self.validated()?;
        Ok(PyWorld {
            world: Arc::new(World::from_scene(&s)),
        })
    }

    /// The file the scene came from (or was last saved to).
    #[getter]
    fn path(&self) -> PathBuf {
        self.scene.path.clone()
    }

    /// Free-text name.
    #[getter]
    fn get_name(&self) -> String {
        self.scene.name.clone()
    }

    #[setter]
    fn set_name(&mut self, name: String) {
        self.scene.name = name;
    }

    /// The holds with their ids (explicit or numbered), sorted by number: a list of
    /// ``(id, x_mm, y_mm)`` in wall coordinates (mm from the top-left corner, y down).
    #[getter]
    fn holds(&self) -> Vec<(String, f64, f64)> {
        self.scene
            .holds()
            .into_iter()
            .map(|h| (h.id, h.x_mm, h.y_mm))
            .collect()
    }

    /// The kind of each hold (``"ring"``, ``"peg"`` or ``"jug"``), by id.
    #[getter]
    fn hold_kinds(&self) -> std::collections::BTreeMap<String, &'static str> {
        self.scene
            .holds()
            .into_iter()
            .map(|h| (h.id, h.kind.name()))
            .collect()
    }

    /// Add a hold of ``kind`` (``"ring"``, ``"peg"`` or ``"jug"``) at wall coordinates (mm);
    /// returns its id. The other holds keep their ids.
    #[pyo3(signature = (x_mm, y_mm, id = None, kind = "ring"))]
    fn add_hold(
        &mut self,
        x_mm: f64,
        y_mm: f64,
        id: Option<String>,
        kind: &str,
    ) -> PyResult<String> {
        let kind: climb_scene::HoldKind = kind.parse().map_err(value_error)?;
        if !(x_mm.is_finite() && y_mm.is_finite()) {
            return Err(value_error(format!(
                "hold position ({x_mm}, {y_mm}) mm: not finite"
            )));
        }
        self.pin_ids();
        if let Some(i) = &id
            && self
                .scene
                .wall
                .holds
                .iter()
                .any(|h| h.id.as_ref() == Some(i))
        {
            return Err(value_error(format!("hold id `{i}` is already taken")));
        }
        self.scene.wall.holds.push(HoldSpec {
            id: id.clone(),
            x_mm,
            y_mm,
            kind,
        });
        self.pin_ids();
        Ok(self
            .scene
            .wall
            .holds
            .last()
            .and_then(|h| h.id.clone())
            .unwrap_or_default())
    }

    /// Move a hold to wall coordinates (mm); ``KeyError`` for an unknown id.
    fn move_hold(&mut self, id: &str, x_mm: f64, y_mm: f64) -> PyResult<()> {
        if !(x_mm.is_finite() && y_mm.is_finite()) {
            return Err(value_error(format!(
                "hold `{id}` position ({x_mm}, {y_mm}) mm: not finite"
            )));
        }
        let k = self.hold_index(id)?;
        self.scene.wall.holds[k].x_mm = x_mm;
        self.scene.wall.holds[k].y_mm = y_mm;
        Ok(())
    }

    /// Remove a hold; ``KeyError`` for an unknown id. The other holds keep their ids.
    fn remove_hold(&mut self, id: &str) -> PyResult<()> {
        let k = self.hold_index(id)?;
        self.scene.wall.holds.remove(k);
        Ok(())
    }

    /// A value by dotted key as the file spells it (``"wall.width_mm"``,
    /// ``"simulation.duration_s"``, ``"robot.start_holds"``); ``KeyError`` when absent.
    fn get<'py>(&self, py: Python<'py>, key: &str) -> PyResult<Bound<'py, PyAny>> {
        let t = self.table()?;
        let v = climb_scene::dotted::get(&t, key)
            .ok_or_else(|| key_error(format!("the scene has no key `{key}`")))?;
        let json =
            serde_json::to_value(v).map_err(|e| SceneError::new_err(format!("`{key}`: {e}")))?;
        to_py_value(py, &json)
    }

    /// Set a value by dotted key (tables are created on the way). The key must be one the
    /// scene file knows and the value of its type (else ``SceneError`` with the file reader's
    /// message); the rest is checked by ``validate()``.
    fn set(&mut self, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let v = toml_value(value, key)?;
        let mut t = self.table()?;
        climb_scene::dotted::set(&mut t, key, v).map_err(|e| key_error(e.to_string()))?;
        let text = toml::to_string(&t).map_err(|e| SceneError::new_err(format!("`{key}`: {e}")))?;
        let mut s: Scene = toml::from_str(&text).map_err(|e| {
            SceneError::new_err(format!(
                "{}: `{key}`: {}",
                self.scene.path.display(),
                e.message().trim()
            ))
        })?;
        s.path = self.scene.path.clone();
        self.scene = s;
        Ok(())
    }

    /// A copy of the scene.
    fn copy(&self) -> PyScene {
        self.clone()
    }

    /// The pegboard ``base`` with each hold moved, with probability ``p_move``, by
    /// 1..=``max_holes`` grid holes (``climb wall pegboard-perturbed``); start holds and
    /// trajectory dropped so the climb is planned. ``urdf``: default the base's.
    #[staticmethod]
    #[pyo3(signature = (base, p_move, max_holes, seed, urdf = None))]
    fn perturbed_pegboard(
        base: &PyScene,
        p_move: f64,
        max_holes: u32,
        seed: u64,
        urdf: Option<PathBuf>,
    ) -> PyResult<PyScene> {
        let urdf = absolute(&urdf.unwrap_or_else(|| base.scene.urdf_path()));
        let mut s =
            walls::perturbed_pegboard(&base.scene, p_move, max_holes, seed, &urdf).py_err()?;
        s.path = base.scene.path.clone();
        Ok(PyScene { scene: s })
    }

    /// A periodic ladder 910 mm wide (``climb wall ladder``): ``pattern`` is ``pairs``,
    /// ``staggered`` or ``triples``; neighbouring holds of a row ``spacing_mm`` apart.
    #[staticmethod]
    #[pyo3(signature = (height_mm, row_spacing_mm, pattern, seed, urdf, spacing_mm = walls::LADDER_HOLD_SPACING_MM))]
    fn ladder(
        height_mm: f64,
        row_spacing_mm: f64,
        pattern: &str,
        seed: u64,
        urdf: PathBuf,
        spacing_mm: f64,
    ) -> PyResult<PyScene> {
        let p = match pattern {
            "pairs" => LadderPattern::Pairs,
            "staggered" => LadderPattern::Staggered,
            "triples" => LadderPattern::Triples,
            other => {
                return Err(value_error(format!(
                    "`pattern` = {other:?}: use pairs, staggered or triples"
                )));
            }
        };
        let s = walls::ladder_spaced(
            height_mm,
            row_spacing_mm,
            p,
            spacing_mm,
            seed,
            &absolute(&urdf),
        )
        .py_err()?;
        Ok(PyScene { scene: s })
    }

    /// Random holds on the grid (``climb wall random``): ``holds`` is ``(min, max)`` holds.
    #[staticmethod]
    #[pyo3(signature = (seed, urdf, width_mm = 910.0, height_mm = 910.0, pitch_mm = 35.0, holds = (30, 45), min_spacing_mm = 70.0, band_mm = (300.0, 650.0)))]
    #[allow(clippy::too_many_arguments)]
    fn random_wall(
        seed: u64,
        urdf: PathBuf,
        width_mm: f64,
        height_mm: f64,
        pitch_mm: f64,
        holds: (u32, u32),
        min_spacing_mm: f64,
        band_mm: (f64, f64),
    ) -> PyResult<PyScene> {
        let spec = RandomWall {
            width_mm,
            height_mm,
            pitch_mm,
            holds: HoldCount::Range {
                min: holds.0,
                max: holds.1,
            },
            min_spacing_mm,
            band_mm: [band_mm.0, band_mm.1],
        };
        let s = walls::random_wall(&spec, seed, &absolute(&urdf)).py_err()?;
        Ok(PyScene { scene: s })
    }

    /// A wall carrying the given holds (``climb wall from-holds``): ``holds`` is a list of
    /// ``(x_mm, y_mm)`` or ``(id, x_mm, y_mm)``.
    #[staticmethod]
    #[pyo3(signature = (holds, urdf, width_mm = 910.0, height_mm = 910.0, pitch_mm = 35.0))]
    fn from_holds(
        holds: &Bound<'_, PyList>,
        urdf: PathBuf,
        width_mm: f64,
        height_mm: f64,
        pitch_mm: f64,
    ) -> PyResult<PyScene> {
        let mut specs = Vec::new();
        for (k, h) in holds.iter().enumerate() {
            let spec = if let Ok((x_mm, y_mm)) = h.extract::<(f64, f64)>() {
                HoldSpec {
                    id: None,
                    x_mm,
                    y_mm,
                    kind: Default::default(),
                }
            } else if let Ok((id, x_mm, y_mm)) = h.extract::<(String, f64, f64)>() {
                HoldSpec {
                    id: Some(id),
                    x_mm,
                    y_mm,
                    kind: Default::default(),
                }
            } else {
                return Err(value_error(format!(
                    "`holds[{k}]` = {}: expected (x_mm, y_mm) or (id, x_mm, y_mm)",
                    convert::short_repr(&h)
                )));
            };
            specs.push(spec);
        }
        let s =
            walls::from_holds(height_mm, width_mm, pitch_mm, &specs, &absolute(&urdf)).py_err()?;
        Ok(PyScene { scene: s })
    }

    fn __repr__(&self) -> String {
        format!(
            "<climb.Scene {:?} from {:?}: {} holds>",
            self.scene.name,
            self.scene.path.display().to_string(),
            self.scene.wall.holds.len()
        )
    }
}

/// A validated scene in SI units: what the planner, the simulator and the renderer take.
#[pyclass(name = "World", module = "climb", frozen)]
pub struct PyWorld {
    pub world: Arc<World>,
}

#[pymethods]
impl PyWorld {
    /// Read, validate and convert a scene file.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<PyWorld> {
        Ok(PyWorld {
            world: Arc::new(World::from_file(&path).py_err()?),
        })
    }

    /// Scene name.
    #[getter]
    fn name(&self) -> String {
        self.world.name.clone()
    }

    /// The scene file.
    #[getter]
    fn scene_path(&self) -> PathBuf {
        self.world.scene_path.clone()
    }

    /// The robot's URDF.
    #[getter]
    fn urdf_path(&self) -> PathBuf {
        self.world.urdf_path.clone()
    }

    /// Hold ids, sorted by number (the row order of ``holds_world_m`` and ``holds_wall_mm``).
    #[getter]
    fn hold_ids(&self) -> Vec<String> {
        self.world
            .holds
            .all()
            .iter()
            .map(|h| h.id.clone())
            .collect()
    }

    /// Ring centres in the world, m: shape (holds, 3).
    #[getter]
    fn holds_world_m<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let h = self.world.holds.all();
        let v = h
            .iter()
            .flat_map(|h| [h.world_m.x, h.world_m.y, h.world_m.z])
            .collect();
        convert::matrix(py, h.len(), 3, v)
    }

    /// Hold positions in wall coordinates (mm from the top-left corner, y down): shape (holds, 2).
    #[getter]
    fn holds_wall_mm<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let h = self.world.holds.all();
        let v = h.iter().flat_map(|h| h.wall_mm).collect();
        convert::matrix(py, h.len(), 2, v)
    }

    /// The top-row hold ids (the goal of a planned climb).
    #[getter]
    fn top_row(&self) -> Vec<String> {
        self.world.top_row()
    }

    /// Board width, height, thickness and bottom edge height, m.
    #[getter]
    fn wall_size_m(&self) -> (f64, f64, f64, f64) {
        let w = &self.world.wall;
        (w.width_m, w.height_m, w.thickness_m, w.bottom_m)
    }

    /// Simulation time step, s.
    #[getter]
    fn dt_s(&self) -> f64 {
        self.world.sim.dt_s
    }

    /// The scene's simulated duration, s.
    #[getter]
    fn duration_s(&self) -> f64 {
        self.world.sim.duration_s
    }

    /// Trace sampling rate, Hz.
    #[getter]
    fn trace_rate_hz(&self) -> f64 {
        self.world.outputs.trace_rate_hz
    }

    /// The start holds by limb.
    #[getter]
    fn start_holds(&self) -> Vec<(String, String)> {
        let names = self.world.description.limb_names();
        self.world
            .start
            .hold_pairs()
            .into_iter()
            .map(|(l, h)| (names.name(l).to_string(), h))
            .collect()
    }

    /// The robot's names for its limbs (its climbing description's), the order of every
    /// per-limb array; any function taking a limb of this world's robot takes one of them or
    /// a slot's name from ``climb.LIMBS``.
    #[getter]
    fn limb_names(&self) -> Vec<String> {
        self.world.description.limb_names().all().to_vec()
    }

    /// The robot where the scene starts it (hung on its start holds by the stance solver, or
    /// at its base pose).
    fn start_state(&self, py: Python<'_>) -> PyResult<PyRobotState> {
        let w = Arc::clone(&self.world);
        let robot = py.detach(|| climb_pipeline::load_robot(&w).py_err())?;
        let s = py.detach(|| scene_start(&w, &robot)).py_err()?;
        Ok(PyRobotState {
            state: s,
            joint_names: robot
                .model()
                .dof_names()
                .iter()
                .map(|s| s.to_string())
                .collect(),
            limbs: w.description.limb_names(),
        })
    }

    /// The robot model of this world (its URDF).
    fn model(&self, py: Python<'_>) -> PyResult<crate::model::PyModel> {
        let w = Arc::clone(&self.world);
        let robot = py.detach(|| climb_pipeline::load_robot(&w).py_err())?;
        Ok(crate::model::PyModel {
            model: Arc::clone(robot.shared_model()),
        })
    }

    /// The world with other holds: ``holds`` is a list of ``(id, x_mm, y_mm)`` (wall mm), as
    /// the pipeline does with the holds the Kinect detects.
    fn with_holds(&self, holds: Vec<(String, f64, f64)>) -> PyWorld {
        let list = holds
            .into_iter()
            .map(|(id, x, y)| {
                climb_scene::WorldHold::ring(id, [x, y], self.world.wall_to_world([x, y]))
            })
            .collect();
        PyWorld {
            world: Arc::new(self.world.with_holds(list)),
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "<climb.World {:?}: {} holds, dt {} s>",
            self.world.name,
            self.world.holds.len(),
            self.world.sim.dt_s
        )
    }
}

/// The robot where the world's scene starts it: its start request, solved by the stance solver
/// (a solver failure is the scene's error, naming its file).
pub fn scene_start(
    world: &World,
    robot: &climb_robot::ClimbingRobot,
) -> Result<RobotState, climb_scene::SceneError> {
    climb_robot::solve_start(robot, &world.start_request(robot.model())?)
        .map_err(|e| climb_scene::SceneError::robot(&world.scene_path, e))
}

/// A world argument: a ``World``, a ``Scene`` (validated now) or a scene file path.
pub fn world_arg(obj: &Bound<'_, PyAny>) -> PyResult<Arc<World>> {
    if let Ok(w) = obj.cast::<PyWorld>() {
        return Ok(Arc::clone(&w.get().world));
    }
    if let Ok(s) = obj.cast::<PyScene>() {
        let s = s.borrow().validated()?;
        return Ok(Arc::new(World::from_scene(&s)));
    }
    if let Ok(p) = obj.extract::<PathBuf>() {
        return Ok(Arc::new(World::from_file(&p).py_err()?));
    }
    Err(value_error(format!(
        "`world`: expected a climb.World, a climb.Scene or a scene file path, got {}",
        convert::short_repr(obj)
    )))
}

/// A robot configuration with its grips: where a simulation starts, where a plan begins.
#[pyclass(name = "RobotState", module = "climb", frozen)]
#[derive(Clone)]
pub struct PyRobotState {
    pub state: RobotState,
    pub joint_names: Vec<String>,
    /// The names of its robot's limbs (the slots' for a state made without a world).
    pub limbs: LimbNames,
}

#[pymethods]
impl PyRobotState {
    /// A state from a root pose (4x4), joint angles (rad, ``q`` order) and grips
    /// ``{limb: hold}``, limbs by the slots' names (``climb.LIMBS``) or, with ``world`` (a
    /// ``World``, ``Scene`` or scene path), by its robot's too. The joint count is checked
    /// against the model when it is used.
    #[new]
    #[pyo3(signature = (root_pose, q_rad, grips = None, world = None))]
    fn new(
        root_pose: &Bound<'_, PyAny>,
        q_rad: &Bound<'_, PyAny>,
        grips: Option<&Bound<'_, PyDict>>,
        world: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyRobotState> {
        let root = pose(root_pose, "root_pose")?;
        let q = convert::f64_vec(q_rad, "q_rad", None)?;
        let limbs = match world {
            Some(w) => world_arg(w)?.description.limb_names(),
            None => LimbNames::slots(),
        };
        let mut g: [Option<String>; 4] = Default::default();
        if let Some(d) = grips {
            for (k, v) in d.iter() {
                let l = convert::limb_in(&limbs, &k.extract::<String>()?)?;
                g[l.index()] = Some(v.extract::<String>()?);
            }
        }
        Ok(PyRobotState {
            state: RobotState {
                world_from_root: root,
                q,
                grips: g,
            },
            joint_names: Vec::new(),
            limbs,
        })
    }

    /// Pose of the root link in the world: shape (4, 4).
    #[getter]
    fn root_pose<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        pose_array(py, &self.state.world_from_root)
    }

    /// Joint angles, rad, ``q`` order: shape (dof,).
    #[getter]
    fn q_rad<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.state.q.clone())
    }

    /// The hold each gripping limb holds: ``{limb: hold}``, by its robot's names for its limbs.
    #[getter]
    fn grips(&self) -> Vec<(String, String)> {
        Limb::ALL
            .iter()
            .filter_map(|l| {
                self.state.grips[l.index()]
                    .clone()
                    .map(|h| (self.limbs.name(*l).to_string(), h))
            })
            .collect()
    }

    fn __repr__(&self) -> String {
        format!(
            "<climb.RobotState root at {:.3?} m, {} joints, grips {:?}>",
            self.state.world_from_root.translation.vector.as_slice(),
            self.state.q.len(),
            self.grips()
        )
    }
}

/// A timed joint-space trajectory with grip and release events (the motion the simulator
/// replays; ``trajectory.json``'s schema).
#[pyclass(name = "Trajectory", module = "climb", frozen)]
#[derive(Clone)]
pub struct PyTrajectory {
    pub traj: Trajectory,
    /// The names of its robot's limbs (the slots' for a trajectory read without a world).
    pub limbs: LimbNames,
}

/// The limb names of `world` (a `World`, `Scene` or scene path), the slots' without one.
fn limbs_of(world: Option<&Bound<'_, PyAny>>) -> PyResult<LimbNames> {
    Ok(match world {
        Some(w) => world_arg(w)?.description.limb_names(),
        None => LimbNames::slots(),
    })
}

#[pymethods]
impl PyTrajectory {
    /// Read and validate a trajectory file (``.csv``: CSV, else JSON). Its events name limbs
    /// by the slots' names (``climb.LIMBS``) or, with ``world`` (a ``World``, ``Scene`` or
    /// scene path), by its robot's too.
    #[staticmethod]
    #[pyo3(signature = (path, world = None))]
    fn load(path: PathBuf, world: Option<&Bound<'_, PyAny>>) -> PyResult<PyTrajectory> {
        let limbs = limbs_of(world)?;
        Ok(PyTrajectory {
            traj: limbs.within(|| Trajectory::from_file(&path)).py_err()?,
            limbs,
        })
    }

    /// A trajectory from arrays: ``t_s`` (n,), ``q_rad`` (n, joints) for the named joints,
    /// events as dicts ``{"t_s", "kind": "grip"|"release", "limb", "hold"}``; validated by the
    /// trajectory file's reader. Limbs as for ``load``.
    #[staticmethod]
    #[pyo3(signature = (joints, t_s, q_rad, events = None, interpolation = "cubic", world = None))]
    fn from_arrays(
        py: Python<'_>,
        joints: Vec<String>,
        t_s: &Bound<'_, PyAny>,
        q_rad: &Bound<'_, PyAny>,
        events: Option<&Bound<'_, PyAny>>,
        interpolation: &str,
        world: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<PyTrajectory> {
        let limbs = limbs_of(world)?;
        let t = convert::f64_vec(t_s, "t_s", None)?;
        let (shape, q) = f64_array(q_rad, "q_rad")?;
        if shape != [t.len(), joints.len()] {
            return Err(value_error(format!(
                "`q_rad`: expected shape ({}, {}) (waypoints, joints), got {shape:?}",
                t.len(),
                joints.len()
            )));
        }
        let waypoints: Vec<serde_json::Value> = t
            .iter()
            .enumerate()
            .map(|(k, t)| {
                serde_json::json!({
                    "t_s": t,
                    "q_rad": q[k * joints.len()..(k + 1) * joints.len()],
                })
            })
            .collect();
        let events: serde_json::Value = match events {
            Some(e) => serde_json::from_str(&convert::to_json_text(e, "events")?)
                .map_err(|e| value_error(format!("`events`: {e}")))?,
            None => serde_json::Value::Array(Vec::new()),
        };
        let doc = serde_json::json!({
            "joints": joints,
            "interpolation": interpolation,
            "waypoints": waypoints,
            "events": events,
        });
        let _ = py;
        let text = doc.to_string();
        Ok(PyTrajectory {
            traj: limbs
                .within(|| Trajectory::from_str_at(&text, Path::new("<trajectory>")))
                .py_err()?,
            limbs,
        })
    }

    /// Joint names, the column order of ``q_rad``.
    #[getter]
    fn joints(&self) -> Vec<String> {
        self.traj.joints.clone()
    }

    /// Waypoint times, s: shape (n,).
    #[getter]
    fn t_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.traj.waypoints.iter().map(|w| w.t_s).collect())
    }

    /// Waypoint joint angles, rad: shape (n, joints).
    #[getter]
    fn q_rad<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let v = self
            .traj
            .waypoints
            .iter()
            .flat_map(|w| w.q_rad.iter().copied())
            .collect();
        convert::matrix(py, self.traj.waypoints.len(), self.traj.joints.len(), v)
    }

    /// Grip and release events as dicts.
    #[getter]
    fn events<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        self.limbs.within(|| to_py_value(py, &self.traj.events))
    }

    /// The interpolated joint angles at time ``t_s``: shape (joints,).
    fn sample<'py>(&self, py: Python<'py>, t_s: f64) -> PyResult<Bound<'py, PyArray1<f64>>> {
        if !t_s.is_finite() {
            return Err(value_error(format!("`t_s` = {t_s}: not finite")));
        }
        Ok(vector(py, self.traj.sample(t_s)))
    }

    /// Time of the last waypoint or event, s.
    #[getter]
    fn end_time_s(&self) -> f64 {
        self.traj.end_time()
    }

    /// The trajectory as JSON text (``trajectory.json``).
    fn to_json(&self) -> PyResult<String> {
        self.limbs
            .within(|| serde_json::to_string_pretty(&self.traj))
            .map_err(|e| crate::errors::OutputError::new_err(format!("encoding: {e}")))
    }

    fn __repr__(&self) -> String {
        format!(
            "<climb.Trajectory {} joints, {} waypoints, {} events, ends at {:.3} s>",
            self.traj.joints.len(),
            self.traj.waypoints.len(),
            self.traj.events.len(),
            self.traj.end_time()
        )
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScene>()?;
    m.add_class::<PyWorld>()?;
    m.add_class::<PyRobotState>()?;
    m.add_class::<PyTrajectory>()?;
    Ok(())
}
