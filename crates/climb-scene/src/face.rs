//! The climbing surface: flat panels stacked from the bottom up, each a [`FaceFrame`], and the
//! [`Profile`] they make together.
//!
//! Every panel spans the board's whole width (x from 0 to the width) and turns about its own
//! bottom edge (a line along +X), so the surface is a polyline in the y–z plane swept along x.
//! Panels lean 60–135° from the horizontal, so the polyline rises monotonically: each height z
//! meets the surface once, and a point is in front of it (the climber's side) when its y is
//! less than the surface's y at its height. Wall coordinates run along the faces, as if the
//! panels were unfolded flat: x along +X from the left edge, y down from the top edge.

use nalgebra::{Point3, UnitQuaternion, Vector3};

/// Most panels a wall may stack (a vertical wall over an overhang, a kicker under a slab under
/// a headwall: real walls have two to four).
pub const MAX_PANELS: usize = 8;

/// One panel's frame, world m: the hinge (the panel's bottom-left corner, where it turns about
/// its bottom edge), the outward normal (toward the climber) and the direction up along the
/// face. On a vertical face the normal is −Y and up is +Z exactly, and every method uses the
/// vertical wall's own formulas, so a vertical world is bit-identical to the one before walls
/// could lean.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaceFrame {
    /// The hinge: the panel's bottom-left corner (x = 0), m.
    pub origin_m: Point3<f64>,
    /// Unit outward normal, toward the climber: (0, −sin θ, cos θ) for incline θ.
    pub normal: Vector3<f64>,
    /// Unit direction up along the face: (0, cos θ, sin θ).
    pub up: Vector3<f64>,
    /// The face's angle from the horizontal, rad (π/2: vertical).
    pub incline_rad: f64,
    /// Whether the face is vertical (`incline_deg` = 90 exactly).
    pub vertical: bool,
}

impl FaceFrame {
    /// The face of incline `incline_deg` (from the horizontal) hinged at height `bottom_m` on
    /// the plane y = 0.
    pub fn new(bottom_m: f64, incline_deg: f64) -> FaceFrame {
        FaceFrame::hinged(Point3::new(0.0, 0.0, bottom_m), incline_deg)
    }

    /// The face of incline `incline_deg` hinged at `origin_m` (its x is taken as 0).
    pub fn hinged(origin_m: Point3<f64>, incline_deg: f64) -> FaceFrame {
        let vertical = incline_deg == 90.0;
        let th = incline_deg.to_radians();
        let (normal, up) = if vertical {
            (Vector3::new(0.0, -1.0, 0.0), Vector3::new(0.0, 0.0, 1.0))
        } else {
            (
                Vector3::new(0.0, -th.sin(), th.cos()),
                Vector3::new(0.0, th.cos(), th.sin()),
            )
        };
        FaceFrame {
            origin_m: Point3::new(0.0, origin_m.y, origin_m.z),
            normal,
            up,
            incline_rad: th,
            vertical,
        }
    }

    /// Signed distance of a world point in front of the face plane, m (> 0: the climber's
    /// side; on a vertical face y = 0, −y).
    pub fn distance_m(&self, p: &Point3<f64>) -> f64 {
        if self.vertical {
            self.origin_m.y - p.y
        } else {
            (p - self.origin_m).dot(&self.normal)
        }
    }

    /// A displacement `side` along +X, `out` along the normal and `up` along the face, m (on a
    /// vertical face exactly (side, −out, up)).
    pub fn offset(&self, side: f64, out: f64, up: f64) -> Vector3<f64> {
        if self.vertical {
            Vector3::new(side, -out, up)
        } else {
            Vector3::new(side, 0.0, 0.0) + self.normal * out + self.up * up
        }
    }

    /// `p` moved along the normal to `distance` in front of the face, m (vertical at y = 0:
    /// y = −d).
    pub fn at_distance(&self, p: Vector3<f64>, distance: f64) -> Vector3<f64> {
        if self.vertical {
            Vector3::new(p.x, self.origin_m.y - distance, p.z)
        } else {
            p + self.normal * (distance - self.distance_m(&Point3::from(p)))
        }
    }

    /// The rotation that turns a body upright in front of a vertical face into the same body
    /// lying along this face (about +X by incline − 90°; the identity on a vertical face).
    pub fn tilt(&self) -> UnitQuaternion<f64> {
        if self.vertical {
            UnitQuaternion::identity()
        } else {
            UnitQuaternion::from_axis_angle(
                &Vector3::x_axis(),
                self.incline_rad - std::f64::consts::FRAC_PI_2,
            )
        }
    }
}

