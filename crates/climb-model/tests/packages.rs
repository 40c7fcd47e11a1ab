//! Mesh paths: `package://` against the URDF's own package and extra roots, relative paths
//! against the URDF's folder; STL and OBJ meshes are read.

mod common;

use climb_model::mesh::TriMesh;
use climb_model::{LoadOptions, Model, Shape};
use std::path::{Path, PathBuf};

/// A scratch folder under the target dir, emptied first.
fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write_cube(path: &Path) {
    let mut m = TriMesh::default();
    climb_model::mesh::push_box([0.0, 0.0, 0.0], [0.1, 0.2, 0.3], &mut m);
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, m.to_stl_bytes()).unwrap();
}

const URDF: &str = r#"<robot name="p">
  <link name="base"><visual><geometry><mesh filename="package://my_robot/meshes/base.stl" scale="2 2 2"/></geometry></visual>
    <collision><geometry><mesh filename="../meshes/base.stl"/></geometry></collision></link>
</robot>"#;

#[test]
fn package_uri_resolves_against_the_urdfs_own_package() {
    let root = scratch("pkg_own");
    let pkg = root.join("src/my_robot");
    std::fs::create_dir_all(pkg.join("urdf")).unwrap();
    std::fs::write(
        pkg.join("package.xml"),
        "<package><name>my_robot</name></package>",
    )
    .unwrap();
    write_cube(&pkg.join("meshes/base.stl"));
    std::fs::write(pkg.join("urdf/p.urdf"), URDF).unwrap();
    let m = Model::from_urdf_file(pkg.join("urdf/p.urdf"), &LoadOptions::default()).unwrap();
    let Shape::Mesh { path, scale, .. } = &m.links[0].visuals[0].shape else {
        panic!("a mesh")
    };
    assert!(path.ends_with("my_robot/meshes/base.stl"), "{path:?}");
    assert_eq!(scale.x, 2.0);
    // The relative collision mesh resolves against the URDF's folder.
    let Shape::Mesh { path, .. } = &m.links[0].collisions[0].shape else {
        panic!("a mesh")
    };
    assert!(path.is_file());
    // Height of the collision mesh: 0.3 m.
    let b = m
        .geometry_bounds(
            &Default::default(),
            &[],
            climb_model::bounds::GeometrySet::Collision,
        )
        .unwrap()
        .unwrap();
    assert!((b.1.z - b.0.z - 0.3).abs() < 1e-6);
}

#[test]
fn package_uri_resolves_against_extra_roots() {
    let root = scratch("pkg_roots");
    write_cube(&root.join("share/my_robot/meshes/base.stl"));
    std::fs::create_dir_all(root.join("elsewhere/meshes")).unwrap();
    write_cube(&root.join("elsewhere/meshes/base.stl"));
    std::fs::create_dir_all(root.join("elsewhere/urdf")).unwrap();
    std::fs::write(root.join("elsewhere/urdf/p.urdf"), URDF).unwrap();
    let opts = LoadOptions {
        package_roots: vec![root.join("share")],
        ..Default::default()
    };
    let m = Model::from_urdf_file(root.join("elsewhere/urdf/p.urdf"), &opts).unwrap();
    let Shape::Mesh { path, .. } = &m.links[0].visuals[0].shape else {
        panic!("a mesh")
    };
    assert!(path.starts_with(root.join("share/my_robot")), "{path:?}");
}

#[test]
fn obj_and_ascii_stl_meshes_are_read() {
    let d = scratch("mesh_formats");
    std::fs::write(
        d.join("t.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1/1/1 2/2/2 4/4/4\n",
    )
    .unwrap();
    let m = TriMesh::read(&d.join("t.obj")).unwrap();
    assert_eq!((m.vertices.len(), m.triangles.len()), (4, 2));
    std::fs::write(d.join("t.stl"), "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid t\n").unwrap();
    let m = TriMesh::read(&d.join("t.stl")).unwrap();
    assert_eq!(m.triangles.len(), 1);
    std::fs::write(d.join("bad.obj"), "v 0 0\n").unwrap();
    assert!(
        TriMesh::read(&d.join("bad.obj"))
            .unwrap_err()
            .to_string()
            .contains("line 1")
    );
}

/// COLLADA: units, up axis and node transforms are applied (a 2 × 2 × 4 cm box, Y up, moved).
#[test]
fn collada_meshes_are_read_in_metres_z_up() {
    let d = scratch("collada");
    let dae = r##"<?xml version="1.0"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="centimeter" meter="0.01"/><up_axis>Y_UP</up_axis></asset>
  <library_geometries><geometry id="g"><mesh>
    <source id="pos"><float_array id="pa" count="24">-1 -2 -1 1 -2 -1 1 2 -1 -1 2 -1 -1 -2 1 1 -2 1 1 2 1 -1 2 1</float_array>
      <technique_common><accessor source="#pa" count="8" stride="3"/></technique_common></source>
    <vertices id="v"><input semantic="POSITION" source="#pos"/></vertices>
    <polylist count="2"><input semantic="VERTEX" source="#v" offset="0"/><vcount>4 4</vcount><p>0 1 2 3 4 5 6 7</p></polylist>
  </mesh></geometry></library_geometries>
  <library_visual_scenes><visual_scene id="s"><node><translate>0 10 0</translate><instance_geometry url="#g"/></node></visual_scene></library_visual_scenes>
</COLLADA>"##;
    std::fs::write(d.join("box.dae"), dae).unwrap();
    let m = TriMesh::read(&d.join("box.dae")).unwrap();
    assert_eq!(m.triangles.len(), 4);
    let z: Vec<f32> = m.vertices.iter().map(|v| v.z).collect();
    let (lo, hi) = z
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), v| {
            (a.min(*v), b.max(*v))
        });
    // Y up → Z up: y ∈ [−2, 2] cm moved up 10 cm becomes z ∈ [0.08, 0.12] m.
    assert!(
        (lo - 0.08).abs() < 1e-6 && (hi - 0.12).abs() < 1e-6,
        "{lo} {hi}"
    );
}
