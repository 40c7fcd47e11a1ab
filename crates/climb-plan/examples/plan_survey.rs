//! Plan (no simulation) the generated walls of a family over a range of seeds and print one
//! line a wall: `cargo run --release -p climb-plan --example plan_survey --
//! random|perturbed|ladder-pairs|ladder-staggered|ladder-triples FIRST LAST [HEIGHT_MM]`
//! (random walls and ladders of that height: random walls keep the pegboard's density of
//! holds per square metre, 30–45 on 910 mm; ladders default to 1500 mm). For surveying the
//! planner's success rate on held-out seeds quickly; the `generated_walls` test also climbs
//! each plan. Each plan's digest (its waypoints, events and stances, bit for bit) tells
//! whether a change to the planner left the plan as it was.

use climb_model::{LoadOptions, Model};
use climb_plan::contact;
use climb_scene::Scene;
use climb_scene::walls::{self, HoldCount, LadderPattern, RandomWall};
use std::path::Path;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let urdf = root.join("urdf/khr3hv.urdf");
    let family = a.get(1).cloned().unwrap_or_else(|| "random".into());
    let first: u64 = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let last: u64 = a.get(3).and_then(|s| s.parse().ok()).unwrap_or(10);
    let height_mm: Option<f64> = a.get(4).and_then(|s| s.parse().ok());
    let model = Model::from_urdf_file(&urdf, &LoadOptions::default()).unwrap();
    let model = climb_robot::ClimbingRobot::new(model).unwrap();
    let base = Scene::from_file(root.join("scenes/pegboard_rhsa.toml")).unwrap();
    let (mut planned, mut total, mut secs) = (0, 0, 0.0);
    for seed in first..=last {
        let ladder = |p| walls::ladder(height_mm.unwrap_or(1500.0), 70.0, p, seed, &urdf).unwrap();
        let scene = match family.as_str() {
            "perturbed" => {
                let mut s = walls::perturbed_pegboard(&base, 0.3, 2, seed, &urdf).unwrap();
                s.planning = climb_scene::Planning::default();
                s
            }
            "ladder-pairs" => ladder(LadderPattern::Pairs),
            "ladder-staggered" => ladder(LadderPattern::Staggered),
            "ladder-triples" => ladder(LadderPattern::Triples),
            _ => {
                let mut w = RandomWall::default();
                if let Some(h) = height_mm {
                    // The default's density: 30–45 holds on 910 × 910 mm.
                    let scale = h / w.height_mm;
                    w.height_mm = h;
                    w.holds = HoldCount::Range {
                        min: (30.0 * scale).round() as u32,
                        max: (45.0 * scale).round() as u32,
                    };
                }
                walls::random_wall(&w, seed, &urdf).unwrap()
            }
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
                    let limb = climb_robot::Limb::from_name(limb).unwrap();
                    let id = &p.start.start_holds[&limb];
                    holds
                        .iter()
                        .find(|h| &h.id == id)
                        .map_or(f64::NAN, |h| h.p.z)
                };
                let low = holds.iter().map(|h| h.p.z).fold(f64::INFINITY, f64::min);
                let torque = p.stances.iter().map(|s| s.torque_ratio).fold(0.0, f64::max);
                println!(
                    "{family} {seed}: {} holds, {} moves, {dt:.2} s, torque ratio {torque:.3}, digest {:016x}, start feet {:.0} mm and hands {:.0} mm above the lowest hold",
                    scene.holds().len(),
                    p.stances.len() - 1,
                    digest(&p),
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

/// FNV-1a over a plan's waypoints, events and stances, bit for bit.
fn digest(p: &contact::ContactPlan) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut eat = |x: f64| {
        for b in x.to_bits().to_le_bytes() {
            h = (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
        }
    };
    for w in &p.trajectory.waypoints {
        eat(w.t_s);
        w.q_rad.iter().for_each(|&q| eat(q));
    }
    for e in &p.trajectory.events {
        eat(e.t_s);
    }
    for s in &p.stances {
        eat(s.torque_ratio);
        s.base_position_m.iter().for_each(|&x| eat(x));
        s.forces_n.iter().flatten().for_each(|&f| eat(f));
    }
    h
}
