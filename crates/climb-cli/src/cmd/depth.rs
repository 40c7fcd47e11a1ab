//! `climb depth SCENE --out depth.png`: the simulated Kinect depth image of the scene's wall
//! (16-bit PNG, millimetres, 0 = no reading, mirrored left–right as the Kinect delivers it),
//! with `<stem>.json` beside it: the board's corner pixels, its side and the intrinsics.

use anyhow::Context;

use climb_render::{
    BackendPreference, Frame, KinectCamera, Overlays, Renderer, RendererOptions, RobotView,
};
use climb_scene::{SceneError, World};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// The scene file (TOML).
    scene: PathBuf,
    /// Output 16-bit PNG; the corner and intrinsics JSON goes beside it as `<stem>.json`.
    #[arg(long)]
    out: PathBuf,
    /// Graphics backend: auto (Vulkan, else GL), vulkan or gl.
    #[arg(long, default_value = "auto")]
    backend: BackendPreference,
    /// Write the image as an ideal camera sees it, not mirrored as the Kinect delivers it.
    #[arg(long)]
    no_mirror: bool,
    /// Include the robot in its initial stance (as `climb run` starts it); by default the
    /// wall is scanned empty, as before a climb (§6.3).
    #[arg(long)]
    with_robot: bool,
    /// Also write an 8-bit picture of the depth image (nearer is brighter) for people to look at.
    #[arg(long, value_name = "FILE.png")]
    preview: Option<PathBuf>,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    super::render::quiet_device_select();
    let world = World::from_file(&args.scene)?;
    let mut kinect = KinectCamera::from_scene(&world.camera).with_context(|| {
        format!(
            "{}: [camera] kinect_eye_m/kinect_target_m",
            args.scene.display()
        )
    })?;
    kinect.mirror_x = !args.no_mirror;
    let info = kinect.info(&world.wall).ok_or_else(|| {
        anyhow::anyhow!(
            "{}: [camera] the Kinect at {:?} has a board corner behind it; put `kinect_eye_m` on the climber's side (y < 0) looking at the wall",
            args.scene.display(),
            world.camera.kinect_eye_m
        )
    })?;
    let climber;
    let links;
    let robot = if args.with_robot {
        climber = climb_pipeline::load_robot(&world)?;
        let start = climb_robot::solve_start(&climber, &world.start_request(climber.model())?)
            .map_err(|e| SceneError::robot(&world.scene_path, e))?;
        links = climber
            .model()
            .link_poses(&start.world_from_root, &start.q)?;
        Some(RobotView {
            model: climber.model(),
            world_from_link: &links,
        })
    } else {
        None
    };
    let frame = Frame {
        camera: kinect.pinhole.clone(),
        wall: Some(climb_render::scene_wall(&world)),
        robot,
        floor: true,
        overlays: Overlays::default(),
    };
    let mut renderer = Renderer::new(&RendererOptions {
        backend: args.backend,
        ..Default::default()
    })?;
    eprintln!("adapter: {}", renderer.adapter());
    let img = renderer.depth_image(&frame, &kinect)?;
    let png = img.to_png_bytes();
    let stem = args
        .out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "depth".into());
    let json_path = args.out.with_file_name(format!("{stem}.json"));
    let json = serde_json::to_string_pretty(&info)? + "\n";
    super::write_atomic(&args.out, &png)?;
    super::write_atomic(&json_path, json.as_bytes())?;
    if let Some(p) = &args.preview {
        super::write_atomic(
            p,
            &climb_render::encode_png(&climb_render::depth_preview(&img))
                .context("encoding the preview")?,
        )?;
    }
    let seen = img.depth_mm.iter().filter(|&&d| d > 0).count();
    eprintln!(
        "wrote {} (640×480 mm, {} of {} pixels with a reading{}) and {}",
        args.out.display(),
        seen,
        img.depth_mm.len(),
        if kinect.mirror_x {
            ", mirrored as the Kinect delivers it"
        } else {
            ""
        },
        json_path.display()
    );
    Ok(ExitCode::SUCCESS)
}
