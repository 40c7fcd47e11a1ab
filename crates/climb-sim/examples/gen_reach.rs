//! Generates `scenes/reach.trajectory.json`: one right-hand move as in §6.5.
//!
//! From the scene's start stance: (1) shift the body toward the left hand with all four grips
//! held, so the right hand can be unloaded; (2) release the right hand; (3) move it back from
//! the wall, across to the new hold and in onto its ring; (4) grip; (5) hold. Every waypoint is
//! a whole-body stance of `climb_model::ik::solve_stance` (base fixed once the hand is free).
//!
//! `cargo run --release -p climb-sim --example gen_reach [SCENE] [NEW_HOLD] [OUT]`

use climb_model::ik::{self, StanceRequest, StanceTarget};
use climb_model::{LoadOptions, Model};
use climb_scene::Scene;
use nalgebra::{Isometry3, Point3, Translation3, Vector3};

/// Lateral shift of the pelvis toward the left hand before the release, m.
const SHIFT_M: f64 = 0.012;
/// How far the free hand backs off the wall while moving, m (ring radius 12 mm + hook).
const BACK_OFF_M: f64 = 0.025;
/// Waypoint spacing, s.
const STEP_S: f64 = 0.1;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let scene_path = args
        .get(1)
        .map(Into::into)
        .unwrap_or_else(|| root.join("scenes/reach.toml"));
    let new_hold = args.get(2).cloned().unwrap_or_else(|| "H18".into());
    let out = args
        .get(3)
        .map(Into::into)
        .unwrap_or_else(|| root.join("scenes/reach.trajectory.json"));
    let scene = Scene::from_file(&scene_path)?;
    let model = Model::from_urdf_file(scene.urdf_path(), &LoadOptions::default())?;
    let world = climb_scene::World::from_scene(&scene);
    let robot = climb_robot::ClimbingRobot::new(model.clone())?;
    let start = climb_robot::solve_start(&robot, &world.start_request(robot.model())?)
        .map_err(|e| climb_scene::SceneError::robot(&world.scene_path, e))?;
    let hold = |id: &str| {
        world
            .holds
            .get(id)
            .map(|h| h.world_m)
            .ok_or(format!("no hold {id}"))
    };
    let target = |limb: &str, p: Point3<f64>| StanceTarget {
        link: robot.frame(limb.parse().expect("a limb name")),
        point_in_link: Point3::origin(),
        world_target: p,
    };
    let locked: Vec<usize> = robot.locked_dofs();
    let solve = |targets: Vec<StanceTarget>, base: Isometry3<f64>, q: &[f64], free_base: bool| {
        ik::solve_stance(
            &model,
            &StanceRequest {
                targets,
                world_from_root_seed: base,
                q_seed: q.to_vec(),
                q_preferred: start.q.clone(),
                locked_dofs: locked.clone(),
                free_base,
                tolerance_m: 1e-5,
                max_iterations: 500,
            },
        )
    };
    let sh = &scene.robot.start_holds;
    let (lh, rh, lf, rf) = (
        hold(&sh["l_hand"])?,
        hold(&sh["r_hand"])?,
        hold(&sh["l_foot"])?,
        hold(&sh["r_foot"])?,
    );
    let goal = hold(&new_hold)?;
    let three = |p: Point3<f64>| {
        vec![
            target("l_hand", lh),
            target("r_hand", p),
            target("l_foot", lf),
            target("r_foot", rf),
        ]
    };

    let mut waypoints: Vec<(f64, Vec<f64>)> = vec![(0.0, start.q.clone())];
    // (1) Shift toward the left hand (world −X) with four grips, 0.5 → 1.5 s.
    let mut base = start.world_from_root;
    let mut q = start.q.clone();
    let n_shift = 10;
    for k in 1..=n_shift {
        let s = k as f64 / n_shift as f64;
        let s = 0.5 - 0.5 * (std::f64::consts::PI * s).cos();
        let seed = Isometry3::from_parts(
            Translation3::from(
                start.world_from_root.translation.vector + Vector3::new(-SHIFT_M * s, 0.0, 0.0),
            ),
            start.world_from_root.rotation,
        );
        // Pin the base where the shift puts it: solve the joints for the four holds.
        let st = solve(three(rh), seed, &q, false)?;
        base = st.world_from_root;
        q = st.q;
        waypoints.push((((0.5 + k as f64 * 0.1) * 1e6).round() / 1e6, q.clone()));
    }
    let t_release = 2.0;
    waypoints.push((t_release, q.clone()));
    let _ = base;
    // (3) The free hand's path: back off, across, in.
    let back = Vector3::new(0.0, -BACK_OFF_M, 0.0);
    let legs = [
        (rh, rh + back, 0.5),
        (rh + back, goal + back, 1.0),
        (goal + back, goal, 0.5),
    ];
    let mut t = t_release;
    for (a, b, dur) in legs {
        let n = (dur / STEP_S).round() as usize;
        for k in 1..=n {
            let s = k as f64 / n as f64;
            let s = 0.5 - 0.5 * (std::f64::consts::PI * s).cos();
            let p = a + (b - a) * s;
            // The whole body helps the free hand: the base may move, the three grips stay.
            let st = solve(three(p), base, &q, true)
                .map_err(|e| format!("free hand at {p:?} (leg to {b:?}, s = {s:.2}): {e}"))?;
            base = st.world_from_root;
            q = st.q;
            t += dur / n as f64;
            waypoints.push(((t * 1e6).round() / 1e6, q.clone()));
        }
    }
    let t_grip = t + 0.2;
    waypoints.push((((t + 1.0) * 1e6).round() / 1e6, q.clone()));

    let json = serde_json::json!({
        "joints": model.dof_names(),
        "interpolation": "cubic",
        "waypoints": waypoints.iter().map(|(t, q)| serde_json::json!({"t_s": t, "q_rad": q})).collect::<Vec<_>>(),
        "events": [
            {"t_s": t_release, "kind": "release", "limb": "r_hand"},
            {"t_s": (t_grip * 1e6).round() / 1e6, "kind": "grip", "limb": "r_hand", "hold": new_hold},
        ],
    });
    std::fs::write(&out, serde_json::to_string_pretty(&json)? + "\n")?;
    println!(
        "wrote {} ({} waypoints, grip {new_hold} at {t_grip:.2} s)",
        out.display(),
        waypoints.len()
    );
    Ok(())
}
