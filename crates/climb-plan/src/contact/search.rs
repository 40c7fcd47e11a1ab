//! The search over stances: start stances on the lowest holds, then weighted A* with lazy
//! stance and move checks to a stance with a hand on the top row.

use climb_robot::{ClimbingRobot, HoldId, Limb};
use climb_scene::{Scene, World};
use std::cmp::Ordering;
use std::collections::{BTreeMap, BinaryHeap, HashMap};

use super::checker::{Checker, Pose, Verdict};
use super::moves::Move;
use super::outcome::{Blocked, Check, ContactError, ContactFailure, ContactPlan, assemble};
use super::rules::{ContactRules, Hold, SearchParams, Stance, hold_ids, top_row};
use crate::PlanError;

#[derive(Debug, Clone, Copy, PartialEq)]
struct Open {
    f: f64,
    g: f64,
    node: Stance,
    parent: Option<Stance>,
}

impl Eq for Open {}
impl Ord for Open {
    fn cmp(&self, o: &Self) -> Ordering {
        o.f.total_cmp(&self.f).then(self.g.total_cmp(&o.g))
    }
}
impl PartialOrd for Open {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

/// Plan a climb on a world's holds with the world's rules and search settings.
pub fn plan_world(robot: &ClimbingRobot, world: &World) -> Result<ContactPlan, ContactError> {
    let holds = Hold::of_world(world);
    plan(
        robot,
        &holds,
        &ContactRules::from_world(world),
        &SearchParams::from_world(world),
    )
}

/// [`plan_world`] of a scene.
pub fn plan_scene(robot: &ClimbingRobot, scene: &Scene) -> Result<ContactPlan, ContactError> {
    plan_world(robot, &World::from_scene(scene))
}

/// Plan a climb: start stance, search, motion (see the module docs).
pub fn plan(
    robot: &ClimbingRobot,
    holds: &[Hold],
    rules: &ContactRules,
    sp: &SearchParams,
) -> Result<ContactPlan, ContactError> {
    plan_from(robot, holds, rules, sp, None)
}

/// [`plan`] from a given start stance (a re-plan from the simulated state,
/// `crate::replan`) instead of one on the lowest holds; `None` searches for one.
pub fn plan_from(
    robot: &ClimbingRobot,
    holds: &[Hold],
    rules: &ContactRules,
    sp: &SearchParams,
    given_start: Option<Stance>,
) -> Result<ContactPlan, ContactError> {
    let started = std::time::Instant::now();
    if holds.len() < 4 {
        return Err(
            PlanError::arg("holds", holds.len(), "a climb needs at least four holds").into(),
        );
    }
    let c = Checker::new(robot, holds, rules.clone())?;
    let mut search = Search::new(&c, holds, sp);
    let start = search.start(given_start)?;
    // Weighted A* with lazy stance and move checks, first with the upper limbs at least the
    // robot's upper-lower span above the lower ones, then (if that finds no climb) with its
    // relaxed span; the checks made in the first pass are kept for the second.
    let scale = c.scale();
    let mut pass = search.pass(start, scale.upper_lower_span_m);
    if pass.goal.is_none() && pass.span_pruned {
        pass = search.pass(start, scale.relaxed_upper_lower_span_m);
    }
    let stance_checks = *c.stance_checks.borrow();
    if search.debug {
        eprintln!(
            "contact planner: {:.3} s in stance checks, {:.3} s in move checks, {:.3} s in all",
            search.stance_time,
            search.move_time,
            started.elapsed().as_secs_f64()
        );
    }
    let Some(goal) = pass.goal else {
        return Err(search.no_climb(pass));
    };
    // The path, start to goal.
    let mut path = vec![goal];
    while let Some(p) = pass.closed[path.last().unwrap()].1 {
        path.push(p);
    }
    path.reverse();
    assemble(
        robot,
        holds,
        &path,
        &search.stances,
        &search.moves,
        pass.expanded,
        stance_checks,
        search.move_checks,
        started,
    )
}

/// The goal (a goal limb on the top row) and the height heuristic over the holds' heights.
struct Goal {
    /// Hold heights, m.
    z: Vec<f64>,
    top: Vec<usize>,
    top_z: f64,
    /// The limbs the goal counts: the description's goal limbs (`right_hand_goal`) or both
    /// upper limbs.
    limbs: Vec<Limb>,
    hole_pitch_m: f64,
    climb_per_move_m: f64,
}

impl Goal {
    fn new(robot: &ClimbingRobot, holds: &[Hold], sp: &SearchParams) -> Goal {
        let z: Vec<f64> = holds.iter().map(|h| h.p.z).collect();
        Goal {
            top: top_row(&z, sp.hole_pitch_m),
            top_z: z.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
            z,
            limbs: if sp.right_hand_goal {
                robot.description().goal_limbs.clone()
            } else {
                vec![Limb::LHand, Limb::RHand]
            },
            hole_pitch_m: sp.hole_pitch_m,
            climb_per_move_m: sp.climb_per_move_m,
        }
    }

