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
use crate::frames::{frame_at, overlays_at, sample_index};
use climb_model::Model;
use climb_render::{BackendPreference, Renderer, RendererOptions, TextOverlay};
use climb_scene::World;
use climb_sim::SimState;
use serde::{Deserialize, Serialize};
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
/// What [`write_video`] did, for `summary.json` and the CLI.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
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

/// Why the video could not be made.
#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    /// `ffmpeg` was found but could not be started.
    #[error("cannot start `{}`", ffmpeg.display())]
    Start {
        ffmpeg: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// ffmpeg started without its stdin or stderr pipe.
    #[error("ffmpeg's pipes did not open")]
    Pipes,
    /// ffmpeg ran but did not write the video; `said` is what it printed on stderr.
    #[error(
        "ffmpeg (`{}`) could not write `{}`: {failure}{}",
        ffmpeg.display(),
        path.display(),
        if said.trim().is_empty() { String::new() } else { format!("; it said: {}", said.trim()) }
    )]
    Ffmpeg {
        ffmpeg: PathBuf,
        path: PathBuf,
        failure: FfmpegFailure,
        said: String,
    },
}

/// How an ffmpeg run failed.
#[derive(Debug, thiserror::Error)]
pub enum FfmpegFailure {
    #[error("it exited with {0}")]
    Exit(std::process::ExitStatus),
    /// Waiting for it failed.
    #[error("{0}")]
    Wait(std::io::Error),
    #[error("writing frames to it: {0}")]
    Write(std::io::Error),
    #[error("the frame writer stopped")]
    WriterStopped,
    /// It closed its input before the last frame.
    #[error("it took {taken} of {of} frames")]
    Frames { taken: usize, of: usize },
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
    progress: &mut crate::Progress<'_>,
) -> Result<VideoReport, PipelineError> {
    let started = Instant::now();
    let fps = scene.outputs.video_fps;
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
    let mut report = VideoReport::unwritten(scene);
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
    let frames = VideoFrames {
        scene,
        model,
        samples,
        camera: crate::frames::scene_camera(scene)?,
    };
    let mut renderer = Renderer::new(&video_renderer_options())?;
    report.adapter = renderer.adapter().to_string();
    report.msaa = renderer.msaa_samples();

    let io = |source| PipelineError::Io {
        path: path.to_path_buf(),
        source,
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(io)?;
    }
    let tmp = path.with_file_name(format!(".{file}.tmp{}", std::process::id()));
    let (width, height) = (report.width_px, report.height_px);
    let encoder = Encoder::start(&ffmpeg, &tmp, width, height, fps)?;
    let rendered = frames.render(&mut renderer, &times, &encoder, cancel, progress);
    let (finished, said) = encoder.finish(rendered.is_err());
    let failed = |failure| {
        let _ = std::fs::remove_file(&tmp);
        VideoError::Ffmpeg {
            ffmpeg: ffmpeg.clone(),
            path: path.to_path_buf(),
            failure,
            said: said.clone(),
        }
    };
    let taken = match rendered {
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            return Err(e);
        }
        Ok(taken) => taken,
    };
    finished.map_err(failed)?;
    if taken != times.len() {
        let of = times.len();
        return Err(failed(FfmpegFailure::Frames { taken, of }).into());
    }
    std::fs::rename(&tmp, path).map_err(|source| {
        let _ = std::fs::remove_file(&tmp);
        io(source)
    })?;
    report.file = Some(file);
    report.frames = taken;
    report.wall_time_s = started.elapsed().as_secs_f64();
    report.frames_per_s = report.frames as f64 / report.wall_time_s.max(1e-9);
    report.s_per_sim_s = report.wall_time_s / duration.max(1e-9);
    Ok(report)
}

impl VideoReport {
    /// The report of a video of `scene` before anything is rendered.
    fn unwritten(scene: &World) -> VideoReport {
        VideoReport {
            file: None,
            skipped: None,
            frames: 0,
            fps: scene.outputs.video_fps,
            width_px: scene.camera.width_px,
            height_px: scene.camera.height_px,
            msaa: VIDEO_MSAA,
            shadows: VIDEO_SHADOWS,
            adapter: String::new(),
            wall_time_s: 0.0,
            frames_per_s: 0.0,
            s_per_sim_s: 0.0,
        }
    }
}

