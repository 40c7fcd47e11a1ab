//! Exact ray casts against the analytic scene the depth camera sees (board, floor and rings), independent of the GPU and of tessellation: the reference the depth images
//! are checked against.

use climb_scene::WallGeometry;
use nalgebra::{Point3, Vector3};

use crate::frame::FLOOR_HALF_M;

/// What a ray hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Surface {
    Board,
    Floor,
    /// The ring of hold number `k` (index into the rings given).
    Ring(usize),
}

/// The analytic scene: a wall with ring centres, and the floor.
#[derive(Debug, Clone)]
pub struct AnalyticScene<'a> {
    pub wall: &'a WallGeometry,
    pub rings_m: &'a [Point3<f64>],
    pub floor: bool,
}

/// Entry distance of a ray into an axis-aligned box (slab test), if it hits in front.
fn ray_box(o: &Point3<f64>, d: &Vector3<f64>, lo: &Point3<f64>, hi: &Point3<f64>) -> Option<f64> {
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for k in 0..3 {
        if d[k].abs() < 1e-15 {
            if o[k] < lo[k] || o[k] > hi[k] {
                return None;
            }
            continue;
        }
        let (a, b) = ((lo[k] - o[k]) / d[k], (hi[k] - o[k]) / d[k]);
        t0 = t0.max(a.min(b));
        t1 = t1.min(a.max(b));
    }
    (t0 <= t1 && t0 > 0.0).then_some(t0)
}

/// Signed distance from `p` to a torus around the z axis through `c` (centre-line radius
/// `major`, tube radius `minor`).
fn torus_sdf(p: &Point3<f64>, c: &Point3<f64>, major: f64, minor: f64) -> f64 {
    let q = p - c;
    let radial = q.x.hypot(q.y) - major;
    radial.hypot(q.z) - minor
}

/// First hit of a ray (unit direction) with a level torus, by sphere tracing from where the
/// ray enters the torus's bounding sphere; converges to 1e-9 m except at grazing silhouettes.
fn ray_torus(
    o: &Point3<f64>,
    d: &Vector3<f64>,
    c: &Point3<f64>,
    major: f64,
    minor: f64,
) -> Option<f64> {
    let bound = major + minor;
    let oc = o - c;
    let b = oc.dot(d);
    let disc = b * b - (oc.norm_squared() - bound * bound);
    if disc < 0.0 {
        return None;
    }
    let (enter, exit) = (-b - disc.sqrt(), -b + disc.sqrt());
    let mut t = enter.max(0.0);
    for _ in 0..400 {
        let s = torus_sdf(&(o + d * t), c, major, minor);
        if s < 1e-9 {
            return Some(t);
        }
        t += s;
        if t > exit {
            return None;
        }
    }
    None
}

impl AnalyticScene<'_> {
    /// The nearest surface along a ray from `o` with unit direction `d`: distance and surface.
    pub fn cast(&self, o: &Point3<f64>, d: &Vector3<f64>) -> Option<(f64, Surface)> {
        let mut best: Option<(f64, Surface)> = None;
        let mut take = |t: Option<f64>, s: Surface| {
            if let Some(t) = t
                && best.is_none_or(|(bt, _)| t < bt)
            {
                best = Some((t, s));
            }
        };
        // Each panel's board: the ray taken into its upright box's frame (a rotation keeps t).
        for b in self.wall.boards() {
            let (bo, bd) = match b.tilt {
                Some(t) => (t.inverse() * o, t.inverse() * d),
                None => (*o, *d),
            };
            let hi = b.corner_m + b.size_m;
            take(ray_box(&bo, &bd, &b.corner_m, &hi), Surface::Board);
        }
        if self.floor && d.z < 0.0 && o.z > 0.0 {
            let t = -o.z / d.z;
            let p = o + d * t;
            take(
                (p.x.abs() <= FLOOR_HALF_M && p.y.abs() <= FLOOR_HALF_M).then_some(t),
                Surface::Floor,
            );
        }
        let (major, minor) = (self.wall.ring_radius_m, self.wall.wire_radius_m);
        for (k, c) in self.rings_m.iter().enumerate() {
            take(ray_torus(o, d, c, major, minor), Surface::Ring(k));
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torus_trace_hits_the_front_of_the_tube() {
        // A ray along +y at the ring's height hits the tube's front at y = c − major − minor.
        let c = Point3::new(0.0, -0.02, 0.5);
        let t = ray_torus(
            &Point3::new(0.0, -1.0, 0.5),
            &Vector3::y(),
            &c,
            0.012,
            0.0025,
        )
        .unwrap();
        assert!((t - (1.0 - 0.02 - 0.0145)).abs() < 1e-8, "t = {t}");
        // Through the hole from above: misses.
        assert!(
            ray_torus(
                &Point3::new(0.0, -0.02, 1.0),
                &-Vector3::z(),
                &c,
                0.012,
                0.0025
            )
            .is_none()
        );
    }
}
