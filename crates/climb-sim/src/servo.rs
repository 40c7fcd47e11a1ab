//! The servo model of §4.4.3.2: a position + speed controller with gravity compensation and
//! angular-speed feed-forward, driving a DC motor whose available torque falls linearly from
//! the stall torque at rest to zero at the no-load speed.
//!
//! Control law of joint j (all SI):
//!
//! ```text
//! τ_j = kp (q*_j − q_j) + kd (q̇*_j − q̇_j) + τ_ff,j         (q̇* = 0 without speed feed-forward)
//! |τ_j| ≤ τ_s (1 − |q̇_j| / ω_0)   when τ_j drives the motion (τ_j q̇_j ≥ 0)
//! |τ_j| ≤ τ_s                      when it brakes it
//! ```
//!
//! τ_ff is the gravity compensation (zero when switched off), see [`gravity_compensation`].

use climb_model::{LinkId, Model};
use climb_scene::Servos;
use nalgebra::{DVector, Isometry3, Point3, Vector3};

use crate::error::SimError;

/// One servo's parameters, SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoParams {
    /// Proportional gain, N·m/rad.
    pub kp_nm_per_rad: f64,
    /// Derivative gain, N·m·s/rad.
    pub kd_nm_s_per_rad: f64,
    /// Stall torque τ_s, N·m.
    pub stall_torque_nm: f64,
    /// No-load speed ω_0, rad/s.
    pub no_load_speed_rad_s: f64,
    /// Reflected rotor inertia added to the joint, kg·m².
    pub armature_kg_m2: f64,
    /// Passive viscous damping of the joint, N·m·s/rad (the URDF's `<dynamics damping>`).
    pub damping_nm_s_per_rad: f64,
}

impl ServoParams {
    /// The largest torque the motor can give at speed `omega` in the direction of `torque`:
    /// the DC-motor line when driving, the stall torque when braking.
    pub fn available_torque(&self, omega: f64, torque: f64) -> f64 {
        if torque * omega >= 0.0 {
            self.stall_torque_nm * (1.0 - omega.abs() / self.no_load_speed_rad_s).max(0.0)
        } else {
            self.stall_torque_nm
        }
    }
}

/// The servo parameters of every DOF (in `q` order) from the scene's `[servos]` section, with
/// per-joint or per-group overrides; the passive damping defaults to the URDF's.
pub fn servo_table(
    model: &Model,
    servos: &Servos,
    scene_path: &std::path::Path,
) -> Result<Vec<ServoParams>, SimError> {
    let names = model.dof_names();
    // An override key names a joint, or a group: every joint whose name starts with `key_`
    // (`r_shoulder` → r_shoulder_pitch and r_shoulder_roll; `l` → the whole left side).
    let applies = |key: &str, joint: &str| joint == key || joint.starts_with(&format!("{key}_"));
    for key in servos.overrides.keys() {
        if !names.iter().any(|n| applies(key, n)) {
            return Err(SimError::BadInput {
                path: scene_path.to_path_buf(),
                key: format!("servos.overrides.{key}"),
                value: format!("{key:?}"),
                message: format!(
                    "no movable joint is named so or starts with `{key}_` (joints: {})",
                    names.join(", ")
                ),
            });
        }
    }
    // Broader groups first, so a joint's own entry (the longest key) wins.
    let mut keys: Vec<&String> = servos.overrides.keys().collect();
    keys.sort_by_key(|k| (k.len(), k.as_str()));
    Ok(model
        .dof_joints
        .iter()
        .map(|&jid| {
            let j = model.joint(jid);
            let mut p = ServoParams {
                kp_nm_per_rad: servos.kp_nm_per_rad,
                kd_nm_s_per_rad: servos.kd_nm_s_per_rad,
                stall_torque_nm: servos.stall_torque_nm,
                no_load_speed_rad_s: servos.no_load_speed_rad_s,
                armature_kg_m2: servos.armature_kg_m2,
                damping_nm_s_per_rad: j.damping,
            };
            for key in keys.iter().filter(|k| applies(k, &j.name)) {
                let o = &servos.overrides[*key];
                p.kp_nm_per_rad = o.kp_nm_per_rad.unwrap_or(p.kp_nm_per_rad);
                p.kd_nm_s_per_rad = o.kd_nm_s_per_rad.unwrap_or(p.kd_nm_s_per_rad);
                p.stall_torque_nm = o.stall_torque_nm.unwrap_or(p.stall_torque_nm);
                p.armature_kg_m2 = o.armature_kg_m2.unwrap_or(p.armature_kg_m2);
                p.damping_nm_s_per_rad = o.damping_nm_s_per_rad.unwrap_or(p.damping_nm_s_per_rad);
            }
            p
        })
        .collect())
}

pub use climb_model::kinematics::distribute_weight;

/// Gravity compensation torques τ_ff = G(q) − Σᵢ Jᵢ(q)ᵀ fᵢ for a robot whose root is held only
/// by its grips, fᵢ the force the hold is expected to apply at grip point i
/// ([`climb_model::Model::holding_torques_from_poses`]). With no grips (or a pinned root) it
/// is G alone.
pub fn gravity_compensation(
    model: &Model,
    poses: &[Isometry3<f64>],
    gravity: &Vector3<f64>,
    grips: &[(LinkId, Point3<f64>, Vector3<f64>)],
) -> DVector<f64> {
    model.holding_torques_from_poses(poses, gravity, grips)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torque_line_falls_to_zero_at_no_load_speed() {
        let s = ServoParams {
            kp_nm_per_rad: 6.0,
            kd_nm_s_per_rad: 0.08,
            stall_torque_nm: 1.373,
            no_load_speed_rad_s: 7.48,
            armature_kg_m2: 0.0,
            damping_nm_s_per_rad: 0.0,
        };
        assert_eq!(s.available_torque(0.0, 1.0), 1.373);
        assert!((s.available_torque(3.74, 1.0) - 0.6865).abs() < 1e-12);
        assert!((s.available_torque(-3.74, -1.0) - 0.6865).abs() < 1e-12);
        assert_eq!(s.available_torque(8.0, 1.0), 0.0);
        // Braking is limited by the stall torque, not by the line.
        assert_eq!(s.available_torque(7.0, -1.0), 1.373);
    }

    #[test]
    fn distribution_balances_weight_and_moment() {
        let pts = [
            Point3::new(0.42, -0.02, 0.6),
            Point3::new(0.49, -0.02, 0.6),
            Point3::new(0.42, -0.02, 0.2),
            Point3::new(0.49, -0.02, 0.25),
        ];
        let c = Point3::new(0.46, -0.08, 0.4);
        let wf = Vector3::new(0.0, 0.0, -14.8);
        for weights in [[1.0, 1.0, 1.0, 1.0], [1.0, 1e-3, 1.0, 1.0]] {
            let f = distribute_weight(&pts, &weights, &c, &wf);
            let sum: Vector3<f64> = f.iter().sum();
            assert!((sum + wf).norm() < 1e-9, "force balance {sum:?}");
            let m: Vector3<f64> = pts.iter().zip(&f).map(|(p, f)| (p - c).cross(f)).sum();
            assert!(m.norm() < 1e-9, "moment balance {m:?}");
        }
        let unloaded = distribute_weight(&pts, &[1.0, 1e-3, 1.0, 1.0], &c, &wf);
        assert!(
            unloaded[1].norm() < 0.01 * 14.8,
            "unloaded limb keeps {:?}",
            unloaded[1]
        );
    }
}
