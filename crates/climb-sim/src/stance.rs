//! The initial pose of a simulation: the robot placed so that its limb frames sit on the
//! scene's start holds (whole-body stance solver of `climb_model::ik`), or at the scene's
//! base pose and joint angles when no start holds are given.

use climb_model::khr3hv::LIMB_FRAMES;
use climb_model::{LinkId, Model, ik};
use climb_scene::{LIMBS, Scene};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use crate::error::SimError;

/// The stance solver stops when every limb frame is this close to its ring centre, m (far
/// below the capture radius, well above f32 rounding of 0.5 m coordinates, 3e-8 m).
pub const STANCE_TOLERANCE_M: f64 = 1e-5;
/// Iteration cap of the stance solver (it converges in tens of iterations when reachable).
const STANCE_MAX_ITERATIONS: usize = 500;
/// Seed distance of the pelvis from the wall face, m (the torso's half depth is 0.033 m).
const SEED_WALL_DISTANCE_M: f64 = 0.075;

/// A solved initial pose.
#[derive(Debug, Clone)]
pub struct InitialStance {
    pub world_from_root: Isometry3<f64>,
    pub q: Vec<f64>,
    /// Largest distance of a limb frame from its start hold's ring centre, m.
    pub max_error_m: f64,
}

/// The four limb frames (`LIMBS` order) as model links.
pub fn limb_frames(model: &Model) -> Result<Vec<(&'static str, LinkId)>, SimError> {
    LIMBS
        .iter()
        .map(|limb| {
            let frame = LIMB_FRAMES
                .iter()
                .find(|(l, _)| l == limb)
                .map(|(_, f)| *f)
                .expect("LIMB_FRAMES names every limb");
            Ok((*limb, model.link_id(frame)?))
        })
        .collect()
}

/// The climbing posture the stance solver is pulled toward (arms raised forward, elbows and
/// knees slightly bent), by joint name, rad; joints not listed prefer 0.
pub const PREFERRED_POSTURE: [(&str, f64); 14] = [
    ("r_shoulder_pitch", 2.6),
    ("l_shoulder_pitch", 2.6),
    ("r_shoulder_roll", 0.15),
    ("l_shoulder_roll", 0.15),
    ("r_elbow_pitch", -0.4),
    ("l_elbow_pitch", -0.4),
    ("r_hip_pitch", 0.35),
    ("l_hip_pitch", 0.35),
    ("r_knee_pitch", 0.7),
    ("l_knee_pitch", 0.7),
    ("r_ankle_pitch", 0.35),
    ("l_ankle_pitch", 0.35),
    ("r_hip_roll", 0.05),
    ("l_hip_roll", 0.05),
];

/// The preferred posture with the scene's `robot.joints_deg` on top.
pub fn preferred_q(model: &Model, scene: &Scene) -> Result<Vec<f64>, SimError> {
    let mut q = model.zero_q();
    for (name, v) in PREFERRED_POSTURE {
        if let Ok(d) = model.dof_index(name) {
            q[d] = v;
        }
    }
    for (name, deg) in &scene.robot.joints_deg {
        let d = model.dof_index(name).map_err(|_| SimError::BadInput {
            path: scene.path.clone(),
            key: format!("robot.joints_deg.{name}"),
            value: deg.to_string(),
            message: "the robot has no movable joint of this name".into(),
        })?;
        q[d] = deg.to_radians();
    }
    Ok(q)
}

fn base_rotation(scene: &Scene) -> UnitQuaternion<f64> {
    let [r, p, y] = scene.robot.base_rpy_deg;
    UnitQuaternion::from_euler_angles(r.to_radians(), p.to_radians(), y.to_radians())
}

/// Solve the initial pose of a scene.
pub fn initial_stance(model: &Model, scene: &Scene) -> Result<InitialStance, SimError> {
    let q_pref = preferred_q(model, scene)?;
    let rot = base_rotation(scene);
    if scene.robot.start_holds.is_empty() {
        let p = scene
            .robot
            .base_position_m
            .unwrap_or([scene.wall.width_mm / 2000.0, -0.15, 0.3]);
        return Ok(InitialStance {
            world_from_root: Isometry3::from_parts(Translation3::new(p[0], p[1], p[2]), rot),
            q: q_pref,
            max_error_m: 0.0,
        });
    }
    let holds = scene.holds_world();
    let frames = limb_frames(model)?;
    let mut targets = Vec::new();
    let mut hand_z = Vec::new();
    let mut foot_z = Vec::new();
    let mut xs = Vec::new();
    for (limb, hold) in &scene.robot.start_holds {
        let p = holds
            .iter()
            .find(|(id, _)| id == hold)
            .map(|(_, p)| *p)
            .expect("the scene validated its start holds");
        let link = frames
            .iter()
            .find(|(l, _)| l == limb)
            .map(|(_, id)| *id)
            .expect("the scene validated its limbs");
        targets.push(ik::StanceTarget {
            link,
            point_in_link: Point3::origin(),
            world_target: p,
        });
        if limb.ends_with("hand") {
            hand_z.push(p.z);
        } else {
            foot_z.push(p.z);
        }
        xs.push(p.x);
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let seed_pos = match scene.robot.base_position_m {
        Some(p) => Vector3::new(p[0], p[1], p[2]),
        None => {
            let z = if !foot_z.is_empty() {
                mean(&foot_z) + 0.14
            } else {
                mean(&hand_z) - 0.33
            };
            Vector3::new(mean(&xs), -SEED_WALL_DISTANCE_M, z)
        }
    };
    let locked: Vec<usize> = ["neck_yaw", "waist_yaw"]
        .iter()
        .filter_map(|n| model.dof_index(n).ok())
        .collect();
    let req = ik::StanceRequest {
        targets,
        world_from_root_seed: Isometry3::from_parts(Translation3::from(seed_pos), rot),
        q_seed: q_pref.clone(),
        q_preferred: q_pref,
        locked_dofs: locked,
        free_base: true,
        tolerance_m: STANCE_TOLERANCE_M,
        max_iterations: STANCE_MAX_ITERATIONS,
    };
    let s = ik::solve_stance(model, &req).map_err(|e| SimError::Stance {
        path: scene.path.clone(),
        message: e.to_string(),
    })?;
    Ok(InitialStance {
        world_from_root: s.world_from_root,
        q: s.q,
        max_error_m: s.max_error_m,
    })
}
