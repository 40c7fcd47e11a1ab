//! Benchmark of the pegboard climb's simulation (issue 12): `scenes/pegboard_rhsa.toml` (the
//! board planned by the dissertation's RHSA, 38.6 simulated s; the shipped §6.6 climb of
//! `scenes/pegboard.toml` lasts twice as long) is planned
//! once (as `climb run` plans it; not timed), then its trajectory is replayed from the plan's
//! start per (dt, PGS iterations) on one thread: CPU ms per simulated second (thread CPU
//! time, median of `REPEATS`), the largest CoG deviation from a replay at dt = 0.25 ms and from
//! the golden trace `tests/golden/cog/pegboard_rhsa.csv` (the CoG regression test's 0.1 mm), and
//! whether the replay still climbs (grips made, missed, falls). Rows on pristine rapier3d's
//! algorithms (`SimOptions::pristine_rapier`) give the patch's gain on the same run; rows with
//! `simulation.servo_integration = "trapezoidal"` are measured against their own dt = 0.25 ms
//! run (the bench prints how far the two references lie apart). The
//! recovery re-planning of `climb run` is not part of a replay (the golden's run needs none).
//!
//! Then, when the Python package `mujoco` is importable, the same climb open-loop in MuJoCo
//! (`mujoco_climb.py` beside this file): the replay at the scene's dt is logged
//! ([`climb_sim::Sim::enable_command_log`]) and exported as JSON — the robot
//! ([`climb_sim::mujoco::model_json`], as the hang bench exports it), per step of 5 ms every
//! joint's position target with climb's gravity compensation folded in (q* + τ_ff / kp) and
//! its velocity target (the speed feed-forward), the grip events (time, limb, engage with the
//! anchor where climb's limb frame was / release or break) and climb's CoG trace. MuJoCo
//! replays that series at each of its dts, holding each 5 ms sample (zero-order hold, as
//! climb's servo holds a command over its step), and the bench prints its rows beside climb's.
//! What differs from climb's closed loop: the feed-forward is climb's, computed from climb's
//! state, not MuJoCo's; the setpoints and events are those of climb's 5 ms run at every MuJoCo
//! dt (climb's own coarse rows re-sample the trajectory and move their events to their step);
//! the torque–speed clamp is applied from MuJoCo's own joint speeds once per 5 ms sample;
//! grips never break by force in MuJoCo (climb's breaks, if any, are replayed as releases).
//! climb's replay touches the board with a link now and then (the bench prints when), so
//! MuJoCo runs twice: contacts off, and on with climb's contacts
//! ([`climb_sim::mujoco::contacts_json`]: its links' collision boxes against the board,
//! friction 0.5; MuJoCo's soft contact model, not rapier's). The last line: climb/MuJoCo CPU
//! ms per simulated second, each at its cheapest setting whose CoG stays within `ACCURACY_M`
//! (0.1 mm) of its own dt = 0.25 ms run (and on the wall), MuJoCo with contacts on (the
//! contacts-off ratio beside it). The ratio it leads with is timed head to head: the two
//! cheapest settings run again, one climb replay then one MuJoCo replay per round
//! (`HEAD_TO_HEAD_ROUNDS`, or `REPEATS` if more), and the median of the rounds' ratios is
//! quoted, since the machine's speed drifts between the minutes the tables take; the tables'
//! ratio stands beside it. Asserts nothing.
//!
//! `cargo bench -p climb-cli --bench pegboard [-- REPEATS]` (default 1; the climb lasts ~39
//! simulated seconds, the reference about a minute of CPU); `CLIMB_BENCH_KEEP=1` keeps the
//! JSON handed to `mujoco_climb.py` (in the temp folder).

use std::path::{Path, PathBuf};

use climb_report::CogTrace;
use climb_scene::{ServoIntegration, World};
use climb_sim::engine::SOLVER_PGS_ITERATIONS;
use climb_sim::{LoggedStep, Replayer, RunOptions, RunRecord, SimEventKind, SimModel, SimOptions};
use serde_json::json;

