//! `climb.Model`: a URDF loaded into the immutable robot model (climb-model), with forward
//! kinematics, centre of mass, Jacobians, gravity torques and the analytic limb IK of the
//! climbing robot (climb-robot).

use crate::convert::{self, f64_vec, point3, pose, pose_array, poses_array, vector};
use crate::errors::{PyResultExt, key_error};
use climb_model::{LinkId, LoadOptions, Model};
use climb_robot::ClimbingRobot;
use nalgebra::{Isometry3, Point3, Vector3};
use numpy::{PyArray1, PyArray2, PyArray3};
use pyo3::prelude::*;
use std::path::PathBuf;
use std::sync::Arc;

/// A robot model loaded from a URDF: links, joints, limits and masses, immutable.
///
/// Joint vectors ``q_rad`` list the movable joints in the URDF's order (``joint_names``).
/// Poses are 4x4 homogeneous matrices (float64) in metres; ``root_pose`` defaults to the
/// identity (the root link at the world origin).
#[pyclass(name = "Model", module = "climb", frozen)]
pub struct PyModel {
    pub model: Arc<Model>,
}

impl PyModel {
    pub fn link(&self, name: &str) -> PyResult<LinkId> {
        self.model.link_id(name).map_err(|_| {
            key_error(format!(
                "unknown link `{name}` (the model `{}` has {} links)",
                self.model.name,
                self.model.links.len()
            ))
        })
    }

    pub fn q(&self, q: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        f64_vec(q, "q_rad", Some(self.model.dof()))
    }

    fn root(root_pose: Option<&Bound<'_, PyAny>>) -> PyResult<Isometry3<f64>> {
        root_pose
            .map(|p| pose(p, "root_pose"))
            .transpose()
            .map(|p| p.unwrap_or_else(Isometry3::identity))
    }

    fn robot(&self) -> PyResult<ClimbingRobot> {
        ClimbingRobot::for_model(Arc::clone(&self.model)).py_err()
    }

    /// The climbing robot and the chain of its limb named `name` (the robot's own name for
    /// it, as its climbing description says, or the slot's: ``l_hand``, …).
    fn limb_chain(&self, name: &str) -> PyResult<climb_model::ik::Chain> {
        let robot = self.robot()?;
        let l = match robot.description().limb_named(name) {
            Some(l) => l,
            None => {
                let names: Vec<&str> = climb_robot::Limb::ALL
                    .iter()
                    .map(|&l| robot.limb_name(l))
                    .collect();
                return Err(key_error(format!(
                    "unknown limb `{name}` (this robot's limbs: {})",
                    names.join(", ")
                )));
            }
        };
        robot.chain(l).py_err()
    }
}

#[pymethods]
impl PyModel {
    /// Load a URDF file. ``package_path``: extra folders for ``package://`` URIs (besides the
    /// URDF's own package and ``ROS_PACKAGE_PATH``). ``lenient``: accept placeholder inertias
    /// with a warning (``warnings``), as ``climb inspect`` does.
    #[staticmethod]
    #[pyo3(signature = (urdf_path, package_path = None, lenient = false))]
    fn load(
        py: Python<'_>,
        urdf_path: PathBuf,
        package_path: Option<Vec<PathBuf>>,
        lenient: bool,
    ) -> PyResult<PyModel> {
        let mut opt = if lenient {
            LoadOptions::lenient_from_env()
        } else {
            LoadOptions::from_env()
        };
        opt.package_roots.extend(package_path.unwrap_or_default());
        let model = py
            .detach(|| Model::from_urdf_file(&urdf_path, &opt))
            .py_err()?;
        Ok(PyModel {
            model: Arc::new(model),
        })
    }

    /// The robot's name (the URDF's ``<robot name>``).
    #[getter]
    fn name(&self) -> String {
        self.model.name.clone()
    }

    /// Number of movable joints (the length of ``q_rad``).
    #[getter]
    fn dof(&self) -> usize {
        self.model.dof()
    }

