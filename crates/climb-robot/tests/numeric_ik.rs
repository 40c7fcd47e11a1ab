//! The numeric limb solver (`ik::numeric`) on the KHR-3HV's four limbs: FK round trips over
//! random reachable targets, solved without the true angles as a seed, agreement with the
//! analytic solvers' branches, and the dispatcher's choice of solver.

// The model tests' helpers (the committed KHR-3HV, a SplitMix64 generator).
#[path = "../../climb-model/tests/common.rs"]
mod common;

use climb_model::ik::{self, Chain, ChainStructure, NumericOptions, Solver, Target};
use climb_model::nalgebra::Point3;
use climb_robot::{ClimbingRobot, Limb};
use common::{Rng, khr3hv};

/// Targets per limb (the issue asks for 10,000).
const SAMPLES: usize = 10_000;
/// Of those, the first this many are also solved by the full search (every branch the seeds
/// reach), which costs 10–15 times the first branch's time.
const FULL_SEARCH_SAMPLES: usize = 1_000;
/// FK(IK) accuracy the issue asks for, m and rad.
const ACCURACY: f64 = 1e-6;
/// Least share of targets with a branch found (first branch), per limb. Measured (seeds of this
/// file): l_hand and r_hand 100 %, l_foot 99.93 %, r_foot 99.94 %; a little below that.
const MIN_CONVERGENCE: [f64; 4] = [0.9995, 0.9995, 0.998, 0.998];
/// Least share of the analytic solvers' branches that the numeric full search also finds, and
/// of the numeric branches that are analytic ones. Measured on 1,000 targets a limb: found
/// l_hand 1978/1982, r_hand 1938/1941, l_foot 999/1000, r_foot 999/1000 (99.8–99.9 %); every
/// numeric branch analytic. With 16 Halton seeds l_hand found 98.7 %, with 64 all.
const MIN_AGREEMENT: f64 = 0.995;
/// A numeric branch is an analytic one when every angle agrees within this, rad (both
/// converge to ~1e-10 m; away from a singularity the angles then agree to ~1e-8 rad).
const SAME_BRANCH_TOL_RAD: f64 = 1e-5;

fn random_angles(limb: &Chain, rng: &mut Rng) -> Vec<f64> {
    limb.limits
        .iter()
        .map(|(lo, hi)| rng.uniform(*lo, *hi))
        .collect()
}

/// The target a limb's angles reach: the hook's position for a hand, the sole's pose for a foot.
fn target_of(limb: Limb, chain: &Chain, a: &[f64]) -> Target {
    let g = chain.fk(a);
    if limb.is_upper() {
        Target::Position(g.translation.vector.into())
    } else {
        Target::Pose(g)
    }
}

/// The FK error of `a` from `target`: m, and rad for a pose.
fn fk_error(chain: &Chain, target: &Target, a: &[f64]) -> (f64, f64) {
    let g = chain.fk(a);
    match target {
        Target::Position(p) => ((g.translation.vector - p.coords).norm(), 0.0),
        Target::Pose(t) => (
            (g.translation.vector - t.translation.vector).norm(),
            (g.rotation.inverse() * t.rotation).angle(),
        ),
    }
}

fn same_branch(a: &[f64], b: &[f64]) -> bool {
    a.iter()
        .zip(b)
        .all(|(x, y)| (x - y).abs() < SAME_BRANCH_TOL_RAD)
}

fn chains() -> Vec<(Limb, Chain)> {
    let robot = ClimbingRobot::new(khr3hv()).unwrap();
    Limb::ALL
        .iter()
        .map(|&l| (l, robot.chain(l).unwrap()))
        .collect()
}

#[test]
fn khr3hv_limbs_have_the_analytic_structure() {
    for (limb, chain) in chains() {
        let want = if limb.is_upper() {
            ChainStructure::Khr3hvArm
        } else {
            ChainStructure::Khr3hvLeg
        };
        assert_eq!(chain.structure(), want, "{limb}");
    }
}

/// 10,000 FK targets per limb, none seeded with its angles: the share solved, and every
/// branch inside the limits and within [`ACCURACY`]; the first 1,000 also by the full search.
#[test]
fn numeric_round_trip_on_every_limb() {
    for (limb, chain) in chains() {
        let first = NumericOptions {
            max_branches: 1,
            ..NumericOptions::default()
        };
        let full = NumericOptions::default();
        let mut rng = Rng(21 + limb.index() as u64);
        let (mut solved, mut full_solved, mut worst) = (0, 0, (0.0f64, 0.0f64));
        for i in 0..SAMPLES {
            let a = random_angles(&chain, &mut rng);
            let target = target_of(limb, &chain, &a);
            let mut sols = ik::solve_limb(&chain, &target, &first);
            solved += usize::from(!sols.is_empty());
            if i < FULL_SEARCH_SAMPLES {
                let all = ik::solve_limb(&chain, &target, &full);
                assert!(
                    sols.is_empty() || !all.is_empty(),
                    "{limb} sample {i}: the full search finds less than the first branch"
                );
                full_solved += usize::from(!all.is_empty());
                sols.extend(all);
            }
            for s in &sols {
                assert!(
                    chain.within_limits(s),
                    "{limb} sample {i}: {s:?} outside limits"
                );
                let (dp, dr) = fk_error(&chain, &target, s);
                assert!(
                    dp <= ACCURACY && dr <= ACCURACY,
                    "{limb} sample {i}: FK(IK) misses by {dp:e} m, {dr:e} rad"
                );
                worst = (worst.0.max(dp), worst.1.max(dr));
            }
        }
        let rate = solved as f64 / SAMPLES as f64;
        println!(
            "{limb}: {solved}/{SAMPLES} solved (first branch), {full_solved}/{FULL_SEARCH_SAMPLES} \
             (full search), worst {:.1e} m, {:.1e} rad",
            worst.0, worst.1
        );
        assert!(
            rate >= MIN_CONVERGENCE[limb.index()],
            "{limb}: {solved}/{SAMPLES} targets solved"
        );
    }
}

