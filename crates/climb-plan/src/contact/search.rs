//! The search over stances: start stances on the lowest holds, then weighted A* with lazy
//! stance and move checks to a stance with a hand on the top row.

use climb_model::Model;
use climb_scene::Scene;
use std::cmp::Ordering;
use std::collections::{BTreeMap, BinaryHeap, HashMap};

use super::checker::{Checker, MIN_HAND_FOOT_SPAN_M, Pose, RELAXED_HAND_FOOT_SPAN_M, Verdict};
use super::moves::Move;
use super::outcome::{Blocked, Check, ContactError, ContactFailure, ContactPlan, assemble};
use super::rules::{
    ContactRules, Hold, LIMBS, SearchParams, Stance, rules_of_world, scene_holds, top_row,
};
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

/// Plan a climb on a world's holds with the world's rules.
pub fn plan_world(model: &Model, world: &climb_scene::World) -> Result<ContactPlan, ContactError> {
    let holds: Vec<Hold> = world
        .holds
        .all()
        .iter()
        .map(|h| Hold {
            id: h.id.clone(),
            p: h.world_m,
        })
        .collect();
    plan(
        model,
        &holds,
        &rules_of_world(world),
        &SearchParams::from_world(world),
    )
}

/// Plan a climb on a scene's holds with the scene's rules.
pub fn plan_scene(model: &Model, scene: &Scene) -> Result<ContactPlan, ContactError> {
    let holds = scene_holds(scene);
    let sp = SearchParams::from_world(&climb_scene::World::from_scene(scene));
    plan(model, &holds, &ContactRules::from_scene(scene), &sp)
}

/// Plan a climb: start stance, search, motion (see the module docs).
pub fn plan(
    model: &Model,
    holds: &[Hold],
    rules: &ContactRules,
    sp: &SearchParams,
) -> Result<ContactPlan, ContactError> {
    plan_from(model, holds, rules, sp, None)
}

