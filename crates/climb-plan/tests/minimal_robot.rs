//! A third robot, written here and nowhere else (issue 28): a 0.6 kg box with four 3-DOF legs
//! (yaw, lift, bend) of its own link and joint names, its URDF and climbing description
//! written by this test. The same contact planner plans one stance change for it (an upper
//! limb to the top row), and the simulator executes it with no missed or broken grip.

mod common;

use std::path::{Path, PathBuf};
use std::sync::Arc;

use climb_model::{LoadOptions, Model};
use climb_plan::contact;
use climb_robot::ClimbingRobot;
use climb_scene::Scene;

/// Hip offset from the body's centre along x and y, thigh and shin lengths, m.
const HIP_M: f64 = 0.045;
const THIGH_M: f64 = 0.09;
const SHIN_M: f64 = 0.12;
/// Masses, kg: body, hub, thigh, shin.
const MASSES_KG: [f64; 4] = [0.6, 0.05, 0.08, 0.08];

/// The limbs: name, and the hip's side along body x (up the wall) and y (left).
const LIMBS: [(&str, f64, f64); 4] = [
    ("ul", 1.0, 1.0),
    ("ur", 1.0, -1.0),
    ("ll", -1.0, 1.0),
    ("lr", -1.0, -1.0),
];

/// A link's inertial block: mass `m` at `x` along the link, a rod of length `l`.
fn inertial(m: f64, x: f64, l: f64) -> String {
    let i = m * l * l / 12.0 + 1e-6;
    format!(
        r#"<inertial><origin xyz="{x} 0 0"/><mass value="{m}"/><inertia ixx="{i}" ixy="0" ixz="0" iyy="{i}" iyz="0" izz="{i}"/></inertial>"#
    )
}

/// A link `l` long along x, with its inertia and a box collider.
fn rod(name: &str, m: f64, l: f64) -> String {
    format!(
        r#"<link name="{name}">{}<collision><origin xyz="{} 0 0"/><geometry><box size="{} 0.02 0.02"/></geometry></collision></link>"#,
        inertial(m, l / 2.0, l),
        l / 2.0 - 0.005,
        l - 0.01
    )
}