/// Every branch of the analytic solvers is among the numeric full search's, and every numeric
/// branch is an analytic one. For an arm the problem is made the analytic one's: the upper-arm
/// yaw is pinned by setting its limits to the target's yaw.
#[test]
fn numeric_search_finds_the_analytic_branches() {
    let opts = NumericOptions::default();
    for (limb, chain) in chains() {
        let mut rng = Rng(31 + limb.index() as u64);
        let (mut analytic_n, mut found, mut numeric_n, mut matched) = (0, 0, 0, 0);
        for _ in 0..FULL_SEARCH_SAMPLES {
            let a = random_angles(&chain, &mut rng);
            let g = chain.fk(&a);
            let (pinned, analytic, numeric) = if limb.is_upper() {
                let mut pinned = chain.clone();
                pinned.limits[2] = (a[2], a[2]);
                let p: Point3<f64> = g.translation.vector.into();
                let analytic = ik::arm_position(&chain, &p, a[2]).unwrap();
                let numeric = ik::solve_limb(&pinned, &Target::Position(p), &opts);
                (pinned, analytic, numeric)
            } else {
                let analytic = ik::leg_pose(&chain, &g).unwrap();
                let numeric = ik::solve_limb(&chain, &Target::Pose(g), &opts);
                (chain.clone(), analytic, numeric)
            };
            assert!(numeric.iter().all(|s| pinned.within_limits(s)));
            analytic_n += analytic.len();
            found += analytic
                .iter()
                .filter(|s| numeric.iter().any(|n| same_branch(s, n)))
                .count();
            numeric_n += numeric.len();
            matched += numeric
                .iter()
                .filter(|n| analytic.iter().any(|s| same_branch(s, n)))
                .count();
        }
        println!(
            "{limb}: numeric found {found}/{analytic_n} analytic branches; \
             {matched}/{numeric_n} numeric branches are analytic"
        );
        assert!(
            found as f64 >= MIN_AGREEMENT * analytic_n as f64,
            "{limb}: {found}/{analytic_n}"
        );
        assert!(
            matched as f64 >= MIN_AGREEMENT * numeric_n as f64,
            "{limb}: {matched}/{numeric_n}"
        );
    }
}

/// The dispatcher: analytic for a leg's pose and for an arm's position reachable at the
/// preferred yaw, numeric for a leg's position and when the arm needs another yaw.
#[test]
fn solve_any_picks_the_solver() {
    let mut rng = Rng(41);
    for (limb, chain) in chains() {
        let a = random_angles(&chain, &mut rng);
        let g = chain.fk(&a);
        let p: Point3<f64> = g.translation.vector.into();
        let preferred = NumericOptions {
            preferred: a.clone(),
            ..NumericOptions::default()
        };
        if limb.is_upper() {
            let r = ik::solve_any(&chain, &Target::Position(p), &preferred);
            assert_eq!(r.solver, Solver::Analytic, "{limb}");
            assert!(r.branches.iter().any(|s| same_branch(s, &a)), "{limb}");
            // A target out of reach with the yaw at the far end of its range from the target's
            // own: the numeric solver frees the yaw.
            let (lo, hi) = chain.limits[2];
            let (b, yaw) = (0..1000)
                .map(|_| {
                    let b = random_angles(&chain, &mut rng);
                    let yaw = if b[2] > 0.5 * (lo + hi) { lo } else { hi };
                    (b, yaw)
                })
                .find(|(b, yaw)| {
                    let q: Point3<f64> = chain.fk(b).translation.vector.into();
                    ik::arm_position(&chain, &q, *yaw).unwrap().is_empty()
                })
                .expect("a target out of reach at the far yaw");
            let q = Target::Position(chain.fk(&b).translation.vector.into());
            let far = NumericOptions {
                preferred: vec![b[0], b[1], yaw, b[3]],
                ..NumericOptions::default()
            };
            let r = ik::solve_any(&chain, &q, &far);
            assert_eq!(r.solver, Solver::Numeric, "{limb}");
            assert!(!r.branches.is_empty(), "{limb}");
            for s in &r.branches {
                assert!(fk_error(&chain, &q, s).0 <= ACCURACY);
            }
        } else {
            let r = ik::solve_any(&chain, &Target::Pose(g), &preferred);
            assert_eq!(r.solver, Solver::Analytic, "{limb}");
            assert!(r.branches.iter().any(|s| same_branch(s, &a)), "{limb}");
            let r = ik::solve_any(&chain, &Target::Position(p), &preferred);
            assert_eq!(r.solver, Solver::Numeric, "{limb}");
            assert!(!r.branches.is_empty(), "{limb}");
        }
    }
}
