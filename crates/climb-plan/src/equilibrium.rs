//! Equilibrium tests of a stance.
//!
//! - [`planar`]: the dissertation's test (chapter 5) on the wall plane. The forces act along
//!   the limbs through the body's centre of mass (hands pull toward their holds, feet push
//!   from theirs), so the moment balance of eq. 5.3 holds for any magnitudes and the force
//!   balance of eq. 5.4, `A F = (0, mg)`, must have a solution with every magnitude ≥ 0 — a
//!   hook cannot push and a foot cannot pull. That is: "up" lies in the cone of the limb
//!   directions. The margin is the smallest magnitude of the best pair, over mg.
//! - [`spatial`]: the 3-D quasi-static test on the real robot model (`planning-beyond.md`):
//!   contact forces in cones at the held holds (a hook can be pulled up and toward the wall,
//!   never pushed away or down; a foot stands on its ring with Coulomb friction), force and moment balance
//!   with the whole-body centre of mass, and the servo torque limits through the contact
//!   Jacobians, `τ = G(q) − Σ J_iᵀ f_i`, `|τ_j| ≤ t·τ_max`. A second-order cone program
//!   (clarabel) minimises t; the stance is feasible when t ≤ 1, and the margin is 1 − t (the
//!   fraction of servo torque to spare).

use climb_model::{
    Model,
    nalgebra::{DMatrix, DVector, Isometry3, Point3, Vector3},
};
use serde::{Deserialize, Serialize};

use crate::PlanError;

pub use climb_robot::ContactKind;

/// Answer of an equilibrium test.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Verdict {
    pub feasible: bool,
    /// Planar: smallest force over mg of the best pair. Spatial: 1 − (largest |τ| / τ_max).
    pub margin: f64,
    /// Contact forces, N: magnitudes along the limbs (planar) or world vectors (spatial).
    pub forces_n: Vec<Vec<f64>>,
    /// Spatial only: the joint torques that hold the stance with those forces,
    /// `τ = G(q) − Σ J_iᵀ f_i`, N·m in `q` order (a feed-forward for position servos; the
    /// root-fixed gravity torques alone ignore what the holds carry).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub joint_torques_nm: Vec<f64>,
}

/// The dissertation's planar test. `com` and the holds are on the wall plane in m (x right,
/// z up); `contacts` pairs each hold with its kind.
pub fn planar(com: [f64; 2], contacts: &[(ContactKind, [f64; 2])], mg_n: f64) -> Verdict {
    // Unit force directions on the body.
    let dirs: Vec<[f64; 2]> = contacts
        .iter()
        .map(|(k, p)| {
            let d = match k {
                ContactKind::Hook => [p[0] - com[0], p[1] - com[1]],
                ContactKind::Foot | ContactKind::Pad => [com[0] - p[0], com[1] - p[1]],
            };
            let n = d[0].hypot(d[1]).max(1e-12);
            [d[0] / n, d[1] / n]
        })
        .collect();
    // In 2-D a vector in a cone is a non-negative sum of at most two of its generators.
    let b = [0.0, mg_n];
    let mut best: Option<(f64, Vec<f64>)> = None;
    for i in 0..dirs.len() {
        for j in i..dirs.len() {
            let (u, v) = (dirs[i], dirs[j]);
            let det = u[0] * v[1] - u[1] * v[0];
            let sol = if det.abs() > 1e-9 {
                let a = (b[0] * v[1] - b[1] * v[0]) / det;
                let c = (u[0] * b[1] - u[1] * b[0]) / det;
                (a >= -1e-9 && c >= -1e-9).then_some((a, c))
            } else {
                // Parallel pair: only when it points straight along b.
                let along = u[0] * b[0] + u[1] * b[1];
                (along > 0.0 && (u[0] * b[1] - u[1] * b[0]).abs() < 1e-9 * mg_n)
                    .then_some((along, 0.0))
            };
            if let Some((a, c)) = sol {
                let mut f = vec![0.0; dirs.len()];
                f[i] += a;
                f[j] += c;
                let m = if i == j { a } else { a.min(c) } / mg_n;
                if best.as_ref().is_none_or(|(bm, _)| m > *bm) {
                    best = Some((m, f));
                }
            }
        }
    }
    match best {
        Some((margin, f)) => Verdict {
            feasible: true,
            margin,
            forces_n: f.into_iter().map(|x| vec![x]).collect(),
            joint_torques_nm: Vec::new(),
        },
        None => Verdict {
            feasible: false,
            margin: 0.0,
            forces_n: Vec::new(),
            joint_torques_nm: Vec::new(),
        },
    }
}

