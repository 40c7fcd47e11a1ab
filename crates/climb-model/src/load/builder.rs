//! Checking a parsed URDF and building the model from it.

use nalgebra::{Isometry3, Matrix3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::LoadOptions;
use super::messages::locate_offset;
use super::packages::mesh_candidates;
use crate::error::{Location, ModelError};
use crate::model::{
    Geometry, Inertial, Joint, JointId, JointKind, Limits, Link, LinkId, Model, Shape,
};

/// Builds a model from parsed URDF, with the text to locate what it rejects.
pub(super) struct Builder<'a> {
    /// The URDF text, as parsed.
    pub(super) text: &'a str,
    /// The file, for messages and relative mesh paths.
    pub(super) path: &'a Path,
    pub(super) options: &'a LoadOptions,
    /// What was accepted although suspect, for [`Model::warnings`].
    pub(super) warnings: std::cell::RefCell<Vec<String>>,
}

/// Principal moments are compared with this fraction of the largest one (rounding of the
/// printed inertia values; 1e-9 passes every real URDF we tried, e.g. −2e-22 next to 3e-6).
const INERTIA_REL_TOL: f64 = 1e-9;

impl Builder<'_> {
    /// Location of `<tag name="name"` in the text.
    fn locate(&self, tag: &str, name: &str) -> Option<Location> {
        let mut start = 0;
        while let Some(i) = self.text[start..].find(&format!("<{tag}")) {
            let at = start + i;
            let end = self.text[at..]
                .find('>')
                .map(|e| at + e)
                .unwrap_or(self.text.len());
            let head = &self.text[at..end];
            if head.contains(&format!("name=\"{name}\""))
                || head.contains(&format!("name='{name}'"))
            {
                return Some(locate_offset(self.text, at));
            }
            start = at + 1;
        }
        None
    }

    fn invalid(&self, tag: &str, name: &str, message: String) -> ModelError {
        ModelError::Invalid {
            path: self.path.to_path_buf(),
            location: self.locate(tag, name),
            message,
        }
    }

    fn finite(&self, tag: &str, name: &str, what: &str, values: &[f64]) -> Result<(), ModelError> {
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Err(self.invalid(
                tag,
                name,
                format!("{tag} `{name}`: {what} has a non-finite value `{v}`"),
            ));
        }
        Ok(())
    }

    fn pose(
        &self,
        tag: &str,
        name: &str,
        what: &str,
        p: &urdf_rs::Pose,
    ) -> Result<Isometry3<f64>, ModelError> {
        self.finite(tag, name, &format!("{what} xyz"), &p.xyz.0)?;
        self.finite(tag, name, &format!("{what} rpy"), &p.rpy.0)?;
        Ok(pose_to_iso(p))
    }

    /// The model of a parsed robot: its links in breadth-first order from the root, joints in
    /// the order of their child links, DOFs in file order.
    pub(super) fn build(&self, robot: urdf_rs::Robot) -> Result<Model, ModelError> {
        if robot.links.is_empty() {
            return Err(ModelError::Invalid {
                path: self.path.to_path_buf(),
                location: None,
                message: "the robot has no links".into(),
            });
        }
        let link_index = self.unique_names(&robot)?;
        let parent_of = self.parent_joints(&robot, &link_index)?;
        let root = self.root(&robot, &parent_of)?;
        let order = self.tree_order(&robot, &link_index, root)?;
        let mut new_index = vec![0usize; robot.links.len()];
        for (ni, &oi) in order.iter().enumerate() {
            new_index[oi] = ni;
        }

        let mut links = Vec::with_capacity(order.len());
        for &oi in &order {
            links.push(self.link(&robot.links[oi], &robot.materials)?);
        }
        // Joints in the order of their child links; DOFs in file order.
        let joint_order: Vec<usize> = order
            .iter()
            .skip(1)
            .map(|&l| parent_of[l].expect("non-root has a parent"))
            .collect();
        let mut joints = Vec::with_capacity(joint_order.len());
        let mut file_to_new = vec![0usize; robot.joints.len()];
        for (ni, &ji) in joint_order.iter().enumerate() {
            file_to_new[ji] = ni;
        }
        for &ji in &joint_order {
            let j = &robot.joints[ji];
            joints.push(self.joint(
                j,
                LinkId(new_index[link_index[j.parent.link.as_str()]]),
                LinkId(new_index[link_index[j.child.link.as_str()]]),
            )?);
        }
        let mut dof_joints = Vec::new();
        for &nj in &file_to_new {
            if joints[nj].kind.is_movable() {
                joints[nj].dof = Some(dof_joints.len());
                dof_joints.push(JointId(nj));
            }
        }
        for (i, j) in joints.iter().enumerate() {
            links[j.child.0].parent_joint = Some(JointId(i));
            links[j.parent.0].child_joints.push(JointId(i));
        }
        Ok(Model {
            name: robot.name.clone(),
            links,
            joints,
            dof_joints,
            source: None,
            warnings: self.warnings.take(),
        })
    }

    /// The file index of each link by name, once the names of links and of joints are known to
    /// be unique.
    fn unique_names<'r>(
        &self,
        robot: &'r urdf_rs::Robot,
    ) -> Result<HashMap<&'r str, usize>, ModelError> {
        let mut link_index: HashMap<&str, usize> = HashMap::new();
        for (i, l) in robot.links.iter().enumerate() {
            if link_index.insert(l.name.as_str(), i).is_some() {
                return Err(self.invalid(
                    "link",
                    &l.name,
                    format!("two links are named `{}`", l.name),
                ));
            }
        }
        let mut joint_names: HashMap<&str, usize> = HashMap::new();
        for (i, j) in robot.joints.iter().enumerate() {
            if joint_names.insert(j.name.as_str(), i).is_some() {
                return Err(self.invalid(
                    "joint",
                    &j.name,
                    format!("two joints are named `{}`", j.name),
                ));
            }
        }
        Ok(link_index)
    }

    /// The joint above each link (file indices), once parent and child of every joint exist
    /// and each child has one parent.
    fn parent_joints(
        &self,
        robot: &urdf_rs::Robot,
        link_index: &HashMap<&str, usize>,
    ) -> Result<Vec<Option<usize>>, ModelError> {
        let mut parent_of: Vec<Option<usize>> = vec![None; robot.links.len()];
        for (ji, j) in robot.joints.iter().enumerate() {
            let p = *link_index.get(j.parent.link.as_str()).ok_or_else(|| {
                self.invalid(
                    "joint",
                    &j.name,
                    format!(
                        "joint `{}` names an unknown parent link `{}`",
                        j.name, j.parent.link
                    ),
                )
            })?;
            let c = *link_index.get(j.child.link.as_str()).ok_or_else(|| {
                self.invalid(
                    "joint",
                    &j.name,
                    format!(
                        "joint `{}` names an unknown child link `{}`",
                        j.name, j.child.link
                    ),
                )
            })?;
            if p == c {
                return Err(self.invalid(
                    "joint",
                    &j.name,
                    format!(
                        "joint `{}` connects link `{}` to itself",
                        j.name, j.parent.link
                    ),
                ));
            }
            if let Some(other) = parent_of[c] {
                return Err(self.invalid(
                    "joint",
                    &j.name,
                    format!(
                        "link `{}` is the child of two joints, `{}` and `{}` (a URDF must be a tree)",
                        j.child.link, robot.joints[other].name, j.name
                    ),
                ));
            }
            parent_of[c] = Some(ji);
        }
        Ok(parent_of)
    }

    /// The one link without a parent joint.
    fn root(
        &self,
        robot: &urdf_rs::Robot,
        parent_of: &[Option<usize>],
    ) -> Result<usize, ModelError> {
        let roots: Vec<usize> = (0..robot.links.len())
            .filter(|&i| parent_of[i].is_none())
            .collect();
        if roots.is_empty() {
            return Err(ModelError::Invalid {
                path: self.path.to_path_buf(),
                location: None,
                message:
                    "the joints form a cycle: every link has a parent, so there is no root link"
                        .into(),
            });
        }
        if roots.len() > 1 {
            let names: Vec<String> = roots
                .iter()
                .map(|&i| format!("`{}`", robot.links[i].name))
                .collect();
            return Err(self.invalid(
                "link",
                &robot.links[roots[1]].name,
                format!(
                    "the URDF has {} root links ({}); it must have exactly one",
                    roots.len(),
                    names.join(", ")
                ),
            ));
        }
        Ok(roots[0])
    }

    /// The links' file indices in breadth-first order from the root; links not reached lie on
    /// a cycle.
    fn tree_order(
        &self,
        robot: &urdf_rs::Robot,
        link_index: &HashMap<&str, usize>,
        root: usize,
    ) -> Result<Vec<usize>, ModelError> {
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
        for (ji, j) in robot.joints.iter().enumerate() {
            children[link_index[j.parent.link.as_str()]].push(ji);
        }
        let mut order = vec![root];
        let mut k = 0;
        while k < order.len() {
            let l = order[k];
            for &ji in &children[l] {
                order.push(link_index[robot.joints[ji].child.link.as_str()]);
            }
            k += 1;
        }
        if order.len() != robot.links.len() {
            let lost = (0..robot.links.len())
                .find(|i| !order.contains(i))
                .unwrap_or(0);
            return Err(self.invalid(
                "link",
                &robot.links[lost].name,
                format!(
                    "link `{}` lies on a cycle of joints and cannot be reached from the root `{}`",
                    robot.links[lost].name, robot.links[root].name
                ),
            ));
        }
        Ok(order)
    }

    fn link(&self, l: &urdf_rs::Link, materials: &[urdf_rs::Material]) -> Result<Link, ModelError> {
        let i = &l.inertial;
        let m = i.mass.value;
        let inertia = [
            i.inertia.ixx,
            i.inertia.ixy,
            i.inertia.ixz,
            i.inertia.iyy,
            i.inertia.iyz,
            i.inertia.izz,
        ];
        self.finite("link", &l.name, "mass", &[m])?;
        self.finite("link", &l.name, "inertia", &inertia)?;
        let com = self.pose("link", &l.name, "inertial origin", &i.origin)?;
        let i_local = Matrix3::new(
            inertia[0], inertia[1], inertia[2], inertia[1], inertia[3], inertia[4], inertia[2],
            inertia[4], inertia[5],
        );
        self.check_inertial(&l.name, m, &inertia, &i_local)?;
        let rot = com.rotation.to_rotation_matrix();
        let inertia_kg_m2 = rot.matrix() * i_local * rot.matrix().transpose();
        let mut visuals = Vec::new();
        for v in &l.visual {
            // A visual's own colour, else the robot-level material it names.
            let rgba = v.material.as_ref().and_then(|m| {
                m.color.as_ref().map(|c| c.rgba.0).or_else(|| {
                    materials
                        .iter()
                        .find(|g| g.name == m.name)
                        .and_then(|g| g.color.as_ref())
                        .map(|c| c.rgba.0)
                })
            });
            visuals.push(self.geometry(&l.name, &v.origin, &v.geometry, rgba)?);
        }
        let mut collisions = Vec::new();
        for c in &l.collision {
            collisions.push(self.geometry(&l.name, &c.origin, &c.geometry, None)?);
        }
        let massless = m == 0.0;
        Ok(Link {
            name: l.name.clone(),
            inertial: Inertial {
                mass_kg: m,
                com_in_link: Point3::from(com.translation.vector),
                inertia_kg_m2: if massless {
                    Matrix3::zeros()
                } else {
                    inertia_kg_m2
                },
            },
            visuals,
            collisions,
            parent_joint: None,
            child_joints: Vec::new(),
        })
    }

    /// A mass and inertia that can be simulated: errors for a negative mass or principal
    /// moment, warnings where the options accept them or a moment breaks the triangle
    /// inequality.
    fn check_inertial(
        &self,
        name: &str,
        m: f64,
        inertia: &[f64; 6],
        i_local: &Matrix3<f64>,
    ) -> Result<(), ModelError> {
        let has_inertia = inertia.iter().any(|v| *v != 0.0);
        let lenient = self.options.lenient_inertials;
        if m == 0.0 && has_inertia && lenient {
            self.warnings.borrow_mut().push(format!(
                "{}: link `{name}` has mass 0 with a non-zero inertia; loaded as a massless frame",
                self.path.display(),
            ));
        } else if m < 0.0 || (m == 0.0 && has_inertia) {
            return Err(self.invalid(
                "link",
                name,
                format!(
                    "link `{name}` has a non-positive mass `{m}` kg (omit <inertial> for a massless frame)"
                ),
            ));
        }
        if m > 0.0 {
            // Principal moments must be non-negative (an error) and obey the triangle
            // inequality (a warning: many published URDFs carry placeholder inertias).
            let eig = i_local.symmetric_eigen().eigenvalues;
            let tol = INERTIA_REL_TOL * eig.iter().map(|v| v.abs()).fold(0.0, f64::max);
            let (a, b, c) = (eig[0], eig[1], eig[2]);
            let moments = format!("principal moments {a:.3e}, {b:.3e}, {c:.3e} kg·m²");
            if (a < -tol || b < -tol || c < -tol) && lenient {
                self.warnings.borrow_mut().push(format!(
                    "{}: link `{name}`: inertia has a negative principal moment ({moments}); kept as written",
                    self.path.display(),
                ));
            } else if a < -tol || b < -tol || c < -tol {
                return Err(self.invalid(
                    "link",
                    name,
                    format!("link `{name}` has an impossible inertia: {moments}, one is negative"),
                ));
            }
            if a + b < c - tol || a + c < b - tol || b + c < a - tol {
                self.warnings.borrow_mut().push(format!(
                    "{}: link `{name}`: inertia violates the triangle inequality ({moments})",
                    self.path.display(),
                ));
            }
        }
        Ok(())
    }

    fn geometry(
        &self,
        link: &str,
        origin: &urdf_rs::Pose,
        g: &urdf_rs::Geometry,
        rgba: Option<[f64; 4]>,
    ) -> Result<Geometry, ModelError> {
        let iso = self.pose("link", link, "geometry origin", origin)?;
        let positive = |what: &str, v: &[f64]| -> Result<(), ModelError> {
            self.finite("link", link, what, v)?;
            if let Some(x) = v.iter().find(|x| **x < 0.0) {
                return Err(self.invalid(
                    "link",
                    link,
                    format!("link `{link}`: {what} must not be negative, got `{x}`"),
                ));
            }
            Ok(())
        };
        let shape = match g {
            urdf_rs::Geometry::Box { size } => {
                positive("box size", &size.0)?;
                Shape::Box {
                    size_m: Vector3::from(size.0),
                }
            }
            urdf_rs::Geometry::Cylinder { radius, length } => {
                positive("cylinder", &[*radius, *length])?;
                Shape::Cylinder {
                    radius_m: *radius,
                    length_m: *length,
                }
            }
            urdf_rs::Geometry::Capsule { radius, length } => {
                positive("capsule", &[*radius, *length])?;
                Shape::Capsule {
                    radius_m: *radius,
                    length_m: *length,
                }
            }
            urdf_rs::Geometry::Sphere { radius } => {
                positive("sphere radius", &[*radius])?;
                Shape::Sphere { radius_m: *radius }
            }
            urdf_rs::Geometry::Mesh { filename, scale } => {
                let scale = scale.as_ref().map(|s| s.0).unwrap_or([1.0; 3]);
                self.finite("link", link, "mesh scale", &scale)?;
                let path = self.resolve_mesh(link, filename)?;
                Shape::Mesh {
                    uri: filename.clone(),
                    path,
                    scale: Vector3::from(scale),
                }
            }
        };
        Ok(Geometry {
            link_from_geometry: iso,
            shape,
            rgba,
        })
    }

    fn resolve_mesh(&self, link: &str, uri: &str) -> Result<PathBuf, ModelError> {
        let candidates = mesh_candidates(uri, self.path, &self.options.package_roots);
        if let Some(found) = candidates.iter().find(|p| p.is_file()) {
            return Ok(found.clone());
        }
        if self.options.allow_missing_meshes {
            self.warnings.borrow_mut().push(format!(
                "{}: mesh `{uri}` of link `{link}` not found (looked for {}); loaded without it",
                self.path.display(),
                candidates
                    .iter()
                    .take(4)
                    .map(|p| format!("`{}`", p.display()))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
            return Ok(candidates
                .into_iter()
                .next()
                .unwrap_or_else(|| PathBuf::from(uri)));
        }
        Err(ModelError::MissingMesh {
            path: self.path.to_path_buf(),
            location: self.locate("link", link),
            link: link.to_string(),
            uri: uri.to_string(),
            looked: candidates,
        })
    }

    fn joint(
        &self,
        j: &urdf_rs::Joint,
        parent: LinkId,
        child: LinkId,
    ) -> Result<Joint, ModelError> {
        let kind = match j.joint_type {
            urdf_rs::JointType::Revolute => JointKind::Revolute,
            urdf_rs::JointType::Continuous => JointKind::Continuous,
            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
            urdf_rs::JointType::Fixed => JointKind::Fixed,
            ref other => {
                return Err(self.invalid(
                    "joint",
                    &j.name,
                    format!("joint `{}` has type `{}`, which this model does not support (use revolute, continuous, prismatic or fixed)", j.name, format!("{other:?}").to_lowercase()),
                ));
            }
        };
        let origin = self.pose("joint", &j.name, "origin", &j.origin)?;
        self.finite("joint", &j.name, "axis", &j.axis.xyz.0)?;
        let axis_v = Vector3::from(j.axis.xyz.0);
        let axis = if kind.is_movable() {
            Unit::try_new(axis_v, 1e-12).ok_or_else(|| {
                self.invalid(
                    "joint",
                    &j.name,
                    format!("joint `{}` has a zero axis", j.name),
                )
            })?
        } else {
            Unit::try_new(axis_v, 1e-12).unwrap_or(Vector3::x_axis())
        };
        let l = &j.limit;
        let (lower, upper) = match kind {
            JointKind::Continuous | JointKind::Fixed => (f64::NEG_INFINITY, f64::INFINITY),
            _ => {
                if l.lower.is_nan() || l.upper.is_nan() {
                    return Err(self.invalid(
                        "joint",
                        &j.name,
                        format!("joint `{}`: limit is not a number", j.name),
                    ));
                }
                if l.lower > l.upper {
                    return Err(self.invalid(
                        "joint",
                        &j.name,
                        format!(
                            "joint `{}`: lower limit `{}` is above upper limit `{}`",
                            j.name, l.lower, l.upper
                        ),
                    ));
                }
                (l.lower, l.upper)
            }
        };
        if l.effort.is_nan() || l.velocity.is_nan() || l.effort < 0.0 || l.velocity < 0.0 {
            return Err(self.invalid(
                "joint",
                &j.name,
                format!(
                    "joint `{}`: effort `{}` and velocity `{}` must be non-negative numbers",
                    j.name, l.effort, l.velocity
                ),
            ));
        }
        let (damping, friction) = j
            .dynamics
            .as_ref()
            .map(|d| (d.damping, d.friction))
            .unwrap_or((0.0, 0.0));
        self.finite("joint", &j.name, "dynamics", &[damping, friction])?;
        Ok(Joint {
            name: j.name.clone(),
            kind,
            parent,
            child,
            parent_from_joint: origin,
            axis,
            limits: Limits {
                lower,
                upper,
                effort: l.effort,
                velocity: l.velocity,
            },
            damping,
            friction,
            dof: None,
        })
    }
}

fn pose_to_iso(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [r, pi, y] = p.rpy.0;
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(r, pi, y),
    )
}
