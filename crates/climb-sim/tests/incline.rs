//! The simulator on an inclined face (issue 26, first step): the board collider lies on the
//! face World describes, the rings (and so the grips' anchors) are where World puts the holds,
//! and the four-grip hang of `scenes/hang.toml` carries the weight on a 75° slab and a 110°
//! overhang.

mod common;

use nalgebra::{Point3, Vector3};

/// The grip forces sum to the weight within this fraction (as `tests/hang.rs`).
const WEIGHT_TOL: f64 = 0.01;
/// Force samples are judged after the grips pick up the weight, s (as `tests/hang.rs`).
const SETTLE_S: f64 = 0.05;

#[test]
fn board_and_rings_are_where_world_says() {
    for deg in [75.0, 110.0] {
        let (model, mut scene) = common::scene("scenes/hang.toml");
        scene.wall.incline_deg = deg;
        let (world, robot) = common::world(&model, &scene);
        let m = climb_sim::SimModel::new(&world, &robot, Default::default()).unwrap();
        // Every ring (its collider ring and its grip anchor) at the World's hold position.
        assert_eq!(m.holds.len(), world.holds.len());
        for h in world.holds.all() {
            assert_eq!(m.holds[&h.id], h.world_m, "{deg}°: {}", h.id);
        }
        // The board's front face: its corners on the face plane at the face points A–D.
        let w = &world.wall;
        let pose = w.boards()[0].pose();
        let (hw, ht, hh) = (w.width_m / 2.0, w.thickness_m / 2.0, w.height_m / 2.0);
        for (sx, sz, wall_mm) in [
            (-1.0, 1.0, [0.0, 0.0]),
            (1.0, 1.0, [w.width_m * 1000.0, 0.0]),
            (-1.0, -1.0, [0.0, w.height_m * 1000.0]),
            (1.0, -1.0, [w.width_m * 1000.0, w.height_m * 1000.0]),
        ] {
            let corner = pose * Point3::new(sx * hw, -ht, sz * hh);
            let want = w.face_point(wall_mm);
            assert!(
                (corner - want).norm() < 1e-12,
                "{deg}°: corner {corner:?}, want {want:?}"
            );
        }
        // Its back lies one thickness behind the face.
        let back = pose * Point3::new(0.0, ht, 0.0);
        assert!((w.profile.faces()[0].distance_m(&back) + w.thickness_m).abs() < 1e-12);
    }
    // Vertical: the board as before, translated and not turned.
    let (model, scene) = common::scene("scenes/hang.toml");
    let (world, _) = common::world(&model, &scene);
    let pose = world.wall.boards()[0].pose();
    assert!((pose.translation.vector - Vector3::new(0.455, 0.009, 0.455)).norm() < 1e-12);
    assert_eq!(pose.rotation, nalgebra::UnitQuaternion::identity());
}

/// The four-grip hang on a slab, a vertical face and an overhang: the start solves on the
/// tilted holds, every limb frame starts on its ring, no grip lets go, the grip forces sum to
/// the weight, and the load moves as physics says: the feet carry more of it the more the face
/// lies back, the hooks pull in harder the more it overhangs.
#[test]
fn a_hang_on_an_inclined_face_carries_the_weight() {
    let (mut shares, mut pulls) = (Vec::new(), Vec::new());
    for deg in [75.0, 90.0, 110.0] {
        let (model, mut scene) = common::scene("scenes/hang.toml");
        scene.wall.incline_deg = deg;
        let (world, robot) = common::world(&model, &scene);
        let start = common::start(&model, &scene);
        // The start's limb frames on their rings.
        let poses = robot
            .model()
            .link_poses(&start.world_from_root, &start.q)
            .unwrap();
        let m = climb_sim::SimModel::new(&world, &robot, Default::default()).unwrap();
        for (k, f) in m.limb_frames.iter().enumerate() {
            let id = start.grips[k].as_ref().expect("a start hold");
            let p = poses[f.link.0] * f.point_in_link;
            let d = (p - world.holds.get(id).unwrap().world_m).norm();
            assert!(
                d < world.contact.capture_radius_m,
                "{deg}°: limb {k} {d} m off {id}"
            );
        }
        let out = common::run_scene(
            &model,
            &scene,
            &common::RunOptions {
                duration_s: Some(2.0),
                ..Default::default()
            },
        )
        .expect("hang runs");
        let weight = model.total_mass() * Vector3::from(scene.simulation.gravity_m_s2);
        let mut worst: f64 = 0.0;
        let mut feet_share: f64 = 0.0;
        let n = world.wall.profile.faces()[0].normal;
        let (mut hands_out, mut feet_out) = (0.0, 0.0);
        for s in out.samples.iter().filter(|s| s.t_s >= SETTLE_S) {
            assert!(
                s.grips.iter().all(|g| g.active),
                "{deg}°: a grip let go at {} s",
                s.t_s
            );
            let sum: Vector3<f64> = s.grips.iter().map(|g| Vector3::from(g.force_n)).sum();
            worst = worst.max((sum + weight).norm() / weight.norm());
            let feet: f64 = s.grips[2..].iter().map(|g| g.force_n[2]).sum();
            feet_share = feet / -weight.z;
            // The holds' forces on the robot along the face's outward normal, N.
            let out_of = |g: &[climb_sim::GripState]| -> f64 {
                g.iter().map(|g| Vector3::from(g.force_n).dot(&n)).sum()
            };
            hands_out = out_of(&s.grips[..2]);
            feet_out = out_of(&s.grips[2..]);
        }
        shares.push(feet_share);
        println!(
            "hang at {deg}°: holds' force along the normal: hands {hands_out:.2} N, feet {feet_out:.2} N"
        );
        pulls.push(hands_out);
        println!(
            "hang at {deg}°: worst weight mismatch {:.3} %, feet carry {:.0} % of the weight at the end, fell {}",
            worst * 100.0,
            feet_share * 100.0,
            out.summary.fell
        );
        assert!(
            worst <= WEIGHT_TOL,
            "{deg}°: grip forces off the weight by {:.2} %",
            worst * 100.0
        );
        assert!(!out.summary.fell);
    }
    // The feet carry more of the weight on the slab than on the vertical face, and more there
    // than on the overhang.
    assert!(
        shares[0] > shares[1] && shares[1] > shares[2],
        "feet's shares {shares:?}"
    );
    // The hooks pull the body in toward the face, and the harder the more it overhangs
    // (measured 21 Dec 2026: 0.7, 2.8 and 5.1 N).
    assert!(
        pulls[0] < 0.0 && pulls[1] < pulls[0] && pulls[2] < pulls[1],
        "hands' pull along the normal {pulls:?}"
    );
}
