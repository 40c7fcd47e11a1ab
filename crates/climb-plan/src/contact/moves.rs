//! Move feasibility: the motion of one limb from one stance to the next, generated and
//! checked at every sample.

use climb_model::nalgebra::{Isometry3, Point3, Translation3, Vector3};

use super::checker::{Checker, Held, IK_ITERATIONS, IK_TOL_M, Pose, STANCE_IK_ITERATIONS};
use super::outcome::{Blocked, Check, FailedTest};
use super::rules::{HoldId, Stance};
use super::search::moved_limb;
use climb_robot::Limb;

/// Where a free limb goes from its ring before swinging (and comes from onto the new one),
/// tried in order: (out from the wall, up), m. Straight out by the ring radius (12 mm) plus
/// the hook first; a foot folded under the hip goes up and out.
pub const BACK_OFF_M: [(f64, f64); 3] = [(0.025, 0.0), (0.02, 0.012), (0.015, 0.018)];
/// A swinging limb's frame keeps this far in front of the rings' centre plane, m (ring
/// radius 12 mm plus its 2.5 mm wire).
pub const SWING_CLEAR_M: f64 = 0.008;
/// The swing's midpoint: (extra distance off the wall, distance out to the limb's side), m,
/// tried in order.
pub const SWING_MIDS_M: [(f64, f64); 5] = [
    (0.01, 0.0),
    (0.01, 0.04),
    (0.0, 0.07),
    (0.02, 0.07),
    (0.0, 0.1),
];
/// Samples of a phase are at most this far apart along the free limb's path, m, and in any
/// joint, rad.
pub const SAMPLE_STEP_M: f64 = 0.02;
pub const SAMPLE_STEP_RAD: f64 = 0.15;
/// Largest change of a joint between two samples of a phase, rad: the samples step
/// [`SAMPLE_STEP_RAD`] along the seed line, [`ease`]'s steepest slope (1.5) makes that
/// 0.225 rad; more is a jump to another IK branch with the same limb frames.
pub const MAX_SAMPLE_JUMP_RAD: f64 = 2.0 * SAMPLE_STEP_RAD;
/// How far the limb frames may leave their points on the joint-space line between two
/// poses a phase joins ([`Checker::joins`]), m: the 1.8 mm the grips of executed climbs
/// engaged off their rings (see [`GRIP_DWELL_S`]), rounded down.
pub const JOIN_TOL_M: f64 = 0.001;
/// Joint-space step of [`MoveBuilder::rejoin`], rad: a third of [`SAMPLE_STEP_RAD`], so the
/// limb frames leave their points by well under [`JOIN_TOL_M`] between projections.
pub const REJOIN_STEP_RAD: f64 = 0.05;
/// Waypoints are at most this far apart in time, s.
pub const MAX_WAYPOINT_DT_S: f64 = 0.1;
/// Shortest duration of a moving phase, s (the servos lag their setpoints under load).
pub const MIN_PHASE_S: f64 = 0.4;
/// Time the free limb waits on its new ring before the grip event, s. The simulator anchors a
/// grip where the limb is when it engages, and the servos close their last millimetres with a
/// time constant of about 0.3 s (measured on a perturbed pegboard, seed 7); three time
/// constants, with the slower approach ([`APPROACH_MIN_S`]), put the grips 0–1.8 mm off their
/// rings, where a 0.3 s dwell let the offsets add up to a missed ring.
pub const GRIP_DWELL_S: f64 = 0.9;
/// Shortest duration of the approach onto the new ring, s: twice [`MIN_PHASE_S`], so that
/// the last millimetres come in slowly and the servos end it with little lag (see
/// [`GRIP_DWELL_S`]).
pub const APPROACH_MIN_S: f64 = 0.8;
/// Margin on the simulator's load ramps, s.
pub const RAMP_MARGIN_S: f64 = 0.1;