    /// Movable joints in ``q`` order.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.model
            .dof_names()
            .iter()
            .map(|s| s.to_string())
            .collect()
    }

    /// Every link, root first (the order of ``link_poses``).
    #[getter]
    fn link_names(&self) -> Vec<String> {
        self.model.links.iter().map(|l| l.name.clone()).collect()
    }

    /// Total mass, kg.
    #[getter]
    fn total_mass_kg(&self) -> f64 {
        self.model.total_mass()
    }

    /// Lower position limits in ``q`` order, rad (shape (dof,)).
    #[getter]
    fn lower_rad<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(
            py,
            self.model.position_limits().iter().map(|l| l.0).collect(),
        )
    }

    /// Upper position limits in ``q`` order, rad (shape (dof,)).
    #[getter]
    fn upper_rad<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(
            py,
            self.model.position_limits().iter().map(|l| l.1).collect(),
        )
    }

    /// Actuator effort limits in ``q`` order, N·m (shape (dof,)).
    #[getter]
    fn effort_nm<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let v = self
            .model
            .dof_joints
            .iter()
            .map(|j| self.model.joint(*j).limits.effort)
            .collect();
        vector(py, v)
    }

    /// Speed limits in ``q`` order, rad/s (shape (dof,)).
    #[getter]
    fn velocity_rad_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let v = self
            .model
            .dof_joints
            .iter()
            .map(|j| self.model.joint(*j).limits.velocity)
            .collect();
        vector(py, v)
    }

    /// Problems that did not stop the model from loading.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.model.warnings.clone()
    }

    /// The zero joint vector, rad (shape (dof,)).
    fn zero_q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        vector(py, self.model.zero_q())
    }

    /// Index of a joint in ``q``; ``KeyError`` for a joint that is not movable or not there.
    fn dof_index(&self, joint: &str) -> PyResult<usize> {
        self.model.dof_index(joint).map_err(|_| {
            key_error(format!(
                "unknown joint `{joint}` (the model `{}` has {} movable joints)",
                self.model.name,
                self.model.dof()
            ))
        })
    }

    /// World poses of every link at ``q_rad`` (forward kinematics): shape (links, 4, 4).
    #[pyo3(signature = (q_rad, root_pose = None))]
    fn link_poses<'py>(
        &self,
        py: Python<'py>,
        q_rad: &Bound<'py, PyAny>,
        root_pose: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let q = self.q(q_rad)?;
        let p = self
            .model
            .link_poses(&Self::root(root_pose)?, &q)
            .py_err()?;
        Ok(poses_array(py, &p))
    }

    /// World pose of one link at ``q_rad``: shape (4, 4).
    #[pyo3(signature = (link, q_rad, root_pose = None))]
    fn link_pose<'py>(
        &self,
        py: Python<'py>,
        link: &str,
        q_rad: &Bound<'py, PyAny>,
        root_pose: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let id = self.link(link)?;
        let q = self.q(q_rad)?;
        let p = self
            .model
            .link_pose(&Self::root(root_pose)?, &q, id)
            .py_err()?;
        Ok(pose_array(py, &p))
    }

    /// Whole-body centre of mass in the world at ``q_rad``, m: shape (3,).
    #[pyo3(signature = (q_rad, root_pose = None))]
    fn center_of_mass<'py>(
        &self,
        py: Python<'py>,
        q_rad: &Bound<'py, PyAny>,
        root_pose: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.q(q_rad)?;
        let c = self
            .model
            .center_of_mass(&Self::root(root_pose)?, &q)
            .py_err()?;
        Ok(vector(py, vec![c.x, c.y, c.z]))
    }

    /// Geometric Jacobian of a point on a link (world frame, base fixed): shape (6, dof); rows
    /// 0–2 map q̇ (rad/s) to the point's linear velocity (m/s), rows 3–5 to the link's angular
    /// velocity (rad/s). ``point_in_link_m`` defaults to the link origin.
    #[pyo3(signature = (link, q_rad, point_in_link_m = None, root_pose = None))]
    fn jacobian<'py>(
        &self,
        py: Python<'py>,
        link: &str,
        q_rad: &Bound<'py, PyAny>,
        point_in_link_m: Option<&Bound<'py, PyAny>>,
        root_pose: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let id = self.link(link)?;
        let q = self.q(q_rad)?;
        let p = point_in_link_m
            .map(|p| point3(p, "point_in_link_m"))
            .transpose()?
            .unwrap_or_else(Point3::origin);
        let j = self
            .model
            .jacobian(&Self::root(root_pose)?, &q, id, &p)
            .py_err()?;
        let v: Vec<f64> = (0..6)
            .flat_map(|r| (0..j.ncols()).map(move |c| (r, c)))
            .map(|(r, c)| j[(r, c)])
            .collect();
        Ok(convert::matrix(py, 6, j.ncols(), v))
    }

    /// Joint torques holding ``q_rad`` against gravity with the root fixed, N·m: shape (dof,).
    /// ``gravity_m_s2`` defaults to (0, 0, −9.80665).
    #[pyo3(signature = (q_rad, root_pose = None, gravity_m_s2 = None))]
    fn gravity_torques<'py>(
        &self,
        py: Python<'py>,
        q_rad: &Bound<'py, PyAny>,
        root_pose: Option<&Bound<'py, PyAny>>,
        gravity_m_s2: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.q(q_rad)?;
        let g = match gravity_m_s2 {
            Some(g) => point3(g, "gravity_m_s2")?.coords,
            None => climb_model::gravity_z_down(),
        };
        let t = self
            .model
            .gravity_torques(&Self::root(root_pose)?, &q, &Vector3::from(g))
            .py_err()?;
        Ok(vector(py, t.iter().copied().collect()))
    }

    /// The joints of a limb's chain, root to tip: the order of the angles ``limb_ik`` returns.
    /// A limb is named by the robot's climbing description (``lf`` for the quadruped) or by
    /// its slot (``l_hand``, ``r_hand``, ``l_foot``, ``r_foot``).
    fn limb_joints(&self, limb_name: &str) -> PyResult<Vec<String>> {
        let chain = self.limb_chain(limb_name)?;
        let names = self.model.dof_names();
        Ok(chain.dofs.iter().map(|d| names[*d].to_string()).collect())
    }

    /// Limb IK: every branch inside the joint limits, as an array of shape (branches, joints
    /// of the limb). A chain of the KHR-3HV arm's structure (4 joints, §4.3.2) takes
    /// ``target`` as a position (3,) in its chain root's frame with the upper-arm yaw held at
    /// ``yaw_rad``; one of its leg's structure (6 joints) takes a 4x4 pose of the frame in its
    /// chain root's frame; any other chain takes a position (3,) and is solved numerically
    /// (damped least squares from several seeds).
    #[pyo3(signature = (limb_name, target, yaw_rad = 0.0))]
    fn limb_ik<'py>(
        &self,
        py: Python<'py>,
        limb_name: &str,
        target: &Bound<'py, PyAny>,
        yaw_rad: f64,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let chain = self.limb_chain(limb_name)?;
        use climb_model::ik::{ChainStructure, NumericOptions, Target, solve_limb};
        let branches = match chain.structure() {
            ChainStructure::Khr3hvArm => {
                let p = point3(target, "target")?;
                climb_model::ik::arm_position(&chain, &p, yaw_rad).py_err()?
            }
            ChainStructure::Khr3hvLeg => {
                let t = pose(target, "target")?;
                climb_model::ik::leg_pose(&chain, &t).py_err()?
            }
            ChainStructure::General => {
                let p = point3(target, "target")?;
                solve_limb(&chain, &Target::Position(p), &NumericOptions::default())
            }
        };
        let n = chain.dofs.len();
        let v: Vec<f64> = branches.iter().flatten().copied().collect();
        Ok(convert::matrix(py, branches.len(), n, v))
    }

    /// The tip pose of a limb's chain (in its root's frame) for the limb's joint angles:
    /// shape (4, 4). The inverse of ``limb_ik``.
    fn limb_fk<'py>(
        &self,
        py: Python<'py>,
        limb_name: &str,
        angles_rad: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let chain = self.limb_chain(limb_name)?;
        let a = f64_vec(angles_rad, "angles_rad", Some(chain.dofs.len()))?;
        Ok(pose_array(py, &chain.fk(&a)))
    }

    fn __repr__(&self) -> String {
        format!(
            "<climb.Model {:?}: {} links, {} movable joints, {:.3} kg>",
            self.model.name,
            self.model.links.len(),
            self.model.dof(),
            self.model.total_mass()
        )
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyModel>()
}
