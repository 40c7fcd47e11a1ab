//! Planning benchmarks (harness = false): prints the median wall-clock time of the global
//! planner (RHSA scan + Dijkstra) on `scenes/pegboard_rhsa.toml` and on synthetic walls of 34,
//! 100, 300 and 1,000 holds, and of the local planner on the pegboard.
//!
//! Synthetic walls keep the pegboard's hold density (34 holds on a 910 mm board): the board's
//! side grows as √n, holds sit on distinct holes of the 35 mm grid, drawn by a fixed seed.
//! Run: `cargo bench -p climb-plan --bench plan` (add `-- --quick` for fewer repetitions).

use climb_model::{LoadOptions, Model};
use climb_plan::local::{self, LocalParams};
use climb_plan::rhsa::{self, BodyGeometry, RhsaParams, WallHold};
use climb_scene::Equilibrium;
use climb_scene::Scene;
use std::path::Path;
use std::time::{Duration, Instant};

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

/// Repeat `f` until `budget` is spent (at least 3 and at most 1000 times); the median.
fn time<T>(budget: Duration, mut f: impl FnMut() -> T) -> (Duration, usize, T) {
    let start = Instant::now();
    let mut runs = Vec::new();
    let mut last;
    loop {
        let t = Instant::now();
        last = f();
        runs.push(t.elapsed());
        if (runs.len() >= 3 && start.elapsed() > budget) || runs.len() >= 1000 {
            break;
        }
    }
    let n = runs.len();
    (median(runs), n, last)
}

fn synthetic(n: usize, seed: u64) -> (Vec<WallHold>, f64) {
    let side = 910.0 * (n as f64 / 34.0).sqrt();
    let cells = (side / 35.0) as u64 - 1;
    let mut s = seed;
    let mut taken = std::collections::HashSet::new();
    let mut holds = Vec::new();
    while holds.len() < n {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let (i, j) = ((s >> 33) % cells + 1, (s >> 13) % cells + 1);
        if taken.insert((i, j)) {
            holds.push(WallHold {
                id: format!("H{}", holds.len() + 1),
                x_mm: i as f64 * 35.0,
                y_mm: j as f64 * 35.0,
                kind: Default::default(),
            });
        }
    }
    (holds, side)
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let budget = Duration::from_millis(if quick { 200 } else { 2000 });
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let scene = Scene::from_file(root.join("scenes/pegboard_rhsa.toml")).expect("pegboard scene");
    let model =
        Model::from_urdf_file(scene.urdf_path(), &LoadOptions::default()).expect("robot model");
    let pl = &scene.planning;
    let robot = climb_robot::ClimbingRobot::new(model.clone()).expect("robot");
    let body = BodyGeometry::from_model(&robot, pl.arm_reach_mm, pl.leg_reach_mm).expect("reach");
    let params = |side: f64| RhsaParams {
        width_mm: side,
        height_mm: side,
        scan_step_mm: pl.scan_step_mm,
        top_margin_mm: pl.top_margin_mm,
        body,
    };
    println!(
        "climb-plan benchmark: median wall-clock per run ({} threads available)",
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    );
    println!(
        "{:<28} {:>7} {:>10} {:>8} {:>6} {:>12}",
        "wall", "holds", "scan pts", "RHRHs", "route", "median"
    );

    let world = climb_scene::World::from_scene(&scene);
    let robot = climb_robot::ClimbingRobot::new(model.clone()).expect("a climbing robot");
    let holds = climb_plan::wall_holds(&world);
    let p = params(scene.wall.width_mm);
    let (t, runs, (map, route)) = time(budget, || {
        let m = rhsa::scan(&holds, &p).unwrap();
        let r = rhsa::query(&m);
        (m, r)
    });
    println!(
        "{:<28} {:>7} {:>10} {:>8} {:>6} {:>9.3} ms  ({runs} runs)",
        "scenes/pegboard_rhsa.toml",
        holds.len(),
        map.scan_points,
        map.v.len(),
        route.as_ref().map_or(0, |r| r.nodes.len()),
        t.as_secs_f64() * 1e3
    );

    for n in [34, 100, 300, 1000] {
        let (h, side) = synthetic(n, 42);
        let p = params(side);
        let (t, runs, (map, route)) = time(budget, || {
            let m = rhsa::scan(&h, &p).unwrap();
            let r = rhsa::query(&m);
            (m, r)
        });
        let name = format!("synthetic {:.0} mm square", side);
        println!(
            "{:<28} {:>7} {:>10} {:>8} {:>6} {:>9.3} ms  ({runs} runs)",
            name,
            n,
            map.scan_points,
            map.v.len(),
            route.as_ref().map_or(0, |r| r.nodes.len()),
            t.as_secs_f64() * 1e3
        );
    }

    if let Some(route) = route {
        let lp = climb_plan::local_params(&world, Equilibrium::Paper);
        for (name, test) in [
            ("paper", Equilibrium::Paper),
            ("spatial", Equilibrium::Spatial),
        ] {
            let lp = LocalParams { test, ..lp.clone() };
            let (t, runs, plan) = time(budget, || {
                local::plan(&robot, &holds, &p, &map, &route, &lp)
            });
            match plan {
                Ok(plan) => println!(
                    "local planner, pegboard, {name:<8} {:>4} stances {:>9.1} ms  ({runs} runs)",
                    plan.stances.len(),
                    t.as_secs_f64() * 1e3
                ),
                Err(e) => println!(
                    "local planner, pegboard, {name:<8} failed: {e} ({:.1} ms)",
                    t.as_secs_f64() * 1e3
                ),
            }
        }
    }
}
