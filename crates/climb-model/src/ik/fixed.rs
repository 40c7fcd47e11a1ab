//! [`super::solve_stance`] in fixed-size storage: up to four targets and [`MAX_COLUMNS`]
//! unknowns on the stack, the link poses' and joint axes' buffers reused across iterations,
//! each target's Jacobian filled along its own chain from one set of joint axes. Every
//! floating-point operation runs in the order of the dense form
//! ([`super::solve_stance_dense`]), so both return the same bits (the test
//! `fixed_stance_solve_matches_the_dense_one_bit_for_bit`).

use nalgebra::{Isometry3, Point3, SVector, Translation3, UnitQuaternion, Vector3};

use super::{Damping, POSTURE_TASK_UNTIL_M, Stance, StanceRequest, finished, largest_target_error};
use crate::error::ModelError;
use crate::kinematics::skew;
use crate::model::{JointKind, Model};

/// Unknowns of the fixed-size solve: a free base's six and up to 34 joints (the KHR-3HV
/// has 22); a larger model takes the dense form.
pub(super) const MAX_COLUMNS: usize = 40;

/// nalgebra multiplies dynamic matrices by `matrixmultiply` only where the product and the
/// left factor are larger than this in both dimensions (`SMALL_DIM` in its `gemm`).
const NALGEBRA_SMALL_DIM: usize = 5;

/// Whether the dense form's `J Jᵀ` (`rows` × `cols` J) fuses its multiply-adds: nalgebra
/// hands it to `matrixmultiply` above [`NALGEBRA_SMALL_DIM`], whose kernels fuse on x86 with
/// FMA and AVX2 (so also with AVX-512) and on AArch64 with NEON; its other kernels and
/// nalgebra's own loops do not. Either way the sum runs over the columns in order from zero.
fn normal_matrix_fuses(rows: usize, cols: usize) -> bool {
    if rows <= NALGEBRA_SMALL_DIM || cols <= NALGEBRA_SMALL_DIM {
        return false;
    }
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    {
        std::arch::is_x86_feature_detected!("fma") && std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(target_arch = "aarch64")]
    {
        std::arch::is_aarch64_feature_detected!("neon")
    }
    #[cfg(not(any(target_arch = "x86", target_arch = "x86_64", target_arch = "aarch64")))]
    {
        false
    }
}

/// The stance Jacobian, column-major: `R` rows (3 per target), [`MAX_COLUMNS`] columns.
type Jacobian<const R: usize> = [[f64; R]; MAX_COLUMNS];

/// One target's chain: the `q` index of each movable joint from the root, and whether it
/// is prismatic.
type ChainDofs = Vec<(usize, bool)>;

