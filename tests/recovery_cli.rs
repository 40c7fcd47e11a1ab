//! Recovery during `climb run` (issue 10, "Recovery, beyond the dissertation's open loop"):
//! with a fault injected by `[[simulation.faults]]` — a hold breaking off under the right hand,
//! or top-row holds the planner believes 18 mm lower than they are — the closed loop re-plans
//! from the simulated state and still reaches the top, with `replan` events; the same scene
//! with `planning.recovery = false` (the dissertation's open loop) falls or misses the top; a
//! wall with no re-plan ends with the reason. On a generated 1 m ladder (about 60 s simulated
//! at dt = 5 ms, a few seconds of wall time per run).

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("recovery_cli")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn climb(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_climb"))
        .args(args)
        .current_dir(repo())
        .output()
        .expect("climb runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The 1 m ladder of hold pairs (seed 1): its plan moves the right hand H14 → H10 → H7 → H3,
/// gripping H10 from 9.5 s to 36 s, with all four limbs on holds over 14.4–16.4 s; the top row
/// is H1 and H3. `extra` is appended.
fn ladder(dir: &Path, extra: &str) -> PathBuf {
    let scene = dir.join("ladder.toml");
    let urdf = repo().join("urdf/khr3hv.urdf");
    let (code, err) = climb(&[
        "wall",
        "ladder",
        "--height-mm",
        "1000",
        "--row-mm",
        "70",
        "--pattern",
        "pairs",
        "--seed",
        "1",
        "--urdf",
        urdf.to_str().unwrap(),
        "--out",
        scene.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "climb wall: {err}");
    let mut text = std::fs::read_to_string(&scene).unwrap();
    text.push('\n');
    text.push_str(extra);
    std::fs::write(&scene, text).unwrap();
    scene
}

struct Run {
    code: i32,
    stderr: String,
    summary: Value,
    events: Vec<Value>,
    dir: PathBuf,
}

fn run(scene: &Path, out: &Path) -> Run {
    let (code, stderr) = climb(&[
        "run",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--no-frames",
        "--no-video",
    ]);
    let summary: Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("summary.json"))
            .unwrap_or_else(|e| panic!("no summary.json ({e}); stderr: {stderr}")),
    )
    .unwrap();
    let events = std::fs::read_to_string(out.join("events.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    Run {
        code,
        stderr,
        summary,
        events,
        dir: out.to_path_buf(),
    }
}

fn of_kind<'a>(events: &'a [Value], kind: &str) -> Vec<&'a Value> {
    events.iter().filter(|e| e["kind"] == kind).collect()
}

/// The trace is one continuous record over every segment: times strictly increasing, no gap
/// longer than a sampling period (100 Hz) plus a step.
fn assert_continuous_trace(dir: &Path) {
    let text = std::fs::read_to_string(dir.join("trace.csv")).unwrap();
    let t: Vec<f64> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    for w in t.windows(2) {
        assert!(
            w[1] > w[0] && w[1] - w[0] <= 0.01 + 0.005 + 1e-9,
            "trace gap {} → {}",
            w[0],
            w[1]
        );
    }
}

/// What was executed is written: `plan.json` lists every re-plan (its route, as the `replan`
/// event gives it, and its stances) after the first plan's fields, and the summary's route is
/// the executed one, ending with the last re-plan's route instead of the first plan's.
fn assert_executed_plan_is_written(r: &Run, replans: &[&Value]) {
    let plan: Value =
        serde_json::from_str(&std::fs::read_to_string(r.dir.join("plan.json")).unwrap()).unwrap();
    let holds = |v: &Value| -> Vec<String> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|h| h.as_str().unwrap().to_string())
            .collect()
    };
    let written = plan["replans"]
        .as_array()
        .expect("plan.json lists the re-plans");
    assert_eq!(written.len(), replans.len());
    for (w, e) in written.iter().zip(replans) {
        assert_eq!(w["t_s"], e["t_s"]);
        let route = holds(&w["route"]).join(" → ");
        let detail = e["detail"].as_str().unwrap();
        assert!(
            detail.contains(&format!("route {route} (")),
            "{route}: {detail}"
        );
        assert!(!w["stances"].as_array().unwrap().is_empty());
    }
    let last = holds(&written.last().unwrap()["route"]);
    let route = holds(&r.summary["route"]);
    assert!(
        route.ends_with(&last),
        "{route:?} does not end with {last:?}"
    );
}

fn reached_top(r: &Run) -> bool {
    r.summary["reached_top"] == true
}

