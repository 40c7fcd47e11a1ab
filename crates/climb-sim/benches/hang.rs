//! Benchmark of the four-grip hang (`scenes/hang.toml`) on one core: wall time per simulated
//! second for several (dt, substeps), with the accuracy each buys — the largest deviation of
//! the CoG trace from a reference run at dt = 0.25 ms — and a profile of where a step's time
//! goes. Prints medians of wall time and of the thread's CPU time (the machine is shared);
//! asserts nothing.
//!
//! `cargo bench -p climb-sim --bench hang [-- SECONDS REPEATS]`

use climb_model::{LoadOptions, Model};
use climb_scene::Scene;
use climb_sim::{Sim, StepProfile};
use nalgebra::Point3;

/// The reference run's time step, s (issue 6).
const REFERENCE_DT_S: f64 = 0.00025;

/// CoG sampled every 10 ms of simulated time (dt must divide 10 ms), and the wall seconds.
fn run(
    model: &Model,
    scene: &Scene,
    dt: f64,
    substeps: usize,
    seconds: f64,
    profile: bool,
) -> (Vec<Point3<f64>>, Times, Option<StepProfile>) {
    let mut scene = scene.clone();
    scene.simulation.dt_s = dt;
    scene.simulation.substeps = substeps;
    let world = climb_scene::World::from_scene(&scene);
    let robot = climb_robot::ClimbingRobot::new(model.clone()).expect("a climbing robot");
    let sim_model = climb_sim::SimModel::new(&world, &robot, Default::default())
        .expect("hang builds")
        .shared();
    let start = world.start_state(&robot).expect("hang start");
    let mut sim = Sim::new(sim_model, &start).expect("hang builds");
    if profile {
        sim.enable_profiling();
    }
    let steps = (seconds / dt).round() as usize;
    let per_sample = (0.01 / dt).round() as usize;
    let mut cog = vec![sim.state().cog];
    // The wall time includes the 100 Hz state sampling (a few µs per sample).
    let t = std::time::Instant::now();
    let cpu0 = cpu_time_s();
    for i in 1..=steps {
        let s = sim.step().expect("hang steps");
        if i % per_sample == 0 {
            cog.push(s.cog);
        }
    }
    let times = Times {
        wall_s: t.elapsed().as_secs_f64(),
        cpu_s: cpu_time_s().zip(cpu0).map(|(b, a)| b - a),
    };
    (cog, times, sim.profile().cloned())
}

struct Times {
    wall_s: f64,
    /// CPU time of this thread (Linux `/proc/thread-self/schedstat`): unlike the wall time it
    /// does not count the time other processes hold the core.
    cpu_s: Option<f64>,
}

fn cpu_time_s() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    // `profile`: only the scene's own setting, for `perf record`.
    let profile_only = std::env::args().any(|a| a == "profile");
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let seconds = args.first().copied().unwrap_or(2.0);
    let repeats = args.get(1).copied().unwrap_or(5.0) as usize;
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let scene = Scene::from_file(root.join("scenes/hang.toml")).expect("hang scene");
    let model = Model::from_urdf_file(scene.urdf_path(), &LoadOptions::default()).expect("robot");
    if !profile_only {
        table(&model, &scene, seconds, repeats);
    }
    profile(&model, &scene, seconds);
}

fn table(model: &Model, scene: &Scene, seconds: f64, repeats: usize) {
    println!("four-grip hang, {seconds} s simulated, median of {repeats} runs, one thread");
    let (reference, ref_t, _) = run(model, scene, REFERENCE_DT_S, 1, seconds, false);
    println!(
        "reference dt = {} ms, 1 substep: {:.1} ms wall per simulated s",
        REFERENCE_DT_S * 1000.0,
        1000.0 * ref_t.wall_s / seconds
    );
    println!(
        "{:>8} {:>9} {:>12} {:>10} {:>14} {:>22}",
        "dt_ms", "substeps", "us_per_step", "ms_per_s", "cpu_ms_per_s", "max_cog_dev_vs_ref_mm"
    );
    let configs = [
        (0.001, 4),
        (0.001, 1),
        (0.002, 1),
        (0.004, 1),
        (0.005, 1),
        (0.008, 1),
        (0.01, 1),
        (0.02, 1),
    ];
    for (dt, sub) in configs {
        let mut walls = Vec::new();
        let mut cpus = Vec::new();
        let mut cog = Vec::new();
        for _ in 0..repeats {
            let (c, t, _) = run(model, scene, dt, sub, seconds, false);
            walls.push(t.wall_s);
            cpus.push(t.cpu_s.unwrap_or(f64::NAN));
            cog = c;
        }
        let dev = cog
            .iter()
            .zip(&reference)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        let w = median(walls);
        let c = median(cpus);
        let steps = seconds / dt;
        println!(
            "{:>8} {:>9} {:>12.1} {:>10.1} {:>14.1} {:>22.4}",
            dt * 1000.0,
            sub,
            1e6 * w / steps,
            1000.0 * w / seconds,
            1000.0 * c / seconds,
            dev * 1000.0
        );
    }
}

/// Where a step's time goes at the scene's own setting.
fn profile(model: &Model, scene: &Scene, seconds: f64) {
    let (dt, sub) = (scene.simulation.dt_s, scene.simulation.substeps);
    let (_, _, p) = run(model, scene, dt, sub, seconds, true);
    let p = p.expect("profiling on");
    let per = |x: f64| 1e6 * x / p.steps as f64;
    let step = per(p.control_s + p.physics_s + p.readout_s);
    println!(
        "profile at the scene's dt = {} ms, {} substep(s), {} steps (µs per step, share):",
        dt * 1000.0,
        sub,
        p.steps
    );
    for (name, v) in [
        ("control (setpoints, kinematics, compensation)", p.control_s),
        ("rapier PhysicsPipeline::step", p.physics_s),
        ("readout (state, torques, grip forces, checks)", p.readout_s),
    ] {
        println!(
            "  {name:<52} {:>8.1} {:>6.1} %",
            per(v),
            100.0 * per(v) / step
        );
    }
    println!("  {:<52} {:>8.1}", "total", step);
}
