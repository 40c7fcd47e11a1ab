//! The vendored, patched rapier3d multibody (`vendor/README.md`, issue 12) against pristine
//! rapier3d 0.36.1: the hang and the reach give the same physics, one pass of the block solve
//! is converged PGS, and the patch's fallback paths (kinematic dofs, a vanishing pivot, rows on
//! a second body) give the same answers as the dense LU and PGS.
//!
//! The release itself cannot be linked into the same binary (same crate name): its figures
//! are committed constants, and the in-process switch to its algorithms
//! (`SimOptions::pristine_rapier`, what the benchmarks' pristine columns run) is held to them.
//! The constants are the output of the `pristine_figures` bench (`cargo bench -p climb-sim
//! --bench pristine_figures`) against pristine rapier (the workspace without its
//! `[patch.crates-io]` and with main's Cargo.lock, this file's `fallback` module compiled out),
//! at `SOLVER_PGS_ITERATIONS` = 32.

mod common;

use common::{FIGURE_TIMES_S, figures_on};
use nalgebra::{Point3, Vector3};

/// Patched vs pristine CoG, m: a tenth of the CoG goldens' 0.1 mm per axis. The patch
/// reorders f32 sums (tree factorisation instead of a pivoted LU, structured 6×6 products);
/// the note's prototype measured 1.6e-7 m over 4 s of the hang.
const PATCHED_VS_PRISTINE_COG_M: f64 = 1e-5;
/// Patched vs pristine grip force, N: 1e-3 of the robot's 14.8 N weight (f32 solver noise on
/// a grip force is ~1e-4 N step to step).
const PATCHED_VS_PRISTINE_FORCE_N: f64 = 0.015;

/// Pristine rapier3d 0.36.1, `scenes/hang.toml` (dt 5 ms, 1 substep, 32 PGS iterations):
/// CoG at `FIGURE_TIMES_S`, m.
#[rustfmt::skip]
const PRISTINE_HANG_COG_M: [[f64; 3]; 6] = [[4.5499990906640186e-1, -9.776899848044254e-2, 3.85979124444463e-1], [4.549999013600203e-1, -9.77690061262843e-2, 3.859791266014283e-1], [4.5499991449978966e-1, -9.776900636466002e-2, 3.8597912702308157e-1], [4.5499990771618004e-1, -9.776897880950405e-2, 3.8597912495942066e-1], [4.549999395930404e-1, -9.776898602920346e-2, 3.8597912424296466e-1], [4.549999143633804e-1, -9.77690084458506e-2, 3.859791216366853e-1]];
/// Pristine rapier3d 0.36.1, `scenes/hang.toml`: the four grip forces at t = 2 s, N.
#[rustfmt::skip]
const PRISTINE_HANG_GRIPS_N: [[f64; 3]; 4] = [[-1.040559482134995e-4, 1.3697079382836819e0, 5.92186376452446e0], [1.5170725191637757e-4, 1.3709865510463715e0, 5.923214554786682e0], [5.179448635317385e-4, -1.3729099184274673e0, 1.4847283251583576e0], [4.973444902134361e-4, -1.36887663975358e0, 1.4771698042750359e0]];
/// Pristine rapier3d 0.36.1, `scenes/reach.toml`: CoG at `FIGURE_TIMES_S`, m.
#[rustfmt::skip]
const PRISTINE_REACH_COG_M: [[f64; 3]; 6] = [[4.548741034242753e-1, -9.776857354676231e-2, 3.859790682148482e-1], [4.5006949458008494e-1, -9.779876512005757e-2, 3.859897501842499e-1], [4.4521266636334456e-1, -9.789951477470406e-2, 3.86033374292116e-1], [4.3755762131049475e-1, -1.0472601952225985e-1, 3.786266301416232e-1], [4.366478750771232e-1, -1.0454468801362497e-1, 3.786053386098657e-1], [4.3664784441467935e-1, -1.0454440741302468e-1, 3.7860535686050084e-1]];

/// CoG at `FIGURE_TIMES_S` and the grip forces at 2 s of a shipped scene's run.
fn figures(scene: &str) -> (Vec<Point3<f64>>, Vec<Vector3<f64>>) {
    figures_on(scene, false, climb_sim::engine::SOLVER_PGS_ITERATIONS)
}

