//! Stance feasibility: the robot's IK over the holds and the contact tests of a pose.

use climb_model::nalgebra::{DMatrix, Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use climb_model::{JointKind, LinkId, Model, ik};
use climb_robot::{ClimbingRobot, ContactKind, Limb};
use climb_scene::FaceFrame;
use std::cell::RefCell;
use std::collections::HashMap;

use super::moves::{CandidateKey, CandidateOutcome};
use super::outcome::{Check, ContactError, FailedTest};
use super::rules::{ContactRules, GRIP_FORCE_FRACTION, HOOK_SLIP_N, Hold, Stance};
use climb_scene::world::PLAN_FRICTION_FRACTION;
use climb_scene::{GripRule, HoldKind};

/// A held limb's frame grips the hold within this distance of it, m: the IK puts it within
/// [`IK_TOL_M`]; the next hold is a hole pitch (35 mm) away.
pub const GRIP_MATCH_M: f64 = 1e-3;

/// Limb frames reach their targets within this distance, m: the simulator's own stance
/// tolerance (`climb_sim::stance::STANCE_TOLERANCE_M`), so the start pose is used as is.
pub const IK_TOL_M: f64 = 1e-5;
/// Iteration caps of the fixed-base IK: along a move (seeded by the last sample) and for a
/// stance's base seeds (from the posture; a reachable stance converges in a few tens).
pub const IK_ITERATIONS: usize = 200;
pub const STANCE_IK_ITERATIONS: usize = 60;

// The base seeds of a stance (distances off the holds' plane, rises, sideways offsets), the
// upper-lower span of the prefilter and the least limb singular value of a release are the
// robot's: its description's `[planning]` (climb_robot::PlanningScale).

/// A stance is given up after this many base seeds reached the holds but failed the contact
/// tests (the rest rarely pass when these did not).
pub const STANCE_MAX_TESTED: usize = 8;

/// Base orientations of a stance's seeds, (roll, pitch, yaw) in the robot frame (x toward the
/// wall, y left, z up), rad, tried in order; tilted ones give up sooner ([`TILT_MAX_TESTED`]).
/// Only the upright, wall-facing base is listed: tilted bases and turned-out elbows or knees
/// found stances on more random walls, but climbs through them broke hooks in the simulator
/// (sideways hand loads the planner's weight split does not see).
pub const STANCE_TILTS_RAD: [[f64; 3]; 1] = [[0.0, 0.0, 0.0]];

/// A stance pose failing the clearance test is moved out from the wall by its depth plus
/// this, m, and solved again, up to [`CLEARANCE_REPAIRS`] times.
pub const CLEARANCE_REPAIR_M: f64 = 0.002;
pub const CLEARANCE_REPAIRS: usize = 2;
/// How many poses that failed the clearance test are kept for repair, first found first.
pub const CLEARANCE_REPAIR_POSES: usize = 4;

/// Tilted orientations ([`STANCE_TILTS_RAD`] after the first) give up after this many of their
/// seeds reached the holds but failed the contact tests.
pub const TILT_MAX_TESTED: usize = 3;

/// Iteration cap of the free-base whole-body IK tried when no seeded base passes: the base's
/// six coordinates and the joints solved together, from the best seed.
pub const FREE_BASE_IK_ITERATIONS: usize = 150;

/// A solved whole-body pose.
#[derive(Debug, Clone)]
pub struct Pose {
    pub base: Isometry3<f64>,
    pub q: Vec<f64>,
}

/// The outcome of the contact tests of a pose.
#[derive(Debug, Clone)]
pub struct Verdict {
    pub forces_n: Vec<[f64; 3]>,
    pub torque_ratio: f64,
}

/// The robot, the holds and the rules: IK and the contact tests.
pub struct Checker<'a> {
    pub robot: &'a ClimbingRobot,
    pub model: &'a Model,
    pub holds: &'a [Hold],
    pub rules: ContactRules,
    pub(super) frames: [LinkId; 4],
    engaging: Vec<LinkId>,
    locked: Vec<usize>,
    pub(super) posture: Vec<f64>,
    /// Posture limb frames relative to the root (facing the wall), for base seeds.
    frame_offsets: [Vector3<f64>; 4],
    /// Shoulder and hip points relative to the root, and reaches, m.
    pub joint_offsets: [Vector3<f64>; 4],
    pub reach_m: [f64; 4],
    pub stance_checks: RefCell<usize>,
    /// Every hold is a ring: the grips follow the ring's rules without a look-up.
    rings_only: bool,
    /// The outcomes of the shift candidates shared by a limb's moves from one stance.
    pub(super) unloaded: RefCell<HashMap<CandidateKey, CandidateOutcome>>,
}

