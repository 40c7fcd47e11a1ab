//! The video of a run: `climb.mp4`, H.264, one frame every `1 / outputs.video_fps` of
//! simulated time, each the sampled state at that time rendered off-screen with the
//! snapshots' overlays (the CoG and its path) and a time stamp, converted to raw YUV 4:2:0
//! and piped to an `ffmpeg` process found on the PATH (no temporary frame files). Rendering
//! (this thread, over the wall's background drawn once: `Renderer::render`), conversion (a
//! writer thread fed through a short queue) and encoding (ffmpeg, its own process) overlap. The file is written under a temporary name and renamed when ffmpeg succeeds.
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
    // One light for the whole video, so that every frame is drawn over one background.
    renderer.set_shadow_bounds(frames.shadow_bounds(&times));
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
    /// The sphere that holds the light's view of every frame at `times`.
    fn shadow_bounds(&self, times: &[f64]) -> Option<(nalgebra::Point3<f64>, f64)> {
        times
            .iter()
            .map(|t| {
                let state = &self.samples[sample_index(self.samples, *t)];
                frame_at(
                    self.scene,
                    &self.camera,
                    self.model,
                    state,
                    Default::default(),
                )
                .shadow_bounds()
            })
            .reduce(climb_render::enclosing_sphere)
    }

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
            // The writer hands back the frames it has written: no frame allocates.
            let memory = encoder.written.try_recv().unwrap_or_default();
            let mut img = renderer.render_into(&frame, memory)?;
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

