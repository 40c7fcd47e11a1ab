//! Regenerate `urdf/khr3hv.urdf` and `assets/khr3hv/meshes/*.stl` from the robot's dimensions.
//! Run from the workspace root: `cargo run --release -p climb-robot --example gen_khr3hv`.

use std::path::Path;

fn main() -> std::io::Result<()> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    std::fs::create_dir_all(root.join("urdf"))?;
    std::fs::write(root.join("urdf/khr3hv.urdf"), climb_robot::khr3hv::urdf())?;
    let dir = root.join(climb_robot::khr3hv::MESH_DIR);
    std::fs::create_dir_all(&dir)?;
    for (name, mesh) in climb_robot::khr3hv::meshes() {
        std::fs::write(dir.join(name), mesh.to_stl_bytes())?;
    }
    println!("wrote urdf/khr3hv.urdf and {}", dir.display());
    Ok(())
}
