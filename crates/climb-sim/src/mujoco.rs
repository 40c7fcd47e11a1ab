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
        "limbs": Limb::ALL.map(Limb::label),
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

/// The version of the Python package `mujoco`, or `None` (saying so on stdout) when
/// `python3 -c "import mujoco"` fails: the benches then print climb's figures only.
pub fn python_mujoco_version() -> Option<String> {
    let probe = std::process::Command::new("python3")
        .args(["-c", "import mujoco; print(mujoco.__version__)"])
        .output();
    match probe {
        Ok(o) if o.status.success() => Some(String::from_utf8_lossy(&o.stdout).trim().to_string()),
        _ => {
            println!(
                "mujoco: the Python package is not importable (`pip install mujoco`); climb's figures only"
            );
            None
        }
    }
}

/// Run a bench's MuJoCo script: `input` written to `<tag>.json` in a fresh temporary folder,
/// `python3 SCRIPT THAT-FILE ARGS…`, the folder removed afterwards (kept when
/// `CLIMB_BENCH_KEEP` is set). The script's stdout, or `None` (the reason printed, prefixed
/// with MuJoCo's `version`) when the input cannot be written, python3 cannot start or the
/// script fails.
pub fn run_script(
    tag: &str,
    version: &str,
    script: &Path,
    input: &Value,
    args: &[String],
) -> Option<String> {
    let dir = std::env::temp_dir().join(format!("climb-{tag}-bench-{}", std::process::id()));
    let file = dir.join(format!("{tag}.json"));
    if let Err(e) =
        std::fs::create_dir_all(&dir).and_then(|_| std::fs::write(&file, input.to_string()))
    {
        println!("mujoco {version}: cannot write {}: {e}", file.display());
        return None;
    }
    let out = std::process::Command::new("python3")
        .arg(script)
        .arg(&file)
        .args(args)
        .output();
    if std::env::var_os("CLIMB_BENCH_KEEP").is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }
    let name = script.file_name().unwrap_or_default().to_string_lossy();
    match out {
        Ok(o) if o.status.success() => Some(String::from_utf8_lossy(&o.stdout).into_owned()),
        Ok(o) => {
            println!(
                "mujoco {version}: {name} failed: {}",
                String::from_utf8_lossy(&o.stderr).trim()
            );
            None
        }
        Err(e) => {
            println!("mujoco {version}: cannot run python3: {e}");
            None
        }
    }
}
