//! Diagnose a contact plan in the simulator: `cargo run --release -p climb-plan --example
//! contact_debug -- random|perturbed|ladder-pairs|… SEED [T0 T1]`. Prints the plan's stances
//! (times, holds, planned base), the run's events, and between T0 and T1 the simulated base
//! against the planned stance bases and the hands' forces.

use climb_model::{LoadOptions, Model};
use climb_plan::contact;
use climb_scene::Scene;
use climb_scene::walls::{self, LadderPattern, RandomWall};
use std::path::Path;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let urdf = root.join("urdf/khr3hv.urdf");
    let seed: u64 = a.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
    let scene = match a.get(1).map(String::as_str).unwrap_or("random") {
        "perturbed" => {
            let base = Scene::from_file(root.join("scenes/pegboard_rhsa.toml")).unwrap();
            walls::perturbed_pegboard(&base, 0.3, 2, seed, &urdf).unwrap()
        }
        "pegboard" => Scene::from_file(root.join("scenes/pegboard_rhsa.toml")).unwrap(),
        "ladder-pairs" => walls::ladder(1500.0, 70.0, LadderPattern::Pairs, seed, &urdf).unwrap(),
        "ladder-staggered" => {
            walls::ladder(1500.0, 70.0, LadderPattern::Staggered, seed, &urdf).unwrap()
        }
        "ladder-triples" => {
            walls::ladder(1500.0, 70.0, LadderPattern::Triples, seed, &urdf).unwrap()
        }
        _ => walls::random_wall(&RandomWall::default(), seed, &urdf).unwrap(),
    };
    let t0: f64 = a
        .get(3)
        .and_then(|s| s.parse().ok())
        .unwrap_or(f64::INFINITY);
    let t1: f64 = a
        .get(4)
        .and_then(|s| s.parse().ok())
        .unwrap_or(f64::NEG_INFINITY);
    let fine = std::env::var_os("FINE").is_some();
    let model = Model::from_urdf_file(&urdf, &LoadOptions::default()).unwrap();
    let robot = climb_robot::ClimbingRobot::new(model.clone()).unwrap();
    let plan = match contact::plan_scene(&robot, &scene) {
        Ok(p) => p,
        Err(e) => {
            println!("no plan: {e}");
            return;
        }
    };
    println!("planned in {:.2} s", plan.planning_s);
    for s in &plan.stances {
        println!(
            "{:7.2} s {:?} base {:.3?} torque {:.2}",
            s.t_s, s.holds, s.base_position_m, s.torque_ratio
        );
    }
    let dir = std::env::temp_dir().join(format!("contact_debug_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let traj = dir.join("t.json");
    std::fs::write(&traj, serde_json::to_string(&plan.trajectory).unwrap()).unwrap();
    let mut s = scene.clone();
    s.simulation.trajectory = Some(traj);
    let world = climb_scene::World::from_scene(&s);
    let out = climb_sim::run_world_from(
        &world,
        &robot,
        &plan.start.state(),
        Some(&plan.trajectory),
        climb_sim::SimOptions {
            // PRISTINE=1: rapier3d's own multibody algorithms instead of the patch's.
            pristine_rapier: std::env::var_os("PRISTINE").is_some(),
            ..climb_sim::SimOptions::default()
        },
        None,
    )
    .unwrap();
    for e in &plan.trajectory.events {
        if e.t_s > t0 - 6.0 && e.t_s < t1 + 1.0 {
            println!(
                "plan event {:.2} {:?} {} {:?}",
                e.t_s, e.kind, e.limb, e.hold
            );
        }
    }
    for e in &out.events {
        println!(
            "{:.2} s {:?} {:?} {:?} {:?}",
            e.t_s, e.kind, e.limb, e.hold, e.detail
        );
    }
    for st in &out.samples {
        if st.t_s >= t0
            && st.t_s <= t1
            && (fine || ((st.t_s * 10.0).round() - st.t_s * 10.0).abs() < 1e-6)
        {
            let b = st.world_from_root.translation.vector;
            let (r, p, y) = st.world_from_root.rotation.euler_angles();
            let (jt, tf) = st
                .torque_fraction
                .iter()
                .enumerate()
                .fold((0, 0.0), |a, (j, &t)| if t > a.1 { (j, t) } else { a });
            let (jv, qd) = st.qd.iter().enumerate().fold((0, 0.0f64), |a, (j, &v)| {
                if v.abs() > a.1 { (j, v.abs()) } else { a }
            });
            let names = model.dof_names();
            let lim = model.position_limits();
            let near: Vec<String> =
                st.q.iter()
                    .enumerate()
                    .filter(|(j, q)| (*q - lim[*j].0).abs() < 0.08 || (*q - lim[*j].1).abs() < 0.08)
                    .map(|(j, q)| format!("{}={:.2}", names[j], q))
                    .collect();
            // Deepest box corner toward the wall (y > 0: in the board), by link.
            let mut deep = (f64::NEG_INFINITY, String::new());
            for (i, link) in model.links.iter().enumerate() {
                if link.name.contains("foot")
                    || link.name.contains("forearm")
                    || link.name.contains("hand")
                {
                    continue;
                }
                for g in &link.collisions {
                    let climb_model::Shape::Box { size_m } = g.shape else {
                        continue;
                    };
                    let t = st.world_from_links[i] * g.link_from_geometry;
                    for k in 0..8 {
                        let c = climb_model::nalgebra::Point3::new(
                            if k & 1 == 0 { -0.5 } else { 0.5 } * size_m.x,
                            if k & 2 == 0 { -0.5 } else { 0.5 } * size_m.y,
                            if k & 4 == 0 { -0.5 } else { 0.5 } * size_m.z,
                        );
                        let y = (t * c).y;
                        if y > deep.0 {
                            deep = (y, link.name.clone());
                        }
                    }
                }
            }
            println!(
                "  deepest toward the wall: {} at y = {:.1} mm",
                deep.1,
                deep.0 * 1000.0
            );
            let sv: Vec<String> = ["l_hand_hook", "r_hand_hook", "l_foot_sole", "r_foot_sole"]
                .iter()
                .map(|n| {
                    let id = model.link_id(n).unwrap();
                    let j = model.jacobian_from_poses(
                        &st.world_from_links,
                        id,
                        &climb_model::nalgebra::Point3::origin(),
                    );
                    let j3 = j.rows(0, 3).clone_owned();
                    let s = j3.svd(false, false).singular_values;
                    format!("{:.4}", s.min())
                })
                .collect();
            println!("  sigma_min {sv:?}");
            if std::env::var_os("Q").is_some() {
                let qs: Vec<String> = names
                    .iter()
                    .zip(&st.q)
                    .map(|(n, q)| format!("{n}={q:.2}"))
                    .collect();
                println!("  q {}", qs.join(" "));
            }
            if !near.is_empty() {
                println!("  near limits: {near:?}");
            }
            let f = |i: usize| {
                let g = &st.grips[i];
                if g.active {
                    format!("{:.1?}", g.force_n)
                } else {
                    "-".into()
                }
            };
            println!(
                "{:6.2} base {:.3?} rpy {:.2?} tf {:.2} ({}) qd {:.1} ({}) lh {} rh {} lf {} rf {}",
                st.t_s,
                b.as_slice(),
                [r, p, y],
                tf,
                names[jt],
                qd,
                names[jv],
                f(0),
                f(1),
                f(2),
                f(3)
            );
        }
    }
    println!(
        "summary: fell {} torque {:.2} final {:?}",
        out.summary.fell, out.summary.max_torque_fraction, out.summary.final_grips
    );
}
