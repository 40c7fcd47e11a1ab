//! Helpers shared by the contact planner's climb tests.

use climb_model::Model;
use climb_plan::contact::ContactPlan;
use climb_scene::Scene;

/// Simulate a contact plan on a copy of `scene` that starts at the plan's start pose, for
/// `sim_s` (default: to the trajectory's end and the settle time).
pub fn simulate_plan(
    model: &Model,
    scene: &Scene,
    plan: &ContactPlan,
    sim_s: Option<f64>,
) -> Result<climb_sim::RunRecord, climb_sim::SimError> {
    let mut s = scene.clone();
    s.robot.start_holds = plan.start.start_holds.clone();
    s.robot.base_position_m = Some(plan.start.base_position_m);
    s.robot.base_rpy_deg = plan.start.base_rpy_deg;
    s.robot.joints_deg = plan.start.joints_deg.clone();
    let world = climb_scene::World::from_scene(&s);
    let robot = climb_robot::ClimbingRobot::new(model.clone()).expect("a climbing robot");
    climb_sim::run_world(
        &world,
        &robot,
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