/// The simulator's gravity-compensation force split: weighted least-norm contact forces that
/// carry the weight with no moment about the centre of mass (one implementation, shared with
/// `climb_sim`'s controller).
pub use climb_model::kinematics::distribute_weight;

/// A contact held during a check: the limb and its load share (0 = being unloaded).
pub type Held = (Limb, f64);

/// Every limb held with its full share: a four-contact stance.
const ALL_HELD: [Held; 4] = [
    (Limb::LHand, 1.0),
    (Limb::RHand, 1.0),
    (Limb::LFoot, 1.0),
    (Limb::RFoot, 1.0),
];

impl<'a> Checker<'a> {
    pub fn new(
        robot: &'a ClimbingRobot,
        holds: &'a [Hold],
        rules: ContactRules,
    ) -> Result<Checker<'a>, ContactError> {
        let model = robot.model();
        let frames = Limb::ALL.map(|l| robot.frame(l));
        let engaging = frames
            .iter()
            .filter_map(|&l| model.parent_link(l))
            .collect();
        let locked = robot.locked_dofs();
        let posture = robot.hang_q();
        let root = Isometry3::from_parts(Translation3::identity(), robot.facing_wall());
        let poses = model.link_poses(&root, &posture)?;
        let frame_offsets = frames.map(|f| poses[f.0].translation.vector);
        let zero = model.link_poses(&root, &model.zero_q())?;
        let mut joint_offsets = [Vector3::zeros(); 4];
        for l in Limb::ALL {
            joint_offsets[l] = zero[robot.reach_origin(l).0].translation.vector;
        }
        let reach_m =
            Limb::ALL.map(|l| (zero[frames[l].0].translation.vector - joint_offsets[l]).norm());
        Ok(Checker {
            robot,
            model,
            holds,
            rules,
            frames,
            engaging,
            locked,
            posture,
            frame_offsets,
            joint_offsets,
            reach_m,
            stance_checks: RefCell::new(0),
            rings_only: holds
                .iter()
                .all(|h| h.kind == HoldKind::Ring && h.grips == Hold::ring("", h.p).grips),
            unloaded: RefCell::new(HashMap::new()),
        })
    }

    /// The robot's planning scale (its description's `[planning]`).
    pub fn scale(&self) -> &'a climb_robot::PlanningScale {
        &self.robot.description().planning
    }

    pub(super) fn hold(&self, h: usize) -> Point3<f64> {
        self.holds[h].p
    }

    /// The contact tests of a pose (see the module docs) with the `held` limbs on their rings.
    pub fn test(&self, pose: &Pose, held: &[Held]) -> Result<Verdict, Check> {
        let r = &self.rules;
        let poses = self
            .model
            .link_poses(&pose.base, &pose.q)
            .map_err(|e| Check {
                test: FailedTest::Reach,
                detail: e.to_string(),
            })?;
        // Clearance of the links that do not grip.
        if let Some((depth, i)) = self.deepest_link(&poses)
            && depth >= 0.0
        {
            return Err(Check {
                test: FailedTest::Clearance,
                detail: format!(
                    "link `{}` {:.1} mm into the wall face",
                    self.model.links[i].name,
                    depth * 1000.0
                ),
            });
        }
        let com = self
            .model
            .center_of_mass_from_poses(&poses)
            .map_err(|e| Check {
                test: FailedTest::Reach,
                detail: e.to_string(),
            })?;
        let points: Vec<Point3<f64>> = held
            .iter()
            .map(|&(l, _)| poses[self.frames[l].0] * Point3::origin())
            .collect();
        let weights: Vec<f64> = held
            .iter()
            .map(|&(l, s)| {
                let w = if l.is_upper() {
                    r.hand_weight
                } else {
                    r.foot_weight
                };
                (s * w).max(1e-3)
            })
            .collect();
        let weight = r.gravity_m_s2 * self.model.total_mass();
        let forces = distribute_weight(&points, &weights, &com, &weight);
        self.check_forces(held, &points, &forces)?;
        let torque_ratio = self.check_torques(&poses, held, &forces)?;
        Ok(Verdict {
            forces_n: forces.iter().map(|f| [f.x, f.y, f.z]).collect(),
            torque_ratio,
        })
    }

    /// The hold a limb's frame at `p` grips: `None` on a wall of rings only (every grip then
    /// follows the ring's rules), else the hold within [`GRIP_MATCH_M`].
    fn hold_at(&self, p: &Point3<f64>) -> Option<&Hold> {
        if self.rings_only {
            return None;
        }
        self.holds
            .iter()
            .find(|h| (h.p - p).norm_squared() <= GRIP_MATCH_M * GRIP_MATCH_M)
    }

    /// The force tests of the `held` contacts' (at `points`) planned `forces`: every grip
    /// below its hold's force limit and inside its rule (a hook's cone, a foot's friction in a
    /// ring, the friction cone on a peg or a jug).
    fn check_forces(
        &self,
        held: &[Held],
        points: &[Point3<f64>],
        forces: &[Vector3<f64>],
    ) -> Result<(), Check> {
        let r = &self.rules;
        for ((&(l, _), f), p) in held.iter().zip(forces).zip(points) {
            let mag = f.norm();
            let hold = self.hold_at(p);
            let rule = match hold {
                Some(h) => h.grips[l].ok_or_else(|| Check {
                    test: FailedTest::Reach,
                    detail: format!("{l} cannot grip {} {}", h.kind, h.id),
                })?,
                None => match self.robot.contact(l) {
                    ContactKind::Hook => GripRule::Hook,
                    ContactKind::Foot => GripRule::Seated,
                    ContactKind::Pad => {
                        return Err(Check {
                            test: FailedTest::Reach,
                            detail: format!("{l} cannot grip a ring"),
                        });
                    }
                },
            };
            let limit = match hold {
                Some(h) if h.kind != HoldKind::Ring => h.force_limit_n * GRIP_FORCE_FRACTION,
                _ => r.grip_force_max_n,
            };
            if mag > limit {
                return Err(Check {
                    test: FailedTest::GripForce,
                    detail: format!("{} carries {mag:.1} N (limit {:.1} N)", l, limit),
                });
            }
            if let GripRule::Friction { axis, mu } = rule {
                let mu = mu * PLAN_FRICTION_FRACTION;
                if GripRule::friction_excess(f, &axis, mu) > HOOK_SLIP_N {
                    let h = hold.expect("a friction rule comes from a hold");
                    let theta = (f.dot(&axis) / mag.max(1e-12)).clamp(-1.0, 1.0).acos();
                    return Err(Check {
                        test: FailedTest::Balance,
                        detail: format!(
                            "{l} force {mag:.2} N at {:.0}° from the {} {}'s cone axis (friction cone {:.0}°)",
                            theta.to_degrees(),
                            h.kind,
                            h.id,
                            mu.atan().to_degrees()
                        ),
                    });
                }
            } else if rule == GripRule::Hook {
                // The simulator's rule (`hook_excess` over 0.5 N lets go) with the narrower
                // cone and a fifth of its slip allowance.
                let theta = (f.z / mag.max(1e-12)).clamp(-1.0, 1.0).acos();
                let excess = if theta > r.hook_cone_rad {
                    mag * (theta - r.hook_cone_rad)
                        .min(std::f64::consts::FRAC_PI_2)
                        .sin()
                } else {
                    0.0
                };
                if excess > HOOK_SLIP_N {
                    return Err(Check {
                        test: FailedTest::Balance,
                        detail: format!(
                            "{} hook force {mag:.2} N at {:.0}° from up (cone {:.0}°)",
                            l,
                            theta.to_degrees(),
                            r.hook_cone_rad.to_degrees()
                        ),
                    });
                }
            } else if let Some(mu) = r.foot_mu {
                let ft = f.x.hypot(f.y);
                if f.z < 0.0 || ft > mu * f.z + 0.05 {
                    return Err(Check {
                        test: FailedTest::Balance,
                        detail: format!(
                            "{} force ({:.2}, {:.2}, {:.2}) N outside its friction cone",
                            l, f.x, f.y, f.z
                        ),
                    });
                }
            }
        }
        Ok(())
    }

    /// The servo torques `τ = G − ΣJᵀf` of a pose (link `poses`) with the `held` contacts'
    /// `forces`, tested against the torque–speed line's margin and, for a limb being
    /// unloaded, its distance from a singular posture; the largest torque over its limit.
    fn check_torques(
        &self,
        poses: &[Isometry3<f64>],
        held: &[Held],
        forces: &[Vector3<f64>],
    ) -> Result<f64, Check> {
        let r = &self.rules;
        let model = self.model;
        let axes = model.joint_axes(poses);
        let mut tau = model.gravity_torques_with_axes(poses, &axes, &r.gravity_m_s2);
        for (&(l, share), f) in held.iter().zip(forces) {
            // The linear rows of the limb frame's Jacobian, along its chain (the other
            // columns are zero): a × (p − o) for a rotary joint, a for a prismatic one.
            let link = self.frames[l];
            let p = poses[link.0] * Point3::origin();
            let chain: Vec<(usize, Vector3<f64>)> = model
                .chain_to(link)
                .into_iter()
                .map(|jid| {
                    let j = model.joint(jid);
                    let d = j.dof.expect("movable");
                    let (o, a) = axes[d];
                    let lin = match j.kind {
                        JointKind::Prismatic => a,
                        _ => a.cross(&(p - o)),
                    };
                    (d, lin)
                })
                .collect();
            // A limb being unloaded for its release near a singular (stretched) posture.
            let sigma = if share < 1.0 {
                let mut j3 = DMatrix::zeros(3, model.dof());
                for &(d, lin) in &chain {
                    j3.fixed_view_mut::<3, 1>(0, d).copy_from(&lin);
                }
                j3.svd(false, false).singular_values.min()
            } else {
                f64::INFINITY
            };
            if sigma < self.scale().min_limb_sigma_m {
                return Err(Check {
                    test: FailedTest::Reach,
                    detail: format!(
                        "{} near a singular posture (smallest singular value {:.4} m/rad, needs {:.4})",
                        l,
                        sigma,
                        self.scale().min_limb_sigma_m
                    ),
                });
            }
            // τ −= Jᵀ f, column by column.
            for &(d, lin) in &chain {
                tau[d] -= lin.dot(f);
            }
        }
        let tmax = r.torque_max_nm();
        let (j, worst) =
            tau.iter().enumerate().fold(
                (0, 0.0f64),
                |a, (j, t)| if t.abs() > a.1 { (j, t.abs()) } else { a },
            );
        if worst > tmax {
            return Err(Check {
                test: FailedTest::Torque,
                detail: format!(
                    "joint `{}` needs {worst:.3} N·m (limit {tmax:.3} N·m)",
                    self.model.dof_names()[j]
                ),
            });
        }
        Ok(worst / tmax)
    }

    fn targets(&self, pts: &[(Limb, Point3<f64>)]) -> Vec<ik::StanceTarget> {
        pts.iter()
            .map(|&(l, p)| ik::StanceTarget {
                link: self.frames[l],
                point_in_link: Point3::origin(),
                world_target: p,
            })
            .collect()
    }

    /// Joint angles putting the limbs on `pts` with the base fixed at `base`, from `seed`,
    /// pulled toward `pref`, in at most `iterations` ([`IK_ITERATIONS`] along a move,
    /// [`STANCE_IK_ITERATIONS`] for candidate poses).
    pub fn solve_fixed(
        &self,
        base: &Isometry3<f64>,
        pts: &[(Limb, Point3<f64>)],
        seed: &[f64],
        pref: &[f64],
        iterations: usize,
    ) -> Option<Vec<f64>> {
        let req = self.request(base, pts, seed, pref, false, iterations);
        ik::solve_stance(self.model, &req).ok().map(|s| s.q)
    }

    /// The IK request putting the limbs on `pts` from base `base` and joint angles `seed`,
    /// pulled toward `pref`, the base fixed or free.
    fn request(
        &self,
        base: &Isometry3<f64>,
        pts: &[(Limb, Point3<f64>)],
        seed: &[f64],
        pref: &[f64],
        free_base: bool,
        max_iterations: usize,
    ) -> ik::StanceRequest {
        ik::StanceRequest {
            targets: self.targets(pts),
            world_from_root_seed: *base,
            q_seed: seed.to_vec(),
            q_preferred: pref.to_vec(),
            locked_dofs: self.locked.clone(),
            free_base,
            tolerance_m: IK_TOL_M,
            max_iterations,
        }
    }

    /// The whole-body pose of a four-contact stance: the base at seeds in front of the holds
    /// (skipping seeds out of a limb's reach), the limbs solved there, the first pose that
    /// passes the contact tests (all four loaded).
    pub fn stance_pose(&self, s: &Stance) -> Result<(Pose, Verdict), Check> {
        *self.stance_checks.borrow_mut() += 1;
        let pts: Vec<(Limb, Point3<f64>)> =
            Limb::ALL.iter().map(|&l| (l, self.hold(s[l]))).collect();
        // The base where the posture's limb frames best match the holds.
        let mut c = Vector3::zeros();
        for (l, p) in &pts {
            c += p.coords - self.frame_offsets[*l];
        }
        c /= 4.0;
        let mut last = Check {
            test: FailedTest::Reach,
            detail: "no base pose puts the four limbs on their holds".into(),
        };
        // The seed nearest the wall that the reach discs allow, for the free-base fallback.
        let mut first_seed: Option<Isometry3<f64>> = None;
        let mut clearance_failed: Vec<Pose> = Vec::new();
        let tilts = self.stance_tilts(&pts, &c);
        let leans = tilts.iter().flat_map(|lean| {
            let facing = lean * self.robot.facing_wall();
            STANCE_TILTS_RAD
                .iter()
                .enumerate()
                .map(move |(k, t)| (facing, k, t))
        });
        for (facing, k, tilt) in leans {
            let posture = &self.posture;
            let rot = facing * UnitQuaternion::from_euler_angles(tilt[0], tilt[1], tilt[2]);
            let turn = rot * facing.inverse();
            let offsets = self.joint_offsets.map(|o| turn * o);
            let cap = if k == 0 {
                STANCE_MAX_TESTED
            } else {
                TILT_MAX_TESTED
            };
            let mut tested = 0;
            let sc = self.scale();
            let seeds = sc.base_sides_m.iter().flat_map(|&dx| {
                sc.base_distances_m
                    .iter()
                    .flat_map(move |&y| sc.base_rises_m.iter().map(move |&z| (dx, y, z)))
            });
            for (dx, off_y, dz) in seeds {
                let seed = self.seed_point(c, dx, off_y, dz);
                // Out of a limb's reach from this base: no IK needed.
                if pts
                    .iter()
                    .any(|(l, p)| (p.coords - seed - offsets[*l]).norm() > self.reach_m[*l])
                {
                    continue;
                }
                let base = Isometry3::from_parts(Translation3::from(seed), rot);
                first_seed.get_or_insert(base);
                let q = self.solve_fixed(&base, &pts, posture, posture, STANCE_IK_ITERATIONS);
                let Some(q) = q else {
                    continue;
                };
                let pose = Pose { base, q };
                match self.test(&pose, &ALL_HELD) {
                    Ok(v) => return Ok((pose, v)),
                    Err(e) => {
                        if e.test == FailedTest::Clearance
                            && clearance_failed.len() < CLEARANCE_REPAIR_POSES
                        {
                            clearance_failed.push(pose);
                        }
                        tested += 1;
                        if last.test == FailedTest::Reach {
                            last = e
                        }
                        if tested >= cap {
                            break;
                        }
                    }
                }
            }
        }
        // No seeded base passed: the poses that failed only by touching the wall, moved out.
        for pose in &clearance_failed {
            if let Some(p2) = self.repair_clearance(pose, &pts)
                && let Ok(v) = self.test(&p2, &ALL_HELD)
            {
                return Ok((p2, v));
            }
        }
        // No seeded base passed: the base solved with the joints (six more unknowns), from
        // the first seed in reach, then tested as any other pose.
        if let Some(seed) = first_seed {
            match self.free_base_stance(seed, &pts) {
                Some(Ok(found)) => return Ok(found),
                Some(Err(e)) if last.test == FailedTest::Reach => last = e,
                _ => {}
            }
        }
        Err(last)
    }

    /// A base seed: the holds' base point `c` moved `dx` sideways and `dz` up the face, and
    /// put `off_y` in front of the rings' plane.
    fn seed_point(&self, c: Vector3<f64>, dx: f64, off_y: f64, dz: f64) -> Vector3<f64> {
        let face = self.face_at(&c);
        face.at_distance(c + face.offset(dx, 0.0, dz), self.rules.standoff_m + off_y)
    }

    /// A stance's pose with the base solved with the joints (six more unknowns) from `seed`,
    /// moved out of the wall if it touches it, and its contact tests (all four loaded);
    /// `None` when the IK fails.
    fn free_base_stance(
        &self,
        seed: Isometry3<f64>,
        pts: &[(Limb, Point3<f64>)],
    ) -> Option<Result<(Pose, Verdict), Check>> {
        let (posture, n) = (&self.posture, FREE_BASE_IK_ITERATIONS);
        let req = self.request(&seed, pts, posture, posture, true, n);
        let st = ik::solve_stance(self.model, &req).ok()?;
        let mut pose = Pose {
            base: st.world_from_root,
            q: st.q,
        };
        if let Some(p2) = self.repair_clearance(&pose, pts) {
            pose = p2;
        }
        Some(self.test(&pose, &ALL_HELD).map(|v| (pose, v)))
    }

    /// Cheap geometric test of a stance: distinct holds each usable by its limb, hands above
    /// feet, left and right not crossed, and one pelvis position (on a 1 cm grid) inside all
    /// four reach discs.
    pub fn prefilter(&self, s: &Stance) -> bool {
        self.prefilter_span(s, self.scale().upper_lower_span_m)
    }

    /// [`Checker::prefilter`] with the lower hand at least `span` m above the higher foot.
    pub fn prefilter_span(&self, s: &Stance, span: f64) -> bool {
        for i in 0..4 {
            for j in i + 1..4 {
                if s[i] == s[j] {
                    return false;
                }
            }
        }
        if !self.rings_only && Limb::ALL.iter().any(|&l| !self.holds[s[l]].usable_by(l)) {
            return false;
        }
        let p = s.map(|h| self.hold(h));
        use Limb::{LFoot, LHand, RFoot, RHand};
        let min_hand = p[LHand].z.min(p[RHand].z);
        let max_foot = p[LFoot].z.max(p[RFoot].z);
        if min_hand < max_foot + span {
            return false;
        }
        if p[LHand].x > p[RHand].x - 0.02 || p[LFoot].x > p[RFoot].x - 0.02 {
            return false;
        }
        // Pelvis candidates: in the wall plane (x, z), the limb root offsets from the root.
        let c = Limb::ALL
            .iter()
            .map(|&l| p[l].coords - self.joint_offsets[l])
            .sum::<Vector3<f64>>()
            / 4.0;
        let reach = |l: Limb, x: f64, z: f64| {
            let o = self.joint_offsets[l];
            let dx = p[l].x - (x + o.x);
            let dz = p[l].z - (z + o.z);
            dx * dx + dz * dz <= (self.reach_m[l] * 0.98).powi(2)
        };
        for ix in -10..=10 {
            for iz in -10..=10 {
                let (x, z) = (c.x + ix as f64 * 0.01, c.z + iz as f64 * 0.01);
                if Limb::ALL.iter().all(|&l| reach(l, x, z)) {
                    return true;
                }
            }
        }
        false
    }
}

