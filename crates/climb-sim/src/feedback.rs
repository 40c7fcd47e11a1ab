//! Feedback on the robot's sensors (`[control] feedback`): with `head_camera`, [`LOOK_LEAD_S`]
//! before each planned grip the head camera sees the hold, and the reach is re-solved so the
//! limb ends where the hold is seen, the change blended in over the rest of the reach.
//!
//! The correction is computed from sensor signals and the plan only ([`reach_correction`]):
//! the encoders' angles, the hold as the camera sees it (in the camera's frame, with noise that
//! grows with the square of the distance, the Kinect's law) and the plan's joint angles at the
//! grip. The simulator's truth enters only through what the camera sees.

use climb_model::LinkId;
use climb_robot::{ClimbingRobot, Limb};
use climb_scene::rng::SplitMix64;
use nalgebra::{Isometry3, Matrix3, Point3, Vector3};

use crate::error::SimError;

/// The head camera looks at a hold this long before its planned grip, s: the end of the
/// reach, when the limb is already close to the hold (a reach lasts 2–3 s).
pub const LOOK_LEAD_S: f64 = 0.4;
/// A correction fades out over this after the limb's release, s.
pub const FADE_S: f64 = 0.5;
/// A hold seen farther than this from where the plan puts the limb is not chased, m: past it
/// the camera saw another hold or the plan is wrong, which a re-plan handles.
pub const MAX_CORRECTION_M: f64 = 0.04;
/// A hold seen closer than this to where the plan puts the limb is left alone, m: the hook's
/// clearance in a ring (6.5 mm) and a sole's rest (14.5 mm) take it, and a correction that
/// small near a straight elbow would turn joints by degrees for nothing.
pub const MIN_CORRECTION_M: f64 = 0.0015;
/// A grip made on a hold the camera saw at least this far from where the plan put the limb
/// is a re-plan's trigger under `planning.recovery`, m: a correction is a constant offset of
/// the limb's joints, right at the grip but not as the rest of the plan moves the body on the
/// hold it believed, so larger errors compound over the next moves (measured: with every
/// pegboard hold believed off by σ = 3 mm, 1 climb of 5 reached the top with corrections
/// alone, corrections of 16–23 mm building up). Twice the smallest correction.
pub const REPLAN_CORRECTION_M: f64 = 2.0 * MIN_CORRECTION_M;
/// Damping of the least-squares step of a correction, m: near a stretched limb a millimetre
/// costs at most 1/(2 × 0.01 m) rad a metre, 0.05 rad for 1 mm.
const DAMPING_M: f64 = 0.01;
/// Damped Newton steps of a correction: along a stretched limb's weakest direction (singular
/// value about the damping) each step halves the error, so 12 leave under 1e-3 of it (the
/// hang's stretched left arm: 8 mm corrected to 4.9 mm in 3 steps).
const STEPS: usize = 12;

/// The head camera of a simulation model.
#[derive(Debug, Clone, PartialEq)]
pub struct HeadCamera {
    pub link: LinkId,
    /// Noise σ per axis at 1 m, m.
    pub sigma_at_1m_m: f64,
    pub seed: u64,
}

impl HeadCamera {
    /// The head camera of `control`, when its feedback is on; a link the robot lacks is an
    /// error naming the scene.
    pub fn of(
        control: &climb_scene::Control,
        robot: &ClimbingRobot,
        scene: &std::path::Path,
    ) -> Result<Option<HeadCamera>, SimError> {
        if !control.head_camera() {
            return Ok(None);
        }
        let model = robot.model();
        let name = control
            .head_camera_link
            .clone()
            .unwrap_or_else(|| robot.description().camera_link.clone());
        let link = model.link_id(&name).map_err(|_| SimError::BadInput {
            path: scene.to_path_buf(),
            key: "control.head_camera_link".into(),
            value: format!("{name:?}"),
            message: format!("the robot `{}` has no link of this name", model.name),
        })?;
        Ok(Some(HeadCamera {
            link,
            sigma_at_1m_m: control.camera_sigma_mm_at_1m / 1000.0,
            seed: control.seed,
        }))
    }