/// A panel as the world holds it: its length along its face and its incline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Panel {
    /// Length from its bottom edge to its top edge, along the face, m.
    pub length_m: f64,
    /// Angle from the horizontal, degrees (90: vertical; below a slab, above an overhang).
    pub incline_deg: f64,
}

/// The climbing surface: the panels' frames from the bottom up. Copy, so the planner's rules
/// and the wall geometry carry it by value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Profile {
    faces: [FaceFrame; MAX_PANELS],
    panels: [Panel; MAX_PANELS],
    /// Distance along the unfolded faces from the bottom edge to each panel's bottom edge; the
    /// entry after the last panel is the total length.
    along_m: [f64; MAX_PANELS + 1],
    n: usize,
}

impl Profile {
    /// The panels stacked from the hinge of the bottom one, at height `bottom_m` on y = 0.
    /// At most [`MAX_PANELS`] (more are dropped: the scene's validation refuses them), at
    /// least one (none is one vertical panel of no length).
    pub fn new(bottom_m: f64, panels: &[Panel]) -> Profile {
        let vertical = Panel {
            length_m: 0.0,
            incline_deg: 90.0,
        };
        let list = if panels.is_empty() {
            &[vertical][..]
        } else {
            &panels[..panels.len().min(MAX_PANELS)]
        };
        let mut out = Profile {
            faces: [FaceFrame::new(bottom_m, 90.0); MAX_PANELS],
            panels: [vertical; MAX_PANELS],
            along_m: [0.0; MAX_PANELS + 1],
            n: list.len(),
        };
        let mut hinge = Point3::new(0.0, 0.0, bottom_m);
        for (i, p) in list.iter().enumerate() {
            let f = FaceFrame::hinged(hinge, p.incline_deg);
            out.faces[i] = f;
            out.panels[i] = *p;
            out.along_m[i + 1] = out.along_m[i] + p.length_m;
            hinge = f.origin_m + f.up * p.length_m;
        }
        out
    }

    /// The panels' frames, bottom first.
    pub fn faces(&self) -> &[FaceFrame] {
        &self.faces[..self.n]
    }

    /// The panels, bottom first.
    pub fn panels(&self) -> &[Panel] {
        &self.panels[..self.n]
    }

    /// The one face of a single-panel wall, else `None`.
    pub fn single(&self) -> Option<&FaceFrame> {
        (self.n == 1).then_some(&self.faces[0])
    }

    /// Distance along the unfolded faces from the bottom edge to panel `i`'s bottom edge, m
    /// (`i` = the panel count: the total length).
    pub fn along_start_m(&self, i: usize) -> f64 {
        self.along_m[i.min(self.n)]
    }

    /// The panel holding the point `along_m` up the unfolded faces from the bottom edge: the
    /// last whose bottom edge is at or below it (a point on an edge belongs to the panel
    /// above; the ends extend the bottom and top panels).
    pub fn panel_at_along(&self, along_m: f64) -> usize {
        (1..self.n)
            .rev()
            .find(|&i| along_m >= self.along_m[i])
            .unwrap_or(0)
    }

    /// World point on the surface `x_m` from the left edge and `along_m` up the unfolded
    /// faces from the bottom edge, and the panel it is on.
    pub fn point_at(&self, x_m: f64, along_m: f64) -> (Point3<f64>, usize) {
        let i = self.panel_at_along(along_m);
        let f = &self.faces[i];
        let p = f.origin_m + Vector3::new(x_m, 0.0, 0.0) + f.up * (along_m - self.along_m[i]);
        (p, i)
    }