/// [`plan`] from a given start stance (a re-plan from the simulated state,
/// `crate::replan`) instead of one on the lowest holds; `None` searches for one.
pub fn plan_from(
    model: &Model,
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
    let c = Checker::new(model, holds, rules.clone())?;
    let z: Vec<f64> = holds.iter().map(|h| h.p.z).collect();
    let top: Vec<usize> = top_row(&z, sp.hole_pitch_m);
    let top_z = z.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let is_goal = |s: &Stance| top.contains(&s[1]) || (!sp.right_hand_goal && top.contains(&s[0]));
    let hand_z = |s: &Stance| {
        if sp.right_hand_goal {
            z[s[1]]
        } else {
            z[s[0]].max(z[s[1]])
        }
    };
    let gain = sp.climb_per_move_m;
    let heur = |s: &Stance| ((top_z - 0.5 * sp.hole_pitch_m - hand_z(s)).max(0.0)) / gain;

    let mut stances: HashMap<Stance, Result<(Pose, Verdict), Check>> = HashMap::new();
    let mut moves: HashMap<(Stance, Stance), Result<Move, Blocked>> = HashMap::new();
    let mut move_checks = 0;
    let stance_time = std::cell::Cell::new(0.0);
    let stance_of = |s: &Stance, stances: &mut HashMap<Stance, Result<(Pose, Verdict), Check>>| {
        stances
            .entry(*s)
            .or_insert_with(|| {
                let t = std::time::Instant::now();
                let r = c.stance_pose(s);
                stance_time.set(stance_time.get() + t.elapsed().as_secs_f64());
                r
            })
            .clone()
    };
    let mut move_time = 0.0;

    // Start stances: feet on the lowest holds, hands on the lowest holds they reach.
    let mut order: Vec<usize> = (0..holds.len()).collect();
    order.sort_by(|&a, &b| {
        z[a].total_cmp(&z[b])
            .then(holds[a].p.x.total_cmp(&holds[b].p.x))
    });
    let mut starts: Vec<Stance> = Vec::new();
    let low: Vec<usize> = order.iter().copied().take(12).collect();
    let mut foot_pairs: Vec<(f64, usize, usize)> = Vec::new();
    for &lf in &low {
        for &rf in &low {
            let (pl, pr) = (holds[lf].p, holds[rf].p);
            let dx = pr.x - pl.x;
            if (0.03..=0.16).contains(&dx) && (pl.z - pr.z).abs() < 0.05 {
                foot_pairs.push((pl.z + pr.z + 0.2 * (dx - 0.07).abs(), lf, rf));
            }
        }
    }
    foot_pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut start_fail = None;
    if let Some(s) = given_start {
        foot_pairs.clear();
        match stance_of(&s, &mut stances) {
            Ok(_) => starts.push(s),
            Err(e) => start_fail = Some(e),
        }
    }
    'feet: for &(_, lf, rf) in foot_pairs.iter().take(4) {
        let mut hand_pairs: Vec<(f64, usize, usize)> = Vec::new();
        for &lh in &order {
            for &rh in &order {
                let s = [lh, rh, lf, rf];
                if c.prefilter(&s) {
                    hand_pairs.push((z[lh] + z[rh], lh, rh));
                }
            }
        }
        hand_pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        for &(_, lh, rh) in hand_pairs.iter().take(12) {
            let s = [lh, rh, lf, rf];
            match stance_of(&s, &mut stances) {
                Ok(_) => {
                    starts.push(s);
                    break 'feet;
                }
                Err(e) => start_fail = Some(e),
            }
        }
    }
    let Some(&start) = starts.first() else {
        return Err(ContactError::NoPlan(Box::new(ContactFailure {
            highest: None,
            highest_hand_z_m: f64::NAN,
            top_z_m: top_z,
            blocked: None,
            expanded: 0,
            failures: BTreeMap::new(),
            note: format!(
                "no start stance on the lowest holds{}",
                start_fail
                    .map(|e| format!(" (last: {} test, {})", e.test, e.detail))
                    .unwrap_or_default()
            ),
        })));
    };

    // Weighted A* with lazy stance and move checks, first with the hands at least
    // MIN_HAND_FOOT_SPAN_M above the feet, then (if that finds no climb) with the relaxed
    // span; the checks made in the first pass are kept for the second.
    let mut closed: HashMap<Stance, (f64, Option<Stance>)> = HashMap::new();
    let mut expanded = 0;
    let mut best: (f64, Stance) = (hand_z(&start), start);
    let mut best_block: HashMap<Stance, Blocked> = HashMap::new();
    let mut goal = None;
    let mut failures: BTreeMap<String, usize> = BTreeMap::new();
    let debug = std::env::var_os("CLIMB_CONTACT_DEBUG").is_some();
    // Whether the span kept out a neighbour the relaxed span lets in (else a second pass
    // would search the same graph again).
    let mut span_pruned = false;
    for move_span in [MIN_HAND_FOOT_SPAN_M, RELAXED_HAND_FOOT_SPAN_M] {
        let mut open = BinaryHeap::new();
        closed.clear();
        best_block.clear();
        failures.clear();
        expanded = 0;
        best = (hand_z(&start), start);
        open.push(Open {
            f: sp.heuristic_weight * heur(&start),
            g: 0.0,
            node: start,
            parent: None,
        });
        while let Some(o) = open.pop() {
            if closed.contains_key(&o.node) {
                continue;
            }
            // Lazy checks: the stance, then the move from its parent.
            if let Some(par) = o.parent {
                let st = stance_of(&o.node, &mut stances);
                let limb = (0..4).find(|&l| par[l] != o.node[l]).unwrap_or(0);
                let blocked = match st {
                    Err(e) => Some(Blocked {
                        limb: LIMBS[limb].into(),
                        hold: holds[o.node[limb]].id.clone(),
                        phase: "stance".into(),
                        test: e.test,
                        detail: e.detail,
                    }),
                    Ok((pb, _)) => {
                        let pa = stances[&par].as_ref().expect("parent feasible").0.clone();
                        let m = moves.entry((par, o.node)).or_insert_with(|| {
                            move_checks += 1;
                            let t = std::time::Instant::now();
                            let r = c.plan_move(&par, &pa, &o.node, &pb);
                            move_time += t.elapsed().as_secs_f64();
                            r
                        });
                        m.as_ref().err().cloned()
                    }
                };
                if let Some(b) = blocked {
                    *failures
                        .entry(format!("{}: {}", b.phase, b.test))
                        .or_insert(0) += 1;
                    if debug {
                        eprintln!(
                            "{:?} -> {:?}: {} {} {}: {}",
                            par, o.node, b.limb, b.phase, b.test, b.detail
                        );
                    }
                    // Keep the most promising failure (the highest target) per parent.
                    let e = best_block.entry(par).or_insert_with(|| b.clone());
                    let hz = |id: &str| holds.iter().find(|h| h.id == id).map_or(0.0, |h| h.p.z);
                    if hz(&b.hold) > hz(&e.hold) {
                        *e = b;
                    }
                    continue;
                }
            }
            closed.insert(o.node, (o.g, o.parent));
            expanded += 1;
            if hand_z(&o.node) > best.0 {
                best = (hand_z(&o.node), o.node);
            }
            if is_goal(&o.node) {
                goal = Some(o.node);
                break;
            }
            if expanded >= sp.max_expansions {
                break;
            }
            // Neighbours: one limb to another hold nearby, geometric prefilter only.
            for l in 0..4 {
                let cur = holds[o.node[l]].p;
                for (h, hold) in holds.iter().enumerate() {
                    if h == o.node[l] {
                        continue;
                    }
                    let d = (hold.p - cur).norm();
                    if d > sp.max_move_m || sp.max_rise_m.is_some_and(|r| hold.p.z - cur.z > r) {
                        continue;
                    }
                    let mut n = o.node;
                    n[l] = h;
                    if closed.contains_key(&n) {
                        continue;
                    }
                    if !c.prefilter_span(&n, move_span) {
                        span_pruned |= move_span > RELAXED_HAND_FOOT_SPAN_M
                            && c.prefilter_span(&n, RELAXED_HAND_FOOT_SPAN_M);
                        continue;
                    }
                    // Cost: one move, plus a little for its length and for going down.
                    let down = (cur.z - hold.p.z).max(0.0);
                    let g = o.g + 1.0 + d + 2.0 * down;
                    open.push(Open {
                        f: g + sp.heuristic_weight * heur(&n),
                        g,
                        node: n,
                        parent: Some(o.node),
                    });
                }
            }
        }
        if goal.is_some() || !span_pruned {
            break;
        }
    }
    let stance_checks = *c.stance_checks.borrow();
    if std::env::var_os("CLIMB_CONTACT_DEBUG").is_some() {
        eprintln!(
            "contact planner: {:.3} s in stance checks, {move_time:.3} s in move checks, {:.3} s in all",
            stance_time.get(),
            started.elapsed().as_secs_f64()
        );
    }
    let Some(goal) = goal else {
        let ids = |s: &Stance| -> BTreeMap<String, String> {
            (0..4)
                .map(|l| (LIMBS[l].to_string(), holds[s[l]].id.clone()))
                .collect()
        };
        return Err(ContactError::NoPlan(Box::new(ContactFailure {
            highest: Some(ids(&best.1)),
            highest_hand_z_m: best.0,
            top_z_m: top_z,
            blocked: best_block.get(&best.1).cloned(),
            expanded,
            failures,
            note: if expanded >= sp.max_expansions {
                format!("search limit of {} stances reached", sp.max_expansions)
            } else {
                "every reachable stance was tried".into()
            },
        })));
    };
    // The path, start to goal.
    let mut path = vec![goal];
    while let Some(p) = closed[path.last().unwrap()].1 {
        path.push(p);
    }
    path.reverse();
    assemble(
        model,
        holds,
        &path,
        &stances,
        &moves,
        expanded,
        stance_checks,
        move_checks,
        started,
    )
}