/// Offsets (toward the wall, up) of the base tried for the shift and reach poses, m: nearer
/// the wall the hooks pull more nearly straight up and the one-hand hang costs less torque.
pub const BASE_NUDGES_M: [(f64, f64); 7] = [
    (0.0, 0.0),
    (0.01, 0.0),
    (0.02, 0.0),
    (0.0, 0.02),
    (0.0, -0.02),
    (0.01, 0.02),
    (0.01, -0.02),
];

/// A sample of a move: time step from the previous one, pose, contacts held.
#[derive(Debug, Clone)]
pub(super) struct Sample {
    pub(super) dt: f64,
    pub(super) q: Vec<f64>,
}

/// A checked move: samples (relative times) and its events (relative time, kind).
#[derive(Debug, Clone)]
pub struct Move {
    pub(super) samples: Vec<Sample>,
    pub(super) release_t: f64,
    pub(super) grip_t: f64,
    pub(super) duration: f64,
}

impl Move {
    /// The move's joint targets: (time step from the previous sample, q), s and rad, from
    /// its start pose (not included).
    pub fn samples(&self) -> impl Iterator<Item = (f64, &[f64])> {
        self.samples.iter().map(|s| (s.dt, s.q.as_slice()))
    }

    /// When the moving limb is released and grips its new hold, from the move's start, s.
    pub fn release_t_s(&self) -> f64 {
        self.release_t
    }

    pub fn grip_t_s(&self) -> f64 {
        self.grip_t
    }

    /// Length of the move, s.
    pub fn duration_s(&self) -> f64 {
        self.duration
    }
}

fn ease(s: f64) -> f64 {
    0.5 - 0.5 * (std::f64::consts::PI * s).cos()
}

fn lerp_base(a: &Isometry3<f64>, b: &Isometry3<f64>, s: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(a.translation.vector.lerp(&b.translation.vector, s)),
        a.rotation.slerp(&b.rotation, s),
    )
}

fn lerp_q(a: &[f64], b: &[f64], s: f64) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x + (y - x) * s).collect()
}

pub(super) fn max_dq(a: &[f64], b: &[f64]) -> f64 {
    max_dq_at(a, b).1
}

/// The joint that differs most between `a` and `b`, and by how much, rad.
fn max_dq_at(a: &[f64], b: &[f64]) -> (usize, f64) {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .enumerate()
        .fold((0, 0.0), |m, d| if d.1 > m.1 { d } else { m })
}

struct MoveBuilder<'c, 'a> {
    c: &'c Checker<'a>,
    limb: Limb,
    hold: HoldId,
    base: Isometry3<f64>,
    q: Vec<f64>,
    t: f64,
    samples: Vec<Sample>,
    /// A limb moving free in joint space (no target) during the phase.
    free: Option<Limb>,
    /// Shortest duration of the next phases, s ([`MIN_PHASE_S`] but for the approach). A
    /// longer phase is not sampled more densely: its waypoints between the checked samples
    /// are interpolated (the checks cost planning time).
    min_phase_s: f64,
}

impl MoveBuilder<'_, '_> {
    fn fail(&self, phase: &str, e: Check) -> Blocked {
        Blocked {
            limb: self.limb,
            hold: self.hold.clone(),
            phase: phase.into(),
            test: e.test,
            detail: e.detail,
        }
    }

