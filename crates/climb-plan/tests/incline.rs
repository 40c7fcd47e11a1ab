//! The contact planner on an inclined face (issue 26, first step): a generated 910 mm ladder
//! (pairs, seed 1) leaned to an 80° slab and a 100° overhang. Where it plans, the plan is
//! simulated and must climb with no fall and no missed or broken grip; where it does not, the
//! failure must name the test and the limb that failed. Measured 21 Dec 2026: both plan
//! 11 moves (0.1–0.2 s) and climb to the top row in the simulator (57 s) with no fault. The
//! planner's constants are the vertical wall's (not tuned for inclines). RHSA plans on
//! vertical walls only and says so. Panels: the shipped kicker climbs across its lip, and a
//! deeper kicker is refused with the reason.

mod common;

use climb_model::{LoadOptions, Model};
use climb_plan::contact::{self, ContactError};
use climb_robot::ClimbingRobot;
use climb_scene::walls::{self, LadderPattern};
use climb_scene::{Planner, Scene, World};
use std::path::{Path, PathBuf};

fn urdf() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../urdf/khr3hv.urdf")
}

fn robot() -> ClimbingRobot {
    ClimbingRobot::new(Model::from_urdf_file(urdf(), &LoadOptions::default()).unwrap()).unwrap()
}

fn ladder(incline_deg: f64) -> Scene {
    let s = walls::ladder(910.0, 70.0, LadderPattern::Pairs, 1, &urdf()).unwrap();
    walls::inclined(s, incline_deg).unwrap()
}

/// What [`plan_and_climb`] found: a climb to the top row, or no plan (with the reason).
#[derive(Debug)]
enum Outcome {
    Climbed,
    NoPlan(String),
}

/// Plan, and simulate a plan; what happened.
fn plan_and_climb(robot: &ClimbingRobot, deg: f64) -> Outcome {
    climb(robot, &format!("{deg}°"), &ladder(deg))
}

/// Plan `scene` (named `label` in messages), and simulate a plan, which must climb to the top
/// row; no plan must say which test failed for which limb.
fn climb(robot: &ClimbingRobot, label: &str, scene: &Scene) -> Outcome {
    let deg = label;
    let t0 = std::time::Instant::now();
    match contact::plan_scene(robot, scene) {
        Ok(plan) => {
            let plan_s = t0.elapsed().as_secs_f64();
            let out = common::simulate_plan(robot, scene, &plan, None).expect("simulates");
            let bad = common::fault_events(&out);
            let line = format!(
                "{deg}: planned {} moves in {plan_s:.1} s; simulated {:.1} s, fell {}, faults {bad:?}, final grips {:?}",
                plan.stances.len() - 1,
                out.summary.sim_time_s,
                out.summary.fell,
                out.summary.final_grips
            );
            println!(
                "{line}; max servo demand {:.2}",
                out.summary.max_demand_fraction
            );
            assert!(bad.is_empty() && !out.summary.fell, "{line}");
            let top = contact::top_row_ids(scene);
            let g = &out.summary.final_grips;
            assert!(
                ["l_hand", "r_hand"].iter().any(|l| g
                    .get(*l)
                    .is_some_and(|h| top.iter().any(|t| t.as_str() == h.as_str()))),
                "{line}: no hand on the top row {top:?}"
            );
            assert!(
                out.summary.max_demand_fraction <= 1.0,
                "{line}: a servo past its line"
            );
            Outcome::Climbed
        }
        Err(ContactError::NoPlan(f)) => {
            let line = format!("{deg}: no plan in {:.1} s: {f}", t0.elapsed().as_secs_f64());
            println!("{line}");
            let b = f.blocked.as_ref().map(|b| (b.test, b.limb));
            let named_in_counts = f.failures.keys().any(|k| k.contains(':'));
            // The failure names the failed test and the limb (the blocked move), or at least
            // the failed tests of the search.
            assert!(b.is_some() || named_in_counts, "{line}");
            let text = f.to_string();
            if let Some((test, limb)) = b {
                assert!(
                    text.contains(&test.to_string()) && text.contains(&limb.to_string()),
                    "{text}"
                );
            }
            Outcome::NoPlan(line)
        }
        Err(e) => panic!("{deg}: {e}"),
    }
}

#[test]
fn a_ladder_on_a_slab_and_an_overhang() {
    let robot = robot();
    // `CLIMB_TEST_INCLINES=70,110` surveys other inclines.
    let inclines: Vec<f64> = match std::env::var("CLIMB_TEST_INCLINES") {
        Ok(v) => v.split(',').filter_map(|s| s.trim().parse().ok()).collect(),
        Err(_) => vec![80.0, 100.0],
    };
    for deg in inclines {
        plan_and_climb(&robot, deg);
    }
}

/// `scenes/kicker.toml`: the pegboard's holds on 350 mm of 120° overhang under a vertical
/// headwall. The climb crosses the lip (stances with the feet on the overhang and the hands on
/// the headwall) and must reach the top row. Measured 21 Dec 2026: 92.3 s simulated.
#[test]
fn the_kicker_climbs_across_the_lip() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/kicker.toml");
    let scene = Scene::from_file(&path).unwrap();
    assert_eq!(World::from_scene(&scene).wall.profile.faces().len(), 2);
    let o = climb(&robot(), "kicker", &scene);
    assert!(matches!(o, Outcome::Climbed), "{o:?}");
}

/// A 1.5 m ladder (pairs) on 500 mm of 120° overhang under a vertical headwall: the lip stands
/// 250 mm out, and the climb stops with the hands one row over it (measured: the highest hand
/// at 0.49 m, the lip at 0.43 m): no base pose puts the four limbs on the next stance's holds
/// while the feet are still on the overhang. The planner says so: no plan, the test (reach)
/// and the limb named.
#[test]
fn a_deep_kicker_is_refused_with_the_reason() {
    let s = walls::ladder(1500.0, 70.0, LadderPattern::Pairs, 1, &urdf()).unwrap();
    let s = walls::panelled(s, &[(120.0, Some(500.0)), (90.0, None)]).unwrap();
    let o = climb(&robot(), "deep kicker", &s);
    let Outcome::NoPlan(line) = o else {
        panic!("{o:?}")
    };
    assert!(line.contains("r_hand") && line.contains("reach"), "{line}");
}

#[test]
fn rhsa_refuses_an_inclined_wall() {
    let mut scene = ladder(100.0);
    scene.planning.planner = Planner::Rhsa;
    let world = World::from_scene(&scene);
    let robot = robot();
    let r = climb_plan::plan(&world, &robot, world.planning.equilibrium).unwrap();
    let e = r.expect_err("no RHSA plan on an inclined wall").to_string();
    assert!(
        e.contains("one vertical face only") && e.contains("leans 100°"),
        "{e}"
    );
}
