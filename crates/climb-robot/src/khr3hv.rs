//! The Kondo KHR-3HV as modified for climbing (§3.1): the generator of `urdf/khr3hv.urdf`
//! and its visual meshes under `assets/khr3hv/meshes/`, and its two climbing postures.
//!
//! Frames: the root link `pelvis` sits at the height of the hip points; x forward, y left,
//! z up; every joint frame is parallel to the pelvis frame in the zero pose (standing straight,
//! arms hanging down). Dimensions come from Table 3.1 and the CAD cross-checks of
//! REFERENCE.md; masses from Table 3.1 spread over the links of each segment.
//!
//! Angle conventions (dissertation ↔ URDF):
//! - shoulder pitch: q = θ_diss, 0 = arm hanging down, positive raises the arm forward,
//!   180° = straight up; range 0°…210° (§3.1.4). Axis −y.
//! - elbow pitch: q = θ_diss − 180°, 0 = straight arm, the dissertation's 45°…245° (§3.1.5)
//!   becomes −135°…+65°; negative folds the forearm forward. Axis +y.
//! - shoulder roll: positive lifts the arm sideways away from the body (axis −x right, +x left).
//! - knee: positive bends the shank backwards (axis +y), 0 = straight.

use std::fmt::Write;

use climb_model::mesh::{TriMesh, push_box};

/// Name of the ROS-style package (the repository root holds its `package.xml`).
pub const PACKAGE: &str = "climb";
/// Folder of the generated meshes, relative to the package root.
pub const MESH_DIR: &str = "assets/khr3hv/meshes";

/// Servo stall torque, N·m (KRS-2552HV: 14 kgf·cm, Table 3.2).
pub const SERVO_EFFORT_NM: f64 = 14.0 * 9.80665 / 100.0;
/// Servo no-load speed, rad/s (0.14 s per 60°, Table 3.2).
pub const SERVO_VELOCITY_RAD_S: f64 = (std::f64::consts::PI / 3.0) / 0.14;

/// Lateral distance between the shoulder-pitch axes, m (CAD cross-check).
pub const SHOULDER_SPACING_M: f64 = 0.0978;
/// Lateral distance between the hip-yaw axes, m (CAD cross-check).
pub const HIP_SPACING_M: f64 = 0.0434;
/// Hip pitch axis to knee, m (CAD cross-check).
pub const THIGH_M: f64 = 0.065;
/// Knee to ankle pitch axis, m (CAD cross-check).
pub const SHANK_M: f64 = 0.065;
/// Ankle point to sole, m.
pub const ANKLE_HEIGHT_M: f64 = 0.035;
/// Shoulder point to elbow axis, m.
pub const UPPER_ARM_M: f64 = 0.070;
/// Elbow axis to the hook's engagement point, m.
pub const FOREARM_M: f64 = 0.095;
/// Height of the shoulder points above the hip points, m.
pub const SHOULDER_HEIGHT_M: f64 = 0.181;
/// Height of the hip points above the soles in the zero pose, m.
pub const HIP_HEIGHT_M: f64 = THIGH_M + SHANK_M + ANKLE_HEIGHT_M;

/// The 22 joints in REFERENCE.md order.
pub const JOINT_NAMES: [&str; 22] = [
    "neck_yaw",
    "waist_yaw",
    "r_shoulder_pitch",
    "r_shoulder_roll",
    "r_upper_arm_yaw",
    "r_elbow_pitch",
    "l_shoulder_pitch",
    "l_shoulder_roll",
    "l_upper_arm_yaw",
    "l_elbow_pitch",
    "r_hip_yaw",
    "r_hip_roll",
    "r_hip_pitch",
    "r_knee_pitch",
    "r_ankle_pitch",
    "r_ankle_roll",
    "l_hip_yaw",
    "l_hip_roll",
    "l_hip_pitch",
    "l_knee_pitch",
    "l_ankle_pitch",
    "l_ankle_roll",
];

/// A box of a link: centre in the link frame and full size, m.
pub(crate) struct BoxPart {
    pub(crate) center: [f64; 3],
    pub(crate) size: [f64; 3],
}

/// A link of a generated URDF (shared with the other robot generators).
pub(crate) struct LinkSpec {
    pub(crate) name: String,
    pub(crate) mass: f64,
    pub(crate) com: [f64; 3],
    /// Box whose solid inertia stands for the link's.
    pub(crate) inertia_box: [f64; 3],
    pub(crate) collision: Vec<BoxPart>,
    pub(crate) color: &'static str,
}

