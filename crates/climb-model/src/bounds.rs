//! World-space bounds of a model's geometry in a given pose.

use nalgebra::{Isometry3, Point3, Vector3};

use crate::error::ModelError;
use crate::mesh::TriMesh;
use crate::model::{Geometry, Model, Shape};

/// An axis-aligned box `(min, max)`, m.
pub type Aabb = (Point3<f64>, Point3<f64>);

/// Which geometry to measure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GeometrySet {
    Collision,
    Visual,
}

/// Corner points (or mesh vertices) of a shape, in the shape's own frame.
fn shape_points(shape: &Shape) -> Result<Vec<Point3<f64>>, ModelError> {
    let corners = |h: Vector3<f64>| {
        let mut v = Vec::with_capacity(8);
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    v.push(Point3::new(sx * h.x, sy * h.y, sz * h.z));
                }
            }
        }
        v
    };
    Ok(match shape {
        Shape::Box { size_m } => corners(size_m / 2.0),
        Shape::Cylinder { radius_m, length_m } => cylinder_points(*radius_m, *length_m / 2.0, 0.0),
        Shape::Capsule { radius_m, length_m } => {
            cylinder_points(*radius_m, *length_m / 2.0, *radius_m)
        }
        Shape::Sphere { radius_m } => {
            let r = *radius_m;
            vec![
                Point3::new(r, 0.0, 0.0),
                Point3::new(-r, 0.0, 0.0),
                Point3::new(0.0, r, 0.0),
                Point3::new(0.0, -r, 0.0),
                Point3::new(0.0, 0.0, r),
                Point3::new(0.0, 0.0, -r),
            ]
        }
        Shape::Mesh { path, scale, .. } => {
            let m = TriMesh::read(path)?;
            m.vertices
                .iter()
                .map(|v| {
                    Point3::new(
                        v.x as f64 * scale.x,
                        v.y as f64 * scale.y,
                        v.z as f64 * scale.z,
                    )
                })
                .collect()
        }
    })
}

/// Points on the rim of a cylinder (32 around each cap) plus cap extensions for capsules.
fn cylinder_points(r: f64, half: f64, cap: f64) -> Vec<Point3<f64>> {
    let mut v = Vec::new();
    for k in 0..32 {
        let a = k as f64 * std::f64::consts::TAU / 32.0;
        for z in [-half, half] {
            v.push(Point3::new(r * a.cos(), r * a.sin(), z));
        }
    }
    if cap > 0.0 {
        v.push(Point3::new(0.0, 0.0, half + cap));
        v.push(Point3::new(0.0, 0.0, -half - cap));
    }
    v
}

/// One geometry's points in the world.
fn geometry_points(
    world_from_link: &Isometry3<f64>,
    g: &Geometry,
) -> Result<Vec<Point3<f64>>, ModelError> {
    let t = world_from_link * g.link_from_geometry;
    Ok(shape_points(&g.shape)?.into_iter().map(|p| t * p).collect())
}

impl Model {
    /// Axis-aligned world bounds `(min, max)` of the chosen geometry at pose `q`; `None` when
    /// the model has no such geometry. Curved shapes are sampled (32 points a rim).
    pub fn geometry_bounds(
        &self,
        world_from_root: &Isometry3<f64>,
        q: &[f64],
        set: GeometrySet,
    ) -> Result<Option<Aabb>, ModelError> {
        let poses = self.link_poses(world_from_root, q)?;
        let mut lo = Point3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let mut hi = Point3::new(f64::NEG_INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
        let mut any = false;
        for (link, pose) in self.links.iter().zip(&poses) {
            let geoms = match set {
                GeometrySet::Collision => &link.collisions,
                GeometrySet::Visual => &link.visuals,
            };
            for g in geoms {
                for p in geometry_points(pose, g)? {
                    lo = lo.inf(&p);
                    hi = hi.sup(&p);
                    any = true;
                }
            }
        }
        Ok(any.then_some((lo, hi)))
    }
}