/// The force cones of the 3-D test, from the world's one set of contact rules
/// ([`climb_scene::ContactRules`]): a hook's cone spans from straight up to the simulator's
/// hook cone less the planning margin toward the wall (the wire sits inside the hook: the ring
/// can push it up and, when the hook pulls back on it, toward the wall), with the same
/// allowance sideways; a foot stands on its ring with Coulomb friction about +z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cones {
    /// Axis of a hook's force cone (unit, world).
    pub hook_axis: Vector3<f64>,
    /// Tangent of its half-angle.
    pub hook_mu: f64,
    /// Friction coefficient of a foot on a ring.
    pub foot_mu: f64,
}

impl Cones {
    pub fn from_rules(rules: &climb_scene::ContactRules) -> Cones {
        let (hook_axis, hook_mu) = rules.plan_hook_cone();
        Cones {
            hook_axis,
            hook_mu,
            foot_mu: rules.foot_friction,
        }
    }
}

/// Cone axis of a foot's contact force: the ring holds the sole up.
pub const FOOT_AXIS: [f64; 3] = [0.0, 0.0, 1.0];

/// One contact of the spatial test.
#[derive(Debug, Clone)]
pub struct Contact {
    pub kind: ContactKind,
    /// Link whose frame touches the hold, and the point in it.
    pub link: climb_model::LinkId,
    pub point_in_link: Point3<f64>,
}

/// The SOCP's constraint rows (dense, over the contact forces and the torque ratio `t`) and
/// right-hand sides, cone by cone.
struct Rows {
    /// Unknowns: three force components per contact, then `t`.
    nv: usize,
    rows: Vec<Vec<f64>>,
    b: Vec<f64>,
}

impl Rows {
    /// The zero cone's rows: the `k` contact forces carry the weight with no moment about
    /// the centre of mass.
    fn balance(
        &mut self,
        points: &[Point3<f64>],
        com: &Point3<f64>,
        mass: f64,
        gravity: &Vector3<f64>,
        k: usize,
    ) {
        // Force balance Σ f = −m g, moment balance Σ (p − c) × f = 0 (zero cone).
        for axis in 0..3 {
            let mut r = vec![0.0; self.nv];
            for i in 0..k {
                r[3 * i + axis] = 1.0;
            }
            self.rows.push(r);
            self.b.push(-mass * gravity[axis]);
        }
        for axis in 0..3 {
            let mut r = vec![0.0; self.nv];
            for (i, p) in points.iter().enumerate() {
                let d = p - com;
                // (d × f)_axis as a row in f.
                let cross = match axis {
                    0 => [0.0, -d.z, d.y],
                    1 => [d.z, 0.0, -d.x],
                    _ => [-d.y, d.x, 0.0],
                };
                r[3 * i..3 * i + 3].copy_from_slice(&cross);
            }
            self.rows.push(r);
            self.b.push(0.0);
        }
    }

    /// The non-negative cone's rows: every one of the `n` joint torques within `t` times the
    /// limit.
    fn torque_limits(
        &mut self,
        jacs: &[DMatrix<f64>],
        g_tau: &DVector<f64>,
        tau_max_nm: f64,
        n: usize,
    ) {
        // Torque limits: ±(G − Σ Jᵀ f) ≤ t τ_max (non-negative cone).
        for j in 0..n {
            for sign in [1.0, -1.0] {
                let mut r = vec![0.0; self.nv];
                for (i, jac) in jacs.iter().enumerate() {
                    for a in 0..3 {
                        r[3 * i + a] = sign * jac[(a, j)];
                    }
                }
                r[self.nv - 1] = -tau_max_nm;
                self.rows.push(r);
                self.b.push(sign * g_tau[j]);
            }
        }
    }

    /// The second-order cones' rows: each contact's friction cone.
    fn friction_cones(&mut self, contacts: &[Contact], cones: &Cones) {
        // Friction cones: (μ f·n, f·t1, f·t2) in the second-order cone, as s = −A f.
        for c in contacts {
            let (axis, mu) = match c.kind {
                ContactKind::Hook => (cones.hook_axis.normalize(), cones.hook_mu),
                ContactKind::Foot | ContactKind::Pad => (Vector3::from(FOOT_AXIS), cones.foot_mu),
            };
            let t1 = axis
                .cross(&Vector3::x())
                .try_normalize(1e-9)
                .unwrap_or_else(|| axis.cross(&Vector3::y()).normalize());
            let t2 = axis.cross(&t1);
            let i = contacts.iter().position(|x| std::ptr::eq(x, c)).unwrap();
            for v in [axis * mu, t1, t2] {
                let mut r = vec![0.0; self.nv];
                for a in 0..3 {
                    r[3 * i + a] = -v[a];
                }
                self.rows.push(r);
                self.b.push(0.0);
            }
        }
    }
}

