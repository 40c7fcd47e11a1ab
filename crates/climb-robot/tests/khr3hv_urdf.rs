//! The committed KHR-3HV URDF: the generator's output, and the dissertation's numbers.

// The model tests' helpers (the committed KHR-3HV, a SplitMix64 generator).
#[path = "../../climb-model/tests/common.rs"]
mod common;

use climb_model::bounds::GeometrySet;
use climb_model::nalgebra::Isometry3;
use climb_model::{JointKind, Shape};
use climb_robot::khr3hv::{self, JOINT_NAMES};
use common::khr3hv;

/// Table 3.1 and the CAD cross-checks are met within 2 mm (the tolerance).
const LENGTH_TOL_M: f64 = 0.002;

#[test]
fn committed_urdf_is_the_generators_output() {
    let (text, meshes) = (khr3hv::urdf(), khr3hv::meshes());
    common::assert_generated(
        "urdf/khr3hv.urdf",
        &text,
        khr3hv::MESH_DIR,
        &meshes,
        "gen_khr3hv",
    );
}

#[test]
fn joints_masses_and_limits() {
    let m = khr3hv();
    assert_eq!(m.dof_names(), JOINT_NAMES.to_vec());
    for &j in &m.dof_joints {
        let j = m.joint(j);
        assert_eq!(j.kind, JointKind::Revolute, "{}", j.name);
        assert!(
            (j.limits.effort - 1.373).abs() < 5e-4 && (j.limits.velocity - 7.48).abs() < 5e-3,
            "{}",
            j.name
        );
    }
    assert!((m.total_mass() - 1.510).abs() < 1e-9);
    assert!(
        m.warnings.is_empty(),
        "physically valid inertias: {:?}",
        m.warnings
    );
    let segment = |prefixes: &[&str]| -> f64 {
        m.links
            .iter()
            .filter(|l| prefixes.iter().any(|p| l.name.starts_with(p)))
            .map(|l| l.inertial.mass_kg)
            .sum()
    };
    assert!((segment(&["head"]) - 0.052).abs() < 1e-9);
    assert!((segment(&["pelvis", "chest"]) - 0.678).abs() < 1e-9);
    for s in ["r_", "l_"] {
        let arm = segment(&[
            &format!("{s}shoulder"),
            &format!("{s}upper_arm"),
            &format!("{s}forearm"),
            &format!("{s}hand"),
        ]);
        let leg = segment(&[
            &format!("{s}hip"),
            &format!("{s}thigh"),
            &format!("{s}shank"),
            &format!("{s}ankle"),
            &format!("{s}foot"),
        ]);
        assert!(
            (arm - 0.126).abs() < 1e-9 && (leg - 0.264).abs() < 1e-9,
            "{s}: arm {arm}, leg {leg}"
        );
    }
    // Dissertation ranges: shoulder 0–210°, elbow 45–245° (mapped to −135…65°).
    let lim = |n: &str| m.joint(m.joint_id(n).unwrap()).limits;
    assert!(
        (lim("r_shoulder_pitch").upper.to_degrees() - 210.0).abs() < 1e-3
            && lim("r_shoulder_pitch").lower == 0.0
    );
    assert!(
        (lim("l_elbow_pitch").lower.to_degrees() + 135.0).abs() < 1e-3
            && (lim("l_elbow_pitch").upper.to_degrees() - 65.0).abs() < 1e-3
    );
}

#[test]
fn dimensions_match_the_dissertation_and_the_cad_model() {
    let m = khr3hv();
    let q = m.zero_q();
    let base = Isometry3::identity();
    let (lo, hi) = m
        .geometry_bounds(&base, &q, GeometrySet::Collision)
        .unwrap()
        .unwrap();
    assert!(
        (hi.z - lo.z - 0.401).abs() < LENGTH_TOL_M,
        "height {}",
        hi.z - lo.z
    );
    let poses = m.link_poses(&base, &q).unwrap();
    let axes = m.joint_axes(&poses);
    let at = |n: &str| axes[m.dof_index(n).unwrap()].0;
    let d = |a: &str, b: &str| (at(a) - at(b)).norm();
    assert!((d("r_shoulder_pitch", "l_shoulder_pitch") - 0.0978).abs() < LENGTH_TOL_M);
    assert!((d("r_hip_yaw", "l_hip_yaw") - 0.0434).abs() < LENGTH_TOL_M);
    assert!((d("r_hip_pitch", "r_knee_pitch") - 0.065).abs() < LENGTH_TOL_M);
    assert!((d("l_knee_pitch", "l_ankle_pitch") - 0.065).abs() < LENGTH_TOL_M);
    // Segment extents of Table 3.1 (vertical extent of each segment's collision boxes).
    let extent = |pred: &dyn Fn(&str) -> bool| -> f64 {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (l, p) in m.links.iter().zip(&poses) {
            if !pred(&l.name) {
                continue;
            }
            for g in &l.collisions {
                let Shape::Box { size_m } = g.shape else {
                    continue;
                };
                let c = (p * g.link_from_geometry).translation.vector;
                lo = lo.min(c.z - size_m.z / 2.0);
                hi = hi.max(c.z + size_m.z / 2.0);
            }
        }
        hi - lo
    };
    assert!((extent(&|n| n == "head") - 0.035).abs() < LENGTH_TOL_M);
    assert!((extent(&|n| n == "pelvis" || n == "chest") - 0.148).abs() < LENGTH_TOL_M);
    let arm = |n: &str| {
        n.starts_with("r_shoulder") || n.starts_with("r_upper_arm") || n.starts_with("r_forearm")
    };
    assert!(
        (extent(&arm) - 0.188).abs() < LENGTH_TOL_M,
        "arm {}",
        extent(&arm)
    );
    let leg = |n: &str| {
        ["l_hip", "l_thigh", "l_shank", "l_ankle", "l_foot"]
            .iter()
            .any(|p| n.starts_with(p))
    };
    assert!(
        (extent(&leg) - 0.233).abs() < LENGTH_TOL_M,
        "leg {}",
        extent(&leg)
    );
}

#[test]
fn visuals_are_package_meshes_that_resolve() {
    let m = khr3hv();
    let mut n = 0;
    for l in &m.links {
        for v in &l.visuals {
            let Shape::Mesh { uri, path, .. } = &v.shape else {
                panic!("{}: visual is not a mesh", l.name)
            };
            assert!(uri.starts_with("package://climb/"), "{uri}");
            assert!(path.is_file());
            assert!(
                v.rgba.is_some(),
                "{}: the named material's colour resolves",
                l.name
            );
            n += 1;
        }
    }
    assert_eq!(n, 23);
    climb_robot::khr3hv::description().check(&m).unwrap();
}
