//! Regression tests on centre-of-gravity traces: each shipped scene is run with `climb run`
//! and its CoG trace compared with the golden one under `tests/golden/cog/`.
//!
//! Goldens change only by an explicit step: `UPDATE_GOLDEN=1 cargo test --release --test
//! cog_regression` rewrites them from the current build (review the plot and the diff, then
//! commit). An ordinary run never writes them.

use climb_report::{CogTrace, Tolerance, compare};
use std::path::PathBuf;
use std::process::Command;

/// Largest CoG difference per axis accepted, m. rapier runs with enhanced determinism, so the
/// same build reproduces a trace bit for bit; 0.1 mm leaves room for floating-point
/// differences between compilers and CPUs while catching any change a person could see in the
/// plot (the hang test's own drift budget is 1 mm).
const COG_TOLERANCE_M: f64 = 1e-4;
/// The run must last as long as the golden, to one trace sample (10 ms at 100 Hz).
const DURATION_TOLERANCE_S: f64 = 0.0101;
/// Goldens keep every 10th trace sample (10 Hz): enough to see the motion, small to review.
const GOLDEN_EVERY: usize = 10;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Run a scene and compare (or, with UPDATE_GOLDEN=1, rewrite) its golden CoG trace.
fn check_scene(name: &str) {
    let summary = check_run(name, &[], Some(0));
    assert_eq!(summary["fell"], false);
}

/// `climb run`'s summary.json as JSON.
type Summary = serde_json::Value;

/// Run `climb run scenes/<name>.toml` with extra arguments, check its exit code and compare
/// (or, with UPDATE_GOLDEN=1, rewrite) its golden CoG trace.
fn check_run(name: &str, extra: &[&str], expect_code: Option<i32>) -> Summary {
    check_run_scene(name, &format!("scenes/{name}.toml"), extra, expect_code)
}

/// [`check_run`] on the scene file `scene` (relative to the repository root, or absolute),
/// compared with the golden `tests/golden/cog/<name>.csv`.
fn check_run_scene(name: &str, scene: &str, extra: &[&str], expect_code: Option<i32>) -> Summary {
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("cog_regression_{name}"));
    let _ = std::fs::remove_dir_all(&out);
    let run = Command::new(env!("CARGO_BIN_EXE_climb"))
        .args(["run", scene, "--no-video", "--out"])
        .arg(&out)
        .args(extra)
        .current_dir(repo())
        .output()
        .expect("climb runs");
    assert_eq!(
        run.status.code(),
        expect_code,
        "climb run {name}:\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["fell"], false, "{name}: the robot fell");
    let actual = CogTrace::read_csv(&out.join("trace.csv")).unwrap();
    let golden_path = repo().join(format!("tests/golden/cog/{name}.csv"));
    if std::env::var_os("UPDATE_GOLDEN").is_some_and(|v| v == "1") {
        std::fs::write(&golden_path, actual.every(GOLDEN_EVERY).to_csv()).unwrap();
        eprintln!("rewrote {}", golden_path.display());
        return summary;
    }
    let golden = CogTrace::read_csv(&golden_path)
        .unwrap_or_else(|e| panic!("{e}; create it with UPDATE_GOLDEN=1"));
    let tol = Tolerance {
        position_m: COG_TOLERANCE_M,
        duration_s: DURATION_TOLERANCE_S,
    };
    let c = compare(&golden, &actual, tol);
    assert!(
        c.passed(),
        "{name}: {c}\n(if the change is intended, rerun with UPDATE_GOLDEN=1 and commit the new golden)"
    );
    summary
}

#[test]
fn hang_cog_trace_matches_golden() {
    check_scene("hang");
}

#[test]
fn reach_cog_trace_matches_golden() {
    check_scene("reach");
}

/// The shipped pegboard climb, as in §6.6 (`scenes/pegboard.toml`: the contact planner, row by
/// row, to the right hand on the top row): the feet start on the bottom row, the right hand
/// moves at least four times, it ends on a top-row hold with no fall, and the CoG trace
/// matches its golden.
#[test]
fn pegboard_climb_cog_trace_matches_golden() {
    let summary = check_run("pegboard", &["--no-frames"], Some(0));
    assert_eq!(summary["reached_top"], true, "{summary}");
    assert!(summary["limb_moves"].as_u64().unwrap() >= 12, "{summary}");
    let route = summary["route"].as_array().expect("a route");
    assert!(route.len() >= 5, "right-hand route {route:?}");
    assert!(
        summary["max_demand_fraction"].as_f64().unwrap() <= 1.0,
        "a servo was asked past its torque-speed line: {summary}"
    );
}

