//! The simulator refuses non-finite state (issue 11): a NaN or infinite joint position or
//! velocity after a step ends the run with `SimError::BlowUp` naming the time and the link,
//! instead of stepping on with NaNs; the state before it was finite.

mod common;

use climb_sim::{Sim, SimError};

#[test]
fn a_non_finite_joint_after_a_step_is_a_blow_up_naming_the_link() {
    let (_world, robot, sim_model, start) = common::setup("scenes/hang.toml");
    let names = robot.model().dof_names();
    let elbow = names.iter().position(|n| *n == "r_elbow_pitch").unwrap();
    for value in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut sim = Sim::new(sim_model.clone(), &start).unwrap();
        for _ in 0..20 {
            let s = sim.step().unwrap();
            assert!(s.q.iter().chain(&s.qd).all(|v| v.is_finite()));
        }
        sim.inject_joint_value(elbow, value);
        match sim.step() {
            Err(SimError::BlowUp { t_s, link, what }) => {
                // The 21st step of dt = 5 ms.
                assert!((t_s - 21.0 * sim.dt()).abs() < 1e-9, "{t_s}");
                let child = &robot.model().links
                    [robot.model().joint(robot.model().dof_joints[elbow]).child.0]
                    .name;
                assert_eq!(&link, child);
                assert!(what.contains("r_elbow_pitch"), "{what}");
                let msg = SimError::BlowUp { t_s, link, what }.to_string();
                assert!(msg.contains("t = 0.1050 s"), "{msg}");
            }
            other => panic!(
                "{value}: expected a blow-up, got {:?}",
                other.map(|s| s.t_s)
            ),
        }
    }
}

#[test]
fn a_finite_injected_value_is_not_a_blow_up() {
    let (_world, _robot, sim_model, start) = common::setup("scenes/hang.toml");
    let mut sim = Sim::new(sim_model, &start).unwrap();
    sim.step().unwrap();
    sim.inject_joint_value(0, 0.1);
    assert!(sim.step().is_ok());
}
