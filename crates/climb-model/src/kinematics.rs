//! Forward kinematics (chained and product of exponentials), centre of mass, Jacobians and
//! gravity torques (§4.3 of the dissertation).

use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix3, Point3, Translation3, Unit, UnitQuaternion, Vector3,
};

use crate::error::ModelError;
use crate::model::{JointKind, LinkId, Model};

/// Standard gravity, m/s², pointing along −Z (Z is up everywhere in this workspace).
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// The gravity vector of the workspace's convention, m/s².
pub fn gravity_z_down() -> Vector3<f64> {
    Vector3::new(0.0, 0.0, -STANDARD_GRAVITY)
}

/// A unit twist ξ = (v, ω) in the root frame at q = 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Twist {
    /// Linear part v = −ω × p for a rotary joint through point p; the axis for a prismatic joint.
    pub v: Vector3<f64>,
    /// Angular part ω (unit axis), zero for a prismatic joint.
    pub w: Vector3<f64>,
}

impl Twist {
    /// A revolute twist about unit axis `w` through point `p`.
    pub fn revolute(w: Vector3<f64>, p: Point3<f64>) -> Twist {
        Twist {
            v: -w.cross(&p.coords),
            w,
        }
    }

    /// A point on the axis (the one nearest the origin) of a rotary twist.
    pub fn point(&self) -> Point3<f64> {
        Point3::from(self.w.cross(&self.v) / self.w.norm_squared().max(f64::MIN_POSITIVE))
    }

    /// exp(ξ̂ θ) as a rigid motion (Murray, Li & Sastry eq. 2.36).
    pub fn exp(&self, theta: f64) -> Isometry3<f64> {
        if self.w.norm_squared() == 0.0 {
            return Isometry3::from_parts(
                Translation3::from(self.v * theta),
                UnitQuaternion::identity(),
            );
        }
        let rot = UnitQuaternion::from_axis_angle(&Unit::new_unchecked(self.w), theta);
        let p = self.point();
        let t = p.coords - rot * p.coords;
        Isometry3::from_parts(Translation3::from(t), rot)
    }
}

/// Rigid motion of a joint frame by its coordinate.
fn joint_motion(kind: JointKind, axis: &Unit<Vector3<f64>>, q: f64) -> Isometry3<f64> {
    match kind {
        JointKind::Revolute | JointKind::Continuous => Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(axis, q),
        ),
        JointKind::Prismatic => Isometry3::from_parts(
            Translation3::from(axis.into_inner() * q),
            UnitQuaternion::identity(),
        ),
        JointKind::Fixed => Isometry3::identity(),
    }
}

impl Model {
    /// World poses of every link by chaining the URDF transforms: `world_from_link[i]`.
    pub fn link_poses(
        &self,
        world_from_root: &Isometry3<f64>,
        q: &[f64],
    ) -> Result<Vec<Isometry3<f64>>, ModelError> {
        self.check_q(q)?;
        let mut poses = vec![*world_from_root; self.links.len()];
        for j in &self.joints {
            let qj = j.dof.map(|d| q[d]).unwrap_or(0.0);
            poses[j.child.0] =
                poses[j.parent.0] * j.parent_from_joint * joint_motion(j.kind, &j.axis, qj);
        }
        Ok(poses)
    }

    /// Unit twists of every DOF in the root frame at q = 0 (the ξ_i of eq. 4.4–4.5).
    pub fn twists(&self) -> Vec<Twist> {
        let zero = self
            .link_poses(&Isometry3::identity(), &self.zero_q())
            .expect("zero q has the right length");
        self.dof_joints
            .iter()
            .map(|&jid| {
                let j = &self.joints[jid.0];
                let frame = zero[j.parent.0] * j.parent_from_joint;
                let w = frame.rotation * j.axis.into_inner();
                match j.kind {
                    JointKind::Prismatic => Twist {
                        v: w,
                        w: Vector3::zeros(),
                    },
                    _ => Twist::revolute(w, Point3::from(frame.translation.vector)),
                }
            })
            .collect()
    }

    /// World poses of every link as a product of exponentials:
    /// g(q) = Π_{ancestor joints j} exp(ξ̂_j q_j) · g(0) (eq. 4.4–4.5).
    pub fn link_poses_poe(
        &self,
        world_from_root: &Isometry3<f64>,
        q: &[f64],
    ) -> Result<Vec<Isometry3<f64>>, ModelError> {
        self.check_q(q)?;
        let zero = self.link_poses(&Isometry3::identity(), &self.zero_q())?;
        let twists = self.twists();
        let mut out = Vec::with_capacity(self.links.len());
        for (i, g0) in zero.iter().enumerate() {
            let mut g = Isometry3::identity();
            for jid in self.chain_to(LinkId(i)) {
                let d = self.joints[jid.0].dof.expect("chain holds movable joints");
                g *= twists[d].exp(q[d]);
            }
            out.push(world_from_root * g * g0);
        }
        Ok(out)
    }

