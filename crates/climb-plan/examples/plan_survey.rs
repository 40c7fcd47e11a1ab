//! Plan (no simulation) the generated walls of a family over a range of seeds and print one
//! line a wall: `cargo run --release -p climb-plan --example plan_survey -- random|perturbed
//! FIRST LAST`. For surveying the planner's success rate on held-out seeds quickly; the
//! `generated_walls` test also climbs each plan.

use climb_model::{LoadOptions, Model};
use climb_plan::contact;
use climb_scene::Scene;
use climb_scene::walls::{self, RandomWall};
use std::path::Path;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let urdf = root.join("urdf/khr3hv.urdf");
    let family = a.get(1).cloned().unwrap_or_else(|| "random".into());
    let first: u64 = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let last: u64 = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(10);
    let model = Model::from_urdf_file(&urdf, &LoadOptions::default()).unwrap();
    let base = Scene::from_file(root.join("scenes/pegboard_rhsa.toml")).unwrap();
    let (mut planned, mut total, mut secs) = (0, 0, 0.0);
    for seed in first..=last {
        let scene = if family == "perturbed" {
            let mut s = walls::perturbed_pegboard(&base, 0.3, 2, seed, &urdf).unwrap();
            s.planning = climb_scene::Planning::default();
            s
        } else {
            walls::random_wall(&RandomWall::default(), seed, &urdf).unwrap()
        };
        let t = std::time::Instant::now();
        let r = contact::plan_scene(&model, &scene);
        let dt = t.elapsed().as_secs_f64();
        secs += dt;
        total += 1;
        match r {
            Ok(p) => {
                planned += 1;
                // Start heights above the lowest hold: the higher foot, the lower hand.
                let holds = contact::scene_holds(&scene);
                let hz = |limb: &str| {
                    let id = &p.start.start_holds[limb];
                    holds
                        .iter()
                        .find(|h| &h.id == id)
                        .map_or(f64::NAN, |h| h.p.z)
                };
                let low = holds.iter().map(|h| h.p.z).fold(f64::INFINITY, f64::min);
                println!(
                    "{family} {seed}: {} holds, {} moves, {dt:.2} s, start feet {:.0} mm and hands {:.0} mm above the lowest hold",
                    scene.holds().len(),
                    p.stances.len() - 1,
                    (hz("l_foot").max(hz("r_foot")) - low) * 1e3,
                    (hz("l_hand").min(hz("r_hand")) - low) * 1e3,
                );
            }
            Err(e) => println!(
                "{family} {seed}: {} holds, NO PLAN ({dt:.2} s): {e}",
                scene.holds().len()
            ),
        }
    }
    println!("{family}: {planned}/{total} planned, {secs:.1} s planning");
}