/// [`super::solve_stance`] for `R / 3` targets (`R` ≤ 12) and at most [`MAX_COLUMNS`]
/// unknowns.
pub(super) fn solve<const R: usize>(
    model: &Model,
    req: &StanceRequest,
) -> Result<Stance, ModelError> {
    debug_assert_eq!(3 * req.targets.len(), R);
    model.check_q(&req.q_seed)?;
    let n = model.dof();
    let nb = if req.free_base { 6 } else { 0 };
    let cols = nb + n;
    debug_assert!(cols <= MAX_COLUMNS);
    let limits = model.position_limits();
    let q_pref = if req.q_preferred.is_empty() {
        &req.q_seed
    } else {
        &req.q_preferred
    };
    model.check_q(q_pref)?;
    let chains: Vec<ChainDofs> = req
        .targets
        .iter()
        .map(|t| {
            model
                .chain_to(t.link)
                .iter()
                .map(|&jid| {
                    let j = model.joint(jid);
                    (j.dof.expect("movable"), j.kind == JointKind::Prismatic)
                })
                .collect()
        })
        .collect();
    let unlocked: Vec<bool> = (0..n).map(|i| !req.locked_dofs.contains(&i)).collect();
    let shared = shared_columns(req, &chains, nb);
    let fuse = normal_matrix_fuses(R, cols);
    let mut base = req.world_from_root_seed;
    let mut q = req.q_seed.clone();
    let (links, joints) = (model.links.len(), model.joints.len());
    let (mut poses, mut frames) = (Vec::with_capacity(links), Vec::with_capacity(joints));
    let mut e = residual::<R>(model, req, &base, &q, &mut poses, &mut frames)?;
    let mut q2 = q.clone();
    let (mut poses2, mut frames2) = (Vec::with_capacity(links), Vec::with_capacity(joints));
    let mut axes = Vec::with_capacity(n);
    let mut jac: Jacobian<R> = [[0.0; R]; MAX_COLUMNS];
    let mut jjt: Square<R> = [[0.0; R]; R];
    let mut pref = [0.0; MAX_COLUMNS];
    let mut jac_pref = SVector::<f64, R>::zeros();
    // Whether the pose changed since the Jacobian was filled.
    let mut fresh = true;
    let mut damping = Damping {
        lambda: 1e-2,
        floor: 1e-6,
        grow: 3.0,
        cap: 1e3,
    };
    let mut it = 0;
    while it < req.max_iterations {
        let err = largest_target_error(e.as_slice());
        if err < req.tolerance_m {
            break;
        }
        it += 1;
        // What depends on the pose alone, kept while steps are rejected.
        if fresh {
            model.joint_axes_from_frames(&frames, &mut axes);
            fill_jacobian(req, &chains, &poses, &axes, &base, nb, &mut jac);
            jjt = normal_matrix(&jac, &shared, fuse);
            pref = posture_pull(req, q_pref, &q, &base, &unlocked);
            jac_pref = mul(&jac, &pref, cols);
            fresh = false;
        }
        // Primary: damped pseudo-inverse step; secondary: posture in the null space.
        let lu = Lu::new(damped(&jjt, damping.lambda));
        let Some(lu_step) = lu.solve(&e) else {
            break;
        };
        let mut dx = tr_mul(&jac, &lu_step, cols);
        // The posture task only shapes the approach (see the dense form).
        let posture = (err > POSTURE_TASK_UNTIL_M)
            .then(|| lu.solve(&jac_pref))
            .flatten();
        if let Some(proj) = posture {
            let t = tr_mul(&jac, &proj, cols);
            for c in 0..cols {
                dx[c] += pref[c] - t[c];
            }
        }
        let mut base2 = base;
        if req.free_base {
            let v = Vector3::new(dx[0], dx[1], dx[2]);
            let w = Vector3::new(dx[3], dx[4], dx[5]);
            let rot = UnitQuaternion::from_scaled_axis(w);
            base2 = Isometry3::from_parts(
                Translation3::from(base.translation.vector + v),
                rot * base.rotation,
            );
        }
        for i in 0..n {
            q2[i] = (q[i] + dx[nb + i]).clamp(limits[i].0, limits[i].1);
        }
        let e2 = residual::<R>(model, req, &base2, &q2, &mut poses2, &mut frames2)?;
        if e2.norm() < e.norm() || e2.norm() < req.tolerance_m {
            base = base2;
            std::mem::swap(&mut q, &mut q2);
            std::mem::swap(&mut poses, &mut poses2);
            std::mem::swap(&mut frames, &mut frames2);
            e = e2;
            fresh = true;
            damping.accept();
        } else if damping.reject() {
            break;
        }
    }
    finished(base, q, e.as_slice(), it, req.tolerance_m)
}

/// The targets' residual (3 rows per target) at `base`, `q`, the link poses and joint frames
/// left in `poses` and `frames`.
fn residual<const R: usize>(
    model: &Model,
    req: &StanceRequest,
    base: &Isometry3<f64>,
    q: &[f64],
    poses: &mut Vec<Isometry3<f64>>,
    frames: &mut Vec<Isometry3<f64>>,
) -> Result<SVector<f64, R>, ModelError> {
    model.link_poses_and_frames_into(base, q, poses, frames)?;
    let mut e = SVector::<f64, R>::zeros();
    for (k, t) in req.targets.iter().enumerate() {
        let p = poses[t.link.0] * t.point_in_link;
        e.fixed_rows_mut::<3>(3 * k)
            .copy_from(&(t.world_target - p));
    }
    Ok(e)
}

/// The dense form's `stance_jacobian` into `jac` (zero where no call writes): the base's
/// twist where it is free, each target's chain, locked DOFs' columns zero.
fn fill_jacobian<const R: usize>(
    req: &StanceRequest,
    chains: &[ChainDofs],
    poses: &[Isometry3<f64>],
    axes: &[(Point3<f64>, Vector3<f64>)],
    base: &Isometry3<f64>,
    nb: usize,
    jac: &mut Jacobian<R>,
) {
    // Every call writes the same entries; the others stay at their initial zero.
    let o = base.translation.vector;
    for (k, (t, chain)) in req.targets.iter().zip(chains).enumerate() {
        let r = 3 * k;
        let p = poses[t.link.0] * t.point_in_link;
        if req.free_base {
            let s = -skew(&(p.coords - o));
            for a in 0..3 {
                jac[a][r + a] = 1.0;
                for b in 0..3 {
                    jac[3 + a][r + b] = s[(b, a)];
                }
            }
        }
        for &(d, prismatic) in chain {
            let (jo, a) = axes[d];
            let lin = if prismatic { a } else { a.cross(&(p - jo)) };
            jac[nb + d][r..r + 3].copy_from_slice(lin.as_slice());
        }
    }
    for &d in &req.locked_dofs {
        jac[nb + d] = [0.0; R];
    }
}

