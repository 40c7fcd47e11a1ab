//! The static four-grip hang of `scenes/hang.toml` (issue 6): the grips carry the weight, the
//! centre of gravity stays put, the servos stay inside their torque–speed line, and gravity
//! compensation removes most of the tracking error.

mod common;

use climb_scene::ServoIntegration;
use common::{RunOptions, run_scene};
use nalgebra::Vector3;

/// The grip forces must sum to the weight within this fraction (issue 6).
const WEIGHT_TOL: f64 = 0.01;
/// Largest CoG excursion over the 10 s hang, m (issue 6).
const COG_DRIFT_TOL_M: f64 = 1e-3;
/// Force samples are judged after the first steps, s: at t = 0 the grips start unloaded and
/// take one or two steps to pick up the weight (the trace shows 10.6 N of 14.8 N at 4 ms).
const SETTLE_S: f64 = 0.05;

#[test]
fn static_hang_carries_the_weight_and_stays_still_for_10_s() {
    check_hang(ServoIntegration::BackwardEuler);
}

/// The same with `simulation.servo_integration = "trapezoidal"`.
#[test]
fn static_hang_with_the_trapezoidal_servo_force() {
    check_hang(ServoIntegration::Trapezoidal);
}

fn check_hang(integration: ServoIntegration) {
    let (model, mut scene) = common::scene("scenes/hang.toml");
    scene.simulation.servo_integration = integration;
    assert_eq!(scene.simulation.duration_s, 10.0);
    let out = run_scene(&model, &scene, &RunOptions::default()).expect("hang runs");
    let weight = model.total_mass() * nalgebra::Vector3::from(scene.simulation.gravity_m_s2);
    let mut worst: f64 = 0.0;
    for s in out.samples.iter().filter(|s| s.t_s >= SETTLE_S) {
        assert!(
            s.grips.iter().all(|g| g.active),
            "a grip let go at t = {} s",
            s.t_s
        );
        let sum: Vector3<f64> = s.grips.iter().map(|g| Vector3::from(g.force_n)).sum();
        let rel = (sum + weight).norm() / weight.norm();
        worst = worst.max(rel);
        assert!(
            rel <= WEIGHT_TOL,
            "t = {} s: grip forces sum to {sum:?}, weight {:?} ({:.3} %)",
            s.t_s,
            -weight,
            rel * 100.0
        );
    }
    let c0 = out.samples[0].cog;
    let drift = out
        .samples
        .iter()
        .map(|s| (s.cog - c0).norm())
        .fold(0.0, f64::max);
    println!(
        "hang ({integration:?}): {} samples, worst weight mismatch {:.4} %, CoG drift {:.4} mm, max torque fraction {:.3}, max tracking error {:.2e} rad",
        out.samples.len(),
        worst * 100.0,
        drift * 1000.0,
        out.summary.max_torque_fraction,
        out.summary.max_tracking_error_rad
    );
    assert!(out.summary.sim_time_s >= 10.0 - 1e-9);
    assert!(!out.summary.fell);
    assert!(drift < COG_DRIFT_TOL_M, "CoG drifted {drift} m");
    // The torque–speed line: the commanded torque never asks more than the motor can give.
    assert!(
        out.summary.max_demand_fraction <= 1.0 && out.summary.saturated_s == 0.0,
        "a servo saturated: demand {}, {} s",
        out.summary.max_demand_fraction,
        out.summary.saturated_s
    );
    for s in &out.samples {
        for (d, sv) in out.samples[0].q.iter().enumerate().map(|(d, _)| (d, d)) {
            let servo =
                climb_sim::servo::servo_table(&model, &scene.servos, &scene.path).unwrap()[sv];
            let avail = servo.available_torque(s.qd[d], s.torques_nm[d]);
            assert!(
                s.torques_nm[d].abs() <= avail + 1e-12,
                "t = {}: joint {d} torque {} above the line {avail}",
                s.t_s,
                s.torques_nm[d]
            );
        }
    }
}

/// Steady-state tracking error (largest |q* − q| over the joints, averaged over the last
/// 0.5 s of a 2 s hang).
fn steady_error(compensation: bool) -> f64 {
    let (model, mut scene) = common::scene("scenes/hang.toml");
    scene.servos.gravity_compensation = compensation;
    let opts = RunOptions {
        duration_s: Some(2.0),
        ..Default::default()
    };
    let out = run_scene(&model, &scene, &opts).expect("hang runs");
    let tail: Vec<f64> = out
        .samples
        .iter()
        .filter(|s| s.t_s >= 1.5)
        .map(|s| {
            s.q.iter()
                .zip(&s.setpoints)
                .map(|(q, r)| (q - r).abs())
                .fold(0.0, f64::max)
        })
        .collect();
    tail.iter().sum::<f64>() / tail.len() as f64
}

#[test]
fn gravity_compensation_cuts_the_hang_tracking_error_fivefold() {
    let with = steady_error(true);
    let without = steady_error(false);
    println!(
        "steady-state tracking error of the four-grip hang: {with:.3e} rad with compensation, {without:.3e} rad without (ratio {:.1})",
        without / with
    );
    assert!(
        without > 1e-3,
        "without compensation the servos should droop visibly: {without}"
    );
    assert!(
        with <= without / 5.0,
        "compensated {with} vs uncompensated {without}"
    );
}

#[test]
fn same_scene_gives_bit_identical_traces() {
    let (model, scene) = common::scene("scenes/hang.toml");
    let opts = RunOptions {
        duration_s: Some(1.0),
        ..Default::default()
    };
    let a = run_scene(&model, &scene, &opts).unwrap();
    let b = run_scene(&model, &scene, &opts).unwrap();
    assert!(a.samples.len() > 100);
    // Bit for bit: every float of every sample (f64 `==` on finite values is bit equality up to ±0).
    let bits = |r: &climb_sim::RunRecord| -> Vec<u64> {
        r.samples
            .iter()
            .flat_map(|s| {
                s.q.iter()
                    .chain(&s.qd)
                    .chain(&s.torques_nm)
                    .chain(s.cog.coords.iter())
                    .map(|v| v.to_bits())
                    .collect::<Vec<_>>()
            })
            .collect()
    };
    assert!(bits(&a) == bits(&b), "traces differ");
}
