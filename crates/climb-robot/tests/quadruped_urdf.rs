//! The committed quadruped URDF: the generator's output, ClimbLab's HubRobo figures, and numeric
//! IK of its four 3-DOF limbs.

// The model tests' helpers (the repository root, a SplitMix64 generator).
#[path = "../../climb-model/tests/common.rs"]
mod common;

use climb_model::ik::{self, Chain, ChainStructure, NumericOptions, Target};
use climb_model::nalgebra::Isometry3;
use climb_model::{JointKind, LoadOptions, Model, Shape};
use climb_robot::quadruped::{self, JOINT_NAMES, LIMBS};
use common::{Rng, repo};

/// Random reachable targets per limb (FK of random angles inside the limits; the issue asks
/// for 10,000).
const SAMPLES: usize = 10_000;
/// FK(IK) accuracy asked for, m.
const ACCURACY: f64 = 1e-6;
/// Least share of targets with a branch found (first branch, no seed of the true angles).
/// Measured (seeds 51–54 of this file): 100 % on every limb (10,000/10,000); set a little below
/// the 99.5 %.
const MIN_CONVERGENCE: f64 = 0.995;

fn model() -> Model {
    Model::from_urdf_file(repo().join("urdf/quadruped.urdf"), &LoadOptions::default())
        .expect("urdf/quadruped.urdf loads")
}

#[test]
fn committed_urdf_is_the_generators_output() {
    let (text, meshes) = (quadruped::urdf(), quadruped::meshes());
    assert_eq!(meshes.len(), 13, "the body and three links per limb");
    let dir = quadruped::MESH_DIR;
    common::assert_generated("urdf/quadruped.urdf", &text, dir, &meshes, "gen_quadruped");
}

#[test]
fn joints_masses_and_limits() {
    let m = model();
    assert_eq!(m.dof_names(), JOINT_NAMES.to_vec());
    assert_eq!(m.dof_joints.len(), 12);
    for &j in &m.dof_joints {
        let j = m.joint(j);
        assert_eq!(j.kind, JointKind::Revolute, "{}", j.name);
        // XM430-W350 at 12 V: 4.1 N·m, 46 rev/min.
        assert!(
            (j.limits.effort - 4.1).abs() < 1e-9 && (j.limits.velocity - 4.817109).abs() < 1e-6,
            "{}",
            j.name
        );
    }
    assert!((m.total_mass() - quadruped::TOTAL_MASS_KG).abs() < 1e-9);
    assert!((m.total_mass() - 2.2541).abs() < 1e-9, "{}", m.total_mass());
    assert!(
        m.warnings.is_empty(),
        "physically valid inertias: {:?}",
        m.warnings
    );
    let lim = |n: &str| {
        let l = m.joint(m.joint_id(n).unwrap()).limits;
        (l.lower.to_degrees(), l.upper.to_degrees())
    };
    for limb in LIMBS {
        let close =
            |(a, b): (f64, f64), (c, d): (f64, f64)| (a - c).abs() < 1e-3 && (b - d).abs() < 1e-3;
        assert!(close(lim(&format!("{limb}_hip_yaw")), (-60.0, 60.0)));
        assert!(close(lim(&format!("{limb}_hip_pitch")), (-60.0, 90.0)));
        assert!(close(lim(&format!("{limb}_knee_pitch")), (-160.0, 0.0)));
        let limb_mass: f64 = m
            .links
            .iter()
            .filter(|l| l.name.starts_with(&format!("{limb}_")))
            .map(|l| l.inertial.mass_kg)
            .sum();
        assert!((limb_mass - 0.4531).abs() < 1e-9, "{limb}: {limb_mass}");
    }
}

