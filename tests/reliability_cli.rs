//! Every bad input of the reliability issue, from the outside: `climb check` and
//! `climb inspect` exit 2 with an error that names the file, the key and the value, within a
//! time limit this harness enforces (the child is killed on overrun and the test fails).

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Longest a refusal may take (release build; each case takes well under 0.5 s, the hangs
/// the issue found never ended).
const CASE_TIMEOUT: Duration = Duration::from_secs(20);

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("reliability_{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Run `climb args…` with a deadline: (exit code, stderr). Fails the test on overrun.
fn climb(args: &[&str]) -> (i32, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_climb"))
        .args(args)
        .current_dir(repo())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("climb starts");
    let mut err_pipe = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = err_pipe.read_to_string(&mut s);
        s
    });
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > CASE_TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            panic!("climb {args:?} ran past {CASE_TIMEOUT:?} and was killed");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let stderr = reader.join().unwrap();
    (status.code().unwrap_or(-1), stderr)
}

fn base_scene() -> String {
    let urdf = repo().join("urdf/khr3hv.urdf");
    format!(
        "name = \"rel\"\n[robot]\nurdf = \"{}\"\n\n[wall]\nwidth_mm = 910\nheight_mm = 910\nhole_pitch_mm = 35\n\n[[wall.holds]]\nx_mm = 385\ny_mm = 105\n\n[[wall.holds]]\nx_mm = 455\ny_mm = 105\n",
        urdf.display()
    )
}

/// `climb check` on a scene must exit 2 and its error must contain every `want`.
fn refused(dir: &Path, name: &str, text: &str, want: &[&str]) {
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    let (code, err) = climb(&["check", p.to_str().unwrap()]);
    assert_eq!(code, 2, "{name}: exit {code}: {err}");
    assert!(
        err.contains(&format!("{name}.toml")),
        "{name}: the file is not named: {err}"
    );
    for w in want {
        assert!(err.contains(w), "{name}: no `{w}` in: {err}");
    }
    assert!(err.len() < 1500, "{name}: {} chars: {err}", err.len());
    assert!(err.matches("os error").count() <= 1, "{name}: {err}");
    for t in ["f64", "usize", "u32", "i128", "panicked"] {
        assert!(!err.contains(t), "{name}: `{t}` in: {err}");
    }
}

