//! The local planner (§6.5): the route's right-hand moves and family hold groups turned into
//! 4-3-4 contact stances, whole-body poses and a timed joint trajectory.
//!
//! 1. **Family-group sequence.** The route gives the right-hand holds V_a → V_b → …; a
//!    right-hand move V_a → V_b keeps the other three limbs on a family group the two share.
//!    After arriving at V_b the other limbs re-grip one at a time through family groups of
//!    V_b until the robot stands on a group V_b shares with the next hold (§6.6, Figs 6.15–
//!    6.18). *Choice:* that walk is a breadth-first search over V_b's groups (neighbours differ
//!    in one limb), fewest moves first, ties to the smaller (LH, LF, RF); the first group is
//!    the shared one with the most scan samples (the deepest inside the reach discs).
//! 2. **Stances.** Every limb move is `shift` (4 contacts, the body moves so that the limb
//!    about to let go carries no force: the other three balance it), `swing` (3 contacts, the
//!    free limb halfway, off the wall), `reach` (the limb on its new hold, still unloaded) and
//!    `settle` (4 contacts, the body at the new group's balance point). The body point of a
//!    stance is searched near its family group's mean scan point.
//! 3. **Poses.** The torso stays upright facing the wall; for each body point the pelvis is
//!    tried from the nearest distance to the wall outwards ([`PELVIS_STANDOFFS_M`]), keeping the
//!    centre of mass close to the wall, and the limbs are solved by `climb_model::ik` with the
//!    base fixed. A stance is accepted when its limb frames reach their targets and it passes
//!    the equilibrium test (the dissertation's planar test, and the 3-D test when selected).
//! 4. **Timing.** Consecutive stances become waypoints; a segment lasts at least half of
//!    `move_duration_s` and long enough that no joint exceeds [`SPEED_FRACTION`] of the servo's
//!    no-load speed (linear interpolation: constant speed on a segment). Release events open the
//!    swing, grip events close the reach.

use climb_model::{
    LinkId, Model, ik,
    nalgebra::{Isometry3, Point3, Translation3, Vector3},
};
use climb_robot::{ClimbingRobot, Limb};
use climb_scene::trajectory::{Event, EventKind, Trajectory, Waypoint};
use climb_scene::{Equilibrium, WallGeometry};
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, VecDeque};

use crate::PlanError;
use crate::equilibrium::{self, Cones, Contact, ContactKind, Verdict};
use crate::rhsa::{self, RhsaParams, Roadmap, Route, WallHold};

/// Joints move at most at this fraction of the no-load speed: the dissertation's robot
/// climbed "at very slow velocity" (§6.6), and a DC servo at a quarter of its no-load speed
/// still has three quarters of its stall torque.
pub const SPEED_FRACTION: f64 = 0.25;
/// Pelvis distances in front of the rings' centre plane tried for a stance, nearest first, m.
pub const PELVIS_STANDOFFS_M: [f64; 7] = [0.035, 0.045, 0.055, 0.07, 0.09, 0.11, 0.13];
/// Links other than the hooked forearms and the feet keep this far in front of the wall
/// face, m. Zero refuses any penetration; a 2 mm margin leaves the 3-D test without a stance
/// for one of the pegboard's foot moves.
pub const WALL_CLEARANCE_M: f64 = 0.0;
/// A limb frame counts as on its target within this distance, m (a tenth of a millimetre;
/// the simulator captures a ring within 15 mm).
pub const IK_TOL_M: f64 = 1e-4;
/// Time a limb waits on its new hold before the grip event, s: the position servos lag their
/// targets under load, so the hook or sole gets a moment to settle onto the ring.
pub const GRIP_DWELL_S: f64 = 0.5;
/// How far a swinging limb is held off the wall at mid-swing, m.
pub const SWING_LIFT_M: f64 = 0.03;
/// Body-point search offsets around a stance's preferred point, mm.
const SEARCH_OFFSETS_MM: [[f64; 2]; 9] = [
    [0.0, 0.0],
    [15.0, 0.0],
    [-15.0, 0.0],
    [0.0, 15.0],
    [0.0, -15.0],
    [30.0, 0.0],
    [-30.0, 0.0],
    [0.0, 30.0],
    [0.0, -30.0],
];

/// Hold indices of the four limbs in [`Limb`](climb_robot::Limb) order.
pub type Config = [usize; 4];

