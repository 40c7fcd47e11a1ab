//! Bounds on the work a scene or trajectory may ask for, and on the files read.
//!
//! Each limit has a name (used in error messages) and a default set here. A limit can be
//! raised deliberately for one run with the environment variable `CLIMB_LIMIT_<NAME>`
//! (upper case), e.g. `CLIMB_LIMIT_SIM_STEPS=5e7 climb run big.toml`. A value that does not
//! parse as a positive number is ignored (the default applies).

/// Largest scene file read, bytes (a scene is a few kB; 1 MiB holds ~20,000 holds).
pub const SCENE_FILE_BYTES: (&str, f64) = ("scene_file_bytes", 1024.0 * 1024.0);
/// Largest trajectory file read, bytes (the pegboard climb's JSON is ~1 MB).
pub const TRAJECTORY_FILE_BYTES: (&str, f64) = ("trajectory_file_bytes", 64.0 * 1024.0 * 1024.0);
/// Largest depth image file read, bytes (a Kinect v1 depth PNG is ~0.3 MB; the decoder's own
/// cap, 8192 px a side, is the real bound on memory).
pub const DEPTH_FILE_BYTES: (&str, f64) = ("depth_file_bytes", 256.0 * 1024.0 * 1024.0);
/// Largest board side, mm (the experiment's board is 910 mm; 20 m is a climbing-gym wall).
pub const WALL_SIDE_MM: (&str, f64) = ("wall_side_mm", 20_000.0);
/// Most ring holds on a wall (the pegboard has 34; the planner bench goes to 1,000).
pub const HOLDS: (&str, f64) = ("holds", 10_000.0);
/// Most points of the planner's scan grid O, (width / scan_step) × (height / scan_step)
/// (the pegboard at 10 mm: 8,281 points, 0.05 s of planning).
pub const SCAN_POINTS: (&str, f64) = ("scan_points", 1.0e6);
/// Most physics steps, duration_s / dt_s (the pegboard climb: 38,600 steps in 1.2 s).
pub const SIM_STEPS: (&str, f64) = ("sim_steps", 1.0e7);
/// Most solver substeps per step.
pub const SUBSTEPS: (&str, f64) = ("substeps", 64.0);
/// Smallest physics step, s (rapier works in f32: below ~10 µs steps lose precision).
pub const DT_MIN_S: (&str, f64) = ("dt_min_s", 1.0e-5);
/// Longest simulated duration, s (one hour; the pegboard climb lasts 38.6 s).
pub const DURATION_S: (&str, f64) = ("duration_s", 3600.0);
/// Most snapshot frames (explicit times plus periodic ones); each is a render.
pub const SNAPSHOTS: (&str, f64) = ("snapshots", 1000.0);
/// Most pixels a run's video renders, camera pixels × frames (the pegboard climb's: 640 × 480
/// × 2,465 frames = 7.6e8, 37 s of rendering here; the limit is about 8 minutes of it).
pub const VIDEO_PIXELS: (&str, f64) = ("video_pixels", 1.0e10);
/// Most rows of `trace.csv`, duration × rate (a row is ~2 kB: 1e6 rows ≈ 2 GB).
pub const TRACE_ROWS: (&str, f64) = ("trace_rows", 1.0e6);
/// Slowest servo no-load speed, rad/s (hobby servos: 3–12 rad/s; slower makes plans of
/// absurd length, 1e-9 rad/s gave a 9.4e10 s plan).
pub const NO_LOAD_SPEED_MIN_RAD_S: (&str, f64) = ("no_load_speed_min_rad_s", 0.1);
/// Longest planned limb move, s (the pegboard's moves are 2 s).
pub const MOVE_DURATION_S: (&str, f64) = ("move_duration_s", 600.0);
/// Latest trajectory waypoint or event, s (same bound as the simulated duration).
pub const TRAJECTORY_END_S: (&str, f64) = ("trajectory_end_s", 3600.0);
/// Largest joint setpoint magnitude in a trajectory, rad (16 turns: room for continuous
/// joints; 1e6 rad is a units mistake).
pub const SETPOINT_RAD: (&str, f64) = ("setpoint_rad", 100.0);
/// Largest distance of any position from the world origin, m (the initial root position,
/// camera points).
pub const POSITION_M: (&str, f64) = ("position_m", 1000.0);

/// The environment variable that raises limit `name`.
pub fn env_name(name: &str) -> String {
    format!("CLIMB_LIMIT_{}", name.to_ascii_uppercase())
}

/// The value of a limit: its default, or the positive number in `CLIMB_LIMIT_<NAME>`.
pub fn value(limit: (&str, f64)) -> f64 {
    std::env::var(env_name(limit.0))
        .ok()
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|v| v.is_finite() && *v > 0.0)
        .unwrap_or(limit.1)
}

/// "above the limit NAME = V (raise it with CLIMB_LIMIT_NAME)".
pub fn above(limit: (&str, f64)) -> String {
    format!(
        "above the limit {} = {} (raise it with {})",
        limit.0,
        crate::error::num(value(limit)),
        env_name(limit.0)
    )
}

/// "below the limit NAME = V (lower it with CLIMB_LIMIT_NAME)".
pub fn below(limit: (&str, f64)) -> String {
    format!(
        "below the limit {} = {} (lower it with {})",
        limit.0,
        crate::error::num(value(limit)),
        env_name(limit.0)
    )
}

/// Pixels a video of `duration_s` at `fps` renders with a `width_px` × `height_px` camera.
pub fn video_pixels(width_px: u32, height_px: u32, fps: f64, duration_s: f64) -> f64 {
    f64::from(width_px) * f64::from(height_px) * ((duration_s * fps).floor() + 1.0)
}