/// Largest distance between two point lists, m.
fn max_dist(a: &[Point3<f64>], b: &[[f64; 3]]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - Point3::from(*q)).norm())
        .fold(0.0, f64::max)
}

#[test]
fn hang_on_the_patched_multibody_matches_pristine_rapier() {
    let (cog, grips) = figures("scenes/hang.toml");
    let dev = max_dist(&cog, &PRISTINE_HANG_COG_M);
    let force_dev = grips
        .iter()
        .zip(&PRISTINE_HANG_GRIPS_N)
        .map(|(f, g)| (f - Vector3::from(*g)).norm())
        .fold(0.0, f64::max);
    println!(
        "hang, patched vs pristine: CoG {:.3e} m, grip forces {:.3e} N",
        dev, force_dev
    );
    assert!(
        dev <= PATCHED_VS_PRISTINE_COG_M,
        "CoG off pristine by {dev} m"
    );
    assert!(
        force_dev <= PATCHED_VS_PRISTINE_FORCE_N,
        "grip forces off pristine by {force_dev} N: {grips:?}"
    );
    // The physics itself: the four grips carry the weight (issue 6's 1 %).
    let (model, scene) = common::scene("scenes/hang.toml");
    let weight = model.total_mass() * nalgebra::Vector3::from(scene.simulation.gravity_m_s2);
    let sum: Vector3<f64> = grips.iter().sum();
    assert!(
        (sum + weight).norm() <= 0.01 * weight.norm(),
        "grips {sum:?} vs weight {weight:?}"
    );
}

/// The patch's block solve against converged PGS, m: a fifth of the hang benchmark's 0.01 mm
/// accuracy criterion (issue 12); the two measured 8.8e-8 m apart.
const BLOCK_VS_CONVERGED_PGS_M: f64 = 2e-6;

/// CoG at `FIGURE_TIMES_S` over 8 s of the hang at `dt_s`.
fn hang_cog(dt_s: f64, pristine: bool, pgs_iterations: usize) -> Vec<Point3<f64>> {
    let (model, mut scene) = common::scene("scenes/hang.toml");
    scene.simulation.dt_s = dt_s;
    let out = common::run_8s(&model, &scene, pristine, pgs_iterations);
    FIGURE_TIMES_S
        .iter()
        .map(|&t| common::sample_at(&out, t).cog)
        .collect()
}

/// At dt = 20 ms one pass of the patch's block solve of the motor, limit and grip rows lands
/// where pristine rapier's PGS gets only after 128 sweeps; one PGS sweep is far off (the
/// rows are coupled through the whole body).
#[test]
fn one_block_solve_pass_is_converged_pgs() {
    let block = hang_cog(0.02, false, 1);
    let converged = hang_cog(0.02, true, 128);
    let one_sweep = hang_cog(0.02, true, 1);
    let as_rows = |v: &[Point3<f64>]| v.iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>();
    let dev = max_dist(&block, &as_rows(&converged));
    let sweep_dev = max_dist(&one_sweep, &as_rows(&converged));
    println!(
        "hang at dt 20 ms: block solve, 1 pass vs PGS 128 sweeps {dev:.3e} m; PGS 1 sweep vs 128 {sweep_dev:.3e} m"
    );
    assert!(
        dev <= BLOCK_VS_CONVERGED_PGS_M,
        "block vs converged PGS: {dev} m"
    );
    assert!(
        sweep_dev > 100.0 * BLOCK_VS_CONVERGED_PGS_M,
        "one PGS sweep is not expected to converge: {sweep_dev} m"
    );
}

#[test]
fn reach_on_the_patched_multibody_matches_pristine_rapier() {
    let (cog, _) = figures("scenes/reach.toml");
    let dev = max_dist(&cog, &PRISTINE_REACH_COG_M);
    println!("reach, patched vs pristine: CoG {dev:.3e} m");
    assert!(
        dev <= PATCHED_VS_PRISTINE_COG_M,
        "CoG off pristine by {dev} m"
    );
}