/// Settings of the local planner.
#[derive(Debug, Clone, PartialEq)]
pub struct LocalParams {
    pub move_duration_s: f64,
    /// The equilibrium test every stance must pass.
    pub test: Equilibrium,
    pub gravity_m_s2: Vector3<f64>,
    pub tau_max_nm: f64,
    pub speed_max_rad_s: f64,
    /// The board, to place holds (wall mm) and the body in the world.
    pub wall: WallGeometry,
    /// The contact cones of the 3-D test.
    pub cones: Cones,
}

/// The phase of a limb move a stance belongs to (§6.5).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// The start: four contacts.
    Hang,
    /// Four contacts, the body moved so the limb about to let go carries nothing.
    Shift,
    /// Three contacts, the free limb halfway, off the wall.
    Swing,
    /// The free limb on its new hold, still unloaded.
    Reach,
    /// Four contacts at the new family group's balance point.
    Settle,
}

/// One emitted stance.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct StanceRecord {
    pub phase: Phase,
    /// Number of limbs carrying load (4 or 3).
    pub contacts: usize,
    /// Holds by limb (the free limb's old hold during `shift`/`swing`, its new one at `reach`).
    pub holds: BTreeMap<Limb, String>,
    /// The limb that moves in this limb move, if any.
    pub free_limb: Option<Limb>,
    pub t_s: f64,
    /// Root link pose: position (m) and orientation as a quaternion (x, y, z, w).
    pub base_position_m: [f64; 3],
    pub base_quaternion_xyzw: [f64; 4],
    pub q_rad: Vec<f64>,
    pub com_m: [f64; 3],
    /// The planar test (with the loaded limbs only).
    pub paper: Verdict,
    /// The 3-D test, when selected.
    pub spatial: Option<Verdict>,
}

/// The local planner's output.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct LocalPlan {
    /// The configurations walked (hold ids by limb), one per limb move plus the start.
    pub configs: Vec<BTreeMap<Limb, String>>,
    pub stances: Vec<StanceRecord>,
    pub trajectory: Trajectory,
}

/// A family group by its holds (LH, LF, RF).
pub type GroupKey = (usize, usize, usize);

/// The family-group walk of step 1: configurations, each one limb move from the last, and
/// the body point (mm) of each. `ok(config, body)` says whether a 4-contact stance exists
/// there (the local planner asks the IK and the equilibrium test; it is asked lazily, only
/// for the groups the walk reaches, as Bretl's stance-graph planners do).
pub fn config_sequence(
    map: &Roadmap,
    holds: &[WallHold],
    rp: &RhsaParams,
    route: &Route,
    ok: &mut dyn FnMut(&Config, [f64; 2]) -> bool,
) -> Result<Vec<(Config, [f64; 2])>, PlanError> {
    let nodes = &route.nodes;
    let samples = |v: usize, g: GroupKey| rhsa::group_body(holds, rp, map.v[v].hold, g);
    let cfg = |v: usize, g: GroupKey| -> (Config, [f64; 2]) {
        let body = samples(v, g).map(|x| x.0).unwrap_or([0.0; 2]);
        ([g.0, map.v[v].hold, g.1, g.2], body)
    };
    let mut admissible = |v: usize, g: GroupKey| {
        let (c, b) = cfg(v, g);
        ok(&c, b)
    };
    // Groups of `v` in order of preference: most scan samples first, then by key.
    let ranked = |v: usize| -> Vec<GroupKey> {
        let mut g: Vec<(usize, GroupKey)> = map.v[v]
            .groups
            .iter()
            .map(|g| (samples(v, g.key()).map_or(0, |s| s.1), g.key()))
            .collect();
        g.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
        g.into_iter().map(|x| x.1).collect()
    };
    let first = nodes[0];
    let mut g = None;
    for k in ranked(first) {
        let shared = nodes.get(1).is_none_or(|&n| map.v[n].group(k).is_some());
        if shared && admissible(first, k) && nodes.get(1).is_none_or(|&n| admissible(n, k)) {
            g = Some(k);
            break;
        }
    }
    let mut g = g.ok_or_else(|| {
        PlanError::arg(
            "route",
            format!("start V{}", first + 1),
            "no family group of the start hold gives a reachable, balanced stance",
        )
    })?;
    let mut out = vec![cfg(first, g)];
    for w in 0..nodes.len().saturating_sub(1) {
        // The right hand moves; the group stays (its body point is now V_b's).
        let b = nodes[w + 1];
        out.push(cfg(b, g));
        if let Some(&c) = nodes.get(w + 2) {
            for step in bfs_groups(map, b, g, c, &mut admissible)? {
                g = step;
                out.push(cfg(b, g));
            }
        }
    }
    Ok(out)
}

