//! The contact planner on walls nobody tuned (issue 10): walls written by `climb_scene::walls`
//! from seeds fixed here — perturbed pegboards, random walls of the pegboard's density and
//! ladders of the three row patterns at 1.5 m for the KHR-3HV, and random walls and 1.5 m
//! ladders sized to its reach for the quadruped (issue 28). The planner must find a plan on at least 90 %
//! of the perturbed and random walls and on every ladder, and every plan it returns must climb
//! in the simulator from the lowest holds to a top-row hold with no fall, no missed grip, no
//! broken grip and no servo past its torque–speed line. The walls without a plan are printed
//! with the planner's reason.
//!
//! The walls are planned and simulated on [`THREADS`] threads (`CLIMB_TEST_THREADS` overrides;
//! `CLIMB_TEST_SEEDS=3,9` runs only those seeds).

mod common;

use climb_model::{LoadOptions, Model};
use climb_plan::contact::{self, ContactPlan};
use climb_robot::{ClimbingRobot, Limb};
use climb_scene::Scene;
use climb_scene::walls::{self, LadderPattern, RandomWall};

use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Share of perturbed and random walls the planner must plan (issue 10's 90 %). Measured on
/// 20 Dec 2026: 10/10 of each family on these seeds, and 49/50 random and 50/50 perturbed on
/// the held-out seeds 11–60 (`CLIMB_TEST_SEEDS`), every plan climbed.
const MIN_PLANNED_FRACTION: f64 = 0.9;
/// Worker threads over the walls unless `CLIMB_TEST_THREADS` says otherwise (CI runs on 2 cores).
const THREADS: usize = 2;
/// Relative slack on the planned joint speed between waypoints (floating-point rounding of
/// the sample time steps), and the absolute slack for the waypoint times' rounding to 1 µs,
/// rad (1 µs at the planned 1.87 rad/s moves a joint 1.9e-6 rad; five times that).
const SPEED_TOLERANCE: f64 = 1e-6;
const WAYPOINT_ROUNDING_RAD: f64 = 1e-5;
/// [`a_wall_blocked_at_the_full_span_is_climbed_from_the_bottom`]: the fewest limb moves of a
/// climb from the bottom of its 910 mm walls (they take 12 and 11, 20 Dec 2026; a start near
/// the top would take 0–5), and how far its higher start foot may sit above the wall's lowest
/// hold (one 35 mm grid hole; both start on it).
const MIN_CLIMB_MOVES: usize = 8;
const START_FEET_ABOVE_LOWEST_M: f64 = 0.035;
/// Walls per family.
const WALLS: u64 = 10;

/// The seeds of a family: 1..=[`WALLS`], or the comma-separated list in `CLIMB_TEST_SEEDS`
/// (for looking at single walls; the share planned is then judged on those).
fn seeds() -> Vec<u64> {
    match std::env::var("CLIMB_TEST_SEEDS") {
        Ok(v) => v.split(',').filter_map(|s| s.trim().parse().ok()).collect(),
        Err(_) => (1..=WALLS).collect(),
    }
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn urdf() -> PathBuf {
    root().join("urdf/khr3hv.urdf")
}

fn model() -> ClimbingRobot {
    ClimbingRobot::new(Model::from_urdf_file(urdf(), &LoadOptions::default()).unwrap()).unwrap()
}

fn quadruped_urdf() -> PathBuf {
    root().join("urdf/quadruped.urdf")
}

/// The quadruped with the climbing description beside its URDF.
fn quadruped() -> ClimbingRobot {
    let m = Model::from_urdf_file(quadruped_urdf(), &LoadOptions::default()).unwrap();
    ClimbingRobot::for_model(std::sync::Arc::new(m)).unwrap()
}

/// Random walls sized to the quadruped's reach: its palms stand 0.35 m apart sideways, so the
/// band is 600–800 mm wide and holds 40–55 (the pegboard's density over the wider band).
/// Measured on 25 Dec 2026: 10/10 of these seeds and 40/40 of the held-out seeds 11–50 planned
/// and climbed.
fn quadruped_random_wall() -> RandomWall {
    RandomWall {
        holds: walls::HoldCount::Range { min: 40, max: 55 },
        band_mm: [600.0, 800.0],
        ..RandomWall::default()
    }
}

/// Hold spacing in a row of the quadruped's ladders, mm: its palms' spacing in the hang posture.
const QUADRUPED_LADDER_SPACING_MM: f64 = 350.0;

/// What happened on one wall.
enum Outcome {
    /// Planned and climbed: moves, planning time, simulated and wall time, torque fraction.
    Climbed {
        moves: usize,
        plan_s: f64,
        sim_s: f64,
        wall_s: f64,
        torque: f64,
    },
    /// No plan, with the planner's reason.
    NoPlan(String),
    /// A plan the simulator did not execute: why.
    Failed(String),
}

/// Plan, then simulate the plan from its start pose; judge the run.
fn climb(model: &ClimbingRobot, scene: &Scene, _dir: &Path) -> Outcome {
    let plan: ContactPlan = match contact::plan_scene(model, scene) {
        Ok(p) => p,
        Err(e) => return Outcome::NoPlan(e.to_string()),
    };
    // One motion: no joint target moves faster than the planned joint speed between two
    // waypoints (a jump between IK branches would, and it tears a grip off).
    let speed = contact::ContactRules::from_scene(scene).speed_rad_s();
    let w = &plan.trajectory.waypoints;
    for (a, b) in w.iter().zip(w.iter().skip(1)) {
        let dq = a
            .q_rad
            .iter()
            .zip(&b.q_rad)
            .map(|(x, y)| (y - x).abs())
            .fold(0.0, f64::max);
        if dq > speed * (b.t_s - a.t_s) * (1.0 + SPEED_TOLERANCE) + WAYPOINT_ROUNDING_RAD {
            return Outcome::Failed(format!(
                "joint targets move {dq:.3} rad in {:.3} s at t = {:.2} s (planned speed {speed:.2} rad/s)",
                b.t_s - a.t_s,
                a.t_s
            ));
        }
    }
    let out = match common::simulate_plan(model, scene, &plan, None) {
        Ok(o) => o,
        Err(e) => return Outcome::Failed(format!("simulation error: {e}")),
    };
    let bad = common::fault_events(&out);
    if !bad.is_empty() || out.summary.fell {
        return Outcome::Failed(format!("{bad:?}"));
    }
    if out.summary.max_demand_fraction > 1.0 {
        return Outcome::Failed(format!(
            "a servo asked past its torque–speed line: demand {:.3}",
            out.summary.max_demand_fraction
        ));
    }
    let top = contact::top_row_ids(scene);
    let g = &out.summary.final_grips;
    if !["l_hand", "r_hand"].iter().any(|l| {
        g.get(*l)
            .is_some_and(|h| top.iter().any(|t| t.as_str() == h.as_str()))
    }) {
        return Outcome::Failed(format!("final grips {g:?}, top row {top:?}"));
    }
    Outcome::Climbed {
        moves: plan.stances.len() - 1,
        plan_s: plan.planning_s,
        sim_s: out.summary.sim_time_s,
        wall_s: out.summary.wall_time_s,
        torque: out.summary.max_torque_fraction,
    }
}

fn tmp(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("generated_walls_{tag}_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Plan and climb every scene on worker threads; print a line per wall; return the outcomes
/// in the scenes' order.
fn survey(tag: &str, m: &ClimbingRobot, scenes: Vec<Scene>) -> Vec<(String, Outcome)> {
    let dir = tmp(tag);
    let threads = std::env::var("CLIMB_TEST_THREADS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(THREADS)
        .max(1);
    let next = Mutex::new(0usize);
    let out: Mutex<Vec<Option<(String, Outcome)>>> =
        Mutex::new((0..scenes.len()).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| {
                loop {
                    let i = {
                        let mut n = next.lock().unwrap();
                        let i = *n;
                        *n += 1;
                        i
                    };
                    let Some(scene) = scenes.get(i) else { break };
                    let o = climb(m, scene, &dir);
                    let line = match &o {
                        Outcome::Climbed {
                            moves,
                            plan_s,
                            sim_s,
                            wall_s,
                            torque,
                        } => format!(
                            "climbed: {} holds, {moves} moves, planned in {plan_s:.2} s, {sim_s:.1} s simulated in {wall_s:.1} s, torque fraction {torque:.2}",
                            scene.holds().len()
                        ),
                        Outcome::NoPlan(e) => format!("NO PLAN: {e}"),
                        Outcome::Failed(e) => format!("PLAN FAILED IN SIMULATION: {e}"),
                    };
                    eprintln!("{}: {line}", scene.name);
                    out.lock().unwrap()[i] = Some((scene.name.clone(), o));
                }
            });
        }
    });
    out.into_inner()
        .unwrap()
        .into_iter()
        .map(|o| o.unwrap())
        .collect()
}

/// Every plan climbed; at least `min_fraction` of the walls planned.
fn judge(family: &str, res: &[(String, Outcome)], min_fraction: f64) {
    let failed: Vec<String> = res
        .iter()
        .filter_map(|(n, o)| match o {
            Outcome::Failed(e) => Some(format!("{n}: {e}")),
            _ => None,
        })
        .collect();
    let no_plan: Vec<String> = res
        .iter()
        .filter_map(|(n, o)| match o {
            Outcome::NoPlan(e) => Some(format!("{n}: {e}")),
            _ => None,
        })
        .collect();
    let planned = res.len() - no_plan.len();
    eprintln!(
        "{family}: {planned}/{} planned, {}/{} climbed; no plan on: {no_plan:#?}",
        res.len(),
        res.iter()
            .filter(|(_, o)| matches!(o, Outcome::Climbed { .. }))
            .count(),
        res.len()
    );
    assert!(
        failed.is_empty(),
        "{family}: plans that did not climb: {failed:#?}"
    );
    assert!(
        planned as f64 >= min_fraction * res.len() as f64 - 1e-9,
        "{family}: only {planned}/{} walls planned; no plan on: {no_plan:#?}",
        res.len()
    );
}

#[test]
fn perturbed_pegboards() {
    let base = Scene::from_file(root().join("scenes/pegboard_rhsa.toml")).unwrap();
    let scenes = seeds()
        .into_iter()
        .map(|seed| {
            let mut s = walls::perturbed_pegboard(&base, 0.3, 2, seed, &urdf()).unwrap();
            // The default planner settings: the shipped board's row-by-row, right-hand goal
            // (the dissertation's experiment) is not the study's.
            s.planning = climb_scene::Planning::default();
            s
        })
        .collect();
    judge(
        "perturbed pegboards",
        &survey("perturbed", &model(), scenes),
        MIN_PLANNED_FRACTION,
    );
}

#[test]
fn random_walls() {
    let scenes = seeds()
        .into_iter()
        .map(|seed| walls::random_wall(&RandomWall::default(), seed, &urdf()).unwrap())
        .collect();
    judge(
        "random walls",
        &survey("random", &model(), scenes),
        MIN_PLANNED_FRACTION,
    );
}

#[test]
fn ladders_1_5_m() {
    let scenes = [
        LadderPattern::Pairs,
        LadderPattern::Staggered,
        LadderPattern::Triples,
    ]
    .iter()
    .map(|&p| walls::ladder(1500.0, 70.0, p, 1, &urdf()).unwrap())
    .collect();
    judge("ladders at 1.5 m", &survey("ladder", &model(), scenes), 1.0);
}

#[test]
fn quadruped_random_walls() {
    let spec = quadruped_random_wall();
    let scenes = seeds()
        .into_iter()
        .map(|seed| walls::random_wall(&spec, seed, &quadruped_urdf()).unwrap())
        .collect();
    judge(
        "quadruped random walls",
        &survey("q_random", &quadruped(), scenes),
        MIN_PLANNED_FRACTION,
    );
}

#[test]
fn quadruped_ladders_1_5_m() {
    let scenes = [
        LadderPattern::Pairs,
        LadderPattern::Staggered,
        LadderPattern::Triples,
    ]
    .iter()
    .map(|&p| {
        let urdf = quadruped_urdf();
        walls::ladder_spaced(1500.0, 70.0, p, QUADRUPED_LADDER_SPACING_MM, 1, &urdf).unwrap()
    })
    .collect();
    judge(
        "quadruped ladders at 1.5 m",
        &survey("q_ladder", &quadruped(), scenes),
        1.0,
    );
}

/// Random walls whose start stance is a dead end at the full hand–foot span (before the
/// relaxed second pass the search ended there after 1 and 3 stances): the planner still climbs
/// from the bottom — the feet on the wall's lowest hold — and more than a move or two.
#[test]
fn a_wall_blocked_at_the_full_span_is_climbed_from_the_bottom() {
    let m = model();
    for seed in [25, 39] {
        let scene = walls::random_wall(&RandomWall::default(), seed, &urdf()).unwrap();
        let plan =
            contact::plan_scene(&m, &scene).unwrap_or_else(|e| panic!("random seed {seed}: {e}"));
        let holds = contact::scene_holds(&scene);
        let z = |limb: Limb| {
            let id = &plan.start.start_holds[&limb];
            holds.iter().find(|h| &h.id == id).unwrap().p.z
        };
        let lowest = holds.iter().map(|h| h.p.z).fold(f64::INFINITY, f64::min);
        let feet = z(Limb::LFoot).max(z(Limb::RFoot));
        assert!(
            feet - lowest <= START_FEET_ABOVE_LOWEST_M,
            "random seed {seed}: the climb starts with a foot {:.0} mm above the lowest hold",
            (feet - lowest) * 1e3
        );
        let moves = plan.stances.len() - 1;
        assert!(
            moves >= MIN_CLIMB_MOVES,
            "random seed {seed}: {moves} moves"
        );
    }
}
