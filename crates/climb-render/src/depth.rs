//! The simulated Kinect (v1) depth camera: 640 × 480, 57° × 43° field of view, depth in
//! millimetres along the optical axis (the distance to the camera's XOY plane, §6.3.1) as
//! 16-bit integers, 0 for no reading, readings only from 0.8 m to 4.0 m (REFERENCE.md).
//!
//! Orientation. The Kinect delivers its depth map mirrored left–right, which is why the
//! dissertation flips it with X_new = 640 − X (eq. 6.1). With `mirror_x` (the default) the
//! image written here is the mirrored one, as delivered: file column i shows what an ideal
//! pinhole camera sees at column 639 − i. In the continuous pixel coordinates of
//! [`crate::camera`] (pixel centres at i + 0.5) the mirror is exactly u_file = 640 − u, so
//! eq. 6.1 applied to a file coordinate gives the unmirrored one.

use nalgebra::{Point3, Vector3};
use serde::Serialize;

use crate::camera::{CameraError, Intrinsics, Pinhole};

/// Kinect v1 image size.
pub const KINECT_WIDTH_PX: u32 = 640;
pub const KINECT_HEIGHT_PX: u32 = 480;
/// Kinect v1 field of view, degrees.
pub const KINECT_FOV_X_DEG: f64 = 57.0;
pub const KINECT_FOV_Y_DEG: f64 = 43.0;
/// Kinect v1 working range, mm: nearer or farther surfaces read 0.
pub const KINECT_MIN_MM: f64 = 800.0;
pub const KINECT_MAX_MM: f64 = 4000.0;

/// A Kinect placed in the world.
#[derive(Debug, Clone, PartialEq)]
pub struct KinectCamera {
    pub pinhole: Pinhole,
    /// Write the image mirrored left–right, as the Kinect delivers it.
    pub mirror_x: bool,
}

pub use climb_scene::depth::{Corners, DepthImage};

/// An 8-bit picture of a depth image for people: nearer is brighter over the readings' own
/// range (the nearest reading white, the farthest dark grey), no reading black.
pub fn depth_preview(img: &DepthImage) -> image::RgbaImage {
    let seen = img.depth_mm.iter().copied().filter(|&d| d > 0);
    let (lo, hi) = seen
        .clone()
        .fold((u16::MAX, 0), |(a, b), d| (a.min(d), b.max(d)));
    let span = (hi.saturating_sub(lo)).max(1) as f64;
    image::RgbaImage::from_fn(img.width, img.height, |i, j| {
        let d = img.at(i, j);
        if d == 0 {
            return image::Rgba([0, 0, 0, 255]);
        }
        // A square root spreads the few centimetres of the rings over more grey levels.
        let v = (255.0 - 200.0 * ((d - lo) as f64 / span).sqrt()) as u8;
        image::Rgba([v, v, v, 255])
    })
}

/// What `climb depth` writes beside the image (`depth.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DepthInfo {
    pub width_px: u32,
    pub height_px: u32,
    /// Whether the image is mirrored left–right as the Kinect delivers it (eq. 6.1 undoes it).
    pub mirrored_x: bool,
    /// Pixel coordinate convention of `corners_px` and the intrinsics.
    pub pixel_convention: &'static str,
    pub fov_deg: [f64; 2],
    /// Intrinsics of the unmirrored image: u = fx·x/z + cx, v = fy·y/z + cy (camera x right,
    /// y down, z forward); in the file, u_file = width − u when `mirrored_x`.
    pub intrinsics: Intrinsics,
    pub depth_unit: &'static str,
    pub range_mm: [f64; 2],
    pub corners_px: Corners,
    /// Board side a of eq. 6.2 (the width AB), mm.
    pub side_mm: f64,
    pub width_mm: f64,
    pub height_mm: f64,
    /// The Kinect's pose, m (world).
    pub eye_m: [f64; 3],
    pub target_m: [f64; 3],
}

impl KinectCamera {
    /// A Kinect v1 at `eye_m` looking at `target_m`, world z up in the image.
    pub fn new(eye_m: Point3<f64>, target_m: Point3<f64>) -> Result<KinectCamera, CameraError> {
        Ok(KinectCamera {
            pinhole: Pinhole::with_fov(
                eye_m,
                target_m,
                Vector3::z(),
                KINECT_FOV_X_DEG,
                KINECT_FOV_Y_DEG,
                KINECT_WIDTH_PX,
                KINECT_HEIGHT_PX,
            )?,
            mirror_x: true,
        })
    }

