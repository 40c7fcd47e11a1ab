use super::moves::max_dq;
use super::*;
use climb_model::Model;
use climb_model::nalgebra::{Point3, Vector3};
use climb_robot::{ClimbingRobot, Limb};

fn ladder_holds() -> Vec<Hold> {
    let mut v = Vec::new();
    for k in 0..10 {
        for x in [0.42, 0.49] {
            v.push(Hold::ring(
                format!("H{}", v.len() + 1),
                Point3::new(x, -0.02, 0.075 + 0.07 * k as f64),
            ));
        }
    }
    v
}

fn model() -> ClimbingRobot {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let m = Model::from_urdf_file(
        root.join("urdf/khr3hv.urdf"),
        &climb_model::LoadOptions::default(),
    )
    .unwrap();
    ClimbingRobot::new(m).unwrap()
}

#[test]
fn stance_tests_follow_the_physics() {
    let m = model();
    let holds = ladder_holds();
    let c = Checker::new(&m, &holds, ContactRules::default()).unwrap();
    // Hands 350 mm over the feet: reachable, the weight on the hooks pointing up.
    let (pose, v) = c.stance_pose(&[10, 11, 0, 1]).unwrap();
    let total: f64 = v.forces_n.iter().map(|f| f[2]).sum();
    assert!(
        (total - m.model().total_mass() * 9.80665).abs() < 1e-6,
        "{total}"
    );
    for f in &v.forces_n[..2] {
        assert!(f[2] > 0.0 && f[1].hypot(f[0]) < f[2], "hook force {f:?}");
    }
    assert!(v.torque_ratio < 1.0);
    // Hanging from one hand in the same pose loads its shoulder more than both do.
    let one = c.test(
        &pose,
        &[
            (Limb::LHand, 1.0),
            (Limb::RHand, 0.0),
            (Limb::LFoot, 1.0),
            (Limb::RFoot, 1.0),
        ],
    );
    assert!(
        one.as_ref()
            .map_or(true, |w| w.torque_ratio > v.torque_ratio)
    );
    // Servos ten times weaker cannot hold it.
    let weak = ContactRules {
        stall_torque_nm: 0.1373,
        ..ContactRules::default()
    };
    let cw = Checker::new(&m, &holds, weak).unwrap();
    assert_eq!(
        cw.test(&pose, &Limb::ALL.map(|l| (l, 1.0)))
            .unwrap_err()
            .test,
        FailedTest::Torque
    );
    // Hands out of reach, and crossed hands, fail the prefilter.
    assert!(!c.prefilter(&[18, 19, 0, 1]));
    assert!(!c.prefilter(&[11, 10, 0, 1]));
    assert!(c.prefilter(&[10, 11, 0, 1]));
}

#[test]
fn plans_a_short_ladder_to_its_top_row() {
    let m = model();
    let holds = ladder_holds();
    let plan = plan(
        &m,
        &holds,
        &ContactRules::default(),
        &SearchParams::default(),
    )
    .unwrap();
    let last = plan.stances.last().unwrap();
    let top: Vec<&str> = ["H19", "H20"].to_vec();
    assert!(
        top.contains(&last.holds[&Limb::LHand].as_str())
            || top.contains(&last.holds[&Limb::RHand].as_str())
    );
    // One limb per move; waypoints at most 0.1 s apart and joint speeds at most a quarter
    // of the no-load speed.
    for w in plan.stances.windows(2) {
        let d = Limb::ALL
            .iter()
            .filter(|l| w[0].holds[*l] != w[1].holds[*l])
            .count();
        assert_eq!(d, 1);
    }
    let speed = ContactRules::default().speed_rad_s();
    for w in plan.trajectory.waypoints.windows(2) {
        let dt = w[1].t_s - w[0].t_s;
        assert!(dt > 0.0 && dt <= MAX_WAYPOINT_DT_S + 1e-6, "dt {dt}");
        let dq = max_dq(&w[0].q_rad, &w[1].q_rad);
        assert!(
            dq <= speed * (dt + 2e-6),
            "{dq} rad in {dt} s at t = {}",
            w[0].t_s
        );
    }
    assert_eq!(plan.trajectory.events.len(), 2 * (plan.stances.len() - 1));
}

#[test]
fn failure_names_the_highest_stance_and_the_test() {
    let m = model();
    // Rows 210 mm apart: no hand reaches the next row from a stance that holds.
    let holds: Vec<Hold> = ladder_holds()
        .into_iter()
        .enumerate()
        .filter(|(i, _)| (i / 2) % 3 == 0)
        .map(|(_, h)| h)
        .collect();
    let err = plan(
        &m,
        &holds,
        &ContactRules::default(),
        &SearchParams::default(),
    )
    .unwrap_err();
    let ContactError::NoPlan(f) = err else {
        panic!("expected no plan")
    };
    let text = f.to_string();
    assert!(text.contains("no climb to the top row"), "{text}");
}

#[test]
fn top_row_is_within_half_a_pitch_of_the_highest_hold() {
    let z = [0.1, 0.5, 0.49, 0.47, 0.3];
    assert_eq!(top_row(&z, 0.035), vec![1, 2]);
}

#[test]
fn weight_split_carries_the_weight() {
    let pts = [Point3::new(-0.05, 0.0, 0.2), Point3::new(0.05, 0.0, 0.2)];
    let f = distribute_weight(
        &pts,
        &[1.0, 1.0],
        &Point3::new(0.0, 0.0, 0.0),
        &Vector3::new(0.0, 0.0, -10.0),
    );
    assert!((f[0].z + f[1].z - 10.0).abs() < 1e-9);
    assert!((f[0].z - f[1].z).abs() < 1e-9);
}