/// A square matrix, column-major (`m[column][row]`).
type Square<const R: usize> = [[f64; R]; R];

/// For each pair of targets `(k, l)`, `l ≤ k`, at `k * (k + 1) / 2 + l`: the columns where
/// both targets' rows of the Jacobian may be non-zero (a free base's six, the joints their
/// chains share, no locked DOF), in order.
type SharedColumns = Vec<Vec<usize>>;

/// The [`SharedColumns`] of a request's targets' `chains`.
fn shared_columns(req: &StanceRequest, chains: &[ChainDofs], nb: usize) -> SharedColumns {
    let columns: Vec<Vec<usize>> = chains
        .iter()
        .map(|chain| {
            let mut c: Vec<usize> = (0..nb)
                .chain(
                    chain
                        .iter()
                        .filter(|(d, _)| !req.locked_dofs.contains(d))
                        .map(|(d, _)| nb + d),
                )
                .collect();
            c.sort_unstable();
            c.dedup();
            c
        })
        .collect();
    let mut shared = Vec::new();
    for (k, ck) in columns.iter().enumerate() {
        for cl in &columns[..=k] {
            shared.push(ck.iter().copied().filter(|c| cl.contains(c)).collect());
        }
    }
    shared
}

/// `J Jᵀ` as the dense form computes it, its off-diagonal entries with the `+ 0` of
/// `+ λ² I` already added (their bits do not depend on λ): each entry a sum over the columns
/// in order from zero (fused where [`normal_matrix_fuses`]), over the columns its two rows
/// share (adding a zero product to a sum that started at +0 leaves it unchanged).
fn normal_matrix<const R: usize>(
    jac: &Jacobian<R>,
    shared: &SharedColumns,
    fuse: bool,
) -> Square<R> {
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    if fuse {
        // SAFETY: `fuse` is true only where the CPU has FMA (`normal_matrix_fuses`).
        return unsafe { normal_matrix_fma(jac, shared) };
    }
    normal_matrix_with(jac, shared, fuse)
}

/// [`normal_matrix`] fused, compiled for FMA so that `mul_add` is one instruction.
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
#[target_feature(enable = "fma")]
unsafe fn normal_matrix_fma<const R: usize>(
    jac: &Jacobian<R>,
    shared: &SharedColumns,
) -> Square<R> {
    normal_matrix_with(jac, shared, true)
}

#[inline(always)]
fn normal_matrix_with<const R: usize>(
    jac: &Jacobian<R>,
    shared: &SharedColumns,
    fuse: bool,
) -> Square<R> {
    let mut m = [[0.0; R]; R];
    for i in 0..R {
        for j in 0..=i {
            let (k, l) = (i / 3, j / 3);
            let mut acc = 0.0f64;
            for &c in &shared[k * (k + 1) / 2 + l] {
                let (a, b) = (jac[c][i], jac[c][j]);
                acc = if fuse { a.mul_add(b, acc) } else { acc + a * b };
            }
            let v = if i == j { acc } else { acc + 0.0 };
            m[i][j] = v;
            m[j][i] = v;
        }
    }
    m
}

/// `J Jᵀ + λ² I` from [`normal_matrix`]: λ² (`DMatrix::identity * λ * λ`) on the diagonal.
fn damped<const R: usize>(jjt: &Square<R>, lambda: f64) -> Square<R> {
    let mut m = *jjt;
    for (i, col) in m.iter_mut().enumerate() {
        col[i] += lambda * lambda;
    }
    m
}

/// nalgebra's LU decomposition with partial (row) pivoting (`LU::new`, `LU::solve`) of an
/// `R × R` matrix, operation for operation, on the stack.
struct Lu<const R: usize> {
    /// L below the diagonal (unit diagonal implied), U on and above it; column-major.
    lu: Square<R>,
    /// The row swaps, in the order made.
    swaps: [(usize, usize); R],
    swap_count: usize,
}

