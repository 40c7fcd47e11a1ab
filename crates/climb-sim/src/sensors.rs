//! The robot's simulated sensors (`[sensors]`, see `climb_scene::sensors` for the figures and
//! their sources): joint encoders, a force/torque sensor at each limb's engagement frame and an
//! IMU, read after every physics step from the simulator's state with seeded noise.
//!
//! - Encoders: each joint's angle rounded to the encoder's count.
//! - Force/torque: the wrench the hold applies to the limb through its grip, in the frame of the
//!   limb's engagement link, at the engagement point; zero (plus noise) while the limb grips
//!   nothing. A grip is a ball joint, so its torque is zero: the torque channels carry noise
//!   only. Contacts of the limb's links with the board are not part of the reading.
//! - IMU: the orientation of its link with a small random rotation; the angular rate in the
//!   link's frame from the rotation over the step; the specific force (acceleration less
//!   gravity) in the link's frame from the second difference of the link origin's position.
//!   Both add a bias drawn once a run and white noise. The first step after a start has no
//!   history and reads the robot at rest.

use climb_model::LinkId;
use climb_robot::ClimbingRobot;
use climb_scene::Sensors;
use climb_scene::rng::SplitMix64;
use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use crate::error::SimError;

/// The sensors of a simulation model, in SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorModel {
    pub seed: u64,
    /// One encoder count, rad (0: exact).
    pub encoder_resolution_rad: f64,
    pub force_sigma_n: f64,
    pub force_resolution_n: f64,
    pub torque_sigma_nm: f64,
    pub torque_resolution_nm: f64,
    /// The link the IMU is fixed to (its origin and axes are the IMU's).
    pub imu_link: LinkId,
    pub gyro_sigma_rad_s: f64,
    pub gyro_bias_sigma_rad_s: f64,
    pub accel_sigma_m_s2: f64,
    pub accel_bias_sigma_m_s2: f64,
    pub orientation_sigma_rad: f64,
}

impl SensorModel {
    /// The sensors `spec` describes on `robot`; an IMU link the robot lacks is an error naming
    /// the scene file.
    pub fn new(
        spec: &Sensors,
        robot: &ClimbingRobot,
        scene: &std::path::Path,
    ) -> Result<SensorModel, SimError> {
        let model = robot.model();
        let name = spec
            .imu_link
            .clone()
            .unwrap_or_else(|| robot.description().imu_link.clone());
        let imu_link = model.link_id(&name).map_err(|_| SimError::BadInput {
            path: scene.to_path_buf(),
            key: "sensors.imu_link".into(),
            value: format!("{name:?}"),
            message: format!("the robot `{}` has no link of this name", model.name),
        })?;
        Ok(SensorModel {
            seed: spec.seed,
            encoder_resolution_rad: spec.encoder_resolution_deg.to_radians(),
            force_sigma_n: spec.force_sigma_n,
            force_resolution_n: spec.force_resolution_n,
            torque_sigma_nm: spec.torque_sigma_nm,
            torque_resolution_nm: spec.torque_resolution_nm,
            imu_link,
            gyro_sigma_rad_s: spec.gyro_sigma_deg_s.to_radians(),
            gyro_bias_sigma_rad_s: spec.gyro_bias_sigma_deg_s.to_radians(),
            accel_sigma_m_s2: spec.accel_sigma_m_s2,
            accel_bias_sigma_m_s2: spec.accel_bias_sigma_m_s2,
            orientation_sigma_rad: spec.orientation_sigma_deg.to_radians(),
        })
    }
}

/// What the sensors read after a step.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorReadings {
    /// Encoder angle of each joint in the model's `q` order, rad.
    pub encoders_rad: Vec<f64>,
    /// Force of the hold on each limb (by `Limb::index`), engagement-link frame, N.
    pub limb_force_n: [[f64; 3]; 4],
    /// Torque of the hold on each limb about its engagement point, same frame, N·m.
    pub limb_torque_nm: [[f64; 3]; 4],
    /// The IMU's orientation estimate (world from IMU).
    pub imu_orientation: UnitQuaternion<f64>,
    /// Angular rate, IMU frame, rad/s.
    pub imu_rate_rad_s: [f64; 3],
    /// Specific force (acceleration less gravity; +9.81 up at rest), IMU frame, m/s².
    pub imu_accel_m_s2: [f64; 3],
}