/// The 3-D quasi-static test (see the module docs). `tau_max_nm` bounds every joint.
pub fn spatial(
    model: &Model,
    world_from_root: &Isometry3<f64>,
    q: &[f64],
    contacts: &[Contact],
    gravity: &Vector3<f64>,
    tau_max_nm: f64,
    cones: &Cones,
) -> Result<Verdict, PlanError> {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{
        DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
    };
    let n = model.dof();
    let k = contacts.len();
    let nv = 3 * k + 1;
    let mass = model.total_mass();
    let com = model.center_of_mass(world_from_root, q)?;
    let poses = model.link_poses(world_from_root, q)?;
    let g_tau = model.gravity_torques(world_from_root, q, gravity)?;
    let points: Vec<Point3<f64>> = contacts
        .iter()
        .map(|c| poses[c.link.0] * c.point_in_link)
        .collect();
    let jacs: Vec<_> = contacts
        .iter()
        .map(|c| model.jacobian(world_from_root, q, c.link, &c.point_in_link))
        .collect::<Result<_, _>>()?;
    // Rows as dense vectors of length nv; turned into CSC at the end.
    let mut rows = Rows {
        nv,
        rows: Vec::new(),
        b: Vec::new(),
    };
    rows.balance(&points, &com, mass, gravity, k);
    rows.torque_limits(&jacs, &g_tau, tau_max_nm, n);
    rows.friction_cones(contacts, cones);
    let Rows { rows, b, .. } = rows;
    let mut cones = vec![
        SupportedConeT::ZeroConeT(6),
        SupportedConeT::NonnegativeConeT(2 * n),
    ];
    cones.extend(std::iter::repeat_n(SupportedConeT::SecondOrderConeT(3), k));
    let m = rows.len();
    // Dense rows to compressed sparse columns.
    let (mut colptr, mut rowval, mut nzval) = (vec![0usize], Vec::new(), Vec::new());
    for c in 0..nv {
        for (r, row) in rows.iter().enumerate() {
            if row[c] != 0.0 {
                rowval.push(r);
                nzval.push(row[c]);
            }
        }
        colptr.push(rowval.len());
    }
    let a = CscMatrix::new(m, nv, colptr, rowval, nzval);
    let p = CscMatrix::zeros((nv, nv));
    let mut qv = vec![0.0; nv];
    qv[nv - 1] = 1.0;
    let settings = DefaultSettings {
        verbose: false,
        ..DefaultSettings::default()
    };
    let mut solver = DefaultSolver::new(&p, &qv, &a, &b, &cones, settings)
        .map_err(|e| PlanError::arg("equilibrium", "SOCP", format!("{e:?}")))?;
    solver.solve();
    let x = &solver.solution.x;
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            let t = x[nv - 1];
            let forces: Vec<Vec<f64>> = (0..k).map(|i| x[3 * i..3 * i + 3].to_vec()).collect();
            let tau = (0..n)
                .map(|j| {
                    g_tau[j]
                        - jacs
                            .iter()
                            .zip(&forces)
                            .map(|(jac, f)| (0..3).map(|a| jac[(a, j)] * f[a]).sum::<f64>())
                            .sum::<f64>()
                })
                .collect();
            Ok(Verdict {
                feasible: t <= 1.0,
                margin: 1.0 - t,
                forces_n: forces,
                joint_torques_nm: tau,
            })
        }
        _ => Ok(Verdict {
            feasible: false,
            margin: f64::NEG_INFINITY,
            forces_n: Vec::new(),
            joint_torques_nm: Vec::new(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn planar_hanging_between_two_hands_is_balanced() {
        let v = planar(
            [0.0, 0.0],
            &[
                (ContactKind::Hook, [-0.1, 0.2]),
                (ContactKind::Hook, [0.1, 0.2]),
            ],
            10.0,
        );
        assert!(v.feasible);
        // Symmetric: equal pulls whose vertical parts carry the weight.
        let f = &v.forces_n;
        assert!((f[0][0] - f[1][0]).abs() < 1e-9);
        let sin = 0.2 / 0.1f64.hypot(0.2);
        assert!((2.0 * f[0][0] * sin - 10.0).abs() < 1e-9);
    }

    #[test]
    fn planar_body_outside_the_holds_falls() {
        // Both hands to the left of and above the body, no feet: the body swings left.
        let v = planar(
            [0.3, 0.0],
            &[
                (ContactKind::Hook, [-0.1, 0.2]),
                (ContactKind::Hook, [0.0, 0.25]),
            ],
            10.0,
        );
        assert!(!v.feasible);
        // A foot under the body, a little to its left, pushes it back: balance.
        let v = planar(
            [0.3, 0.0],
            &[
                (ContactKind::Hook, [-0.1, 0.2]),
                (ContactKind::Hook, [0.0, 0.25]),
                (ContactKind::Foot, [0.25, -0.2]),
            ],
            10.0,
        );
        assert!(v.feasible);
    }
}
