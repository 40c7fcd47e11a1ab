//! The servo controller's state and law (§4.4.3.2): joint targets, the rate-limited setpoints
//! that follow them, each limb's share of the weight in the gravity compensation, and the motor
//! command of every joint. The controller's state is the controller's: the simulator asks it
//! for commands and never edits its fields.

use climb_model::LinkId;
use nalgebra::{DVector, Isometry3, Point3, Vector3};

use crate::model::SimModel;
use crate::servo::{distribute_weight, gravity_compensation};

/// Relative weight of a foot in the compensation's weight distribution (a hand's is 1); one
/// definition, in climb-scene, read by the planner too.
pub use climb_scene::world::FOOT_WEIGHT_SHARE;
/// A limb's share never drops below this in the distribution, so the weighted pseudo-inverse
/// stays well conditioned while a limb is unloaded before its release.
const MIN_SHARE: f64 = 1e-3;

/// One joint's motor command for a step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotorCommand {
    /// Position target with the feed-forward folded in, rad: kp (q* + τ_ff/kp − q) =
    /// kp (q* − q) + τ_ff.
    pub position_rad: f64,
    /// Velocity target (the setpoint's rate with speed feed-forward, else 0), rad/s.
    pub velocity_rad_s: f64,
    /// Torque bound of the DC-motor line at the joint's current speed, N·m.
    pub max_torque_nm: f64,
}

/// The controller's state. Written by the caller (targets, shares) and by [`ServoController::command`]
/// (setpoints and their rates).
#[derive(Debug, Clone, PartialEq)]
pub struct ServoController {
    /// Joint targets, rad (`q` order): where the caller wants each joint.
    pub targets: Vec<f64>,
    /// Setpoints after rate limiting, rad: what the servos are told this step.
    pub setpoints: Vec<f64>,
    /// Rate of the setpoints over the last step, rad/s (the speed feed-forward).
    pub setpoint_rates: Vec<f64>,
    /// Each limb's share of the weight in the gravity compensation, 0…1 (0 unloads it).
    pub load_shares: [f64; 4],
}

impl ServoController {
    /// A controller holding `q`.
    pub fn holding(q: &[f64]) -> ServoController {
        ServoController {
            targets: q.to_vec(),
            setpoints: q.to_vec(),
            setpoint_rates: vec![0.0; q.len()],
            load_shares: [1.0; 4],
        }
    }

    /// Advance the setpoints toward the targets (at most the no-load speed per step when
    /// rate-limited) and compute every joint's command for the state (`q`, `qd`, link `poses`)
    /// with the limbs in `gripping` (by `Limb::index`) holding the robot.
    pub fn command(
        &mut self,
        m: &SimModel,
        q: &[f64],
        qd: &[f64],
        poses: &[Isometry3<f64>],
        gripping: &[usize],
    ) -> Vec<MotorCommand> {
        let dt = m.dt_s;
        let n = m.dof();
        for d in 0..n {
            let old = self.setpoints[d];
            let mut new = self.targets[d];
            if m.options.rate_limit_setpoints {
                let max = m.servos[d].no_load_speed_rad_s * dt;
                new = old + (new - old).clamp(-max, max);
            }
            self.setpoints[d] = new;
            self.setpoint_rates[d] = (new - old) / dt;
        }
        let tau_ff = if m.gravity_compensation {
            self.feed_forward(m, poses, gripping)
        } else {
            DVector::zeros(n)
        };
        (0..n)
            .map(|d| {
                let s = &m.servos[d];
                let velocity = if m.speed_feed_forward {
                    self.setpoint_rates[d]
                } else {
                    0.0
                };
                let position = self.setpoints[d] + tau_ff[d] / s.kp_nm_per_rad;
                let predicted =
                    s.kp_nm_per_rad * (position - q[d]) + s.kd_nm_s_per_rad * (velocity - qd[d]);
                MotorCommand {
                    position_rad: position,
                    velocity_rad_s: velocity,
                    max_torque_nm: s.available_torque(qd[d], predicted),
                }
            })
            .collect()
    }

    /// Gravity compensation τ_ff = G − Σ Jᵀ f with the weight distributed over the gripping
    /// limbs by their shares (hands 1, feet [`FOOT_WEIGHT_SHARE`]).
    fn feed_forward(
        &self,
        m: &SimModel,
        poses: &[Isometry3<f64>],
        gripping: &[usize],
    ) -> DVector<f64> {
        let model = m.model();
        let active: Vec<usize> = if m.options.fixed_base {
            Vec::new()
        } else {
            gripping.to_vec()
        };
        let points: Vec<Point3<f64>> = active
            .iter()
            .map(|&k| poses[m.limb_frames[k].link.0] * m.limb_frames[k].point_in_link)
            .collect();
        let shares: Vec<f64> = active
            .iter()
            .map(|&k| {
                let limb_weight = if climb_robot::Limb::ALL[k].is_upper() {
                    1.0
                } else {
                    FOOT_WEIGHT_SHARE
                };
                (self.load_shares[k] * limb_weight).max(MIN_SHARE)
            })
            .collect();
        let cog = model
            .center_of_mass_from_poses(poses)
            .unwrap_or(Point3::origin());
        let weight: Vector3<f64> = m.gravity_m_s2 * model.total_mass();
        let forces = distribute_weight(&points, &shares, &cog, &weight);
        let grips: Vec<(LinkId, Point3<f64>, Vector3<f64>)> = active
            .iter()
            .zip(forces)
            .map(|(&k, f)| (m.limb_frames[k].link, m.limb_frames[k].point_in_link, f))
            .collect();
        gravity_compensation(model, poses, &m.gravity_m_s2, &grips)
    }
}
