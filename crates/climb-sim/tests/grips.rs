//! The grip break rule: a grip lets go when its force exceeds the hold's limit, and a hand hook
//! when the ring pushes it down.

mod common;

use climb_sim::SimEventKind;

use common::{RunOptions, run_scene};

#[test]
fn a_hold_limit_below_the_load_breaks_the_grips_and_the_robot_falls() {
    let (model, mut scene) = common::scene("scenes/hang.toml");
    // Each limb carries about 3.7 N of the 14.8 N weight.
    scene.simulation.grip_break_force_n = 3.0;
    let opts = RunOptions {
        duration_s: Some(1.0),
        ..Default::default()
    };
    let out = run_scene(&model, &scene, &opts).unwrap();
    let breaks: Vec<_> = out
        .events
        .iter()
        .filter(|e| e.kind == SimEventKind::Break)
        .collect();
    assert!(breaks.len() >= 3, "{:?}", out.events);
    assert!(
        breaks
            .iter()
            .all(|e| e.detail.as_deref().unwrap().contains("limit of 3 N"))
    );
    assert!(out.summary.fell);
}

#[test]
fn hooks_let_go_when_pushed_down_feet_do_not() {
    let (model, mut scene) = common::scene("scenes/hang.toml");
    // Gravity upward: the rings must pull the robot down, which a hook cannot do.
    scene.simulation.gravity_m_s2 = [0.0, 0.0, 9.80665];
    let opts = RunOptions {
        duration_s: Some(0.5),
        ..Default::default()
    };
    let out = run_scene(&model, &scene, &opts).unwrap();
    let broken: Vec<&str> = out
        .events
        .iter()
        .filter(|e| e.kind == SimEventKind::Break)
        .map(|e| e.limb.map_or("", |l| l.name()))
        .collect();
    assert!(
        broken.contains(&"l_hand") && broken.contains(&"r_hand"),
        "{:?}",
        out.events
    );
    assert!(
        !broken.contains(&"l_foot") && !broken.contains(&"r_foot"),
        "{:?}",
        out.events
    );
    let why = common::first_event(&out, SimEventKind::Break)
        .detail
        .clone()
        .unwrap();
    assert!(why.contains("cone"), "{why}");
    println!("{why}");
}