    fn reached(&self, s: &Stance) -> bool {
        self.limbs.iter().any(|&l| self.top.contains(&s[l]))
    }

    /// Height of the highest limb the goal counts, m.
    fn hand_z(&self, s: &Stance) -> f64 {
        self.limbs
            .iter()
            .map(|&l| self.z[s[l]])
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Limb moves still needed, estimated from the hand's height below the top row.
    fn heur(&self, s: &Stance) -> f64 {
        ((self.top_z - 0.5 * self.hole_pitch_m - self.hand_z(s)).max(0.0)) / self.climb_per_move_m
    }
}

/// The search: its checker, goal and the caches of stance and move checks (each run once).
struct Search<'c, 'a> {
    c: &'c Checker<'a>,
    holds: &'c [Hold],
    sp: &'c SearchParams,
    goal: Goal,
    stances: HashMap<Stance, Result<(Pose, Verdict), Check>>,
    moves: HashMap<(Stance, Stance), Result<Move, Blocked>>,
    move_checks: usize,
    stance_time: f64,
    move_time: f64,
    /// `CLIMB_CONTACT_DEBUG` set: every failed check and the timings go to stderr.
    debug: bool,
}

/// What one pass of the weighted A* found.
struct Pass {
    /// Expanded stances: cost from the start and parent.
    closed: HashMap<Stance, (f64, Option<Stance>)>,
    expanded: usize,
    /// The highest counted hand reached, m, and its stance.
    best: (f64, Stance),
    /// Per parent, the failed move to the highest target.
    best_block: HashMap<Stance, Blocked>,
    goal: Option<Stance>,
    failures: BTreeMap<String, usize>,
    /// Whether the span kept out a neighbour the relaxed span lets in (else a second pass
    /// would search the same graph again).
    span_pruned: bool,
}

impl<'c, 'a> Search<'c, 'a> {
    fn new(c: &'c Checker<'a>, holds: &'c [Hold], sp: &'c SearchParams) -> Self {
        Search {
            c,
            holds,
            sp,
            goal: Goal::new(c.robot, holds, sp),
            stances: HashMap::new(),
            moves: HashMap::new(),
            move_checks: 0,
            stance_time: 0.0,
            move_time: 0.0,
            debug: std::env::var_os("CLIMB_CONTACT_DEBUG").is_some(),
        }
    }

    /// The stance check of `s`, run once.
    fn stance(&mut self, s: &Stance) -> Result<(Pose, Verdict), Check> {
        let (c, time) = (self.c, &mut self.stance_time);
        self.stances
            .entry(*s)
            .or_insert_with(|| {
                let t = std::time::Instant::now();
                let r = c.stance_pose(s);
                *time += t.elapsed().as_secs_f64();
                r
            })
            .clone()
    }

    /// What blocks the step from stance `par` to `node`: its stance check, then the move
    /// check (run once); `None` when both pass.
    fn blocked(&mut self, par: Stance, node: Stance) -> Option<Blocked> {
        let st = self.stance(&node);
        let limb = moved_limb(&par, &node);
        match st {
            Err(e) => Some(Blocked {
                limb,
                hold: self.holds[node[limb]].id.clone(),
                phase: "stance".into(),
                test: e.test,
                detail: e.detail,
            }),
            Ok((pb, _)) => {
                let pa = self.stances[&par]
                    .as_ref()
                    .expect("parent feasible")
                    .0
                    .clone();
                let (c, checks, time) = (self.c, &mut self.move_checks, &mut self.move_time);
                let m = self.moves.entry((par, node)).or_insert_with(|| {
                    *checks += 1;
                    let t = std::time::Instant::now();
                    let r = c.plan_move(&par, &pa, &node, &pb);
                    *time += t.elapsed().as_secs_f64();
                    r
                });
                m.as_ref().err().cloned()
            }
        }
    }

