//! Limb IK benchmark (harness = false): per limb of the KHR-3HV, the median time per solve of
//! the analytic solver (`arm_position` at the target's yaw, `leg_pose`) and of the numeric one
//! (`solve_limb`, default seeds) stopping at its first branch and searching every seed, with
//! the share of targets each solved; then the same numeric figures for the quadruped's four
//! 3-DOF limbs (position targets; no analytic solver). Targets are the FK of joint vectors drawn uniformly inside
//! the limits (SplitMix64, seed 1): the hook's position for a hand, the sole's pose for a foot;
//! the numeric solver is not seeded with the true angles. One thread.
//! Run: `cargo bench -p climb-robot --bench limb_ik` (add `-- --quick` for 500 targets a limb).

use climb_model::ik::{self, Chain, NumericOptions, Target};
use climb_robot::{ClimbingRobot, Limb};
use std::time::Instant;

/// Targets per limb.
const TARGETS: usize = 10_000;
const QUICK_TARGETS: usize = 500;

// The model tests' helpers (the committed KHR-3HV, a SplitMix64 generator).
#[path = "../../climb-model/tests/common.rs"]
mod common;
use common::Rng;

/// Median and share solved of `solve` over the targets, µs.
fn run(
    targets: &[(Vec<f64>, Target)],
    mut solve: impl FnMut(&[f64], &Target) -> usize,
) -> (f64, f64) {
    let mut times = Vec::with_capacity(targets.len());
    let mut solved = 0;
    for (a, t) in targets {
        let t0 = Instant::now();
        let n = std::hint::black_box(solve(a, t));
        times.push(t0.elapsed().as_secs_f64() * 1e6);
        solved += usize::from(n > 0);
    }
    times.sort_by(f64::total_cmp);
    (times[times.len() / 2], solved as f64 / targets.len() as f64)
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let count = if quick { QUICK_TARGETS } else { TARGETS };
    let robot = ClimbingRobot::new(common::khr3hv()).expect("a climbing robot");
    let first = NumericOptions {
        max_branches: 1,
        ..NumericOptions::default()
    };
    let full = NumericOptions::default();
    println!(
        "limb    targets  analytic µs (solved)  numeric first µs (solved)  numeric all µs (solved, branches/target)"
    );
    for limb in Limb::ALL {
        let chain: Chain = robot.chain(limb).expect("the limb's chain");
        let mut rng = Rng(1);
        let targets: Vec<(Vec<f64>, Target)> = (0..count)
            .map(|_| {
                let a: Vec<f64> = chain
                    .limits
                    .iter()
                    .map(|(lo, hi)| rng.uniform(*lo, *hi))
                    .collect();
                let g = chain.fk(&a);
                let t = if limb.is_upper() {
                    Target::Position(g.translation.vector.into())
                } else {
                    Target::Pose(g)
                };
                (a, t)
            })
            .collect();
        let analytic = run(&targets, |a, t| match t {
            Target::Position(p) => ik::arm_position(&chain, p, a[2]).map_or(0, |b| b.len()),
            Target::Pose(g) => ik::leg_pose(&chain, g).map_or(0, |b| b.len()),
        });
        let numeric_first = run(&targets, |_, t| ik::solve_limb(&chain, t, &first).len());
        let mut branches = 0;
        let numeric_all = run(&targets, |_, t| {
            let n = ik::solve_limb(&chain, t, &full).len();
            branches += n;
            n
        });
        println!(
            "{:<7} {count:>7}  {:>8.2} ({:>6.2} %)  {:>12.1} ({:>6.2} %)  {:>14.1} ({:>6.2} %, {:.1})",
            limb.name(),
            analytic.0,
            100.0 * analytic.1,
            numeric_first.0,
            100.0 * numeric_first.1,
            numeric_all.0,
            100.0 * numeric_all.1,
            branches as f64 / count as f64,
        );
    }
    let q = climb_model::Model::from_urdf_file(
        common::repo().join("urdf/quadruped.urdf"),
        &climb_model::LoadOptions::default(),
    )
    .expect("urdf/quadruped.urdf loads");
    for name in climb_robot::quadruped::LIMBS {
        let chain = climb_robot::quadruped::chain(&q, name).expect("the limb's chain");
        let mut rng = Rng(1);
        let targets: Vec<(Vec<f64>, Target)> = (0..count)
            .map(|_| {
                let a: Vec<f64> = chain
                    .limits
                    .iter()
                    .map(|(lo, hi)| rng.uniform(*lo, *hi))
                    .collect();
                let t = Target::Position(chain.fk(&a).translation.vector.into());
                (a, t)
            })
            .collect();
        let numeric_first = run(&targets, |_, t| ik::solve_limb(&chain, t, &first).len());
        let mut branches = 0;
        let numeric_all = run(&targets, |_, t| {
            let n = ik::solve_limb(&chain, t, &full).len();
            branches += n;
            n
        });
        println!(
            "{name:<7} {count:>7}  {:>8} ({:>6} %)  {:>12.1} ({:>6.2} %)  {:>14.1} ({:>6.2} %, {:.1})",
            "-",
            "-",
            numeric_first.0,
            100.0 * numeric_first.1,
            numeric_all.0,
            100.0 * numeric_all.1,
            branches as f64 / count as f64,
        );
    }
}