    /// Pose of one link in the world.
    pub fn link_pose(
        &self,
        world_from_root: &Isometry3<f64>,
        q: &[f64],
        link: LinkId,
    ) -> Result<Isometry3<f64>, ModelError> {
        Ok(self.link_poses(world_from_root, q)?[link.0])
    }

    /// Whole-body centre of mass in the world, c = Σ mᵢ cᵢ / Σ mᵢ.
    /// Fails when the total mass is not positive.
    pub fn center_of_mass(
        &self,
        world_from_root: &Isometry3<f64>,
        q: &[f64],
    ) -> Result<Point3<f64>, ModelError> {
        let poses = self.link_poses(world_from_root, q)?;
        self.center_of_mass_from_poses(&poses)
    }

    /// Centre of mass from already computed link poses.
    pub fn center_of_mass_from_poses(
        &self,
        poses: &[Isometry3<f64>],
    ) -> Result<Point3<f64>, ModelError> {
        let m = self.total_mass();
        if m <= 0.0 {
            return Err(ModelError::Kinematics(format!(
                "total mass is {m} kg; the centre of mass is undefined"
            )));
        }
        let mut sum = Vector3::zeros();
        for (l, p) in self.links.iter().zip(poses) {
            sum += (p * l.inertial.com_in_link).coords * l.inertial.mass_kg;
        }
        Ok(Point3::from(sum / m))
    }

    /// World position and unit axis of every DOF's joint.
    pub fn joint_axes(&self, poses: &[Isometry3<f64>]) -> Vec<(Point3<f64>, Vector3<f64>)> {
        self.dof_joints
            .iter()
            .map(|&jid| {
                let j = &self.joints[jid.0];
                let frame = poses[j.parent.0] * j.parent_from_joint;
                (
                    Point3::from(frame.translation.vector),
                    frame.rotation * j.axis.into_inner(),
                )
            })
            .collect()
    }

    /// Geometric Jacobian (6 × dof, world frame, base fixed) of a point on a link: rows 0–2
    /// map q̇ to the point's linear velocity, rows 3–5 to the link's angular velocity.
    pub fn jacobian(
        &self,
        world_from_root: &Isometry3<f64>,
        q: &[f64],
        link: LinkId,
        point_in_link: &Point3<f64>,
    ) -> Result<DMatrix<f64>, ModelError> {
        let poses = self.link_poses(world_from_root, q)?;
        Ok(self.jacobian_from_poses(&poses, link, point_in_link))
    }

    /// [`Model::jacobian`] from already computed link poses.
    pub fn jacobian_from_poses(
        &self,
        poses: &[Isometry3<f64>],
        link: LinkId,
        point_in_link: &Point3<f64>,
    ) -> DMatrix<f64> {
        let p = poses[link.0] * point_in_link;
        let axes = self.joint_axes(poses);
        let mut jac = DMatrix::zeros(6, self.dof());
        for jid in self.chain_to(link) {
            let j = &self.joints[jid.0];
            let d = j.dof.expect("movable");
            let (o, a) = axes[d];
            let (lin, ang) = match j.kind {
                JointKind::Prismatic => (a, Vector3::zeros()),
                _ => (a.cross(&(p - o)), a),
            };
            jac.fixed_view_mut::<3, 1>(0, d).copy_from(&lin);
            jac.fixed_view_mut::<3, 1>(3, d).copy_from(&ang);
        }
        jac
    }

    /// Joint torques (forces for prismatic joints) the actuators must supply to hold pose `q`
    /// against gravity `g` with the root held fixed: τ_j = −Σ_{links i distal to j} (a_j × (cᵢ − o_j)) · mᵢ g.
    pub fn gravity_torques(
        &self,
        world_from_root: &Isometry3<f64>,
        q: &[f64],
        g: &Vector3<f64>,
    ) -> Result<DVector<f64>, ModelError> {
        let poses = self.link_poses(world_from_root, q)?;
        Ok(self.gravity_torques_from_poses(&poses, g))
    }

