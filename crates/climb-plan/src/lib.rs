//! The dissertation's statics, Kinect hold detection and climbing planners (RHSA + 4-3-4
//! local planner), with a 3-D friction-cone equilibrium test beside them, and the motion the
//! simulator replays.
//!
//! Pure computation: no physics engine, no GPU. Units are SI inside; wall positions in mm
//! (top-left origin, y down, eq. 6.2) only where the dissertation speaks them.

pub mod contact;
pub mod detect;
pub mod equilibrium;
pub mod error;
pub mod local;
pub mod motion;
pub mod replan;
pub mod rhsa;
pub mod statics;

pub use error::PlanError;

use climb_robot::{ClimbingRobot, Limb, RobotState};
use climb_scene::trajectory::Trajectory;
use climb_scene::{Equilibrium, Motion, Planner, World};
use serde::Serialize;
use std::collections::BTreeMap;

/// A linear trajectory over every joint of `model`, in model order.
pub(crate) fn linear_trajectory(
    model: &climb_model::Model,
    waypoints: Vec<climb_scene::trajectory::Waypoint>,
    events: Vec<climb_scene::trajectory::Event>,
) -> Trajectory {
    Trajectory {
        joints: model.dof_names().iter().map(|s| s.to_string()).collect(),
        interpolation: climb_scene::trajectory::Interpolation::Linear,
        waypoints,
        events,
        source: None,
    }
}

/// The eight world corners of every box collision shape of `model`'s links at link `poses`,
/// each with its link's index, the links in `skip` left out.
pub(crate) fn box_corners<'a>(
    model: &'a climb_model::Model,
    poses: &'a [climb_model::nalgebra::Isometry3<f64>],
    skip: &'a [climb_model::LinkId],
) -> impl Iterator<Item = (usize, climb_model::nalgebra::Point3<f64>)> + 'a {
    use climb_model::nalgebra::Point3;
    let boxes = model
        .links
        .iter()
        .enumerate()
        .filter(move |(i, _)| !skip.contains(&climb_model::LinkId(*i)))
        .flat_map(|(i, link)| {
            link.collisions.iter().filter_map(move |g| match g.shape {
                climb_model::Shape::Box { size_m } => Some((i, g.link_from_geometry, size_m)),
                _ => None,
            })
        });
    boxes.flat_map(move |(i, link_from_geometry, size_m)| {
        let t = poses[i] * link_from_geometry;
        (0..8).map(move |k| {
            let c = Point3::new(
                if k & 1 == 0 { -0.5 } else { 0.5 } * size_m.x,
                if k & 2 == 0 { -0.5 } else { 0.5 } * size_m.y,
                if k & 4 == 0 { -0.5 } else { 0.5 } * size_m.z,
            );
            (i, t * c)
        })
    })
}

/// The world's holds as RHSA sees them: ids and wall mm (the dissertation's units).
pub fn wall_holds(world: &World) -> Vec<rhsa::WallHold> {
    world
        .holds
        .all()
        .iter()
        .map(|h| rhsa::WallHold {
            id: h.id.clone(),
            x_mm: h.wall_mm[0],
            y_mm: h.wall_mm[1],
            kind: h.kind,
        })
        .collect()
}

/// RHSA settings of a world: its board, scan step and goal margin, and the limb reach measured
/// on the robot (or the scene's override).
pub fn rhsa_params(robot: &ClimbingRobot, world: &World) -> Result<rhsa::RhsaParams, PlanError> {
    let pl = &world.planning;
    let mm = |m: f64| m * 1000.0;
    Ok(rhsa::RhsaParams {
        width_mm: mm(world.wall.width_m),
        height_mm: mm(world.wall.height_m),
        scan_step_mm: mm(pl.scan_step_m),
        top_margin_mm: mm(pl.top_margin_m),
        body: rhsa::BodyGeometry::from_model(
            robot,
            pl.arm_reach_m.map_or(0.0, mm),
            pl.leg_reach_m.map_or(0.0, mm),
        )?,
    })
}

/// Local-planner settings of a world with the given equilibrium test.
pub fn local_params(world: &World, test: Equilibrium) -> local::LocalParams {
    local::LocalParams {
        move_duration_s: world.planning.move_duration_s,
        test,
        gravity_m_s2: world.sim.gravity_m_s2,
        tau_max_nm: world.servos.stall_torque_nm,
        speed_max_rad_s: world.servos.no_load_speed_rad_s,
        wall: world.wall,
        cones: equilibrium::Cones::from_rules(&world.contact),
    }
}

