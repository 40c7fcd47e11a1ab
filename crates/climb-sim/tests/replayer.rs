//! The resumable replay (`Replayer`): an open-loop advance is `run` bit for bit; a hold that
//! breaks off stops a closed-loop advance right after the break, the run goes on from the same
//! simulator with a new trajectory, and samples and events accumulate into one record.

mod common;

use climb_scene::trajectory::{Event, EventKind, Interpolation, Resolved, Trajectory, Waypoint};
use climb_sim::{HoldBreak, Replayer, SimEventKind, Stop};

#[test]
fn an_advance_to_the_end_is_run_bit_for_bit() {
    let (world, _robot, sim_model, start) = common::setup("scenes/reach.toml");
    let traj = Trajectory::from_file(&world.trajectory_path.clone().unwrap()).unwrap();
    let traj = traj.resolve(sim_model.model(), &world.holds).unwrap();
    let options = climb_sim::RunOptions {
        duration_s: Some(4.0),
        ..Default::default()
    };
    let a = climb_sim::run(
        &sim_model,
        &start,
        Some(&traj),
        &options,
        "reach",
        &mut |_, _| {},
    )
    .unwrap();
    let mut r = Replayer::new(&sim_model, &start, Some(&traj), &options, "reach").unwrap();
    // No grip is missed or broken on this move: a closed-loop advance runs to the end too.
    assert_eq!(r.advance(true, &mut |_, _| {}).unwrap(), Stop::End);
    let b = r.finish();
    assert_eq!(a.samples, b.samples);
    assert_eq!(a.events, b.events);
    assert_eq!(b.summary.replans, 0);
}

#[test]
fn a_hold_breaking_off_stops_the_advance_and_the_run_goes_on() {
    let (world, robot, sim_model, start) = common::setup("scenes/hang.toml");
    let options = climb_sim::RunOptions {
        duration_s: Some(4.0),
        ..Default::default()
    };
    let mut r = Replayer::new(&sim_model, &start, None, &options, "hang").unwrap();
    r.set_breaks(vec![HoldBreak {
        hold: "H27".into(),
        at_s: 1.0,
    }])
    .unwrap();
    let Stop::Trigger(e) = r.advance(true, &mut |_, _| {}).unwrap() else {
        panic!("the break stops the advance")
    };
    assert_eq!(e.kind, SimEventKind::Break);
    assert_eq!(e.hold.as_deref(), Some("H27"));
    assert_eq!(e.limb.map(|l| l.name()), Some("l_foot"));
    assert!((e.t_s - 1.0).abs() < 1e-9, "{}", e.t_s);
    let now = r.time();
    assert!(now > 1.0 && now < 1.0 + 2.0 * world.sim.dt_s, "{now}");
    let s = r.state();
    assert_eq!(s.grips.iter().filter(|g| g.active).count(), 3);
    assert_eq!(r.broken_holds(), ["H27".to_string()]);
    // Go on holding the pose; a grip commanded on the broken hold is missed.
    let names: Vec<String> = robot
        .model()
        .dof_names()
        .iter()
        .map(|n| n.to_string())
        .collect();
    let hold = Trajectory {
        joints: names,
        interpolation: Interpolation::Linear,
        waypoints: vec![Waypoint {
            t_s: now,
            q_rad: s.q.clone(),
        }],
        events: vec![Event {
            t_s: now + 0.5,
            kind: EventKind::Grip,
            limb: climb_robot::Limb::LFoot,
            hold: Some("H27".into()),
        }],
        source: None,
    };
    r.replace_trajectory(&Resolved::in_model_order(hold))
        .unwrap();
    let Stop::Trigger(m) = r.advance(true, &mut |_, _| {}).unwrap() else {
        panic!("the missed grip stops the advance")
    };
    assert_eq!(m.kind, SimEventKind::GripMissed);
    assert!(m.detail.unwrap().contains("broke off"));
    assert_eq!(r.advance(true, &mut |_, _| {}).unwrap(), Stop::End);
    let out = r.finish();
    // One record: the hang on three limbs holds to the end, the trace is continuous.
    assert!(!out.summary.fell, "{:?}", out.summary.fall_reason);
    assert!((out.summary.sim_time_s - 4.0).abs() < 1e-9);
    assert_eq!(out.summary.final_grips.len(), 3);
    for w in out.samples.windows(2) {
        assert!(w[1].t_s > w[0].t_s && w[1].t_s - w[0].t_s <= 0.01 + 1e-9);
    }
    let kinds: Vec<SimEventKind> = out.events.iter().map(|e| e.kind).collect();
    assert_eq!(
        kinds.iter().filter(|k| **k == SimEventKind::Break).count(),
        1
    );
    assert!(kinds.contains(&SimEventKind::GripMissed));
}
