//! Grips on holds other than rings (issue 26): a jug is a friction contact, not a weld. The
//! four-grip hang of `scenes/hang.toml` with every hold a jug and rubber hands: on a 75° slab
//! every force stays inside its jug's cone and the weight is carried; on smooth jugs (μ 0.3, a
//! cone of 17° about a normal 30° from up on the vertical face) no load can stay inside its
//! cone, and the simulator lets go, saying why.

mod common;

use climb_scene::{GripRule, Hands, HoldKind};
use nalgebra::Vector3;

/// The grip forces sum to the weight within this fraction (as `tests/hang.rs`).
const WEIGHT_TOL: f64 = 0.01;
/// Force samples are judged after the grips pick up the weight and the hook seating time, s.
const SETTLE_S: f64 = 0.3;
/// A force sample may lie outside its cone by this much, N: the simulator lets go only past
/// its slip allowance (`hook_slip_n`, 0.5 N) of the filtered force.
const SLIP_TOL_N: f64 = 0.5;

fn jug_hang(incline_deg: f64, friction: f64) -> (climb_scene::World, climb_sim::RunRecord) {
    let (model, mut scene) = common::scene("scenes/hang.toml");
    scene.wall.incline_deg = incline_deg;
    scene.wall.jug.friction = friction;
    scene.robot.hands = Hands::Rubber;
    for h in &mut scene.wall.holds {
        h.kind = HoldKind::Jug;
    }
    let (world, _) = common::world(&model, &scene);
    let out = common::run_scene(
        &model,
        &scene,
        &common::RunOptions {
            duration_s: Some(1.5),
            ..Default::default()
        },
    )
    .expect("hang runs");
    (world, out)
}

#[test]
fn a_hang_on_slab_jugs_keeps_every_force_in_its_cone() {
    let (world, out) = jug_hang(75.0, 1.0);
    let weight = 1.510 * 9.80665;
    let start = world.holds.all();
    let grips: Vec<_> = ["H8", "H13", "H27", "H29"]
        .iter()
        .map(|id| start.iter().find(|h| h.id == *id).unwrap())
        .collect();
    let mut worst_slip: f64 = 0.0;
    for s in out.samples.iter().filter(|s| s.t_s >= SETTLE_S) {
        assert!(
            s.grips.iter().all(|g| g.active),
            "a grip let go at {} s: {:?}",
            s.t_s,
            out.events
        );
        let sum: Vector3<f64> = s.grips.iter().map(|g| Vector3::from(g.force_n)).sum();
        assert!(
            (sum.z - weight).abs() <= WEIGHT_TOL * weight,
            "{} s: grips carry {:.2} N of {weight:.2} N",
            s.t_s,
            sum.z
        );
        for (g, h) in s.grips.iter().zip(&grips) {
            let mu = world.contact.jug_friction;
            let slip = GripRule::friction_excess(&Vector3::from(g.force_n), &h.axis, mu);
            worst_slip = worst_slip.max(slip);
        }
    }
    assert!(
        worst_slip <= SLIP_TOL_N,
        "a force {worst_slip:.2} N outside its cone"
    );
    assert!(!out.summary.fell);
}

#[test]
fn a_jug_pulled_out_of_its_cone_lets_go_and_says_so() {
    let (_, out) = jug_hang(90.0, 0.3);
    let broke: Vec<_> = out
        .events
        .iter()
        .filter(|e| e.kind == climb_sim::SimEventKind::Break)
        .collect();
    assert!(!broke.is_empty(), "no grip let go: {:?}", out.events);
    for e in &broke {
        let why = e.detail.as_deref().unwrap_or_default();
        assert!(
            why.contains("slipped") || why.contains("let go"),
            "break without its cause: {why}"
        );
    }
}
