//! What MuJoCo needs to build the same robot (issue 12's side-by-side benchmarks): the part of
//! the JSON shared by the hang's export (`crates/climb-sim/benches/hang.rs` →
//! `mujoco_hang.py`) and the pegboard climb's (`crates/climb-cli/benches/pegboard.rs` →
//! `mujoco_climb.py`). Each bench adds its targets and grips.

use std::path::Path;

use climb_robot::Limb;
use serde_json::{Value, json};

use crate::model::SimModel;
use crate::sim::SimState;

/// The robot of `m` in `state` as the MuJoCo scripts take it: the URDF path, the root pose
/// (`root_pos_m`, `root_quat_wxyz`), gravity, the limbs' names, and per joint (`joints`, `q`
/// order) its name, angle `q0_rad` and servo: gains, stall torque (`force_limit_nm`),
/// no-load speed, armature, passive damping.
pub fn model_json(m: &SimModel, urdf: &Path, state: &SimState) -> Value {
    let joints: Vec<Value> = m
        .model()
        .dof_names()
        .iter()
        .zip(&m.servos)
        .enumerate()
        .map(|(d, (name, s))| {
            json!({
                "name": name,
                "q0_rad": state.q[d],
                "kp_nm_per_rad": s.kp_nm_per_rad,
                "kd_nm_s_per_rad": s.kd_nm_s_per_rad,
                "force_limit_nm": s.stall_torque_nm,
                "no_load_speed_rad_s": s.no_load_speed_rad_s,
                "armature_kg_m2": s.armature_kg_m2,
                "damping_nm_s_per_rad": s.damping_nm_s_per_rad,
            })
        })
        .collect();
    let r = state.world_from_root;
    let q = r.rotation.quaternion();
    let g = m.gravity_m_s2;
    json!({
        "urdf": urdf,
        "root_pos_m": [r.translation.x, r.translation.y, r.translation.z],
        "root_quat_wxyz": [q.w, q.i, q.j, q.k],
        "gravity_m_s2": [g.x, g.y, g.z],
        "joints": joints,
        "limbs": Limb::ALL.map(|l| l.name()),
    })
}

/// The URDF link of a limb's engagement frame (the MuJoCo scripts put the grip's site at its
/// origin, `fusestatic` off).
pub fn limb_link(m: &SimModel, limb: Limb) -> String {
    m.model().link(m.robot.frame(limb)).name.clone()
}

/// The contacts climb's engine models (`engine.rs`), for a MuJoCo replay that turns them on:
/// the board (`board_size_m` full extents x, y, z and `board_centre_m`; the rings collide with
/// nothing, the hooks' and feet's contact with them is the grip), friction 0.5, the URDF links
/// whose collision shapes touch the board (`contact_links`: all but those merged into a limb's
/// engaging link; mesh shapes are left out by climb), and whether links also touch each other
/// (`self_collision`).
pub fn contacts_json(m: &SimModel) -> Value {
    let model = m.model();
    let engaging: Vec<climb_model::LinkId> = m.limb_frames.iter().map(|f| f.link).collect();
    let links: Vec<&str> = model
        .links
        .iter()
        .enumerate()
        .filter(|(i, l)| !l.collisions.is_empty() && !engaging.contains(&m.merged_into[*i].0))
        .map(|(_, l)| l.name.as_str())
        .collect();
    let w = &m.wall;
    json!({
        "board_size_m": [w.width_m, w.thickness_m, w.height_m],
        "board_centre_m": [w.width_m / 2.0, w.thickness_m / 2.0, w.bottom_m + w.height_m / 2.0],
        "friction": 0.5,
        "contact_links": links,
        "self_collision": m.self_collision != climb_scene::SelfCollision::None,
    })
}
