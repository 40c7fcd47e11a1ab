//! The Right Hand Search Algorithm (§6.4): the global planner of the dissertation.
//!
//! Wall coordinates are mm from the top-left corner A, x right, y down (eq. 6.2).
//!
//! - **Reachable areas** (§6.4.1) come from the robot model ([`BodyGeometry::from_model`]):
//!   discs around the shoulders (radius = shoulder → hook distance of the straight arm) and
//!   around the hips (hip → sole of the straight leg), placed relative to the reference scan
//!   point S. *Choice:* S is the pelvis point (the root link's origin) projected on the wall;
//!   the text leaves S's place on the body open.
//! - **Scan grid O** (§6.4.2): the intersections of lines parallel to AB and AC every
//!   `scan_step_mm`. *Choice:* the scan runs row by row from the bottom row up, each row left
//!   to right — the order "(910,0), (910,10), …" of the text read as (y, x), which also gives
//!   V its stated order of priority "left to right, bottom to top".
//! - **Algorithm 1**: for each S, a hold in the right-hand disc is a right-hand reachable hold
//!   (RHRH) when the left-hand, left-foot and right-foot discs each hold a hold; every such
//!   triple (LH, LF, RF) is one of its *family hold groups*. *Choices:* the four holds are
//!   distinct, and limbs do not cross (§6.4.1: "the robot can not intersect one leg with
//!   another … one arm with another"): x(LH) < x(RH) and x(LF) < x(RF).
//! - **St** (start set): the RHRHs found on the first scan row that finds any (the robot as low
//!   as it can hang). **Fi** (final set): the RHRHs whose hold lies at most `top_margin_mm`
//!   below the top edge (*choice*: the text's "located in the highest row" made a setting).
//! - **Algorithm 2**: two RHRHs are adjacent when they share a family hold group; their cost
//!   is the number of shared groups (the "similar" operator compares LH, LF and RF).
//! - **Algorithm 3**: the costs are complemented with the maximum cost, `w = c_max − c`, zero
//!   cost staying "no edge"; Dijkstra from all of St finds the least complemented cost to any
//!   node of Fi. Ties go to the smaller node index (deterministic).

use climb_model::nalgebra::Isometry3;
use climb_robot::{ClimbingRobot, Limb};
use serde::{Deserialize, Serialize};
use std::collections::BinaryHeap;

use crate::PlanError;

/// Fraction of the straight-limb length used as reach: a fully stretched limb is singular
/// for the IK and leaves no room for the body to shift, so the planner keeps 5 % back.
pub const REACH_MARGIN: f64 = 0.95;
/// Nearest a hold may be to its shoulder or hip, as a fraction of the limb length: the body
/// hangs 35–90 mm out from the rings, and a limb folded tighter than this cannot bend back to
/// the wall within the joint limits (the per-limb IK of the KHR-3HV fails there).
pub const MIN_REACH_FRACTION: f64 = 0.6;
/// A foot hold must lie at least this fraction of the leg length below its hip, and a hand
/// hold no lower than the hips: the dissertation's discs also admit feet above the hips,
/// which the robot's hip-pitch range does not.
pub const FOOT_DROP_FRACTION: f64 = 0.3;

/// The robot's reach model on the wall plane, mm (x right, y down), relative to S.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct BodyGeometry {
    /// Left and right shoulder points relative to S.
    pub shoulder_mm: [[f64; 2]; 2],
    /// Left and right hip points relative to S.
    pub hip_mm: [[f64; 2]; 2],
    /// Radius of a hand's reach disc.
    pub arm_reach_mm: f64,
    /// Radius of a foot's reach disc.
    pub leg_reach_mm: f64,
    /// Whole-body centre of mass relative to S in the zero pose.
    pub com_mm: [f64; 2],
    /// Nearest distance of a hand hold from its shoulder and of a foot hold from its hip.
    pub arm_min_mm: f64,
    pub leg_min_mm: f64,
    /// How far below its hip a foot hold must be (wall y grows downwards).
    pub foot_drop_mm: f64,
}