/// The dissertation's planner on the same board (`scenes/pegboard_rhsa.toml`: RHSA, the 4-3-4
/// local planner and the paper motion) — planner, local planner and simulator together; the
/// right hand must end on a top-row hold with no fall, and the CoG trace match its golden.
#[test]
fn pegboard_rhsa_climb_cog_trace_matches_golden() {
    let summary = check_run("pegboard_rhsa", &["--no-frames"], Some(0));
    assert_eq!(summary["reached_top"], true, "{summary}");
    assert!(summary["limb_moves"].as_u64().unwrap() >= 3, "{summary}");
    assert!(
        summary["max_demand_fraction"].as_f64().unwrap() <= 1.0,
        "a servo was asked past its torque-speed line: {summary}"
    );
}

/// A 3 m ladder written by `climb wall ladder` (pairs 70 mm apart, seed 1), planned by the
/// contact planner and climbed to the top in simulation; its CoG trace matches its golden.
#[test]
fn ladder_3_m_climb_cog_trace_matches_golden() {
    let scene = generated_wall(
        "ladder_3000",
        &["ladder", "--height-mm", "3000", "--seed", "1"],
    );
    let summary = check_run_scene(
        "ladder_3000",
        scene.to_str().unwrap(),
        &["--no-frames"],
        Some(0),
    );
    assert_climbed(&summary);
}

/// `climb wall <args> --out <tmp>/<name>.toml`: the scene file written.
fn generated_wall(name: &str, args: &[&str]) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cog_regression_walls");
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join(format!("{name}.toml"));
    let wall = Command::new(env!("CARGO_BIN_EXE_climb"))
        .arg("wall")
        .args(args)
        .arg("--out")
        .arg(&scene)
        .current_dir(repo())
        .output()
        .expect("climb runs");
    assert!(
        wall.status.success(),
        "climb wall: {}",
        String::from_utf8_lossy(&wall.stderr)
    );
    scene
}

/// A climb that summary and golden both pin: to the top, no fall, every servo inside its line.
fn assert_climbed(summary: &Summary) {
    assert_eq!(summary["reached_top"], true, "{summary}");
    assert!(
        summary["max_demand_fraction"].as_f64().unwrap() <= 1.0,
        "a servo was asked past its torque-speed line: {summary}"
    );
}

/// The pegboard's holds on a 110° overhang (`scenes/overhang.toml`), climbed to the top row:
/// the hooks carry the weight, the feet push.
#[test]
fn overhang_climb_cog_trace_matches_golden() {
    assert_climbed(&check_run("overhang", &["--no-frames"], Some(0)));
}

/// The pegboard's holds as jugs on a 75° slab with rubber hands (`scenes/slab_jugs.toml`):
/// every limb presses on its jug inside the friction cone, none slips, and the climb reaches
/// the top row.
#[test]
fn slab_jugs_climb_cog_trace_matches_golden() {
    let summary = check_run("slab_jugs", &["--no-frames"], Some(0));
    assert_climbed(&summary);
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cog_regression_slab_jugs");
    let events = std::fs::read_to_string(out.join("events.jsonl")).unwrap();
    for bad in ["\"break\"", "\"grip_missed\""] {
        assert!(!events.contains(bad), "a {bad} event: {events}");
    }
}

/// The pegboard's holds on a kicker (`scenes/kicker.toml`: 350 mm of 120° under a vertical
/// headwall), climbed to the top row across the lip.
#[test]
fn kicker_climb_cog_trace_matches_golden() {
    assert_climbed(&check_run("kicker", &["--no-frames"], Some(0)));
}

/// A 910 mm ladder written by `climb wall ladder --incline-deg 75` (pairs, seed 1): a slab,
/// the feet carrying more of the weight, climbed to the top.
#[test]
fn slab_ladder_climb_cog_trace_matches_golden() {
    let scene = generated_wall(
        "slab_ladder_75",
        &[
            "ladder",
            "--height-mm",
            "910",
            "--seed",
            "1",
            "--incline-deg",
            "75",
        ],
    );
    let summary = check_run_scene(
        "slab_ladder_75",
        scene.to_str().unwrap(),
        &["--no-frames"],
        Some(0),
    );
    assert_climbed(&summary);
}

/// The second robot, the HubRobo-type quadruped (`scenes/quadruped_wall.toml`: its own URDF,
/// climbing description and servos), planned by the same contact planner and climbed to the
/// top row with no fall, no missed or broken grip and every servo inside its line; its CoG
/// trace matches its golden.
#[test]
fn quadruped_wall_climb_cog_trace_matches_golden() {
    let summary = check_run("quadruped_wall", &["--no-frames"], Some(0));
    assert_climbed(&summary);
    assert!(summary["limb_moves"].as_u64().unwrap() >= 8, "{summary}");
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cog_regression_quadruped_wall");
    let events = std::fs::read_to_string(out.join("events.jsonl")).unwrap();
    for bad in ["\"break\"", "\"grip_missed\""] {
        assert!(!events.contains(bad), "a {bad} event: {events}");
    }
}