#[test]
fn the_base_scene_checks() {
    let d = scratch("base");
    let p = d.join("base.toml");
    std::fs::write(&p, base_scene()).unwrap();
    let (code, err) = climb(&["check", p.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn bad_numbers_in_scenes_exit_2() {
    let d = scratch("numbers");
    let base = base_scene();
    let robot = |extra: &str| base.replacen("[wall]", &format!("{extra}\n\n[wall]"), 1);
    let wall = |extra: &str| {
        base.replacen(
            "hole_pitch_mm = 35",
            &format!("hole_pitch_mm = 35\n{extra}"),
            1,
        )
    };
    let table = |extra: &str| format!("{base}\n{extra}\n");
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "pos_nan",
            robot("base_position_m = [0.4, nan, 0.5]"),
            vec!["robot.base_position_m", "nan"],
        ),
        (
            "rpy_inf",
            robot("base_rpy_deg = [0, inf, 90]"),
            vec!["robot.base_rpy_deg", "inf"],
        ),
        (
            "tol_nan",
            wall("hole_tolerance_mm = nan"),
            vec!["wall.hole_tolerance_mm", "nan"],
        ),
        (
            "offset_nan",
            wall("hole_offset_mm = [nan, 0]"),
            vec!["wall.hole_offset_mm", "nan"],
        ),
        (
            "reach_neg",
            table("[planning]\narm_reach_mm = -5"),
            vec!["planning.arm_reach_mm", "-5"],
        ),
        (
            "reach_nan",
            table("[planning]\narm_reach_mm = nan"),
            vec!["planning.arm_reach_mm"],
        ),
        (
            "margin",
            table("[planning]\ntop_margin_mm = nan"),
            vec!["planning.top_margin_mm"],
        ),
        (
            "scan",
            table("[planning]\nscan_step_mm = 0.1"),
            vec!["planning.scan_step_mm", "CLIMB_LIMIT_SCAN_POINTS"],
        ),
        (
            "wide",
            base.replacen("width_mm = 910", "width_mm = 1e7", 1),
            vec!["wall.width_mm", "1e7"],
        ),
        (
            "slow",
            table("[servos]\nno_load_speed_rad_s = 1e-9"),
            vec!["servos.no_load_speed_rad_s", "1e-9"],
        ),
        (
            "dt",
            table("[simulation]\ndt_s = 1e-9"),
            vec!["simulation.dt_s", "1e-9"],
        ),
        (
            "substeps",
            table("[simulation]\nsubsteps = 1000000000"),
            vec!["simulation.substeps", "1e9"],
        ),
        (
            "duration",
            table("[simulation]\nduration_s = 1e300"),
            vec!["simulation.duration_s", "1e300"],
        ),
        (
            "every",
            table("[outputs]\nsnapshot_every_s = 1e-6"),
            vec!["outputs.snapshot_every_s", "1e-6"],
        ),
        (
            "snapshots",
            table(&format!(
                "[outputs]\nsnapshots_s = [{}]",
                (0..10_000)
                    .map(|i| format!("{}", i as f64 * 1e-3))
                    .collect::<Vec<_>>()
                    .join(", ")
            )),
            vec!["outputs.snapshots_s", "CLIMB_LIMIT_SNAPSHOTS"],
        ),
        (
            "motion",
            table("[planning]\nmotion = 42"),
            vec!["\"paper\" or \"whole_body\""],
        ),
        (
            "twice",
            table("[simulation]\ndt_s = 0.001\n[simulation]\nsubsteps = 2"),
            vec!["[simulation]", "line"],
        ),
        (
            "longkey",
            table(&format!("[simulation]\n{} = 1", "k".repeat(100_000))),
            vec!["…"],
        ),
        (
            "override",
            table("[servos.overrides.r_elbo]\nkp_nm_per_rad = 3"),
            vec!["servos.overrides.r_elbo"],
        ),
        (
            "joint_deg",
            table("[robot.joints_deg]\nneck = 10"),
            vec!["robot.joints_deg.neck"],
        ),
        (
            "devzero",
            base.replacen(
                &format!("urdf = \"{}\"", repo().join("urdf/khr3hv.urdf").display()),
                "urdf = \"/dev/zero\"",
                1,
            ),
            vec!["/dev/zero", "not a regular file"],
        ),
    ];
    for (name, text, want) in &cases {
        refused(&d, name, text, want);
    }
}

#[test]
fn unreadable_scenes_exit_2_with_a_position() {
    let d = scratch("bytes");
    let mut bytes = base_scene().into_bytes();
    let at = bytes.windows(3).position(|w| w == b"910").unwrap();
    bytes[at] = 0xfe;
    let p = d.join("latin.toml");
    std::fs::write(&p, &bytes).unwrap();
    let (code, err) = climb(&["check", p.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("latin.toml:6:12") && err.contains("UTF-8"),
        "{err}"
    );
    let p = d.join("bom.toml");
    std::fs::write(&p, format!("\u{feff}{}", base_scene())).unwrap();
    assert_eq!(climb(&["check", p.to_str().unwrap()]).0, 0);
    let (code, err) = climb(&["check", "/dev/zero"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("not a regular file"), "{err}");
    let (code, err) = climb(&["check", d.join("none.toml").to_str().unwrap()]);
    assert_eq!(code, 2);
    assert_eq!(err.matches("os error 2").count(), 1, "{err}");
}

#[test]
fn bad_trajectories_exit_2() {
    let d = scratch("traj");
    let good = r#"{ "joints": ["r_shoulder_pitch", "r_elbow_pitch"], "interpolation": "linear",
  "waypoints": [ { "t_s": 0, "q_rad": [0, 0] }, { "t_s": 2, "q_rad": [0.5, -0.5] } ],
  "events": [ { "t_s": 0.2, "kind": "release", "limb": "r_hand" },
              { "t_s": 1.8, "kind": "grip", "limb": "r_hand", "hold": "H2" } ] }"#;
    let cases: Vec<(&str, String, &str, Vec<&str>)> = vec![
        ("ok", good.into(), "json", vec![]),
        ("dup", good.replace("\"r_elbow_pitch\"]", "\"r_shoulder_pitch\"]"), "json", vec!["joints[1]", "already listed"]),
        ("huge", good.replace("[0.5, -0.5]", "[1e6, -0.5]"), "json", vec!["setpoint_rad", "1e6"]),
        ("limit", good.replace("[0.5, -0.5]", "[0.5, 2.0]"), "json", vec!["outside its limits", "r_elbow_pitch"]),
        ("early", good.replace("\"t_s\": 0.2", "\"t_s\": -0.2"), "json", vec!["events[0].t_s"]),
        ("twice", good.replace("\"kind\": \"grip\", \"limb\": \"r_hand\", \"hold\": \"H2\"", "\"kind\": \"release\", \"limb\": \"r_hand\""), "json", vec!["released twice"]),
        (
            "hands",
            good.replace(
                "\"hold\": \"H2\" }",
                "\"hold\": \"H2\" }, { \"t_s\": 1.9, \"kind\": \"grip\", \"limb\": \"l_hand\", \"hold\": \"H2\" }",
            ),
            "json",
            vec!["two hands on one hold"],
        ),
        ("late", good.replace("\"t_s\": 2,", "\"t_s\": 1e9,"), "json", vec!["trajectory_end_s", "1e9"]),
        ("csv_nan", "t_s,r_shoulder_pitch,r_elbow_pitch\n0,0,0\n1,nan,0\n".into(), "csv", vec!["line 3, r_shoulder_pitch", "must be finite"]),
        ("csv_ok", "t_s,r_shoulder_pitch,r_elbow_pitch\n0,0,0\n1,0.2,0\n".into(), "csv", vec![]),
    ];
    for (name, text, ext, want) in &cases {
        let t = d.join(format!("{name}.{ext}"));
        std::fs::write(&t, text).unwrap();
        let scene = format!(
            "{}\n[simulation]\ntrajectory = \"{}\"\n",
            base_scene(),
            t.display()
        );
        let p = d.join(format!("{name}.toml"));
        std::fs::write(&p, scene).unwrap();
        let (code, err) = climb(&["check", p.to_str().unwrap()]);
        if want.is_empty() {
            assert_eq!(code, 0, "{name}: {err}");
            continue;
        }
        assert_eq!(code, 2, "{name}: exit {code}: {err}");
        assert!(err.contains(&format!("{name}.{ext}")), "{name}: {err}");
        for w in want {
            assert!(err.contains(w), "{name}: no `{w}` in {err}");
        }
        assert!(
            !err.contains("f64") && !err.contains("null"),
            "{name}: {err}"
        );
    }
}

#[test]
fn hostile_urdfs_exit_2_and_missing_meshes_warn() {
    let d = scratch("urdf");
    let n = 30_000;
    let deep = d.join("deep.urdf");
    std::fs::write(
        &deep,
        format!(
            "<robot name=\"r\"><link name=\"a\"/>{}{}</robot>",
            "<x>".repeat(n),
            "</x>".repeat(n)
        ),
    )
    .unwrap();
    let (code, err) = climb(&["inspect", deep.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("deep.urdf:1:") && err.contains("nest more than"),
        "{err}"
    );
    let (code, err) = climb(&["inspect", "/dev/zero"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("not a regular file"), "{err}");
    let bad = d.join("float.urdf");
    std::fs::write(&bad, "<robot name=\"r\">\n<link name=\"a\">\n<inertial><mass value=\"heavy\"/></inertial>\n</link>\n</robot>\n").unwrap();
    let (code, err) = climb(&["inspect", bad.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("line 3") && err.contains("`value`") && err.contains("<mass"),
        "{err}"
    );
    let missing = d.join("missing.urdf");
    std::fs::write(
        &missing,
        "<robot name=\"r\"><link name=\"a\"><visual><geometry><mesh filename=\"meshes/gone.stl\"/></geometry></visual></link></robot>",
    )
    .unwrap();
    let (code, err) = climb(&["inspect", missing.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("warning") && err.contains("gone.stl"), "{err}");
    let (code, err) = climb(&["inspect", "--strict", missing.to_str().unwrap()]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("gone.stl"), "{err}");
}

/// Every file under `dir`, relative.
fn tree(dir: &Path) -> Vec<String> {
    fn walk(d: &Path, rel: &str, out: &mut Vec<String>) {
        let Ok(rd) = std::fs::read_dir(d) else { return };
        for e in rd.flatten() {
            let n = e.file_name().to_string_lossy().into_owned();
            let r = if rel.is_empty() {
                n
            } else {
                format!("{rel}/{n}")
            };
            if e.path().is_dir() {
                walk(&e.path(), &r, out);
            } else {
                out.push(r);
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, "", &mut out);
    out.sort();
    out
}

/// A pid that cannot be alive (above Linux's largest `pid_max`, 2^22).
const DEAD_PID: u32 = 4_194_399;

#[test]
fn a_rerun_replaces_the_earlier_run_whole() {
    // The issue's case: a hang into a pegboard climb's folder left its plan and frames behind.
    let d = scratch("rerun");
    let out = d.join("run");
    let o = out.to_str().unwrap();
    let (code, err) = climb(&["run", "scenes/pegboard_rhsa.toml", "--out", o, "--no-video"]);
    assert_eq!(code, 0, "{err}");
    assert!(tree(&out).iter().any(|f| f.starts_with("frames/")));
    // A file of the user's beside the run (no output name) is kept.
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let (code, err) = climb(&[
        "run",
        "scenes/hang.toml",
        "--out",
        o,
        "--duration",
        "1",
        "--no-video",
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        tree(&out),
        [
            ".climb-run",
            "cog.png",
            "events.jsonl",
            "notes.txt",
            "summary.json",
            "trace.csv"
        ],
        "the pegboard's plan, trajectory and frames must be gone"
    );
    assert!(!out.join("frames").exists());
    // Nothing hidden is left beside the folder.
    assert_eq!(
        tree(&d)
            .iter()
            .filter(|f| f.contains("climb-staging"))
            .count(),
        0
    );
}

#[test]
fn a_folder_that_is_not_a_run_is_refused_and_kept() {
    let d = scratch("foreign");
    let out = d.join("data");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("trace.csv"), "someone else's\n").unwrap();
    let (code, err) = climb(&[
        "run",
        "scenes/hang.toml",
        "--out",
        out.to_str().unwrap(),
        "--duration",
        "0.5",
        "--no-video",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("trace.csv") && err.contains("not a climb run"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("trace.csv")).unwrap(),
        "someone else's\n"
    );
    assert_eq!(tree(&out), ["trace.csv"]);
    assert_eq!(tree(&d), ["data/trace.csv"], "no staging folder left");
    // A summary.json that is not a run's is refused too.
    let other = d.join("other");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::write(other.join("summary.json"), "{\"total\": 3}").unwrap();
    let (code, err) = climb(&[
        "run",
        "scenes/hang.toml",
        "--out",
        other.to_str().unwrap(),
        "--no-video",
    ]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(
        std::fs::read_to_string(other.join("summary.json")).unwrap(),
        "{\"total\": 3}"
    );
}

/// A run whose video would pass the pixel limit (here by its `--duration`, the scene's own
/// 10 s being within it) is refused before it simulates, naming the key, the limit and its
/// `CLIMB_LIMIT_*`, and writes nothing; a short run of the same scene goes ahead.
#[test]
fn a_run_whose_video_is_too_large_is_refused_before_it_simulates() {
    let d = scratch("video_pixels");
    let out = d.join("run");
    let o = out.to_str().unwrap();
    let (code, err) = climb(&["run", "scenes/hang.toml", "--out", o, "--duration", "3000"]);
    assert_eq!(code, 2, "{err}");
    for w in [
        "outputs.video_fps",
        "3000 s run",
        "video_pixels",
        "CLIMB_LIMIT_VIDEO_PIXELS",
    ] {
        assert!(err.contains(w), "no `{w}` in: {err}");
    }
    assert!(!out.exists(), "{:?}", tree(&d));
    let (code, err) = climb(&[
        "run",
        "scenes/hang.toml",
        "--out",
        o,
        "--duration",
        "0.2",
        "--no-video",
    ]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn a_failed_run_leaves_the_earlier_run_untouched() {
    let d = scratch("failed");
    let out = d.join("run");
    let o = out.to_str().unwrap();
    let (code, err) = climb(&[
        "run",
        "scenes/hang.toml",
        "--out",
        o,
        "--duration",
        "0.5",
        "--no-video",
    ]);
    assert_eq!(code, 0, "{err}");
    let before = std::fs::read(out.join("summary.json")).unwrap();
    let bad = d.join("bad.json");
    std::fs::write(&bad, "{\"joints\": [\"nope\"], \"waypoints\": []}").unwrap();
    let (code, err) = climb(&[
        "run",
        "scenes/hang.toml",
        "--out",
        o,
        "--trajectory",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert_eq!(std::fs::read(out.join("summary.json")).unwrap(), before);
    assert!(!tree(&d).iter().any(|f| f.contains("climb-staging")));
}

#[test]
fn stale_temporaries_of_dead_processes_are_removed_and_others_kept() {
    let d = scratch("stale");
    let out = d.join("run");
    let o = out.to_str().unwrap();
    let (code, err) = climb(&[
        "run",
        "scenes/hang.toml",
        "--out",
        o,
        "--duration",
        "0.5",
        "--no-video",
    ]);
    assert_eq!(code, 0, "{err}");
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .unwrap()
        .trim()
        .chars()
        .filter(|c| c.is_ascii_alphanumeric() || *c == '.')
        .collect::<String>();
    // What killed runs leave: a staging folder with its marker, partial files inside it and
    // inside the run folder; and things that only look alike, which must stay.
    let staging = d.join(format!(".run.climb-staging-{host}-{DEAD_PID}"));
    std::fs::create_dir_all(staging.join("frames")).unwrap();
    std::fs::write(staging.join(".climb-staging"), "run").unwrap();
    std::fs::write(staging.join("trace.csv"), "t_s\n0").unwrap();
    std::fs::write(out.join(format!(".trace.csv.tmp{DEAD_PID}")), "partial").unwrap();
    std::fs::write(d.join(format!(".plan.json.tmp{DEAD_PID}")), "partial").unwrap();
    let unmarked = d.join(format!(".x.climb-staging-{host}-{DEAD_PID}"));
    std::fs::create_dir_all(&unmarked).unwrap();
    std::fs::write(unmarked.join("keep.txt"), "not ours").unwrap();
    let live = d.join(format!(".y.tmp{}", std::process::id()));
    std::fs::write(&live, "a live process's").unwrap();
    let (code, err) = climb(&[
        "run",
        "scenes/hang.toml",
        "--out",
        o,
        "--duration",
        "0.5",
        "--no-video",
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(!staging.exists());
    assert!(!out.join(format!(".trace.csv.tmp{DEAD_PID}")).exists());
    assert!(!d.join(format!(".plan.json.tmp{DEAD_PID}")).exists());
    assert!(
        unmarked.join("keep.txt").exists(),
        "a folder without the staging marker stays"
    );
    assert!(live.exists(), "a live process's temporary stays");
}
