//! Every bad number the reliability issue found is refused where it enters, with a message a
//! person can act on: the file, the line, the key, the value as a person writes it.

use climb_scene::trajectory::Trajectory;
use climb_scene::{Scene, SceneError};
use std::path::Path;

const MINIMAL: &str = r#"
[robot]
urdf = "robot.urdf"

[wall]
width_mm = 910
height_mm = 910
hole_pitch_mm = 35

[[wall.holds]]
x_mm = 455
y_mm = 105
"#;

fn parse(text: &str) -> Result<Scene, SceneError> {
    Scene::from_str_at(text, Path::new("scenes/test.toml"))
}

/// The error of `MINIMAL` with `extra` appended (a table and its keys).
fn err_with(extra: &str) -> String {
    let text = format!("{MINIMAL}\n{extra}\n");
    parse(&text)
        .expect_err(&format!("must be refused: {extra}"))
        .to_string()
}

fn err_replace(from: &str, to: &str) -> String {
    let text = MINIMAL.replace(from, to);
    assert_ne!(text, MINIMAL);
    parse(&text)
        .expect_err(&format!("must be refused: {to}"))
        .to_string()
}

fn assert_names(msg: &str, key: &str, value: &str) {
    assert!(msg.starts_with("scenes/test.toml:"), "{msg}");
    assert!(msg.contains(&format!("`{key}`")), "no key {key}: {msg}");
    assert!(msg.contains(value), "no value {value}: {msg}");
    assert!(
        !msg.contains("f64") && !msg.contains("usize") && !msg.contains("u32"),
        "{msg}"
    );
}

#[test]
fn the_minimal_scene_loads() {
    parse(MINIMAL).unwrap();
}

#[test]
fn non_finite_robot_pose_is_refused() {
    for v in ["nan", "inf", "-inf"] {
        let m = err_replace(
            "urdf = \"robot.urdf\"",
            &format!("urdf = \"robot.urdf\"\nbase_position_m = [0.4, {v}, 0.5]"),
        );
        assert_names(&m, "robot.base_position_m", v);
        assert!(m.contains(":4:1:"), "{m}");
        let m = err_replace(
            "urdf = \"robot.urdf\"",
            &format!("urdf = \"robot.urdf\"\nbase_rpy_deg = [0, 0, {v}]"),
        );
        assert_names(&m, "robot.base_rpy_deg", v);
    }
    let m = err_replace(
        "urdf = \"robot.urdf\"",
        "urdf = \"robot.urdf\"\nbase_position_m = [1e7, 0, 0]",
    );
    assert_names(&m, "robot.base_position_m", "1e7");
}

#[test]
fn wall_grid_numbers_must_be_finite() {
    let m = err_replace(
        "hole_pitch_mm = 35",
        "hole_pitch_mm = 35\nhole_tolerance_mm = nan",
    );
    assert_names(&m, "wall.hole_tolerance_mm", "nan");
    let m = err_replace(
        "hole_pitch_mm = 35",
        "hole_pitch_mm = 35\nhole_tolerance_mm = 20",
    );
    assert_names(&m, "wall.hole_tolerance_mm", "half the hole pitch");
    let m = err_replace(
        "hole_pitch_mm = 35",
        "hole_pitch_mm = 35\nhole_offset_mm = [nan, 0]",
    );
    assert_names(&m, "wall.hole_offset_mm", "nan");
    let m = err_replace(
        "hole_pitch_mm = 35",
        "hole_pitch_mm = 35\nhole_offset_mm = [0, inf]",
    );
    assert_names(&m, "wall.hole_offset_mm", "inf");
}

#[test]
fn planner_reaches_and_margins_are_checked() {
    for (k, v) in [
        ("arm_reach_mm", "-5"),
        ("arm_reach_mm", "nan"),
        ("leg_reach_mm", "-1"),
        ("top_margin_mm", "-200"),
        ("top_margin_mm", "nan"),
    ] {
        let m = err_with(&format!("[planning]\n{k} = {v}"));
        assert_names(&m, &format!("planning.{k}"), v);
    }
}