/// Most groups the walk between two right-hand moves may examine (each costs IK solves).
pub const MAX_BFS_EXPANSIONS: usize = 400;

/// Shortest walk through `v`'s admissible groups from `from` to a group shared with `next`
/// that is admissible there too (excluding `from`); groups are neighbours when they differ in
/// one limb.
fn bfs_groups(
    map: &Roadmap,
    v: usize,
    from: GroupKey,
    next: usize,
    admissible: &mut dyn FnMut(usize, GroupKey) -> bool,
) -> Result<Vec<GroupKey>, PlanError> {
    let groups = &map.v[v].groups;
    let goal = |k: GroupKey, adm: &mut dyn FnMut(usize, GroupKey) -> bool| {
        map.v[next].group(k).is_some() && adm(next, k)
    };
    if goal(from, admissible) {
        return Ok(Vec::new());
    }
    let idx = |k| groups.binary_search_by(|g| g.key().cmp(&k)).ok();
    let start = idx(from).ok_or_else(|| {
        PlanError::arg(
            "route",
            "family group",
            "the group is not one of the hold's",
        )
    })?;
    let mut prev = vec![usize::MAX; groups.len()];
    prev[start] = start;
    let mut queue = VecDeque::from([start]);
    let mut expanded = 0;
    while let Some(u) = queue.pop_front() {
        if u != start && goal(groups[u].key(), admissible) {
            let mut path = vec![groups[u].key()];
            let mut x = u;
            while prev[x] != start {
                x = prev[x];
                path.push(groups[x].key());
            }
            path.reverse();
            return Ok(path);
        }
        expanded += 1;
        if expanded > MAX_BFS_EXPANSIONS {
            break;
        }
        let ku = groups[u].key();
        for (i, g) in groups.iter().enumerate() {
            let k = g.key();
            let diff = (k.0 != ku.0) as u8 + (k.1 != ku.1) as u8 + (k.2 != ku.2) as u8;
            if diff == 1 && prev[i] == usize::MAX {
                prev[i] = u;
                if admissible(v, k) {
                    queue.push_back(i);
                }
            }
        }
    }
    Err(PlanError::arg(
        "route",
        format!("V{} → V{}", v + 1, next + 1),
        "no sequence of one-limb moves through reachable, balanced stances reaches a family group shared with the next hold",
    ))
}

struct Solver<'a> {
    model: &'a Model,
    /// The four limb chains (arms from the chest, legs from the pelvis) in [`Limb`](climb_robot::Limb) order,
    /// and each chain's root frame in the pelvis frame (the waist stays at 0).
    limbs: Vec<ik::Chain>,
    pelvis_from_root: Vec<Isometry3<f64>>,
    holds: &'a [WallHold],
    p: &'a LocalParams,
    limb_links: [LinkId; 4],
    posture: Vec<f64>,
    /// How each limb holds (the robot's description).
    contacts: [ContactKind; 4],
    /// Which limbs have the KHR-3HV arm's structure (solved analytically).
    arms: [bool; 4],
    /// The root's orientation facing the wall.
    facing: nalgebra::UnitQuaternion<f64>,
}

/// A solved pose.
#[derive(Clone)]
struct Pose {
    base: Isometry3<f64>,
    q: Vec<f64>,
    com: Point3<f64>,
    paper: Verdict,
    spatial: Option<Verdict>,
}