/// What the global planner (RHSA, §6.4) found.
#[derive(Debug, Clone, Serialize)]
pub struct GlobalPlan {
    /// The route's right-hand hold ids, in order (empty: no route).
    pub route: Vec<String>,
    /// The route as right-hand reachable holds `V1`, `V2`, … (the dissertation's names).
    pub route_v: Vec<String>,
    pub total_cost: u64,
    pub complement_cost: u64,
    /// Right-hand reachable holds found by the scan.
    pub rhrh_count: usize,
    pub start_set: Vec<String>,
    pub final_set: Vec<String>,
    /// Reach discs and body points measured on the robot.
    pub body: rhsa::BodyGeometry,
    /// Scan points of the wall.
    pub scan_points: usize,
    /// Wall time of the scan and the query, ms.
    pub global_ms: f64,
}

/// The global plan of a world, and the roadmap it came from.
pub fn global_plan(
    world: &World,
    robot: &ClimbingRobot,
) -> Result<(GlobalPlan, rhsa::Roadmap, Option<rhsa::Route>), PlanError> {
    let t0 = std::time::Instant::now();
    let holds = wall_holds(world);
    let params = rhsa_params(robot, world)?;
    let map = rhsa::scan(&holds, &params)?;
    let route = rhsa::query(&map);
    let id = |i: usize| holds[map.v[i].hold].id.clone();
    let g = GlobalPlan {
        route: route
            .as_ref()
            .map(|r| r.nodes.iter().map(|&i| id(i)).collect())
            .unwrap_or_default(),
        route_v: route
            .as_ref()
            .map(|r| r.nodes.iter().map(|i| format!("V{}", i + 1)).collect())
            .unwrap_or_default(),
        total_cost: route.as_ref().map_or(0, |r| r.total_cost),
        complement_cost: route.as_ref().map_or(0, |r| r.complement_cost),
        rhrh_count: map.v.len(),
        start_set: map.start.iter().map(|&i| id(i)).collect(),
        final_set: map.finals.iter().map(|&i| id(i)).collect(),
        body: params.body,
        scan_points: map.scan_points,
        global_ms: t0.elapsed().as_secs_f64() * 1e3,
    };
    Ok((g, map, route))
}

/// A planned climb: the route, the local planner's stances, where the robot starts and the one
/// motion the simulator replays. `plan.json` is this value (`climb plan` and `climb run` write
/// it alike).
#[derive(Debug, Clone, Serialize)]
pub struct Plan {
    /// The planner that made it.
    pub planner: Planner,
    /// The equilibrium test the stances passed (RHSA's local planner).
    pub equilibrium: Equilibrium,
    /// The right hand's holds, in order.
    pub route: Vec<String>,
    /// The global planner's findings (RHSA).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub global: Option<GlobalPlan>,
    /// The contact planner's stances, forces and search counts.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact: Option<contact::ContactPlan>,
    /// Wall time of the local planner and the motion, ms.
    pub local_ms: f64,
    /// The configurations walked (holds by limb), one per limb move plus the start.
    pub family_groups: Vec<BTreeMap<Limb, String>>,
    /// The holds gripped at the start.
    pub start_holds: BTreeMap<Limb, String>,
    /// The local planner's stances (the dissertation's 4-3-4 motion).
    pub stances: Vec<local::StanceRecord>,
    /// The motion the simulator replays (`trajectory.json`).
    pub trajectory: Trajectory,
    /// The local planner's own joint trajectory (linear between its stances), for reference.
    pub stance_trajectory: Trajectory,
    /// Where the robot starts (root pose, joint angles, grips).
    #[serde(skip)]
    pub start: RobotState,
}

/// Why a world has no plan: a value, not an error (the climb cannot be attempted; exit 1).
#[derive(Debug, Clone, PartialEq)]
pub struct NoPlan(pub String);

impl std::fmt::Display for NoPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// Plan a climb of `world`: RHSA's route (§6.4), the local planner's stances (§6.5), and the
/// motion of the world's `planning.motion`. `Ok(Err(NoPlan))` when the wall has no route or no
/// stance sequence.
pub fn plan(
    world: &World,
    robot: &ClimbingRobot,
    test: Equilibrium,
) -> Result<Result<Plan, NoPlan>, PlanError> {
    match world.planning.planner {
        Planner::Rhsa => plan_rhsa(world, robot, test),
        Planner::Contact => plan_contact(world, robot, test),
    }
}

