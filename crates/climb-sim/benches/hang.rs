//! Benchmark of the four-grip hang (`scenes/hang.toml`) on one core (issue 12): per (dt,
//! substeps, PGS iterations) the thread's CPU time per step and per simulated second on the
//! patched multibody (`vendor/README.md`) and on pristine rapier3d 0.36.1's dense algorithms
//! (`SimOptions::pristine_rapier`, the same binary and process, so the speed-up is a ratio on
//! one machine), the wall time, and the accuracy each buys — the largest deviation of the CoG
//! trace from a reference run at dt = 0.25 ms; then a profile of a step; then, when the
//! Python package `mujoco` is importable, the same hang in MuJoCo from the same URDF
//! (`mujoco_hang.py` beside this file), and as the last line climb/MuJoCo CPU per simulated
//! second at equal accuracy. Medians of `REPEATS` runs, patched and pristine interleaved;
//! asserts nothing.
//!
//! `cargo bench -p climb-sim --bench hang [-- SECONDS REPEATS]` (defaults 2 s, 3 runs);
//! `-- profile` runs only the scene's own setting (for `perf record`); `CLIMB_BENCH_KEEP=1`
//! keeps the JSON handed to `mujoco_hang.py` (in the temp folder).

use std::path::{Path, PathBuf};

use climb_model::{LoadOptions, Model};
use climb_scene::Scene;
use climb_sim::engine::SOLVER_PGS_ITERATIONS;
use climb_sim::{Sim, SimOptions, StepProfile};
use nalgebra::Point3;

/// The reference run's time step, s (issue 6).
const REFERENCE_DT_S: f64 = 0.00025;
/// "Equal accuracy": the CoG stays within this of each simulator's own dt = 0.25 ms
/// reference, m (issue 12).
const ACCURACY_M: f64 = 1e-5;
/// Foot share of the weight in the feed-forward (climb-sim's `FOOT_WEIGHT_SHARE`).
const FOOT_SHARE: f64 = climb_sim::controller::FOOT_WEIGHT_SHARE;
/// The (dt s, substeps, PGS iterations) rows: dt at the scenes' iteration count, then the
/// iteration count at the coarse steps where it decides the accuracy (pristine rapier's PGS
/// needs many; the patch's block solve of the multibody rows needs them only for contacts).
const CONFIGS: [(f64, usize, usize); 22] = [
    (0.001, 1, SOLVER_PGS_ITERATIONS),
    (0.002, 1, SOLVER_PGS_ITERATIONS),
    (0.004, 1, SOLVER_PGS_ITERATIONS),
    (0.005, 1, SOLVER_PGS_ITERATIONS),
    (0.008, 1, SOLVER_PGS_ITERATIONS),
    (0.01, 1, SOLVER_PGS_ITERATIONS),
    (0.02, 1, SOLVER_PGS_ITERATIONS),
    (0.04, 1, SOLVER_PGS_ITERATIONS),
    (0.005, 2, SOLVER_PGS_ITERATIONS),
    (0.01, 2, SOLVER_PGS_ITERATIONS),
    (0.005, 1, 32),
    (0.01, 1, 1),
    (0.01, 1, 2),
    (0.01, 1, 8),
    (0.01, 1, 32),
    (0.01, 1, 64),
    (0.02, 1, 1),
    (0.02, 1, 2),
    (0.02, 1, 64),
    (0.02, 1, 128),
    (0.04, 1, 1),
    (0.04, 1, 128),
];

/// The CoG is sampled this often, s (every dt of the table divides it).
const SAMPLE_S: f64 = 0.04;