/// A joint of a generated URDF (shared with the other robot generators).
pub(crate) struct JointSpec {
    pub(crate) name: String,
    pub(crate) parent: String,
    pub(crate) child: String,
    pub(crate) xyz: [f64; 3],
    /// Roll, pitch, yaw of the joint frame in the parent's, rad.
    pub(crate) rpy: [f64; 3],
    /// None for a fixed joint.
    pub(crate) axis: Option<[f64; 3]>,
    pub(crate) lower_deg: f64,
    pub(crate) upper_deg: f64,
}

pub(crate) fn bx(center: [f64; 3], size: [f64; 3]) -> BoxPart {
    BoxPart { center, size }
}

fn deg(v: f64) -> f64 {
    v.to_radians()
}

/// The robot's links and joints.
fn spec() -> (Vec<LinkSpec>, Vec<JointSpec>) {
    let mut links = Vec::new();
    let mut joints = Vec::new();
    let link =
        |name: &str, mass: f64, com: [f64; 3], parts: Vec<BoxPart>, color: &'static str| LinkSpec {
            name: name.to_string(),
            mass,
            com,
            inertia_box: parts.first().map(|p| p.size).unwrap_or([0.01; 3]),
            collision: parts,
            color,
        };
    let joint = |name: &str,
                 parent: &str,
                 child: &str,
                 xyz: [f64; 3],
                 axis: Option<[f64; 3]>,
                 lo: f64,
                 hi: f64| JointSpec {
        name: name.to_string(),
        parent: parent.to_string(),
        child: child.to_string(),
        xyz,
        rpy: [0.0; 3],
        axis,
        lower_deg: lo,
        upper_deg: hi,
    };
    // Torso (0.678 kg) and head (0.052 kg).
    links.push(link(
        "pelvis",
        0.250,
        [0.0, 0.0, 0.0765],
        vec![bx([0.0, 0.0, 0.0765], [0.060, 0.075, 0.047])],
        "body",
    ));
    links.push(link(
        "chest",
        0.428,
        [0.0, 0.0, 0.0505],
        vec![bx([0.0, 0.0, 0.0505], [0.065, 0.075, 0.101])],
        "body",
    ));
    links.push(link(
        "head",
        0.052,
        [0.0, 0.0, 0.0175],
        vec![bx([0.0, 0.0, 0.0175], [0.040, 0.040, 0.035])],
        "head",
    ));
    joints.push(joint(
        "neck_yaw",
        "chest",
        "head",
        [0.0, 0.0, 0.101],
        Some([0.0, 0.0, 1.0]),
        -90.0,
        90.0,
    ));
    joints.push(joint(
        "waist_yaw",
        "pelvis",
        "chest",
        [0.0, 0.0, 0.100],
        Some([0.0, 0.0, 1.0]),
        -90.0,
        90.0,
    ));
    // Arms (0.126 kg each): shoulder pitch, roll and upper-arm yaw meet at the shoulder point.
    for (s, side) in [("r", -1.0), ("l", 1.0)] {
        let n = |x: &str| format!("{s}_{x}");
        links.push(link(
            &n("shoulder_link"),
            0.020,
            [0.0, 0.0, 0.0],
            vec![bx([0.0, 0.0, 0.0], [0.025, 0.020, 0.024])],
            "servo",
        ));
        links.push(link(
            &n("upper_arm_link"),
            0.045,
            [0.0, 0.0, -0.018],
            vec![bx([0.0, 0.0, -0.018], [0.024, 0.020, 0.036])],
            "servo",
        ));
        links.push(link(
            &n("upper_arm_yaw_link"),
            0.036,
            [0.0, 0.0, -0.020],
            vec![bx([0.0, 0.0, -0.020], [0.022, 0.022, 0.040])],
            "body",
        ));
        links.push(link(
            &n("forearm_link"),
            0.025,
            [0.0, 0.0, -0.050],
            vec![
                bx([0.0, 0.0, -0.040], [0.022, 0.022, 0.080]),
                // The hook of §3.1.3: a bar bent forward and up below the forearm.
                bx([0.0, 0.0, -0.0895], [0.008, 0.016, 0.019]),
                bx([0.010, 0.0, -0.1035], [0.028, 0.016, 0.005]),
                bx([0.021, 0.0, -0.097], [0.006, 0.016, 0.012]),
            ],
            "hook",
        ));
        links.push(link(&n("hand_hook"), 0.0, [0.0; 3], vec![], "hook"));
        joints.push(joint(
            &n("shoulder_pitch"),
            "chest",
            &n("shoulder_link"),
            [0.0, side * SHOULDER_SPACING_M / 2.0, 0.081],
            Some([0.0, -1.0, 0.0]),
            0.0,
            210.0,
        ));
        joints.push(joint(
            &n("shoulder_roll"),
            &n("shoulder_link"),
            &n("upper_arm_link"),
            [0.0, 0.0, 0.0],
            Some([side, 0.0, 0.0]),
            -20.0,
            180.0,
        ));
        joints.push(joint(
            &n("upper_arm_yaw"),
            &n("upper_arm_link"),
            &n("upper_arm_yaw_link"),
            [0.0, 0.0, -0.030],
            Some([0.0, 0.0, 1.0]),
            -90.0,
            90.0,
        ));
        joints.push(joint(
            &n("elbow_pitch"),
            &n("upper_arm_yaw_link"),
            &n("forearm_link"),
            [0.0, 0.0, -(UPPER_ARM_M - 0.030)],
            Some([0.0, 1.0, 0.0]),
            45.0 - 180.0,
            245.0 - 180.0,
        ));
        joints.push(joint(
            &n("hand_hook_joint"),
            &n("forearm_link"),
            &n("hand_hook"),
            [0.0, 0.0, -FOREARM_M],
            None,
            0.0,
            0.0,
        ));
    }
    // Legs (0.264 kg each): hip yaw, roll, pitch meet at the hip point; ankle pitch and roll meet.
    for (s, side) in [("r", -1.0), ("l", 1.0)] {
        let n = |x: &str| format!("{s}_{x}");
        links.push(link(
            &n("hip_yaw_link"),
            0.030,
            [0.0, 0.0, 0.053],
            vec![bx([0.0, 0.0, 0.053], [0.030, 0.030, 0.030])],
            "servo",
        ));
        links.push(link(
            &n("hip_roll_link"),
            0.042,
            [0.0, 0.0, 0.010],
            vec![bx([0.0, 0.0, 0.010], [0.035, 0.028, 0.030])],
            "servo",
        ));
        links.push(link(
            &n("thigh_link"),
            0.060,
            [0.0, 0.0, -0.0325],
            vec![bx([0.0, 0.0, -0.0325], [0.030, 0.028, 0.045])],
            "body",
        ));
        links.push(link(
            &n("shank_link"),
            0.050,
            [0.0, 0.0, -0.0325],
            vec![bx([0.0, 0.0, -0.0325], [0.030, 0.028, 0.045])],
            "body",
        ));
        links.push(link(
            &n("ankle_link"),
            0.042,
            [0.0, 0.0, 0.0],
            vec![bx([0.0, 0.0, 0.0], [0.030, 0.028, 0.025])],
            "servo",
        ));
        links.push(link(
            &n("foot_link"),
            0.040,
            [0.010, 0.0, -0.029],
            vec![bx([0.010, 0.0, -0.029], [0.090, 0.055, 0.012])],
            "foot",
        ));
        links.push(link(&n("foot_sole"), 0.0, [0.0; 3], vec![], "foot"));
        let y = side * HIP_SPACING_M / 2.0;
        joints.push(joint(
            &n("hip_yaw"),
            "pelvis",
            &n("hip_yaw_link"),
            [0.0, y, 0.0],
            Some([0.0, 0.0, 1.0]),
            -90.0,
            90.0,
        ));
        joints.push(joint(
            &n("hip_roll"),
            &n("hip_yaw_link"),
            &n("hip_roll_link"),
            [0.0, 0.0, 0.0],
            Some([side, 0.0, 0.0]),
            -30.0,
            90.0,
        ));
        joints.push(joint(
            &n("hip_pitch"),
            &n("hip_roll_link"),
            &n("thigh_link"),
            [0.0, 0.0, 0.0],
            Some([0.0, -1.0, 0.0]),
            -30.0,
            120.0,
        ));
        joints.push(joint(
            &n("knee_pitch"),
            &n("thigh_link"),
            &n("shank_link"),
            [0.0, 0.0, -THIGH_M],
            Some([0.0, 1.0, 0.0]),
            0.0,
            150.0,
        ));
        joints.push(joint(
            &n("ankle_pitch"),
            &n("shank_link"),
            &n("ankle_link"),
            [0.0, 0.0, -SHANK_M],
            Some([0.0, -1.0, 0.0]),
            -90.0,
            90.0,
        ));
        joints.push(joint(
            &n("ankle_roll"),
            &n("ankle_link"),
            &n("foot_link"),
            [0.0, 0.0, 0.0],
            Some([side, 0.0, 0.0]),
            -45.0,
            45.0,
        ));
        joints.push(joint(
            &n("foot_sole_joint"),
            &n("foot_link"),
            &n("foot_sole"),
            [0.0, 0.0, -ANKLE_HEIGHT_M],
            None,
            0.0,
            0.0,
        ));
    }
    // Joints in REFERENCE order, fixed frames after their limbs.
    let rank = |j: &JointSpec| {
        JOINT_NAMES
            .iter()
            .position(|n| *n == j.name)
            .map(|i| i as f64)
            .unwrap_or(100.0)
    };
    joints.sort_by(|a, b| rank(a).total_cmp(&rank(b)));
    (links, joints)
}