/// The in-process switch to pristine rapier's algorithms (what the hang benchmark's
/// "pristine" column runs, `SimOptions::pristine_rapier`) against the figures pristine
/// rapier3d 0.36.1 itself gave, and against the patch in the same process. The switch runs the
/// release's code for every function the patch changes; it is not bit-for-bit with the
/// committed figures because climb-sim's own arithmetic changed after they were taken (the
/// patched run moved by the same amount), so it is held to the same tolerance.
#[test]
fn the_pristine_switch_matches_pristine_rapier() {
    let (hang, grips) = figures_on(
        "scenes/hang.toml",
        true,
        climb_sim::engine::SOLVER_PGS_ITERATIONS,
    );
    let (reach, _) = figures_on(
        "scenes/reach.toml",
        true,
        climb_sim::engine::SOLVER_PGS_ITERATIONS,
    );
    let hang_dev = max_dist(&hang, &PRISTINE_HANG_COG_M);
    let reach_dev = max_dist(&reach, &PRISTINE_REACH_COG_M);
    let (patched_hang, _) = figures("scenes/hang.toml");
    let live: Vec<[f64; 3]> = hang.iter().map(|p| [p.x, p.y, p.z]).collect();
    let patched_dev = max_dist(&patched_hang, &live);
    println!(
        "pristine switch vs pristine rapier: hang CoG {hang_dev:.3e} m, reach CoG {reach_dev:.3e} m; patched vs the switch: hang CoG {patched_dev:.3e} m"
    );
    assert!(hang_dev <= PATCHED_VS_PRISTINE_COG_M, "hang: {hang_dev} m");
    assert!(
        reach_dev <= PATCHED_VS_PRISTINE_COG_M,
        "reach: {reach_dev} m"
    );
    assert!(
        patched_dev <= PATCHED_VS_PRISTINE_COG_M,
        "patched: {patched_dev} m"
    );
    for (f, g) in grips.iter().zip(&PRISTINE_HANG_GRIPS_N) {
        assert!(
            (f - Vector3::from(*g)).norm() <= PATCHED_VS_PRISTINE_FORCE_N,
            "{f} vs {g:?}"
        );
    }
    // The switch is a different computation, not the patch under another name.
    assert!(patched_dev > 0.0, "patched and pristine runs are identical");
}

mod fallback {
    //! The patch's fallback paths, on small rapier models built directly.

    use rapier3d::na::{DMatrix, DVector};
    use rapier3d::prelude::*;

    /// Kinematic-chain vs welded-chain joint angles after 1 s, rad: both are the same
    /// physics (a kinematic dof at rest is a weld); f32 rounding over 200 steps of a swinging
    /// pendulum stays below 1e-4 rad.
    const KINEMATIC_VS_WELDED_RAD: f32 = 1e-3;

    /// A three-link pendulum hanging from a fixed base, swinging about x under a tilted gravity: joint 1
    /// and joint 3 free revolutes, joint 2 a revolute made kinematic (`kinematic`: true; its
    /// dof is removed from the mass matrix, the patch's dense fallback) or a weld (false: the
    /// tree path). Returns the two free joint angles after 1 s and whether the multibody's
    /// last factorisation took the tree path.
    fn pendulum(kinematic: bool) -> ([f32; 2], bool) {
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut impulse_joints = ImpulseJointSet::new();
        let mut multibody_joints = MultibodyJointSet::new();
        let base = bodies.insert(RigidBodyBuilder::fixed());
        let rod = 0.1;
        let mut parent = base;
        let mut handles = Vec::new();
        for i in 0..3 {
            let body = bodies.insert(
                RigidBodyBuilder::dynamic()
                    .translation(Vector::new(0.0, 0.0, -rod * (i as f32 + 1.0)))
                    .additional_mass_properties(MassProperties::new(
                        Vector::ZERO,
                        0.1,
                        Vector::new(1e-4, 1e-4, 1e-4),
                    ))
                    .can_sleep(false),
            );
            let joint = RevoluteJointBuilder::new(Vector::X)
                .local_anchor1(Vector::new(0.0, 0.0, if i == 0 { 0.0 } else { -rod }))
                .local_anchor2(Vector::ZERO)
                .contacts_enabled(false);
            let h = if i == 1 {
                if kinematic {
                    multibody_joints.insert_kinematic(parent, body, joint, true)
                } else {
                    let weld = FixedJointBuilder::new()
                        .local_anchor1(Vector::new(0.0, 0.0, -rod))
                        .local_anchor2(Vector::ZERO)
                        .contacts_enabled(false);
                    multibody_joints.insert(parent, body, weld, true)
                }
            } else {
                multibody_joints.insert(parent, body, joint, true)
            };
            handles.push(h.expect("a tree joint"));
            parent = body;
        }
        let params = IntegrationParameters {
            dt: 0.005,
            ..Default::default()
        };
        let mut pipeline = PhysicsPipeline::new();
        let mut islands = IslandManager::new();
        let mut broad_phase = DefaultBroadPhase::default();
        let mut narrow_phase = NarrowPhase::new();
        let mut soft_bodies = SoftBodySet::new();
        let mut ccd = CCDSolver::new();
        for _ in 0..200 {
            pipeline.step(
                // Tilted gravity: the chain, hanging straight down, starts to swing about x.
                Vector::new(0.0, 4.0, -9.0),
                &params,
                &mut islands,
                &mut broad_phase,
                &mut narrow_phase,
                &mut bodies,
                &mut colliders,
                &mut impulse_joints,
                &mut multibody_joints,
                &mut soft_bodies,
                &mut ccd,
                &(),
                &(),
            );
        }
        let angle = |h: MultibodyJointHandle| {
            let (mb, link) = multibody_joints.get(h).expect("joint");
            mb.link(link).unwrap().joint().coords()[3]
        };
        let (mb, _) = multibody_joints.get(handles[0]).expect("joint 1");
        (
            [angle(handles[0]), angle(handles[2])],
            mb.inv_augmented_mass().is_tree(),
        )
    }

