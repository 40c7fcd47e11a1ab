//! `simulation.servo_integration`: the trapezoidal servo force against rapier's implicit
//! (backward Euler) motor, on the reach of `scenes/reach.toml` (a moving right hand, then a grip).

mod common;

use climb_scene::ServoIntegration;
use common::{RunOptions, run_scene};

/// The coarse step compared, s (the shipped scenes' dt).
const COARSE_DT_S: f64 = 0.005;
/// The reference step, s: a tenth of the coarse one; each integration is compared with its own
/// run at this step.
const FINE_DT_S: f64 = 0.0005;
/// The trapezoidal force must leave at most this fraction of backward Euler's CoG error at the
/// coarse step. Measured on the reach: 0.080 / 0.273 mm = 0.29 with its targets sampled at mid-step
/// (`climb_sim::sim::target_sample_time`); sampled at the step's end as backward Euler's are, it
/// was 0.168 / 0.273 = 0.61, which this bound rejects. On the RHSA pegboard climb
/// (`cargo bench -p climb-cli --bench pegboard`) the ratio is about 0.26 at 5 ms.
const MAX_ERROR_RATIO: f64 = 0.5;

/// Largest CoG distance between two runs at their common sample times, m.
fn cog_gap(a: &climb_sim::RunRecord, b: &climb_sim::RunRecord) -> f64 {
    let mut worst: f64 = 0.0;
    for s in &a.samples {
        if let Some(o) = b.samples.iter().find(|o| (o.t_s - s.t_s).abs() < 1e-9) {
            worst = worst.max((o.cog - s.cog).norm());
        }
    }
    worst
}

fn reach(integration: ServoIntegration, dt_s: f64) -> climb_sim::RunRecord {
    let (model, mut scene) = common::scene("scenes/reach.toml");
    scene.simulation.dt_s = dt_s;
    scene.simulation.servo_integration = integration;
    let out = run_scene(&model, &scene, &RunOptions::default()).expect("reach runs");
    assert!(!out.summary.fell, "{integration:?} at dt {dt_s}: fell");
    assert_eq!(
        out.summary.final_grips.get("r_hand").map(String::as_str),
        Some("H18"),
        "{integration:?} at dt {dt_s}: {:?}",
        out.summary.final_grips
    );
    out
}

#[test]
fn the_trapezoidal_servo_force_has_a_smaller_time_step_error() {
    let mut errors = Vec::new();
    for integration in [
        ServoIntegration::BackwardEuler,
        ServoIntegration::Trapezoidal,
    ] {
        let fine = reach(integration, FINE_DT_S);
        let coarse = reach(integration, COARSE_DT_S);
        let e = cog_gap(&fine, &coarse);
        println!(
            "{integration:?}: CoG at dt {} ms within {:.4} mm of its dt {} ms run; max torque fraction {:.3}",
            COARSE_DT_S * 1e3,
            e * 1e3,
            FINE_DT_S * 1e3,
            coarse.summary.max_torque_fraction
        );
        errors.push((fine, e));
    }
    // Both converge to the same motion as dt shrinks.
    let between = cog_gap(&errors[0].0, &errors[1].0);
    println!(
        "the two dt {} ms runs: {:.4} mm apart",
        FINE_DT_S * 1e3,
        between * 1e3
    );
    assert!(
        errors[1].1 <= MAX_ERROR_RATIO * errors[0].1,
        "trapezoidal {:.4} mm vs backward Euler {:.4} mm",
        errors[1].1 * 1e3,
        errors[0].1 * 1e3
    );
}
