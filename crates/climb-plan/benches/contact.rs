//! Contact-planner benchmark (harness = false): planning time of `climb_plan::contact::plan`
//! against wall height (ladders of 70 mm rows, two holds a row, at 0.9, 1.5 and 3 m) and hold
//! count, on one core, with the stances expanded and the stance and move checks run.
//! Run: `cargo bench -p climb-plan --bench contact` (add `-- --quick` for one run per wall).

use climb_model::nalgebra::Point3;
use climb_model::{LoadOptions, Model};
use climb_plan::contact::{self, ContactRules, Hold, SearchParams};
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
            v.push(Hold {
                id: format!("H{}", v.len() + 1),
                p: Point3::new(x + dx, -0.02, height_m - y),
            });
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
    let rules = ContactRules::default();
    let sp = SearchParams::default();
    println!(
        "{:>10} {:>8} {:>6} {:>6} {:>9} {:>9} {:>7} {:>12}",
        "wall", "height_m", "holds", "moves", "expanded", "stances", "moves?", "median_s"
    );
    for (name, h, stagger) in [
        ("ladder", 0.9, 0.0),
        ("ladder", 1.5, 0.0),
        ("ladder", 3.0, 0.0),
        ("staggered", 1.5, 0.035),
    ] {
        let holds = ladder(h, stagger);
        let runs = if quick { 1 } else { 3 };
        let mut times: Vec<Duration> = Vec::new();
        let mut last = None;
        for _ in 0..runs {
            let t = Instant::now();
            let r = contact::plan(&model, &holds, &rules, &sp);
            times.push(t.elapsed());
            last = Some(r);
        }
        times.sort();
        let med = times[times.len() / 2].as_secs_f64();
        match last.expect("at least one run") {
            Ok(p) => println!(
                "{name:>10} {h:>8.2} {:>6} {:>6} {:>9} {:>9} {:>7} {med:>12.3}",
                holds.len(),
                p.stances.len() - 1,
                p.expanded,
                p.stance_checks,
                p.move_checks
            ),
            Err(e) => println!(
                "{name:>10} {h:>8.2} {:>6}  no plan ({med:.3} s): {e}",
                holds.len()
            ),
        }
    }
}