impl BodyGeometry {
    /// Measure the KHR-3HV's limb lengths and joint points by forward kinematics in the zero
    /// pose (standing straight, arms hanging), facing the wall: shoulder pitch point → hook
    /// frame for the arms, hip pitch point → sole frame for the legs; reach = length ×
    /// [`REACH_MARGIN`]. `arm_reach_mm`/`leg_reach_mm` > 0 override the measured reach.
    pub fn from_model(
        robot: &ClimbingRobot,
        arm_reach_mm: f64,
        leg_reach_mm: f64,
    ) -> Result<BodyGeometry, PlanError> {
        let model = robot.model();
        let base = Isometry3::from_parts(Default::default(), robot.facing_wall());
        let q = model.zero_q();
        let poses = model.link_poses(&base, &q)?;
        let at =
            |id: climb_model::LinkId| -> Result<climb_model::nalgebra::Point3<f64>, PlanError> {
                Ok(poses[id.0].translation.vector.into())
            };
        let frame = |limb: Limb| robot.frame(limb);
        let root = at(model.root())?;
        // Wall mm of a world point relative to the root: x = world x, y down = −world z.
        let wall = |p: climb_model::nalgebra::Point3<f64>| {
            [(p.x - root.x) * 1000.0, -(p.z - root.z) * 1000.0]
        };
        let origin = |limb: Limb| at(robot.reach_origin(limb));
        let (ls, rs) = (origin(Limb::LHand)?, origin(Limb::RHand)?);
        let (lh, rh) = (origin(Limb::LFoot)?, origin(Limb::RFoot)?);
        let arm = (at(frame(Limb::RHand))? - rs)
            .norm()
            .min((at(frame(Limb::LHand))? - ls).norm())
            * 1000.0;
        let leg = (at(frame(Limb::RFoot))? - rh)
            .norm()
            .min((at(frame(Limb::LFoot))? - lh).norm())
            * 1000.0;
        let com = model.center_of_mass(&base, &q)?;
        Ok(BodyGeometry {
            shoulder_mm: [wall(ls), wall(rs)],
            hip_mm: [wall(lh), wall(rh)],
            arm_reach_mm: if arm_reach_mm > 0.0 {
                arm_reach_mm
            } else {
                arm * REACH_MARGIN
            },
            leg_reach_mm: if leg_reach_mm > 0.0 {
                leg_reach_mm
            } else {
                leg * REACH_MARGIN
            },
            com_mm: wall(com),
            arm_min_mm: arm * MIN_REACH_FRACTION,
            leg_min_mm: leg * MIN_REACH_FRACTION,
            foot_drop_mm: leg * FOOT_DROP_FRACTION,
        })
    }

    /// Whether limb `k` ([`LIMB_ORDER`]) of a body at `s` can take the hold at `h` (mm): inside
    /// its disc, not nearer than its minimum, feet below the hips and hands not below them.
    pub fn admits(&self, k: usize, s: [f64; 2], h: [f64; 2]) -> bool {
        let (c, r) = self.discs(s)[k];
        let d2 = (h[0] - c[0]).powi(2) + (h[1] - c[1]).powi(2);
        let (rmin, hip_y) = if k < 2 {
            (self.arm_min_mm, s[1] + self.hip_mm[0][1])
        } else {
            (self.leg_min_mm, s[1] + self.hip_mm[0][1])
        };
        let side = if k < 2 {
            h[1] <= hip_y
        } else {
            h[1] >= hip_y + self.foot_drop_mm
        };
        d2 <= r * r && d2 >= rmin * rmin && side
    }

    /// Centre and radius of each limb's reach disc for body point `s`, in [`LIMB_ORDER`].
    pub fn discs(&self, s: [f64; 2]) -> [([f64; 2], f64); 4] {
        let add = |o: [f64; 2]| [s[0] + o[0], s[1] + o[1]];
        [
            (add(self.shoulder_mm[1]), self.arm_reach_mm),
            (add(self.shoulder_mm[0]), self.arm_reach_mm),
            (add(self.hip_mm[0]), self.leg_reach_mm),
            (add(self.hip_mm[1]), self.leg_reach_mm),
        ]
    }
}

/// Limb order of [`BodyGeometry::discs`]: right hand, left hand, left foot, right foot (the
/// right hand leads the search).
pub const LIMB_ORDER: [Limb; 4] = [Limb::RHand, Limb::LHand, Limb::LFoot, Limb::RFoot];

/// A hold on the wall as RHSA sees it: the scene's validated hold, id and wall mm (top-left
/// origin, y down; the dissertation's units).
pub use climb_scene::Hold as WallHold;

