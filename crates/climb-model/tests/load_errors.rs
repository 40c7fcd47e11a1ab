//! Malformed URDFs get a clear error naming the file, the place and the value — never a panic.

mod common;

use climb_model::{LoadOptions, Model, ModelError};
use std::path::Path;

/// A two-link robot with the given extra XML inside <robot>.
fn robot(body: &str) -> String {
    format!("<?xml version=\"1.0\"?>\n<robot name=\"t\">\n{body}\n</robot>\n")
}

const LINKS: &str = r#"<link name="a"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
<link name="b"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>"#;

fn joint(name: &str, kind: &str, parent: &str, child: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#
    )
}

fn load(text: &str) -> Result<Model, ModelError> {
    Model::from_urdf_str(text, Path::new("bad.urdf"), &LoadOptions::default())
}

fn message(text: &str) -> String {
    let e = load(text).expect_err("the URDF must be refused");
    e.to_string()
}

#[test]
fn a_valid_two_link_robot_loads() {
    let m = load(&robot(&format!(
        "{LINKS}\n{}",
        joint("j", "revolute", "a", "b")
    )))
    .unwrap();
    assert_eq!(m.dof(), 1);
    assert_eq!(m.total_mass(), 2.0);
}

#[test]
fn unknown_parent_link() {
    let msg = message(&robot(&format!(
        "{LINKS}\n{}",
        joint("j", "revolute", "nope", "b")
    )));
    assert!(
        msg.contains("bad.urdf:5:1")
            && msg.contains("unknown parent link `nope`")
            && msg.contains("`j`"),
        "{msg}"
    );
}

#[test]
fn unknown_child_link() {
    let msg = message(&robot(&format!(
        "{LINKS}\n{}",
        joint("j", "revolute", "a", "ghost")
    )));
    assert!(msg.contains("unknown child link `ghost`"), "{msg}");
}

#[test]
fn cycle_is_refused() {
    let text = robot(&format!(
        "{LINKS}\n{}\n{}",
        joint("j1", "revolute", "a", "b"),
        joint("j2", "revolute", "b", "a")
    ));
    let msg = message(&text);
    assert!(
        msg.contains("cycle") || msg.contains("child of two joints"),
        "{msg}"
    );
    // A pure cycle with no second parent for any link: a → b → c → a is impossible without a
    // link having two parents or no root, so also check the no-root form.
    let three = robot(&format!(
        "{LINKS}\n<link name=\"c\"/>\n{}\n{}\n{}",
        joint("j1", "revolute", "a", "b"),
        joint("j2", "revolute", "b", "c"),
        joint("j3", "revolute", "c", "a")
    ));
    let msg = message(&three);
    assert!(msg.contains("cycle"), "{msg}");
}

#[test]
fn two_roots_are_refused() {
    let msg = message(&robot(LINKS));
    assert!(
        msg.contains("2 root links") && msg.contains("`a`") && msg.contains("`b`"),
        "{msg}"
    );
}

#[test]
fn missing_mesh_names_the_uri_and_where_it_looked() {
    let text = robot(
        r#"<link name="a"><visual><geometry><mesh filename="package://nopkg/meshes/arm.stl"/></geometry></visual></link>"#,
    );
    let msg = message(&text);
    assert!(
        msg.contains("mesh `package://nopkg/meshes/arm.stl`")
            && msg.contains("link `a`")
            && msg.contains("looked for"),
        "{msg}"
    );
    let rel = robot(
        r#"<link name="a"><collision><geometry><mesh filename="meshes/missing.stl"/></geometry></collision></link>"#,
    );
    assert!(message(&rel).contains("meshes/missing.stl"));
}

#[test]
fn non_positive_mass_is_refused() {
    let text = robot(
        r#"<link name="a"><inertial><mass value="-0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>"#,
    );
    let msg = message(&text);
    assert!(
        msg.contains("bad.urdf:3:") && msg.contains("non-positive mass `-0.5`"),
        "{msg}"
    );
    let zero = robot(
        r#"<link name="a"><inertial><mass value="0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>"#,
    );
    assert!(message(&zero).contains("non-positive mass `0`"));
}

