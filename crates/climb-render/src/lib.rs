//! Off-screen wgpu frames of the climb and a simulated Kinect depth camera: the only crate of
//! the workspace that uses wgpu.
//!
//! Plain data in, images out: a [`Frame`] names the camera, the wall, the robot's link poses
//! and optional overlays; [`Renderer::render`] returns an RGBA image and
//! [`Renderer::depth_image`] a 16-bit Kinect depth image. Adapter choice: Vulkan where present
//! (a GPU, or Mesa lavapipe on a CPU), else OpenGL through EGL (Mesa llvmpipe).
//!
//! World frame as in `climb_scene`: Z up, the wall's face is y = 0, the robot on the y < 0 side.

pub mod camera;
pub mod depth;
pub mod frame;
pub mod geometry;
mod gpu;
pub mod pose;
pub mod raycast;
pub mod snapshot;
pub mod text;

pub use camera::{CameraError, Intrinsics, Pinhole, enclosing_sphere};
pub use depth::{Corners, DepthImage, DepthInfo, KinectCamera, depth_preview};
pub use frame::{Frame, GripForce, Overlays, RobotView, WallView};
pub use gpu::{AdapterSummary, BackendPreference, Renderer, RendererOptions};
pub use pose::{RobotPose, initial_pose};
pub use text::{PixelRect, TextOverlay, time_stamp};

use std::path::PathBuf;

/// Why a frame could not be rendered.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error(
        "no graphics adapter found ({tried}); install Mesa's Vulkan CPU driver (apt-get install mesa-vulkan-drivers) or EGL with llvmpipe (libegl1 libgl1-mesa-dri)"
    )]
    NoAdapter { tried: String },
    #[error("cannot open a device on {adapter}: {message}")]
    Device { adapter: String, message: String },
    #[error(transparent)]
    Model(#[from] climb_model::ModelError),
    #[error(transparent)]
    Camera(#[from] CameraError),
    #[error("{}: {message}", path.display())]
    Scene { path: PathBuf, message: String },
    #[error(
        "image size {width}x{height} exceeds this adapter's largest texture, {max} pixels a side"
    )]
    TooLarge { width: u32, height: u32, max: u32 },
    /// Validation failed while the renderer set up its pipelines and buffers.
    #[error("the graphics driver rejected the work: setting up on {adapter}")]
    Setup {
        adapter: String,
        #[source]
        source: wgpu::Error,
    },
    /// Validation failed on a frame's commands.
    #[error("the graphics driver rejected the work")]
    Gpu(#[source] wgpu::Error),
    /// Waiting for the frame's commands failed.
    #[error("cannot read the rendered image back")]
    Poll(#[source] wgpu::PollError),
    /// The readback buffer could not be mapped.
    #[error("cannot read the rendered image back")]
    Map(#[source] wgpu::BufferAsyncError),
    /// The mapping's callback was dropped before it reported.
    #[error("cannot read the rendered image back")]
    MapLost(#[source] std::sync::mpsc::RecvError),
    /// The mapped range could not be read.
    #[error("cannot read the rendered image back")]
    MappedRange(#[source] wgpu::MapRangeError),
    /// The read-back bytes do not make an image of the frame's size.
    #[error("cannot read the rendered image back: image size mismatch")]
    ImageSize,
}

/// The render camera of a scene (`[camera]`: eye, target, up, vertical field of view, size).
pub fn scene_camera(camera: &climb_scene::Camera) -> Result<Pinhole, CameraError> {
    Pinhole::with_vertical_fov(
        nalgebra::Point3::from(camera.eye_m),
        nalgebra::Point3::from(camera.target_m),
        nalgebra::Vector3::from(camera.up),
        camera.fov_deg,
        camera.width_px,
        camera.height_px,
    )
}

/// The wall of a world with its rings placed.
pub fn scene_wall(world: &climb_scene::World) -> WallView {
    use climb_scene::HoldKind;
    let of = |kind: HoldKind| world.holds.all().iter().filter(move |h| h.kind == kind);
    let w = &world.wall;
    WallView {
        wall: world.wall,
        rings_m: of(HoldKind::Ring).map(|h| h.world_m).collect(),
        pegs_m: of(HoldKind::Peg)
            .map(|h| (w.face_point(h.wall_mm), w.face_of(h.wall_mm).normal))
            .collect(),
        jugs_m: of(HoldKind::Jug).map(|h| w.jug_centre(h)).collect(),
    }
}

/// PNG bytes of an RGBA image.
pub fn encode_png(img: &image::RgbaImage) -> Result<Vec<u8>, image::ImageError> {
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)?;
    Ok(out.into_inner())
}
/// The `image` crate this one renders into, for callers that compare or save images.
pub use image;
