//! Helpers shared by the simulator's tests.
#![allow(dead_code)]

use climb_model::{LoadOptions, Model};
use climb_scene::Scene;
use std::path::PathBuf;

/// A file of the repository, from the crate's folder.
pub fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path)
}

/// A shipped scene and its robot.
pub fn scene(name: &str) -> (Model, Scene) {
    let scene = Scene::from_file(repo(name)).expect("shipped scene loads");
    let model =
        Model::from_urdf_file(scene.urdf_path(), &LoadOptions::default()).expect("robot loads");
    (model, scene)
}

/// The hang scene turned into a fixed-base bench: no grips, the pelvis pinned well away from
/// the wall, joints at `joints_deg` (on top of the preferred posture).
pub fn fixed_base_bench(joints_deg: &[(&str, f64)]) -> (Model, Scene, climb_sim::SimOptions) {
    let (model, mut scene) = scene("scenes/hang.toml");
    scene.robot.start_holds.clear();
    scene.robot.base_position_m = Some([0.455, -0.35, 0.5]);
    for (j, v) in joints_deg {
        scene.robot.joints_deg.insert(j.to_string(), *v);
    }
    let options = climb_sim::SimOptions {
        fixed_base: true,
        ..Default::default()
    };
    (model, scene, options)
}
