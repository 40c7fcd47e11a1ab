//! Benchmark of the pegboard climb's simulation (issue 12): `scenes/pegboard_rhsa.toml` (the
//! board planned by the dissertation's RHSA, 38.6 simulated s; the shipped §6.6 climb of
//! `scenes/pegboard.toml` lasts twice as long) is planned
//! once (as `climb run` plans it; not timed), then its trajectory is replayed from the plan's
//! start per (dt, PGS iterations) on one thread: CPU ms per simulated second (thread CPU
//! time, median of `REPEATS`), the largest CoG deviation from a replay at dt = 0.25 ms and from
//! the golden trace `tests/golden/cog/pegboard_rhsa.csv` (the CoG regression test's 0.1 mm), and
//! whether the replay still climbs (grips made, missed, falls). Rows on pristine rapier3d's
//! algorithms (`SimOptions::pristine_rapier`) give the patch's gain on the same run. Asserts
//! nothing; the recovery re-planning of `climb run` is not part of a replay (the golden's run
//! needs none).
//!
//! `cargo bench -p climb-cli --bench pegboard [-- REPEATS]` (default 1; the climb lasts ~39
//! simulated seconds, the reference about a minute of CPU).

use std::path::PathBuf;

use climb_report::CogTrace;
use climb_scene::World;
use climb_sim::engine::SOLVER_PGS_ITERATIONS;
use climb_sim::{RunOptions, SimEventKind, SimModel, SimOptions};

/// The reference replay's time step, s (the hang benchmark's).
const REFERENCE_DT_S: f64 = 0.00025;
/// The (dt s, PGS iterations, pristine rapier) rows: the scene's setting, coarser steps, and
/// pristine rapier at the scene's setting.
const CONFIGS: [(f64, usize, bool); 7] = [
    (0.005, SOLVER_PGS_ITERATIONS, false),
    (0.005, SOLVER_PGS_ITERATIONS, true),
    (0.005, 4, false),
    (0.01, SOLVER_PGS_ITERATIONS, false),
    (0.01, SOLVER_PGS_ITERATIONS, true),
    (0.02, SOLVER_PGS_ITERATIONS, false),
    (0.02, SOLVER_PGS_ITERATIONS, true),
];

fn cpu_time_s() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// One replay: its CoG trace, CPU seconds, simulated seconds, and what happened.
struct Replay {
    cog: CogTrace,
    cpu_s: f64,
    sim_s: f64,
    grips: usize,
    missed: usize,
    fell: bool,
}

fn replay(
    world: &World,
    robot: &climb_robot::ClimbingRobot,
    plan: &climb_plan::Plan,
    dt: f64,
    iterations: usize,
    pristine: bool,
) -> Replay {
    let mut world = world.clone();
    world.sim.dt_s = dt;
    let options = SimOptions {
        pgs_iterations: iterations,
        pristine_rapier: pristine,
        ..Default::default()
    };
    let model = SimModel::new(&world, robot, options)
        .expect("pegboard simulation model")
        .shared();
    let run_options = RunOptions {
        duration_s: None,
        default_duration_s: world.sim.duration_s,
        trace_rate_hz: world.outputs.trace_rate_hz,
        cancel: None,
    };
    let t0 = std::time::Instant::now();
    let cpu0 = cpu_time_s();
    let out = climb_sim::run(
        &model,
        &plan.start,
        Some(&plan.trajectory),
        &run_options,
        &world.name,
        &mut |_, _| {},
    )
    .expect("the pegboard replay runs");
    let cpu_s = cpu_time_s()
        .zip(cpu0)
        .map(|(b, a)| b - a)
        .unwrap_or_else(|| t0.elapsed().as_secs_f64());
    let count = |k: SimEventKind| out.events.iter().filter(|e| e.kind == k).count();
    Replay {
        cog: CogTrace {
            t_s: out.samples.iter().map(|s| s.t_s).collect(),
            cog_m: out.samples.iter().map(|s| s.cog.coords.into()).collect(),
        },
        cpu_s,
        sim_s: out.summary.sim_time_s,
        grips: count(SimEventKind::Grip),
        missed: count(SimEventKind::GripMissed),
        fell: count(SimEventKind::Fall) > 0,
    }
}