impl<const R: usize> Lu<R> {
    fn new(mut m: Square<R>) -> Lu<R> {
        let mut swaps = [(0, 0); R];
        let mut swap_count = 0;
        for i in 0..R {
            // The first row below the diagonal with the largest magnitude in column i.
            let mut piv = i;
            let mut largest = m[i][i].abs();
            for (r, x) in m[i].iter().enumerate().skip(i + 1) {
                if x.abs() > largest {
                    largest = x.abs();
                    piv = r;
                }
            }
            let diag = m[i][piv];
            if diag == 0.0 {
                continue;
            }
            if piv != i {
                swaps[swap_count] = (i, piv);
                swap_count += 1;
                for col in &mut m[..=i] {
                    col.swap(i, piv);
                }
            }
            let inv_diag = 1.0 / diag;
            for x in &mut m[i][i + 1..] {
                *x *= inv_diag;
            }
            // Each later column less its pivot-row entry times the multipliers (`axpy`:
            // y = (−p)·c + y).
            let coeffs = m[i];
            for col in &mut m[i + 1..] {
                col.swap(i, piv);
                let p = col[i];
                for (y, c) in col[i + 1..].iter_mut().zip(&coeffs[i + 1..]) {
                    *y += -p * c;
                }
            }
        }
        Lu {
            lu: m,
            swaps,
            swap_count,
        }
    }

    /// The solution of `M x = b`; `None` when a pivot is zero.
    fn solve(&self, b: &SVector<f64, R>) -> Option<SVector<f64, R>> {
        let mut x = *b;
        for &(a, c) in &self.swaps[..self.swap_count] {
            x.swap_rows(a, c);
        }
        // L (unit diagonal), forward.
        for i in 0..R.saturating_sub(1) {
            let coeff = x[i];
            for r in i + 1..R {
                x[r] += -coeff * self.lu[i][r];
            }
        }
        // U, backward.
        for i in (0..R).rev() {
            let diag = self.lu[i][i];
            if diag == 0.0 {
                return None;
            }
            let coeff = x[i] / diag;
            x[i] = coeff;
            for r in 0..i {
                x[r] += -coeff * self.lu[i][r];
            }
        }
        Some(x)
    }
}

/// `Jᵀ v` as nalgebra's matrix–vector product runs it: a sum over J's rows in order.
fn tr_mul<const R: usize>(
    jac: &Jacobian<R>,
    v: &SVector<f64, R>,
    cols: usize,
) -> [f64; MAX_COLUMNS] {
    let mut out = [0.0; MAX_COLUMNS];
    for (o, col) in out.iter_mut().zip(&jac[..cols]) {
        let mut acc = col[0] * v[0];
        for (a, b) in col[1..].iter().zip(&v.as_slice()[1..]) {
            acc += a * b;
        }
        *o = acc;
    }
    out
}

/// `J u` as nalgebra's matrix–vector product runs it: a sum over J's columns in order.
fn mul<const R: usize>(jac: &Jacobian<R>, u: &[f64; MAX_COLUMNS], cols: usize) -> SVector<f64, R> {
    let mut out = [0.0; R];
    for (o, a) in out.iter_mut().zip(&jac[0]) {
        *o = a * u[0];
    }
    for (col, &uc) in jac[1..cols].iter().zip(&u[1..cols]) {
        for (o, a) in out.iter_mut().zip(col) {
            *o += a * uc;
        }
    }
    SVector::from(out)
}

/// The dense form's `posture_pull` (the secondary task's step) in fixed size.
fn posture_pull(
    req: &StanceRequest,
    q_pref: &[f64],
    q: &[f64],
    base: &Isometry3<f64>,
    unlocked: &[bool],
) -> [f64; MAX_COLUMNS] {
    let nb = if req.free_base { 6 } else { 0 };
    let mut pref = [0.0; MAX_COLUMNS];
    for i in 0..q.len() {
        if unlocked[i] {
            pref[nb + i] = 0.1 * (q_pref[i] - q[i]);
        }
    }
    if req.free_base {
        let dp = req.world_from_root_seed.translation.vector - base.translation.vector;
        let dr = (req.world_from_root_seed.rotation * base.rotation.inverse()).scaled_axis();
        pref[0..3].copy_from_slice((0.1 * dp).as_slice());
        pref[3..6].copy_from_slice((0.1 * dr).as_slice());
    }
    pref
}