fn color_rgba(name: &str) -> &'static str {
    match name {
        "body" => "0.25 0.27 0.30 1",
        "servo" => "0.70 0.12 0.10 1",
        "head" => "0.85 0.85 0.88 1",
        "hook" => "0.75 0.76 0.78 1",
        _ => "0.20 0.20 0.22 1",
    }
}

/// A number as the generated URDFs write it: at most 6 decimals, no trailing zeros.
pub(crate) fn f(v: f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.').to_string();
    if s == "-0" { "0".into() } else { s }
}

pub(crate) fn v3(v: [f64; 3]) -> String {
    format!("{} {} {}", f(v[0]), f(v[1]), f(v[2]))
}

/// The URDF text of the robot (what `urdf/khr3hv.urdf` holds).
pub fn urdf() -> String {
    let (links, joints) = spec();
    let comment = "<!-- Kondo KHR-3HV modified for climbing (hook hands). Generated by climb-model's khr3hv module:\n     do not edit by hand; run cargo run (release) of the example gen_khr3hv in climb-model. -->\n";
    let materials = ["body", "servo", "head", "hook", "foot"].map(|m| (m, color_rgba(m)));
    urdf_document(comment, "khr3hv", &materials, |s| {
        write_links_and_joints(
            s,
            &links,
            &joints,
            MESH_DIR,
            SERVO_EFFORT_NM,
            SERVO_VELOCITY_RAD_S,
        )
    })
}