    #[test]
    fn a_kinematic_dof_takes_the_dense_path_and_moves_like_a_weld() {
        let (welded, welded_tree) = pendulum(false);
        let (kinematic, kinematic_tree) = pendulum(true);
        println!("after 1 s: welded {welded:?}, kinematic {kinematic:?}");
        assert!(welded_tree, "no kinematic dof: the tree factorisation");
        assert!(!kinematic_tree, "a kinematic dof: the dense LU fallback");
        // It swings (gravity acts): joint 1 has left its start angle.
        assert!(welded[0].abs() > 0.05, "{welded:?}");
        for (w, k) in welded.iter().zip(&kinematic) {
            assert!(
                (w - k).abs() <= KINEMATIC_VS_WELDED_RAD,
                "{welded:?} vs {kinematic:?}"
            );
        }
    }

    /// What holds the tip of [`motor_chain`].
    #[derive(Clone, Copy, PartialEq)]
    enum Tip {
        /// A spherical impulse joint to the fixed base (a grip: the rows still act on the
        /// multibody alone).
        Held,
        /// Also a free rigid body hanging from it by an impulse joint (rows on a second body:
        /// the block solve's fallback to PGS).
        HeldAndTethered,
    }

    /// A three-link chain from a fixed base under a tilted gravity, bent in the y–z plane, its
    /// tip held where it starts, all joints position motors driving toward 1 rad against the
    /// hold (motor and hold rows coupled through the chain), stepped 30 times (0.3 s) with
    /// `iterations` PGS iterations and the block solve on or off. Returns the joint angles.
    fn motor_chain(tip: Tip, block: bool, iterations: usize) -> [f32; 3] {
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut impulse_joints = ImpulseJointSet::new();
        let mut multibody_joints = MultibodyJointSet::new();
        let base = bodies.insert(RigidBodyBuilder::fixed());
        let rod = 0.1;
        let mass = |m: f32| MassProperties::new(Vector::ZERO, m, Vector::new(1e-4, 1e-4, 1e-4));
        // Link centres (the bodies' origins); joint base–1 at the origin, 1–2 at link 1's
        // centre, 2–3 at link 2's.
        let centres = [
            Vector::new(0.0, rod, 0.0),
            Vector::new(0.0, rod, -rod),
            Vector::new(0.0, 2.0 * rod, -rod),
        ];
        let mut parent = base;
        let mut parent_centre = Vector::ZERO;
        let mut joint_at = Vector::ZERO;
        let mut handles = Vec::new();
        for c in centres {
            let body = bodies.insert(
                RigidBodyBuilder::dynamic()
                    .translation(c)
                    .additional_mass_properties(mass(0.1))
                    .can_sleep(false),
            );
            let joint = RevoluteJointBuilder::new(Vector::X)
                .local_anchor1(joint_at - parent_centre)
                .local_anchor2(joint_at - c)
                .motor_position(1.0, 1.0, 0.02)
                .contacts_enabled(false);
            handles.push(
                multibody_joints
                    .insert(parent, body, joint, true)
                    .expect("a tree joint"),
            );
            parent = body;
            parent_centre = c;
            joint_at = c;
        }
        let hold = SphericalJointBuilder::new()
            .local_anchor1(centres[2])
            .local_anchor2(Vector::ZERO)
            .contacts_enabled(false);
        impulse_joints.insert(base, parent, hold, true);
        if tip == Tip::HeldAndTethered {
            let weight = bodies.insert(
                RigidBodyBuilder::dynamic()
                    .translation(centres[2] - Vector::new(0.0, 0.0, rod))
                    .additional_mass_properties(mass(0.05))
                    .can_sleep(false),
            );
            let tether = SphericalJointBuilder::new()
                .local_anchor1(Vector::ZERO)
                .local_anchor2(Vector::new(0.0, 0.0, rod))
                .contacts_enabled(false);
            impulse_joints.insert(parent, weight, tether, true);
        }
        let mut params = IntegrationParameters {
            dt: 0.01,
            ..Default::default()
        };
        params.num_internal_pgs_iterations = iterations;
        params.multibody_block_solve = block;
        let mut pipeline = PhysicsPipeline::new();
        let mut islands = IslandManager::new();
        let mut broad_phase = DefaultBroadPhase::default();
        let mut narrow_phase = NarrowPhase::new();
        let mut soft_bodies = SoftBodySet::new();
        let mut ccd = CCDSolver::new();
        for _ in 0..30 {
            pipeline.step(
                Vector::new(0.0, 4.0, -9.0),
                &params,
                &mut islands,
                &mut broad_phase,
                &mut narrow_phase,
                &mut bodies,
                &mut colliders,
                &mut impulse_joints,
                &mut multibody_joints,
                &mut soft_bodies,
                &mut ccd,
                &(),
                &(),
            );
        }
        let angle = |h: MultibodyJointHandle| {
            let (mb, link) = multibody_joints.get(h).expect("joint");
            mb.link(link).unwrap().joint().coords()[3]
        };
        [angle(handles[0]), angle(handles[1]), angle(handles[2])]
    }