#[test]
fn unbounded_work_is_refused_with_the_limit_named() {
    let cases = [
        (
            "[planning]\nscan_step_mm = 0.1",
            "planning.scan_step_mm",
            "scan_points",
        ),
        (
            "[planning]\nscan_step_mm = 1e-3",
            "planning.scan_step_mm",
            "scan_points",
        ),
        (
            "[servos]\nno_load_speed_rad_s = 1e-9",
            "servos.no_load_speed_rad_s",
            "no_load_speed_min_rad_s",
        ),
        ("[simulation]\ndt_s = 1e-9", "simulation.dt_s", "dt_min_s"),
        (
            "[simulation]\nduration_s = 3000\ndt_s = 1e-4",
            "simulation.dt_s",
            "sim_steps",
        ),
        (
            "[simulation]\nsubsteps = 1000000000",
            "simulation.substeps",
            "substeps",
        ),
        (
            "[simulation]\nduration_s = 1e300",
            "simulation.duration_s",
            "duration_s",
        ),
        (
            "[outputs]\nsnapshot_every_s = 1e-6",
            "outputs.snapshot_every_s",
            "snapshots",
        ),
        (
            "[outputs]\ntrace_rate_hz = 1e6\n[simulation]\nduration_s = 100",
            "outputs.trace_rate_hz",
            "trace_rows",
        ),
        (
            "[planning]\nmove_duration_s = 1e9",
            "planning.move_duration_s",
            "move_duration_s",
        ),
        (
            "[camera]\nwidth_px = 8192\nheight_px = 8192\n[simulation]\nduration_s = 40",
            "outputs.video_fps",
            "video_pixels",
        ),
    ];
    for (extra, key, limit) in cases {
        let m = err_with(extra);
        assert_names(&m, key, limit);
        assert!(
            m.contains(&format!("CLIMB_LIMIT_{}", limit.to_uppercase())),
            "the message must say how to raise the limit: {m}"
        );
        assert!(!m.contains("00000000"), "numbers must be short: {m}");
    }
    let times: Vec<String> = (0..10_000)
        .map(|i| format!("{}", i as f64 * 0.001))
        .collect();
    let m = err_with(&format!("[outputs]\nsnapshots_s = [{}]", times.join(", ")));
    assert_names(&m, "outputs.snapshots_s", "10000 times");
    let m = err_replace("width_mm = 910", "width_mm = 1e7");
    assert_names(&m, "wall.width_mm", "1e7");
    assert!(m.contains("wall_side_mm"), "{m}");
}

#[test]
fn a_limit_can_be_raised_deliberately() {
    // Each test binary is its own process; this is the only test here that sets the variable.
    let text = format!("{MINIMAL}\n[planning]\nscan_step_mm = 0.5\n");
    assert!(parse(&text).is_err());
    // SAFETY: no other test of this binary reads CLIMB_LIMIT_SCAN_POINTS.
    unsafe { std::env::set_var("CLIMB_LIMIT_SCAN_POINTS", "1e7") };
    let ok = parse(&text);
    unsafe { std::env::remove_var("CLIMB_LIMIT_SCAN_POINTS") };
    ok.expect("a raised limit lets the scene through");
}

#[test]
fn numbers_print_as_a_person_writes_them() {
    let m = err_with("[simulation]\ngrip_break_force_n = 1e308");
    assert_names(&m, "simulation.grip_break_force_n", "1e308");
    assert!(m.len() < 200, "{m}");
    let m = err_with("[simulation]\ndt_s = 0.5");
    assert!(m.contains("0.5") && m.contains("0.02"), "{m}");
}

#[test]
fn messages_carry_no_rust_type_names() {
    for (extra, want) in [
        ("[simulation]\nsubsteps = -1", "a whole number"),
        ("[simulation]\nsubsteps = 1e9", "a whole number"),
        (
            "[simulation]\nsubsteps = 99999999999999999999999",
            "a whole number",
        ),
        ("[camera]\nwidth_px = 1.5", "a whole number"),
        ("[simulation]\ndt_s = \"fast\"", "a number"),
        ("[outputs]\ncog_plot = 3", "true or false"),
    ] {
        let m = err_with(extra);
        assert!(m.contains(want), "{extra}: {m}");
        for t in ["usize", "u32", "i128", "f64", "bool`"] {
            assert!(!m.contains(t), "{extra}: {m}");
        }
    }
}

#[test]
fn an_enum_of_the_wrong_type_lists_the_allowed_values() {
    let m = err_with("[planning]\nmotion = 42");
    assert!(m.contains("\"paper\" or \"whole_body\""), "{m}");
    assert!(!m.contains("wanted string or table"), "{m}");
    let m = err_with("[simulation]\nself_collision = true");
    assert!(m.contains("\"none\" or \"non_adjacent\""), "{m}");
    let m = err_with("[simulation]\nservo_integration = 2");
    assert!(m.contains("\"backward_euler\" or \"trapezoidal\""), "{m}");
    let m = err_with("[simulation]\nservo_integration = \"rk4\"");
    assert!(
        m.contains("simulation.servo_integration") && m.contains("`rk4`"),
        "{m}"
    );
}

#[test]
fn a_second_table_names_the_first() {
    let m = err_with("[simulation]\ndt_s = 0.001\n\n[simulation]\nsubsteps = 2");
    // MINIMAL has 15 lines, then a blank: the first [simulation] is on line 14.
    assert!(m.contains("[simulation]") && m.contains("line 14"), "{m}");
}