    /// What the camera sees of a point at `world_m`: its position in the camera's frame, with
    /// noise of σ = `sigma_at_1m_m` · d² (d in m) per axis.
    pub fn see(
        &self,
        rng: &mut SplitMix64,
        world_from_camera: &Isometry3<f64>,
        world_m: &Point3<f64>,
    ) -> Vector3<f64> {
        let p = world_from_camera.inverse() * world_m;
        let sigma = self.sigma_at_1m_m * p.coords.norm_squared();
        p.coords + Vector3::from_fn(|_, _| rng.normal()) * sigma
    }
}

/// A change of one limb's joint targets, blended in over its reach and faded out after its
/// release.
#[derive(Debug, Clone, PartialEq)]
pub struct Correction {
    /// The limb's joints (`q` indices) and the change of each, rad.
    pub dofs: Vec<usize>,
    pub dq: Vec<f64>,
    /// Blended in from `from_s` to `to_s` (the planned grip), s.
    pub from_s: f64,
    pub to_s: f64,
    /// Faded out from this time on (the limb's release), s.
    pub fade_from_s: Option<f64>,
    /// The hold as the camera saw it (world frame, m) and how far that is from the plan's end
    /// of the reach, m.
    pub seen_m: Point3<f64>,
    pub size_m: f64,
}

impl Correction {
    /// Its weight at time `t_s`: a smooth ramp 0 → 1 over the blend, 1 while held, 1 → 0 over
    /// [`FADE_S`] after the release.
    pub fn weight(&self, t_s: f64) -> f64 {
        let smooth = |x: f64| {
            let x = x.clamp(0.0, 1.0);
            x * x * (3.0 - 2.0 * x)
        };
        let span = (self.to_s - self.from_s).max(1e-9);
        let w = smooth((t_s - self.from_s) / span);
        match self.fade_from_s {
            Some(f) => w * (1.0 - smooth((t_s - f) / FADE_S)),
            None => w,
        }
    }

    /// Whether it has faded out completely by `t_s`.
    pub fn done(&self, t_s: f64) -> bool {
        self.fade_from_s.is_some_and(|f| t_s >= f + FADE_S)
    }
}

/// The change of `limb`'s joints that moves its engagement frame from where the plan's angles
/// `q_plan` put it to the hold the camera sees at `seen` (camera frame), the robot's own
/// geometry taken from the encoders `q_enc`. Returns the joints, their changes and the size of
/// the correction (m); `None` when the hold is seen farther than [`MAX_CORRECTION_M`] from the
/// planned end or closer than [`MIN_CORRECTION_M`], or the chain cannot be built.
pub fn reach_correction(
    robot: &ClimbingRobot,
    limb: Limb,
    camera: LinkId,
    q_enc: &[f64],
    seen: &Vector3<f64>,
    q_plan: &[f64],
) -> Option<(Vec<usize>, Vec<f64>, f64)> {
    let chain = robot.chain(limb).ok()?;
    let poses = robot
        .model()
        .link_poses(&Isometry3::identity(), q_enc)
        .ok()?;
    let root_from_camera = poses[chain.root.0].inverse() * poses[camera.0];
    let goal = root_from_camera * Point3::from(*seen);
    let mut a: Vec<f64> = chain.dofs.iter().map(|&d| q_plan[d]).collect();
    let start = Point3::from(chain.fk(&a).translation.vector);
    let size = (goal - start).norm();
    if !(MIN_CORRECTION_M..=MAX_CORRECTION_M).contains(&size) {
        return None;
    }
    for _ in 0..STEPS {
        let e = goal.coords - chain.fk(&a).translation.vector;
        let j = chain.jacobian(&a).rows(0, 3).into_owned();
        let jjt: Matrix3<f64> = (&j * j.transpose()).fixed_view::<3, 3>(0, 0).into_owned()
            + Matrix3::identity() * DAMPING_M * DAMPING_M;
        let step = jjt.lu().solve(&e)?;
        let dq = j.transpose() * step;
        for ((x, d), (lo, hi)) in a.iter_mut().zip(dq.iter()).zip(&chain.limits) {
            *x = (*x + d).clamp(*lo, *hi);
        }
    }
    let dq = chain
        .dofs
        .iter()
        .zip(&a)
        .map(|(&d, x)| x - q_plan[d])
        .collect();
    Some((chain.dofs.clone(), dq, size))
}
