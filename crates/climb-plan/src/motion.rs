//! Joint motion for a plan. [`consistent_paper_trajectory`] (`planning.motion = "paper"`, the
//! default) keeps the dissertation's local-planner stances and re-solves the motion between
//! them. [`whole_body_trajectory`] (`"whole_body"`) is the alternative, described below; its
//! posture keeps the body farther from the wall, and on the pegboard it cannot reach the first
//! right-hand hold (H17 stays 3.7 mm out of reach), so that climb stops with exit 1.
//!
//! Whole-body motion for the planner's family-group walk:
//!
//! The planner gives the configurations (holds of the four limbs), each one limb move from
//! the last. Every waypoint here is a whole-body stance of `climb_model::ik::solve_stance`
//! pulled toward the simulator's climbing posture (the one its hang holds with the least
//! torque), so the body stays where the servos can carry it. Per limb move:
//! 1. **shift** (4 grips): the pelvis moves toward the three holds that stay, so the limb to
//!    be released carries little; the simulator ramps its share of the weight to zero;
//! 2. **release**, then the free limb **backs off** the wall, **crosses** to its new hold and
//!    goes **in** onto the ring, the rest of the body helping (free base, three grips held);
//! 3. **grip**, then **settle**: the posture relaxes back to the preferred one on four grips.

use climb_model::ik::{self, StanceRequest, StanceTarget};
use climb_model::nalgebra::{Isometry3, Point3, Translation3, Vector3};
use climb_model::{LinkId, Model};
use climb_robot::{ClimbingRobot, HangRequest, HoldId, Limb, RobotState};
use climb_scene::trajectory::{Event, EventKind, Interpolation, Trajectory, Waypoint};
use climb_scene::{SceneError, World};
use std::collections::BTreeMap;

use crate::{NoPlan, PlanError};

/// A motion, or why none exists.
pub type MotionResult = Result<Result<(RobotState, Trajectory), NoPlan>, PlanError>;

/// Early exit from a motion builder: a missing stance is [`NoPlan`], anything else an error.
enum Stop {
    NoPlan(NoPlan),
    Error(PlanError),
}

impl From<PlanError> for Stop {
    fn from(e: PlanError) -> Stop {
        Stop::Error(e)
    }
}

impl From<climb_model::ModelError> for Stop {
    fn from(e: climb_model::ModelError) -> Stop {
        Stop::Error(e.into())
    }
}

fn no_plan(m: String) -> Stop {
    Stop::NoPlan(NoPlan(m))
}

fn finish(r: Result<(RobotState, Trajectory), Stop>) -> MotionResult {
    match r {
        Ok(v) => Ok(Ok(v)),
        Err(Stop::NoPlan(n)) => Ok(Err(n)),
        Err(Stop::Error(e)) => Err(e),
    }
}

/// How far the pelvis moves toward the centroid of the three holds that stay, as a fraction
/// of the way, before a release (the reach scene's hand-tuned 12 mm shift generalised).
const SHIFT_FRACTION: f64 = 0.15;
/// Cap on that shift, m.
const SHIFT_MAX_M: f64 = 0.02;
/// How far a free limb backs off the wall while it moves, m (ring radius 12 mm plus the hook).
const BACK_OFF_M: f64 = 0.025;
/// Durations of the phases, s: shift, back off, cross, in, grip-to-settle, settle.
const SHIFT_S: f64 = 1.0;
const BACK_OFF_S: f64 = 0.5;
const CROSS_S: f64 = 1.5;
const IN_S: f64 = 0.5;
const GRIP_AFTER_S: f64 = 0.2;
const SETTLE_S: f64 = 1.0;
/// Waypoint spacing along a phase, s (cubic interpolation between them).
const STEP_S: f64 = 0.1;
/// Stance tolerance, m: the stance solver's own (far below the simulator's 15 mm capture radius).
const STANCE_TOL_M: f64 = climb_robot::STANCE_TOLERANCE_M;
/// Tolerance accepted where the tight one cannot be met (a limb at the edge of its reach), m:
/// a grip engages within the 15 mm capture radius and anchors where the limb is, so 3 mm off
/// a ring centre costs nothing but a 3 mm shorter move.
const LOOSE_TOL_M: f64 = 3e-3;