    /// The start stance: `given` when its stance check passes, else feet on the lowest holds
    /// and hands on the lowest holds they reach.
    fn start(&mut self, given: Option<Stance>) -> Result<Stance, ContactError> {
        let order = self.by_height();
        // The failed tests of the stances tried: how often each, and its first detail.
        let mut fails: BTreeMap<String, (usize, String)> = BTreeMap::new();
        let mut note = |e: Check| {
            let f = fails.entry(e.test.to_string()).or_insert((0, e.detail));
            f.0 += 1;
        };
        let foot_pairs = match given {
            Some(s) => match self.stance(&s) {
                Ok(_) => return Ok(s),
                Err(e) => {
                    note(e);
                    Vec::new()
                }
            },
            None => self.foot_pairs(&order),
        };
        for &(lf, rf) in foot_pairs.iter().take(4) {
            for (lh, rh) in self.hand_pairs(&order, lf, rf) {
                let s = [lh, rh, lf, rf];
                match self.stance(&s) {
                    Ok(_) => return Ok(s),
                    Err(e) => note(e),
                }
            }
        }
        let tried: usize = fails.values().map(|f| f.0).sum();
        let why = if tried == 0 {
            " (no four distinct holds the limbs can use and reach)".to_string()
        } else {
            let mut by_count: Vec<_> = fails.into_iter().collect();
            by_count.sort_by_key(|f| std::cmp::Reverse(f.1.0));
            let parts: Vec<String> = by_count
                .iter()
                .map(|(test, (n, first))| format!("{test} test ×{n}, first: {first}"))
                .collect();
            format!(" ({tried} stances tried: {})", parts.join("; "))
        };
        Err(ContactError::NoPlan(Box::new(ContactFailure {
            highest: None,
            highest_hand_z_m: f64::NAN,
            top_z_m: self.goal.top_z,
            blocked: None,
            expanded: 0,
            failures: BTreeMap::new(),
            note: format!("no start stance on the lowest holds{why}"),
        })))
    }

    /// Hold indices from the lowest up (left first at one height).
    fn by_height(&self) -> Vec<usize> {
        let (z, holds) = (&self.goal.z, self.holds);
        let mut order: Vec<usize> = (0..holds.len()).collect();
        order.sort_by(|&a, &b| {
            z[a].total_cmp(&z[b])
                .then(holds[a].p.x.total_cmp(&holds[b].p.x))
        });
        order
    }

    /// Start lower-limb holds (left, right) among the twelve lowest, level and the robot's
    /// lower spacing apart, lowest and nearest its preferred spacing first.
    fn foot_pairs(&self, order: &[usize]) -> Vec<(usize, usize)> {
        let holds = self.holds;
        let sc = self.c.scale();
        let ([lo, hi], pref) = (sc.lower_spacing_m, sc.lower_spacing_preferred_m);
        let low: Vec<usize> = order.iter().copied().take(12).collect();
        let mut foot_pairs: Vec<(f64, usize, usize)> = Vec::new();
        for &lf in &low {
            for &rf in &low {
                let (pl, pr) = (holds[lf].p, holds[rf].p);
                let dx = pr.x - pl.x;
                if (lo..=hi).contains(&dx) && (pl.z - pr.z).abs() < 0.05 {
                    foot_pairs.push((pl.z + pr.z + 0.2 * (dx - pref).abs(), lf, rf));
                }
            }
        }
        foot_pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        foot_pairs.into_iter().map(|(_, l, r)| (l, r)).collect()
    }

    /// The twelve lowest hand holds (left, right) over feet `lf`, `rf` that pass the
    /// prefilter.
    fn hand_pairs(&self, order: &[usize], lf: usize, rf: usize) -> Vec<(usize, usize)> {
        let z = &self.goal.z;
        let mut hand_pairs: Vec<(f64, usize, usize)> = Vec::new();
        for &lh in order {
            for &rh in order {
                let s = [lh, rh, lf, rf];
                if self.c.prefilter(&s) {
                    hand_pairs.push((z[lh] + z[rh], lh, rh));
                }
            }
        }
        hand_pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        hand_pairs
            .into_iter()
            .take(12)
            .map(|(_, l, r)| (l, r))
            .collect()
    }

