//! The video of a run: `climb.mp4`, H.264, one frame every `1 / outputs.video_fps` of
//! simulated time, each the sampled state at that time rendered off-screen with the
//! snapshots' overlays (the CoG and its path) and a time stamp, piped as raw RGBA to an
//! `ffmpeg` process found on the PATH (no temporary frame files). Rendering (this thread)
//! and encoding (ffmpeg, its own process, fed by a writer thread through a short queue)
//! overlap. The file is written under a temporary name and renamed when ffmpeg succeeds.
//!
//! Plain values in: the scene, the model and the sampled states; [`write_video`] returns a
//! [`VideoReport`] for the summary, which says why no video was made when `ffmpeg` is missing.

use crate::PipelineError;
use climb_model::Model;
use climb_render::{BackendPreference, Renderer, RendererOptions, TextOverlay};
use climb_scene::World;
use climb_sim::SimState;
use serde::Serialize;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

/// The video's file name in the output folder.
pub const VIDEO_FILE: &str = "climb.mp4";

/// Multisampling of the video's frames. Set by the fps bench (`cargo bench -p climb-render
/// --bench fps`, see docs/rendering.md) so that a frame renders and encodes in well under
/// 1/30 s on the 2-core CI machine kind with Mesa's CPU rasterisers.
pub const VIDEO_MSAA: u32 = 1;
/// Shadows in the video's frames (see [`VIDEO_MSAA`] for what set it).
pub const VIDEO_SHADOWS: bool = true;
/// x264 speed preset: the fastest, so that the encoder takes a small share of the two cores.
pub const X264_PRESET: &str = "ultrafast";
/// x264 constant-rate factor (0 lossless … 51): 20 is visually clean for rendered frames.
pub const X264_CRF: u32 = 20;
/// Frames queued between the renderer and ffmpeg's stdin (each is width × height × 4 bytes).
const QUEUE_FRAMES: usize = 4;
/// Most CoG path points drawn on a frame: the same thinning as the snapshots' (`run`), so a
/// video frame and the snapshot at the same time show the same path.
pub const PATH_POINTS: usize = 200;

/// What [`write_video`] did, for `summary.json` and the CLI.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct VideoReport {
    /// The file written (relative to the output folder), or `None` when skipped.
    pub file: Option<String>,
    /// Why no video was written (ffmpeg missing), else `None`.
    pub skipped: Option<String>,
    pub frames: usize,
    pub fps: f64,
    pub width_px: u32,
    pub height_px: u32,
    pub msaa: u32,
    pub shadows: bool,
    /// The adapter that rendered the frames.
    pub adapter: String,
    /// Wall time of rendering and encoding the whole video, s.
    pub wall_time_s: f64,
    /// Frames rendered and encoded per wall-clock second.
    pub frames_per_s: f64,
    /// Wall seconds per simulated second (below 1: faster than the climb it shows).
    pub s_per_sim_s: f64,
}

/// The times of the video's frames for a run of `duration_s`: `k / fps` for every k with that
/// time at most the run's end, so `floor(duration · fps) + 1` frames starting at t = 0.
pub fn frame_times(duration_s: f64, fps: f64) -> Vec<f64> {
    if !(duration_s.is_finite() && fps.is_finite() && duration_s >= 0.0 && fps > 0.0) {
        return Vec::new();
    }
    // 1e-9: a duration that is a whole number of frames keeps its last frame despite rounding.
    let n = (duration_s * fps + 1e-9).floor() as usize + 1;
    (0..n).map(|k| k as f64 / fps).collect()
}

/// The sample a frame at `t_s` shows: the first at or after it (the snapshots' rule), or the
/// last one. `samples` must not be empty.
pub fn sample_index(samples: &[SimState], t_s: f64) -> usize {
    samples
        .partition_point(|s| s.t_s < t_s - 1e-9)
        .min(samples.len().saturating_sub(1))
}

/// The snapshots' overlays for sample `i`: the CoG and its path so far, thinned to at most
/// [`PATH_POINTS`] points.
pub fn overlays_at(samples: &[SimState], i: usize) -> climb_render::Overlays {
    climb_render::Overlays {
        cog_m: Some(samples[i].cog),
        cog_path_m: samples[..=i]
            .iter()
            .step_by((i / PATH_POINTS).max(1))
            .map(|s| s.cog)
            .collect(),
        ..Default::default()
    }
}

/// `ffmpeg` on the PATH, if any (an executable file named so in one of its folders).
pub fn find_ffmpeg() -> Option<PathBuf> {
    find_on_path("ffmpeg")
}

