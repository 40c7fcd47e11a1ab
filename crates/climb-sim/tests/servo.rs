//! The servo model on a pinned pelvis: the torques that hold a pose equal the model's
//! analytic gravity torques, and the DC-motor line caps the joint speed.

mod common;

/// Agreement of the simulator's holding torques with `Model::gravity_torques`, relative to
/// each joint's torque (issue 6: 1 %).
const GRAVITY_TORQUE_REL_TOL: f64 = 0.01;
/// Joints whose gravity torque is below this are compared absolutely, N·m (a yaw joint's
/// torque is zero; 1e-4 N·m is 0.007 % of the stall torque).
const GRAVITY_TORQUE_ABS_TOL_NM: f64 = 1e-4;

#[test]
fn holding_torques_match_analytic_gravity_torques() {
    let (model, mut scene, options) = common::fixed_base_bench(&[
        ("r_shoulder_pitch", 80.0),
        ("l_shoulder_pitch", 100.0),
        ("r_elbow_pitch", -40.0),
        ("l_shoulder_roll", 30.0),
        ("r_hip_pitch", 50.0),
        ("r_knee_pitch", 60.0),
        ("l_hip_pitch", 30.0),
        ("l_hip_roll", 20.0),
    ]);
    // Without compensation the servo's droop carries the whole gravity load.
    scene.servos.gravity_compensation = false;
    let mut sim = common::sim(&model, &scene, options);
    for _ in 0..(2.0 / sim.dt()) as usize {
        sim.step().unwrap();
    }
    let s = sim.state();
    let g = model
        .gravity_torques(
            &s.world_from_root,
            &s.q,
            &nalgebra::Vector3::from(scene.simulation.gravity_m_s2),
        )
        .unwrap();
    let names = model.dof_names();
    let mut worst: f64 = 0.0;
    for d in 0..model.dof() {
        let (sim_t, ana) = (s.torques_nm[d], g[d]);
        let err = (sim_t - ana).abs();
        if ana.abs() > GRAVITY_TORQUE_ABS_TOL_NM / GRAVITY_TORQUE_REL_TOL {
            worst = worst.max(err / ana.abs());
        }
        println!(
            "{:>18}: sim {:+.6} N·m, analytic {:+.6} N·m",
            names[d], sim_t, ana
        );
        assert!(
            err <= GRAVITY_TORQUE_REL_TOL * ana.abs() + GRAVITY_TORQUE_ABS_TOL_NM,
            "{}: sim {sim_t} N·m vs analytic {ana} N·m",
            names[d]
        );
    }
    println!("worst relative disagreement {:.4} %", worst * 100.0);
    assert!(
        g.iter().any(|t| t.abs() > 0.05),
        "the pose should load some joints"
    );
}

/// Speed may exceed the no-load speed by this fraction within one step of the line's
/// evaluation (the bound is taken at the step's start speed).
const SPEED_TOL: f64 = 0.02;

#[test]
fn torque_speed_line_caps_joint_speed() {
    let (model, mut scene, mut options) = common::fixed_base_bench(&[]);
    scene.simulation.gravity_m_s2 = [0.0; 3];
    options.rate_limit_setpoints = false;
    let mut sim = common::sim(&model, &scene, options.clone());
    let d = model.dof_index("r_shoulder_pitch").unwrap();
    let mut q = sim.state().q;
    q[d] += 2.0;
    sim.set_targets(&q).unwrap();
    let omega0 = sim.model().servos[d].no_load_speed_rad_s;
    let mut peak: f64 = 0.0;
    let (mut used, mut demand): (f64, f64) = (0.0, 0.0);
    for _ in 0..(0.6 / sim.dt()) as usize {
        let s = sim.step().unwrap();
        peak = peak.max(s.qd[d].abs());
        demand = demand.max(s.demand_fraction[d]);
        for (f, tau) in s.torque_fraction.iter().zip(&s.torques_nm) {
            assert!(
                *f <= 1.0,
                "a logged torque fraction {f} above the line ({tau} N·m)"
            );
        }
        used = used.max(s.torque_fraction[d]);
    }
    // A 2 rad step asks far more than the motor has: the law's demand is past the line, the
    // servo gives all the line allows (fraction 1) and no more.
    assert!(
        demand > 1.0,
        "the step should saturate the servo: demand {demand}"
    );
    assert!(
        (used - 1.0).abs() < 1e-12,
        "a saturated servo uses its whole line: {used}"
    );
    println!(
        "a 2 rad step on the shoulder peaks at {peak:.3} rad/s (no-load speed {omega0} rad/s)"
    );
    assert!(
        peak <= omega0 * (1.0 + SPEED_TOL),
        "speed {peak} above the no-load speed"
    );
    assert!(
        peak >= 0.8 * omega0,
        "the step should drive the servo near its no-load speed: {peak}"
    );
}

#[test]
fn servo_data_comes_from_the_scene_with_per_joint_overrides() {
    let (model, scene) = common::scene("scenes/hang.toml");
    let text = std::fs::read_to_string(&scene.path).unwrap().replace(
        "[outputs]",
        "[servos]\narmature_kg_m2 = 1e-4\n\n[servos.overrides.r_knee_pitch]\nkp_nm_per_rad = 9.0\ndamping_nm_s_per_rad = 0.02\n\n[servos.overrides.r]\nkp_nm_per_rad = 7.0\nkd_nm_s_per_rad = 0.1\n\n[outputs]",
    );
    let s = climb_scene::Scene::from_str_at(&text, &scene.path).unwrap();
    let table = climb_sim::servo::servo_table(&model, &s.servos, &s.path).unwrap();
    let knee = model.dof_index("r_knee_pitch").unwrap();
    let hip = model.dof_index("r_hip_pitch").unwrap();
    assert_eq!(table[knee].kp_nm_per_rad, 9.0);
    assert_eq!(table[knee].damping_nm_s_per_rad, 0.02);
    // The group `r` (every right-side joint) applies where the joint has no entry of its own.
    assert_eq!(table[knee].kd_nm_s_per_rad, 0.1);
    assert_eq!(table[hip].kp_nm_per_rad, 7.0);
    let l_hip = model.dof_index("l_hip_pitch").unwrap();
    assert_eq!(table[l_hip].kp_nm_per_rad, 6.0);
    assert_eq!(table[hip].armature_kg_m2, 1e-4);
    // The URDF's damping when not overridden.
    assert_eq!(table[hip].damping_nm_s_per_rad, 0.01);
    let bad = text.replace("armature_kg_m2 = 1e-4", "armature_kg_m2 = -1");
    let err = climb_scene::Scene::from_str_at(&bad, &scene.path)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("servos.armature_kg_m2") && err.contains("-1"),
        "{err}"
    );
    let unknown = text.replace("servos.overrides.r_knee_pitch", "servos.overrides.r_wrist");
    let s = climb_scene::Scene::from_str_at(&unknown, &scene.path).unwrap();
    let err = climb_sim::servo::servo_table(&model, &s.servos, &s.path)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("servos.overrides.r_wrist") && err.contains("hang.toml"),
        "{err}"
    );
}