/// An ffmpeg process encoding raw frames into a file: RGBA frames go through a short queue to
/// a writer thread that converts them to YUV 4:2:0 ([`rgba_to_yuv420`]) and feeds ffmpeg's
/// stdin, so the next frame renders while this one is converted and encoded; its stderr is
/// read while it runs so a full pipe never stalls it.
struct Encoder {
    child: std::process::Child,
    send: std::sync::mpsc::SyncSender<Vec<u8>>,
    /// The frames written, for the renderer to draw the next ones into.
    written: std::sync::mpsc::Receiver<Vec<u8>>,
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
        let (give_back, written) = std::sync::mpsc::channel::<Vec<u8>>();
        // Dropping stdin at the end tells ffmpeg to finish.
        let writer = std::thread::spawn(move || -> std::io::Result<()> {
            let mut stdin = stdin;
            let mut yuv = Vec::new();
            for frame in receive {
                rgba_to_yuv420(&frame, width, height, &mut yuv);
                stdin.write_all(&yuv)?;
                // The renderer may have stopped; then the frame is dropped here.
                let _ = give_back.send(frame);
            }
            stdin.flush()
        });
        Ok(Encoder {
            child,
            send,
            written,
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
            ..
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

/// The size of a `width` × `height` frame in 4:2:0, which needs even sizes: an odd width or
/// height gains a black column or row.
fn yuv420_size(width: u32, height: u32) -> (u32, u32) {
    (width.div_ceil(2) * 2, height.div_ceil(2) * 2)
}

/// Convert a `width` × `height` RGBA frame (sRGB bytes) into planar YUV 4:2:0 in `out` (the
/// Y plane, then U, then V, each row tight) at [`yuv420_size`]: ITU-R BT.601 in the limited
/// range (Y 16–235), each chroma sample the mean of its 2 × 2 pixels, as ffmpeg converts
/// RGBA for x264 by default (unlike ffmpeg's own conversion this one costs the encoder's
/// process no time; the frame's pixels beyond the image are black).
pub fn rgba_to_yuv420(rgba: &[u8], width: u32, height: u32, out: &mut Vec<u8>) {
    let (w, h) = (width as usize, height as usize);
    let (pw, ph) = yuv420_size(width, height);
    let (pw, ph) = (pw as usize, ph as usize);
    let (cw, ch) = (pw / 2, ph / 2);
    out.clear();
    out.resize(pw * ph + 2 * cw * ch, 0);
    let (y_plane, chroma) = out.split_at_mut(pw * ph);
    let (u_plane, v_plane) = chroma.split_at_mut(cw * ch);
    y_plane.fill(16);
    u_plane.fill(128);
    v_plane.fill(128);
    // BT.601 limited range, coefficients × 256 (the Y row sums to 220 = 219/255 · 256).
    // In 16 bits: 220 · 255 + 128 < 2¹⁶.
    let luma = |p: &[u8]| {
        (((66 * p[0] as u16 + 129 * p[1] as u16 + 25 * p[2] as u16 + 128) >> 8) + 16) as u8
    };
    // Chroma of a 2 × 2 block's channel sums (4 × the mean: shift by 2 more).
    let chroma = |r: i32, g: i32, b: i32| {
        (
            (((-38 * r - 74 * g + 112 * b + 512) >> 10) + 128) as u8,
            (((112 * r - 94 * g - 18 * b + 512) >> 10) + 128) as u8,
        )
    };
    let row = |y: usize| &rgba[4 * y * w..4 * (y + 1) * w];
    // Eight pixels at a time (fixed-size loops the compiler turns into vector code: a 640 ×
    // 480 frame converts in a fraction of a millisecond).
    for y in 0..h {
        let (src, dst) = (row(y), &mut y_plane[y * pw..y * pw + w]);
        let mut d = dst.chunks_exact_mut(8);
        let mut s = src.chunks_exact(32);
        for (d, s) in (&mut d).zip(&mut s) {
            for k in 0..8 {
                let (r, g, b) = (s[4 * k] as u16, s[4 * k + 1] as u16, s[4 * k + 2] as u16);
                d[k] = (((66 * r + 129 * g + 25 * b + 128) >> 8) + 16) as u8;
            }
        }
        for (d, s) in d
            .into_remainder()
            .iter_mut()
            .zip(s.remainder().chunks_exact(4))
        {
            *d = luma(s);
        }
    }
    for cy in 0..h.div_ceil(2) {
        let top = row(2 * cy);
        // A missing last row (odd height) is black.
        let bottom = (2 * cy + 1 < h).then(|| row(2 * cy + 1));
        let (u_row, v_row) = (
            &mut u_plane[cy * cw..(cy + 1) * cw],
            &mut v_plane[cy * cw..(cy + 1) * cw],
        );
        // Whole 2 × 2 blocks, four at a time, then what is left (with black beyond the image).
        let fast = match bottom {
            Some(bottom) => {
                let blocks = top
                    .chunks_exact(32)
                    .zip(bottom.chunks_exact(32))
                    .zip(u_row.chunks_exact_mut(4).zip(v_row.chunks_exact_mut(4)));
                let mut n = 0;
                for ((t, b), (u, v)) in blocks {
                    for k in 0..4 {
                        let s = |c: usize| {
                            t[8 * k + c] as i32
                                + t[8 * k + 4 + c] as i32
                                + b[8 * k + c] as i32
                                + b[8 * k + 4 + c] as i32
                        };
                        (u[k], v[k]) = chroma(s(0), s(1), s(2));
                    }
                    n += 4;
                }
                n
            }
            None => 0,
        };
        for cx in fast..w.div_ceil(2) {
            let mut sum = [0i32; 3];
            for x in [2 * cx, 2 * cx + 1].into_iter().filter(|&x| x < w) {
                for (k, s) in sum.iter_mut().enumerate() {
                    *s += top[4 * x + k] as i32 + bottom.map_or(0, |b| b[4 * x + k] as i32);
                }
            }
            (u_row[cx], v_row[cx]) = chroma(sum[0], sum[1], sum[2]);
        }
    }
}

/// ffmpeg's arguments before the output name: raw YUV 4:2:0 frames ([`rgba_to_yuv420`]) on
/// stdin, H.264 in MP4 out (yuv420p, which every player reads).
fn ffmpeg_args(width: u32, height: u32, fps: f64) -> Vec<String> {
    let mut a: Vec<String> = [
        "-hide_banner",
        "-loglevel",
        "error",
        "-f",
        "rawvideo",
        "-pix_fmt",
        "yuv420p",
        "-video_size",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let (w, h) = yuv420_size(width, height);
    a.push(format!("{w}x{h}"));
    a.extend([
        "-framerate".into(),
        format!("{fps}"),
        "-i".into(),
        "pipe:0".into(),
    ]);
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
        let size = |a: &[String]| a[a.iter().position(|x| x == "-video_size").unwrap() + 1].clone();
        assert_eq!(size(&ffmpeg_args(640, 480, 30.0)), "640x480");
        assert_eq!(size(&ffmpeg_args(641, 479, 30.0)), "642x480");
        let a = ffmpeg_args(640, 480, 25.0);
        let i = a.iter().position(|x| x == "-framerate").unwrap();
        assert_eq!(a[i + 1], "25");
    }

    #[test]
    fn rgba_converts_to_bt601_limited_range_yuv420() {
        // 3 × 1: white, red, blue; padded to 4 × 2 with black.
        let rgba = [255, 255, 255, 255, 255, 0, 0, 255, 0, 0, 255, 255];
        let mut out = Vec::new();
        rgba_to_yuv420(&rgba, 3, 1, &mut out);
        assert_eq!(out.len(), 4 * 2 + 2 * 2);
        let (y, u, v) = (&out[..8], &out[8..10], &out[10..12]);
        // BT.601's definition in the limited range, in floating point (R, G, B in 0–255).
        let reference = |[r, g, b]: [f64; 3]| {
            let k = 219.0 / 255.0;
            let c = 224.0 / 255.0;
            (
                16.0 + k * (0.299 * r + 0.587 * g + 0.114 * b),
                128.0 + c * (-0.168736 * r - 0.331264 * g + 0.5 * b),
                128.0 + c * (0.5 * r - 0.418688 * g - 0.081312 * b),
            )
        };
        // Within a level: the integer coefficients and rounding.
        let near = |got: u8, want: f64| (f64::from(got) - want).abs() <= 1.0;
        for (k, rgb) in [[255.0; 3], [255.0, 0.0, 0.0], [0.0, 0.0, 255.0]]
            .iter()
            .enumerate()
        {
            assert!(near(y[k], reference(*rgb).0), "Y of pixel {k}: {}", y[k]);
        }
        assert_eq!([y[3], y[4], y[5], y[6], y[7]], [16; 5]);
        // Each chroma sample is the mean of its 2 × 2 pixels, the padding black.
        let (_, u0, v0) = reference([127.5, 63.75, 63.75]);
        let (_, u1, v1) = reference([0.0, 0.0, 63.75]);
        assert!(
            near(u[0], u0) && near(v[0], v0),
            "chroma 0: {} {}",
            u[0],
            v[0]
        );
        assert!(
            near(u[1], u1) && near(v[1], v1),
            "chroma 1: {} {}",
            u[1],
            v[1]
        );
    }
}