struct Builder<'a> {
    model: &'a Model,
    frames: [LinkId; 4],
    holds: BTreeMap<String, Point3<f64>>,
    locked: Vec<usize>,
    preferred: Vec<f64>,
    base: Isometry3<f64>,
    q: Vec<f64>,
    t: f64,
    waypoints: Vec<Waypoint>,
    events: Vec<Event>,
}

impl Builder<'_> {
    fn hold(&self, id: &str) -> Result<Point3<f64>, Stop> {
        self.holds.get(id).copied().ok_or_else(|| {
            Stop::Error(PlanError::arg("plan", id, "the plan names an unknown hold"))
        })
    }

    fn targets(&self, points: &[(usize, Point3<f64>)]) -> Vec<StanceTarget> {
        points
            .iter()
            .map(|&(l, p)| StanceTarget {
                link: self.frames[l],
                point_in_link: Point3::origin(),
                world_target: p,
            })
            .collect()
    }

    /// Solve a stance from the current one and append it as a waypoint `dt` later.
    fn step(
        &mut self,
        points: &[(usize, Point3<f64>)],
        base_seed: Isometry3<f64>,
        free_base: bool,
        dt: f64,
        what: &str,
    ) -> Result<(), Stop> {
        let req = StanceRequest {
            targets: self.targets(points),
            world_from_root_seed: base_seed,
            q_seed: self.q.clone(),
            q_preferred: self.preferred.clone(),
            locked_dofs: self.locked.clone(),
            free_base,
            tolerance_m: STANCE_TOL_M,
            max_iterations: 500,
        };
        // Near the edge of the reachable set the pull toward the preferred posture can hold
        // the solver short of a target; then solve again pulled toward the current pose only.
        let s = ik::solve_stance(self.model, &req)
            .or_else(|_| {
                let loose = StanceRequest {
                    q_preferred: self.q.clone(),
                    tolerance_m: LOOSE_TOL_M,
                    ..req.clone()
                };
                ik::solve_stance(self.model, &loose)
            })
            .map_err(|e| {
                no_plan(format!(
                    "whole-body motion, {what} at t = {:.1} s: {e}",
                    self.t + dt
                ))
            })?;
        self.base = s.world_from_root;
        self.q = s.q;
        self.t += dt;
        self.waypoints.push(Waypoint {
            t_s: round_us(self.t),
            q_rad: self.q.clone(),
        });
        Ok(())
    }

    fn hold_still(&mut self, dt: f64) {
        self.t += dt;
        self.waypoints.push(Waypoint {
            t_s: round_us(self.t),
            q_rad: self.q.clone(),
        });
    }

    fn event(&mut self, t: f64, kind: EventKind, limb: usize, hold: Option<String>) {
        self.events.push(Event {
            t_s: round_us(t),
            kind,
            limb: Limb::ALL[limb],
            hold: hold.map(HoldId::from),
        });
    }
    /// One limb move of the whole-body motion, from configuration `from` to `to` (none when
    /// they hold the same holds): shift, release, back off, cross, in, grip, settle.
    fn limb_move(
        &mut self,
        from: &BTreeMap<Limb, String>,
        to: &BTreeMap<Limb, String>,
    ) -> Result<(), Stop> {
        let Some(limb) = (0..4).find(|&l| from.get(&Limb::ALL[l]) != to.get(&Limb::ALL[l])) else {
            return Ok(());
        };
        let at = |c: &BTreeMap<Limb, String>, l: usize| -> Result<Point3<f64>, Stop> {
            let id = c.get(&Limb::ALL[l]).ok_or_else(|| {
                Stop::Error(PlanError::arg(
                    "plan",
                    Limb::ALL[l],
                    "a plan configuration lacks this limb",
                ))
            })?;
            self.hold(id)
        };
        let mut stay = Vec::new();
        for l in (0..4).filter(|&l| l != limb) {
            stay.push((l, at(from, l)?));
        }
        let (old, new) = (at(from, limb)?, at(to, limb)?);
        let new_id = to[&Limb::ALL[limb]].clone();
        let what = format!(
            "shifting before {} lets go of {}",
            Limb::ALL[limb],
            from[&Limb::ALL[limb]]
        );
        self.shift(&stay, limb, old, &what)?;
        let t_release = self.t;
        self.event(t_release, EventKind::Release, limb, None);
        self.carry(&stay, limb, (old, new), &new_id)?;
        self.grip_and_settle(&stay, limb, new, new_id)
    }

    /// Shift the pelvis toward the three holds that stay (`stay`; four grips, `limb` on
    /// `old`, base pinned).
    fn shift(
        &mut self,
        stay: &[(usize, Point3<f64>)],
        limb: usize,
        old: Point3<f64>,
        what: &str,
    ) -> Result<(), Stop> {
        let centroid = stay.iter().map(|(_, p)| p.coords).sum::<Vector3<f64>>() / 3.0;
        let b0 = self.base;
        let mut d = centroid - b0.translation.vector;
        d.y = 0.0;
        let d = d * SHIFT_FRACTION;
        let d = if d.norm() > SHIFT_MAX_M {
            d * (SHIFT_MAX_M / d.norm())
        } else {
            d
        };
        let n = (SHIFT_S / STEP_S).round() as usize;
        let mut four = stay.to_vec();
        four.push((limb, old));
        for k in 1..=n {
            let seed = Isometry3::from_parts(
                Translation3::from(b0.translation.vector + d * ease(k as f64 / n as f64)),
                b0.rotation,
            );
            self.step(&four, seed, false, SHIFT_S / n as f64, what)?;
        }
        Ok(())
    }

    /// Back off, cross, in: the free limb's frame follows the path from `old` to `new`,
    /// three grips held.
    fn carry(
        &mut self,
        stay: &[(usize, Point3<f64>)],
        limb: usize,
        (old, new): (Point3<f64>, Point3<f64>),
        new_id: &str,
    ) -> Result<(), Stop> {
        let back = Vector3::new(0.0, -BACK_OFF_M, 0.0);
        for (a, z, dur) in [
            (old, old + back, BACK_OFF_S),
            (old + back, new + back, CROSS_S),
            (new + back, new, IN_S),
        ] {
            let n = (dur / STEP_S).round().max(1.0) as usize;
            for k in 1..=n {
                let p = a + (z - a) * ease(k as f64 / n as f64);
                let mut pts = stay.to_vec();
                pts.push((limb, p));
                let seed = self.base;
                self.step(
                    &pts,
                    seed,
                    true,
                    dur / n as f64,
                    &format!("{} moving to {new_id}", Limb::ALL[limb]),
                )?;
            }
        }
        Ok(())
    }

    /// Grip `new_id` at `new`, then settle back toward the preferred posture on four grips.
    fn grip_and_settle(
        &mut self,
        stay: &[(usize, Point3<f64>)],
        limb: usize,
        new: Point3<f64>,
        new_id: String,
    ) -> Result<(), Stop> {
        self.event(
            self.t + GRIP_AFTER_S,
            EventKind::Grip,
            limb,
            Some(new_id.clone()),
        );
        self.hold_still(GRIP_AFTER_S + 0.3);
        let mut four = stay.to_vec();
        four.push((limb, new));
        let n = (SETTLE_S / STEP_S).round() as usize;
        for _ in 0..n {
            let seed = self.base;
            self.step(
                &four,
                seed,
                true,
                SETTLE_S / n as f64,
                &format!("settling on {new_id}"),
            )?;
        }
        Ok(())
    }
}