    /// The panel nearest to a world point (by distance to its finite face; the bottom and top
    /// panels extend without end below and above).
    pub fn nearest(&self, p: &Point3<f64>) -> usize {
        (0..self.n)
            .map(|i| (i, self.segment_distance(i, p)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map_or(0, |(i, _)| i)
    }

    /// The frame of the panel nearest to `p` ([`Profile::nearest`]).
    pub fn face_near(&self, p: &Point3<f64>) -> &FaceFrame {
        &self.faces[self.nearest(p)]
    }

    /// Distance up the unfolded faces of a world point's projection onto its nearest panel, m.
    pub fn along_of(&self, p: &Point3<f64>) -> f64 {
        let i = self.nearest(p);
        let f = &self.faces[i];
        self.along_m[i] + (p - f.origin_m).dot(&f.up)
    }

    /// Signed distance of a world point in front of the surface, m (> 0: the climber's side).
    /// A single panel is its infinite plane ([`FaceFrame::distance_m`]); several are the
    /// polyline of their faces, the bottom and top ones extended without end.
    pub fn distance_m(&self, p: &Point3<f64>) -> f64 {
        if self.n == 1 {
            return self.faces[0].distance_m(p);
        }
        let d = (0..self.n)
            .map(|i| self.segment_distance(i, p))
            .fold(f64::INFINITY, f64::min);
        if p.y <= self.surface_y(p.z) { d } else { -d }
    }

    /// Unsigned distance from `p` to panel `i`'s face in the y–z plane (the bottom panel
    /// extended down, the top one up), m.
    fn segment_distance(&self, i: usize, p: &Point3<f64>) -> f64 {
        let f = &self.faces[i];
        let (dy, dz) = (p.y - f.origin_m.y, p.z - f.origin_m.z);
        let mut t = dy * f.up.y + dz * f.up.z;
        if i > 0 {
            t = t.max(0.0);
        }
        if i + 1 < self.n {
            t = t.min(self.panels[i].length_m);
        }
        let (ey, ez) = (dy - t * f.up.y, dz - t * f.up.z);
        (ey * ey + ez * ez).sqrt()
    }

    /// The surface's y at height `z`, m (each height meets the rising surface once).
    fn surface_y(&self, z: f64) -> f64 {
        let i = (1..self.n)
            .rev()
            .find(|&i| z >= self.faces[i].origin_m.z)
            .unwrap_or(0);
        let f = &self.faces[i];
        f.origin_m.y + (z - f.origin_m.z) * f.up.y / f.up.z
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Round-off allowed in the profile's own geometry, m.
    const GEOMETRY_EPS_M: f64 = 1e-12;

    fn kicker() -> Profile {
        // A 0.6 m overhang of 120° under a 1.2 m vertical headwall, from z = 0.1.
        Profile::new(
            0.1,
            &[
                Panel {
                    length_m: 0.6,
                    incline_deg: 120.0,
                },
                Panel {
                    length_m: 1.2,
                    incline_deg: 90.0,
                },
            ],
        )
    }

    #[test]
    fn panels_meet_at_their_edges() {
        let p = kicker();
        let f = p.faces();
        let top_of_first = f[0].origin_m + f[0].up * 0.6;
        assert!((top_of_first - f[1].origin_m).norm() < GEOMETRY_EPS_M);
        // The overhang leans 30° toward the climber: its top is 0.3 m out (y < 0), 0.52 m up.
        assert!((f[1].origin_m.y + 0.3).abs() < GEOMETRY_EPS_M);
        assert!((f[1].origin_m.z - (0.1 + 0.6 * 60f64.to_radians().sin())).abs() < GEOMETRY_EPS_M);
        assert!((p.along_start_m(2) - 1.8).abs() < GEOMETRY_EPS_M);
    }

    #[test]
    fn points_along_the_faces_round_trip() {
        let p = kicker();
        for along in [0.0, 0.3, 0.59, 0.6, 0.61, 1.0, 1.8] {
            let (pt, i) = p.point_at(0.4, along);
            assert!((p.along_of(&pt) - along).abs() < GEOMETRY_EPS_M, "{along}");
            assert!(p.distance_m(&pt).abs() < GEOMETRY_EPS_M, "{along}");
            assert_eq!(i, usize::from(along >= 0.6));
        }
    }

    #[test]
    fn distance_is_signed_and_follows_the_nearest_panel() {
        let p = kicker();
        let f = p.faces().to_vec();
        // 0.1 m out along each panel's normal at its middle.
        for (i, len) in [(0, 0.6), (1, 1.2)] {
            let q = f[i].origin_m + f[i].up * (len / 2.0) + f[i].normal * 0.1;
            assert!((p.distance_m(&q) - 0.1).abs() < GEOMETRY_EPS_M);
            assert_eq!(p.nearest(&q), i);
            let behind = f[i].origin_m + f[i].up * (len / 2.0) - f[i].normal * 0.05;
            assert!((p.distance_m(&behind) + 0.05).abs() < GEOMETRY_EPS_M);
        }
        // Under the overhang's lip, 0.1 m straight below the edge: in front, 0.1 m from it
        // (the nearest point of the surface is the edge or the overhang's face).
        let lip = f[1].origin_m - Vector3::z() * 0.1;
        let d = p.distance_m(&lip);
        assert!(d > 0.0 && d <= 0.1 + GEOMETRY_EPS_M, "{d}");
    }

    #[test]
    fn one_panel_is_its_plane() {
        let one = Profile::new(
            0.2,
            &[Panel {
                length_m: 1.0,
                incline_deg: 100.0,
            }],
        );
        let f = FaceFrame::new(0.2, 100.0);
        assert_eq!(one.single(), Some(&f));
        let q = Point3::new(0.3, -0.4, 2.5);
        assert_eq!(one.distance_m(&q), f.distance_m(&q));
    }
}
