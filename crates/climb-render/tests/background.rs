//! Single-sampled frames drawn over a reused background (the wall, its rings and the floor
//! drawn once) are the frames drawn whole: the robot, its shadow on the board and the rings,
//! and the overlays land the same, pose after pose.

mod common;

use climb_model::{LoadOptions, Model};
use climb_render::{BackendPreference, Frame, Overlays, RendererOptions, RobotView};
use climb_scene::Scene;
use nalgebra::{Translation3, Vector3};

/// Pixels that may differ between the two, as a fraction: none are expected (the same
/// shaders on the same fragments, positions declared invariant), and none differed on Mesa
/// lavapipe (December 2026); one pixel in 10⁴ allows a driver's tie between equal depths.
const MAX_DIFFERING: f64 = 1e-4;

#[test]
fn frames_over_a_reused_background_equal_frames_drawn_whole() {
    let options = |reuse_background| RendererOptions {
        msaa_samples: 1,
        shadows: true,
        reuse_background,
        ..Default::default()
    };
    let Some(mut reused) = common::renderer(BackendPreference::Auto, options(true)) else {
        return;
    };
    let Some(mut whole) = common::renderer(BackendPreference::Auto, options(false)) else {
        return;
    };
    // A vertical board, and a kicker (two panels, each taking the robot's shadow).
    for name in ["pegboard_rhsa", "kicker"] {
        compare_poses(&mut reused, &mut whole, name);
    }
}

/// Six poses of the robot on `scenes/<name>.toml`, drawn by both renderers.
fn compare_poses(
    reused: &mut climb_render::Renderer,
    whole: &mut climb_render::Renderer,
    name: &str,
) {
    let scene = Scene::from_file(common::root().join(format!("scenes/{name}.toml"))).unwrap();
    let world = climb_scene::World::from_scene(&scene);
    let model = Model::from_urdf_file(scene.urdf_path(), &LoadOptions::default()).unwrap();
    let pose = climb_render::initial_pose(&world, &model).unwrap();
    let mut cam = scene.camera.clone();
    (cam.width_px, cam.height_px) = (320, 240);
    let camera = climb_render::scene_camera(&cam).unwrap();
    let wall = climb_render::scene_wall(&world);
    // One light for every frame, as a video fixes it.
    let bounds = Frame::of_wall(camera.clone(), wall.clone()).shadow_bounds();
    let (centre, radius) = (bounds.0, bounds.1 + 0.3);
    reused.set_shadow_bounds(Some((centre, radius)));
    whole.set_shadow_bounds(Some((centre, radius)));
    let shoulder = model.dof_index("r_shoulder_pitch").unwrap();
    let mut path = Vec::new();
    for k in 0..6 {
        // The robot raised, moved across the board and its arm swung, frame by frame.
        let mut q = pose.q.clone();
        q[shoulder] = -0.5 * k as f64;
        let lift = Translation3::from(Vector3::new(0.06 * k as f64 - 0.15, 0.0, 0.08 * k as f64));
        let links = model
            .link_poses(&(lift * pose.world_from_root), &q)
            .unwrap();
        let cog = model.center_of_mass_from_poses(&links).unwrap();
        path.push(cog);
        let frame = Frame {
            robot: Some(RobotView {
                model: &model,
                world_from_link: &links,
            }),
            overlays: Overlays {
                cog_m: Some(cog),
                cog_path_m: path.clone(),
                ..Default::default()
            },
            ..Frame::of_wall(camera.clone(), wall.clone())
        };
        let (a, b) = (
            reused.render(&frame).unwrap(),
            whole.render(&frame).unwrap(),
        );
        let c = climb_render::snapshot::compare(&a, &b, 0);
        if std::env::var("CLIMB_RENDER_DUMP").is_ok() {
            let dir = std::env::temp_dir();
            a.save(dir.join(format!("background-{name}-reused-{k}.png")))
                .unwrap();
            b.save(dir.join(format!("background-{name}-whole-{k}.png")))
                .unwrap();
        }
        assert!(
            c.differing as f64 <= MAX_DIFFERING * c.total as f64,
            "{name}, frame {k}: {} of {} pixels differ (by up to {})",
            c.differing,
            c.total,
            c.max_channel_diff
        );
    }
}