/// A generated URDF: the XML declaration, `comment` (whole lines), `<robot name="…">`, a
/// `<material>` of each (name, rgba), the elements `elements` writes, and `</robot>`.
pub(crate) fn urdf_document(
    comment: &str,
    robot: &str,
    materials: &[(&str, &str)],
    elements: impl FnOnce(&mut String),
) -> String {
    let mut s = String::new();
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str(comment);
    let _ = writeln!(s, "<robot name=\"{robot}\">");
    for (name, rgba) in materials {
        let _ = writeln!(
            s,
            "  <material name=\"{name}\"><color rgba=\"{rgba}\"/></material>"
        );
    }
    elements(&mut s);
    s.push_str("</robot>\n");
    s
}

/// Visual meshes, one per link with geometry: (file name, mesh in the link frame).
pub fn meshes() -> Vec<(String, TriMesh)> {
    box_meshes(&spec().0)
}

/// The `<link>` and `<joint>` elements of a generated URDF: box inertias from each link's mass,
/// a visual mesh `package://climb/{mesh_dir}/{link}.stl` and box collisions where the link has
/// geometry, every movable joint revolute with `effort` (N·m) and `velocity` (rad/s).
pub(crate) fn write_links_and_joints(
    s: &mut String,
    links: &[LinkSpec],
    joints: &[JointSpec],
    mesh_dir: &str,
    effort: f64,
    velocity: f64,
) {
    for l in links {
        let _ = writeln!(s, "  <link name=\"{}\">", l.name);
        if l.mass > 0.0 {
            let [a, b, c] = l.inertia_box;
            let m = l.mass;
            let (ixx, iyy, izz) = (
                m * (b * b + c * c) / 12.0,
                m * (a * a + c * c) / 12.0,
                m * (a * a + b * b) / 12.0,
            );
            let _ = writeln!(
                s,
                "    <inertial>\n      <origin xyz=\"{}\" rpy=\"0 0 0\"/>\n      <mass value=\"{}\"/>",
                v3(l.com),
                f(m)
            );
            let _ = writeln!(
                s,
                "      <inertia ixx=\"{ixx:.4e}\" ixy=\"0\" ixz=\"0\" iyy=\"{iyy:.4e}\" iyz=\"0\" izz=\"{izz:.4e}\"/>\n    </inertial>"
            );
        }
        if !l.collision.is_empty() {
            let _ = writeln!(
                s,
                "    <visual>\n      <origin xyz=\"0 0 0\" rpy=\"0 0 0\"/>\n      <geometry><mesh filename=\"package://{PACKAGE}/{mesh_dir}/{}.stl\"/></geometry>\n      <material name=\"{}\"/>\n    </visual>",
                l.name, l.color
            );
        }
        for p in &l.collision {
            let _ = writeln!(
                s,
                "    <collision>\n      <origin xyz=\"{}\" rpy=\"0 0 0\"/>\n      <geometry><box size=\"{}\"/></geometry>\n    </collision>",
                v3(p.center),
                v3(p.size)
            );
        }
        s.push_str("  </link>\n");
    }
    for j in joints {
        let kind = if j.axis.is_some() {
            "revolute"
        } else {
            "fixed"
        };
        let _ = writeln!(s, "  <joint name=\"{}\" type=\"{kind}\">", j.name);
        let _ = writeln!(
            s,
            "    <parent link=\"{}\"/>\n    <child link=\"{}\"/>",
            j.parent, j.child
        );
        let _ = writeln!(
            s,
            "    <origin xyz=\"{}\" rpy=\"{}\"/>",
            v3(j.xyz),
            v3(j.rpy)
        );
        if let Some(a) = j.axis {
            let _ = writeln!(s, "    <axis xyz=\"{}\"/>", v3(a));
            let _ = writeln!(
                s,
                "    <limit lower=\"{}\" upper=\"{}\" effort=\"{}\" velocity=\"{}\"/>",
                f(deg(j.lower_deg)),
                f(deg(j.upper_deg)),
                f(effort),
                f(velocity)
            );
            s.push_str("    <dynamics damping=\"0.01\" friction=\"0.0\"/>\n");
        }
        s.push_str("  </joint>\n");
    }
}

