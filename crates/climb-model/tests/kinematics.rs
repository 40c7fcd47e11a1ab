//! Forward kinematics, centre of mass, Jacobians and gravity torques, checked against
//! independent computations.

mod common;

use climb_model::nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use climb_model::{LoadOptions, Model, gravity_z_down};
use common::{Rng, khr3hv};
use std::path::Path;

/// Agreement of two double-precision evaluations of the same transform chain, m or rad.
const FK_TOL: f64 = 1e-12;
/// Central differences with h = 1e-6 have truncation error ~h² times the curvature.
const FD_TOL: f64 = 1e-7;

fn random_q(m: &Model, rng: &mut Rng) -> Vec<f64> {
    m.position_limits()
        .iter()
        .map(|(lo, hi)| rng.uniform(*lo, *hi))
        .collect()
}

fn random_base(rng: &mut Rng) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
            rng.uniform(0.0, 1.0),
        ),
        UnitQuaternion::from_euler_angles(
            rng.uniform(-3.0, 3.0),
            rng.uniform(-1.5, 1.5),
            rng.uniform(-3.0, 3.0),
        ),
    )
}

#[test]
fn product_of_exponentials_matches_chained_transforms() {
    let m = khr3hv();
    let mut rng = Rng(1);
    for _ in 0..200 {
        let q = random_q(&m, &mut rng);
        let base = random_base(&mut rng);
        let a = m.link_poses(&base, &q).unwrap();
        let b = m.link_poses_poe(&base, &q).unwrap();
        for (i, (x, y)) in a.iter().zip(&b).enumerate() {
            let dp = (x.translation.vector - y.translation.vector).norm();
            let dr = (x.rotation.inverse() * y.rotation).angle();
            assert!(
                dp < FK_TOL && dr < FK_TOL,
                "link {}: {dp:e} m, {dr:e} rad",
                m.links[i].name
            );
        }
    }
}

#[test]
fn jacobian_matches_finite_differences() {
    let m = khr3hv();
    let mut rng = Rng(2);
    let base = random_base(&mut rng);
    let q = random_q(&m, &mut rng);
    let link = m.link_id("r_hand_hook").unwrap();
    let p = Point3::new(0.01, 0.0, -0.005);
    let jac = m.jacobian(&base, &q, link, &p).unwrap();
    let h = 1e-6;
    for d in 0..m.dof() {
        let mut qp = q.clone();
        let mut qm = q.clone();
        qp[d] += h;
        qm[d] -= h;
        let gp = m.link_pose(&base, &qp, link).unwrap();
        let gm = m.link_pose(&base, &qm, link).unwrap();
        let v = ((gp * p) - (gm * p)) / (2.0 * h);
        let w = (gp.rotation * gm.rotation.inverse()).scaled_axis() / (2.0 * h);
        for k in 0..3 {
            assert!(
                (jac[(k, d)] - v[k]).abs() < FD_TOL,
                "dof {d} row {k}: {} vs {}",
                jac[(k, d)],
                v[k]
            );
            assert!(
                (jac[(3 + k, d)] - w[k]).abs() < FD_TOL,
                "dof {d} row {}",
                3 + k
            );
        }
    }
}

/// A hand-made chain: a 1 kg root, a 2 kg link 0.3 m out along x on a z-hinge at the origin…
/// laid horizontal under gravity along −z with a y-axis hinge, so the torques are m·g·r.
const CHAIN: &str = r#"<robot name="chain">
  <link name="root"><inertial><origin xyz="0 0 0"/><mass value="1"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <link name="upper"><inertial><origin xyz="0.15 0 0"/><mass value="2"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
  <link name="lower"><inertial><origin xyz="0.1 0 0"/><mass value="0.5"/><inertia ixx="0.001" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial></link>
  <joint name="shoulder" type="revolute"><parent link="root"/><child link="upper"/><origin xyz="0 0 0.2"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="lower"/><origin xyz="0.3 0 0"/><axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="10" velocity="1"/></joint>
</robot>"#;

#[test]
fn centre_of_mass_and_gravity_torques_of_a_small_chain() {
    let m = Model::from_urdf_str(CHAIN, Path::new("chain.urdf"), &LoadOptions::default()).unwrap();
    let g = 9.80665;
    let base = Isometry3::identity();
    // Horizontal arm (q = 0): CoM x = (2·0.15 + 0.5·0.4)/3.5, z = (2·0.2 + 0.5·0.2)/3.5.
    let c = m.center_of_mass(&base, &[0.0, 0.0]).unwrap();
    assert!(
        (c.x - 0.5 / 3.5).abs() < 1e-15 && (c.z - 0.5 / 3.5).abs() < 1e-15 && c.y == 0.0,
        "{c:?}"
    );
    // Holding torques about +y: the links hang on the +x side, gravity pulls −z, so the
    // gravity moment about +y is r × F = (x,0,0) × (0,0,−mg) = (0, x·m·g, 0); holding = −that.
    let tau = m
        .gravity_torques(&base, &[0.0, 0.0], &gravity_z_down())
        .unwrap();
    let shoulder = -(2.0 * 0.15 + 0.5 * 0.4) * g;
    let elbow = -(0.5 * 0.1) * g;
    assert!(
        (tau[0] - shoulder).abs() < 1e-12 && (tau[1] - elbow).abs() < 1e-12,
        "{tau}"
    );
    // Elbow bent down by 90° (positive about +y turns +x toward −z): its link hangs straight.
    let tau = m
        .gravity_torques(
            &base,
            &[0.0, std::f64::consts::FRAC_PI_2],
            &gravity_z_down(),
        )
        .unwrap();
    assert!(
        (tau[0] - (-(2.0 * 0.15 + 0.5 * 0.3) * g)).abs() < 1e-12 && tau[1].abs() < 1e-12,
        "{tau}"
    );
}

/// Gravity torques equal the derivative of potential energy: τ = ∂(M g h_com)/∂q.
#[test]
fn gravity_torques_are_the_gradient_of_potential_energy() {
    let m = khr3hv();
    let mut rng = Rng(5);
    let base = random_base(&mut rng);
    let q = random_q(&m, &mut rng);
    let g = gravity_z_down();
    let tau = m.gravity_torques(&base, &q, &g).unwrap();
    let potential =
        |q: &[f64]| -m.total_mass() * g.dot(&m.center_of_mass(&base, q).unwrap().coords);
    let h = 1e-6;
    for d in 0..m.dof() {
        let mut qp = q.clone();
        let mut qm = q.clone();
        qp[d] += h;
        qm[d] -= h;
        let dv = (potential(&qp) - potential(&qm)) / (2.0 * h);
        assert!((tau[d] - dv).abs() < FD_TOL, "dof {d}: {} vs {dv}", tau[d]);
    }
    let _ = Vector3::<f64>::zeros();
}
