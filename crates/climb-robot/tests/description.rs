//! Climbing descriptions: the shipped ones fit their URDFs, and a bad description gets an
//! error that names the file, the line and the value.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use climb_model::{LoadOptions, Model};
use climb_robot::{ClimbingRobot, ContactKind, Description, Limb, khr3hv};
use nalgebra::Vector3;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn load(urdf: &str) -> Model {
    Model::from_urdf_file(repo().join(urdf), &LoadOptions::default()).unwrap()
}

/// The KHR-3HV's description with `from` replaced by `to` (once), parsed and checked.
fn khr_edited(from: &str, to: &str) -> String {
    let text = khr3hv::DESCRIPTION_TOML;
    assert_eq!(text.matches(from).count(), 1, "{from:?} occurs once");
    let edited = text.replacen(from, to, 1);
    let path = Path::new("edited.climb.toml");
    let model = load("urdf/khr3hv.urdf");
    match Description::parse(path, &edited).and_then(|d| d.check(&model)) {
        Ok(()) => panic!("{from:?} → {to:?} was accepted"),
        Err(e) => e.to_string(),
    }
}

/// The line of `needle` in the edited KHR-3HV description.
fn line_of(edited_needle: &str, from: &str, to: &str) -> usize {
    let edited = khr3hv::DESCRIPTION_TOML.replacen(from, to, 1);
    let at = edited
        .find(edited_needle)
        .expect("needle in the edited text");
    edited[..at].matches('\n').count() + 1
}

#[test]
fn the_khr3hv_description_fits_its_urdf_and_keeps_its_postures() {
    let m = load("urdf/khr3hv.urdf");
    let d = khr3hv::description();
    d.check(&m).unwrap();
    assert_eq!(
        d.limbs.clone().map(|l| l.name),
        Limb::NAMES.map(String::from)
    );
    let robot = ClimbingRobot::new(m.clone()).unwrap();
    assert_eq!(robot.contact(Limb::RHand), ContactKind::Hook);
    assert_eq!(robot.contact(Limb::LFoot), ContactKind::Foot);
    assert_eq!(d.goal_limbs, vec![Limb::RHand]);
    let q = robot.hang_q();
    assert_eq!(q[m.dof_index("r_shoulder_pitch").unwrap()], 2.6);
    assert_eq!(q[m.dof_index("l_knee_pitch").unwrap()], 0.7);
    let reach = d.reach_q(&m);
    assert_eq!(
        reach[m.dof_index("r_hip_pitch").unwrap()],
        90f64.to_radians()
    );
    assert_eq!(
        robot.locked_dofs(),
        vec![
            m.dof_index("neck_yaw").unwrap(),
            m.dof_index("waist_yaw").unwrap()
        ]
    );
    // Facing the wall: yaw 90°, the robot's forward x along world +Y.
    let x = robot.facing_wall() * Vector3::x();
    assert!((x - Vector3::y()).norm() < 1e-15);
    // The file on disk is the one built in.
    let disk = Description::from_file(&repo().join("urdf/khr3hv.climb.toml")).unwrap();
    assert_eq!(disk.limbs, d.limbs);
    assert_eq!(disk.hang_posture, d.hang_posture);
    // As the fallback of any URDF it checks links, not the robot's name.
    assert_eq!(disk.robot.as_deref(), Some("khr3hv"));
    assert_eq!(d.robot, None);
}

#[test]
fn the_quadruped_description_fits_its_urdf_and_faces_the_wall_with_its_belly() {
    let m = Arc::new(load("urdf/quadruped.urdf"));
    let robot = ClimbingRobot::for_model(Arc::clone(&m)).unwrap();
    let d = robot.description();
    assert_eq!(d.robot.as_deref(), Some("quadruped"));
    assert_eq!(
        Limb::ALL.map(|l| robot.limb_name(l).to_string()),
        ["lf", "rf", "lh", "rh"].map(String::from)
    );
    for l in Limb::ALL {
        let want = if l.is_upper() {
            ContactKind::Hook
        } else {
            ContactKind::Foot
        };
        assert_eq!(robot.contact(l), want);
        assert_eq!(robot.chain(l).unwrap().dofs.len(), 3);
    }
    assert!(robot.locked_dofs().is_empty());
    let r = robot.facing_wall();
    assert!(
        (r * Vector3::z() + Vector3::y()).norm() < 1e-12,
        "belly to the wall"
    );
    assert!(
        (r * Vector3::x() - Vector3::z()).norm() < 1e-12,
        "front limbs up"
    );
    assert!(
        (r * Vector3::y() + Vector3::x()).norm() < 1e-12,
        "left to −X"
    );
    assert_eq!(d.limb_named("rh"), Some(Limb::RFoot));
    assert_eq!(d.limb_named("r_foot"), Some(Limb::RFoot));
    assert_eq!(d.limb_named("r_hand_hook"), None);
}

#[test]
fn a_missing_link_is_named_with_its_file_line_and_value() {
    let e = khr_edited("frame = \"r_hand_hook\"", "frame = \"r_claw\"");
    let line = line_of("r_claw", "frame = \"r_hand_hook\"", "frame = \"r_claw\"");
    assert!(
        e.starts_with(&format!(
            "edited.climb.toml:{line}: limbs[1].frame = \"r_claw\""
        )),
        "{e}"
    );
    assert!(e.contains("has no link of this name"), "{e}");
}

