//! The contact planner on holds other than rings (issue 26): the one grip rule of each limb on
//! each kind decides. The pegboard's holds as pegs on a 75° slab are refused with the reason (a
//! hook's pull toward the face along a peg is friction only, and the planner's force split asks
//! more of it than the peg's friction gives); a generated ladder of jugs on the same slab, with
//! rubber hands, plans and climbs in the simulator with no slip. Surveyed 22 Dec 2026 (5 random
//! walls and 3 ladders of 1.5 m per incline): rings 8/8 at 75°, 90° and 110°; pegs 0/8 at each;
//! jugs 2/8 at 75° (the staggered and triple ladders; the random walls stop part-way, reach and
//! balance), 0/8 at 90° and 110°, where a jug's normal leans out and no pull toward the face stays
//! in its cone.

mod common;

use climb_model::{LoadOptions, Model};
use climb_plan::contact::{self, ContactError};
use climb_robot::ClimbingRobot;
use climb_scene::walls::{self, LadderPattern};
use climb_scene::{Hands, HoldKind, Scene};
use std::path::{Path, PathBuf};

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path)
}

fn robot() -> ClimbingRobot {
    let m = Model::from_urdf_file(repo("urdf/khr3hv.urdf"), &LoadOptions::default()).unwrap();
    ClimbingRobot::new(m).unwrap()
}

#[test]
fn pegs_on_a_slab_are_refused_naming_the_pegs_friction() {
    let mut scene = Scene::from_file(repo("scenes/slab_jugs.toml")).unwrap();
    scene.robot.hands = Hands::Hooks;
    for h in &mut scene.wall.holds {
        h.kind = HoldKind::Peg;
    }
    let e = match contact::plan_scene(&robot(), &scene) {
        Err(ContactError::NoPlan(f)) => f.to_string(),
        other => panic!("pegs planned: {other:?}"),
    };
    assert!(
        e.contains("balance test") && e.contains("peg") && e.contains("friction cone"),
        "{e}"
    );
}

/// `climb wall ladder --height-mm 910 --pattern triples --seed 1 --incline-deg 75 --kinds jug
/// --hands rubber` (measured: 77.3 s simulated, torque fraction 0.48).
#[test]
fn a_ladder_of_jugs_on_a_slab_climbs_with_rubber_hands() {
    let robot = robot();
    let urdf = repo("urdf/khr3hv.urdf");
    let s = walls::ladder(910.0, 70.0, LadderPattern::Triples, SEED, &urdf).unwrap();
    let s = walls::inclined(s, 75.0).unwrap();
    let scene = walls::with_kinds(s, &[(HoldKind::Jug, 1.0)], Hands::Rubber, SEED).unwrap();
    let plan = contact::plan_scene(&robot, &scene).expect("a plan");
    let out = common::simulate_plan(&robot, &scene, &plan, None).expect("simulates");
    let bad = common::fault_events(&out);
    assert!(bad.is_empty() && !out.summary.fell, "{bad:?}");
    let top = contact::top_row_ids(&scene);
    let g = &out.summary.final_grips;
    assert!(
        ["l_hand", "r_hand"].iter().any(|l| g
            .get(*l)
            .is_some_and(|h| top.iter().any(|t| t.as_str() == h.as_str()))),
        "no hand on the top row {top:?}: {g:?}"
    );
    assert!(out.summary.max_demand_fraction <= 1.0);
}

/// The ladder's seed.
const SEED: u64 = 1;

#[test]
fn rhsa_refuses_a_wall_with_other_holds_than_rings() {
    let mut scene = Scene::from_file(repo("scenes/pegboard_rhsa.toml")).unwrap();
    scene.wall.holds[0].kind = HoldKind::Peg;
    let world = climb_scene::World::from_scene(&scene);
    let r = climb_plan::plan(&world, &robot(), world.planning.equilibrium).unwrap();
    let e = r.expect_err("no RHSA plan with a peg").to_string();
    assert!(e.contains("ring holds only") && e.contains("peg"), "{e}");
}