fn round_us(t: f64) -> f64 {
    (t * 1e6).round() / 1e6
}

/// Smooth 0 → 1 over a phase (zero speed at both ends).
fn ease(s: f64) -> f64 {
    0.5 - 0.5 * (std::f64::consts::PI * s).cos()
}

/// The trajectory of a family-group walk, starting hung on `configs[0]` (the stance solver
/// pulled toward the hang posture): the start state and the motion (joint names in model
/// order, cubic waypoints, grip/release events).
pub fn whole_body_trajectory(
    world: &World,
    robot: &ClimbingRobot,
    configs: &[BTreeMap<Limb, String>],
) -> MotionResult {
    finish(whole_body(world, robot, configs))
}

fn world_holds(world: &World) -> BTreeMap<String, Point3<f64>> {
    world
        .holds
        .all()
        .iter()
        .map(|h| (h.id.clone(), h.world_m))
        .collect()
}

fn whole_body(
    world: &World,
    robot: &ClimbingRobot,
    configs: &[BTreeMap<Limb, String>],
) -> Result<(RobotState, Trajectory), Stop> {
    let model = robot.model();
    let first = configs
        .first()
        .ok_or_else(|| no_plan("the plan has no configurations".into()))?;
    let holds = world_holds(world);
    let mut start_world = world.clone();
    start_world.start.holds = Limb::ALL.map(|l| first.get(&l).cloned());
    let start = start_world
        .start_request(model)
        .and_then(|req| {
            climb_robot::solve_start(robot, &req)
                .map_err(|e| SceneError::robot(&start_world.scene_path, e))
        })
        .map_err(|e| Stop::Error(e.into()))?;
    let locked = robot.locked_dofs();
    let mut b = Builder {
        model,
        frames: Limb::ALL.map(|l| robot.frame(l)),
        holds,
        locked,
        preferred: start.q.clone(),
        base: start.world_from_root,
        q: start.q.clone(),
        t: 0.0,
        waypoints: vec![Waypoint {
            t_s: 0.0,
            q_rad: start.q.clone(),
        }],
        events: Vec::new(),
    };
    b.hold_still(0.5);
    for w in configs.windows(2) {
        b.limb_move(&w[0], &w[1])?;
    }
    b.hold_still(1.0);
    let trajectory = Trajectory {
        joints: model.dof_names().iter().map(|s| s.to_string()).collect(),
        interpolation: Interpolation::Cubic,
        waypoints: b.waypoints,
        events: b.events,
        source: None,
    };
    Ok((start, trajectory))
}