#[test]
fn a_root_that_is_not_above_the_frame_is_an_error() {
    let e = khr_edited(
        "root = \"pelvis\"\nframe = \"l_foot_sole\"",
        "root = \"chest\"\nframe = \"l_foot_sole\"",
    );
    assert!(e.contains("limbs[2].root = \"chest\""), "{e}");
    assert!(
        e.contains("not an ancestor of the limb's frame `l_foot_sole`"),
        "{e}"
    );
}

#[test]
fn two_limbs_sharing_joints_is_an_error() {
    let e = khr_edited(
        "frame = \"l_foot_sole\"\nreach_origin = \"l_thigh_link\"",
        "frame = \"l_hand_hook\"\nreach_origin = \"l_thigh_link\"",
    );
    assert!(e.contains("limbs[2].frame = \"l_hand_hook\""), "{e}");
    assert!(
        e.contains("shares the joint") && e.contains("limbs[0] (`l_hand`)"),
        "{e}"
    );
}

#[test]
fn an_unknown_contact_kind_is_a_parse_error_at_its_line() {
    let e = khr_edited(
        "frame = \"r_foot_sole\"\nreach_origin = \"r_thigh_link\"\ncontact = \"foot\"",
        "frame = \"r_foot_sole\"\nreach_origin = \"r_thigh_link\"\ncontact = \"suction\"",
    );
    let line = line_of(
        "\"suction\"",
        "frame = \"r_foot_sole\"\nreach_origin = \"r_thigh_link\"\ncontact = \"foot\"",
        "frame = \"r_foot_sole\"\nreach_origin = \"r_thigh_link\"\ncontact = \"suction\"",
    );
    assert!(e.starts_with(&format!("edited.climb.toml:{line}:")), "{e}");
    assert!(e.contains("suction") && e.contains("hook"), "{e}");
}

#[test]
fn fewer_than_three_limbs_or_more_than_four_are_refused() {
    let text = khr3hv::DESCRIPTION_TOML;
    let starts: Vec<usize> = text.match_indices("[[limbs]]").map(|(i, _)| i).collect();
    let end = text.find("[hang_posture_rad]").unwrap();
    let two = format!("{}{}", &text[..starts[2]], &text[end..]);
    let e = Description::parse(Path::new("two.climb.toml"), &two)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("limbs = 2 limbs") && e.contains("at least 3"),
        "{e}"
    );
    let five = format!(
        "{}{}{}",
        &text[..end],
        text[starts[3]..end].replace("r_foot", "tail"),
        &text[end..]
    );
    let e = Description::parse(Path::new("five.climb.toml"), &five)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("limbs = 5 limbs") && e.contains("4 limbs"),
        "{e}"
    );
}

#[test]
fn other_bad_values_are_named() {
    let e = khr_edited("goal_limbs = [\"r_hand\"]", "goal_limbs = [\"tail\"]");
    assert!(
        e.contains("goal_limbs = \"tail\"") && e.contains("no limb has this name"),
        "{e}"
    );
    let e = khr_edited("robot = \"khr3hv\"", "robot = \"atlas\"");
    assert!(
        e.contains("robot = \"atlas\"") && e.contains("`khr3hv`"),
        "{e}"
    );
    let e = khr_edited("\"neck_yaw\", \"waist_yaw\"", "\"neck_yaw\", \"hip_twist\"");
    assert!(e.contains("locked_joints[1] = \"hip_twist\""), "{e}");
    let e = khr_edited("l_knee_pitch = 0.7", "l_knee_bend = 0.7");
    assert!(e.contains("hang_posture_rad.l_knee_bend"), "{e}");
    let e = khr_edited("name = \"r_foot\"", "name = \"l_foot\"");
    assert!(
        e.contains("limbs[3].name = \"l_foot\"") && e.contains("same name"),
        "{e}"
    );
    // Files read a slot's name as that slot's, and use names as column prefixes.
    let e = khr_edited("name = \"l_hand\"", "name = \"r_hand\"");
    assert!(
        e.contains("limbs[0].name = \"r_hand\"") && e.contains("name of slot 1"),
        "{e}"
    );
    let e = khr_edited("name = \"r_foot\"", "name = \"right foot\"");
    assert!(
        e.contains("limbs[3].name = \"right foot\"") && e.contains("column prefix"),
        "{e}"
    );
    let e = khr_edited(
        "lower_spacing_m = [0.03, 0.16]",
        "lower_spacing_m = [0.16, 0.03]",
    );
    assert!(
        e.contains("planning.lower_spacing_m = [0.16, 0.03]") && e.contains("least first"),
        "{e}"
    );
    let e = khr_edited(
        "relaxed_upper_lower_span_m = 0.21",
        "relaxed_upper_lower_span_m = 0.3",
    );
    assert!(e.contains("must not exceed upper_lower_span_m"), "{e}");
    let e = khr_edited("max_move_m = 0.2", "max_move_m = -0.2");
    assert!(e.contains("planning.max_move_m = -0.2"), "{e}");
}

#[test]
fn planning_scale_defaults_are_the_khr3hvs() {
    // A description without `[planning]` plans at the KHR-3HV's scale, which its own file
    // writes out in full.
    let d = khr3hv::description();
    assert_eq!(d.planning, climb_robot::PlanningScale::default());
    let cut = khr3hv::DESCRIPTION_TOML;
    let without = &cut[..cut
        .find("\n# The contact planner's robot-scale settings")
        .unwrap()];
    let p = Description::parse(std::path::Path::new("t.climb.toml"), without).unwrap();
    assert_eq!(p.planning, climb_robot::PlanningScale::default());
}
