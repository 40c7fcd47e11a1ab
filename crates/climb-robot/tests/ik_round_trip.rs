//! FK∘IK round trips of the analytic limb solvers (§4.3.2) over random reachable targets, and
//! agreement of the analytic and damped-least-squares solvers.

// The model tests' helpers (the committed KHR-3HV, a SplitMix64 generator).
#[path = "../../climb-model/tests/common.rs"]
mod common;

use climb_model::ik::{self, Chain, DlsOptions, Target};
use climb_robot::{ClimbingRobot, Limb};
use common::{Rng, khr3hv};

/// Samples per limb (the issue asks for at least 10,000).
const SAMPLES: usize = 10_000;
/// Round-trip tolerance on position, m, and on orientation, rad: double-precision rounding of
/// a few chained transforms is ~1e-15; 1e-9 leaves room for the square roots near full stretch.
const ROUND_TRIP_TOL: f64 = 1e-9;
/// A sample counts as "original branch recovered" when a returned solution is this close, rad.
const SAME_BRANCH_TOL_RAD: f64 = 1e-6;
/// Samples this close (rad) to a singular configuration (straight knee or elbow) are skipped,
/// since their branches coincide and the recovered angles are ill-conditioned.
const SINGULAR_MARGIN_RAD: f64 = 1e-3;

fn random_angles(limb: &Chain, rng: &mut Rng) -> Vec<f64> {
    limb.limits
        .iter()
        .map(|(lo, hi)| rng.uniform(*lo, *hi))
        .collect()
}

#[test]
fn arm_hook_position_round_trip() {
    let model = khr3hv();
    let mut rng = Rng(7);
    for limb_name in ["l_hand", "r_hand"] {
        let limb = chain(&model, limb_name);
        let (mut checked, mut recovered) = (0, 0);
        for i in 0..SAMPLES {
            let a = random_angles(&limb, &mut rng);
            if a[3].abs() < SINGULAR_MARGIN_RAD {
                continue;
            }
            let target = limb.fk(&a).translation.vector.into();
            let sols = ik::arm_position(&limb, &target, a[2]).unwrap();
            assert!(
                !sols.is_empty(),
                "{limb_name} sample {i}: no solution for reachable target {target:?} from {a:?}"
            );
            for s in &sols {
                let err = (limb.fk(s).translation.vector - target.coords).norm();
                assert!(
                    err < ROUND_TRIP_TOL,
                    "{limb_name} sample {i}: FK(IK) misses by {err:e} m with {s:?}"
                );
                assert!(
                    limb.within_limits(s),
                    "{limb_name} sample {i}: {s:?} outside the limits"
                );
                assert_eq!(s[2], a[2], "the upper-arm yaw is held fixed");
            }
            checked += 1;
            if sols.iter().any(|s| {
                s.iter()
                    .zip(&a)
                    .all(|(x, y)| (x - y).abs() < SAME_BRANCH_TOL_RAD)
            }) {
                recovered += 1;
            }
        }
        assert_eq!(
            recovered, checked,
            "{limb_name}: the original angles are among the branches every time"
        );
    }
}

#[test]
fn leg_pose_round_trip() {
    let model = khr3hv();
    let mut rng = Rng(11);
    for limb_name in ["l_foot", "r_foot"] {
        let limb = chain(&model, limb_name);
        let (mut checked, mut recovered) = (0, 0);
        for i in 0..SAMPLES {
            let a = random_angles(&limb, &mut rng);
            if a[3].abs() < SINGULAR_MARGIN_RAD {
                continue;
            }
            let target = limb.fk(&a);
            let sols = ik::leg_pose(&limb, &target).unwrap();
            assert!(
                !sols.is_empty(),
                "{limb_name} sample {i}: no solution from {a:?}"
            );
            for s in &sols {
                let g = limb.fk(s);
                let dp = (g.translation.vector - target.translation.vector).norm();
                let dr = (g.rotation.inverse() * target.rotation).angle();
                assert!(
                    dp < ROUND_TRIP_TOL && dr < ROUND_TRIP_TOL,
                    "{limb_name} sample {i}: FK(IK) misses by {dp:e} m, {dr:e} rad with {s:?} (from {a:?})"
                );
                assert!(limb.within_limits(s));
            }
            checked += 1;
            if sols.iter().any(|s| {
                s.iter()
                    .zip(&a)
                    .all(|(x, y)| (x - y).abs() < SAME_BRANCH_TOL_RAD)
            }) {
                recovered += 1;
            }
        }
        assert_eq!(
            recovered, checked,
            "{limb_name}: the original angles are among the branches every time"
        );
    }
}

/// Numeric DLS from a nearby seed lands on the same angles as the analytic branch.
#[test]
fn analytic_and_numeric_agree() {
    /// DLS converges to 1e-12 m; the angles then agree to about this, rad.
    const AGREE_TOL_RAD: f64 = 1e-7;
    let model = khr3hv();
    let mut rng = Rng(3);
    for limb_name in ["r_hand", "l_foot"] {
        let limb = chain(&model, limb_name);
        for _ in 0..200 {
            // Well-conditioned interior: 0.15 rad inside every limit, knee or elbow bent.
            let a: Vec<f64> = limb
                .limits
                .iter()
                .map(|(lo, hi)| rng.uniform(lo + 0.15, hi - 0.15))
                .collect();
            if a[3].abs() < 0.2 {
                continue;
            }
            let seed: Vec<f64> = a
                .iter()
                .zip(&limb.limits)
                .map(|(x, (lo, hi))| (x + rng.uniform(-0.05, 0.05)).clamp(*lo, *hi))
                .collect();
            let g = limb.fk(&a);
            let (num, err, analytic) = if limb_name.ends_with("hand") {
                // Hold the yaw by seeding it exactly; DLS may still move it, so compare positions.
                let t = g.translation.vector.into();
                let (num, err) =
                    ik::dls(&limb, &Target::Position(t), &seed, &DlsOptions::default());
                let analytic = ik::arm_position(&limb, &t, num[2]).unwrap();
                (num, err, analytic)
            } else {
                let (num, err) = ik::dls(&limb, &Target::Pose(g), &seed, &DlsOptions::default());
                (num, err, ik::leg_pose(&limb, &g).unwrap())
            };
            assert!(err < 1e-10, "{limb_name}: DLS did not converge ({err:e})");
            assert!(
                analytic.iter().any(|s| s
                    .iter()
                    .zip(&num)
                    .all(|(x, y)| (x - y).abs() < AGREE_TOL_RAD)),
                "{limb_name}: DLS answer {num:?} is not among the analytic branches {analytic:?}"
            );
        }
    }
}

/// Targets out of reach give no branch rather than a wrong one.
#[test]
fn unreachable_targets_give_no_solution() {
    let model = khr3hv();
    let limb = chain(&model, "r_hand");
    let far = climb_model::nalgebra::Point3::new(0.0, -0.0489, 0.081 + 0.5);
    assert!(ik::arm_position(&limb, &far, 0.0).unwrap().is_empty());
}

/// The analytic solvers' chain of a limb named in the file (`l_hand`, …).
fn chain(model: &climb_model::Model, limb: &str) -> Chain {
    ClimbingRobot::new(model.clone())
        .unwrap()
        .chain(limb.parse::<Limb>().unwrap())
        .unwrap()
}