/// RHSA settings.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct RhsaParams {
    pub width_mm: f64,
    pub height_mm: f64,
    /// Spacing of the scan grid O.
    pub scan_step_mm: f64,
    /// Fi: RHRHs at most this far below the top edge.
    pub top_margin_mm: f64,
    pub body: BodyGeometry,
}

/// One family hold group of an RHRH: the holds of the other three limbs (indices into the
/// hold list). [`group_body`] gives the scan points that found it.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
pub struct FamilyGroup {
    pub lh: usize,
    pub lf: usize,
    pub rf: usize,
}

impl FamilyGroup {
    pub fn key(&self) -> (usize, usize, usize) {
        (self.lh, self.lf, self.rf)
    }
}

/// A right-hand reachable hold with its family hold groups (sorted by (LH, LF, RF)).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Rhrh {
    /// Index into the hold list.
    pub hold: usize,
    pub groups: Vec<FamilyGroup>,
}

impl Rhrh {
    pub fn group(&self, key: (usize, usize, usize)) -> Option<&FamilyGroup> {
        self.groups
            .binary_search_by(|g| g.key().cmp(&key))
            .ok()
            .map(|i| &self.groups[i])
    }
}

/// The scanning phase's result: V, St, Fi and the cost graph.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Roadmap {
    /// V in discovery order (V1 = `v[0]`).
    pub v: Vec<Rhrh>,
    /// Indices into `v`.
    pub start: Vec<usize>,
    pub finals: Vec<usize>,
    /// `adjacency[i]`: (j, cost) with cost > 0 shared family groups, sorted by j.
    pub adjacency: Vec<Vec<(usize, u32)>>,
    pub max_cost: u32,
    /// Number of scan points visited.
    pub scan_points: usize,
}

/// A planned route.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Route {
    /// Indices into `Roadmap::v`, start to final.
    pub nodes: Vec<usize>,
    /// Σ cost (shared family groups) along the route.
    pub total_cost: u64,
    /// Σ complemented cost (c_max − c), what Dijkstra minimised.
    pub complement_cost: u64,
}

/// Holds in discs, by a uniform bucket grid.
struct Buckets {
    cell: f64,
    nx: usize,
    ny: usize,
    cells: Vec<Vec<usize>>,
}

impl Buckets {
    fn new(holds: &[WallHold], cell: f64) -> Buckets {
        let cell = cell.max(1.0);
        let maxx = holds.iter().map(|h| h.x_mm).fold(0.0, f64::max);
        let maxy = holds.iter().map(|h| h.y_mm).fold(0.0, f64::max);
        let (nx, ny) = ((maxx / cell) as usize + 1, (maxy / cell) as usize + 1);
        let mut cells = vec![Vec::new(); nx * ny];
        for (i, h) in holds.iter().enumerate() {
            let (cx, cy) = (
                (h.x_mm.max(0.0) / cell) as usize,
                (h.y_mm.max(0.0) / cell) as usize,
            );
            cells[cy.min(ny - 1) * nx + cx.min(nx - 1)].push(i);
        }
        Buckets {
            cell,
            nx,
            ny,
            cells,
        }
    }

    /// Indices of holds within `r` of `c`, ascending.
    fn query(&self, holds: &[WallHold], c: [f64; 2], r: f64, out: &mut Vec<usize>) {
        out.clear();
        let lo = |v: f64| ((v - r) / self.cell).floor().max(0.0) as usize;
        let hi = |v: f64, n: usize| (((v + r) / self.cell).floor().max(0.0) as usize).min(n - 1);
        if c[0] + r < 0.0 || c[1] + r < 0.0 {
            return;
        }
        for cy in lo(c[1])..=hi(c[1], self.ny) {
            for cx in lo(c[0])..=hi(c[0], self.nx) {
                for &i in &self.cells[cy * self.nx + cx] {
                    let h = &holds[i];
                    let (dx, dy) = (h.x_mm - c[0], h.y_mm - c[1]);
                    if dx * dx + dy * dy <= r * r {
                        out.push(i);
                    }
                }
            }
        }
        out.sort_unstable();
    }
}