    /// A phase: the base goes to `base_end`, the joints from the current pose toward
    /// `q_end` (the seed), the limbs re-solved on `pts(s)` at every sample, the `held`
    /// contacts tested.
    #[allow(clippy::too_many_arguments)]
    fn phase(
        &mut self,
        phase: &str,
        base_end: Isometry3<f64>,
        q_end: &[f64],
        path_len_m: f64,
        pts: &dyn Fn(f64) -> Vec<(Limb, Point3<f64>)>,
        held: &[Held],
    ) -> Result<(), Blocked> {
        let (b0, q0) = (self.base, self.q.clone());
        let n = ((path_len_m / SAMPLE_STEP_M).ceil() as usize)
            .max((max_dq(&q0, q_end) / SAMPLE_STEP_RAD).ceil() as usize)
            .max((MIN_PHASE_S / MAX_WAYPOINT_DT_S).ceil() as usize);
        let speed = self.c.rules.speed_rad_s();
        for k in 1..=n {
            let s = ease(k as f64 / n as f64);
            let base = lerp_base(&b0, &base_end, s);
            let seed = lerp_q(&q0, q_end, s);
            // The phase ends on `q_end` itself when the joint-space line from the last sample
            // keeps the limbs on their holds ([`Checker::joins`]); another IK branch with
            // the same limb frames is not jumped to: the line between two branches leaves
            // the holds.
            let q = if k == n
                && max_dq(&seed, q_end) == 0.0
                && self.c.test_ik(&base, &pts(s), q_end)
                && self.c.joins((&self.base, &self.q), (&base, q_end), &pts(s))
            {
                q_end.to_vec()
            } else {
                let p = pts(s);
                self.c
                    .solve_fixed(&base, &p, &self.q, &seed, IK_ITERATIONS)
                    .or_else(|| self.c.solve_fixed(&base, &p, &seed, &seed, IK_ITERATIONS))
                    .or_else(|| {
                        let posture = &self.c.posture;
                        self.c.solve_fixed(&base, &p, posture, &self.q, IK_ITERATIONS)
                    })
                    .ok_or_else(|| {
                        self.fail(
                            phase,
                            Check {
                                test: FailedTest::Reach,
                                detail: format!(
                                    "IK fails at {:.0} % of the phase ({} to {:.3?}, base at {:.3?})",
                                    s * 100.0,
                                    self.limb,
                                    p.last().map(|x| x.1.coords.as_slice().to_vec()),
                                    base.translation.vector.as_slice()
                                ),
                            },
                        )
                    })?
            };
            // A sample on another IK branch than the last one: the servos would cross
            // between them on the joint-space line, which leaves the held rings.
            let (j, jump) = max_dq_at(&q, &self.q);
            if jump > MAX_SAMPLE_JUMP_RAD {
                return Err(self.fail(
                    phase,
                    Check {
                        test: FailedTest::Reach,
                        detail: format!(
                            "the IK jumps {jump:.2} rad at `{}` at {:.0} % of the phase (another branch)",
                            self.c.model.dof_names()[j],
                            s * 100.0
                        ),
                    },
                ));
            }
            let pose = Pose { base, q };
            self.check_swing_clear(phase, &pose)?;
            self.c.test(&pose, held).map_err(|e| self.fail(phase, e))?;
            let dt = (self.min_phase_s / n as f64).max(max_dq(&self.q, &pose.q) / speed);
            self.t += dt;
            // Waypoints at most MAX_WAYPOINT_DT_S apart (on the linear segment replayed).
            let parts = (dt / MAX_WAYPOINT_DT_S - 1e-9).ceil().max(1.0) as usize;
            for j in 1..=parts {
                self.samples.push(Sample {
                    dt: dt / parts as f64,
                    q: lerp_q(&self.q, &pose.q, j as f64 / parts as f64),
                });
            }
            self.base = base;
            self.q = pose.q;
        }
        Ok(())
    }