    /// One pass of the weighted A* from `start`, the hands at least `move_span` above the feet.
    fn pass(&mut self, start: Stance, move_span: f64) -> Pass {
        let mut p = Pass {
            closed: HashMap::new(),
            expanded: 0,
            best: (self.goal.hand_z(&start), start),
            best_block: HashMap::new(),
            goal: None,
            failures: BTreeMap::new(),
            span_pruned: false,
        };
        let mut open = BinaryHeap::new();
        open.push(Open {
            f: self.sp.heuristic_weight * self.goal.heur(&start),
            g: 0.0,
            node: start,
            parent: None,
        });
        while let Some(o) = open.pop() {
            if p.closed.contains_key(&o.node) {
                continue;
            }
            // Lazy checks: the stance, then the move from its parent.
            if let Some(par) = o.parent
                && let Some(b) = self.blocked(par, o.node)
            {
                self.note_failure(&mut p, par, o.node, b);
                continue;
            }
            p.closed.insert(o.node, (o.g, o.parent));
            p.expanded += 1;
            if self.goal.hand_z(&o.node) > p.best.0 {
                p.best = (self.goal.hand_z(&o.node), o.node);
            }
            if self.goal.reached(&o.node) {
                p.goal = Some(o.node);
                break;
            }
            if p.expanded >= self.sp.max_expansions {
                break;
            }
            self.push_neighbours(&o, &mut p, &mut open, move_span);
        }
        p
    }

    /// Counts a failed check and keeps, per parent, the one with the highest target.
    fn note_failure(&self, p: &mut Pass, par: Stance, node: Stance, b: Blocked) {
        *p.failures
            .entry(format!("{}: {}", b.phase, b.test))
            .or_insert(0) += 1;
        if self.debug {
            eprintln!(
                "{:?} -> {:?}: {} {} {}: {}",
                par, node, b.limb, b.phase, b.test, b.detail
            );
        }
        let e = p.best_block.entry(par).or_insert_with(|| b.clone());
        let hz = |id: &HoldId| {
            self.holds
                .iter()
                .find(|h| &h.id == id)
                .map_or(0.0, |h| h.p.z)
        };
        if hz(&b.hold) > hz(&e.hold) {
            *e = b;
        }
    }

    /// Pushes the neighbours of `o`: one limb to another hold nearby, geometric prefilter
    /// only.
    fn push_neighbours(&self, o: &Open, p: &mut Pass, open: &mut BinaryHeap<Open>, span: f64) {
        let sp = self.sp;
        for l in Limb::ALL {
            let cur = self.holds[o.node[l]].p;
            for (h, hold) in self.holds.iter().enumerate() {
                if h == o.node[l] {
                    continue;
                }
                let d = (hold.p - cur).norm();
                if d > sp.max_move_m || sp.max_rise_m.is_some_and(|r| hold.p.z - cur.z > r) {
                    continue;
                }
                let mut n = o.node;
                n[l] = h;
                if p.closed.contains_key(&n) {
                    continue;
                }
                if !self.c.prefilter_span(&n, span) {
                    let relaxed = self.c.scale().relaxed_upper_lower_span_m;
                    p.span_pruned |= span > relaxed && self.c.prefilter_span(&n, relaxed);
                    continue;
                }
                // Cost: one move, plus a little for its length and for going down.
                let down = (cur.z - hold.p.z).max(0.0);
                let g = o.g + 1.0 + d + 2.0 * down;
                open.push(Open {
                    f: g + sp.heuristic_weight * self.goal.heur(&n),
                    g,
                    node: n,
                    parent: Some(o.node),
                });
            }
        }
    }

    /// The failure of a search that reached no goal: the highest stance and what blocked it.
    fn no_climb(&self, p: Pass) -> ContactError {
        ContactError::NoPlan(Box::new(ContactFailure {
            highest: Some(hold_ids(self.holds, &p.best.1)),
            highest_hand_z_m: p.best.0,
            top_z_m: self.goal.top_z,
            blocked: p.best_block.get(&p.best.1).cloned(),
            expanded: p.expanded,
            failures: p.failures,
            note: if p.expanded >= self.sp.max_expansions {
                format!("search limit of {} stances reached", self.sp.max_expansions)
            } else {
                "every reachable stance was tried".into()
            },
        }))
    }
}

/// The limb that moves between two neighbouring stances (the left hand when none does).
pub fn moved_limb(a: &Stance, b: &Stance) -> Limb {
    Limb::ALL
        .into_iter()
        .find(|&l| a[l] != b[l])
        .unwrap_or(Limb::LHand)
}