/// The reference replay's time step, s (the hang benchmark's).
const REFERENCE_DT_S: f64 = 0.00025;
/// "Equal accuracy" on the climb: the CoG stays within this of each simulator's own
/// dt = 0.25 ms run, m (issue 12: 0.1 mm for the pegboard climb, the CoG goldens' tolerance).
const ACCURACY_M: f64 = 1e-4;
/// MuJoCo's time steps, s (beside its dt = 0.25 ms reference).
const MUJOCO_DTS: [f64; 11] = [
    STEP_5_10, STEP_5_8, STEP_5_7, STEP_5_6, 0.001, 0.002, 0.0025, 0.005, 0.01, 0.02, 0.04,
];
/// Steps of 5/k ms between 0.5 and 1 ms, shared by both simulators' tables, where the climb
/// crosses the 0.1 mm line: each divides MuJoCo's 5 ms command sample and 40 ms CoG sample and
/// climb's 10 ms trace sample, so both compare their CoG at the same times at every step.
const STEP_5_10: f64 = 0.005 / 10.0;
const STEP_5_8: f64 = 0.005 / 8.0;
const STEP_5_7: f64 = 0.005 / 7.0;
const STEP_5_6: f64 = 0.005 / 6.0;
/// Steps of 5/k ms between 1 and 2.5 ms for the trapezoidal rows, whose error crosses the
/// 0.1 mm line there (each divides climb's 10 ms trace sample).
const STEP_5_4: f64 = 0.005 / 4.0;
const STEP_5_3: f64 = 0.005 / 3.0;
/// The CoG is compared every this often in MuJoCo's rows, s (every MuJoCo dt divides it).
const MUJOCO_SAMPLE_S: f64 = 0.04;
/// Backward Euler (rapier's implicit motor, the scenes' default) and the trapezoidal servo
/// force (`simulation.servo_integration`).
const BE: ServoIntegration = ServoIntegration::BackwardEuler;
const TRAPEZOIDAL: ServoIntegration = ServoIntegration::Trapezoidal;
/// The (dt s, PGS iterations, pristine rapier, servo integration) rows: the scene's setting,
/// finer and coarser steps, pristine rapier at the scene's setting, and the trapezoidal servo
/// force (compared with its own dt = 0.25 ms run).
const CONFIGS: [(f64, usize, bool, ServoIntegration); 23] = [
    (STEP_5_10, SOLVER_PGS_ITERATIONS, false, BE),
    (STEP_5_8, SOLVER_PGS_ITERATIONS, false, BE),
    (STEP_5_7, SOLVER_PGS_ITERATIONS, false, BE),
    (STEP_5_6, SOLVER_PGS_ITERATIONS, false, BE),
    (0.001, SOLVER_PGS_ITERATIONS, false, BE),
    (0.002, SOLVER_PGS_ITERATIONS, false, BE),
    (0.005, SOLVER_PGS_ITERATIONS, false, BE),
    (0.005, SOLVER_PGS_ITERATIONS, true, BE),
    (0.005, 4, false, BE),
    (0.01, SOLVER_PGS_ITERATIONS, false, BE),
    (0.01, SOLVER_PGS_ITERATIONS, true, BE),
    (0.02, SOLVER_PGS_ITERATIONS, false, BE),
    (0.02, SOLVER_PGS_ITERATIONS, true, BE),
    (STEP_5_10, SOLVER_PGS_ITERATIONS, false, TRAPEZOIDAL),
    (STEP_5_8, SOLVER_PGS_ITERATIONS, false, TRAPEZOIDAL),
    (STEP_5_7, SOLVER_PGS_ITERATIONS, false, TRAPEZOIDAL),
    (STEP_5_6, SOLVER_PGS_ITERATIONS, false, TRAPEZOIDAL),
    (0.001, SOLVER_PGS_ITERATIONS, false, TRAPEZOIDAL),
    (STEP_5_4, SOLVER_PGS_ITERATIONS, false, TRAPEZOIDAL),
    (STEP_5_3, SOLVER_PGS_ITERATIONS, false, TRAPEZOIDAL),
    (0.002, SOLVER_PGS_ITERATIONS, false, TRAPEZOIDAL),
    (0.0025, SOLVER_PGS_ITERATIONS, false, TRAPEZOIDAL),
    (0.005, SOLVER_PGS_ITERATIONS, false, TRAPEZOIDAL),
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
    integration: ServoIntegration,
) -> Replay {
    let mut world = world.clone();
    world.sim.servo_integration = integration;
    replay_logged(&world, robot, plan, dt, iterations, pristine, false).0
}

