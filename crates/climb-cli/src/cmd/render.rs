//! `climb render SCENE [--time T] --out FILE.png`: an off-screen frame of the scene (the
//! robot's initial pose at T = 0), with the adapter used printed on stderr.

use anyhow::Context;
use climb_model::{LoadOptions, Model};
use climb_render::{BackendPreference, Frame, Overlays, Renderer, RendererOptions, RobotView};
use climb_scene::Scene;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// The scene file (TOML).
    scene: PathBuf,
    /// Simulated time to show, s (0 = the initial pose).
    #[arg(long, default_value_t = 0.0)]
    time: f64,
    /// Output PNG.
    #[arg(long)]
    out: PathBuf,
    /// Graphics backend: auto (Vulkan, else GL), vulkan or gl.
    #[arg(long, default_value = "auto")]
    backend: BackendPreference,
    /// Image width and height, pixels (default: the scene's `camera.width_px`/`height_px`).
    #[arg(long)]
    width: Option<u32>,
    #[arg(long)]
    height: Option<u32>,
    /// Multisample anti-aliasing samples: 1 (off) or 4 (other values fall back to 1).
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(1..=4))]
    msaa: u32,
    /// Turn shadows off.
    #[arg(long)]
    no_shadows: bool,
    /// Draw the robot's centre of gravity.
    #[arg(long)]
    cog: bool,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let scene = Scene::from_file(&args.scene)?;
    if !(args.time.is_finite() && args.time >= 0.0) {
        anyhow::bail!(
            "`--time {}`: must be a time of zero or more seconds",
            args.time
        );
    }
    if args.time > 0.0 {
        anyhow::bail!(
            "`--time {}`: rendering a time after the start needs the simulator's states, which `climb render` does not run yet; use `--time 0` (the initial pose)",
            args.time
        );
    }
    let model = Model::from_urdf_file(scene.urdf_path(), &LoadOptions::from_env())
        .with_context(|| format!("loading the robot of `{}`", args.scene.display()))?;
    let pose = climb_render::initial_pose(&scene, &model)?;
    let links = model.link_poses(&pose.world_from_root, &pose.q)?;

    let mut cam = scene.camera.clone();
    cam.width_px = args.width.unwrap_or(cam.width_px);
    cam.height_px = args.height.unwrap_or(cam.height_px);
    let camera = climb_render::scene_camera(&cam)
        .with_context(|| format!("{}: [camera]", args.scene.display()))?;
    let mut overlays = Overlays::default();
    if args.cog {
        overlays.cog_m = Some(model.center_of_mass_from_poses(&links)?);
    }
    let frame = Frame {
        camera,
        wall: Some(climb_render::scene_wall(&scene)),
        robot: Some(RobotView {
            model: &model,
            world_from_link: &links,
        }),
        floor: true,
        overlays,
    };
    let mut renderer = Renderer::new(&RendererOptions {
        backend: args.backend,
        msaa_samples: args.msaa,
        shadows: !args.no_shadows,
        ..Default::default()
    })?;
    eprintln!(
        "adapter: {} (MSAA {}×)",
        renderer.adapter(),
        renderer.msaa_samples()
    );
    let img = renderer.render(&frame)?;
    let png = climb_render::encode_png(&img).context("encoding the PNG")?;
    super::write_atomic(&args.out, &png)?;
    eprintln!(
        "wrote {} ({}×{}, t = {} s)",
        args.out.display(),
        img.width(),
        img.height(),
        args.time
    );
    Ok(ExitCode::SUCCESS)
}