/// Scanning phase: Algorithms 1 and 2.
///
/// Every scan point S is visited in order, but a (RH, LH, LF, RF) quadruple is only
/// enumerated where one of its holds has just entered its disc since the scan point below S
/// (the previous row) and one since the point to its left. A quadruple's first valid scan
/// point always has both properties (both neighbours come earlier in the scan and the
/// quadruple was not valid there), so the result is that of enumerating every product at
/// every S — a test checks it — without the repetition.
pub fn scan(holds: &[WallHold], p: &RhsaParams) -> Result<Roadmap, PlanError> {
    if !(p.scan_step_mm.is_finite() && p.scan_step_mm > 0.0) {
        return Err(PlanError::arg(
            "planning.scan_step_mm",
            p.scan_step_mm,
            "the scan step must be positive",
        ));
    }
    if !(p.body.arm_reach_mm > 0.0 && p.body.leg_reach_mm > 0.0) {
        return Err(PlanError::arg(
            "reach",
            format!("{} / {} mm", p.body.arm_reach_mm, p.body.leg_reach_mm),
            "limb reach must be positive",
        ));
    }
    if holds.len() >= 1 << 16 {
        return Err(PlanError::arg("holds", holds.len(), "at most 65535 holds"));
    }
    let (mut quads, found_at, scan_points) = scan_quadruples(holds, p);
    quads.sort_unstable();
    quads.dedup();
    let (v, order) = right_hand_holds(holds, &quads, &found_at);
    let first_row = order.iter().map(|&h| found_at[h].unwrap().1).min();
    let start: Vec<usize> = (0..v.len())
        .filter(|&i| Some(found_at[v[i].hold].unwrap().1) == first_row)
        .collect();
    let finals: Vec<usize> = (0..v.len())
        .filter(|&i| holds[v[i].hold].y_mm <= p.top_margin_mm)
        .collect();
    let (adjacency, max_cost) = roadmap_edges(&v, quads.len());
    Ok(Roadmap {
        v,
        start,
        finals,
        adjacency,
        max_cost,
        scan_points,
    })
}

/// Algorithm 1's scan: the quadruples (RH, LH, LF, RF hold indices packed by 16 bits)
/// valid at some scan point, each hold's first scan (index, row), and the number of scan
/// points.
#[allow(clippy::needless_range_loop, clippy::type_complexity)]
fn scan_quadruples(
    holds: &[WallHold],
    p: &RhsaParams,
) -> (Vec<u64>, Vec<Option<(usize, usize)>>, usize) {
    let buckets = Buckets::new(holds, p.body.arm_reach_mm.max(p.body.leg_reach_mm));
    let nx = (p.width_mm / p.scan_step_mm).floor() as usize + 1;
    let ny = (p.height_mm / p.scan_step_mm).floor() as usize + 1;
    let mut found_at: Vec<Option<(usize, usize)>> = vec![None; holds.len()]; // (scan index, row)
    let mut quads: Vec<u64> = Vec::new();
    let mut below: Vec<[Vec<usize>; 4]> = vec![Default::default(); nx];
    let mut left: [Vec<usize>; 4] = Default::default();
    let mut cur: [Vec<usize>; 4] = Default::default();
    let mut new_below: [Vec<usize>; 4] = Default::default();
    let mut new_left: [Vec<usize>; 4] = Default::default();
    let mut both: Vec<usize> = Vec::new();
    let mut scan_index = 0usize;
    let entered = |now: &[usize], before: &[usize], first: bool, out: &mut Vec<usize>| {
        out.clear();
        if first {
            out.extend_from_slice(now);
        } else {
            out.extend(now.iter().filter(|h| before.binary_search(h).is_err()));
        }
    };
    for row in 0..ny {
        let y = (ny - 1 - row) as f64 * p.scan_step_mm;
        for col in 0..nx {
            let s = [col as f64 * p.scan_step_mm, y];
            for (k, (c, r)) in p.body.discs(s).iter().enumerate() {
                buckets.query(holds, *c, *r, &mut cur[k]);
                cur[k].retain(|&h| p.body.admits(k, s, [holds[h].x_mm, holds[h].y_mm]));
                entered(&cur[k], &below[col][k], row == 0, &mut new_below[k]);
                entered(&cur[k], &left[k], col == 0, &mut new_left[k]);
            }
            if cur.iter().all(|c| !c.is_empty()) {
                // A new quadruple has a hold that entered since the point below AND one that
                // entered since the point to the left (both are earlier in the scan).
                for k in 0..4 {
                    if new_below[k].is_empty() {
                        continue;
                    }
                    both.clear();
                    both.extend(
                        new_below[k]
                            .iter()
                            .filter(|h| new_left[k].binary_search(h).is_ok()),
                    );
                    if !both.is_empty() {
                        enumerate(
                            holds,
                            &cur,
                            &[(k, &both)],
                            scan_index,
                            row,
                            &mut found_at,
                            &mut quads,
                        );
                    }
                    for k2 in (0..4).filter(|&k2| k2 != k && !new_left[k2].is_empty()) {
                        enumerate(
                            holds,
                            &cur,
                            &[(k, &new_below[k]), (k2, &new_left[k2])],
                            scan_index,
                            row,
                            &mut found_at,
                            &mut quads,
                        );
                    }
                }
            }
            left.clone_from(&cur);
            std::mem::swap(&mut below[col], &mut cur);
            scan_index += 1;
        }
    }
    (quads, found_at, nx * ny)
}

