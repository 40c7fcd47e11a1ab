//! The whole-body stance solver hangs the robot on ring holds.

mod common;

use climb_model::ik;
use climb_model::nalgebra::Point3;
use common::khr3hv;

#[test]
fn four_limb_stance_on_rings() {
    let m = khr3hv();
    // Hands 140 mm apart, 420 mm above feet 70 mm apart; rings 20 mm in front of the wall face.
    let limbs = [
        ("l_hand", Point3::new(0.385, -0.02, 0.595)),
        ("r_hand", Point3::new(0.525, -0.02, 0.595)),
        ("l_foot", Point3::new(0.420, -0.02, 0.245)),
        ("r_foot", Point3::new(0.490, -0.02, 0.245)),
    ];
    let s = ik::khr3hv_stance(&m, &limbs).unwrap();
    assert!(s.max_error_m <= ik::STANCE_TOL_M);
    let poses = m.link_poses(&s.world_from_root, &s.q).unwrap();
    for (limb, p) in limbs {
        let frame = climb_model::khr3hv::LIMB_FRAMES
            .iter()
            .find(|(l, _)| *l == limb)
            .unwrap()
            .1;
        let at = poses[m.link_id(frame).unwrap().0].translation.vector;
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
    let limbs = [
        ("l_hand", Point3::new(0.2, -0.02, 1.5)),
        ("l_foot", Point3::new(0.2, -0.02, 0.1)),
    ];
    let e = ik::khr3hv_stance(&m, &limbs).unwrap_err();
    assert!(e.to_string().contains("not reachable"), "{e}");
}