/// Two leans of a stance's body closer than this are one seed, rad (1°: it moves a hand
/// 5 mm at the body's 0.3 m, a third of a ring's radius).
const SAME_LEAN_RAD: f64 = 0.0175;

impl Checker<'_> {
    /// How far the deepest corner of a link that does not grip comes into the clearance
    /// margin in front of the wall face, m (≤ 0: clear).
    pub fn wall_depth_m(&self, pose: &Pose) -> f64 {
        let Ok(poses) = self.model.link_poses(&pose.base, &pose.q) else {
            return f64::INFINITY;
        };
        self.deepest_link(&poses)
            .map_or(f64::NEG_INFINITY, |(depth, _)| depth)
    }

    /// The deepest box corner of a link that does not grip, measured into the clearance
    /// margin in front of the wall face (m, ≤ 0: clear), and that link's index.
    fn deepest_link(&self, poses: &[Isometry3<f64>]) -> Option<(f64, usize)> {
        let mut deepest: Option<(f64, usize)> = None;
        for (i, c) in crate::box_corners(self.model, poses, &self.engaging) {
            // On a vertical face exactly `c.y + clearance` (the distance is −y).
            let depth = self.rules.wall_clearance_m - self.rules.wall.distance_m(&c);
            if deepest.is_none_or(|(d, _)| depth > d) {
                deepest = Some((depth, i));
            }
        }
        deepest
    }

    /// A pose whose links come into the wall's clearance margin, repaired: the base moved
    /// straight out from the wall by the depth plus [`CLEARANCE_REPAIR_M`] and the limbs
    /// solved again there (at most [`CLEARANCE_REPAIRS`] times).
    fn repair_clearance(&self, pose: &Pose, pts: &[(Limb, Point3<f64>)]) -> Option<Pose> {
        let mut pose = pose.clone();
        for _ in 0..CLEARANCE_REPAIRS {
            let d = self.wall_depth_m(&pose);
            if d < 0.0 {
                return Some(pose);
            }
            let mut base = pose.base;
            let face = self.face_at(&base.translation.vector);
            base.translation.vector += face.offset(0.0, d + CLEARANCE_REPAIR_M, 0.0);
            let q = self.solve_fixed(&base, pts, &pose.q, &pose.q, STANCE_IK_ITERATIONS)?;
            pose = Pose { base, q };
        }
        (self.wall_depth_m(&pose) < 0.0).then_some(pose)
    }

    /// How a stance's body may lean: along the face nearest its base; on several panels also
    /// about +X so that its up follows the line from the feet's holds to the hands' (a stance
    /// across a panel edge leans between the two faces).
    fn stance_tilts(
        &self,
        pts: &[(Limb, Point3<f64>)],
        c: &Vector3<f64>,
    ) -> Vec<UnitQuaternion<f64>> {
        let along_face = self.face_at(c).tilt();
        if self.rules.wall.single().is_some() {
            return vec![along_face];
        }
        let mean = |hand: bool| {
            let ps: Vec<Vector3<f64>> = pts
                .iter()
                .filter(|(l, _)| l.is_upper() == hand)
                .map(|(_, p)| p.coords)
                .collect();
            ps.iter().sum::<Vector3<f64>>() / ps.len().max(1) as f64
        };
        let d = mean(true) - mean(false);
        // A turn by α about +X takes +Z to (0, −sin α, cos α).
        let between = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), (-d.y).atan2(d.z));
        if between.angle_to(&along_face) < SAME_LEAN_RAD {
            vec![along_face]
        } else {
            vec![along_face, between]
        }
    }

    /// The frame of the wall's panel nearest to a world point.
    pub fn face_at(&self, p: &Vector3<f64>) -> &FaceFrame {
        self.rules.wall.face_near(&Point3::from(*p))
    }

    /// World position of a limb frame in a pose.
    pub fn frame_point(&self, pose: &Pose, limb: Limb) -> Point3<f64> {
        self.model
            .link_poses(&pose.base, &pose.q)
            .map(|p| p[self.frames[limb].0] * Point3::origin())
            .unwrap_or_else(|_| Point3::origin())
    }
}