/// The right-hand reachable holds in discovery order with their family groups, sorted, and
/// that order.
fn right_hand_holds(
    holds: &[WallHold],
    quads: &[u64],
    found_at: &[Option<(usize, usize)>],
) -> (Vec<Rhrh>, Vec<usize>) {
    // Family groups per right-hand hold, sorted.
    let mut groups: Vec<Vec<FamilyGroup>> = vec![Vec::new(); holds.len()];
    for &q in quads {
        let f = |i: u32| ((q >> (16 * i)) & 0xffff) as usize;
        groups[f(0)].push(FamilyGroup {
            lh: f(1),
            lf: f(2),
            rf: f(3),
        });
    }
    // V in discovery order.
    let mut order: Vec<usize> = (0..holds.len())
        .filter(|&i| found_at[i].is_some())
        .collect();
    order.sort_by_key(|&i| (found_at[i].unwrap().0, i));
    let v: Vec<Rhrh> = order
        .iter()
        .map(|&h| {
            let mut g = std::mem::take(&mut groups[h]);
            g.sort_by_key(|g| g.key());
            Rhrh { hold: h, groups: g }
        })
        .collect();
    (v, order)
}

/// Algorithm 2: the roadmap's edges (cost = number of shared family groups) per node, and
/// the largest cost. `n_groups`: the family groups in all, for the pair list's capacity.
#[allow(clippy::needless_range_loop)]
fn roadmap_edges(v: &[Rhrh], n_groups: usize) -> (Vec<Vec<(usize, u32)>>, u32) {
    // Algorithm 2: cost = number of shared family groups. Sorting (group, RHRH) pairs puts
    // the RHRHs sharing a group side by side; a dense matrix counts the pairs.
    let mut by_group: Vec<(u64, u32)> = Vec::with_capacity(n_groups);
    for (i, r) in v.iter().enumerate() {
        by_group.extend(r.groups.iter().map(|g| {
            (
                (g.lh as u64) << 32 | (g.lf as u64) << 16 | g.rf as u64,
                i as u32,
            )
        }));
    }
    by_group.sort_unstable();
    let n = v.len();
    let mut cost = vec![0u32; n * n];
    let mut a = 0;
    while a < by_group.len() {
        let mut b = a;
        while b < by_group.len() && by_group[b].0 == by_group[a].0 {
            b += 1;
        }
        for x in a..b {
            for y in x + 1..b {
                let (i, j) = (by_group[x].1 as usize, by_group[y].1 as usize);
                cost[i * n + j] += 1;
            }
        }
        a = b;
    }
    let mut adjacency = vec![Vec::new(); n];
    let mut max_cost = 0;
    for i in 0..n {
        for j in i + 1..n {
            let c = cost[i * n + j] + cost[j * n + i];
            if c > 0 {
                adjacency[i].push((j, c));
                adjacency[j].push((i, c));
                max_cost = max_cost.max(c);
            }
        }
    }
    for a in &mut adjacency {
        a.sort_unstable();
    }
    (adjacency, max_cost)
}

/// Record the quadruples valid at one scan point whose limbs named in `only` take holds from
/// the given lists (Algorithm 1, lines 7–9).
fn enumerate(
    holds: &[WallHold],
    sets: &[Vec<usize>; 4],
    only: &[(usize, &Vec<usize>)],
    scan_index: usize,
    row: usize,
    found_at: &mut [Option<(usize, usize)>],
    quads: &mut Vec<u64>,
) {
    let pick = |j: usize| {
        only.iter()
            .find(|o| o.0 == j)
            .map_or(&sets[j][..], |o| &o.1[..])
    };
    for &r in pick(0) {
        for &l in pick(1)
            .iter()
            .filter(|&&l| l != r && holds[l].x_mm < holds[r].x_mm)
        {
            for &a in pick(2).iter().filter(|&&a| a != r && a != l) {
                for &b in pick(3)
                    .iter()
                    .filter(|&&b| b != r && b != l && b != a && holds[a].x_mm < holds[b].x_mm)
                {
                    quads.push(r as u64 | (l as u64) << 16 | (a as u64) << 32 | (b as u64) << 48);
                    if found_at[r].is_none() {
                        found_at[r] = Some((scan_index, row));
                    }
                }
            }
        }
    }
}