/// One visual mesh per link with geometry, its boxes in the link frame: (file name, mesh).
pub(crate) fn box_meshes(links: &[LinkSpec]) -> Vec<(String, TriMesh)> {
    let mut out = Vec::new();
    for l in links.iter().filter(|l| !l.collision.is_empty()) {
        let mut m = TriMesh::default();
        for p in &l.collision {
            push_box(p.center, p.size, &mut m);
        }
        out.push((format!("{}.stl", l.name), m));
    }
    out
}

/// The KHR-3HV's climbing description, `urdf/khr3hv.climb.toml` (limbs, frames, reach
/// origins, postures), built into the library: the default of a URDF without its own.
pub const DESCRIPTION_TOML: &str = include_str!("../../../urdf/khr3hv.climb.toml");

/// [`DESCRIPTION_TOML`], parsed once, without its robot name: it is the fallback of any URDF
/// that has no description of its own (a renamed or modified KHR-3HV among them), so its
/// limbs' links are checked but not the URDF's robot name.
pub fn description() -> std::sync::Arc<crate::Description> {
    static PARSED: std::sync::OnceLock<std::sync::Arc<crate::Description>> =
        std::sync::OnceLock::new();
    PARSED
        .get_or_init(|| {
            let path = std::path::Path::new("urdf/khr3hv.climb.toml");
            let mut d = crate::Description::parse(path, DESCRIPTION_TOML)
                .expect("the built-in KHR-3HV description parses (tested)");
            d.robot = None;
            std::sync::Arc::new(d)
        })
        .clone()
}

/// The hang posture of [`description`] as a joint vector of `model`.
pub fn hang_posture(model: &climb_model::Model) -> Vec<f64> {
    description().hang_q(model)
}

/// The reach posture of [`description`] as a joint vector of `model`, rad.
pub fn reach_posture(model: &climb_model::Model) -> Vec<f64> {
    description().reach_q(model)
}