    /// [`Model::gravity_torques`] from already computed link poses.
    pub fn gravity_torques_from_poses(
        &self,
        poses: &[Isometry3<f64>],
        g: &Vector3<f64>,
    ) -> DVector<f64> {
        let axes = self.joint_axes(poses);
        // Mass and first moment of each subtree, accumulated leaf to root.
        let mut mass = vec![0.0; self.links.len()];
        let mut moment = vec![Vector3::zeros(); self.links.len()];
        for (i, l) in self.links.iter().enumerate() {
            mass[i] = l.inertial.mass_kg;
            moment[i] = (poses[i] * l.inertial.com_in_link).coords * l.inertial.mass_kg;
        }
        for j in self.joints.iter().rev() {
            mass[j.parent.0] += mass[j.child.0];
            let m = moment[j.child.0];
            moment[j.parent.0] += m;
        }
        let mut tau = DVector::zeros(self.dof());
        for &jid in &self.dof_joints {
            let j = &self.joints[jid.0];
            let d = j.dof.expect("movable");
            let (o, a) = axes[d];
            let c = j.child.0;
            // Gravity force and its moment about the joint origin for the whole subtree.
            let f = g * mass[c];
            let moment_about_o = (moment[c] - o.coords * mass[c]).cross(g);
            let generalized = match j.kind {
                JointKind::Prismatic => a.dot(&f),
                _ => a.dot(&moment_about_o),
            };
            tau[d] = -generalized;
        }
        tau
    }

    /// Static joint torques of a robot held at points by known forces: τ = G(q) − Σᵢ Jᵢ(q)ᵀ fᵢ,
    /// with G the fixed-root [`Model::gravity_torques_from_poses`], Jᵢ the linear Jacobian of
    /// point i (given in its link's frame) and fᵢ the force the environment applies there.
    /// The servo's gravity compensation and the planners' torque checks both use this one.
    pub fn holding_torques_from_poses(
        &self,
        poses: &[Isometry3<f64>],
        g: &Vector3<f64>,
        contacts: &[(LinkId, Point3<f64>, Vector3<f64>)],
    ) -> DVector<f64> {
        let mut tau = self.gravity_torques_from_poses(poses, g);
        for (link, point_in_link, f) in contacts {
            let jac = self.jacobian_from_poses(poses, *link, point_in_link);
            tau -= jac.rows(0, 3).transpose() * f;
        }
        tau
    }

    /// Rotational inertia of the whole body about its centre of mass, world axes.
    pub fn composite_inertia(&self, poses: &[Isometry3<f64>]) -> Result<Matrix3<f64>, ModelError> {
        let c = self.center_of_mass_from_poses(poses)?;
        let mut total = Matrix3::zeros();
        for (l, p) in self.links.iter().zip(poses) {
            let r = p.rotation.to_rotation_matrix();
            let d = (p * l.inertial.com_in_link) - c;
            let m = l.inertial.mass_kg;
            total += r.matrix() * l.inertial.inertia_kg_m2 * r.matrix().transpose()
                + m * (Matrix3::identity() * d.norm_squared() - d * d.transpose());
        }
        Ok(total)
    }
}

/// The cross-product matrix of `v`: `skew(v) * u = v × u`.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Grip forces on the robot that balance its weight, distributed over the gripping limbs as in
/// §5.2 (F = A⁺B): the weighted minimum-norm solution of Σ fᵢ = −m g, Σ (pᵢ − c) × fᵢ = 0,
/// minimising Σ |fᵢ|² / wᵢ. A share wᵢ → 0 unloads limb i (used before a release).
/// `points` are the grip points in the world, `weights` their shares; returns one force each.
/// With two grips the moment about the line through them cannot be balanced and the
/// pseudo-inverse returns the least-squares solution.
pub fn distribute_weight(
    points: &[Point3<f64>],
    weights: &[f64],
    cog: &Point3<f64>,
    weight_force: &Vector3<f64>,
) -> Vec<Vector3<f64>> {
    let n = points.len();
    if n == 0 {
        return Vec::new();
    }
    let mut a = DMatrix::zeros(6, 3 * n);
    for (i, p) in points.iter().enumerate() {
        a.fixed_view_mut::<3, 3>(0, 3 * i)
            .copy_from(&Matrix3::identity());
        a.fixed_view_mut::<3, 3>(3, 3 * i)
            .copy_from(&skew(&(p - cog)));
    }
    let mut b = DVector::zeros(6);
    b.fixed_rows_mut::<3>(0).copy_from(&(-weight_force));
    let w = DMatrix::from_diagonal(&DVector::from_iterator(
        3 * n,
        weights.iter().flat_map(|&w| [w; 3]),
    ));
    let awa = &a * &w * a.transpose();
    // Relative singular-value cut-off of the pseudo-inverse: far above rounding (1e-16), far
    // below the smallest genuine singular value of a hang (≈ 1e-4 relative for grips 7 cm apart).
    const PINV_RCOND: f64 = 1e-9;
    let scale = awa.abs().max().max(f64::MIN_POSITIVE);
    let pinv = awa
        .pseudo_inverse(PINV_RCOND * scale)
        .unwrap_or_else(|_| DMatrix::zeros(6, 6));
    let f = &w * a.transpose() * pinv * b;
    (0..n)
        .map(|i| Vector3::new(f[3 * i], f[3 * i + 1], f[3 * i + 2]))
        .collect()
}