/// The scan points (of grid O) where the right hand on `rh` and the group `g` are all within
/// reach: their mean (mm) and count. The local planner's preferred body point for a stance.
pub fn group_body(
    holds: &[WallHold],
    p: &RhsaParams,
    rh: usize,
    g: (usize, usize, usize),
) -> Option<([f64; 2], usize)> {
    let limbs = [rh, g.0, g.1, g.2];
    // S lies within the right hand's disc around (hold − shoulder offset).
    let o = p.body.discs([0.0, 0.0]);
    let c = [holds[rh].x_mm - o[0].0[0], holds[rh].y_mm - o[0].0[1]];
    let r = o[0].1;
    let step = p.scan_step_mm;
    let (i0, i1) = (
        ((c[0] - r) / step).ceil().max(0.0) as i64,
        ((c[0] + r) / step).floor().min(p.width_mm / step) as i64,
    );
    let (j0, j1) = (
        ((c[1] - r) / step).ceil().max(0.0) as i64,
        ((c[1] + r) / step).floor().min(p.height_mm / step) as i64,
    );
    let (mut sum, mut n) = ([0.0; 2], 0usize);
    for j in j0..=j1 {
        for i in i0..=i1 {
            let s = [i as f64 * step, j as f64 * step];
            if limbs
                .iter()
                .enumerate()
                .all(|(k, &h)| p.body.admits(k, s, [holds[h].x_mm, holds[h].y_mm]))
            {
                sum[0] += s[0];
                sum[1] += s[1];
                n += 1;
            }
        }
    }
    (n > 0).then(|| ([sum[0] / n as f64, sum[1] / n as f64], n))
}

/// Query phase (Algorithm 3): Dijkstra on the complemented costs from St to Fi.
/// `None` when no node of Fi can be reached.
pub fn query(map: &Roadmap) -> Option<Route> {
    let n = map.v.len();
    let mut dist = vec![u64::MAX; n];
    let mut prev = vec![usize::MAX; n];
    let mut heap = BinaryHeap::new();
    for &s in &map.start {
        dist[s] = 0;
        heap.push(std::cmp::Reverse((0u64, s)));
    }
    while let Some(std::cmp::Reverse((d, u))) = heap.pop() {
        if d > dist[u] {
            continue;
        }
        for &(v, c) in &map.adjacency[u] {
            let alt = d + (map.max_cost - c) as u64;
            if alt < dist[v] {
                dist[v] = alt;
                prev[v] = u;
                heap.push(std::cmp::Reverse((alt, v)));
            }
        }
    }
    let goal = map
        .finals
        .iter()
        .copied()
        .filter(|&f| dist[f] != u64::MAX)
        .min_by_key(|&f| (dist[f], f))?;
    let mut nodes = vec![goal];
    while prev[*nodes.last().unwrap()] != usize::MAX {
        nodes.push(prev[*nodes.last().unwrap()]);
    }
    nodes.reverse();
    let total_cost = nodes
        .windows(2)
        .map(|w| edge_cost(map, w[0], w[1]) as u64)
        .sum();
    Some(Route {
        complement_cost: dist[goal],
        nodes,
        total_cost,
    })
}

/// The cost between two RHRHs (0 when not adjacent).
pub fn edge_cost(map: &Roadmap, i: usize, j: usize) -> u32 {
    map.adjacency[i]
        .binary_search_by_key(&j, |e| e.0)
        .map(|k| map.adjacency[i][k].1)
        .unwrap_or(0)
}