/// The root pose of a planned stance.
fn stance_base(s: &crate::local::StanceRecord) -> Isometry3<f64> {
    let [x, y, z, w] = s.base_quaternion_xyzw;
    let rot = climb_model::nalgebra::UnitQuaternion::from_quaternion(
        climb_model::nalgebra::Quaternion::new(w, x, y, z),
    );
    Isometry3::from_parts(Translation3::from(Vector3::from(s.base_position_m)), rot)
}

/// A sample of the consistent paper motion at time `t`: the whole-body stance on `targets`,
/// the base free near `base`, pulled toward `q_lin` (at the loose tolerance if the tight one
/// fails).
fn solve_sample(
    model: &Model,
    targets: Vec<StanceTarget>,
    base: Isometry3<f64>,
    q_lin: &[f64],
    locked: &[usize],
    t: f64,
) -> Result<Vec<f64>, Stop> {
    let req = StanceRequest {
        targets,
        world_from_root_seed: base,
        q_seed: q_lin.to_vec(),
        q_preferred: q_lin.to_vec(),
        locked_dofs: locked.to_vec(),
        free_base: true,
        tolerance_m: STANCE_TOL_M,
        max_iterations: 300,
    };
    let st = ik::solve_stance(model, &req)
        .or_else(|_| {
            ik::solve_stance(
                model,
                &StanceRequest {
                    tolerance_m: LOOSE_TOL_M,
                    ..req.clone()
                },
            )
        })
        .map_err(|e| no_plan(format!("consistent paper motion at t = {t:.2} s: {e}")))?;
    Ok(st.q)
}

/// Where a paper-motion plan starts: its first stance's holds (`start_holds`), root pose and
/// joint angles, polished by the stance solver.
fn plan_start(
    robot: &ClimbingRobot,
    holds: &BTreeMap<String, Point3<f64>>,
    start_holds: &BTreeMap<Limb, String>,
    first: &crate::local::StanceRecord,
) -> Result<RobotState, Stop> {
    // Start where the plan starts: its first stance's holds, root pose and joint angles,
    // polished by the stance solver to its tolerance (the plan's IK stops at 0.1 mm).
    let mut hang = HangRequest::new(
        robot,
        start_holds
            .iter()
            .map(|(l, h)| {
                holds
                    .get(h)
                    .map(|p| (*l, *p))
                    .ok_or_else(|| Stop::Error(PlanError::arg("plan", h, "unknown hold")))
            })
            .collect::<Result<_, _>>()?,
        first.q_rad.clone(),
    );
    let first_pose = stance_base(first);
    hang.base_rotation = first_pose.rotation;
    hang.base_seed = Some(first_pose.translation.vector);
    let s = climb_robot::hang(robot, &hang)
        .map_err(|e| no_plan(format!("the plan's first stance: {e}")))?;
    let start = RobotState {
        world_from_root: s.world_from_root,
        q: s.q,
        grips: Limb::ALL.map(|l| start_holds.get(&l).cloned()),
    };
    Ok(start)
}

