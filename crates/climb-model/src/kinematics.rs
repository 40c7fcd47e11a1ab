//! Forward kinematics (chained and product of exponentials), centre of mass, Jacobians and
//! gravity torques (§4.3 of the dissertation).

use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix3, Matrix6, Point3, Translation3, Unit, UnitQuaternion,
    Vector3, Vector6,
};

use std::ops::AddAssign;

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
        let mut poses = Vec::with_capacity(self.links.len());
        self.link_poses_into(world_from_root, q, &mut poses)?;
        Ok(poses)
    }

    /// [`Model::link_poses`] into `poses` (cleared first), reusing its allocation.
    pub fn link_poses_into(
        &self,
        world_from_root: &Isometry3<f64>,
        q: &[f64],
        poses: &mut Vec<Isometry3<f64>>,
    ) -> Result<(), ModelError> {
        self.check_q(q)?;
        poses.clear();
        poses.resize(self.links.len(), *world_from_root);
        for j in &self.joints {
            let qj = j.dof.map(|d| q[d]).unwrap_or(0.0);
            poses[j.child.0] =
                poses[j.parent.0] * j.parent_from_joint * joint_motion(j.kind, &j.axis, qj);
        }
        Ok(())
    }

    /// [`Model::link_poses_into`], also leaving every joint's frame in the world
    /// (`world_from_joint[j]`, its parent link's pose times `parent_from_joint`) in `frames`
    /// for [`Model::joint_axes_from_frames`].
    pub fn link_poses_and_frames_into(
        &self,
        world_from_root: &Isometry3<f64>,
        q: &[f64],
        poses: &mut Vec<Isometry3<f64>>,
        frames: &mut Vec<Isometry3<f64>>,
    ) -> Result<(), ModelError> {
        self.check_q(q)?;
        poses.clear();
        poses.resize(self.links.len(), *world_from_root);
        frames.clear();
        for j in &self.joints {
            let qj = j.dof.map(|d| q[d]).unwrap_or(0.0);
            let frame = poses[j.parent.0] * j.parent_from_joint;
            frames.push(frame);
            poses[j.child.0] = frame * joint_motion(j.kind, &j.axis, qj);
        }
        Ok(())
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
        let mut axes = Vec::with_capacity(self.dof());
        self.joint_axes_into(poses, &mut axes);
        axes
    }

    /// [`Model::joint_axes`] from the joint frames of [`Model::link_poses_and_frames_into`].
    pub fn joint_axes_from_frames(
        &self,
        frames: &[Isometry3<f64>],
        axes: &mut Vec<(Point3<f64>, Vector3<f64>)>,
    ) {
        axes.clear();
        axes.extend(self.dof_joints.iter().map(|&jid| {
            let frame = &frames[jid.0];
            (
                Point3::from(frame.translation.vector),
                frame.rotation * self.joints[jid.0].axis.into_inner(),
            )
        }));
    }

    /// [`Model::joint_axes`] into `axes` (cleared first), reusing its allocation.
    pub fn joint_axes_into(
        &self,
        poses: &[Isometry3<f64>],
        axes: &mut Vec<(Point3<f64>, Vector3<f64>)>,
    ) {
        axes.clear();
        axes.extend(self.dof_joints.iter().map(|&jid| {
            let j = &self.joints[jid.0];
            let frame = poses[j.parent.0] * j.parent_from_joint;
            (
                Point3::from(frame.translation.vector),
                frame.rotation * j.axis.into_inner(),
            )
        }));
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
        self.gravity_torques_with_axes(poses, &self.joint_axes(poses), g)
    }

    /// [`Model::gravity_torques_from_poses`] with the joint axes ([`Model::joint_axes`])
    /// already computed.
    pub fn gravity_torques_with_axes(
        &self,
        poses: &[Isometry3<f64>],
        axes: &[(Point3<f64>, Vector3<f64>)],
        g: &Vector3<f64>,
    ) -> DVector<f64> {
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
        let axes = self.joint_axes(poses);
        let mut tau = self.gravity_torques_with_axes(poses, &axes, g);
        // Jᵢᵀ fᵢ column by column along the chain of each held link (the other columns of Jᵢ
        // are zero): the linear part of joint d's column is a × (p − o), or a if prismatic.
        for (link, point_in_link, f) in contacts {
            let p = poses[link.0] * point_in_link;
            for jid in self.chain_to(*link) {
                let j = &self.joints[jid.0];
                let d = j.dof.expect("movable");
                let (o, a) = axes[d];
                let lin = match j.kind {
                    JointKind::Prismatic => a,
                    _ => a.cross(&(p - o)),
                };
                tau[d] -= lin.dot(f);
            }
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
    assert_eq!(
        points.len(),
        weights.len(),
        "distribute_weight: one weight per grip point"
    );
    if points.is_empty() {
        return Vec::new();
    }
    // A = [A₁ … Aₙ] with Aᵢ = [I; [rᵢ]ₓ] (6 × 3), rᵢ = pᵢ − c, and W = diag(wᵢ I):
    // F = W Aᵀ (A W Aᵀ)⁺ B, with A W Aᵀ = Σ wᵢ Aᵢ Aᵢᵀ summed block by block in fixed size
    // (a 6 × 6 system, whatever the number of grips).
    let mut awa = Matrix6::zeros();
    for (p, &w) in points.iter().zip(weights) {
        let s = skew(&(p - cog));
        let ws = s * w;
        awa.fixed_view_mut::<3, 3>(0, 0)
            .add_assign(Matrix3::identity() * w);
        awa.fixed_view_mut::<3, 3>(0, 3).add_assign(ws.transpose());
        awa.fixed_view_mut::<3, 3>(3, 0).add_assign(ws);
        awa.fixed_view_mut::<3, 3>(3, 3)
            .add_assign(ws * s.transpose());
    }
    let mut b = Vector6::zeros();
    b.fixed_rows_mut::<3>(0).copy_from(&(-weight_force));
    let y = psd_pseudo_solve(&awa, &b);
    let (y_force, y_moment) = (y.fixed_rows::<3>(0), y.fixed_rows::<3>(3));
    points
        .iter()
        .zip(weights)
        .map(|(p, &w)| (y_force + skew(&(p - cog)).transpose() * y_moment) * w)
        .collect()
}

/// Relative eigenvalue cut-off of the pseudo-inverse in [`distribute_weight`]: far above
/// rounding (1e-16), far below the smallest genuine eigenvalue of a hang (≈ 1e-4 relative for
/// grips 7 cm apart).
const PINV_RCOND: f64 = 1e-9;

/// The Cholesky pivots (`Lᵢᵢ²`, relative to the largest entry) above which [`distribute_weight`]
/// solves by Cholesky instead of the eigen-decomposition. Every pivot of a positive definite
/// matrix is at least its smallest eigenvalue, so a genuine system (≥ 1e-4 relative, above)
/// passes; a rank-deficient one (two grips: no moment about the line through them; collinear
/// grips) leaves a pivot at rounding level (≈ 1e-16) and takes the eigen path. The three
/// orders of magnitude above [`PINV_RCOND`] keep systems near that cut-off on the eigen path.
const CHOLESKY_MIN_PIVOT: f64 = 1e-6;

/// `M⁺ b` for a symmetric positive semi-definite `M`: by Cholesky when `M` is clearly
/// non-singular, else from its eigen-decomposition, eigenvalues at or below
/// `PINV_RCOND · max |Mᵢⱼ|` taken as zero (the pseudo-inverse's least-squares solution).
fn psd_pseudo_solve(m: &Matrix6<f64>, b: &Vector6<f64>) -> Vector6<f64> {
    let scale = m.abs().max().max(f64::MIN_POSITIVE);
    if let Some(chol) = m.cholesky() {
        let l = chol.l_dirty();
        if (0..6).all(|i| l[(i, i)] * l[(i, i)] > CHOLESKY_MIN_PIVOT * scale) {
            return chol.solve(b);
        }
    }
    let eig = m.symmetric_eigen();
    let mut y = Vector6::zeros();
    for (i, &lambda) in eig.eigenvalues.iter().enumerate() {
        if lambda > PINV_RCOND * scale {
            let v = eig.eigenvectors.column(i);
            y += v * (v.dot(b) / lambda);
        }
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `A` of [`distribute_weight`], dense: 6 × 3n, block `i` = `[I; [pᵢ − c]ₓ]`.
    fn wrench_matrix(points: &[Point3<f64>], cog: &Point3<f64>) -> DMatrix<f64> {
        let mut a = DMatrix::zeros(6, 3 * points.len());
        for (i, p) in points.iter().enumerate() {
            a.fixed_view_mut::<3, 3>(0, 3 * i)
                .copy_from(&Matrix3::identity());
            a.fixed_view_mut::<3, 3>(3, 3 * i)
                .copy_from(&skew(&(p - cog)));
        }
        a
    }

    /// The dense formulation [`distribute_weight`] replaced: `F = W Aᵀ (A W Aᵀ)⁺ B` with the
    /// pseudo-inverse from nalgebra's SVD.
    fn distribute_weight_dense(
        points: &[Point3<f64>],
        weights: &[f64],
        cog: &Point3<f64>,
        weight_force: &Vector3<f64>,
    ) -> DVector<f64> {
        let a = wrench_matrix(points, cog);
        let mut b = DVector::zeros(6);
        b.fixed_rows_mut::<3>(0).copy_from(&(-weight_force));
        let w = DMatrix::from_diagonal(&DVector::from_iterator(
            3 * points.len(),
            weights.iter().flat_map(|&w| [w; 3]),
        ));
        let awa = &a * &w * a.transpose();
        let scale = awa.abs().max().max(f64::MIN_POSITIVE);
        let pinv = awa.pseudo_inverse(PINV_RCOND * scale).unwrap();
        &w * a.transpose() * pinv * b
    }

    /// How far the residual of the normal equations `Aᵀ (A F − B) = 0` (relative to
    /// `|A|² |F| + |A| |B|`) may exceed that of the SVD formulation this solve replaced:
    /// rounding leaves ~1e-14. (Where an eigenvalue of `A W Aᵀ` sits near the cut-off both leave
    /// more, by design: 3e-6 at worst here, against the SVD's 1e-4; on two grips 0.34 m apart,
    /// one unloaded, the SVD's forces were 0.04 N off numpy's pseudo-inverse, which this solve
    /// matches to 1e-9 N.)
    const NORMAL_EQUATION_RESIDUAL: f64 = 1e-10;

    /// Force and moment balance where `A W Aᵀ` is clearly invertible (three or four grips, not
    /// collinear), N and N·m: rounding leaves ~1e-14.
    const BALANCE: f64 = 1e-9;

    #[test]
    fn fixed_size_distribution_solves_the_least_squares_problem() {
        // A seeded LCG: grips on a board 0.9 m square, the CoG in front of it.
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut uniform = move || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let wf = Vector3::new(0.0, 0.0, -14.8);
        let mut b = DVector::zeros(6);
        b.fixed_rows_mut::<3>(0).copy_from(&(-wf));
        let (mut worst_normal, mut worst_dense, mut compared) = (0.0f64, 0.0f64, 0);
        for trial in 0..400 {
            let n = 1 + trial % 4;
            let mut points: Vec<Point3<f64>> = (0..n)
                .map(|_| Point3::new(0.9 * uniform(), -0.02, 0.9 * uniform()))
                .collect();
            if trial % 7 == 0 && n >= 3 {
                // Rank-deficient however many grips there are.
                for k in 2..n {
                    let s = uniform();
                    points[k] = points[0] + (points[1] - points[0]) * s;
                }
            }
            let weights: Vec<f64> = (0..n)
                .map(|_| {
                    if uniform() < 0.2 {
                        1e-3
                    } else {
                        0.3 + uniform()
                    }
                })
                .collect();
            let c = Point3::new(0.9 * uniform(), -0.08, 0.9 * uniform());
            let forces = distribute_weight(&points, &weights, &c, &wf);
            let f = DVector::from_iterator(3 * n, forces.iter().flat_map(|f| f.iter().copied()));
            let a = wrench_matrix(&points, &c);
            let residual = a.transpose() * (&a * &f - &b);
            let size = a.norm() * a.norm() * f.norm() + a.norm() * b.norm();
            worst_normal = worst_normal.max(residual.norm() / size);
            // Never less accurate than the SVD formulation it replaced.
            let dense = distribute_weight_dense(&points, &weights, &c, &wf);
            let dense_residual = (a.transpose() * (&a * &dense - &b)).norm() / size;
            worst_dense = worst_dense.max(dense_residual);
            assert!(
                residual.norm() / size <= NORMAL_EQUATION_RESIDUAL + 1.001 * dense_residual,
                "trial {trial}: {:.3e}, the SVD's {dense_residual:.3e}",
                residual.norm() / size
            );
            let w = DMatrix::from_diagonal(&DVector::from_iterator(
                3 * n,
                weights.iter().flat_map(|&w| [w; 3]),
            ));
            let awa = &a * w * a.transpose();
            let invertible = awa.clone().symmetric_eigen().eigenvalues.min()
                > CHOLESKY_MIN_PIVOT * awa.abs().max();
            if invertible {
                let sum: Vector3<f64> = forces.iter().sum();
                let moment: Vector3<f64> = points
                    .iter()
                    .zip(&forces)
                    .map(|(p, f)| (p - c).cross(f))
                    .sum();
                assert!(
                    (sum + wf).norm() < BALANCE && moment.norm() < BALANCE,
                    "trial {trial}: force {:.3e} N, moment {:.3e} N m off",
                    (sum + wf).norm(),
                    moment.norm()
                );
                compared += 1;
            }
        }
        eprintln!(
            "normal equations: {worst_normal:.3e} at worst; the SVD formulation {worst_dense:.3e}"
        );
        assert!(compared > 100, "{compared} full-rank cases");
    }
}