    /// The scene's Kinect (`camera.kinect_eye_m`, `camera.kinect_target_m`).
    pub fn from_scene(camera: &climb_scene::Camera) -> Result<KinectCamera, CameraError> {
        KinectCamera::new(
            Point3::from(camera.kinect_eye_m),
            Point3::from(camera.kinect_target_m),
        )
    }

    /// File pixel coordinates (continuous) of a world point, or `None` behind the camera.
    pub fn project_file(&self, p: &Point3<f64>) -> Option<[f64; 2]> {
        let (u, v, _) = self.pinhole.project(p)?;
        Some([
            if self.mirror_x {
                self.pinhole.width_px as f64 - u
            } else {
                u
            },
            v,
        ])
    }

    /// The world ray through the centre of file pixel (i, j).
    pub fn pixel_ray(&self, i: u32, j: u32) -> (Point3<f64>, Vector3<f64>) {
        let col = if self.mirror_x {
            self.pinhole.width_px - 1 - i
        } else {
            i
        };
        self.pinhole.ray(col as f64 + 0.5, j as f64 + 0.5)
    }

    /// Millimetre reading of a distance along the optical axis (m): rounded, 0 outside the
    /// Kinect's range or for no surface.
    pub fn reading_mm(z_m: f64) -> u16 {
        let mm = (z_m * 1000.0).round();
        if z_m > 0.0 && (KINECT_MIN_MM..=KINECT_MAX_MM).contains(&mm) {
            mm as u16
        } else {
            0
        }
    }

    /// Turn the GPU's per-pixel distances (m, unmirrored, 0 = nothing) into the image.
    pub fn depth_image_from_range(&self, range_m: &[f32]) -> DepthImage {
        let (w, h) = (self.pinhole.width_px, self.pinhole.height_px);
        let mut mm = vec![0u16; (w * h) as usize];
        for j in 0..h {
            for i in 0..w {
                let src = if self.mirror_x { w - 1 - i } else { i };
                mm[(j * w + i) as usize] =
                    KinectCamera::reading_mm(range_m[(j * w + src) as usize] as f64);
            }
        }
        DepthImage {
            width: w,
            height: h,
            depth_mm: mm,
        }
    }

    /// The board's corners in file pixels: A top-left as the climber sees it (world x = 0,
    /// top edge), B top-right, C bottom-left, D bottom-right, on the face (y = 0 when vertical).
    pub fn board_corners(&self, wall: &climb_scene::WallGeometry) -> Option<Corners> {
        if !wall.is_vertical() {
            let (w, h) = (wall.width_m * 1000.0, wall.height_m * 1000.0);
            let p = |x: f64, y: f64| self.project_file(&wall.face_point([x, y]));
            return Some(Corners {
                a: p(0.0, 0.0)?,
                b: p(w, 0.0)?,
                c: p(0.0, h)?,
                d: p(w, h)?,
            });
        }
        let (x0, z0, w, h) = crate::frame::board_rect_m(wall);
        let p = |x: f64, z: f64| self.project_file(&Point3::new(x, 0.0, z));
        Some(Corners {
            a: p(x0, z0 + h)?,
            b: p(x0 + w, z0 + h)?,
            c: p(x0, z0)?,
            d: p(x0 + w, z0)?,
        })
    }

    /// The metadata written beside a depth image of `wall`.
    pub fn info(&self, wall: &climb_scene::WallGeometry) -> Option<DepthInfo> {
        Some(DepthInfo {
            width_px: self.pinhole.width_px,
            height_px: self.pinhole.height_px,
            mirrored_x: self.mirror_x,
            pixel_convention: "continuous: (0,0) is the top-left corner of the top-left pixel; pixel (i,j), 0-based, has its centre at (i+0.5, j+0.5)",
            fov_deg: [KINECT_FOV_X_DEG, KINECT_FOV_Y_DEG],
            intrinsics: self.pinhole.intrinsics,
            depth_unit: "mm",
            range_mm: [KINECT_MIN_MM, KINECT_MAX_MM],
            corners_px: self.board_corners(wall)?,
            side_mm: wall.width_m * 1000.0,
            width_mm: wall.width_m * 1000.0,
            height_mm: wall.height_m * 1000.0,
            eye_m: self.pinhole.eye_m.coords.into(),
            target_m: self.pinhole.target_m.coords.into(),
        })
    }
}
