//! `climb inspect` and `climb check` from the outside: output keys, numbers and exit codes.

use std::path::PathBuf;
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn climb(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_climb"))
        .args(args)
        .current_dir(repo())
        .output()
        .expect("climb runs")
}

/// Total mass and height tolerances of the "done when" (1.510 ± 0.008 kg, 0.401 ± 0.004 m).
const MASS_TOL_KG: f64 = 0.008;
const HEIGHT_TOL_M: f64 = 0.004;

#[test]
fn inspect_json_reports_the_khr3hv() {
    let out = climb(&["inspect", "urdf/khr3hv.urdf", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["dof"], 22);
    assert!((v["total_mass_kg"].as_f64().unwrap() - 1.510).abs() < MASS_TOL_KG);
    assert!((v["height_m"].as_f64().unwrap() - 0.401).abs() < HEIGHT_TOL_M);
    assert_eq!(v["com_m"].as_array().unwrap().len(), 3);
    let joints = v["joints"].as_array().unwrap();
    let revolute: Vec<&serde_json::Value> =
        joints.iter().filter(|j| j["type"] == "revolute").collect();
    assert_eq!(revolute.len(), 22);
    assert_eq!(revolute[2]["name"], "r_shoulder_pitch");
    for j in revolute {
        for k in [
            "axis",
            "lower_rad",
            "upper_rad",
            "effort_nm",
            "velocity_rad_s",
        ] {
            assert!(!j[k].is_null(), "{k} missing in {j}");
        }
    }
}

#[test]
fn inspect_table_and_bad_input_exit_codes() {
    let out = climb(&["inspect", "urdf/khr3hv.urdf"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("dof        22") && text.contains("r_knee_pitch"),
        "{text}"
    );
    let out = climb(&["inspect", "no/such.urdf"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no/such.urdf"));
}

#[test]
fn check_accepts_the_pegboard_and_refuses_a_broken_scene() {
    let out = climb(&["check", "scenes/pegboard_rhsa.toml"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("34 ring holds"));
    // The second robot's limbs and servos come from its climbing description.
    let out = climb(&["check", "scenes/quadruped_wall.toml"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.contains("lf (hook), rf (hook), lh (foot), rh (foot)")
            && text.contains("4.1 N·m stall")
            && text.contains("XM430-W350"),
        "{text}"
    );
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let bad = dir.join("broken_scene.toml");
    let text = std::fs::read_to_string(repo().join("scenes/pegboard_rhsa.toml"))
        .unwrap()
        .replace("hole_pitch_mm = 35", "hole_pitch_mm = 35\nwheels = 4");
    std::fs::write(
        &bad,
        text.replace(
            "../urdf/khr3hv.urdf",
            &repo().join("urdf/khr3hv.urdf").display().to_string(),
        ),
    )
    .unwrap();
    let out = climb(&["check", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("broken_scene.toml:") && err.contains("wheels"),
        "{err}"
    );
}