/// [`replay`], and with `log` every step's servo commands, the run's record and its model
/// (for the MuJoCo export; the log's time is counted in the CPU time).
fn replay_logged(
    world: &World,
    robot: &climb_robot::ClimbingRobot,
    plan: &climb_plan::Plan,
    dt: f64,
    iterations: usize,
    pristine: bool,
    log: bool,
) -> (Replay, Vec<LoggedStep>, RunRecord, std::sync::Arc<SimModel>) {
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
    let trajectory = climb_scene::trajectory::Resolved::in_model_order(plan.trajectory.clone());
    let t0 = std::time::Instant::now();
    let cpu0 = cpu_time_s();
    let mut replayer = Replayer::new(
        &model,
        &plan.start,
        Some(&trajectory),
        &run_options,
        &world.name,
    )
    .expect("the pegboard replay starts");
    if log {
        replayer.enable_command_log();
    }
    replayer
        .advance(false, &mut |_, _| {})
        .expect("the pegboard replay runs");
    let steps = replayer.take_command_log();
    let out = replayer.finish();
    let cpu_s = cpu_time_s()
        .zip(cpu0)
        .map(|(b, a)| b - a)
        .unwrap_or_else(|| t0.elapsed().as_secs_f64());
    let count = |k: SimEventKind| out.events.iter().filter(|e| e.kind == k).count();
    let r = Replay {
        cog: CogTrace {
            t_s: out.samples.iter().map(|s| s.t_s).collect(),
            cog_m: out.samples.iter().map(|s| s.cog.coords.into()).collect(),
        },
        cpu_s,
        sim_s: out.summary.sim_time_s,
        grips: count(SimEventKind::Grip),
        missed: count(SimEventKind::GripMissed),
        fell: count(SimEventKind::Fall) > 0,
    };
    (r, steps, out, model)
}

/// Two samples are at the same time within this, s (trace times are whole nanoseconds).
const SAME_TIME_S: f64 = 1e-7;
/// A comparison needs this fraction of `b`'s samples to have one of `a` at the same time: a
/// step that does not divide the trace's 10 ms period samples off the grid (dt = 0.75 ms lands
/// on it every third sample), and runs that ended apart share few times.
const MIN_MATCHED_FRACTION: f64 = 0.25;

