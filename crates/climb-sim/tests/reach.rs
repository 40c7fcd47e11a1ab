//! The right-hand move of `scenes/reach.toml` (§6.5), falls and blow-ups.

mod common;

use climb_sim::SimEventKind;

use climb_sim::{SimError, SimOptions};
use common::{RunOptions, run_scene};
use nalgebra::Vector3;

/// Before its release the right hand must carry less than this share of the weight: the
/// compensation's load ramp shifts it onto the other three limbs (issue 6: "carries nothing";
/// 5 % leaves room for the servo compliance).
const UNLOADED_SHARE: f64 = 0.05;

#[test]
fn reach_ends_with_the_right_hand_on_the_new_hold() {
    let (model, scene) = common::scene("scenes/reach.toml");
    let out = run_scene(&model, &scene, &RunOptions::default()).expect("reach runs");
    assert!(!out.summary.fell, "fell: {:?}", out.summary.fall_reason);
    assert_eq!(
        out.summary.final_grips.get("r_hand").map(String::as_str),
        Some("H18"),
        "{:?}",
        out.summary.final_grips
    );
    assert_eq!(out.summary.final_grips.len(), 4);
    let kinds: Vec<(SimEventKind, &str)> = out
        .events
        .iter()
        .map(|e| (e.kind, e.limb.map_or("", |l| l.name())))
        .collect();
    assert!(
        kinds.contains(&(SimEventKind::Release, "r_hand"))
            && kinds.contains(&(SimEventKind::Grip, "r_hand")),
        "{kinds:?}"
    );
    assert!(
        !out.events
            .iter()
            .any(|e| e.kind == SimEventKind::Break || e.kind == SimEventKind::GripMissed),
        "{:?}",
        out.events
    );
    // The hand was unloaded before it let go.
    let release_t = common::first_event(&out, SimEventKind::Release).t_s;
    let before = out.samples.iter().rfind(|s| s.t_s < release_t).unwrap();
    let weight = model.total_mass() * nalgebra::Vector3::from(scene.simulation.gravity_m_s2).norm();
    let f = Vector3::from(before.grips[1].force_n).norm();
    println!(
        "right hand carries {f:.3} N of {weight:.3} N just before its release at {release_t} s; max tracking error {:.3e} rad; max torque fraction {:.3}",
        out.summary.max_tracking_error_rad, out.summary.max_torque_fraction
    );
    assert!(
        f < UNLOADED_SHARE * weight,
        "right hand still carries {f} N"
    );
    assert!(
        out.summary.max_demand_fraction <= 1.0,
        "a servo was asked past its torque–speed line: {}",
        out.summary.max_demand_fraction
    );
}

#[test]
fn letting_go_of_three_holds_is_a_fall() {
    let (model, scene) = common::scene("scenes/hang.toml");
    let dir = std::env::temp_dir().join(format!("climb-sim-fall-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let traj = dir.join("fall.json");
    let joints: Vec<&str> = model.dof_names();
    let q0 = common::start(&model, &scene).q;
    let json = serde_json::json!({
        "joints": joints,
        "waypoints": [{"t_s": 0.0, "q_rad": q0}],
        "events": [
            {"t_s": 0.5, "kind": "release", "limb": "l_hand"},
            {"t_s": 0.5, "kind": "release", "limb": "r_hand"},
            {"t_s": 0.5, "kind": "release", "limb": "l_foot"},
        ],
    });
    std::fs::write(&traj, json.to_string()).unwrap();
    let opts = RunOptions {
        trajectory: Some(traj),
        duration_s: Some(2.0),
        ..Default::default()
    };
    let out = run_scene(&model, &scene, &opts).expect("a fall is a result, not an error");
    assert!(out.summary.fell);
    let fall = out
        .events
        .iter()
        .find(|e| e.kind == SimEventKind::Fall)
        .expect("a fall event");
    assert!((fall.t_s - 0.5).abs() < 0.02, "fall at {}", fall.t_s);
    assert!(out.summary.sim_time_s < 1.0, "the run ends at the fall");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn absurd_velocity_is_an_error_naming_time_and_link() {
    let (model, mut scene) = common::scene("scenes/hang.toml");
    // Gravity of 10⁵ m/s² with no grips: 500 m/s after one 5 ms step.
    scene.simulation.gravity_m_s2 = [0.0, 0.0, -1e5];
    let opts = RunOptions {
        sim: SimOptions {
            grip_start_holds: false,
            ..Default::default()
        },
        ..Default::default()
    };
    match run_scene(&model, &scene, &opts) {
        Err(e @ SimError::BlowUp { .. }) => {
            let msg = e.to_string();
            println!("{msg}");
            assert!(
                msg.contains("t = 0.0050 s") && msg.contains("link `pelvis`"),
                "{msg}"
            );
        }
        other => panic!("expected a blow-up, got {:?}", other.map(|o| o.summary)),
    }
}

#[test]
fn a_csv_trajectory_drives_the_joints() {
    let (model, scene) = common::scene("scenes/hang.toml");
    let dir = std::env::temp_dir().join(format!("climb-sim-csv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("neck.csv");
    std::fs::write(&csv, "t_s,neck_yaw_rad\n0.0,0.0\n0.5,0.3\n1.0,0.3\n").unwrap();
    let opts = RunOptions {
        trajectory: Some(csv.clone()),
        duration_s: Some(1.5),
        ..Default::default()
    };
    let out = run_scene(&model, &scene, &opts).unwrap();
    let d = model.dof_index("neck_yaw").unwrap();
    let end = out.samples.last().unwrap();
    assert!((end.q[d] - 0.3).abs() < 0.01, "neck at {}", end.q[d]);
    std::fs::write(&csv, "t_s,neck_yaw\n0.0,zero\n").unwrap();
    let err = run_scene(&model, &scene, &opts).unwrap_err().to_string();
    assert!(err.contains("line 2") && err.contains("neck.csv"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