    /// From the current pose to `q_end` with the limbs kept on `pts` at the current base (a
    /// walk in the IK's null space, e.g. the elbow's swivel): joint-space steps of at most
    /// [`REJOIN_STEP_RAD`], each projected back onto the holds by the IK from its own
    /// point on the line, the `held` contacts tested; fails where a projection jumps.
    fn rejoin(
        &mut self,
        phase: &str,
        q_end: &[f64],
        pts: &[(Limb, Point3<f64>)],
        held: &[Held],
    ) -> Result<(), Blocked> {
        let q0 = self.q.clone();
        let n = (max_dq(&q0, q_end) / REJOIN_STEP_RAD).ceil() as usize;
        let speed = self.c.rules.speed_rad_s();
        for k in 1..=n {
            let line = lerp_q(&q0, q_end, k as f64 / n as f64);
            let q = if k == n {
                Some(q_end.to_vec())
            } else {
                self.c
                    .solve_fixed(&self.base, pts, &line, &line, IK_ITERATIONS)
            };
            let q = q
                .filter(|q| max_dq(q, &self.q) <= 2.0 * REJOIN_STEP_RAD)
                .ok_or_else(|| {
                    self.fail(
                        phase,
                        Check {
                            test: FailedTest::Reach,
                            detail: format!(
                                "the limbs cannot turn into the stance's pose ({:.2} rad away) on their holds",
                                max_dq(&q0, q_end)
                            ),
                        },
                    )
                })?;
            let pose = Pose { base: self.base, q };
            self.c.test(&pose, held).map_err(|e| self.fail(phase, e))?;
            let dt = (max_dq(&self.q, &pose.q) / speed).max(MAX_WAYPOINT_DT_S / 4.0);
            self.t += dt;
            self.samples.push(Sample {
                dt,
                q: pose.q.clone(),
            });
            self.q = pose.q;
        }
        Ok(())
    }

    /// The free limb, if one moves free, keeps [`SWING_CLEAR_M`] in front of the rings'
    /// plane at `pose`.
    fn check_swing_clear(&self, phase: &str, pose: &Pose) -> Result<(), Blocked> {
        let Some(l) = self.free else {
            return Ok(());
        };
        let wall = &self.c.rules.wall;
        let vertical = wall.single().is_some_and(|f| f.vertical);
        let p = self.c.frame_point(pose, l);
        // Distance of the frame in front of the rings' plane, m.
        let gap = if vertical {
            -self.c.rules.standoff_m - p.y
        } else {
            wall.distance_m(&p) - self.c.rules.standoff_m
        };
        let blocked = if vertical {
            p.y > -self.c.rules.standoff_m - SWING_CLEAR_M
        } else {
            gap < SWING_CLEAR_M
        };
        if blocked {
            return Err(self.fail(
                phase,
                Check {
                    test: FailedTest::Clearance,
                    detail: format!(
                        "{} passes {:.1} mm from the rings' plane (needs {:.1} mm)",
                        l,
                        gap * 1000.0,
                        SWING_CLEAR_M * 1000.0
                    ),
                },
            ));
        }
        Ok(())
    }

    /// The swing from the shift's hover pose to the reach's: through a midpoint off the wall,
    /// first straight in Cartesian space (the midpoint also tried out to the limb's side, so
    /// the hand passes beside the shoulder), else with the free limb's joints interpolated
    /// (its frame checked to stay off the rings' plane); the three others re-solved.
    fn swing(&mut self, ml: &MovingLimb, from: &Unloaded, to: &Unloaded) -> Result<(), Blocked> {
        let mid_base = lerp_base(&from.pose.base, &to.pose.base, 0.5);
        let (p0, p1) = (from.ring + from.back, to.ring + to.back);
        let mid_p = Point3::from(p0.coords.lerp(&p1.coords, 0.5));
        let side = if ml.limb.is_left() { -1.0 } else { 1.0 };
        let snap = (self.base, self.q.clone(), self.t, self.samples.len());
        let mut last = None;
        for (out, lateral) in SWING_MIDS_M {
            let m = mid_p
                + self
                    .c
                    .face_at(&mid_p.coords)
                    .offset(side * lateral, out, 0.0);
            let mid_seed = lerp_q(&from.off, &to.off, 0.5);
            let Some(qm) =
                self.c
                    .solve_fixed(&mid_base, &ml.with(m), &from.off, &mid_seed, IK_ITERATIONS)
            else {
                continue;
            };
            let (d0, d1) = ((m - p0).norm(), (p1 - m).norm());
            let r = self
                .phase(
                    "swing",
                    mid_base,
                    &qm,
                    d0,
                    &|s| ml.with(p0 + (m - p0) * s),
                    &ml.held3,
                )
                .and_then(|_| {
                    let seg = |s: f64| ml.with(m + (p1 - m) * s);
                    self.phase("swing", to.pose.base, &to.off, d1, &seg, &ml.held3)
                });
            match r {
                Ok(()) => return Ok(()),
                Err(e) => {
                    last.get_or_insert(e);
                    self.base = snap.0;
                    self.q = snap.1.clone();
                    self.t = snap.2;
                    self.samples.truncate(snap.3);
                }
            }
        }
        let mid_seed = lerp_q(&from.off, &to.off, 0.5);
        self.free = Some(ml.limb);
        let half_len = 0.5 * (to.ring - from.ring).norm();
        let stay = |_: f64| ml.stay.clone();
        let r = self
            .phase("swing", mid_base, &mid_seed, half_len, &stay, &ml.held3)
            .and_then(|_| self.phase("swing", to.pose.base, &to.off, half_len, &stay, &ml.held3));
        self.free = None;
        r.map_err(|e| last.unwrap_or(e))
    }

