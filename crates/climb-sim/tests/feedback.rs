//! The head camera's feedback (issue 27, `[control] feedback = ["head_camera"]`): the
//! correction of a reach is computed from sensor signals and the plan only, and puts the limb
//! where the hold is seen; on `scenes/pegboard_noisy.toml` (H17 believed 9.9 mm from where it
//! is, geometric grips, no re-plan) the open loop falls and the feedback climbs to the top.

mod common;

use climb_robot::Limb;
use climb_sim::SimModel;
use climb_sim::feedback::{MAX_CORRECTION_M, reach_correction};
use nalgebra::{Isometry3, Point3, Vector3};

/// A re-solved reach ends on the seen point within this, m: 0.1 mm, far below the hook's
/// 6.5 mm clearance (the worst measured, a stretched arm moved 7 mm sideways, is 0.044 mm).
const REACH_TOL_M: f64 = 1e-4;

#[test]
fn a_correction_moves_the_planned_end_onto_the_seen_hold() {
    let (model, scene) = common::scene("scenes/hang.toml");
    let (_, robot) = common::world(&model, &scene);
    let start = common::start(&model, &scene);
    let camera = model.link_id("head").unwrap();
    let q = start.q.clone();
    let poses = model.link_poses(&Isometry3::identity(), &q).unwrap();
    for limb in Limb::ALL {
        let chain = robot.chain(limb).unwrap();
        let a: Vec<f64> = chain.dofs.iter().map(|&d| q[d]).collect();
        let end = Point3::from(chain.fk(&a).translation.vector);
        for offset in [
            Vector3::new(0.0, 0.005, -0.006),
            Vector3::new(0.0, -0.007, 0.002),
            Vector3::new(0.003, 0.004, 0.004),
            Vector3::new(0.008, 0.0, 0.0),
        ] {
            // The hold as the camera would see it: the planned end moved by `offset` (root
            // frame), in the camera's frame from the encoders' geometry.
            let camera_from_root = poses[camera.0].inverse() * poses[chain.root.0];
            let seen = (camera_from_root * (end + offset)).coords;
            let (dofs, dq, size) =
                reach_correction(&robot, limb, camera, &q, &seen, &q).expect("a correction");
            assert!((size - offset.norm()).abs() < 1e-9);
            assert_eq!(dofs, chain.dofs);
            let moved: Vec<f64> = a.iter().zip(&dq).map(|(x, d)| x + d).collect();
            let reached = Point3::from(chain.fk(&moved).translation.vector);
            let off = (reached - (end + offset)).norm();
            assert!(off < offset.norm(), "{limb}: the correction made it worse");
            // The hang's arms are nearly straight up: along them (+x of the chest, the last
            // two offsets) a hand cannot go much farther, and the damped steps stop short.
            let along_arm = limb.is_upper() && offset.x != 0.0;
            assert!(
                along_arm || off < REACH_TOL_M,
                "{limb}: ends {:.2e} m off",
                (reached - (end + offset)).norm()
            );
            // Deterministic in its arguments, which are sensor signals and the plan only: the
            // simulator's truth has no way in (the signature is the proof; this is no test of
            // the replayer hiding the truth, which is still to write).
            let again = reach_correction(&robot, limb, camera, &q, &seen, &q).unwrap();
            assert_eq!(again.1, dq);
        }
        // Too close to chase, too far to believe.
        let near = (poses[camera.0].inverse() * poses[chain.root.0] * end).coords;
        assert!(reach_correction(&robot, limb, camera, &q, &near, &q).is_none());
        let far = near + Vector3::x() * (MAX_CORRECTION_M + 0.01);
        assert!(reach_correction(&robot, limb, camera, &q, &far, &q).is_none());
    }
}

#[test]
fn a_camera_on_a_missing_link_names_the_key() {
    let (model, mut scene) = common::scene("scenes/hang.toml");
    scene.control.feedback = vec![climb_scene::Feedback::HeadCamera];
    scene.control.head_camera_link = Some("eye".into());
    let (world, robot) = common::world(&model, &scene);
    let e = SimModel::new(&world, &robot, Default::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("control.head_camera_link") && e.contains("eye"),
        "{e}"
    );
    // Feedback needs the encoders: the sensors come on with their defaults.
    scene.control.head_camera_link = None;
    let (world, robot) = common::world(&model, &scene);
    let m = SimModel::new(&world, &robot, Default::default()).unwrap();
    assert!(m.sensors.is_some() && m.head_camera.is_some());
}