/// The contact planner's plan of a world: its start (polished by the stance solver) and its
/// trajectory, replayed as planned.
fn plan_contact(
    world: &World,
    robot: &ClimbingRobot,
    test: Equilibrium,
) -> Result<Result<Plan, NoPlan>, PlanError> {
    let t0 = std::time::Instant::now();
    let cp = match contact::plan_world(robot, world) {
        Ok(p) => p,
        Err(contact::ContactError::NoPlan(f)) => {
            return Ok(Err(NoPlan(format!("{}: {f}", world.scene_path.display()))));
        }
        Err(contact::ContactError::Plan(e)) => return Err(e),
    };
    let by_limb = |holds: &BTreeMap<Limb, contact::HoldId>| -> BTreeMap<Limb, String> {
        holds.iter().map(|(l, h)| (*l, h.to_string())).collect()
    };
    let family_groups: Vec<BTreeMap<Limb, String>> =
        cp.stances.iter().map(|st| by_limb(&st.holds)).collect();
    let mut route: Vec<String> = Vec::new();
    for g in &family_groups {
        if let Some(h) = g.get(&Limb::RHand)
            && route.last() != Some(h)
        {
            route.push(h.clone());
        }
    }
    Ok(Ok(Plan {
        planner: Planner::Contact,
        equilibrium: test,
        route,
        global: None,
        local_ms: t0.elapsed().as_secs_f64() * 1e3,
        start_holds: by_limb(&cp.start.start_holds),
        family_groups,
        stances: Vec::new(),
        trajectory: cp.trajectory.clone(),
        stance_trajectory: cp.trajectory.clone(),
        start: cp.start.state(),
        contact: Some(cp),
    }))
}

/// RHSA and the local planner (the dissertation's method).
fn plan_rhsa(
    world: &World,
    robot: &ClimbingRobot,
    test: Equilibrium,
) -> Result<Result<Plan, NoPlan>, PlanError> {
    if !world.wall.is_vertical() {
        return Ok(Err(NoPlan(format!(
            "{}: the RHSA planner and its local planner plan on one vertical face only (this wall leans {}); use planning.planner = \"contact\"",
            world.scene_path.display(),
            world.wall.incline_text()
        ))));
    }
    if let Some(h) = world.holds.all().iter().find(|h| !h.kind.is_ring()) {
        return Ok(Err(NoPlan(format!(
            "{}: the RHSA planner and its local planner plan on ring holds only (hold {} is a {}); use planning.planner = \"contact\"",
            world.scene_path.display(),
            h.id,
            h.kind
        ))));
    }
    let holds = wall_holds(world);
    let params = rhsa_params(robot, world)?;
    let (global, map, route) = global_plan(world, robot)?;
    let t1 = std::time::Instant::now();
    let Some(route) = route else {
        return Ok(Err(NoPlan(format!(
            "{}: no route from the start set to a hold within {:.0} mm of the top ({} right-hand reachable holds)",
            world.scene_path.display(),
            world.planning.top_margin_m * 1000.0,
            map.v.len()
        ))));
    };
    let lp = local_params(world, test);
    let local = match local::plan(robot, &holds, &params, &map, &route, &lp) {
        Ok(p) => p,
        Err(e) => return Ok(Err(NoPlan(format!("local planner: {e}")))),
    };
    let motion = match world.planning.motion {
        Motion::Paper => motion::consistent_paper_trajectory(world, robot, &local),
        Motion::WholeBody => motion::whole_body_trajectory(world, robot, &local.configs),
    };
    let (start, trajectory) = match motion? {
        Ok(m) => m,
        Err(no) => return Ok(Err(no)),
    };
    Ok(Ok(Plan {
        planner: Planner::Rhsa,
        equilibrium: test,
        route: global.route.clone(),
        global: Some(global),
        contact: None,
        local_ms: t1.elapsed().as_secs_f64() * 1e3,
        start_holds: local.configs.first().cloned().unwrap_or_default(),
        family_groups: local.configs.clone(),
        stances: local.stances.clone(),
        trajectory,
        stance_trajectory: local.trajectory.clone(),
        start,
    }))
}