/// Spacing of the re-solved waypoints of [`consistent_paper_trajectory`], s.
const CONSISTENT_STEP_S: f64 = 0.1;

/// The dissertation's local-planner motion made consistent with the grips: between two
/// consecutive stances the planner interpolates joint angles linearly, which does not keep
/// the gripping limbs on their rings (the servos then squeeze the body between the holds,
/// up to 12 N on the pegboard). Here every 0.1 s the interpolated pose is re-solved as a
/// whole-body stance: gripping limbs on their holds, a free limb where the interpolated pose
/// puts it, the base free near its interpolated pose. Stances and events are the planner's.
pub fn consistent_paper_trajectory(
    world: &World,
    robot: &ClimbingRobot,
    plan: &crate::local::LocalPlan,
) -> MotionResult {
    finish(consistent_paper(world, robot, plan))
}

fn consistent_paper(
    world: &World,
    robot: &ClimbingRobot,
    plan: &crate::local::LocalPlan,
) -> Result<(RobotState, Trajectory), Stop> {
    let model = robot.model();
    let frames: Vec<(Limb, LinkId)> = Limb::ALL.iter().map(|l| (*l, robot.frame(*l))).collect();
    let holds = world_holds(world);
    let locked: Vec<usize> = robot.locked_dofs();
    let start_holds = plan.configs.first().cloned().unwrap_or_default();
    let mut events = plan.trajectory.events.clone();
    events.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    // The hold a limb grips at time t (None while free).
    let gripping = |limb: Limb, t: f64| -> Option<String> {
        let mut hold = start_holds.get(&limb).cloned();
        for e in events
            .iter()
            .filter(|e| e.limb == limb && e.t_s <= t + 1e-9)
        {
            hold = match e.kind {
                EventKind::Grip => e.hold.as_ref().map(HoldId::to_string),
                EventKind::Release => None,
            };
        }
        hold
    };
    let stances = &plan.stances;
    let first = stances
        .first()
        .ok_or_else(|| no_plan("the plan has no stances".into()))?;
    let mut waypoints = vec![Waypoint {
        t_s: first.t_s,
        q_rad: first.q_rad.clone(),
    }];
    let mut q = first.q_rad.clone();
    for w in stances.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let span = b.t_s - a.t_s;
        if span <= 1e-9 {
            continue;
        }
        let (ga, gb) = (stance_base(a), stance_base(b));
        let n = (span / CONSISTENT_STEP_S).ceil().max(1.0) as usize;
        for k in 1..=n {
            let s = k as f64 / n as f64;
            let t = a.t_s + span * s;
            let base = Isometry3::from_parts(
                Translation3::from(ga.translation.vector.lerp(&gb.translation.vector, s)),
                ga.rotation.slerp(&gb.rotation, s),
            );
            let q_lin: Vec<f64> = a
                .q_rad
                .iter()
                .zip(&b.q_rad)
                .map(|(x, y)| x + (y - x) * s)
                .collect();
            let poses = model.link_poses(&base, &q_lin)?;
            let mut targets = Vec::new();
            for (limb, link) in &frames {
                let p = match gripping(*limb, t - 1e-6) {
                    Some(h) => *holds.get(&h).ok_or_else(|| {
                        Stop::Error(PlanError::arg("plan", &h, "the plan names an unknown hold"))
                    })?,
                    None => poses[link.0] * Point3::origin(),
                };
                targets.push(StanceTarget {
                    link: *link,
                    point_in_link: Point3::origin(),
                    world_target: p,
                });
            }
            q = solve_sample(model, targets, base, &q_lin, &locked, t)?;
            waypoints.push(Waypoint {
                t_s: round_us(t),
                q_rad: q.clone(),
            });
        }
    }
    // Hold the last pose until the planner's trajectory ends.
    let end = round_us(plan.trajectory.end_time());
    if end > waypoints.last().map(|w| w.t_s).unwrap_or(0.0) {
        waypoints.push(Waypoint {
            t_s: round_us(end),
            q_rad: q,
        });
    }
    let start = plan_start(robot, &holds, &start_holds, first)?;
    let trajectory = crate::linear_trajectory(model, waypoints, events);
    Ok((start, trajectory))
}
