//! Helpers shared by the contact planner's climb tests.

use climb_plan::contact::ContactPlan;
use climb_robot::ClimbingRobot;
use climb_scene::Scene;

/// Simulate a contact plan on `scene` from the plan's start state, for `sim_s` (default: to
/// the trajectory's end and the settle time).
pub fn simulate_plan(
    robot: &ClimbingRobot,
    scene: &Scene,
    plan: &ContactPlan,
    sim_s: Option<f64>,
) -> Result<climb_sim::RunRecord, climb_sim::SimError> {
    let world = climb_scene::World::from_scene(scene);
    climb_sim::run_world_from(
        &world,
        robot,
        &plan.start.state(),
        Some(&plan.trajectory),
        climb_sim::SimOptions::default(),
        sim_s,
    )
}

/// The run's missed grips, breaks and falls, one line each (empty: the plan executed).
pub fn fault_events(out: &climb_sim::RunRecord) -> Vec<String> {
    out.events
        .iter()
        .filter(|e| {
            matches!(
                e.kind,
                climb_sim::SimEventKind::GripMissed
                    | climb_sim::SimEventKind::Break
                    | climb_sim::SimEventKind::Fall
            )
        })
        .map(|e| format!("{:.2} s {:?} {:?} {:?}", e.t_s, e.kind, e.limb, e.detail))
        .collect()
}