    /// Block solve vs converged PGS on the chain, rad: f32 round-off of 30 steps (measured
    /// 3.9e-7 rad; one PGS sweep a step is 1.3e-5 rad off).
    const BLOCK_VS_PGS_RAD: f32 = 2e-6;

    #[test]
    fn the_block_solve_converges_and_falls_back_to_pgs_for_rows_on_a_second_body() {
        let off =
            |a: [f32; 3], b: [f32; 3]| (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0, f32::max);
        // Fits (motor rows and the hold's rows, on the multibody alone): one block pass is
        // where 500 PGS sweeps get, and where one sweep does not.
        let block = motor_chain(Tip::Held, true, 1);
        let converged = motor_chain(Tip::Held, false, 500);
        let one_sweep = motor_chain(Tip::Held, false, 1);
        println!("chain: block {block:?}, PGS 500 {converged:?}, PGS 1 {one_sweep:?}");
        assert!(block[0].abs() > 0.01, "the chain moves: {block:?}");
        assert!(
            off(block, converged) <= BLOCK_VS_PGS_RAD,
            "{block:?} vs {converged:?}"
        );
        assert!(
            off(one_sweep, converged) > 5.0 * BLOCK_VS_PGS_RAD,
            "{one_sweep:?}"
        );
        // A row on a second body (the tether): the block solve leaves every pass to PGS, so
        // switching it on changes no bit.
        assert_eq!(
            motor_chain(Tip::HeldAndTethered, true, 2),
            motor_chain(Tip::HeldAndTethered, false, 2)
        );
    }

    /// Residual of a solve, relative to the right-hand side: f32 round-off on a 3 × 3.
    const SOLVE_REL_TOL: f32 = 1e-5;

    fn residual(m: &DMatrix<f32>, x: &DVector<f32>, b: &DVector<f32>) -> f32 {
        (m * x - b).norm() / b.norm()
    }

