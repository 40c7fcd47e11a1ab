//! `climb render SCENE [--time T] --out FILE.png`: an off-screen frame of the scene at time T:
//! the simulator (`climb_pipeline::frames::scene_run_to`) is run to T and its last
//! trace sample drawn (at T = 0 the initial stance: the robot hung on `robot.start_holds`, or
//! at `robot.base_position_m`). The adapter used is printed on stderr.

use anyhow::Context;

use climb_render::{BackendPreference, Overlays, Renderer, RendererOptions};
use climb_scene::World;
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
    /// Draw the robot's centre of gravity and its path up to T.
    #[arg(long)]
    cog: bool,
    /// Draw the grip forces (the holds' pull on the robot) as arrows, 1 cm per newton.
    #[arg(long)]
    forces: bool,
}

/// Turn off Mesa's Vulkan device-selection layer (`NODEVICE_SELECT=1`) unless the user set
/// it: the layer picks the GPU that drives a display, which an off-screen renderer does not
/// need, and on a machine without a desktop session it prints `error: XDG_RUNTIME_DIR is
/// invalid or not set in the environment.` when it probes for Wayland.
pub fn quiet_device_select() {
    if std::env::var_os("NODEVICE_SELECT").is_none() {
        // SAFETY: called first thing in a subcommand, before this process starts any thread
        // (the renderer's and the simulator's come later), so nothing reads the environment
        // concurrently.
        unsafe { std::env::set_var("NODEVICE_SELECT", "1") };
    }
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    quiet_device_select();
    let world = World::from_file(&args.scene)?;
    // A trajectory names the limbs by the robot's names (or slots').
    let _names = world.description.limb_names().scope();
    if !(args.time.is_finite() && args.time >= 0.0) {
        anyhow::bail!(
            "`--time {}`: must be a time of zero or more seconds",
            args.time
        );
    }
    let robot = climb_pipeline::load_robot(&world)
        .with_context(|| format!("loading the robot of `{}`", args.scene.display()))?;
    let model = robot.model();
    // The state at T: the simulator run from the scene's start to T, replaying the scene's
    // trajectory (zero steps at T = 0: the initial stance). A planned climb is not planned here.
    let trajectory = world
        .trajectory_path
        .as_deref()
        .map(climb_scene::trajectory::Trajectory::from_file)
        .transpose()?;
    // Ctrl-C stops the simulation (exit 130).
    let cancel = Some(crate::interrupt::install());
    let out = climb_pipeline::frames::scene_run_to(
        &world,
        &robot,
        trajectory.as_ref(),
        args.time,
        cancel,
    )
    .with_context(|| {
        format!(
            "simulating `{}` to t = {} s",
            args.scene.display(),
            args.time
        )
    })?;
    let state = out.samples.last().expect("a run has its first sample");
    if out.summary.fell {
        eprintln!(
            "note: the robot fell at t = {:.3} s ({}); drawing it there",
            state.t_s,
            out.summary.fall_reason.as_deref().unwrap_or("fall")
        );
    }

    let mut cam = world.camera.clone();
    cam.width_px = args.width.unwrap_or(cam.width_px);
    cam.height_px = args.height.unwrap_or(cam.height_px);
    let camera = climb_render::scene_camera(&cam)
        .with_context(|| format!("{}: [camera]", args.scene.display()))?;
    let mut overlays = Overlays::default();
    if args.cog {
        overlays.cog_m = Some(state.cog);
        overlays.cog_path_m = out.samples.iter().map(|s| s.cog).collect();
    }
    if args.forces {
        overlays.grip_forces = climb_pipeline::frames::grip_forces(&world, state);
    }
    let frame = climb_pipeline::frame_at(&world, &camera, model, state, overlays);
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
        "wrote {} ({}×{}, t = {:.3} s)",
        args.out.display(),
        img.width(),
        img.height(),
        state.t_s
    );
    Ok(ExitCode::SUCCESS)
}
