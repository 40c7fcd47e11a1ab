//! The robot is drawn where its kinematics put it, and the overlays where they belong.

mod common;

use climb_model::{LoadOptions, Model};
use climb_render::frame::GripForce;
use climb_render::{BackendPreference, Frame, Overlays, RendererOptions, RobotView};
use climb_scene::Scene;
use nalgebra::Vector3;

/// Half-size of the neighbourhood searched around a projected point, px: the projection of a
/// link origin lies inside its link's silhouette or within a couple of pixels of it.
const NEAR_PX: i64 = 3;

#[test]
fn robot_and_overlays_land_where_the_kinematics_put_them() {
    let options = RendererOptions {
        msaa_samples: 1,
        shadows: false,
        ..Default::default()
    };
    let Some(mut r) = common::renderer(BackendPreference::Auto, options) else {
        return;
    };
    let scene = Scene::from_file(common::root().join("scenes/pegboard_rhsa.toml")).unwrap();
    let model = Model::from_urdf_file(scene.urdf_path(), &LoadOptions::default()).unwrap();
    let pose = climb_render::initial_pose(&climb_scene::World::from_scene(&scene), &model).unwrap();
    let links = model.link_poses(&pose.world_from_root, &pose.q).unwrap();
    let mut cam = scene.camera.clone();
    // Close on the robot so that its links span many pixels.
    let base = pose.world_from_root.translation.vector;
    cam.eye_m = [base.x, base.y - 0.9, base.z + 0.05];
    cam.target_m = [base.x, base.y, base.z];
    (cam.width_px, cam.height_px) = (240, 240);
    let camera = climb_render::scene_camera(&cam).unwrap();
    let empty = Frame::of_wall(
        camera.clone(),
        climb_render::scene_wall(&climb_scene::World::from_scene(&scene)),
    );
    let with_robot = Frame {
        robot: Some(RobotView {
            model: &model,
            world_from_link: &links,
        }),
        ..empty.clone()
    };
    let a = r.render(&empty).unwrap();
    let b = r.render(&with_robot).unwrap();
    let changed = |x: i64, y: i64| {
        (-NEAR_PX..=NEAR_PX).any(|dx| {
            (-NEAR_PX..=NEAR_PX).any(|dy| {
                let (u, v) = ((x + dx).clamp(0, 239) as u32, (y + dy).clamp(0, 239) as u32);
                a.get_pixel(u, v) != b.get_pixel(u, v)
            })
        })
    };
    // Every link with a visual shows at its projected origin.
    let mut seen = 0;
    for (link, p) in model.links.iter().zip(&links) {
        if link.visuals.is_empty() {
            continue;
        }
        let (u, v, _) = camera.project(&p.translation.vector.into()).unwrap();
        assert!(
            changed(u as i64, v as i64),
            "link `{}` projects to ({u:.0}, {v:.0}) but nothing is drawn there",
            link.name
        );
        seen += 1;
    }
    assert!(seen >= 10, "only {seen} links have visuals");
    // Far from the robot the two images agree (the robot is not drawn elsewhere).
    let (lo, hi) = model
        .geometry_bounds(
            &pose.world_from_root,
            &pose.q,
            climb_model::bounds::GeometrySet::Visual,
        )
        .unwrap()
        .unwrap();
    let (ul, vt, _) = camera
        .project(&nalgebra::Point3::new(lo.x, lo.y, hi.z))
        .unwrap();
    let (ur, vb, _) = camera
        .project(&nalgebra::Point3::new(hi.x, lo.y, lo.z))
        .unwrap();
    for (x, y, p) in b.enumerate_pixels() {
        let outside = (x as f64) < ul.min(ur) - 3.0
            || (x as f64) > ul.max(ur) + 3.0
            || (y as f64) < vt - 3.0
            || (y as f64) > vb + 3.0;
        if outside {
            assert_eq!(
                p,
                a.get_pixel(x, y),
                "pixel ({x}, {y}) changed, outside the robot's bounds"
            );
        }
    }

    // The centre of gravity marker is drawn on top, in its colour, at its projection; a grip
    // force arrow points along its force.
    let cog = model.center_of_mass_from_poses(&links).unwrap();
    let hand = links[model.link_id("r_hand_hook").unwrap().0]
        .translation
        .vector;
    let overlays = Overlays {
        cog_m: Some(cog),
        cog_path_m: vec![],
        grip_forces: vec![GripForce {
            at_m: hand.into(),
            force_n: Vector3::new(-10.0, 0.0, 0.0),
        }],
    };
    let c = r
        .render(&Frame {
            overlays,
            ..with_robot.clone()
        })
        .unwrap();
    let (u, v, _) = camera.project(&cog).unwrap();
    let px = c.get_pixel(u as u32, v as u32);
    assert!(
        px[0] > px[2] + 100 && px[1] > px[2] + 80,
        "CoG pixel {px:?} is not the marker's yellow"
    );
    // 5 cm along the arrow (half its 0.1 m length) the arrow's green shows.
    let (u, v, _) = camera
        .project(&(nalgebra::Point3::from(hand) + Vector3::new(-0.05, 0.0, 0.0)))
        .unwrap();
    let px = c.get_pixel(u as u32, v as u32);
    assert!(
        px[1] > px[0] + 60 && px[1] > px[2] + 60,
        "arrow pixel {px:?} is not green"
    );
    if std::env::var("CLIMB_RENDER_DUMP").is_ok() {
        c.save(std::env::temp_dir().join("robot-overlays.png"))
            .unwrap();
    }
}