fn find_on_path(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(name))
        .find(|p| is_executable(p))
}

#[cfg(unix)]
fn is_executable(p: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    p.metadata()
        .is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
}

#[cfg(not(unix))]
fn is_executable(p: &Path) -> bool {
    p.is_file()
}

/// The renderer of the video's frames: [`VIDEO_MSAA`], [`VIDEO_SHADOWS`], any backend.
pub fn video_renderer_options() -> RendererOptions {
    RendererOptions {
        backend: BackendPreference::Auto,
        msaa_samples: VIDEO_MSAA,
        shadows: VIDEO_SHADOWS,
        ..Default::default()
    }
}

/// Render the video of `samples` (the run's sampled states) into `path` (`DIR/climb.mp4`).
/// Without `ffmpeg` on the PATH nothing is written and the report says so (not an error).
/// `progress(stage, done, total)` is called once a frame with stage `video`; once `cancel` is
/// set the video stops with `SimError::Interrupted` and nothing is written.
pub fn write_video(
    scene: &World,
    model: &Model,
    samples: &[SimState],
    path: &Path,
    cancel: Option<&climb_sim::CancelFlag>,
    progress: &mut dyn FnMut(&str, f64, f64),
) -> Result<VideoReport, PipelineError> {
    let started = Instant::now();
    let fps = scene.outputs.video_fps;
    let (width, height) = (scene.camera.width_px, scene.camera.height_px);
    let duration = samples.last().map_or(0.0, |s| s.t_s);
    let times = if samples.is_empty() {
        Vec::new()
    } else {
        frame_times(duration, fps)
    };
    let file = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| VIDEO_FILE.into());
    let mut report = VideoReport {
        file: None,
        skipped: None,
        frames: 0,
        fps,
        width_px: width,
        height_px: height,
        msaa: VIDEO_MSAA,
        shadows: VIDEO_SHADOWS,
        adapter: String::new(),
        wall_time_s: 0.0,
        frames_per_s: 0.0,
        s_per_sim_s: 0.0,
    };
    let Some(ffmpeg) = find_ffmpeg() else {
        report.skipped = Some(format!(
            "no video: `ffmpeg` is not on the PATH (install it, e.g. `apt-get install -y ffmpeg`, to get {file})"
        ));
        return Ok(report);
    };
    if times.is_empty() {
        report.skipped = Some("no video: the run has no samples".into());
        return Ok(report);
    }
    let camera =
        climb_render::scene_camera(&scene.camera).map_err(|source| PipelineError::Camera {
            path: scene.scene_path.clone(),
            source,
        })?;
    let mut renderer = Renderer::new(&video_renderer_options())?;
    report.adapter = renderer.adapter().to_string();
    report.msaa = renderer.msaa_samples();
    let mut text = TextOverlay::new(height);

    let io = |source| PipelineError::Io {
        path: path.to_path_buf(),
        source,
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io)?;
    }
    let tmp = path.with_file_name(format!(".{file}.tmp{}", std::process::id()));
    let mut child = Command::new(&ffmpeg)
        .args(ffmpeg_args(width, height, fps))
        .arg(&tmp)
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| PipelineError::Video(format!("cannot start `{}`: {e}", ffmpeg.display())))?;
    let (Some(stdin), Some(mut stderr)) = (child.stdin.take(), child.stderr.take()) else {
        let _ = child.kill();
        return Err(PipelineError::Video("ffmpeg's pipes did not open".into()));
    };
    // ffmpeg's messages, read while it runs so a full stderr pipe never stalls it.
    let errors = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stderr.read_to_string(&mut s);
        s
    });
    // The writer: frames from the queue into ffmpeg's stdin, so the next frame renders while
    // ffmpeg reads and encodes this one. Dropping stdin at the end tells ffmpeg to finish.
    let (send, receive) = std::sync::mpsc::sync_channel::<Vec<u8>>(QUEUE_FRAMES);
    let writer = std::thread::spawn(move || -> std::io::Result<()> {
        let mut stdin = stdin;
        for frame in receive {
            stdin.write_all(&frame)?;
        }
        stdin.flush()
    });

    let wall = climb_render::scene_wall(scene);
    let mut rendered: Result<(), PipelineError> = Ok(());
    for (k, t) in times.iter().enumerate() {
        progress("video", k as f64, times.len() as f64);
        if let Err(e) = crate::output::check_cancel(cancel, *t) {
            rendered = Err(e);
            break;
        }
        let i = sample_index(samples, *t);
        let state = &samples[i];
        let frame = climb_render::Frame {
            camera: camera.clone(),
            wall: Some(wall.clone()),
            robot: Some(climb_render::RobotView {
                model,
                world_from_link: &state.world_from_links,
            }),
            floor: true,
            overlays: overlays_at(samples, i),
        };
        let mut img = match renderer.render(&frame) {
            Ok(img) => img,
            Err(e) => {
                rendered = Err(e.into());
                break;
            }
        };
        text.draw(&mut img, &climb_render::time_stamp(state.t_s));
        if send.send(img.into_raw()).is_err() {
            // The writer stopped: ffmpeg closed its input (its error says why).
            break;
        }
        report.frames += 1;
    }
    drop(send);
    let written = writer.join();
    if rendered.is_err() {
        let _ = child.kill();
    }
    let status = child.wait();
    let messages = errors.join().unwrap_or_default();
    let fail = |why: String| {
        let _ = std::fs::remove_file(&tmp);
        PipelineError::Video(format!(
            "ffmpeg (`{}`) could not write `{}`: {why}{}",
            ffmpeg.display(),
            path.display(),
            if messages.trim().is_empty() {
                String::new()
            } else {
                format!("; it said: {}", messages.trim())
            }
        ))
    };
    if let Err(e) = rendered {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    match status {
        Ok(s) if s.success() => {}
        Ok(s) => return Err(fail(format!("it exited with {s}"))),
        Err(e) => return Err(fail(e.to_string())),
    }
    match written {
        Ok(Ok(())) => {}
        Ok(Err(e)) => return Err(fail(format!("writing frames to it: {e}"))),
        Err(_) => return Err(fail("the frame writer stopped".into())),
    }
    if report.frames != times.len() {
        return Err(fail(format!(
            "it took {} of {} frames",
            report.frames,
            times.len()
        )));
    }
    std::fs::rename(&tmp, path).map_err(|source| {
        let _ = std::fs::remove_file(&tmp);
        PipelineError::Io {
            path: path.to_path_buf(),
            source,
        }
    })?;
    report.file = Some(file);
    report.wall_time_s = started.elapsed().as_secs_f64();
    report.frames_per_s = report.frames as f64 / report.wall_time_s.max(1e-9);
    report.s_per_sim_s = report.wall_time_s / duration.max(1e-9);
    Ok(report)
}

