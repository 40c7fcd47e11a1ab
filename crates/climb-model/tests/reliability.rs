//! The URDF loader on hostile and third-party inputs: deep nesting, devices, huge files,
//! numbers that are not numbers, packages laid out beside the URDF, missing meshes.

use climb_model::mesh::TriMesh;
use climb_model::{LoadOptions, Model, Shape};
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("rel_{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn load(text: &str) -> Result<Model, climb_model::ModelError> {
    Model::from_urdf_str(text, Path::new("robot.urdf"), &LoadOptions::default())
}

fn write_cube(path: &Path) {
    let mut m = TriMesh::default();
    climb_model::mesh::push_box([0.0; 3], [0.1, 0.1, 0.1], &mut m);
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, m.to_stl_bytes()).unwrap();
}

#[test]
fn deep_nesting_is_refused_before_parsing() {
    // 30,000 nested elements overflowed the stack of the XML parser (exit 134).
    let n = 30_000;
    let text = format!(
        "<robot name=\"r\"><link name=\"a\"/>{}{}</robot>",
        "<x>".repeat(n),
        "</x>".repeat(n)
    );
    let m = load(&text).unwrap_err().to_string();
    assert!(
        m.starts_with("robot.urdf:1:") && m.contains("nest more than"),
        "{m}"
    );
    // The same for a COLLADA mesh.
    let d = scratch("deep_dae");
    let dae = d.join("m.dae");
    std::fs::write(
        &dae,
        format!(
            "<COLLADA>{}{}</COLLADA>",
            "<node>".repeat(n),
            "</node>".repeat(n)
        ),
    )
    .unwrap();
    let m = TriMesh::read(&dae).unwrap_err().to_string();
    assert!(m.contains("nest more than"), "{m}");
}

#[test]
fn only_regular_files_are_read() {
    let m = Model::from_urdf_file("/dev/zero", &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        m.contains("/dev/zero") && m.contains("not a regular file"),
        "{m}"
    );
    let m = TriMesh::read(Path::new("/dev/zero"))
        .unwrap_err()
        .to_string();
    assert!(m.contains("not a regular file"), "{m}");
    let d = scratch("dir");
    let m = Model::from_urdf_file(&d, &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(m.contains("folder"), "{m}");
    let m = Model::from_urdf_file(d.join("none.urdf"), &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert_eq!(m.matches("os error 2").count(), 1, "{m}");
}

#[test]
fn a_bad_number_names_the_line_element_and_attribute() {
    let text = "<robot name=\"r\">\n  <link name=\"a\">\n    <visual>\n      <origin xyz=\"0 0 zero\"/>\n      <geometry><box size=\"1 1 1\"/></geometry>\n    </visual>\n  </link>\n</robot>\n";
    let m = load(text).unwrap_err().to_string();
    assert!(
        m.contains("line 4") && m.contains("<origin") && m.contains("`xyz`"),
        "{m}"
    );
    assert!(!m.contains("invalid float literal"), "{m}");
}

#[test]
fn malformed_xml_names_the_place() {
    let m = load("<robot name=\"r\">\n<link name=\"a\">\n</robot>\n")
        .unwrap_err()
        .to_string();
    assert!(m.contains("line 3") && m.contains("malformed XML"), "{m}");
}

#[test]
fn a_package_folder_beside_the_urdf_is_found() {
    // pybullet_data's xarm layout: `xarm/xarm6.urdf` next to `xarm/xarm_description/meshes/`.
    let d = scratch("xarm");
    write_cube(&d.join("xarm_description/meshes/base.stl"));
    let urdf = d.join("xarm6.urdf");
    std::fs::write(
        &urdf,
        r#"<robot name="x"><link name="a"><visual><geometry><mesh filename="package://xarm_description/meshes/base.stl"/></geometry></visual></link></robot>"#,
    )
    .unwrap();
    let m = Model::from_urdf_file(&urdf, &LoadOptions::default()).unwrap();
    let Shape::Mesh { path, .. } = &m.links[0].visuals[0].shape else {
        panic!("a mesh")
    };
    assert!(
        path.is_file() && path.ends_with("xarm_description/meshes/base.stl"),
        "{path:?}"
    );
}

#[test]
fn package_meshes_resolves_against_the_urdfs_folder() {
    // franka_panda/panda.urdf writes `package://meshes/...` for `franka_panda/meshes/...`.
    let d = scratch("panda");
    write_cube(&d.join("meshes/link0.stl"));
    let urdf = d.join("panda.urdf");
    std::fs::write(
        &urdf,
        r#"<robot name="p"><link name="a"><visual><geometry><mesh filename="package://meshes/link0.stl"/></geometry></visual></link></robot>"#,
    )
    .unwrap();
    let m = Model::from_urdf_file(&urdf, &LoadOptions::default()).unwrap();
    let Shape::Mesh { path, .. } = &m.links[0].visuals[0].shape else {
        panic!("a mesh")
    };
    assert!(path.is_file(), "{path:?}");
}

#[test]
fn missing_meshes_can_be_warnings() {
    let d = scratch("missing");
    let urdf = d.join("r.urdf");
    std::fs::write(
        &urdf,
        r#"<robot name="p"><link name="a"><visual><geometry><mesh filename="meshes/gone.stl"/></geometry></visual></link></robot>"#,
    )
    .unwrap();
    assert!(Model::from_urdf_file(&urdf, &LoadOptions::default()).is_err());
    let opts = LoadOptions {
        allow_missing_meshes: true,
        ..LoadOptions::default()
    };
    let m = Model::from_urdf_file(&urdf, &opts).unwrap();
    assert_eq!(m.warnings.len(), 1);
    assert!(
        m.warnings[0].contains("gone.stl") && m.warnings[0].contains("not found"),
        "{:?}",
        m.warnings
    );
}