/// The noise streams and the IMU's history of one simulation.
#[derive(Debug, Clone)]
pub(crate) struct SensorState {
    rng: SplitMix64,
    gyro_bias: Vector3<f64>,
    accel_bias: Vector3<f64>,
    /// The IMU link's pose at the last reading and its origin's velocity over the step before.
    last: Option<(Isometry3<f64>, Option<Vector3<f64>>)>,
}

/// What a reading is made from: the simulator's truth after a step.
pub(crate) struct Truth<'a> {
    pub q: &'a [f64],
    pub world_from_links: &'a [Isometry3<f64>],
    /// Force of the hold on each limb, world, N (zero when not gripping).
    pub grip_force_n: [Vector3<f64>; 4],
    /// Each limb's engagement link.
    pub limb_links: [LinkId; 4],
    pub gravity_m_s2: Vector3<f64>,
    pub dt_s: f64,
}

impl SensorState {
    pub(crate) fn new(m: &SensorModel) -> SensorState {
        let mut rng = SplitMix64::new(m.seed);
        let gyro_bias = normal3(&mut rng) * m.gyro_bias_sigma_rad_s;
        let accel_bias = normal3(&mut rng) * m.accel_bias_sigma_m_s2;
        SensorState {
            rng,
            gyro_bias,
            accel_bias,
            last: None,
        }
    }

    /// Read every sensor from `truth`.
    pub(crate) fn read(&mut self, m: &SensorModel, truth: &Truth) -> SensorReadings {
        let rng = &mut self.rng;
        let encoders_rad = truth
            .q
            .iter()
            .map(|q| quantise(*q, m.encoder_resolution_rad))
            .collect();
        let mut limb_force_n = [[0.0; 3]; 4];
        let mut limb_torque_nm = [[0.0; 3]; 4];
        for k in 0..4 {
            let frame = truth.world_from_links[truth.limb_links[k].0].rotation;
            let f = frame.inverse() * truth.grip_force_n[k];
            for a in 0..3 {
                let fa = f[a] + m.force_sigma_n * rng.normal();
                limb_force_n[k][a] = quantise(fa, m.force_resolution_n);
                let ta = m.torque_sigma_nm * rng.normal();
                limb_torque_nm[k][a] = quantise(ta, m.torque_resolution_nm);
            }
        }
        let pose = truth.world_from_links[m.imu_link.0];
        let (rate, velocity, accel) = match self.last {
            Some((before, v_before)) => {
                let turn = before.rotation.inverse() * pose.rotation;
                let rate = turn.scaled_axis() / truth.dt_s;
                let v = (pose.translation.vector - before.translation.vector) / truth.dt_s;
                let a = v_before.map_or(Vector3::zeros(), |vb| (v - vb) / truth.dt_s);
                (rate, Some(v), a)
            }
            None => (Vector3::zeros(), None, Vector3::zeros()),
        };
        self.last = Some((pose, velocity));
        let specific = pose.rotation.inverse() * (accel - truth.gravity_m_s2);
        let rate = rate + self.gyro_bias + normal3(rng) * m.gyro_sigma_rad_s;
        let accel = specific + self.accel_bias + normal3(rng) * m.accel_sigma_m_s2;
        let tilt = UnitQuaternion::from_scaled_axis(normal3(rng) * m.orientation_sigma_rad);
        SensorReadings {
            encoders_rad,
            limb_force_n,
            limb_torque_nm,
            imu_orientation: pose.rotation * tilt,
            imu_rate_rad_s: rate.into(),
            imu_accel_m_s2: accel.into(),
        }
    }
}

/// `v` rounded to a multiple of `count` (unchanged when `count` is 0).
fn quantise(v: f64, count: f64) -> f64 {
    if count > 0.0 {
        (v / count).round() * count
    } else {
        v
    }
}

fn normal3(rng: &mut SplitMix64) -> Vector3<f64> {
    Vector3::new(rng.normal(), rng.normal(), rng.normal())
}
