//! Pinhole cameras: the render camera of a scene and the simulated Kinect, with the
//! projection both the GPU and the CPU-side checks use.
//!
//! Camera frame (OpenCV convention): x to the right of the image, y down, z forward along the
//! optical axis. Image coordinates are continuous: the top-left corner of the top-left pixel
//! is (0, 0) and pixel (i, j) (0-based column, row) has its centre at (i + 0.5, j + 0.5), so a
//! point at camera coordinates (x, y, z) lands at u = fx·x/z + cx, v = fy·y/z + cy.

use nalgebra::{Isometry3, Matrix4, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// Pinhole intrinsics in pixels (continuous image coordinates, see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
}

/// A pinhole camera placed in the world.
#[derive(Debug, Clone, PartialEq)]
pub struct Pinhole {
    /// Eye position, m.
    pub eye_m: Point3<f64>,
    /// Point on the optical axis, m.
    pub target_m: Point3<f64>,
    /// World direction that appears up in the image (need not be orthogonal to the axis).
    pub up: Vector3<f64>,
    pub width_px: u32,
    pub height_px: u32,
    pub intrinsics: Intrinsics,
}

/// Why a camera cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CameraError {
    #[error("camera eye and target coincide at {0:?}")]
    EyeIsTarget([f64; 3]),
    #[error("camera up direction {0:?} is zero or parallel to the view direction")]
    BadUp([f64; 3]),
    #[error("image size {0}x{1} is empty")]
    EmptyImage(u32, u32),
    #[error("field of view {0}° must lie strictly between 0° and 180°")]
    BadFov(f64),
}

impl Pinhole {
    /// A camera with square pixels and the given vertical field of view, optical axis through
    /// the image centre.
    pub fn with_vertical_fov(
        eye_m: Point3<f64>,
        target_m: Point3<f64>,
        up: Vector3<f64>,
        fov_y_deg: f64,
        width_px: u32,
        height_px: u32,
    ) -> Result<Pinhole, CameraError> {
        if !(fov_y_deg > 0.0 && fov_y_deg < 180.0) {
            return Err(CameraError::BadFov(fov_y_deg));
        }
        let f = 0.5 * height_px as f64 / (0.5 * fov_y_deg.to_radians()).tan();
        Pinhole::new(eye_m, target_m, up, width_px, height_px, f, f)
    }

    /// A camera with the given horizontal and vertical fields of view (non-square pixels when
    /// they disagree with the aspect ratio, as the Kinect's 57° × 43° at 640 × 480 do).
    pub fn with_fov(
        eye_m: Point3<f64>,
        target_m: Point3<f64>,
        up: Vector3<f64>,
        fov_x_deg: f64,
        fov_y_deg: f64,
        width_px: u32,
        height_px: u32,
    ) -> Result<Pinhole, CameraError> {
        for fov in [fov_x_deg, fov_y_deg] {
            if !(fov > 0.0 && fov < 180.0) {
                return Err(CameraError::BadFov(fov));
            }
        }
        let fx = 0.5 * width_px as f64 / (0.5 * fov_x_deg.to_radians()).tan();
        let fy = 0.5 * height_px as f64 / (0.5 * fov_y_deg.to_radians()).tan();
        Pinhole::new(eye_m, target_m, up, width_px, height_px, fx, fy)
    }

    fn new(
        eye_m: Point3<f64>,
        target_m: Point3<f64>,
        up: Vector3<f64>,
        width_px: u32,
        height_px: u32,
        fx: f64,
        fy: f64,
    ) -> Result<Pinhole, CameraError> {
        if width_px == 0 || height_px == 0 {
            return Err(CameraError::EmptyImage(width_px, height_px));
        }
        let forward = target_m - eye_m;
        if forward.norm().is_nan() || forward.norm() <= 1e-9 {
            return Err(CameraError::EyeIsTarget(eye_m.coords.into()));
        }
        let sin_up = up.cross(&forward).norm() / (forward.norm() * up.norm());
        if sin_up.is_nan() || sin_up <= 1e-9 || !up.iter().all(|c| c.is_finite()) {
            return Err(CameraError::BadUp(up.into()));
        }
        Ok(Pinhole {
            eye_m,
            target_m,
            up,
            width_px,
            height_px,
            intrinsics: Intrinsics {
                fx,
                fy,
                cx: 0.5 * width_px as f64,
                cy: 0.5 * height_px as f64,
            },
        })
    }