impl Solver<'_> {
    /// Whether every link that may touch the board (all but the hooked forearms and the feet,
    /// whose contact with the ring is the grip, as in the simulator) stays [`WALL_CLEARANCE_M`]
    /// in front of the wall face y = 0. Without it stances put knees and elbows into the
    /// board, and the simulator's collisions push the body off its planned pose.
    fn clears_wall(&self, base: &Isometry3<f64>, q: &[f64]) -> bool {
        let Ok(poses) = self.model.link_poses(base, q) else {
            return false;
        };
        let engaging: Vec<LinkId> = self
            .limb_links
            .iter()
            .filter_map(|&l| self.model.parent_link(l))
            .collect();
        !crate::box_corners(self.model, &poses, &engaging).any(|(_, c)| c.y >= -WALL_CLEARANCE_M)
    }

    fn hold_world(&self, h: usize) -> Point3<f64> {
        let w = &self.holds[h];
        self.p.wall.wall_to_world([w.x_mm, w.y_mm])
    }

    fn body_world(&self, body_mm: [f64; 2], off_m: f64) -> Isometry3<f64> {
        let p = self.p.wall.wall_to_world(body_mm);
        Isometry3::from_parts(Translation3::new(p.x, p.y - off_m, p.z), self.facing)
    }

    /// Solve the limbs for `targets` (limb index → world point) with the base at `body_mm`,
    /// testing equilibrium on the `loaded` limbs. Tries pelvis standoffs nearest first and the
    /// search offsets around `body_mm`.
    fn solve(
        &self,
        body_mm: [f64; 2],
        targets: &[(usize, Point3<f64>)],
        loaded: &[(usize, usize)],
        seed: &[f64],
    ) -> Option<Pose> {
        self.solve_at(&SEARCH_OFFSETS_MM, body_mm, targets, loaded, seed)
    }

    fn solve_at(
        &self,
        offsets: &[[f64; 2]],
        body_mm: [f64; 2],
        targets: &[(usize, Point3<f64>)],
        loaded: &[(usize, usize)],
        seed: &[f64],
    ) -> Option<Pose> {
        for &off in offsets {
            let b = [body_mm[0] + off[0], body_mm[1] + off[1]];
            for d in PELVIS_STANDOFFS_M {
                let base = self.body_world(b, d);
                let Some(q) = self.limbs_ik(&base, targets, seed) else {
                    continue;
                };
                if !self.clears_wall(&base, &q) {
                    continue;
                }
                if let Some(pose) = self.test(base, q, loaded) {
                    return Some(pose);
                }
            }
        }
        None
    }

    /// Per-limb IK with the base fixed: the arms by the analytic Paden–Kahan solution
    /// (`ik::arm_position`, upper-arm yaw tried from 0 outwards to ±1.5 rad, the branch nearest the seed),
    /// the legs by damped least squares from the seed and from the climbing posture.
    fn limbs_ik(
        &self,
        base: &Isometry3<f64>,
        targets: &[(usize, Point3<f64>)],
        seed: &[f64],
    ) -> Option<Vec<f64>> {
        let mut q = seed.to_vec();
        for &(l, p) in targets {
            let limb = &self.limbs[l];
            let world_from_root = base * self.pelvis_from_root[l];
            let t = world_from_root.inverse() * p;
            let seed_a: Vec<f64> = limb.dofs.iter().map(|&d| seed[d]).collect();
            let dist = |a: &[f64]| {
                a.iter()
                    .zip(&seed_a)
                    .map(|(x, y)| (x - y).powi(2))
                    .sum::<f64>()
            };
            let mut best: Option<Vec<f64>> = None;
            if self.arms[l] {
                for yaw in [0.0, 0.4, -0.4, 0.8, -0.8, 1.2, -1.2, 1.5, -1.5] {
                    if let Ok(branches) = ik::arm_position(limb, &t, yaw) {
                        for br in branches {
                            if best.as_ref().is_none_or(|b| dist(&br) < dist(b)) {
                                best = Some(br);
                            }
                        }
                    }
                    if best.is_some() {
                        break;
                    }
                }
            } else {
                let opts = ik::DlsOptions {
                    max_iterations: 150,
                    tolerance: IK_TOL_M * 0.1,
                    damping: 1e-3,
                };
                let posture_a: Vec<f64> = limb.dofs.iter().map(|&d| self.posture[d]).collect();
                for s0 in [&seed_a, &posture_a] {
                    let (a, err) = ik::dls(limb, &ik::Target::Position(t), s0, &opts);
                    if err < IK_TOL_M {
                        best = Some(a);
                        break;
                    }
                }
            }
            let a = best?;
            for (i, &d) in limb.dofs.iter().enumerate() {
                q[d] = a[i];
            }
        }
        Some(q)
    }

    /// The equilibrium tests of a pose with `loaded` (limb, hold) contacts.
    fn test(&self, base: Isometry3<f64>, q: Vec<f64>, loaded: &[(usize, usize)]) -> Option<Pose> {
        let com = self.model.center_of_mass(&base, &q).ok()?;
        let mg = self.model.total_mass() * self.p.gravity_m_s2.norm();
        let contacts: Vec<(ContactKind, [f64; 2])> = loaded
            .iter()
            .map(|&(l, h)| {
                let p = self.hold_world(h);
                (self.contacts[l], [p.x, p.z])
            })
            .collect();
        let paper = equilibrium::planar([com.x, com.z], &contacts, mg);
        if !paper.feasible {
            return None;
        }
        let spatial = match self.p.test {
            Equilibrium::Paper => None,
            Equilibrium::Spatial => {
                let cs: Vec<Contact> = loaded
                    .iter()
                    .map(|&(l, _)| Contact {
                        kind: self.contacts[l],
                        link: self.limb_links[l],
                        point_in_link: Point3::origin(),
                    })
                    .collect();
                let v = equilibrium::spatial(
                    self.model,
                    &base,
                    &q,
                    &cs,
                    &self.p.gravity_m_s2,
                    self.p.tau_max_nm,
                    &self.p.cones,
                )
                .ok()?;
                if !v.feasible {
                    return None;
                }
                Some(v)
            }
        };
        Some(Pose {
            base,
            q,
            com,
            paper,
            spatial,
        })
    }
}