/// CoG sampled every `SAMPLE_S` of simulated time, and the times.
fn run(
    model: &Model,
    scene: &Scene,
    setting: Setting,
    seconds: f64,
    profile: bool,
) -> (Vec<Point3<f64>>, Times, Option<StepProfile>) {
    let Setting {
        dt,
        substeps,
        iterations,
        pristine,
    } = setting;
    let mut scene = scene.clone();
    scene.simulation.dt_s = dt;
    scene.simulation.substeps = substeps;
    let world = climb_scene::World::from_scene(&scene);
    let robot = climb_robot::ClimbingRobot::new(model.clone()).expect("a climbing robot");
    let options = SimOptions {
        pgs_iterations: iterations,
        pristine_rapier: pristine,
        ..Default::default()
    };
    let sim_model = climb_sim::SimModel::new(&world, &robot, options)
        .expect("hang builds")
        .shared();
    let req = world.start_request(robot.model()).expect("hang start");
    let start = climb_robot::solve_start(&robot, &req).expect("hang start");
    let mut sim = Sim::new(sim_model, &start).expect("hang builds");
    if profile {
        sim.enable_profiling();
    }
    let steps = (seconds / dt).round() as usize;
    let per_sample = (SAMPLE_S / dt).round() as usize;
    assert!(
        per_sample >= 1 && (per_sample as f64 * dt - SAMPLE_S).abs() < 1e-9,
        "dt {dt} s must divide {SAMPLE_S} s"
    );
    let mut cog = vec![sim.state().cog];
    // The times include the 100 Hz state sampling (a few µs per sample).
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

/// One simulator setting.
#[derive(Debug, Clone, Copy)]
struct Setting {
    dt: f64,
    substeps: usize,
    iterations: usize,
    /// Pristine rapier3d 0.36.1's dense multibody algorithms instead of the patch's.
    pristine: bool,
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

/// One row of a simulator's table.
struct Row {
    label: String,
    cpu_ms_per_s: f64,
    /// The same setting on pristine rapier's algorithms (climb's rows only): CPU ms per
    /// simulated s and CoG deviation, m.
    pristine: Option<(f64, f64)>,
    dev_m: f64,
}

fn main() {
    // `profile`: only the scene's own setting, for `perf record`.
    let profile_only = std::env::args().any(|a| a == "profile");
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let seconds = args.first().copied().unwrap_or(2.0);
    let repeats = args.get(1).copied().unwrap_or(3.0) as usize;
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let scene = Scene::from_file(root.join("scenes/hang.toml")).expect("hang scene");
    let model = Model::from_urdf_file(scene.urdf_path(), &LoadOptions::default()).expect("robot");
    if profile_only {
        profile(&model, &scene, seconds);
        return;
    }
    let climb = table(&model, &scene, seconds, repeats);
    profile(&model, &scene, seconds);
    let mujoco = mujoco(&root, &model, &scene, seconds, repeats);
    last_line(&climb, mujoco.as_deref());
}

fn table(model: &Model, scene: &Scene, seconds: f64, repeats: usize) -> Vec<Row> {
    println!(
        "four-grip hang, {seconds} s simulated, median of {repeats} runs, one thread; patched: vendor/rapier3d, pristine: the same binary with SimOptions::pristine_rapier"
    );
    let reference_setting = Setting {
        dt: REFERENCE_DT_S,
        substeps: 1,
        iterations: SOLVER_PGS_ITERATIONS,
        pristine: false,
    };
    let (reference, ref_t, _) = run(model, scene, reference_setting, seconds, false);
    println!(
        "climb reference dt = {} ms, 1 substep, {SOLVER_PGS_ITERATIONS} PGS iterations, patched: {:.1} ms CPU per simulated s",
        REFERENCE_DT_S * 1000.0,
        1000.0 * ref_t.cpu_s.unwrap_or(ref_t.wall_s) / seconds
    );
    println!(
        "{:>6} {:>8} {:>9} {:>15} {:>12} {:>13} {:>8} {:>13} {:>19} {:>20}",
        "dt_ms",
        "substeps",
        "pgs_iters",
        "cpu_us_per_step",
        "cpu_ms_per_s",
        "pristine_ms_s",
        "speedup",
        "wall_ms_per_s",
        "max_cog_dev_ref_mm",
        "pristine_cog_dev_mm"
    );
    let mut rows = Vec::new();
    for (dt, sub, iters) in CONFIGS {
        let mut walls = Vec::new();
        let mut cpus = Vec::new();
        let mut pristine_cpus = Vec::new();
        let mut cog = Vec::new();
        let mut pristine_cog = Vec::new();
        for _ in 0..repeats {
            for pristine in [false, true] {
                let setting = Setting {
                    dt,
                    substeps: sub,
                    iterations: iters,
                    pristine,
                };
                let (c, t, _) = run(model, scene, setting, seconds, false);
                let cpu = t.cpu_s.unwrap_or(t.wall_s);
                if pristine {
                    pristine_cpus.push(cpu);
                    pristine_cog = c;
                } else {
                    walls.push(t.wall_s);
                    cpus.push(cpu);
                    cog = c;
                }
            }
        }
        let dev = max_dev(&cog, &reference);
        let pristine_dev = max_dev(&pristine_cog, &reference);
        let (w, c, pc) = (median(walls), median(cpus), median(pristine_cpus));
        let steps = seconds / dt;
        println!(
            "{:>6} {:>8} {:>9} {:>15.1} {:>12.2} {:>13.2} {:>7.2}x {:>13.1} {:>19.4} {:>20.4}",
            dt * 1000.0,
            sub,
            iters,
            1e6 * c / steps,
            1000.0 * c / seconds,
            1000.0 * pc / seconds,
            pc / c,
            1000.0 * w / seconds,
            dev * 1000.0,
            pristine_dev * 1000.0
        );
        rows.push(Row {
            label: format!(
                "dt {} ms, {sub} substep(s), {iters} PGS iterations",
                dt * 1000.0
            ),
            cpu_ms_per_s: 1000.0 * c / seconds,
            pristine: Some((1000.0 * pc / seconds, pristine_dev)),
            dev_m: dev,
        });
    }
    rows
}

/// Largest distance between two CoG traces sampled alike, m.
fn max_dev(a: &[Point3<f64>], b: &[Point3<f64>]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).norm())
        .fold(0.0, f64::max)
}