/// Largest distance between `a` and `b` at `b`'s times, each matched to `a`'s nearest sample
/// within 1 ms (a time of `b` without one, such as a run's last, off-grid sample, is left out),
/// m; `None` when fewer than 90 % of `b`'s times match (the runs ended apart).
fn deviation(a: &CogTrace, b: &CogTrace) -> Option<f64> {
    let mut worst: f64 = 0.0;
    let mut matched = 0;
    for (t, q) in b.t_s.iter().zip(&b.cog_m) {
        let i = a.t_s.partition_point(|x| *x < t - 1e-3);
        let Some(ta) = a.t_s.get(i) else { continue };
        if (ta - t).abs() > 1e-3 {
            continue;
        }
        let p = a.cog_m[i];
        let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
        worst = worst.max(d);
        matched += 1;
    }
    (matched * 10 >= b.t_s.len() * 9).then_some(worst)
}

fn mm(d: Option<f64>) -> String {
    d.map_or("ends apart".into(), |d| format!("{:.4}", d * 1000.0))
}

fn main() {
    let repeats = std::env::args()
        .skip(1)
        .find_map(|a| a.parse::<usize>().ok())
        .unwrap_or(1)
        .max(1);
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let world = World::from_file(root.join("scenes/pegboard_rhsa.toml")).expect("pegboard scene");
    let robot = climb_pipeline::load_robot(&world).expect("robot");
    let seen = if world.planning.holds_from == climb_scene::HoldsSource::Kinect {
        world.with_holds(climb_pipeline::kinect_holds(&world).expect("kinect holds"))
    } else {
        world.believed()
    };
    let plan = climb_plan::plan(&seen, &robot, world.planning.equilibrium)
        .expect("planning runs")
        .expect("the pegboard has a plan");
    let golden = CogTrace::read_csv(&root.join("tests/golden/cog/pegboard_rhsa.csv"))
        .expect("tests/golden/cog/pegboard_rhsa.csv");
    println!(
        "pegboard climb replay (planned once, not timed), median of {repeats} runs, one thread; scene dt {} ms",
        world.sim.dt_s * 1000.0
    );
    let reference = replay(
        &world,
        &robot,
        &plan,
        REFERENCE_DT_S,
        SOLVER_PGS_ITERATIONS,
        false,
    );
    println!(
        "reference dt = {} ms, {SOLVER_PGS_ITERATIONS} PGS iterations, patched: {:.1} s simulated, {:.1} ms CPU per simulated s, golden deviation {} mm",
        REFERENCE_DT_S * 1000.0,
        reference.sim_s,
        1000.0 * reference.cpu_s / reference.sim_s,
        mm(deviation(&reference.cog, &golden))
    );
    println!(
        "{:>6} {:>9} {:>9} {:>12} {:>11} {:>16} {:>19} {:>6} {:>7} {:>5}",
        "dt_ms",
        "pgs_iters",
        "rapier",
        "cpu_ms_per_s",
        "simulated_s",
        "cog_dev_ref_mm",
        "cog_dev_golden_mm",
        "grips",
        "missed",
        "fell"
    );
    for (dt, iterations, pristine) in CONFIGS {
        let mut runs: Vec<Replay> = (0..repeats)
            .map(|_| replay(&world, &robot, &plan, dt, iterations, pristine))
            .collect();
        runs.sort_by(|a, b| (a.cpu_s / a.sim_s).total_cmp(&(b.cpu_s / b.sim_s)));
        let r = &runs[runs.len() / 2];
        println!(
            "{:>6} {:>9} {:>9} {:>12.2} {:>11.2} {:>16} {:>19} {:>6} {:>7} {:>5}",
            dt * 1000.0,
            iterations,
            if pristine { "pristine" } else { "patched" },
            1000.0 * r.cpu_s / r.sim_s,
            r.sim_s,
            mm(deviation(&r.cog, &reference.cog)),
            mm(deviation(&r.cog, &golden)),
            r.grips,
            r.missed,
            r.fell
        );
    }
}