/// What the video's frames show: the run's sampled states in the scene, seen by its camera.
struct VideoFrames<'a> {
    scene: &'a World,
    model: &'a Model,
    samples: &'a [SimState],
    camera: climb_render::Pinhole,
}

impl VideoFrames<'_> {
    /// Render the frame at each of `times` (time-stamped) and queue it for the encoder, until
    /// the encoder closes its input. Returns the frames queued.
    fn render(
        &self,
        renderer: &mut Renderer,
        times: &[f64],
        encoder: &Encoder,
        cancel: Option<&climb_sim::CancelFlag>,
        progress: &mut crate::Progress<'_>,
    ) -> Result<usize, PipelineError> {
        let mut text = TextOverlay::new(self.scene.camera.height_px);
        let mut queued = 0;
        for (k, t) in times.iter().enumerate() {
            progress(crate::Stage::Video, k as f64, times.len() as f64);
            crate::output::check_cancel(cancel, *t)?;
            let i = sample_index(self.samples, *t);
            let state = &self.samples[i];
            let overlays = overlays_at(self.samples, i);
            let frame = frame_at(self.scene, &self.camera, self.model, state, overlays);
            let mut img = renderer.render(&frame)?;
            text.draw(&mut img, &climb_render::time_stamp(state.t_s));
            if encoder.send.send(img.into_raw()).is_err() {
                // The writer stopped: ffmpeg closed its input (its error says why).
                break;
            }
            queued += 1;
        }
        Ok(queued)
    }
}

/// An ffmpeg process encoding raw frames into a file: frames go through a short queue to a
/// writer thread feeding its stdin, so the next frame renders while ffmpeg encodes this one;
/// its stderr is read while it runs so a full pipe never stalls it.
struct Encoder {
    child: std::process::Child,
    send: std::sync::mpsc::SyncSender<Vec<u8>>,
    writer: std::thread::JoinHandle<std::io::Result<()>>,
    errors: std::thread::JoinHandle<String>,
}

impl Encoder {
    /// Start `ffmpeg` writing `out` from `width` × `height` RGBA frames at `fps`.
    fn start(
        ffmpeg: &Path,
        out: &Path,
        width: u32,
        height: u32,
        fps: f64,
    ) -> Result<Encoder, VideoError> {
        let mut child = Command::new(ffmpeg)
            .args(ffmpeg_args(width, height, fps))
            .arg(out)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|source| VideoError::Start {
                ffmpeg: ffmpeg.to_path_buf(),
                source,
            })?;
        let (Some(stdin), Some(mut stderr)) = (child.stdin.take(), child.stderr.take()) else {
            let _ = child.kill();
            return Err(VideoError::Pipes);
        };
        let errors = std::thread::spawn(move || {
            let mut s = String::new();
            let _ = stderr.read_to_string(&mut s);
            s
        });
        let (send, receive) = std::sync::mpsc::sync_channel::<Vec<u8>>(QUEUE_FRAMES);
        // Dropping stdin at the end tells ffmpeg to finish.
        let writer = std::thread::spawn(move || -> std::io::Result<()> {
            let mut stdin = stdin;
            for frame in receive {
                stdin.write_all(&frame)?;
            }
            stdin.flush()
        });
        Ok(Encoder {
            child,
            send,
            writer,
            errors,
        })
    }

    /// Close ffmpeg's input (killing it first when `kill`) and wait for it: whether it wrote
    /// the file, and what it printed.
    fn finish(self, kill: bool) -> (Result<(), FfmpegFailure>, String) {
        let Encoder {
            mut child,
            send,
            writer,
            errors,
        } = self;
        drop(send);
        let written = writer.join();
        if kill {
            let _ = child.kill();
        }
        let status = child.wait();
        let said = errors.join().unwrap_or_default();
        let result = match (status, written) {
            (Ok(s), _) if !s.success() => Err(FfmpegFailure::Exit(s)),
            (Err(e), _) => Err(FfmpegFailure::Wait(e)),
            (Ok(_), Ok(Ok(()))) => Ok(()),
            (Ok(_), Ok(Err(e))) => Err(FfmpegFailure::Write(e)),
            (Ok(_), Err(_)) => Err(FfmpegFailure::WriterStopped),
        };
        (result, said)
    }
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