/// Largest distance between `a` and `b` at the times they share (a sample of `b` taken off
/// `a`'s grid is left out: comparing samples up to a step apart would add the CoG's motion
/// over that time), m; `None` when they share fewer than [`MIN_MATCHED_FRACTION`] of `b`'s
/// times (the runs ended apart).
fn deviation(a: &CogTrace, b: &CogTrace) -> Option<f64> {
    let mut worst: f64 = 0.0;
    let mut matched = 0;
    for (t, q) in b.t_s.iter().zip(&b.cog_m) {
        let i = a.t_s.partition_point(|x| *x < t - SAME_TIME_S);
        let Some(ta) = a.t_s.get(i) else { continue };
        if (ta - t).abs() > SAME_TIME_S {
            continue;
        }
        let p = a.cog_m[i];
        let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
        worst = worst.max(d);
        matched += 1;
    }
    (matched as f64 >= MIN_MATCHED_FRACTION * b.t_s.len() as f64).then_some(worst)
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
    // Each servo integration's own fine run: a row's accuracy is its distance from the run of
    // the same scheme at dt = 0.25 ms (both converge to the same motion; the bench prints how
    // far apart the two references are).
    let references: Vec<(ServoIntegration, Replay)> = [BE, TRAPEZOIDAL]
        .into_iter()
        .map(|integration| {
            let r = replay(
                &world,
                &robot,
                &plan,
                REFERENCE_DT_S,
                SOLVER_PGS_ITERATIONS,
                false,
                integration,
            );
            println!(
                "reference dt = {} ms, {SOLVER_PGS_ITERATIONS} PGS iterations, patched, servo {}: {:.1} s simulated, {:.1} ms CPU per simulated s, golden deviation {} mm",
                REFERENCE_DT_S * 1000.0,
                servo_name(integration),
                r.sim_s,
                1000.0 * r.cpu_s / r.sim_s,
                mm(deviation(&r.cog, &golden))
            );
            (integration, r)
        })
        .collect();
    println!(
        "the two references: {} mm apart",
        mm(deviation(&references[0].1.cog, &references[1].1.cog))
    );
    println!(
        "{:>6} {:>9} {:>9} {:>14} {:>12} {:>11} {:>16} {:>19} {:>6} {:>7} {:>5}",
        "dt_ms",
        "pgs_iters",
        "rapier",
        "servo",
        "cpu_ms_per_s",
        "simulated_s",
        "cog_dev_ref_mm",
        "cog_dev_golden_mm",
        "grips",
        "missed",
        "fell"
    );
    let mut rows = Vec::new();
    for (dt, iterations, pristine, integration) in CONFIGS {
        let mut runs: Vec<Replay> = (0..repeats)
            .map(|_| replay(&world, &robot, &plan, dt, iterations, pristine, integration))
            .collect();
        runs.sort_by(|a, b| (a.cpu_s / a.sim_s).total_cmp(&(b.cpu_s / b.sim_s)));
        let r = &runs[runs.len() / 2];
        let reference = &references
            .iter()
            .find(|(i, _)| *i == integration)
            .expect("a reference per integration")
            .1;
        println!(
            "{:>6} {:>9} {:>9} {:>14} {:>12.2} {:>11.2} {:>16} {:>19} {:>6} {:>7} {:>5}",
            ms(dt),
            iterations,
            if pristine { "pristine" } else { "patched" },
            servo_name(integration),
            1000.0 * r.cpu_s / r.sim_s,
            r.sim_s,
            mm(deviation(&r.cog, &reference.cog)),
            mm(deviation(&r.cog, &golden)),
            r.grips,
            r.missed,
            r.fell
        );
        if !pristine {
            rows.push(Row {
                label: format!(
                    "dt {} ms, {iterations} PGS iterations, {} servo force",
                    ms(dt),
                    servo_name(integration)
                ),
                setting: Setting::Climb {
                    dt,
                    iterations,
                    integration,
                },
                cpu_ms_per_s: 1000.0 * r.cpu_s / r.sim_s,
                dev_m: deviation(&r.cog, &reference.cog).filter(|_| !r.fell),
            });
        }
    }
    let mujoco = mujoco(&root, &world, &robot, &plan, repeats);
    let paired = mujoco.as_ref().and_then(|m| {
        head_to_head(
            &world,
            &robot,
            &plan,
            cheapest(&rows)?,
            cheapest_mujoco(&m.rows, true)?,
            m,
            repeats.max(HEAD_TO_HEAD_ROUNDS),
        )
    });
    last_line(&rows, mujoco.as_ref().map(|m| &m.rows[..]), paired);
}

/// A step in ms, to the µs (0.714 for 5/7 ms).
fn ms(dt: f64) -> String {
    format!("{}", (dt * 1e6).round() / 1e3)
}

fn servo_name(integration: ServoIntegration) -> &'static str {
    match integration {
        ServoIntegration::BackwardEuler => "backward_euler",
        ServoIntegration::Trapezoidal => "trapezoidal",
    }
}

/// One row of a simulator's table, for the last line.
#[derive(Clone)]
struct Row {
    label: String,
    /// What to run again for the head-to-head timing.
    setting: Setting,
    cpu_ms_per_s: f64,
    /// CoG deviation from the simulator's own dt = 0.25 ms run, m (`None`: the runs ended apart,
    /// or the robot fell / left the wall).
    dev_m: Option<f64>,
}

/// A row's simulator and setting.
#[derive(Clone, Copy)]
enum Setting {
    Climb {
        dt: f64,
        iterations: usize,
        integration: ServoIntegration,
    },
    Mujoco {
        dt: f64,
        contacts: bool,
    },
}

/// What the head-to-head timing needs to run MuJoCo again: the script, its input and version.
struct MujocoSide {
    rows: Vec<Row>,
    script: PathBuf,
    input: serde_json::Value,
    version: String,
}