/// ffmpeg's arguments before the output name: raw RGBA frames on stdin, H.264 in MP4 out
/// (yuv420p, which every player reads; an odd width or height is padded by one pixel, as
/// 4:2:0 needs even sizes).
fn ffmpeg_args(width: u32, height: u32, fps: f64) -> Vec<String> {
    let mut a: Vec<String> = [
        "-hide_banner",
        "-loglevel",
        "error",
        "-f",
        "rawvideo",
        "-pix_fmt",
        "rgba",
        "-video_size",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    a.push(format!("{width}x{height}"));
    a.extend([
        "-framerate".into(),
        format!("{fps}"),
        "-i".into(),
        "pipe:0".into(),
    ]);
    if width % 2 == 1 || height % 2 == 1 {
        a.extend(["-vf".into(), "pad=ceil(iw/2)*2:ceil(ih/2)*2".into()]);
    }
    a.extend(
        [
            "-c:v",
            "libx264",
            "-preset",
            X264_PRESET,
            "-crf",
            &X264_CRF.to_string(),
            "-pix_fmt",
            "yuv420p",
            "-movflags",
            "+faststart",
            "-f",
            "mp4",
            "-y",
        ]
        .iter()
        .map(|s| s.to_string()),
    );
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_times_cover_the_run_at_the_frame_rate() {
        let t = frame_times(38.6, 30.0);
        assert_eq!(t.len(), 1159);
        assert_eq!(t[0], 0.0);
        assert!((t[1158] - 38.6).abs() < 1e-9);
        assert_eq!(frame_times(1.0, 30.0).len(), 31);
        assert_eq!(frame_times(0.99, 30.0).len(), 30);
        assert!(frame_times(1.0, 0.0).is_empty());
        assert!(frame_times(f64::NAN, 30.0).is_empty());
    }

    #[test]
    fn odd_sizes_are_padded_for_yuv420() {
        assert!(!ffmpeg_args(640, 480, 30.0).iter().any(|a| a == "-vf"));
        assert!(ffmpeg_args(641, 480, 30.0).iter().any(|a| a == "-vf"));
        let a = ffmpeg_args(640, 480, 25.0);
        let i = a.iter().position(|x| x == "-framerate").unwrap();
        assert_eq!(a[i + 1], "25");
    }
}