    fn hold_still(&mut self, dur: f64) {
        let n = (dur / MAX_WAYPOINT_DT_S).ceil().max(1.0) as usize;
        for _ in 0..n {
            self.t += dur / n as f64;
            self.samples.push(Sample {
                dt: dur / n as f64,
                q: self.q.clone(),
            });
        }
    }
}

impl Checker<'_> {
    /// The hover pose of `limb` off the ring at `at`: the first [`BACK_OFF_M`] offset the
    /// limbs reach with `stay` held and the contact tests pass on `held`.
    fn hover(
        &self,
        base: &Isometry3<f64>,
        stay: &[(Limb, Point3<f64>)],
        limb: Limb,
        at: Point3<f64>,
        q: &[f64],
        held: &[Held],
    ) -> Result<(Vector3<f64>, Vec<f64>), Check> {
        let mut last = Check {
            test: FailedTest::Reach,
            detail: format!("{} cannot back off its ring", limb),
        };
        for (out, up) in BACK_OFF_M {
            let d = self.face_at(&at.coords).offset(0.0, out, up);
            let mut pts = stay.to_vec();
            pts.push((limb, at + d));
            let Some(q2) = self.solve_fixed(base, &pts, q, q, STANCE_IK_ITERATIONS) else {
                continue;
            };
            match self.test(
                &Pose {
                    base: *base,
                    q: q2.clone(),
                },
                held,
            ) {
                Ok(_) => return Ok((d, q2)),
                Err(e) => last = e,
            }
        }
        Err(last)
    }

    /// Whether the servos can go from pose `a` to pose `b` (base, joints; `b` solving `pts`,
    /// `a` the phase's last sample, which solved points as near) on the joint-space line, the
    /// base moving with it: no joint moves more than [`MAX_SAMPLE_JUMP_RAD`] and the limb
    /// frames stay within [`JOIN_TOL_M`] of `pts` along it.
    fn joins(
        &self,
        a: (&Isometry3<f64>, &[f64]),
        b: (&Isometry3<f64>, &[f64]),
        pts: &[(Limb, Point3<f64>)],
    ) -> bool {
        max_dq(a.1, b.1) <= MAX_SAMPLE_JUMP_RAD
            && [0.25, 0.5, 0.75].iter().all(|&s| {
                let q = lerp_q(a.1, b.1, s);
                let base = lerp_base(a.0, b.0, s);
                self.model.link_poses(&base, &q).is_ok_and(|poses| {
                    pts.iter().all(|(l, p)| {
                        (poses[self.frames[*l].0] * Point3::origin() - p).norm() <= JOIN_TOL_M
                    })
                })
            })
    }

    fn test_ik(&self, base: &Isometry3<f64>, pts: &[(Limb, Point3<f64>)], q: &[f64]) -> bool {
        let Ok(poses) = self.model.link_poses(base, q) else {
            return false;
        };
        pts.iter()
            .all(|(l, p)| (poses[self.frames[*l].0] * Point3::origin() - p).norm() <= IK_TOL_M)
    }

    /// The move of one limb from stance `a` (pose `pa`) to stance `b` (pose `pb`), checked
    /// at every sample.
    pub fn plan_move(&self, a: &Stance, pa: &Pose, b: &Stance, pb: &Pose) -> Result<Move, Blocked> {
        let limb = moved_limb(a, b);
        let ml = MovingLimb::new(self, a, limb);
        let (old, new) = (self.hold(a[limb]), self.hold(b[limb]));
        let all4: Vec<Held> = Limb::ALL.iter().map(|&l| (l, 1.0)).collect();
        let mut mb = MoveBuilder {
            c: self,
            limb,
            hold: self.holds[b[limb]].id.clone(),
            base: pa.base,
            q: pa.q.clone(),
            t: 0.0,
            samples: Vec::new(),
            free: None,
            min_phase_s: MIN_PHASE_S,
        };
        // 1. The shift pose: a base from which the three others carry the body.
        let shift = self
            .shift_pose(&ml, a, pa, pb, old)
            .map_err(|e| mb.fail("shift", e))?;
        // 2. The reach pose: the limb on its new ring, unloaded.
        let reach = self
            .reach_pose(&ml, pa, pb, &shift.pose, new)
            .map_err(|e| mb.fail("approach", e))?;
        // Shift (four contacts loaded), then unload while still.
        let (sb, back_old) = (shift.pose.base, shift.back);
        mb.phase("shift", sb, &shift.pose.q, 0.0, &|_| ml.with(old), &all4)?;
        mb.hold_still(self.rules.load_ramp_s + RAMP_MARGIN_S);
        let release_t = mb.t;
        // Back off, swing, approach (three contacts).
        let off_old = &shift.off;
        let len = back_old.norm();
        mb.phase(
            "back off",
            sb,
            off_old,
            len,
            &|s| ml.with(old + back_old * s),
            &ml.held3,
        )?;
        mb.swing(&ml, &shift, &reach)?;
        mb.min_phase_s = APPROACH_MIN_S;
        let back_new = reach.back;
        mb.phase(
            "approach",
            reach.pose.base,
            &reach.pose.q,
            back_new.norm(),
            &|s| ml.with(new + back_new * (1.0 - s)),
            &ml.held3,
        )?;
        mb.min_phase_s = MIN_PHASE_S;
        mb.hold_still(GRIP_DWELL_S);
        let grip_t = mb.t;
        mb.hold_still(self.rules.load_ramp_s.max(self.rules.hook_seat_s) + RAMP_MARGIN_S);
        // Settle onto the target stance's pose (four contacts loaded).
        let all_new: Vec<(Limb, Point3<f64>)> =
            Limb::ALL.iter().map(|&l| (l, self.hold(b[l]))).collect();
        mb.phase("settle", pb.base, &pb.q, 0.0, &|_| all_new.clone(), &all4)?;
        // The next move starts from the stance's pose: the settle ends on it, walked to on
        // the holds, not jumped to (on a perturbed pegboard, seed 31, a settle ended with the
        // right arm raised by its shoulder roll, the stance's pose by its pitch: the servos
        // crossed the 2.3 rad between them on the joint-space line and tore the hand off its
        // ring).
        mb.rejoin("settle", &pb.q, &all_new, &all4)?;
        Ok(Move {
            duration: mb.t,
            samples: mb.samples,
            release_t,
            grip_t,
        })
    }

    /// The shift pose of a move: the first base (nudged from the stance's, toward the three
    /// staying holds, or halfway to the next stance's) from which the limb on `old` can be
    /// unloaded and backed off.
    fn shift_pose(
        &self,
        ml: &MovingLimb,
        a: &Stance,
        pa: &Pose,
        pb: &Pose,
        old: Point3<f64>,
    ) -> Result<Unloaded, Check> {
        let ba = pa.base.translation.vector;
        let bb = pb.base.translation.vector;
        let stay_c = ml.stay.iter().map(|(_, p)| p.coords).sum::<Vector3<f64>>() / 3.0;
        let mut toward = stay_c - ba;
        toward.y = 0.0;
        toward.z = 0.0;
        // Candidates toward the staying holds depend on stance `a` and the limb alone: their
        // outcomes are kept for the limb's other moves from `a`; those halfway to the next
        // stance are not.
        let mut cands: Vec<(Vector3<f64>, bool)> = Vec::new();
        let face = self.face_at(&ba);
        for (dy, dz) in BASE_NUDGES_M {
            for f in [0.0, 0.3, 0.6] {
                cands.push((ba + toward * f + face.offset(0.0, -dy, dz), true));
            }
            cands.push((ba + (bb - ba) * 0.5 + face.offset(0.0, -dy, dz), false));
        }
        let start = start_key(a, pa);
        let cands = cands.into_iter().enumerate().map(|(k, (cand, shared))| {
            let base = Isometry3::from_parts(Translation3::from(cand), pa.base.rotation);
            let key = shared.then(|| (ml.limb, k, start.clone()));
            (base, pa.q.clone(), key)
        });
        let last = Check {
            test: FailedTest::Reach,
            detail: "no shift pose".into(),
        };
        let no_ik = Some("the four limbs cannot stay on their holds");
        self.first_unloaded(ml, cands, old, last, no_ik)
    }

    /// The reach pose of a move: the limb on its new ring at `new`, unloaded, the base nudged
    /// from the shift's on the way to the next stance's.
    fn reach_pose(
        &self,
        ml: &MovingLimb,
        pa: &Pose,
        pb: &Pose,
        shift: &Pose,
        new: Point3<f64>,
    ) -> Result<Unloaded, Check> {
        let bs = shift.base.translation.vector;
        let bb = pb.base.translation.vector;
        let mut cands = Vec::new();
        let face = self.face_at(&bs);
        for (dy, dz) in BASE_NUDGES_M {
            for f in [0.0, 0.5, 1.0] {
                cands.push((f, face.offset(0.0, -dy, dz)));
            }
        }
        let cands = cands.into_iter().map(|(f, nudge)| {
            let base = Isometry3::from_parts(
                Translation3::from(bs + (bb - bs) * f + nudge),
                pa.base.rotation.slerp(&pb.base.rotation, f),
            );
            (base, lerp_q(&shift.q, &pb.q, 0.5 + 0.5 * f), None)
        });
        let last = Check {
            test: FailedTest::Reach,
            detail: "no reach pose".into(),
        };
        self.first_unloaded(ml, cands, new, last, None)
    }

    /// The first candidate (base, IK seed) whose pose puts the moving limb on its ring at
    /// `ring` with the three others on theirs, unloads it there and backs it off; else the
    /// failure of the first candidate that reached its holds (the later ones are farther
    /// from the stance pose), `last` when none did (its detail `no_ik` when set and an IK
    /// failed). A candidate with a key is evaluated once per plan ([`Checker::unloaded`]).
    fn first_unloaded(
        &self,
        ml: &MovingLimb,
        cands: impl Iterator<Item = (Isometry3<f64>, Vec<f64>, Option<CandidateKey>)>,
        ring: Point3<f64>,
        mut last: Check,
        no_ik: Option<&str>,
    ) -> Result<Unloaded, Check> {
        for (base, seed, key) in cands {
            let kept = key
                .as_ref()
                .and_then(|k| self.unloaded.borrow().get(k).cloned());
            let outcome = kept.unwrap_or_else(|| {
                let o = self.unload_at(ml, base, &seed, ring);
                if let Some(k) = key {
                    self.unloaded.borrow_mut().insert(k, o.clone());
                }
                o
            });
            match outcome {
                None => {
                    if let Some(d) = no_ik
                        && last.test == FailedTest::Reach
                    {
                        last.detail = d.into();
                    }
                }
                Some(Ok(u)) => return Ok(u),
                Some(Err(e)) if last.test == FailedTest::Reach => last = e,
                Some(Err(_)) => {}
            }
        }
        Err(last)
    }

    /// One candidate of [`Checker::first_unloaded`]: the pose from `base` and `seed` with the
    /// moving limb on `ring`, unloaded there and backed off; `None` when the IK fails.
    fn unload_at(
        &self,
        ml: &MovingLimb,
        base: Isometry3<f64>,
        seed: &[f64],
        ring: Point3<f64>,
    ) -> CandidateOutcome {
        let q = self.solve_fixed(&base, &ml.with(ring), seed, seed, STANCE_IK_ITERATIONS)?;
        let pose = Pose { base, q };
        // Unloaded on its ring, and free just off it.
        let r = self
            .test(&pose, &ml.three)
            .and_then(|_| self.test(&pose, &ml.half))
            .and_then(|_| self.hover(&pose.base, &ml.stay, ml.limb, ring, &pose.q, &ml.held3));
        Some(r.map(|(back, off)| Unloaded {
            pose,
            ring,
            back,
            off,
        }))
    }
}