#[test]
fn impossible_inertia_is_refused() {
    let text = robot(
        r#"<link name="a"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="-0.01" iyz="0" izz="0.01"/></inertial></link>"#,
    );
    assert!(
        message(&text).contains("one is negative"),
        "{}",
        message(&text)
    );
    // A placeholder inertia that breaks the triangle inequality loads, with a warning.
    let text = robot(
        r#"<link name="a"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.5"/></inertial></link>"#,
    );
    let m = load(&text).unwrap();
    assert!(
        m.warnings.len() == 1 && m.warnings[0].contains("triangle inequality"),
        "{:?}",
        m.warnings
    );
}

#[test]
fn non_finite_numbers_are_refused() {
    let text = robot(&format!(
        "{LINKS}\n<joint name=\"j\" type=\"revolute\"><origin xyz=\"0 NaN 0\"/><parent link=\"a\"/><child link=\"b\"/><axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>"
    ));
    let msg = message(&text);
    assert!(msg.contains("non-finite") && msg.contains("`j`"), "{msg}");
    let inf_mass = robot(
        r#"<link name="a"><inertial><mass value="inf"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>"#,
    );
    assert!(message(&inf_mass).contains("non-finite value `inf`"));
}

#[test]
fn unknown_joint_type_is_refused() {
    let msg = message(&robot(&format!(
        "{LINKS}\n{}",
        joint("j", "hinge", "a", "b")
    )));
    assert!(
        msg.contains("unknown joint type `hinge`") && msg.contains("line 5, column 17"),
        "{msg}"
    );
}

#[test]
fn unsupported_joint_type_is_refused() {
    let msg = message(&robot(&format!(
        "{LINKS}\n{}",
        joint("j", "planar", "a", "b")
    )));
    assert!(
        msg.contains("type `planar`") && msg.contains("does not support"),
        "{msg}"
    );
}

#[test]
fn malformed_xml_is_refused() {
    let e = load("<robot name=\"x\"><link name=\"a\"></robot>").unwrap_err();
    assert!(matches!(e, ModelError::Parse { .. }), "{e}");
}

#[test]
fn stray_text_names_the_place_and_the_element() {
    // The fuzzer's case: another format's lines pasted into a link's geometry.
    let links = LINKS.replacen(
        "</inertial></link>",
        "</inertial><collision><geometry><box size=\"1 1 1\"/>\n[[wall.holds]]\nx_mm = 35\n</geometry></collision></link>",
        1,
    );
    let text = robot(&format!("{links}\n{}", joint("j", "revolute", "a", "b")));
    let msg = message(&text);
    assert!(
        msg.contains("bad.urdf")
            && msg.contains("line 4, column 1:")
            && msg.contains("[[wall.holds]]")
            && msg.contains("inside `<geometry>`")
            && !msg.contains("XmlEvent"),
        "{msg}"
    );
}

#[test]
fn an_empty_geometry_names_the_place_and_the_element() {
    // The fuzzer's case: a `<geometry>` whose shape was cut out.
    let links = LINKS.replacen(
        "</inertial></link>",
        "</inertial><collision>\n<geometry></geometry></collision></link>",
        1,
    );
    let text = robot(&format!("{links}\n{}", joint("j", "revolute", "a", "b")));
    let msg = message(&text);
    assert!(
        msg.contains("bad.urdf")
            && msg.contains("line 4, column 1:")
            && msg.contains("`<geometry>` has no child element")
            && !msg.contains("XmlEvent"),
        "{msg}"
    );
}

#[test]
fn a_missing_file_is_an_io_error() {
    let e = Model::from_urdf_file("/nonexistent/robot.urdf", &LoadOptions::default()).unwrap_err();
    assert!(e.to_string().contains("/nonexistent/robot.urdf"));
}

#[test]
fn lenient_loading_turns_placeholder_inertials_into_warnings() {
    let zero = robot(
        r#"<link name="a"><inertial><mass value="0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial><visual><geometry><box size="1 1 1"/></geometry><material name="m"><texture /></material></visual></link>"#,
    );
    let opts = LoadOptions {
        lenient_inertials: true,
        ..Default::default()
    };
    let m = Model::from_urdf_str(&zero, Path::new("z.urdf"), &opts).unwrap();
    assert_eq!(m.links[0].inertial.mass_kg, 0.0);
    assert!(m.warnings[0].contains("massless frame"), "{:?}", m.warnings);
    let negative = robot(
        r#"<link name="a"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="-0.01" iyz="0" izz="0.01"/></inertial></link>"#,
    );
    let m = Model::from_urdf_str(&negative, Path::new("n.urdf"), &opts).unwrap();
    assert!(m.warnings[0].contains("negative principal moment"));
}