/// Family groups shared by two RHRHs, sorted.
pub fn shared_groups(map: &Roadmap, i: usize, j: usize) -> Vec<(usize, usize, usize)> {
    map.v[i]
        .groups
        .iter()
        .map(|g| g.key())
        .filter(|k| map.v[j].group(*k).is_some())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn body() -> BodyGeometry {
        // A KHR-3HV-sized body: shoulders 98 mm apart 181 mm above the hips 43 mm apart.
        BodyGeometry {
            shoulder_mm: [[-49.0, -181.0], [49.0, -181.0]],
            hip_mm: [[-21.7, 0.0], [21.7, 0.0]],
            arm_reach_mm: 157.0,
            leg_reach_mm: 157.0,
            com_mm: [0.0, -80.0],
            arm_min_mm: 99.0,
            leg_min_mm: 99.0,
            foot_drop_mm: 50.0,
        }
    }

    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            self.0 >> 33
        }
    }

    fn random_wall(seed: u64, n: usize, side: f64) -> Vec<WallHold> {
        let mut rng = Rng(seed);
        let cells = (side / 35.0) as u64 - 1;
        let mut pts: Vec<(u64, u64)> = Vec::new();
        while pts.len() < n {
            let p = (rng.next() % cells + 1, rng.next() % cells + 1);
            if !pts.contains(&p) {
                pts.push(p);
            }
        }
        pts.iter()
            .enumerate()
            .map(|(i, &(x, y))| WallHold {
                id: format!("H{}", i + 1),
                x_mm: x as f64 * 35.0,
                y_mm: y as f64 * 35.0,
                kind: Default::default(),
            })
            .collect()
    }

    fn params(side: f64) -> RhsaParams {
        RhsaParams {
            width_mm: side,
            height_mm: side,
            scan_step_mm: 10.0,
            top_margin_mm: 120.0,
            body: body(),
        }
    }

    /// Least complemented cost over every simple path from St to Fi, by depth-first search
    /// (a branch is cut only when it already costs at least the best found: the weights are
    /// non-negative, so no path through it can be cheaper).
    fn brute_force(map: &Roadmap) -> Option<u64> {
        fn dfs(map: &Roadmap, u: usize, cost: u64, seen: &mut Vec<bool>, best: &mut Option<u64>) {
            if best.is_some_and(|b| cost >= b) {
                return;
            }
            if map.finals.contains(&u) {
                *best = Some(best.map_or(cost, |b| b.min(cost)));
            }
            for &(v, c) in &map.adjacency[u] {
                if !seen[v] {
                    seen[v] = true;
                    dfs(map, v, cost + (map.max_cost - c) as u64, seen, best);
                    seen[v] = false;
                }
            }
        }
        let mut best = None;
        for &s in &map.start {
            let mut seen = vec![false; map.v.len()];
            seen[s] = true;
            dfs(map, s, 0, &mut seen, &mut best);
        }
        best
    }

    #[test]
    fn dijkstra_matches_exhaustive_enumeration_on_small_random_walls() {
        let mut routes = 0;
        for seed in 0..40 {
            let holds = random_wall(seed, 12, 420.0);
            let map = scan(&holds, &params(420.0)).unwrap();
            assert!(map.v.len() <= 12);
            let route = query(&map);
            let best = brute_force(&map);
            assert_eq!(
                route.as_ref().map(|r| r.complement_cost),
                best,
                "seed {seed}"
            );
            if let Some(r) = route {
                routes += 1;
                // The route is a real path: consecutive nodes share a family group.
                for w in r.nodes.windows(2) {
                    assert!(
                        edge_cost(&map, w[0], w[1]) > 0
                            && !shared_groups(&map, w[0], w[1]).is_empty()
                    );
                }
                assert!(
                    map.start.contains(&r.nodes[0]) && map.finals.contains(r.nodes.last().unwrap())
                );
                let sum: u64 = r
                    .nodes
                    .windows(2)
                    .map(|w| (map.max_cost - edge_cost(&map, w[0], w[1])) as u64)
                    .sum();
                assert_eq!(sum, r.complement_cost);
            }
        }
        // The test must exercise real routes, not only "no route" walls.
        assert!(routes >= 5, "only {routes} walls had a route");
    }

    #[test]
    fn family_groups_are_geometrically_valid() {
        let holds = random_wall(3, 20, 500.0);
        let p = params(500.0);
        let map = scan(&holds, &p).unwrap();
        let within = |h: &WallHold, (c, r): ([f64; 2], f64)| {
            (h.x_mm - c[0]).hypot(h.y_mm - c[1]) <= r + 1e-9
        };
        for r in &map.v {
            for g in &r.groups {
                // The group's scan points exist; their mean lies in the (convex) intersection
                // of the discs.
                let (body, n) =
                    group_body(&holds, &p, r.hold, g.key()).expect("a group has scan points");
                assert!(n > 0);
                let d = p.body.discs(body);
                assert!(within(&holds[r.hold], d[0]) && within(&holds[g.lh], d[1]));
                assert!(within(&holds[g.lf], d[2]) && within(&holds[g.rf], d[3]));
                // Feet below the hips at the group's scan points, hands not below.
                assert!(
                    holds[g.lf].y_mm > holds[g.lh].y_mm && holds[g.rf].y_mm > holds[r.hold].y_mm
                );
                assert!(
                    holds[g.lh].x_mm < holds[r.hold].x_mm && holds[g.lf].x_mm < holds[g.rf].x_mm
                );
            }
        }
    }

    /// Algorithm 1 literally: every product of the four disc sets at every scan point.
    /// (RH hold, its family groups) in discovery order.
    type Groups = Vec<(usize, Vec<(usize, usize, usize)>)>;

    fn scan_naive(holds: &[WallHold], p: &RhsaParams) -> Groups {
        let nx = (p.width_mm / p.scan_step_mm).floor() as usize + 1;
        let ny = (p.height_mm / p.scan_step_mm).floor() as usize + 1;
        let mut order: Vec<usize> = Vec::new();
        let mut groups: Vec<std::collections::BTreeSet<(usize, usize, usize)>> =
            vec![Default::default(); holds.len()];
        for row in 0..ny {
            for col in 0..nx {
                let s = [
                    col as f64 * p.scan_step_mm,
                    (ny - 1 - row) as f64 * p.scan_step_mm,
                ];
                let set = |k: usize| -> Vec<usize> {
                    (0..holds.len())
                        .filter(|&h| p.body.admits(k, s, [holds[h].x_mm, holds[h].y_mm]))
                        .collect()
                };
                let (rh, lh, lf, rf) = (set(0), set(1), set(2), set(3));
                for &r in &rh {
                    for &l in &lh {
                        for &a in &lf {
                            for &b in &rf {
                                let distinct =
                                    r != l && r != a && r != b && l != a && l != b && a != b;
                                if distinct
                                    && holds[l].x_mm < holds[r].x_mm
                                    && holds[a].x_mm < holds[b].x_mm
                                {
                                    groups[r].insert((l, a, b));
                                    if !order.contains(&r) {
                                        order.push(r);
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        order
            .iter()
            .map(|&r| (r, groups[r].iter().copied().collect()))
            .collect()
    }

    #[test]
    fn incremental_scan_equals_the_literal_algorithm() {
        for seed in [1, 2, 5] {
            let holds = random_wall(seed, 25, 490.0);
            let p = RhsaParams {
                scan_step_mm: 14.0,
                ..params(490.0)
            };
            let map = scan(&holds, &p).unwrap();
            let got: Groups = map
                .v
                .iter()
                .map(|r| (r.hold, r.groups.iter().map(|g| g.key()).collect()))
                .collect();
            let want = scan_naive(&holds, &p);
            assert!(!want.is_empty(), "seed {seed}: the wall should have RHRHs");
            assert_eq!(got, want, "seed {seed}");
        }
    }

    #[test]
    fn same_wall_same_route() {
        let holds = random_wall(11, 40, 700.0);
        let a = scan(&holds, &params(700.0)).unwrap();
        let b = scan(&holds, &params(700.0)).unwrap();
        assert_eq!(a, b);
        assert_eq!(query(&a), query(&b));
    }

    #[test]
    fn a_ladder_has_a_route_and_an_empty_wall_has_none() {
        // Two columns of holds 70 mm apart, every 70 mm: a ladder the body fits.
        let mut holds = Vec::new();
        for j in 0..10 {
            for x in [245.0, 315.0, 385.0] {
                holds.push(WallHold {
                    id: format!("H{}", holds.len() + 1),
                    x_mm: x,
                    y_mm: 70.0 + 70.0 * j as f64,
                    kind: Default::default(),
                });
            }
        }
        let map = scan(&holds, &params(770.0)).unwrap();
        let r = query(&map).expect("a route up the ladder");
        assert!(holds[map.v[*r.nodes.last().unwrap()].hold].y_mm <= 120.0);
        let empty = scan(&[], &params(770.0)).unwrap();
        assert!(query(&empty).is_none());
    }
}