fn urdf() -> String {
    let [body, hub, thigh, shin] = MASSES_KG;
    let lim = r#"effort="4.1" velocity="4.8""#;
    let mut u = vec![
        r#"<?xml version="1.0"?>"#.to_string(),
        r#"<robot name="spider">"#.to_string(),
        format!(
            r#"<link name="body">{}<collision><geometry><box size="0.1 0.1 0.04"/></geometry></collision></link>"#,
            inertial(body, 0.0, 0.1)
        ),
    ];
    for (n, sx, sy) in LIMBS {
        let yaw = sy.atan2(sx);
        u.push(format!(
            r#"<link name="{n}_hub">{}</link>"#,
            inertial(hub, 0.0, 0.02)
        ));
        u.push(rod(&format!("{n}_thigh"), thigh, THIGH_M));
        u.push(rod(&format!("{n}_shin"), shin, SHIN_M));
        u.push(format!(r#"<link name="{n}_end"/>"#));
        u.push(format!(
            r#"<joint name="{n}_yaw" type="revolute"><parent link="body"/><child link="{n}_hub"/><origin xyz="{} {} 0" rpy="0 0 {yaw}"/><axis xyz="0 0 1"/><limit lower="-1.0" upper="1.0" {lim}/></joint>"#,
            sx * HIP_M,
            sy * HIP_M
        ));
        u.push(format!(
            r#"<joint name="{n}_lift" type="revolute"><parent link="{n}_hub"/><child link="{n}_thigh"/><axis xyz="0 -1 0"/><limit lower="-1.0" upper="1.5" {lim}/></joint>"#
        ));
        u.push(format!(
            r#"<joint name="{n}_bend" type="revolute"><parent link="{n}_thigh"/><child link="{n}_shin"/><origin xyz="{THIGH_M} 0 0"/><axis xyz="0 -1 0"/><limit lower="-2.8" upper="0" {lim}/></joint>"#
        ));
        u.push(format!(
            r#"<joint name="{n}_end_joint" type="fixed"><parent link="{n}_shin"/><child link="{n}_end"/><origin xyz="{SHIN_M} 0 0"/></joint>"#
        ));
    }
    u.push("</robot>".into());
    u.join("\n")
}

/// Its climbing description: hooks on the upper legs, feet on the lower, the body's belly to
/// the wall, and a planning scale for its 0.28 m stance.
fn description() -> String {
    let mut d = String::from(
        r#"robot = "spider"
goal_limbs = ["ul", "ur"]
facing_wall_rpy_deg = [0.0, -90.0, 90.0]
imu_link = "body"
camera_link = "body"

[stance_seed]
wall_distance_m = 0.07
above_lower_m = 0.12
below_upper_m = 0.12
"#,
    );
    for (n, _, _) in LIMBS {
        let contact = if n.starts_with('u') { "hook" } else { "foot" };
        d += &format!(
            "\n[[limbs]]\nname = \"{n}\"\nroot = \"body\"\nframe = \"{n}_end\"\nreach_origin = \"{n}_thigh\"\ncontact = \"{contact}\"\n"
        );
    }
    d += "\n[hang_posture_rad]\n";
    for (n, _, _) in LIMBS {
        d += &format!("{n}_lift = 0.5\n{n}_bend = -1.58\n");
    }
    d += r#"
[planning]
lower_spacing_m = [0.15, 0.4]
lower_spacing_preferred_m = 0.28
upper_lower_span_m = 0.2
relaxed_upper_lower_span_m = 0.16
base_distances_m = [0.05, 0.06, 0.07, 0.08, 0.09]

[servos]
stall_torque_nm = 4.1
no_load_speed_rad_s = 4.8
"#;
    d
}

/// Two rings for the lower legs, two 245 mm above them for the upper legs, and two more a row
/// (70 mm) higher: the top row, one move away.
const HOLDS_MM: [(f64, f64); 6] = [
    (315.0, 840.0),
    (595.0, 840.0),
    (315.0, 595.0),
    (595.0, 595.0),
    (315.0, 525.0),
    (595.0, 525.0),
];

fn scene_text() -> String {
    let mut s = String::from(
        r#"name = "spider"

[robot]
urdf = "spider.urdf"

[wall]
width_mm = 910
height_mm = 910
hole_pitch_mm = 35

[simulation]
dt_s = 0.002
"#,
    );
    for (x, y) in HOLDS_MM {
        s += &format!("\n[[wall.holds]]\nx_mm = {x}\ny_mm = {y}\n");
    }
    s
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn a_robot_described_in_the_test_plans_and_makes_one_stance_change() {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("minimal_robot");
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = write(&dir, "spider.urdf", &urdf());
    // Found by convention beside the URDF.
    write(&dir, "spider.climb.toml", &description());
    let scene = Scene::from_file(write(&dir, "wall.toml", &scene_text())).unwrap();
    assert_eq!(scene.description.robot.as_deref(), Some("spider"));
    assert_eq!(
        scene.servos.stall_torque_nm, 4.1,
        "the description's servos"
    );
    let model = Model::from_urdf_file(&urdf, &LoadOptions::default()).unwrap();
    let robot = ClimbingRobot::with_description(Arc::new(model), scene.description.clone())
        .expect("the description fits the URDF");

    let plan = contact::plan_scene(&robot, &scene).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        plan.stances.len(),
        2,
        "one stance change: {:?}",
        plan.stances
    );
    let (a, b) = (&plan.stances[0].holds, &plan.stances[1].holds);
    let moved: Vec<_> = a.keys().filter(|l| a[l] != b[l]).collect();
    assert_eq!(moved.len(), 1, "{a:?} → {b:?}");
    let limb = *moved[0];
    assert!(
        ["ul", "ur"].contains(&robot.limb_name(limb)),
        "a goal limb moved: {}",
        robot.limb_name(limb)
    );
    let top = contact::top_row_ids(&scene);
    assert!(top.contains(&b[&limb]), "{} ends on {:?}", limb, b[&limb]);

    let out = common::simulate_plan(&robot, &scene, &plan, None).expect("simulates");
    let bad = common::fault_events(&out);
    assert!(bad.is_empty() && !out.summary.fell, "{bad:?}");
    let g = &out.summary.final_grips;
    assert_eq!(g.len(), 4, "four grips at the end: {g:?}");
}