/// Where a step's time goes at the scene's own setting.
fn profile(model: &Model, scene: &Scene, seconds: f64) {
    let (dt, sub) = (scene.simulation.dt_s, scene.simulation.substeps);
    let setting = Setting {
        dt,
        substeps: sub,
        iterations: SOLVER_PGS_ITERATIONS,
        pristine: false,
    };
    let (_, _, p) = run(model, scene, setting, seconds, true);
    let p = p.expect("profiling on");
    let per = |x: f64| 1e6 * x / p.steps as f64;
    let step = per(p.control_s + p.physics_s + p.readout_s);
    println!(
        "profile at the scene's dt = {} ms, {} substep(s), {} steps (wall µs per step, share):",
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

/// The hang as `mujoco_hang.py` takes it (JSON): the robot as [`climb_sim::mujoco::model_json`]
/// writes it (URDF, initial root pose and joint angles, per joint the servo: gains, torque
/// limit, armature, damping), per joint its target with climb's gravity feed-forward folded in
/// (q* + τ_ff / kp), and the grips (engagement link, ring centre).
fn mujoco_input(model: &Model, scene: &Scene) -> serde_json::Value {
    let world = climb_scene::World::from_scene(scene);
    let robot = climb_robot::ClimbingRobot::new(model.clone()).expect("a climbing robot");
    let sim_model = climb_sim::SimModel::new(&world, &robot, Default::default())
        .expect("hang builds")
        .shared();
    let req = world.start_request(robot.model()).expect("hang start");
    let start = climb_robot::solve_start(&robot, &req).expect("hang start");
    let sim = Sim::new(sim_model.clone(), &start).expect("hang builds");
    let state = sim.state();
    let mut grips = Vec::new();
    let mut points = Vec::new();
    let mut weights = Vec::new();
    let mut comp_grips = Vec::new();
    for limb in climb_robot::Limb::ALL {
        let Some(hold) = scene.robot.start_holds.get(limb.name()) else {
            continue;
        };
        let centre = sim_model.holds[hold];
        grips.push(serde_json::json!({
            "limb": limb.name(),
            "link": climb_sim::mujoco::limb_link(&sim_model, limb),
            "world_m": [centre.x, centre.y, centre.z],
        }));
        points.push(centre);
        weights.push(if limb.is_upper() { 1.0 } else { FOOT_SHARE });
        comp_grips.push(robot.frame(limb));
    }
    let weight_force = model.total_mass() * nalgebra::Vector3::from(scene.simulation.gravity_m_s2);
    let forces = climb_sim::servo::distribute_weight(&points, &weights, &state.cog, &weight_force);
    let grips_ff: Vec<_> = comp_grips
        .iter()
        .zip(&forces)
        .map(|(l, f)| (*l, Point3::origin(), *f))
        .collect();
    let tau_ff = if scene.servos.gravity_compensation {
        climb_sim::servo::gravity_compensation(
            model,
            &state.world_from_links,
            &nalgebra::Vector3::from(scene.simulation.gravity_m_s2),
            &grips_ff,
        )
    } else {
        nalgebra::DVector::zeros(model.dof())
    };
    let mut input = climb_sim::mujoco::model_json(&sim_model, &scene.urdf_path(), &state);
    for (d, s) in sim_model.servos.iter().enumerate() {
        input["joints"][d]["target_rad"] =
            (state.setpoints[d] + tau_ff[d] / s.kp_nm_per_rad).into();
    }
    input["grips"] = grips.into();
    input
}

/// MuJoCo's rows, or `None` (with the reason printed) when it cannot run.
fn mujoco(
    root: &Path,
    model: &Model,
    scene: &Scene,
    seconds: f64,
    repeats: usize,
) -> Option<Vec<Row>> {
    let version = climb_sim::mujoco::python_mujoco_version()?;
    let script = root.join("crates/climb-sim/benches/mujoco_hang.py");
    let mut args: Vec<String> = [
        "--seconds",
        &seconds.to_string(),
        "--repeats",
        &repeats.to_string(),
        "--reference-dt",
        &REFERENCE_DT_S.to_string(),
        "--sample",
        &SAMPLE_S.to_string(),
        "--dt",
    ]
    .iter()
    .map(|a| a.to_string())
    .collect();
    args.extend(
        CONFIGS
            .iter()
            .filter(|c| c.1 == 1 && c.2 == SOLVER_PGS_ITERATIONS)
            .map(|c| c.0.to_string()),
    );
    let text = climb_sim::mujoco::run_script(
        "hang",
        &version,
        &script,
        &mujoco_input(model, scene),
        &args,
    )?;
    let mut rows = Vec::new();
    for line in text.lines() {
        println!("{line}");
        // Data rows: "dt_ms cpu_us_per_step cpu_ms_per_s max_cog_dev_mm".
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|x| x.parse::<f64>())
            .collect::<Result<_, _>>()
            .unwrap_or_default();
        if v.len() == 4 {
            rows.push(Row {
                label: format!("dt {} ms", v[0]),
                cpu_ms_per_s: v[2],
                pristine: None,
                dev_m: v[3] / 1000.0,
            });
        }
    }
    Some(rows)
}

/// The cheapest row within `ACCURACY_M` of its reference.
fn cheapest(rows: &[Row]) -> Option<&Row> {
    rows.iter()
        .filter(|r| r.dev_m <= ACCURACY_M)
        .min_by(|a, b| a.cpu_ms_per_s.total_cmp(&b.cpu_ms_per_s))
}

fn last_line(climb: &[Row], mujoco: Option<&[Row]>) {
    let acc = ACCURACY_M * 1000.0;
    let c = cheapest(climb);
    let pristine_rows: Vec<Row> = climb
        .iter()
        .filter_map(|r| {
            let (cpu, dev) = r.pristine?;
            Some(Row {
                label: r.label.clone(),
                cpu_ms_per_s: cpu,
                pristine: None,
                dev_m: dev,
            })
        })
        .collect();
    match (c, cheapest(&pristine_rows)) {
        (Some(c), Some(p)) => println!(
            "patched/pristine rapier at equal accuracy (each one's cheapest setting within {acc} mm): {:.2} ms / {:.2} ms CPU per simulated s = {:.2}x faster (patched {}; pristine {})",
            c.cpu_ms_per_s,
            p.cpu_ms_per_s,
            p.cpu_ms_per_s / c.cpu_ms_per_s,
            c.label,
            p.label
        ),
        _ => println!("patched/pristine: a simulator has no setting within {acc} mm"),
    }
    match (c, mujoco.and_then(cheapest)) {
        (Some(c), Some(m)) => println!(
            "climb/MuJoCo at equal accuracy (CoG <= {acc} mm of each one's dt 0.25 ms run): {:.2} ms / {:.2} ms CPU per simulated s = {:.1}x (climb {}; MuJoCo {})",
            c.cpu_ms_per_s,
            m.cpu_ms_per_s,
            c.cpu_ms_per_s / m.cpu_ms_per_s,
            c.label,
            m.label
        ),
        (Some(c), None) => println!(
            "climb at CoG <= {acc} mm: {:.2} ms CPU per simulated s ({}); no MuJoCo figure to compare",
            c.cpu_ms_per_s, c.label
        ),
        (None, _) => println!("climb: no setting in the table keeps the CoG within {acc} mm"),
    }
}