/// The climb as `mujoco_climb.py` takes it (JSON), from a replay at the scene's dt logged step
/// by step: the robot at the replay's start ([`climb_sim::mujoco::model_json`]), the control
/// period, per step every joint's position target (the gravity compensation folded in) and
/// velocity target, the grip events (engage: anchor where climb's limb frame was when it
/// engaged; release: commanded or broken), climb's CoG trace and the spans during which a link
/// touched the wall.
fn mujoco_input(
    world: &World,
    model: &SimModel,
    steps: &[LoggedStep],
    out: &RunRecord,
) -> serde_json::Value {
    let dt = model.dt_s;
    let mut input = climb_sim::mujoco::model_json(model, &world.urdf_path, &out.samples[0]);
    let series = |f: fn(&climb_sim::MotorCommand) -> f64| -> Vec<Vec<f64>> {
        steps
            .iter()
            .map(|s| s.commands.iter().map(f).collect())
            .collect()
    };
    let mut events = Vec::new();
    for e in &out.events {
        let Some(limb) = e.limb else { continue };
        let kind = match e.kind {
            SimEventKind::Grip => "engage",
            SimEventKind::Release | SimEventKind::Break => "release",
            _ => continue,
        };
        let mut ev = json!({
            "t_s": e.t_s,
            "limb": limb.name(),
            "kind": kind,
            "link": climb_sim::mujoco::limb_link(model, limb),
        });
        if e.kind == SimEventKind::Grip {
            // The grip was made before the step starting at t_s; its anchor is the limb frame
            // then.
            let i = (e.t_s / dt).round() as usize;
            let Some(s) = steps.get(i) else { continue };
            assert!((s.t_s - e.t_s).abs() < 1e-9, "the log is step by step");
            let p = s.limb_points[limb.index()];
            ev["world_m"] = json!([p.x, p.y, p.z]);
        }
        events.push(ev);
    }
    let cog: Vec<[f64; 4]> = out
        .samples
        .iter()
        .map(|s| [s.t_s, s.cog.x, s.cog.y, s.cog.z])
        .collect();
    input["control_dt_s"] = dt.into();
    input["position_rad"] = series(|c| c.position_rad).into();
    input["velocity_rad_s"] = series(|c| c.velocity_rad_s).into();
    input["events"] = events.into();
    input["climb_cog"] = json!(cog);
    input["climb_fell"] = out.summary.fell.into();
    input["capture_radius_m"] = model.contact.capture_radius_m.into();
    input["contact_spans_s"] = json!(contact_intervals(steps, dt));
    input["contacts"] = climb_sim::mujoco::contacts_json(model);
    input
}

/// The time spans of the logged steps during which a link touched the wall, s.
fn contact_intervals(steps: &[LoggedStep], dt: f64) -> Vec<(f64, f64)> {
    let mut spans: Vec<(f64, f64)> = Vec::new();
    for s in steps.iter().filter(|s| s.contact_pairs > 0) {
        match spans.last_mut() {
            Some(last) if s.t_s - last.1 < 0.5 * dt => last.1 = s.t_s + dt,
            _ => spans.push((s.t_s, s.t_s + dt)),
        }
    }
    spans
}