/// ClimbLab's geometry: hip-yaw axes on a 0.108 m square, the stretched limb 0.2819 m from its
/// hip-yaw axis on the body's diagonal, and in a climbing posture the palms beyond the belly
/// (−z, towards the wall).
#[test]
fn dimensions_and_frames() {
    let m = model();
    let base = Isometry3::identity();
    let q = m.zero_q();
    let poses = m.link_poses(&base, &q).unwrap();
    let at = |link: &str| poses[m.link_id(link).unwrap().0].translation.vector;
    let reach = quadruped::COXA_M + quadruped::FEMUR_M + quadruped::TIBIA_M;
    assert!((reach - 0.281898).abs() < 1e-9);
    for limb in LIMBS {
        let ([x, y], yaw) = quadruped::corner(limb).unwrap();
        assert!((x.abs() - 0.054).abs() < 1e-12 && (y.abs() - 0.054).abs() < 1e-12);
        let hip = at(&format!("{limb}_coxa"));
        assert!((hip.x - x).abs() < 1e-9 && (hip.y - y).abs() < 1e-9 && hip.z.abs() < 1e-9);
        let tip = at(&quadruped::tip_link(limb));
        let d = tip - hip;
        assert!((d.z - quadruped::COXA_RISE_M).abs() < 1e-9, "{limb}");
        assert!(
            ((d.x.powi(2) + d.y.powi(2)).sqrt() - reach).abs() < 1e-9,
            "{limb}"
        );
        // The URDF writes the corner's yaw to 6 decimals (1.6e-7 rad off π/4).
        assert!(
            (d.y.atan2(d.x) - yaw).abs() < 1e-6,
            "{limb}: on its diagonal"
        );
        // Outward means away from the body's centre.
        assert!(tip.x * x > 0.0 && tip.y * y > 0.0, "{limb}");
    }
    assert!(((at("lf_coxa") - at("rf_coxa")).norm() - 0.108).abs() < 1e-9);
    // Femur raised 30°, knee folded 90°: every palm lies beyond the belly, towards the wall.
    let mut q = m.zero_q();
    for limb in LIMBS {
        q[m.dof_index(&format!("{limb}_hip_pitch")).unwrap()] = 30f64.to_radians();
        q[m.dof_index(&format!("{limb}_knee_pitch")).unwrap()] = -90f64.to_radians();
    }
    let poses = m.link_poses(&base, &q).unwrap();
    for limb in LIMBS {
        let tip = poses[m.link_id(&quadruped::tip_link(limb)).unwrap().0]
            .translation
            .vector;
        assert!(
            tip.z < -quadruped::BODY_SIZE_M[2] / 2.0,
            "{limb}: palm at z = {}",
            tip.z
        );
    }
}

#[test]
fn visuals_are_package_meshes_that_resolve() {
    let m = model();
    let mut n = 0;
    for l in &m.links {
        for v in &l.visuals {
            let Shape::Mesh { uri, path, .. } = &v.shape else {
                panic!("{}: visual is not a mesh", l.name)
            };
            assert!(
                uri.starts_with("package://climb/assets/quadruped/"),
                "{uri}"
            );
            assert!(path.is_file());
            assert!(
                v.rgba.is_some(),
                "{}: the material's colour resolves",
                l.name
            );
            n += 1;
        }
    }
    assert_eq!(n, 13);
}

fn random_angles(chain: &Chain, rng: &mut Rng) -> Vec<f64> {
    chain
        .limits
        .iter()
        .map(|(lo, hi)| rng.uniform(*lo, *hi))
        .collect()
}

/// Each limb's chain (body → tip) is a general 3-DOF chain, and numeric IK with position
/// targets solves FK targets of random angles inside the limits, to [`ACCURACY`].
#[test]
fn limb_chains_and_numeric_ik() {
    let m = model();
    let opts = NumericOptions {
        max_branches: 1,
        ..NumericOptions::default()
    };
    for (k, limb) in LIMBS.iter().enumerate() {
        let chain = quadruped::chain(&m, limb).unwrap();
        assert_eq!(chain.structure(), ChainStructure::General, "{limb}");
        assert_eq!(chain.limits.len(), 3, "{limb}");
        let mut rng = Rng(51 + k as u64);
        let (mut solved, mut worst) = (0, 0.0f64);
        for i in 0..SAMPLES {
            let a = random_angles(&chain, &mut rng);
            let p = chain.fk(&a).translation.vector;
            let sols = ik::solve_limb(&chain, &Target::Position(p.into()), &opts);
            solved += usize::from(!sols.is_empty());
            for s in &sols {
                assert!(chain.within_limits(s), "{limb} sample {i}: {s:?}");
                let e = (chain.fk(s).translation.vector - p).norm();
                assert!(e <= ACCURACY, "{limb} sample {i}: misses by {e:e} m");
                worst = worst.max(e);
            }
        }
        println!("{limb}: {solved}/{SAMPLES} solved, worst {worst:.1e} m");
        assert!(
            solved as f64 >= MIN_CONVERGENCE * SAMPLES as f64,
            "{limb}: {solved}/{SAMPLES}"
        );
    }
}
