//! `climb plan` end to end on the dissertation's pegboard: the Right Hand Search Algorithm
//! finds a bottom-to-top route, the local planner turns it into 4-3-4 stances that all pass
//! the planar equilibrium test, and the trajectory is the replay format of the simulator
//! (joint names in model order, timed waypoints within the servo speed limit, grip/release
//! events naming limbs and holds). A wall without a route exits 1.

use climb_scene::trajectory::{EventKind, Trajectory};
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn climb() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_climb"));
    c.current_dir(repo());
    c
}

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("climb_plan_cli_{tag}_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The local planner's speed bound (climb_plan::local::SPEED_FRACTION of the no-load speed).
const SPEED_LIMIT_RAD_S: f64 = climb_plan::local::SPEED_FRACTION * 7.48;
/// The KRS-2552HV's no-load speed, rad/s.
const NO_LOAD_SPEED_RAD_S: f64 = 7.48;

#[test]
fn pegboard_plan_climbs_bottom_to_top_with_a_replayable_trajectory() {
    let dir = tmpdir("pegboard");
    let out = dir.join("plan.json");
    let traj = dir.join("trajectory.json");
    let r = climb()
        .args([
            "plan",
            "scenes/pegboard_rhsa.toml",
            "--out",
            out.to_str().unwrap(),
            "--trajectory",
            traj.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&r.stdout);
    assert!(
        r.status.success(),
        "stdout:\n{stdout}\nstderr: {}",
        String::from_utf8_lossy(&r.stderr)
    );
    assert!(
        stdout.contains("route") && stdout.contains("global"),
        "{stdout}"
    );
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();

    // The route runs from the start set to a hold near the top, by the scene's hold ids.
    let scene = climb_scene::Scene::from_file(repo().join("scenes/pegboard_rhsa.toml")).unwrap();
    let route: Vec<String> = plan["route"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    assert!(route.len() >= 2, "route {route:?}");
    let y = |id: &str| {
        scene
            .hold(id)
            .unwrap_or_else(|| panic!("unknown hold {id}"))
            .y_mm
    };
    assert!(
        y(route.last().unwrap()) <= scene.planning.top_margin_mm,
        "route {route:?} ends too low"
    );
    assert!(
        y(&route[0]) > y(route.last().unwrap()),
        "route {route:?} does not climb"
    );

    // Stances alternate 4 and 3 contacts and all pass the dissertation's equilibrium test.
    let stances = plan["stances"].as_array().unwrap();
    assert!(stances.len() >= 5);
    for (i, s) in stances.iter().enumerate() {
        assert_eq!(s["paper"]["feasible"], true, "stance {i} not balanced: {s}");
        let c = s["contacts"].as_u64().unwrap();
        assert!(c == 3 || c == 4, "stance {i}");
    }
    assert_eq!(stances[0]["contacts"], 4);

    // The trajectory file is the embedded one and parses as the replay format.
    let t = Trajectory::from_file(&traj).unwrap();
    assert_eq!(serde_json::to_value(&t).unwrap(), plan["trajectory"]);
    let names: Vec<&str> = climb_robot::khr3hv::JOINT_NAMES.to_vec();
    assert_eq!(t.joints, names);
    // The local planner times its stances at SPEED_FRACTION of the no-load speed; the motion
    // replayed (re-solved every 0.1 s so held limbs stay on their rings) stays within the
    // servos' no-load speed, the rate the simulator limits setpoints to.
    let stance_traj: Trajectory =
        serde_json::from_value(plan["stance_trajectory"].clone()).unwrap();
    for (traj, limit) in [(&stance_traj, SPEED_LIMIT_RAD_S), (&t, NO_LOAD_SPEED_RAD_S)] {
        for w in traj.waypoints.windows(2) {
            let dt = w[1].t_s - w[0].t_s;
            for (j, (a, b)) in w[0].q_rad.iter().zip(&w[1].q_rad).enumerate() {
                assert!(
                    (b - a).abs() / dt <= limit * (1.0 + 1e-9),
                    "joint {} faster than {limit} rad/s at t = {}",
                    names[j],
                    w[0].t_s
                );
            }
        }
    }
    // Grip events name limbs and holds; every release is followed by a grip of that limb.
    let holds: Vec<String> = scene.holds().into_iter().map(|h| h.id).collect();
    let mut released: Option<climb_robot::Limb> = None;
    for e in &t.events {
        match e.kind {
            EventKind::Grip => {
                assert!(holds.iter().any(|h| h == e.hold.as_ref().unwrap().as_str()));
                if let Some(l) = released.take() {
                    assert_eq!(l, e.limb);
                }
            }
            EventKind::Release => {
                assert!(released.is_none(), "two limbs free at t = {}", e.t_s);
                released = Some(e.limb);
            }
        }
    }
    // The final right-hand grip is on the route's last hold.
    let last_rh = t
        .events
        .iter()
        .rev()
        .find(|e| e.kind == EventKind::Grip && e.limb == climb_robot::Limb::RHand)
        .unwrap();
    assert_eq!(
        last_rh.hold.as_ref().map(|h| h.as_str()),
        Some(route.last().unwrap().as_str())
    );

    // The same scene gives the same plan (timings aside).
    let out2 = dir.join("plan2.json");
    assert!(
        climb()
            .args([
                "plan",
                "scenes/pegboard_rhsa.toml",
                "--out",
                out2.to_str().unwrap()
            ])
            .output()
            .unwrap()
            .status
            .success()
    );
    let plan2: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out2).unwrap()).unwrap();
    assert_eq!(plan["route"], plan2["route"]);
    assert_eq!(plan["trajectory"], plan2["trajectory"]);
}

#[test]
fn wall_without_a_route_exits_1_and_writes_nothing() {
    let dir = tmpdir("noroute");
    let urdf = repo().join("urdf/khr3hv.urdf");
    // Four holds in a row: nothing for the feet, no route.
    let mut text = format!(
        "[robot]\nurdf = {:?}\n[wall]\nwidth_mm = 910\nheight_mm = 910\nhole_pitch_mm = 35\n",
        urdf.to_str().unwrap()
    );
    for x in [280, 350, 420, 490] {
        text.push_str(&format!("[[wall.holds]]\nx_mm = {x}\ny_mm = 105\n"));
    }
    let scene = dir.join("flat.toml");
    std::fs::write(&scene, text).unwrap();
    let out = dir.join("plan.json");
    let r = climb()
        .args([
            "plan",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(
        r.status.code(),
        Some(1),
        "stderr: {}",
        String::from_utf8_lossy(&r.stderr)
    );
    // The default (contact) planner says why no climb exists.
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(e.contains("no climb to the top row"), "{e}");
    assert!(!out.exists());
}

#[test]
fn unknown_equilibrium_test_in_the_scene_is_bad_input() {
    let dir = tmpdir("badeq");
    let urdf = repo().join("urdf/khr3hv.urdf");
    let text = format!(
        "[robot]\nurdf = {:?}\n[wall]\nwidth_mm = 910\nheight_mm = 910\nhole_pitch_mm = 35\n[planning]\nequilibrium = \"magic\"\n",
        urdf.to_str().unwrap()
    );
    let scene = dir.join("bad.toml");
    std::fs::write(&scene, text).unwrap();
    let r = climb()
        .args(["plan", scene.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    let e = String::from_utf8_lossy(&r.stderr);
    assert!(
        e.contains("planning.equilibrium") && e.contains("magic"),
        "stderr: {e}"
    );
}

#[test]
fn pegboard_plan_with_the_3d_test_reports_torque_margins() {
    let dir = tmpdir("spatial");
    let out = dir.join("plan.json");
    let r = climb()
        .args([
            "plan",
            "scenes/pegboard_rhsa.toml",
            "--equilibrium",
            "spatial",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        r.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&r.stderr)
    );
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    for (i, s) in plan["stances"].as_array().unwrap().iter().enumerate() {
        let v = &s["spatial"];
        assert_eq!(v["feasible"], true, "stance {i}");
        let m = v["margin"].as_f64().unwrap();
        assert!(m > 0.0 && m <= 1.0, "stance {i}: torque margin {m}");
    }
}