/// MuJoCo's rows, or `None` (with the reason printed) when it cannot run.
fn mujoco(
    root: &Path,
    world: &World,
    robot: &climb_robot::ClimbingRobot,
    plan: &climb_plan::Plan,
    repeats: usize,
) -> Option<MujocoSide> {
    let version = climb_sim::mujoco::python_mujoco_version()?;
    let dt = world.sim.dt_s;
    let (_, steps, out, model) =
        replay_logged(world, robot, plan, dt, SOLVER_PGS_ITERATIONS, false, true);
    let contact_steps = steps.iter().filter(|s| s.contact_pairs > 0).count();
    let touching = contact_intervals(&steps, dt);
    let spans: Vec<String> = touching
        .iter()
        .map(|(a, b)| format!("{a:.2}–{b:.2}"))
        .collect();
    println!(
        "mujoco {version}: replays climb's logged dt = {} ms run open-loop ({} steps; in climb {contact_steps} of them had a link touching the board, at most {} pairs, in {} spans, s: {})",
        dt * 1000.0,
        steps.len(),
        steps.iter().map(|s| s.contact_pairs).max().unwrap_or(0),
        touching.len(),
        spans.join(", ")
    );
    let script = root.join("crates/climb-cli/benches/mujoco_climb.py");
    let mut args: Vec<String> = [
        "--repeats",
        &repeats.to_string(),
        "--reference-dt",
        &REFERENCE_DT_S.to_string(),
        "--sample",
        &MUJOCO_SAMPLE_S.to_string(),
        "--contacts",
        "off",
        "on",
        "--dt",
    ]
    .iter()
    .map(|a| a.to_string())
    .collect();
    args.extend(MUJOCO_DTS.iter().map(|d| d.to_string()));
    let input = mujoco_input(world, &model, &steps, &out);
    let text = climb_sim::mujoco::run_script("pegboard", &version, &script, &input, &args)?;
    let mut rows = Vec::new();
    for line in text.lines() {
        println!("{line}");
        // Data rows: "dt_ms cpu_us_per_step cpu_ms_per_s cog_dev_ref_mm cog_dev_climb_mm
        // final_dz_climb_mm max_engage_gap_mm max_grip_gap_mm on_wall contacts" (see the
        // script); a replay that left the wall has no accuracy.
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|x| x.parse::<f64>())
            .collect::<Result<_, _>>()
            .unwrap_or_default();
        if v.len() == 10 {
            rows.push(Row {
                label: format!(
                    "dt {} ms, contacts {}",
                    v[0],
                    if v[9] == 1.0 { "on" } else { "off" }
                ),
                setting: Setting::Mujoco {
                    dt: v[0] / 1000.0,
                    contacts: v[9] == 1.0,
                },
                cpu_ms_per_s: v[2],
                dev_m: (v[8] == 1.0).then_some(v[3] / 1000.0),
            });
        }
    }
    Some(MujocoSide {
        rows,
        script,
        input,
        version,
    })
}

/// The cheapest row within `ACCURACY_M` of its reference.
fn cheapest(rows: &[Row]) -> Option<&Row> {
    rows.iter()
        .filter(|r| r.dev_m.is_some_and(|d| d <= ACCURACY_M))
        .min_by(|a, b| a.cpu_ms_per_s.total_cmp(&b.cpu_ms_per_s))
}

/// MuJoCo's rows with contacts on (or off), for the cheapest within `ACCURACY_M`.
fn mujoco_rows(rows: &[Row], contacts: bool) -> Vec<Row> {
    rows.iter()
        .filter(|r| matches!(r.setting, Setting::Mujoco { contacts: c, .. } if c == contacts))
        .cloned()
        .collect()
}

fn cheapest_mujoco(rows: &[Row], contacts: bool) -> Option<Row> {
    cheapest(&mujoco_rows(rows, contacts)).cloned()
}

/// The paired timing of the two cheapest settings (climb's, MuJoCo's with contacts on):
/// per round, one climb replay and then one MuJoCo replay, back to back.
struct Paired {
    rounds: usize,
    climb_ms: f64,
    mujoco_ms: f64,
    /// Median over the rounds of climb/MuJoCo within a round.
    ratio: f64,
}

/// Rounds of the head-to-head timing at least (more when `REPEATS` asks for more). The
/// machine's speed drifts by up to 1.7× between minutes, and the tables time MuJoCo minutes
/// after climb; a round times both within seconds of each other, so each round's ratio sees
/// one machine speed.
const HEAD_TO_HEAD_ROUNDS: usize = 5;

