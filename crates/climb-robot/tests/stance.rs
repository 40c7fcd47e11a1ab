//! The whole-body stance solver hangs the robot on ring holds.

// The model tests' helpers (the committed KHR-3HV, a SplitMix64 generator).
#[path = "../../climb-model/tests/common.rs"]
mod common;

/// A tighter tolerance than the simulator's, m: the solver converges to rounding when asked.
const TIGHT_TOL_M: f64 = 1e-9;

use climb_model::nalgebra::Point3;
use climb_robot::{ClimbingRobot, HangRequest, Limb};
use common::khr3hv;

#[test]
fn four_limb_stance_on_rings() {
    let m = khr3hv();
    // Hands 140 mm apart, 420 mm above feet 70 mm apart; rings 20 mm in front of the wall face.
    let limbs = [
        (Limb::LHand, Point3::new(0.385, -0.02, 0.595)),
        (Limb::RHand, Point3::new(0.525, -0.02, 0.595)),
        (Limb::LFoot, Point3::new(0.420, -0.02, 0.245)),
        (Limb::RFoot, Point3::new(0.490, -0.02, 0.245)),
    ];
    let robot = ClimbingRobot::new(m.clone()).unwrap();
    let mut req = HangRequest::new(&robot, limbs.to_vec(), robot.hang_q());
    req.tolerance_m = TIGHT_TOL_M;
    let s = climb_robot::hang(&robot, &req).unwrap();
    assert!(s.max_error_m <= TIGHT_TOL_M);
    let poses = m.link_poses(&s.world_from_root, &s.q).unwrap();
    for (limb, p) in limbs {
        let at = robot.limb_point(&poses, limb).coords;
        assert!((at - p.coords).norm() < 1e-9, "{limb}");
    }
    // The body hangs in front of the wall (y < 0) and within the joint limits.
    for (l, p) in m.links.iter().zip(&poses) {
        assert!(
            p.translation.y < 0.0,
            "{} at y = {}",
            l.name,
            p.translation.y
        );
    }
    for (q, (lo, hi)) in s.q.iter().zip(m.position_limits()) {
        assert!(*q >= lo && *q <= hi);
    }
    println!(
        "stance in {} iterations, root at {:?}",
        s.iterations, s.world_from_root.translation.vector
    );
}

#[test]
fn unreachable_stance_is_an_error() {
    let m = khr3hv();
    let limbs = vec![
        (Limb::LHand, Point3::new(0.2, -0.02, 1.5)),
        (Limb::LFoot, Point3::new(0.2, -0.02, 0.1)),
    ];
    let robot = ClimbingRobot::new(m.clone()).unwrap();
    let req = HangRequest::new(&robot, limbs, robot.hang_q());
    let e = climb_robot::hang(&robot, &req).unwrap_err();
    let cause = std::error::Error::source(&e).map(|s| s.to_string());
    assert!(
        cause
            .as_deref()
            .is_some_and(|c| c.contains("not reachable")),
        "{e}: {cause:?}"
    );
}