    #[test]
    fn a_vanishing_pivot_takes_the_dense_path_and_still_solves() {
        // A chain 0 ← 1 ← 2 (one root-to-leaf path: every entry is on the tree pattern).
        let chain = [None, Some(0), Some(1)];
        // Eliminating dof 2 leaves dof 1 a zero pivot (1 − 1·1/1); the matrix is regular
        // (det = −1), which the pivoted LU handles.
        let singular_pivot =
            DMatrix::from_row_slice(3, 3, &[2.0, 1.0, 0.0, 1.0, 1.0, 1.0, 0.0, 1.0, 1.0]);
        let b = DVector::from_vec(vec![1.0, 2.0, 3.0]);
        let mut f = MassFactor::new();
        f.factor(&singular_pivot, &chain);
        assert!(!f.is_tree(), "a zero pivot must send it to the dense LU");
        let mut x = b.clone();
        assert!(f.solve_mut(&mut x));
        assert!(residual(&singular_pivot, &x, &b) <= SOLVE_REL_TOL, "{x}");

        // A regular tree: root 0 with two branches 1 and 2 (entries (1, 2) off the pattern).
        let tree = [None, Some(0), Some(0)];
        let m = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 0.8, 3.0, 0.0, 0.5, 0.0, 2.0]);
        f.factor(&m, &tree);
        assert!(f.is_tree());
        let mut x = b.clone();
        assert!(f.solve_mut(&mut x));
        assert!(residual(&m, &x, &b) <= SOLVE_REL_TOL, "{x}");
        // A unit right-hand side (a motor row), the sparse case of the solve.
        let e1 = DVector::from_vec(vec![0.0, 1.0, 0.0]);
        let mut x = e1.clone();
        f.solve_mut(&mut x);
        assert!(residual(&m, &x, &e1) <= SOLVE_REL_TOL, "{x}");
        // A dof numbered before its parent is not a tree numbering: dense.
        f.factor(&m, &[Some(1), None, Some(0)]);
        assert!(!f.is_tree());
    }

    #[test]
    fn the_cached_inverse_is_the_unit_solve_bit_for_bit_and_stale_after_a_refactor() {
        // A tree of 7 dofs: 0 ← 1 ← 2, 1 ← 3 ← 4, 0 ← 5 ← 6 (parents numbered first), and a
        // symmetric, diagonally dominant matrix on its pattern (entries off it are ignored).
        let tree = [None, Some(0), Some(1), Some(1), Some(3), Some(0), Some(5)];
        let n = tree.len();
        let ancestors = |k: usize| {
            let mut a = vec![k];
            let mut p = tree[k];
            while let Some(j) = p {
                a.push(j);
                p = tree[j];
            }
            a
        };
        let matrix = |scale: f32| {
            let mut m = DMatrix::<f32>::zeros(n, n);
            for k in 0..n {
                for &j in &ancestors(k)[1..] {
                    let v = scale * (0.3 + 0.1 * ((k * 7 + j * 3) % 5) as f32);
                    m[(k, j)] = v;
                    m[(j, k)] = v;
                }
                m[(k, k)] = 4.0 + k as f32;
            }
            m
        };
        let unit = |d: usize| DVector::from_fn(n, |k, _| if k == d { 1.0f32 } else { 0.0 });
        let mut f = MassFactor::new();
        for scale in [1.0, -0.7] {
            let m = matrix(scale);
            f.factor(&m, &tree);
            assert!(f.is_tree());
            f.compute_inverse();
            for d in 0..n {
                let mut solved = unit(d);
                assert!(f.solve_mut(&mut solved));
                let mut copied = unit(d);
                assert!(f.solve_unit_mut(d, &mut copied));
                assert_eq!(copied, solved, "column {d}");
                assert!(residual(&m, &copied, &unit(d)) <= SOLVE_REL_TOL);
            }
        }
        // A refactorisation leaves the cache stale until recomputed: the unit solve solves.
        let m = matrix(0.5);
        f.factor(&m, &tree);
        let mut x = unit(4);
        assert!(f.solve_unit_mut(4, &mut x));
        assert!(residual(&m, &x, &unit(4)) <= SOLVE_REL_TOL, "{x}");
        // On the dense path there is no cache: the LU solves.
        f.factor_dense(&m.as_view());
        f.compute_inverse();
        let mut x = unit(2);
        assert!(f.solve_unit_mut(2, &mut x));
        assert!(residual(&m, &x, &unit(2)) <= SOLVE_REL_TOL, "{x}");
    }
}