/// A stance of the local plan: phase, limbs carrying load, configuration, free limb, pose.
type Placed = (Phase, usize, Config, Option<usize>, Pose);

/// The equilibrium tests' error when a limb move finds no stance.
fn no_stance(what: String) -> PlanError {
    PlanError::arg("local planner", what, "no balanced, reachable stance found")
}

/// Hold ids of a configuration by limb.
fn config_ids(holds: &[WallHold], c: &Config) -> BTreeMap<Limb, String> {
    Limb::ALL
        .iter()
        .zip(c)
        .map(|(l, h)| (*l, holds[*h].id.clone()))
        .collect()
}

/// Every limb of `c` loaded on its hold.
fn loaded_all(c: &Config) -> Vec<(usize, usize)> {
    (0..4).map(|l| (l, c[l])).collect()
}

/// Largest joint difference between `a` and `b`, rad.
fn max_dq(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Plan the stances and the trajectory along `route`.
pub fn plan(
    robot: &ClimbingRobot,
    holds: &[WallHold],
    rp: &RhsaParams,
    map: &Roadmap,
    route: &Route,
    p: &LocalParams,
) -> Result<LocalPlan, PlanError> {
    let s = Solver::new(robot, holds, p)?;
    // Lazily checked 4-contact stances, memoised by configuration.
    let mut memo: std::collections::HashMap<Config, bool> = std::collections::HashMap::new();
    let configs = config_sequence(map, holds, rp, route, &mut |c: &Config, b: [f64; 2]| {
        *memo.entry(*c).or_insert_with(|| {
            let targets: Vec<(usize, Point3<f64>)> =
                (0..4).map(|l| (l, s.hold_world(c[l]))).collect();
            let loaded: Vec<(usize, usize)> = (0..4).map(|l| (l, c[l])).collect();
            // At the body point itself only (the admissibility check of a group).
            s.solve_at(&SEARCH_OFFSETS_MM[..1], b, &targets, &loaded, &s.posture)
                .is_some()
        })
    })?;
    let (c0, b0) = configs[0];
    let hang = s
        .solve(b0, &s.all(&c0), &loaded_all(&c0), &s.posture)
        .ok_or_else(|| no_stance(format!("start {:?}", config_ids(holds, &c0))))?;
    let mut body = b0;
    let mut stances: Vec<Placed> = vec![(Phase::Hang, 4, c0, None, hang)];
    for w in configs.windows(2) {
        let last_q = stances.last().unwrap().4.q.clone();
        let (four, end) = s.limb_move(w[0].0, w[1], body, &last_q)?;
        body = end;
        stances.extend(four);
    }
    let (waypoints, events, records) = s.timed(&stances, &c0);
    Ok(LocalPlan {
        configs: configs.iter().map(|(c, _)| config_ids(holds, c)).collect(),
        stances: records,
        trajectory: crate::linear_trajectory(robot.model(), waypoints, events),
    })
}

impl<'a> Solver<'a> {
    /// The solver of a robot on `holds` with the local planner's settings.
    fn new(
        robot: &'a ClimbingRobot,
        holds: &'a [WallHold],
        p: &'a LocalParams,
    ) -> Result<Solver<'a>, PlanError> {
        let model = robot.model();
        let limb_links = Limb::ALL.map(|l| robot.frame(l));
        let posture = robot.description().reach_q(model);
        let limbs: Vec<ik::Chain> = Limb::ALL
            .iter()
            .map(|l| robot.chain(*l))
            .collect::<Result<_, _>>()?;
        let zero = model.link_poses(&Isometry3::identity(), &model.zero_q())?;
        let pelvis_from_root = limbs
            .iter()
            .map(|l| zero[model.root().0].inverse() * zero[l.root.0])
            .collect();
        let arms = [0, 1, 2, 3].map(|l| limbs[l].structure() == ik::ChainStructure::Khr3hvArm);
        Ok(Solver {
            model,
            limbs,
            pelvis_from_root,
            holds,
            p,
            limb_links,
            posture,
            contacts: Limb::ALL.map(|l| robot.contact(l)),
            arms,
            facing: robot.facing_wall(),
        })
    }
}

