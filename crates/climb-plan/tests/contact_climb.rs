//! The contact planner's plans executed in the simulator: walls built in code (ladders of
//! 70 mm rows at 1.5 m and 3 m, staggered rows) and the shipped pegboard. Each plan must climb
//! from the lowest holds to a top-row hold with no fall, no missed grip, no broken grip and no
//! servo past its torque–speed line. Walls from the seeded generators (perturbed pegboards,
//! random walls, the three ladder patterns) are `generated_walls.rs`.

mod common;

use climb_model::{LoadOptions, Model};
use climb_plan::contact::{self, ContactPlan};
use climb_robot::{ClimbingRobot, Limb};
use climb_scene::Scene;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A scene text for a wall of `height_mm` with holds at wall mm positions.
fn wall_scene(name: &str, height_mm: f64, holds: &[(f64, f64)]) -> String {
    let mut s = format!(
        "name = \"{name}\"\n[robot]\nurdf = \"{}\"\n[wall]\nwidth_mm = 910\nheight_mm = {height_mm}\nhole_pitch_mm = 35\n[simulation]\nduration_s = 1.0\ndt_s = 0.005\nsubsteps = 1\n",
        root().join("urdf/khr3hv.urdf").display()
    );
    for (x, y) in holds {
        write!(s, "[[wall.holds]]\nx_mm = {x}\ny_mm = {y}\n").unwrap();
    }
    s
}

/// Rows 70 mm apart from 105 mm below the top to 70 mm above the bottom; each row a pair of
/// holds 70 mm apart, shifted sideways by `stagger_mm` on every other row.
pub fn ladder(height_mm: f64, stagger_mm: f64) -> Vec<(f64, f64)> {
    let mut v = Vec::new();
    let mut y = 105.0;
    let mut k = 0;
    while y <= height_mm - 70.0 {
        let dx = if k % 2 == 1 { stagger_mm } else { 0.0 };
        v.push((420.0 + dx, y));
        v.push((490.0 + dx, y));
        y += 70.0;
        k += 1;
    }
    v
}

fn load(text: &str, dir: &Path, name: &str) -> Scene {
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    Scene::from_file(&p).unwrap()
}

fn model() -> ClimbingRobot {
    let m = Model::from_urdf_file(root().join("urdf/khr3hv.urdf"), &LoadOptions::default());
    ClimbingRobot::new(m.unwrap()).unwrap()
}

/// Plan, then simulate the plan on a copy of the scene that starts at its start pose.
fn plan_and_run(
    model: &ClimbingRobot,
    scene: &Scene,
    _dir: &Path,
    sim_s: Option<f64>,
) -> (ContactPlan, climb_sim::RunRecord) {
    let plan = contact::plan_scene(model, scene).unwrap_or_else(|e| panic!("{}: {e}", scene.name));
    let out = common::simulate_plan(model, scene, &plan, sim_s).unwrap();
    (plan, out)
}

fn check(scene: &Scene, plan: &ContactPlan, out: &climb_sim::RunRecord, partial: bool) {
    let name = &scene.name;
    let bad = common::fault_events(out);
    assert!(bad.is_empty(), "{name}: {bad:?}");
    assert!(!out.summary.fell, "{name}: fell");
    assert!(
        out.summary.max_demand_fraction <= 1.0,
        "{name}: a servo was asked past its torque–speed line: {}",
        out.summary.max_demand_fraction
    );
    let top = contact::top_row_ids(scene);
    if partial {
        let last = plan.stances.last().unwrap();
        assert!(
            [Limb::LHand, Limb::RHand]
                .iter()
                .any(|l| top.contains(&last.holds[l])),
            "{name}: the plan ends on {:?}",
            last.holds
        );
        return;
    }
    let g = &out.summary.final_grips;
    assert!(
        ["l_hand", "r_hand"].iter().any(|l| g
            .get(*l)
            .is_some_and(|h| top.iter().any(|t| t.as_str() == h.as_str()))),
        "{name}: final grips {g:?}, top row {top:?}, {} stances planned",
        plan.stances.len()
    );
}

fn tmp() -> PathBuf {
    let dir = std::env::temp_dir().join(format!("contact_climb_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run_wall(name: &str, height_mm: f64, holds: &[(f64, f64)]) {
    let dir = tmp();
    let scene = load(&wall_scene(name, height_mm, holds), &dir, name);
    run(&scene, &dir, None);
}

/// Plan and simulate (the first `sim_s` seconds only when given: then the top is checked
/// on the plan, the rest on the simulated part).
fn run(scene: &Scene, dir: &Path, sim_s: Option<f64>) {
    let name = &scene.name;
    let m = model();
    let (plan, out) = plan_and_run(&m, scene, dir, sim_s);
    eprintln!(
        "{name}: {} holds, {} moves, planned in {:.2} s ({} expanded, {} stance / {} move checks), {:.1} s simulated in {:.1} s, torque fraction {:.2}",
        scene.holds().len(),
        plan.stances.len() - 1,
        plan.planning_s,
        plan.expanded,
        plan.stance_checks,
        plan.move_checks,
        out.summary.sim_time_s,
        out.summary.wall_time_s,
        out.summary.max_torque_fraction
    );
    check(scene, &plan, &out, sim_s.is_some());
}

#[test]
fn ladder_1_5_m() {
    run_wall("ladder_1500", 1500.0, &ladder(1500.0, 0.0));
}

#[test]
fn staggered_ladder_1_5_m() {
    run_wall("staggered_1500", 1500.0, &ladder(1500.0, 35.0));
}

/// The 3 m ladder: planned to the top; the first 60 s of the climb simulated.
#[test]
fn ladder_3_m() {
    let dir = tmp();
    let scene = load(
        &wall_scene("ladder_3000", 3000.0, &ladder(3000.0, 0.0)),
        &dir,
        "ladder_3000",
    );
    run(&scene, &dir, Some(60.0));
}

/// The whole 3 m climb in simulation (about 6 minutes simulated): `--ignored`.
#[test]
#[ignore]
fn ladder_3_m_whole() {
    run_wall("ladder_3000_whole", 3000.0, &ladder(3000.0, 0.0));
}

#[test]
fn shipped_pegboard() {
    let dir = tmp();
    let mut scene = Scene::from_file(root().join("scenes/pegboard_rhsa.toml")).unwrap();
    scene.name = "pegboard_contact".into();
    run(&scene, &dir, None);
}