fn head_to_head(
    world: &World,
    robot: &climb_robot::ClimbingRobot,
    plan: &climb_plan::Plan,
    climb: &Row,
    mujoco: Row,
    side: &MujocoSide,
    rounds: usize,
) -> Option<Paired> {
    let Setting::Climb {
        dt,
        iterations,
        integration,
    } = climb.setting
    else {
        return None;
    };
    let Setting::Mujoco {
        dt: mujoco_dt,
        contacts,
    } = mujoco.setting
    else {
        return None;
    };
    let args: Vec<String> = [
        "--time-only".to_string(),
        "--sample".into(),
        MUJOCO_SAMPLE_S.to_string(),
        "--contacts".into(),
        (if contacts { "on" } else { "off" }).into(),
        "--dt".into(),
        mujoco_dt.to_string(),
    ]
    .into();
    let (mut climb_ms, mut mujoco_ms, mut ratios) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..rounds {
        let r = replay(world, robot, plan, dt, iterations, false, integration);
        let c = 1000.0 * r.cpu_s / r.sim_s;
        let text = climb_sim::mujoco::run_script(
            "pegboard-paired",
            &side.version,
            &side.script,
            &side.input,
            &args,
        )?;
        let m = text.lines().find_map(|l| {
            let v: Vec<&str> = l.split_whitespace().collect();
            match v[..] {
                ["time", _, _, ms] => ms.parse::<f64>().ok(),
                _ => None,
            }
        })?;
        println!(
            "head-to-head: climb {c:.2} ms, MuJoCo {m:.2} ms CPU per simulated s: {:.2}x",
            c / m
        );
        climb_ms.push(c);
        mujoco_ms.push(m);
        ratios.push(c / m);
    }
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    Some(Paired {
        rounds,
        climb_ms: median(climb_ms),
        mujoco_ms: median(mujoco_ms),
        ratio: median(ratios),
    })
}

/// The last line: climb against MuJoCo with contacts on (climb's replay touches the board),
/// timed head to head when both ran, the tables' figures and the contacts-off ratio beside it.
fn last_line(climb: &[Row], mujoco: Option<&[Row]>, paired: Option<Paired>) {
    let acc = ACCURACY_M * 1000.0;
    let rows = mujoco.unwrap_or_default();
    let (on, off) = (mujoco_rows(rows, true), mujoco_rows(rows, false));
    let m = cheapest(&on);
    match (cheapest(climb), m) {
        (Some(c), Some(m)) => {
            let tables = format!(
                "{:.2} ms / {:.2} ms = {:.1}x in the tables{}",
                c.cpu_ms_per_s,
                m.cpu_ms_per_s,
                c.cpu_ms_per_s / m.cpu_ms_per_s,
                cheapest(&off).map_or(String::new(), |o| format!(
                    "; MuJoCo with contacts off {:.2} ms at {} = {:.1}x",
                    o.cpu_ms_per_s,
                    o.label,
                    c.cpu_ms_per_s / o.cpu_ms_per_s
                ))
            );
            match paired {
                Some(p) => println!(
                    "climb/MuJoCo on the pegboard climb at equal accuracy (CoG <= {acc} mm of each one's dt 0.25 ms run): {:.1}x, the median of {} head-to-head rounds (medians {:.2} ms / {:.2} ms CPU per simulated s; climb {}; MuJoCo {}, open-loop replay of climb's commands; {tables})",
                    p.ratio, p.rounds, p.climb_ms, p.mujoco_ms, c.label, m.label
                ),
                None => println!(
                    "climb/MuJoCo on the pegboard climb at equal accuracy (CoG <= {acc} mm of each one's dt 0.25 ms run): {:.1}x (climb {}; MuJoCo {}, open-loop replay of climb's commands; {tables}; no head-to-head timing)",
                    c.cpu_ms_per_s / m.cpu_ms_per_s,
                    c.label,
                    m.label
                ),
            }
        }
        (Some(c), None) => println!(
            "climb at CoG <= {acc} mm: {:.2} ms CPU per simulated s ({}); {}",
            c.cpu_ms_per_s,
            c.label,
            if mujoco.is_some() {
                "MuJoCo has no tested dt within it: no ratio"
            } else {
                "no MuJoCo figure to compare"
            }
        ),
        (None, Some(m)) => println!(
            "no climb/MuJoCo ratio: no tested climb setting keeps the CoG within {acc} mm of its dt 0.25 ms run (MuJoCo does at {:.2} ms CPU per simulated s, {})",
            m.cpu_ms_per_s, m.label
        ),
        (None, None) => println!(
            "no climb/MuJoCo ratio: neither simulator keeps the CoG within {acc} mm of its own dt 0.25 ms run at any tested dt"
        ),
    }
}
