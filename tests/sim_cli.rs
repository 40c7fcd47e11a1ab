//! `climb run` end to end (issue 6): the shipped scenes run, write the three outputs, and the
//! same scene run twice gives a bit-identical `trace.csv`.

use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("climb-sim-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn climb_run(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_climb"))
        .current_dir(repo())
        .args(["run", "--no-video"])
        .args(args)
        .output()
        .expect("climb runs")
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(
        &std::fs::read_to_string(dir.join("summary.json")).expect("summary written"),
    )
    .expect("summary is JSON")
}

#[test]
fn hang_writes_trace_events_summary_and_is_deterministic() {
    let a = out_dir("hang-a");
    let b = out_dir("hang-b");
    for d in [&a, &b] {
        let o = climb_run(&[
            "scenes/hang.toml",
            "--out",
            d.to_str().unwrap(),
            "--duration",
            "2",
        ]);
        assert!(
            o.status.success(),
            "climb run failed: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(String::from_utf8_lossy(&o.stdout).starts_with("ok:"));
    }
    let ta = std::fs::read(a.join("trace.csv")).unwrap();
    let tb = std::fs::read(b.join("trace.csv")).unwrap();
    assert!(ta == tb, "two runs of the same scene gave different traces");
    let text = String::from_utf8(ta).unwrap();
    let header = text.lines().next().unwrap();
    assert!(
        header.starts_with("t_s,cog_x_m,cog_y_m,cog_z_m,"),
        "{header}"
    );
    for col in [
        "r_knee_pitch_tau_nm",
        "l_hand_active",
        "r_foot_fz_n",
        "base_yaw_rad",
    ] {
        assert!(header.split(',').any(|c| c == col), "missing column {col}");
    }
    // 2 s at the scene's 100 Hz: 201 rows and the header.
    assert_eq!(text.lines().count(), 202);
    let s = summary(&a);
    assert_eq!(s["fell"], false);
    assert!((s["sim_time_s"].as_f64().unwrap() - 2.0).abs() < 1e-9);
    for k in [
        "steps",
        "wall_time_s",
        "max_tracking_error_rad",
        "max_torque_fraction",
        "max_demand_fraction",
        "saturated_s",
    ] {
        assert!(s[k].is_number(), "summary lacks {k}");
    }
    let events = std::fs::read_to_string(a.join("events.jsonl")).unwrap();
    let grips = events
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|e| e["kind"] == "grip")
        .count();
    assert_eq!(grips, 4);
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

/// A scene with `[sensors]` adds their columns to `trace.csv`, one value a column on every row.
#[test]
fn hang_with_sensors_writes_their_columns() {
    let d = out_dir("hang-sensors");
    std::fs::create_dir_all(&d).unwrap();
    let urdf = repo().join("urdf/khr3hv.urdf");
    let text = std::fs::read_to_string(repo().join("scenes/hang.toml"))
        .unwrap()
        .replace(
            "\"../urdf/khr3hv.urdf\"",
            &format!("{:?}", urdf.to_str().unwrap()),
        );
    let scene = d.join("hang_sensors.toml");
    std::fs::write(&scene, text + "\n[sensors]\nseed = 3\n").unwrap();
    let out = d.join("run");
    let args = [scene.to_str().unwrap(), "--out", out.to_str().unwrap()];
    let o = climb_run(&[&args[..], &["--duration", "0.5"]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let trace = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    let mut lines = trace.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for col in [
        "r_knee_pitch_enc_rad",
        "l_hand_ft_fz_n",
        "r_foot_ft_tz_nm",
        "imu_qw",
        "imu_az_m_s2",
    ] {
        assert!(header.contains(&col), "missing column {col}");
    }
    let at = |name: &str| header.iter().position(|c| *c == name).unwrap();
    let (ax, az) = (at("imu_ax_m_s2"), at("imu_az_m_s2"));
    let mut rows = 0;
    for line in lines {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        assert_eq!(v.len(), header.len(), "{line}");
        // At rest the accelerometer reads about g (noise σ 0.09 m/s² an axis).
        let g = (v[ax].powi(2) + v[ax + 1].powi(2) + v[az].powi(2)).sqrt();
        assert!((g - 9.81).abs() < 0.6, "specific force {g} m/s²");
        rows += 1;
    }
    assert_eq!(rows, 51);
    let _ = std::fs::remove_dir_all(&d);
}

/// `scenes/pegboard_noisy.toml` (issue 27): H17 believed 9.9 mm from where it is, grips by
/// geometry, no re-plan. The head camera's feedback climbs to the top; the same scene open
/// loop misses H17 and falls.
#[test]
fn pegboard_noisy_climbs_with_the_head_camera_and_falls_open_loop() {
    let d = out_dir("noisy");
    let o = climb_run(&[
        "scenes/pegboard_noisy.toml",
        "--out",
        d.to_str().unwrap(),
        "--no-frames",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let events = std::fs::read_to_string(d.join("events.jsonl")).unwrap();
    let kinds: Vec<serde_json::Value> = events
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert!(
        !kinds.iter().any(|e| e["kind"] == "grip_missed"),
        "{events}"
    );
    let fix = kinds
        .iter()
        .find(|e| e["kind"] == "correction" && e["hold"] == "H17")
        .expect("a correction of the reach to H17");
    assert!(
        fix["detail"].as_str().unwrap().contains("seen 9.9 mm"),
        "{fix}"
    );
    let s = summary(&d);
    assert!(s["final_grips"]["r_hand"] == "H12", "{s}");

    let open = d.join("open.toml");
    let text = std::fs::read_to_string(repo().join("scenes/pegboard_noisy.toml"))
        .unwrap()
        .replace("feedback = [\"head_camera\"]", "feedback = []")
        .replace("\"../urdf/", &format!("\"{}/urdf/", repo().display()));
    std::fs::write(&open, text).unwrap();
    let out = d.join("open");
    let o = climb_run(&[
        open.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--no-frames",
    ]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let events = std::fs::read_to_string(out.join("events.jsonl")).unwrap();
    assert!(
        events.contains("\"grip_missed\",\"limb\":\"r_hand\",\"hold\":\"H17\""),
        "{events}"
    );
    assert!(events.contains("\"fall\""), "{events}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_trajectory_is_exit_code_2_and_names_the_file() {
    let d = out_dir("bad");
    let bad = d.with_extension("json");
    std::fs::write(
        &bad,
        r#"{"joints": ["no_such_joint"], "waypoints": [{"t_s": 0.0, "q_rad": [0.0]}]}"#,
    )
    .unwrap();
    let o = climb_run(&[
        "scenes/hang.toml",
        "--out",
        d.to_str().unwrap(),
        "--trajectory",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("no_such_joint") && err.contains(bad.file_name().unwrap().to_str().unwrap()),
        "{err}"
    );
    assert!(
        !d.join("summary.json").exists(),
        "no output for a rejected input"
    );
    let _ = std::fs::remove_file(&bad);
}

#[test]
fn reach_exits_0_with_the_right_hand_on_h18() {
    let d = out_dir("reach");
    let o = climb_run(&["scenes/reach.toml", "--out", d.to_str().unwrap()]);
    assert!(
        o.status.success(),
        "climb run failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let s = summary(&d);
    assert_eq!(s["fell"], false);
    assert_eq!(s["final_grips"]["r_hand"], "H18");
    let events = std::fs::read_to_string(d.join("events.jsonl")).unwrap();
    let kinds: Vec<String> = events
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["kind"]
                .as_str()
                .unwrap()
                .to_string()
        })
        .collect();
    assert_eq!(kinds, ["grip", "grip", "grip", "grip", "release", "grip"]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_fall_is_exit_code_1_with_outputs_written() {
    let d = out_dir("fall");
    let traj = d.with_extension("json");
    // The trajectory names only the neck (held at 0; the other joints keep their start
    // setpoints) and lets go of three limbs at 0.2 s, leaving the robot on one foot.
    let joints = r#"["neck_yaw"]"#;
    std::fs::write(
        &traj,
        format!(
            r#"{{"joints": {joints}, "waypoints": [{{"t_s": 0.0, "q_rad": [0.0]}}], "events": [
                {{"t_s": 0.2, "kind": "release", "limb": "l_hand"}},
                {{"t_s": 0.2, "kind": "release", "limb": "r_hand"}},
                {{"t_s": 0.2, "kind": "release", "limb": "r_foot"}}]}}"#
        ),
    )
    .unwrap();
    let o = climb_run(&[
        "scenes/hang.toml",
        "--out",
        d.to_str().unwrap(),
        "--trajectory",
        traj.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(1),
        "stderr: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("fell"));
    let s = summary(&d);
    assert_eq!(s["fell"], true);
    let events = std::fs::read_to_string(d.join("events.jsonl")).unwrap();
    assert!(
        events.lines().last().unwrap().contains(r#""kind":"fall""#),
        "{events}"
    );
    let _ = std::fs::remove_dir_all(&d);
    let _ = std::fs::remove_file(&traj);
}

/// Issue 28: a robot's files name its limbs by its own names. The quadruped's `climb run`
/// writes `lf`, `rf`, `lh`, `rh` in `trace.csv`'s columns, `events.jsonl`, `summary.json`'s
/// final grips and `plan.json`, never a slot's name; its `trajectory.json` and a scene whose
/// start holds use those names read back (`climb check`, and `climb run` replaying them).
#[test]
fn the_quadrupeds_files_name_its_limbs_by_its_names_and_read_back() {
    const NAMES: [&str; 4] = ["lf", "rf", "lh", "rh"];
    const SLOTS: [&str; 4] = ["l_hand", "r_hand", "l_foot", "r_foot"];
    let d = out_dir("quadruped-names");
    let planned = d.join("planned");
    // Planned in full, simulated for its first seconds (the start and the first limb moves).
    let o = climb_run(&[
        "scenes/quadruped_wall.toml",
        "--out",
        planned.to_str().unwrap(),
        "--duration",
        "8",
        "--no-frames",
    ]);
    assert!(
        planned.join("summary.json").exists(),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let trace = std::fs::read_to_string(planned.join("trace.csv")).unwrap();
    let header = trace.lines().next().unwrap();
    for n in NAMES {
        assert!(
            header.contains(&format!(",{n}_active,{n}_fx_n")),
            "{header}"
        );
    }
    let read = |f: &str| std::fs::read_to_string(planned.join(f)).unwrap();
    for (file, text) in [
        ("trace.csv", header.to_string()),
        ("events.jsonl", read("events.jsonl")),
        ("summary.json", read("summary.json")),
        ("plan.json", read("plan.json")),
        ("trajectory.json", read("trajectory.json")),
    ] {
        for s in SLOTS {
            assert!(!text.contains(s), "{file} names the slot {s}");
        }
    }
    let mut limbs = std::collections::BTreeSet::new();
    for line in read("events.jsonl").lines() {
        let e: serde_json::Value = serde_json::from_str(line).unwrap();
        if let Some(l) = e["limb"].as_str() {
            limbs.insert(l.to_string());
        }
    }
    assert!(limbs.len() >= 2, "{limbs:?}");
    assert!(
        limbs.iter().all(|l| NAMES.contains(&l.as_str())),
        "{limbs:?}"
    );
    let grips = summary(&planned)["final_grips"].clone();
    let grips = grips.as_object().unwrap();
    assert!(
        !grips.is_empty() && grips.keys().all(|k| NAMES.contains(&k.as_str())),
        "{grips:?}"
    );
    let plan: serde_json::Value = serde_json::from_str(&read("plan.json")).unwrap();
    let start = plan["start_holds"].as_object().unwrap();
    let mut keys: Vec<&str> = start.keys().map(String::as_str).collect();
    keys.sort();
    assert_eq!(keys, ["lf", "lh", "rf", "rh"]);

    // The plan's start and trajectory, as a scene would name them, replayed.
    let urdf = repo().join("urdf/quadruped.urdf");
    let holds: String = start.iter().map(|(l, h)| format!("{l} = {h}\n")).collect();
    let text = std::fs::read_to_string(repo().join("scenes/quadruped_wall.toml"))
        .unwrap()
        .replace(
            "\"../urdf/quadruped.urdf\"",
            &format!("{:?}", urdf.to_str().unwrap()),
        )
        .replace(
            "[simulation]\n",
            &format!(
                "[simulation]\ntrajectory = {:?}\n",
                planned.join("trajectory.json").to_str().unwrap()
            ),
        )
        .replace(
            "[wall]\n",
            &format!("[robot.start_holds]\n{holds}\n[wall]\n"),
        );
    let scene = d.join("replay.toml");
    std::fs::write(&scene, text).unwrap();
    let check = Command::new(env!("CARGO_BIN_EXE_climb"))
        .args(["check", scene.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        check.status.success(),
        "{}",
        String::from_utf8_lossy(&check.stderr)
    );
    let replayed = d.join("replayed");
    let o = climb_run(&[
        scene.to_str().unwrap(),
        "--out",
        replayed.to_str().unwrap(),
        "--duration",
        "8",
        "--no-frames",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = summary(&replayed);
    assert_eq!(s["fell"], false);
    assert_eq!(s["final_grips"], summary(&planned)["final_grips"]);
    let _ = std::fs::remove_dir_all(&d);
}