#[test]
fn a_hold_breaking_off_is_recovered_from_and_the_open_loop_falls() {
    let d = tmp("break");
    let fault = "[[simulation.faults]]\nhold = \"H10\"\nbreaks_at_s = 15.0\n";
    let scene = ladder(&d, fault);
    let r = run(&scene, &d.join("on"));
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(reached_top(&r) && r.summary["fell"] == false);
    let breaks = of_kind(&r.events, "break");
    assert_eq!(breaks.len(), 1, "{:?}", r.events);
    assert_eq!(breaks[0]["hold"], "H10");
    assert_eq!(breaks[0]["t_s"].as_f64().unwrap(), 15.0);
    let replans = of_kind(&r.events, "replan");
    assert!(!replans.is_empty());
    assert_eq!(
        r.summary["replans"].as_u64().unwrap() as usize,
        replans.len()
    );
    let first = replans[0];
    let detail = first["detail"].as_str().unwrap();
    assert!(
        detail.contains("grip on H10 broke") && detail.contains("re-planned"),
        "{detail}"
    );
    // The re-plan starts from the state the break left: three limbs held, the right hand free.
    assert!(detail.contains("r_hand free"), "{detail}");
    assert!(first["t_s"].as_f64().unwrap() >= 15.0);
    // The broken hold is never gripped again.
    assert!(
        of_kind(&r.events, "grip")
            .iter()
            .all(|e| e["hold"] != "H10" || e["t_s"].as_f64().unwrap() < 15.0)
    );
    assert_eq!(of_kind(&r.events, "grip_missed").len(), 0);
    assert_continuous_trace(&r.dir);
    assert_executed_plan_is_written(&r, &replans);

    // The dissertation's open loop goes on with the old plan and falls.
    let scene = ladder(&d, &format!("{fault}\n[planning]\nrecovery = false\n"));
    let off = run(&scene, &d.join("off"));
    assert_eq!(off.code, 1, "{}", off.stderr);
    assert!(!reached_top(&off));
    assert!(off.summary["fell"] == true, "{}", off.summary);
    assert_eq!(of_kind(&off.events, "replan").len(), 0);
    assert_eq!(off.summary["replans"], 0);
}

#[test]
fn misplaced_top_holds_are_re_detected_after_the_missed_grip() {
    let d = tmp("belief");
    // The planner sees both top-row rings 18 mm lower than they are (capture radius 15 mm).
    let fault = "[[simulation.faults]]\nhold = \"H1\"\noffset_mm = [0.0, 18.0]\n\n\
                 [[simulation.faults]]\nhold = \"H3\"\noffset_mm = [0.0, 18.0]\n";
    let scene = ladder(&d, fault);
    let r = run(&scene, &d.join("on"));
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert!(reached_top(&r));
    let missed = of_kind(&r.events, "grip_missed");
    assert!(!missed.is_empty());
    let replans = of_kind(&r.events, "replan");
    assert_eq!(replans.len(), missed.len(), "one re-plan per missed grip");
    for (m, p) in missed.iter().zip(&replans) {
        let detail = p["detail"].as_str().unwrap();
        assert!(
            detail.contains(&format!("missed {}", m["hold"].as_str().unwrap()))
                && detail.contains("re-detected 18.0 mm"),
            "{detail}"
        );
    }
    // The top is reached on a ring at its true place.
    let grips = of_kind(&r.events, "grip");
    let last_grip = grips.last().unwrap();
    assert!(["H1", "H3"].contains(&last_grip["hold"].as_str().unwrap()));
    assert_continuous_trace(&r.dir);
    assert_executed_plan_is_written(&r, &replans);

    let scene = ladder(&d, &format!("{fault}\n[planning]\nrecovery = false\n"));
    let off = run(&scene, &d.join("off"));
    assert_eq!(off.code, 1, "{}", off.stderr);
    assert!(!reached_top(&off));
    assert!(!of_kind(&off.events, "grip_missed").is_empty());
    assert_eq!(of_kind(&off.events, "replan").len(), 0);
}

#[test]
fn a_wall_with_no_re_plan_ends_with_the_reason() {
    let d = tmp("none");
    // H10 breaks under the right hand while the whole top row breaks off.
    let mut fault = String::new();
    for h in ["H10", "H1", "H3"] {
        fault.push_str(&format!(
            "[[simulation.faults]]\nhold = \"{h}\"\nbreaks_at_s = 12.0\n\n"
        ));
    }
    let scene = ladder(&d, &fault);
    let r = run(&scene, &d.join("on"));
    assert_eq!(r.code, 1, "{}", r.stderr);
    assert!(!reached_top(&r));
    assert!(
        r.stderr
            .contains("no re-plan from the simulated state at t = 12.005 s")
            && r.stderr.contains("no top-row hold is left"),
        "{}",
        r.stderr
    );
    let why = r.summary["recovery_failed"].as_str().unwrap();
    assert!(why.contains("grip on H10 broke"), "{why}");
    let replans = of_kind(&r.events, "replan");
    assert_eq!(replans.len(), 1);
    assert!(
        replans[0]["detail"]
            .as_str()
            .unwrap()
            .contains("no re-plan")
    );
    assert_eq!(r.summary["replans"], 0);
}

#[test]
fn faults_and_recovery_are_validated() {
    let d = tmp("bad");
    let cases = [
        (
            "[[simulation.faults]]\nhold = \"H99\"\nbreaks_at_s = 1.0\n",
            "simulation.faults[0].hold",
            "\"H99\"",
        ),
        (
            "[[simulation.faults]]\nhold = \"H2\"\nbreaks_at_s = -1.0\n",
            "simulation.faults[0].breaks_at_s",
            "-1",
        ),
        (
            "[[simulation.faults]]\nhold = \"H2\"\n",
            "simulation.faults[0].hold",
            "offset_mm",
        ),
        ("[planning]\nrecovery = \"yes\"\n", "recovery", "yes"),
    ];
    for (extra, key, value) in cases {
        let scene = ladder(&d, extra);
        let (code, err) = climb(&["check", scene.to_str().unwrap()]);
        assert_eq!(code, 2, "{extra}: {err}");
        assert!(err.contains(key) && err.contains(value), "{extra}: {err}");
    }
}