#[test]
fn long_keys_and_values_are_shortened() {
    let long = "k".repeat(100_000);
    let m = err_with(&format!("[simulation]\n{long} = 1"));
    assert!(m.len() < 600, "{} chars: {}", m.len(), &m[..200]);
    assert!(m.contains("…"), "{m}");
    let m = err_replace("x_mm = 455", &format!("id = \"{long}\"\nx_mm = 455"));
    assert!(m.len() < 400 && m.contains("…"), "{m}");
}

#[test]
fn unknown_override_keys_are_refused_against_the_model() {
    let joints = ["r_shoulder_pitch", "r_shoulder_roll", "l_knee_pitch"];
    let s = parse(&format!(
        "{MINIMAL}\n[servos.overrides.r_shoulder]\nkp_nm_per_rad = 3\n[servos.overrides.l_knee_pitch]\nkd_nm_s_per_rad = 0.1\n"
    ))
    .unwrap();
    s.check_against_joints(&joints).unwrap();
    let s = parse(&format!(
        "{MINIMAL}\n[servos.overrides.r_elbo]\nkp_nm_per_rad = 3\n"
    ))
    .unwrap();
    let m = s.check_against_joints(&joints).unwrap_err().to_string();
    assert!(
        m.contains("servos.overrides.r_elbo") && m.contains("r_shoulder_pitch"),
        "{m}"
    );
    // A prefix must end at a `_`: `r_sh` is not a group.
    let s = parse(&format!(
        "{MINIMAL}\n[servos.overrides.r_sh]\nkp_nm_per_rad = 3\n"
    ))
    .unwrap();
    assert!(s.check_against_joints(&joints).is_err());
    let s = parse(&format!("{MINIMAL}\n[robot.joints_deg]\nneck = 10\n")).unwrap();
    let m = s.check_against_joints(&joints).unwrap_err().to_string();
    assert!(m.contains("robot.joints_deg.neck"), "{m}");
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("climb_scene_rel_{name}_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn only_regular_files_of_bounded_size_are_read() {
    let m = Scene::from_file("/dev/zero").unwrap_err().to_string();
    assert!(
        m.contains("not a regular file") && m.contains("device"),
        "{m}"
    );
    let d = temp_dir("files");
    let m = Scene::from_file(&d).unwrap_err().to_string();
    assert!(m.contains("folder"), "{m}");
    let big = d.join("big.toml");
    std::fs::write(&big, vec![b'#'; 2 << 20]).unwrap();
    let m = Scene::from_file(&big).unwrap_err().to_string();
    assert!(
        m.contains("scene_file_bytes") && m.contains("CLIMB_LIMIT_SCENE_FILE_BYTES"),
        "{m}"
    );
    let m = Trajectory::from_file(Path::new("/dev/zero"))
        .unwrap_err()
        .to_string();
    assert!(m.contains("not a regular file"), "{m}");
    // The OS error text appears once.
    let m = Scene::from_file(d.join("missing.toml"))
        .unwrap_err()
        .to_string();
    assert_eq!(m.matches("os error 2").count(), 1, "{m}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bom_is_accepted_and_bad_utf8_gets_a_position() {
    let d = temp_dir("utf8");
    let p = d.join("bom.toml");
    std::fs::write(&p, format!("\u{feff}{MINIMAL}")).unwrap();
    Scene::from_file(&p).expect("a BOM is dropped");
    let mut bytes = MINIMAL.as_bytes().to_vec();
    let at = MINIMAL.find("910").unwrap();
    bytes[at] = 0xff;
    std::fs::write(&p, &bytes).unwrap();
    let m = Scene::from_file(&p).unwrap_err().to_string();
    assert!(
        m.contains(":6:12:") && m.contains("UTF-8") && m.contains("0xff"),
        "{m}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

const TRAJ: &str = r#"{ "joints": ["a", "b"], "interpolation": "linear",
  "waypoints": [ { "t_s": 0, "q_rad": [0, 0] }, { "t_s": 1, "q_rad": [1, -1] } ],
  "events": [ { "t_s": 0.2, "kind": "release", "limb": "r_hand" },
              { "t_s": 0.8, "kind": "grip", "limb": "r_hand", "hold": "H3" } ] }"#;

fn traj_err(text: &str) -> String {
    Trajectory::from_str_at(text, Path::new("t.json"))
        .expect_err(&format!("must be refused: {text}"))
        .to_string()
}

#[test]
fn trajectory_contents_are_checked() {
    Trajectory::from_str_at(TRAJ, Path::new("t.json")).unwrap();
    let m = traj_err(&TRAJ.replace("[\"a\", \"b\"]", "[\"a\", \"a\"]"));
    assert!(
        m.contains("joints[1]") && m.contains("already listed"),
        "{m}"
    );
    let m = traj_err(&TRAJ.replace("\"t_s\": 0.2", "\"t_s\": -1"));
    assert!(m.contains("events[0].t_s") && m.contains("-1"), "{m}");
    let m = traj_err(&TRAJ.replace(
        "\"t_s\": 0.8, \"kind\": \"grip\"",
        "\"t_s\": 0.8, \"kind\": \"release\"",
    ));
    assert!(m.contains("released twice"), "{m}");
    let m = traj_err(&TRAJ.replace(
        "\"t_s\": 0.2, \"kind\": \"release\"",
        "\"t_s\": 0.2, \"kind\": \"grip\", \"hold\": \"H1\"",
    ));
    assert!(m.contains("already gripping"), "{m}");
    let two_hands = TRAJ.replace(
        "\"hold\": \"H3\" }",
        "\"hold\": \"H3\" }, { \"t_s\": 0.9, \"kind\": \"grip\", \"limb\": \"l_hand\", \"hold\": \"H3\" }",
    );
    let m = traj_err(&two_hands);
    assert!(m.contains("two hands on one hold"), "{m}");
    let m = traj_err(&TRAJ.replace("\"t_s\": 1,", "\"t_s\": 1e9,"));
    assert!(m.contains("trajectory_end_s") && m.contains("1e9"), "{m}");
    let m = traj_err(&TRAJ.replace("\"t_s\": 0.8", "\"t_s\": 1e9"));
    assert!(
        m.contains("events[1].t_s") && m.contains("trajectory_end_s"),
        "{m}"
    );
    let m = traj_err(&TRAJ.replace("[1, -1]", "[1e6, -1]"));
    assert!(m.contains("setpoint_rad") && m.contains("`a`"), "{m}");
    let m = traj_err(&TRAJ.replace("[1, -1]", "[1, null]"));
    assert!(m.contains("expected a number") && !m.contains("f64"), "{m}");
}

#[test]
fn trajectory_setpoints_are_checked_against_joint_limits() {
    let t = Trajectory::from_str_at(TRAJ, Path::new("t.json")).unwrap();
    t.check_against_model(&[("a", -2.0, 2.0), ("b", -2.0, 2.0)])
        .unwrap();
    let m = t
        .check_against_model(&[("a", -2.0, 0.5), ("b", -2.0, 2.0)])
        .unwrap_err()
        .to_string();
    assert!(m.contains("`a`") && m.contains("limits"), "{m}");
    let m = t
        .check_against_model(&[("a", -2.0, 2.0)])
        .unwrap_err()
        .to_string();
    assert!(m.contains("\"b\""), "{m}");
}

#[test]
fn csv_trajectory_errors_name_the_line_and_the_joint() {
    let p = Path::new("t.csv");
    let ok = "t_s,a_rad,b\n0,0,0\n1,0.5,-0.5\n";
    let t = Trajectory::from_csv_str_at(ok, p).unwrap();
    assert_eq!(t.joints, ["a", "b"]);
    assert_eq!(t.waypoints[1].q_rad, [0.5, -0.5]);
    let m = Trajectory::from_csv_str_at("t_s,a,b\n0,0,0\n1,nan,0\n", p)
        .unwrap_err()
        .to_string();
    assert!(
        m.starts_with("t.csv:3:1:") && m.contains("line 3, a") && m.contains("must be finite"),
        "{m}"
    );
    let m = Trajectory::from_csv_str_at("t_s,a,b\n0,0,0\n1,0,x\n", p)
        .unwrap_err()
        .to_string();
    assert!(
        m.contains("line 3, b") && m.contains("expected a number"),
        "{m}"
    );
    let m = Trajectory::from_csv_str_at("t_s,a,a\n0,0,0\n", p)
        .unwrap_err()
        .to_string();
    assert!(m.contains("already listed"), "{m}");
    let m = Trajectory::from_csv_str_at("t_s,a\n0,0\n0,1\n", p)
        .unwrap_err()
        .to_string();
    assert!(m.starts_with("t.csv:3:1:"), "{m}");
}

#[test]
fn trajectory_files_are_read_by_extension() {
    let d = temp_dir("ext");
    let csv = d.join("m.CSV");
    std::fs::write(&csv, "t_s,a\n0,0\n1,1\n").unwrap();
    assert_eq!(Trajectory::from_file(&csv).unwrap().waypoints.len(), 2);
    let json = d.join("m.json");
    std::fs::write(&json, TRAJ).unwrap();
    assert_eq!(Trajectory::from_file(&json).unwrap().events.len(), 2);
    let _ = std::fs::remove_dir_all(&d);
}