impl Solver<'_> {
    /// Every limb of `c` on its hold, as IK targets.
    fn all(&self, c: &Config) -> Vec<(usize, Point3<f64>)> {
        (0..4).map(|l| (l, self.hold_world(c[l]))).collect()
    }

    /// The first body point from `from` toward `to` (at `fractions` of the way) where the
    /// limbs solve on `targets` with the `loaded` limbs balancing, and its pose.
    fn solve_toward(
        &self,
        (from, to): ([f64; 2], [f64; 2]),
        fractions: &[f64],
        targets: &[(usize, Point3<f64>)],
        loaded: &[(usize, usize)],
        seed: &[f64],
    ) -> Option<(Pose, [f64; 2])> {
        fractions.iter().find_map(|&f| {
            let b = [
                from[0] + (to[0] - from[0]) * f,
                from[1] + (to[1] - from[1]) * f,
            ];
            self.solve(b, targets, loaded, seed).map(|pose| (pose, b))
        })
    }

    /// The four stances of the limb move from configuration `ca` to `cb` (body point `bb`),
    /// from body point `body` and joint angles `last_q`: shift, swing, reach and settle; and
    /// the body point it ends at.
    fn limb_move(
        &self,
        ca: Config,
        (cb, bb): (Config, [f64; 2]),
        body: [f64; 2],
        last_q: &[f64],
    ) -> Result<([Placed; 4], [f64; 2]), PlanError> {
        let holds = self.holds;
        let limb = (0..4)
            .find(|&l| ca[l] != cb[l])
            .expect("consecutive configs differ in one limb");
        let others: Vec<(usize, usize)> =
            (0..4).filter(|&l| l != limb).map(|l| (l, ca[l])).collect();
        // Shift: all four still on their holds, the three others carry the load. Try body
        // points from the current one toward the next group's.
        let (shift, shift_body) = self
            .solve_toward(
                (body, bb),
                &[0.0, 0.25, 0.5, 0.75, 1.0],
                &self.all(&ca),
                &others,
                last_q,
            )
            .ok_or_else(|| {
                no_stance(format!(
                    "shift before moving {} from {}",
                    Limb::ALL[limb],
                    holds[ca[limb]].id
                ))
            })?;
        let to_new = |doing: &str| {
            no_stance(format!(
                "{} {doing} {}",
                Limb::ALL[limb],
                holds[cb[limb]].id
            ))
        };
        // Reach: the limb on its new hold, unloaded; the body where the shift left it, else
        // moved toward the new group's point while the three hold on.
        let (reach, reach_body) = self
            .solve_toward(
                (shift_body, bb),
                &[0.0, 0.5, 1.0],
                &self.all(&cb),
                &others,
                &shift.q,
            )
            .ok_or_else(|| to_new("reaching"))?;
        let swing = self
            .swing(
                &ca,
                &cb,
                limb,
                &others,
                (&shift, shift_body),
                (&reach, reach_body),
            )
            .ok_or_else(|| to_new("swinging to"))?;
        // Settle on all four at the new group's point; else stay where the reach left the
        // body, tested again with the four contacts.
        let settle = self
            .solve(bb, &self.all(&cb), &loaded_all(&cb), &reach.q)
            .or_else(|| self.test(reach.base, reach.q.clone(), &loaded_all(&cb)))
            .ok_or_else(|| no_stance(format!("settling on {:?}", config_ids(holds, &cb))))?;
        let end = if settle.base == reach.base {
            reach_body
        } else {
            bb
        };
        let four = [
            (Phase::Shift, 3, ca, Some(limb), shift),
            (Phase::Swing, 3, ca, Some(limb), swing),
            (Phase::Reach, 3, cb, Some(limb), reach),
            (Phase::Settle, 4, cb, Some(limb), settle),
        ];
        Ok((four, end))
    }

    /// The swing stance: the free limb halfway between its holds and lifted off the wall, the
    /// body halfway too; else the joint-space midpoint of shift and reach, checked for
    /// balance.
    fn swing(
        &self,
        ca: &Config,
        cb: &Config,
        limb: usize,
        others: &[(usize, usize)],
        (shift, shift_body): (&Pose, [f64; 2]),
        (reach, reach_body): (&Pose, [f64; 2]),
    ) -> Option<Pose> {
        let (pa, pb) = (self.hold_world(ca[limb]), self.hold_world(cb[limb]));
        let mid =
            Point3::from((pa.coords + pb.coords) / 2.0) + Vector3::new(0.0, -SWING_LIFT_M, 0.0);
        let mut targets: Vec<(usize, Point3<f64>)> = others
            .iter()
            .map(|&(l, h)| (l, self.hold_world(h)))
            .collect();
        targets.push((limb, mid));
        let mid_body = [
            (shift_body[0] + reach_body[0]) / 2.0,
            (shift_body[1] + reach_body[1]) / 2.0,
        ];
        self.solve(mid_body, &targets, others, &shift.q)
            .or_else(|| {
                // Fall back to the joint-space midpoint of shift and reach (checked for balance).
                let q: Vec<f64> = shift
                    .q
                    .iter()
                    .zip(&reach.q)
                    .map(|(a, b)| (a + b) / 2.0)
                    .collect();
                let base = Isometry3::from_parts(
                    Translation3::from(
                        (shift.base.translation.vector + reach.base.translation.vector) / 2.0,
                    ),
                    shift.base.rotation,
                );
                self.test(base, q, others)
            })
    }

    /// The timed waypoints, the grip and release events and the records of the stances
    /// (`c0` the start configuration, gripped at 0 s).
    fn timed(
        &self,
        stances: &[Placed],
        c0: &Config,
    ) -> (Vec<Waypoint>, Vec<Event>, Vec<StanceRecord>) {
        let (holds, p) = (self.holds, self.p);
        let speed = SPEED_FRACTION * p.speed_max_rad_s;
        let mut t = 0.0;
        let mut waypoints = Vec::new();
        let mut events: Vec<Event> = (0..4)
            .map(|l| Event {
                t_s: 0.0,
                kind: EventKind::Grip,
                limb: Limb::ALL[l],
                hold: Some(holds[c0[l]].id.as_str().into()),
            })
            .collect();
        let mut records = Vec::new();
        for (i, (phase, contacts, cfg, free, pose)) in stances.iter().enumerate() {
            if i > 0 {
                let prev = &stances[i - 1].4;
                let q_mid = self.midway(&stances[i - 1], &stances[i]);
                let half = p.move_duration_s / 4.0;
                t += half.max(max_dq(&prev.q, &q_mid) / speed);
                waypoints.push(Waypoint {
                    t_s: t,
                    q_rad: q_mid.clone(),
                });
                t += half.max(max_dq(&q_mid, &pose.q) / speed);
            }
            match phase {
                Phase::Swing => {
                    // Released when the swing starts, i.e. at the shift waypoint.
                    let t_release = records.last().map(|r: &StanceRecord| r.t_s).unwrap_or(0.0);
                    events.push(Event {
                        t_s: t_release,
                        kind: EventKind::Release,
                        limb: Limb::ALL[free.unwrap()],
                        hold: None,
                    });
                }
                Phase::Reach => {
                    // Arrive, dwell so the servos settle onto the ring, then grip.
                    waypoints.push(Waypoint {
                        t_s: t,
                        q_rad: pose.q.clone(),
                    });
                    t += GRIP_DWELL_S;
                    events.push(Event {
                        t_s: t,
                        kind: EventKind::Grip,
                        limb: Limb::ALL[free.unwrap()],
                        hold: Some(holds[cfg[free.unwrap()]].id.as_str().into()),
                    });
                }
                _ => {}
            }
            waypoints.push(Waypoint {
                t_s: t,
                q_rad: pose.q.clone(),
            });
            let r = pose.base.rotation.coords;
            records.push(StanceRecord {
                phase: *phase,
                contacts: *contacts,
                holds: config_ids(holds, cfg),
                free_limb: free.map(|l| Limb::ALL[l]),
                t_s: t,
                base_position_m: pose.base.translation.vector.into(),
                base_quaternion_xyzw: [r.x, r.y, r.z, r.w],
                q_rad: pose.q.clone(),
                com_m: pose.com.coords.into(),
                paper: pose.paper.clone(),
                spatial: pose.spatial.clone(),
            });
        }
        (waypoints, events, records)
    }

    /// The joint angles of the midway waypoint between two stances: the base halfway, the
    /// limbs that stay on the same hold re-solved there (so they do not drift off their
    /// rings), the rest interpolated.
    fn midway(&self, (pphase, _, pcfg, pfree, prev): &Placed, cur: &Placed) -> Vec<f64> {
        let (phase, _, cfg, free, pose) = cur;
        // Which limbs are on a hold at a stance: all but the free limb during its swing.
        let attached =
            |phase: Phase, free: Option<usize>, l: usize| phase != Phase::Swing || free != Some(l);
        let base = Isometry3::from_parts(
            Translation3::from((prev.base.translation.vector + pose.base.translation.vector) / 2.0),
            prev.base.rotation.slerp(&pose.base.rotation, 0.5),
        );
        let mut q_mid: Vec<f64> = prev
            .q
            .iter()
            .zip(&pose.q)
            .map(|(a, b)| (a + b) / 2.0)
            .collect();
        let held: Vec<(usize, Point3<f64>)> = (0..4)
            .filter(|&l| {
                attached(*pphase, *pfree, l) && attached(*phase, *free, l) && pcfg[l] == cfg[l]
            })
            .map(|l| (l, self.hold_world(cfg[l])))
            .collect();
        if let Some(q) = self.limbs_ik(&base, &held, &q_mid) {
            q_mid = q;
        }
        q_mid
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::equilibrium::spatial;
    use climb_model::LoadOptions;

    /// Residual tolerance of the SOCP's balance rows, N and N·m (clarabel's default
    /// feasibility tolerance is 1e-8 relative; forces here are a few newtons).
    const BALANCE_TOL: f64 = 1e-5;

    fn pegboard() -> (ClimbingRobot, climb_scene::World) {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
        let world = climb_scene::World::from_file(root.join("scenes/pegboard_rhsa.toml")).unwrap();
        let model = Model::from_urdf_file(&world.urdf_path, &LoadOptions::default()).unwrap();
        (ClimbingRobot::new(model).unwrap(), world)
    }

    #[test]
    fn pegboard_stances_pass_the_3d_test_and_its_forces_balance() {
        let (robot, scene) = pegboard();
        let model = robot.model();
        let holds = crate::wall_holds(&scene);
        let rp = crate::rhsa_params(&robot, &scene).unwrap();
        let map = rhsa::scan(&holds, &rp).unwrap();
        let route = rhsa::query(&map).unwrap();
        let lp = crate::local_params(&scene, Equilibrium::Paper);
        let cones = lp.cones;
        let plan = plan(&robot, &holds, &rp, &map, &route, &lp).unwrap();
        let g = scene.sim.gravity_m_s2;
        let link = |l: &Limb| robot.frame(*l);
        for s in plan.stances.iter().take(6) {
            let base = Isometry3::from_parts(
                Translation3::from(Vector3::from(s.base_position_m)),
                climb_model::nalgebra::UnitQuaternion::from_quaternion(
                    climb_model::nalgebra::Quaternion::new(
                        s.base_quaternion_xyzw[3],
                        s.base_quaternion_xyzw[0],
                        s.base_quaternion_xyzw[1],
                        s.base_quaternion_xyzw[2],
                    ),
                ),
            );
            let loaded: Vec<Limb> = Limb::ALL
                .iter()
                .copied()
                .filter(|l| s.contacts == 4 || s.free_limb != Some(*l))
                .collect();
            let cs: Vec<Contact> = loaded
                .iter()
                .map(|l| Contact {
                    kind: robot.contact(*l),
                    link: link(l),
                    point_in_link: Point3::origin(),
                })
                .collect();
            let v = spatial(model, &base, &s.q_rad, &cs, &g, 1.373, &cones).unwrap();
            assert!(
                v.feasible && v.margin > 0.0 && v.margin <= 1.0,
                "{:?} stance: {v:?}",
                s.phase
            );
            // The returned forces balance gravity and have no moment about the CoM.
            let com = model.center_of_mass(&base, &s.q_rad).unwrap();
            let poses = model.link_poses(&base, &s.q_rad).unwrap();
            let mut f_sum = g * model.total_mass();
            let mut m_sum = Vector3::zeros();
            for (c, f) in cs.iter().zip(&v.forces_n) {
                let f = Vector3::new(f[0], f[1], f[2]);
                f_sum += f;
                m_sum += (poses[c.link.0].translation.vector - com.coords).cross(&f);
            }
            assert!(
                f_sum.norm() < BALANCE_TOL && m_sum.norm() < BALANCE_TOL,
                "residual {f_sum:?} {m_sum:?}"
            );
            // Servos a hundred times weaker cannot hold the stance.
            assert!(
                !spatial(model, &base, &s.q_rad, &cs, &g, 0.01, &cones)
                    .unwrap()
                    .feasible
            );
            // Standing on the feet alone, the body hanging behind them topples backwards.
            let feet: Vec<Contact> = cs
                .into_iter()
                .filter(|c| c.kind == ContactKind::Foot)
                .collect();
            assert!(
                !spatial(model, &base, &s.q_rad, &feet, &g, 100.0, &cones)
                    .unwrap()
                    .feasible,
                "{:?} stance stands on its feet",
                s.phase
            );
        }
    }
}