    /// Unit view direction (camera z) in the world.
    pub fn forward(&self) -> Vector3<f64> {
        (self.target_m - self.eye_m).normalize()
    }

    /// The camera's pose: `world_from_camera * p_in_camera = p_in_world`.
    pub fn world_from_camera(&self) -> Isometry3<f64> {
        let z = self.forward();
        let x = z.cross(&self.up).normalize(); // image right
        let y = z.cross(&x); // image down
        let rot = Rotation3::from_basis_unchecked(&[x, y, z]);
        Isometry3::from_parts(
            Translation3::from(self.eye_m.coords),
            UnitQuaternion::from_rotation_matrix(&rot),
        )
    }

    /// Image position (u, v) and depth z (m, along the optical axis) of a world point, or
    /// `None` when it is not in front of the camera.
    pub fn project(&self, p_world: &Point3<f64>) -> Option<(f64, f64, f64)> {
        let p = self.world_from_camera().inverse_transform_point(p_world);
        if p.z <= 0.0 {
            return None;
        }
        let k = &self.intrinsics;
        Some((k.fx * p.x / p.z + k.cx, k.fy * p.y / p.z + k.cy, p.z))
    }

    /// The world ray through image point (u, v): origin (the eye) and unit direction.
    pub fn ray(&self, u: f64, v: f64) -> (Point3<f64>, Vector3<f64>) {
        let k = &self.intrinsics;
        let d = Vector3::new((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
        (self.eye_m, (self.world_from_camera() * d).normalize())
    }

    /// Clip-space matrix (wgpu conventions: x, y in −1…1 with y up, z in 0…1) from world
    /// coordinates, with depth range `near`…`far` m.
    pub fn clip_from_world(&self, near: f64, far: f64) -> Matrix4<f64> {
        let k = &self.intrinsics;
        let (w, h) = (self.width_px as f64, self.height_px as f64);
        // Rows: x_clip = (2fx/W)x + (2cx/W − 1)z;  y_clip = −(2fy/H)y + (1 − 2cy/H)z;
        // z_clip = f/(f−n)·z − fn/(f−n);  w_clip = z.
        #[rustfmt::skip]
        let clip_from_camera = Matrix4::new(
            2.0 * k.fx / w, 0.0, 2.0 * k.cx / w - 1.0, 0.0,
            0.0, -2.0 * k.fy / h, 1.0 - 2.0 * k.cy / h, 0.0,
            0.0, 0.0, far / (far - near), -far * near / (far - near),
            0.0, 0.0, 1.0, 0.0,
        );
        clip_from_camera * self.world_from_camera().inverse().to_homogeneous()
    }
}

/// An orthographic clip matrix looking along `dir` that holds a sphere (`centre`, `radius`):
/// the directional light's view for shadow mapping.
pub fn light_clip_from_world(
    dir: &Vector3<f64>,
    centre: &Point3<f64>,
    radius: f64,
) -> Matrix4<f64> {
    let z = dir.normalize();
    let helper = if z.z.abs() < 0.9 {
        Vector3::z()
    } else {
        Vector3::x()
    };
    let x = helper.cross(&z).normalize();
    let y = z.cross(&x);
    let eye = centre - z * (2.0 * radius);
    let rot = Rotation3::from_basis_unchecked(&[x, y, z]);
    let world_from_light = Isometry3::from_parts(
        Translation3::from(eye.coords),
        UnitQuaternion::from_rotation_matrix(&rot),
    );
    let r = radius;
    // x, y in −r…r map to −1…1 (image y up = light −y, flipped as in the pinhole), z in 0…4r to 0…1.
    #[rustfmt::skip]
    let clip_from_light = Matrix4::new(
        1.0 / r, 0.0, 0.0, 0.0,
        0.0, -1.0 / r, 0.0, 0.0,
        0.0, 0.0, 1.0 / (4.0 * r), 0.0,
        0.0, 0.0, 0.0, 1.0,
    );
    clip_from_light * world_from_light.inverse().to_homogeneous()
}

/// The smallest sphere (centre, radius) holding the spheres `a` and `b`: the light's view of a
/// sequence of frames from each frame's own.
pub fn enclosing_sphere(a: (Point3<f64>, f64), b: (Point3<f64>, f64)) -> (Point3<f64>, f64) {
    let d = b.0 - a.0;
    let dist = d.norm();
    if dist + b.1 <= a.1 {
        return a;
    }
    if dist + a.1 <= b.1 {
        return b;
    }
    let r = 0.5 * (dist + a.1 + b.1);
    // The centre lies on the line between the two, r from the far side of each.
    (a.0 + d * ((r - a.1) / dist), r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_matrix_agrees_with_the_pinhole_equations() {
        let cam = Pinhole::with_fov(
            Point3::new(0.4, -1.2, 0.5),
            Point3::new(0.45, 0.0, 0.45),
            Vector3::z(),
            57.0,
            43.0,
            640,
            480,
        )
        .unwrap();
        let m = cam.clip_from_world(0.1, 10.0);
        for p in [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(0.91, 0.0, 0.91),
            Point3::new(0.3, -0.2, 0.7),
        ] {
            let (u, v, z) = cam.project(&p).unwrap();
            let c = m * p.to_homogeneous();
            let (xn, yn) = (c.x / c.w, c.y / c.w);
            // NDC → continuous pixels: u = (x + 1)W/2, v = (1 − y)H/2.
            assert!(((xn + 1.0) * 320.0 - u).abs() < 1e-9, "u {u}");
            assert!(((1.0 - yn) * 240.0 - v).abs() < 1e-9, "v {v}");
            assert!((c.w - z).abs() < 1e-12);
            let (o, d) = cam.ray(u, v);
            assert!(((o + d * ((p - o).norm())) - p).norm() < 1e-9);
        }
        // World +x (board left → right) is image right, world +z is image up, for a camera
        // on the climber's side looking at the wall.
        let (ul, _, _) = cam.project(&Point3::new(0.0, 0.0, 0.45)).unwrap();
        let (ur, _, _) = cam.project(&Point3::new(0.9, 0.0, 0.45)).unwrap();
        let (_, vt, _) = cam.project(&Point3::new(0.45, 0.0, 0.9)).unwrap();
        let (_, vb, _) = cam.project(&Point3::new(0.45, 0.0, 0.0)).unwrap();
        assert!(ul < ur && vt < vb);
    }

    #[test]
    fn enclosing_spheres_hold_both() {
        let (a, b) = (
            (Point3::new(0.0, 0.0, 0.0), 1.0),
            (Point3::new(3.0, 0.0, 0.0), 1.0),
        );
        let (c, r) = enclosing_sphere(a, b);
        assert!((c - Point3::new(1.5, 0.0, 0.0)).norm() < 1e-12 && (r - 2.5).abs() < 1e-12);
        let inner = (Point3::new(0.5, 0.0, 0.0), 0.2);
        assert_eq!(enclosing_sphere(a, inner), a);
        assert_eq!(enclosing_sphere(inner, a), a);
    }

    #[test]
    fn degenerate_cameras_are_errors() {
        let p = Point3::new(0.0, 0.0, 0.0);
        assert!(Pinhole::with_vertical_fov(p, p, Vector3::z(), 40.0, 64, 48).is_err());
        assert!(
            Pinhole::with_vertical_fov(p, Point3::new(0.0, 0.0, 1.0), Vector3::z(), 40.0, 64, 48)
                .is_err()
        );
        assert!(
            Pinhole::with_vertical_fov(p, Point3::new(0.0, 1.0, 0.0), Vector3::z(), 0.0, 64, 48)
                .is_err()
        );
        assert!(
            Pinhole::with_vertical_fov(p, Point3::new(0.0, 1.0, 0.0), Vector3::z(), 40.0, 0, 48)
                .is_err()
        );
    }
}
