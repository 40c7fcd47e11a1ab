//! `climb check SCENE`: validate a scene and print a short summary.

use anyhow::Context;
use climb_scene::{Scene, SceneError, World};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// The scene file (TOML).
    scene: PathBuf,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let scene = Scene::from_file(&args.scene)?;
    // The trajectory and the messages name the limbs by the robot's names (or slots').
    let _names = scene.description.limb_names().scope();
    let world = World::from_scene(&scene);
    // Every check `climb run` makes before it simulates: the robot and its grip frames, the
    // servo table (overrides name real joints), the start stance, the trajectory's joints,
    // limbs and holds.
    let robot = climb_pipeline::load_robot(&world)
        .with_context(|| format!("{}: robot.urdf", args.scene.display()))?;
    let model = robot.model();
    // Movable joints with their limits, in `q` order.
    let joints: Vec<(&str, f64, f64)> = model
        .dof_joints
        .iter()
        .map(|j| {
            let j = &model.joints[j.0];
            (j.name.as_str(), j.limits.lower, j.limits.upper)
        })
        .collect();
    let names: Vec<&str> = joints.iter().map(|j| j.0).collect();
    scene.check_against_joints(&names)?;
    climb_sim::SimModel::new(&world, &robot, Default::default())?;
    climb_robot::solve_start(&robot, &world.start_request(model)?)
        .map_err(|e| SceneError::robot(&world.scene_path, e))?;
    if let Some(t) = &world.trajectory_path {
        let traj = climb_scene::trajectory::Trajectory::from_file(t)?;
        traj.check_against_model_at(t, &joints)?;
        traj.resolve(model, &world.holds)
            .with_context(|| format!("{}: simulation.trajectory", args.scene.display()))?;
    }
    println!(
        "scene      {} ({})",
        if scene.name.is_empty() {
            "unnamed"
        } else {
            &scene.name
        },
        args.scene.display()
    );
    println!(
        "robot      {} — {} dof, {:.3} kg ({})",
        model.name,
        model.dof(),
        model.total_mass(),
        scene.urdf_path().display()
    );
    let d = &scene.description;
    let limbs: Vec<String> = climb_robot::Limb::ALL
        .iter()
        .map(|&l| format!("{} ({})", d.limb(l).name, d.limb(l).contact.name()))
        .collect();
    println!("limbs      {} — {}", limbs.join(", "), d.path.display());
    println!(
        "servos     {} N·m stall, {} rad/s no-load{}",
        scene.servos.stall_torque_nm,
        scene.servos.no_load_speed_rad_s,
        match &d.servos.actuator {
            // Named only when the scene keeps the description's figures.
            Some(a)
                if d.servos.stall_torque_nm == Some(scene.servos.stall_torque_nm)
                    && d.servos.no_load_speed_rad_s == Some(scene.servos.no_load_speed_rad_s) =>
            {
                format!(" ({a}, from the climbing description)")
            }
            _ => String::new(),
        }
    );
    println!("{}", wall_line(&scene));
    if !scene.robot.start_holds.is_empty() {
        let s: Vec<String> = scene
            .robot
            .start_holds
            .iter()
            .map(|(l, h)| format!("{l}={h}"))
            .collect();
        println!("start      {}", s.join(", "));
    }
    println!(
        "simulate   {} s at dt {} s ({} substeps)",
        scene.simulation.duration_s, scene.simulation.dt_s, scene.simulation.substeps
    );
    println!("ok");
    Ok(ExitCode::SUCCESS)
}

/// `climb check`'s wall line: the board, its hold count by kind, its incline or panels, and
/// rubber hands when the robot has them.
fn wall_line(scene: &climb_scene::Scene) -> String {
    let (w, holds) = (&scene.wall, scene.holds());
    let kind = |deg: f64| match deg {
        d if d < 90.0 => "slab",
        d if d > 90.0 => "overhang",
        _ => "vertical",
    };
    let incline = if !w.panels.is_empty() {
        let panels: Vec<String> = w
            .panels
            .iter()
            .map(|p| {
                format!(
                    "{} mm at {}° ({})",
                    climb_scene::num(p.height_mm),
                    climb_scene::num(p.incline_deg),
                    kind(p.incline_deg)
                )
            })
            .collect();
        format!(", panels from the bottom: {}", panels.join(", "))
    } else if w.incline_deg == 90.0 {
        String::new()
    } else {
        format!(
            ", face at {}° ({})",
            climb_scene::num(w.incline_deg),
            kind(w.incline_deg)
        )
    };
    // `34 ring holds`, or the count of each kind: `20 ring, 14 jug holds`.
    let counts: Vec<String> = climb_scene::HoldKind::ALL
        .iter()
        .map(|k| (k, holds.iter().filter(|h| h.kind == *k).count()))
        .filter(|(_, n)| *n > 0)
        .map(|(k, n)| format!("{n} {k}"))
        .collect();
    let hands = if scene.robot.hands == climb_scene::Hands::Rubber {
        "; rubber hands"
    } else {
        ""
    };
    format!(
        "wall       {} × {} mm, hole pitch {} mm, {} holds{incline}{hands}",
        w.width_mm,
        w.height_mm,
        w.hole_pitch_mm,
        if counts.is_empty() {
            "0 ring".to_string()
        } else {
            counts.join(", ")
        }
    )
}
