//! Helpers shared by the simulator's tests.
#![allow(dead_code)]

use climb_model::{LoadOptions, Model};
use climb_scene::Scene;
use nalgebra::{Point3, Vector3};
use std::path::PathBuf;

/// A file of the repository, from the crate's folder.
pub fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path)
}

/// A shipped scene and its robot.
pub fn scene(name: &str) -> (Model, Scene) {
    let scene = Scene::from_file(repo(name)).expect("shipped scene loads");
    let model =
        Model::from_urdf_file(scene.urdf_path(), &LoadOptions::default()).expect("robot loads");
    (model, scene)
}

/// The hang scene turned into a fixed-base bench: no grips, the pelvis pinned well away from
/// the wall, joints at `joints_deg` (on top of the preferred posture).
pub fn fixed_base_bench(joints_deg: &[(&str, f64)]) -> (Model, Scene, climb_sim::SimOptions) {
    let (model, mut scene) = scene("scenes/hang.toml");
    scene.robot.start_holds.clear();
    scene.robot.base_position_m = Some([0.455, -0.35, 0.5]);
    for (j, v) in joints_deg {
        scene.robot.joints_deg.insert(j.to_string(), *v);
    }
    let options = climb_sim::SimOptions {
        fixed_base: true,
        ..Default::default()
    };
    (model, scene, options)
}

/// What a test run replays, for how long, and with which simulator options.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    pub trajectory: Option<PathBuf>,
    pub duration_s: Option<f64>,
    pub sim: climb_sim::SimOptions,
}

/// A world and its robot from a (possibly edited) scene value.
pub fn world(model: &Model, scene: &Scene) -> (climb_scene::World, climb_robot::ClimbingRobot) {
    let robot = climb_robot::ClimbingRobot::new(model.clone()).expect("a climbing robot");
    (climb_scene::World::from_scene(scene), robot)
}

/// Run a scene as `climb run` simulates it (the trajectory given, else the scene's).
pub fn run_scene(
    model: &Model,
    scene: &Scene,
    opts: &RunOptions,
) -> Result<climb_sim::RunRecord, climb_sim::SimError> {
    let (world, robot) = world(model, scene);
    let path = opts.trajectory.clone().or(world.trajectory_path.clone());
    let traj = path
        .map(|p| climb_scene::trajectory::Trajectory::from_file(&p))
        .transpose()?;
    climb_sim::run_world(
        &world,
        &robot,
        traj.as_ref(),
        opts.sim.clone(),
        opts.duration_s,
    )
}

/// A simulator of a scene at its start state.
pub fn sim(model: &Model, scene: &Scene, options: climb_sim::SimOptions) -> climb_sim::Sim {
    let (world, robot) = world(model, scene);
    let m = climb_sim::SimModel::new(&world, &robot, options)
        .expect("sim model")
        .shared();
    let req = world.start_request(robot.model()).expect("start state");
    let start = climb_robot::solve_start(&robot, &req).expect("start state");
    climb_sim::Sim::new(m, &start).expect("sim builds")
}

/// The scene's start state.
pub fn start(model: &Model, scene: &Scene) -> climb_robot::RobotState {
    let (world, robot) = world(model, scene);
    let req = world.start_request(robot.model()).expect("start state");
    climb_robot::solve_start(&robot, &req).expect("start state")
}

/// A shipped scene ready to simulate: its world, robot, shared simulation model (default
/// options) and start state.
pub fn setup(
    name: &str,
) -> (
    climb_scene::World,
    climb_robot::ClimbingRobot,
    std::sync::Arc<climb_sim::SimModel>,
    climb_robot::RobotState,
) {
    let (model, scene) = scene(name);
    let (world, robot) = world(&model, &scene);
    let sim_model = climb_sim::SimModel::new(&world, &robot, Default::default())
        .expect("a simulation model")
        .shared();
    let req = world.start_request(robot.model()).expect("a start stance");
    let start = climb_robot::solve_start(&robot, &req).expect("a start stance");
    (world, robot, sim_model, start)
}

/// Sample times of the pristine-rapier figures (`tests/patched_multibody.rs`), s.
pub const FIGURE_TIMES_S: [f64; 6] = [0.5, 1.0, 2.0, 4.0, 6.0, 8.0];

/// 8 s of a scene, on the patched multibody or (`pristine`) on pristine rapier's algorithms
/// (`SimOptions::pristine_rapier`).
pub fn run_8s(
    model: &Model,
    scene: &Scene,
    pristine: bool,
    pgs_iterations: usize,
) -> climb_sim::RunRecord {
    let opts = RunOptions {
        duration_s: Some(8.0),
        sim: climb_sim::SimOptions {
            pristine_rapier: pristine,
            pgs_iterations,
            ..Default::default()
        },
        ..Default::default()
    };
    run_scene(model, scene, &opts).expect("scene runs")
}

/// The sample of a run nearest to `t_s`.
pub fn sample_at(out: &climb_sim::RunRecord, t_s: f64) -> &climb_sim::SimState {
    out.samples
        .iter()
        .min_by(|a, b| (a.t_s - t_s).abs().total_cmp(&(b.t_s - t_s).abs()))
        .expect("samples")
}

/// The first event of `kind` in a run.
pub fn first_event(
    out: &climb_sim::RunRecord,
    kind: climb_sim::SimEventKind,
) -> &climb_sim::SimEvent {
    out.events
        .iter()
        .find(|e| e.kind == kind)
        .unwrap_or_else(|| panic!("no {kind:?} event in {:?}", out.events))
}

/// CoG at `FIGURE_TIMES_S` and the grip forces at 2 s of 8 s of a shipped scene
/// ([`run_8s`]).
pub fn figures_on(
    scene: &str,
    pristine: bool,
    pgs_iterations: usize,
) -> (Vec<Point3<f64>>, Vec<Vector3<f64>>) {
    let (model, scene) = self::scene(scene);
    let out = run_8s(&model, &scene, pristine, pgs_iterations);
    let cog = FIGURE_TIMES_S
        .iter()
        .map(|&t| sample_at(&out, t).cog)
        .collect();
    let grips = sample_at(&out, 2.0)
        .grips
        .iter()
        .map(|g| Vector3::from(g.force_n))
        .collect();
    (cog, grips)
}
