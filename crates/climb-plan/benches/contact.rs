//! Contact-planner benchmark (harness = false): planning time of `climb_plan::contact::plan`
//! against wall height (ladders of 70 mm rows, two holds a row, at 0.9, 1.5 and 3 m) and hold
//! count (the same and random walls of the pegboard's size with 30, 45 and 60 holds), on one
//! core, with the stances expanded and the stance and move checks run, and the planned climb's
//! simulated time per metre the pelvis rises (the trajectory's length over the rise from the
//! first stance to the last).
//! Run: `cargo bench -p climb-plan --bench contact` (add `-- --quick` for one run per wall).

use climb_model::nalgebra::Point3;
use climb_model::{LoadOptions, Model};
use climb_plan::contact::{self, ContactRules, Hold, SearchParams};
use climb_scene::walls::{self, HoldCount, RandomWall};
use std::path::Path;
use std::time::{Duration, Instant};

/// A ladder as world-frame holds: rows 70 mm apart from 105 mm below the top down to 70 mm
/// above the floor, holds at x = 420 and 490 mm (plus `stagger` on every other row).
fn ladder(height_m: f64, stagger_m: f64) -> Vec<Hold> {
    let mut v = Vec::new();
    let mut y = 0.105;
    let mut k = 0;
    while y <= height_m - 0.07 + 1e-9 {
        let dx = if k % 2 == 1 { stagger_m } else { 0.0 };
        for x in [0.42, 0.49] {
            v.push(Hold::ring(
                format!("H{}", v.len() + 1),
                Point3::new(x + dx, -0.02, height_m - y),
            ));
        }
        y += 0.07;
        k += 1;
    }
    v
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let model = Model::from_urdf_file(root.join("urdf/khr3hv.urdf"), &LoadOptions::default())
        .expect("the shipped URDF loads");
    let model = climb_robot::ClimbingRobot::new(model).expect("a climbing robot");
    let rules = ContactRules::default();
    let sp = SearchParams::default();
    println!(
        "{:>10} {:>8} {:>6} {:>6} {:>9} {:>9} {:>7} {:>12} {:>10}",
        "wall",
        "height_m",
        "holds",
        "moves",
        "expanded",
        "stances",
        "moves?",
        "median_s",
        "sim_s_per_m"
    );
    let mut walls: Vec<(String, f64, Vec<Hold>, ContactRules, SearchParams)> = [
        ("ladder", 0.9, 0.0),
        ("ladder", 1.5, 0.0),
        ("ladder", 3.0, 0.0),
        ("staggered", 1.5, 0.035),
    ]
    .iter()
    .map(|&(name, h, stagger)| {
        (
            name.to_string(),
            h,
            ladder(h, stagger),
            rules.clone(),
            sp.clone(),
        )
    })
    .collect();
    // Hold count on one board: random walls of the pegboard's size and band, seed 1.
    let urdf = root.join("urdf/khr3hv.urdf");
    for n in [30, 45, 60] {
        let spec = RandomWall {
            holds: HoldCount::Range { min: n, max: n },
            ..RandomWall::default()
        };
        let scene = walls::random_wall(&spec, 1, &urdf).expect("the random wall generates");
        let sp = SearchParams {
            hole_pitch_m: scene.wall.hole_pitch_mm / 1000.0,
            ..sp.clone()
        };
        walls.push((
            format!("random{n}"),
            scene.wall.height_mm / 1000.0,
            contact::scene_holds(&scene),
            ContactRules::from_scene(&scene),
            sp,
        ));
    }
    for (name, h, holds, rules, sp) in &walls {
        let runs = if quick { 1 } else { 3 };
        let mut times: Vec<Duration> = Vec::new();
        let mut last = None;
        for _ in 0..runs {
            let t = Instant::now();
            let r = contact::plan(&model, holds, rules, sp);
            times.push(t.elapsed());
            last = Some(r);
        }
        times.sort();
        let med = times[times.len() / 2].as_secs_f64();
        match last.expect("at least one run") {
            Ok(p) => {
                let z = |i: usize| p.stances[i].base_position_m[2];
                let rise = z(p.stances.len() - 1) - z(0);
                println!(
                    "{name:>10} {h:>8.2} {:>6} {:>6} {:>9} {:>9} {:>7} {med:>12.3} {:>10.1}",
                    holds.len(),
                    p.stances.len() - 1,
                    p.expanded,
                    p.stance_checks,
                    p.move_checks,
                    p.trajectory.end_time() / rise
                )
            }
            Err(e) => println!(
                "{name:>10} {h:>8.2} {:>6}  no plan ({med:.3} s): {e}",
                holds.len()
            ),
        }
    }
}