/// The limb a move frees, the three others' holds, and the contacts its checks hold.
struct MovingLimb {
    limb: Limb,
    /// The three others on their holds.
    stay: Vec<(Limb, Point3<f64>)>,
    /// All four held, the moving limb unloaded; and half loaded.
    three: Vec<Held>,
    half: Vec<Held>,
    /// The three others only.
    held3: Vec<Held>,
}

impl MovingLimb {
    fn new(c: &Checker, a: &Stance, limb: Limb) -> MovingLimb {
        let others: Vec<Limb> = Limb::ALL.into_iter().filter(|&l| l != limb).collect();
        let share = |moving: f64| -> Vec<Held> {
            Limb::ALL
                .iter()
                .map(|&l| (l, if l == limb { moving } else { 1.0 }))
                .collect()
        };
        MovingLimb {
            limb,
            stay: others.iter().map(|&l| (l, c.hold(a[l]))).collect(),
            three: share(0.0),
            half: share(0.5),
            held3: others.iter().map(|&l| (l, 1.0)).collect(),
        }
    }

    /// The three others' holds and the moving limb at `p`.
    fn with(&self, p: Point3<f64>) -> Vec<(Limb, Point3<f64>)> {
        let mut v = self.stay.clone();
        v.push((self.limb, p));
        v
    }
}

/// A pose with the moving limb unloaded on its ring, and its hover off the ring: the offset
/// from the ring and the joint angles there.
#[derive(Debug, Clone)]
pub(super) struct Unloaded {
    pose: Pose,
    ring: Point3<f64>,
    back: Vector3<f64>,
    off: Vec<f64>,
}

/// A shift candidate that depends on its move's start alone: the limb, the candidate's place
/// in the list and the start ([`start_key`]).
pub(super) type CandidateKey = (Limb, usize, Vec<u64>);

/// A move's start as a key: the stance's holds and its pose's bits.
fn start_key(a: &Stance, pa: &Pose) -> Vec<u64> {
    let (t, r) = (&pa.base.translation.vector, &pa.base.rotation.coords);
    a.iter()
        .map(|&h| h as u64)
        .chain(t.iter().chain(r.iter()).chain(&pa.q).map(|x| x.to_bits()))
        .collect()
}

/// What a candidate of [`Checker::first_unloaded`] gave: `None` when the IK failed.
pub(super) type CandidateOutcome = Option<Result<Unloaded, Check>>;
