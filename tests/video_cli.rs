//! `climb run`'s video (`climb.mp4`) from the outside: `ffprobe` reads the expected frame
//! count, size and rate, and the first and last frames, decoded by `ffmpeg`, match the run's
//! snapshots at the same times (outside the time stamp) within a tolerance for H.264's loss.
//! Without `ffmpeg` the run still succeeds, says why there is no video and writes none.
//!
//! These tests need `ffmpeg` and `ffprobe` on the PATH: without them they are skipped, except
//! under CI (`CI=true`), where they fail.

use climb_render::image::{self, RgbaImage};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod support;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("climb-video-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn on_path(name: &str) -> bool {
    Command::new(name)
        .arg("-version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Whether `ffmpeg` and `ffprobe` are here; skip (false) without them, fail under CI.
fn have_ffmpeg(what: &str) -> bool {
    if on_path("ffmpeg") && on_path("ffprobe") {
        return true;
    }
    if support::strict() {
        panic!(
            "strict (CI or CLIMB_STRICT) and {what} needs ffmpeg and ffprobe on the PATH (apt-get install -y ffmpeg)"
        );
    }
    eprintln!("skipped {what}: ffmpeg or ffprobe is not on the PATH");
    false
}

/// Whether a failed run means "this machine has no graphics adapter" (skip, but not under CI).
fn no_adapter(out: &Output, what: &str) -> bool {
    let err = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() && err.contains("no graphics adapter found") {
        if support::strict() {
            panic!("strict (CI or CLIMB_STRICT) and {what} found no adapter: {err}");
        }
        eprintln!("skipped {what}: {err}");
        return true;
    }
    false
}

/// Simulated seconds of the test run, frame rate and image size: 3 s at 10 fps, 31 frames of
/// 320 × 240 (a short run keeps the test quick; the frame rule is the same at any rate).
const DURATION_S: f64 = 3.0;
const FPS: f64 = 10.0;
const WIDTH: u32 = 320;
const HEIGHT: u32 = 240;

/// The reach scene (one right-hand move, so the last frame differs from the first), with
/// snapshots at the first and the last frame's times, the video's rate and a small image.
fn video_scene() -> PathBuf {
    let root = repo();
    let text = std::fs::read_to_string(root.join("scenes/reach.toml")).unwrap();
    let scenes = root.join("scenes");
    let text = text
        .replace(
            "urdf = \"../urdf/khr3hv.urdf\"",
            &format!(
                "urdf = {:?}",
                root.join("urdf/khr3hv.urdf").to_str().unwrap()
            ),
        )
        .replace(
            "trajectory = \"reach.trajectory.json\"",
            &format!(
                "trajectory = {:?}",
                scenes.join("reach.trajectory.json").to_str().unwrap()
            ),
        )
        .replace(
            "[outputs]\n",
            &format!("[outputs]\nsnapshots_s = [0.0, {DURATION_S}]\nvideo_fps = {FPS}\n"),
        );
    let text = format!("{text}\n[camera]\nwidth_px = {WIDTH}\nheight_px = {HEIGHT}\n");
    let path = scratch("reach-video.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn climb_run(scene: &Path, out: &Path, extra: &[&str], path_env: Option<&str>) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_climb"));
    c.args([
        "run",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
    .args(["--duration", &DURATION_S.to_string()])
    .args(extra)
    .current_dir(repo());
    if let Some(p) = path_env {
        c.env("PATH", p);
    }
    c.output().expect("climb runs")
}

/// `ffprobe`'s decoded frame count, width, height and frame rate of the video stream.
fn probe(video: &Path) -> (usize, u32, u32, String) {
    let out = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-select_streams",
            "v:0",
            "-count_frames",
            "-show_entries",
            "stream=nb_read_frames,width,height,r_frame_rate",
            "-of",
            "json",
        ])
        .arg(video)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let s = &v["streams"][0];
    (
        s["nb_read_frames"].as_str().unwrap().parse().unwrap(),
        s["width"].as_u64().unwrap() as u32,
        s["height"].as_u64().unwrap() as u32,
        s["r_frame_rate"].as_str().unwrap().to_string(),
    )
}

/// Frame `n` (from 0) of the video, decoded to PNG by ffmpeg.
fn decode_frame(video: &Path, n: usize) -> RgbaImage {
    let png = video.with_file_name(format!("decoded-{n}.png"));
    let out = Command::new("ffmpeg")
        .args(["-v", "error", "-y", "-i"])
        .arg(video)
        .args(["-vf", &format!("select=eq(n\\,{n})"), "-frames:v", "1"])
        .arg(&png)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    image::open(&png).unwrap().into_rgba8()
}

/// How far a decoded frame may be from the snapshot at its time, outside the time stamp's box.
/// The video renders without MSAA (the snapshots with 4x) and x264 `ultrafast` at CRF 20 in
/// yuv420p blurs colour edges. Set by measurement (this scene at 320 × 240, Mesa lavapipe,
/// 15 Dec 2026): the right frames differ by a mean 1.9–2.1/255 per channel with 0.054–0.069 %
/// of the pixels beyond 64/255 (aliased edges of the rings and the CoG path); the last frame
/// against the snapshot 3 s earlier (the right hand moved) differs by 3.2/255 with 1.39 % of
/// the pixels beyond 64, which the fraction bound (0.3 %) rejects by a factor of four.
const MEAN_ABS_TOL: f64 = 2.8;
/// A pixel "differs" beyond this channel difference (0–255) …
const PIXEL_TOL: u8 = 64;
/// … and at most this fraction of the pixels may differ.
const MAX_DIFFERING: f64 = 0.003;

/// Mean absolute channel difference (RGB) and the fraction of pixels beyond [`PIXEL_TOL`],
/// skipping the pixels inside `mask`.
fn difference(a: &RgbaImage, b: &RgbaImage, mask: climb_render::PixelRect) -> (f64, f64) {
    assert_eq!(a.dimensions(), b.dimensions());
    let (mut sum, mut n, mut differing) = (0.0, 0usize, 0usize);
    for (x, y, pa) in a.enumerate_pixels() {
        if mask.contains(x, y) {
            continue;
        }
        let pb = b.get_pixel(x, y);
        let d: Vec<u8> = (0..3).map(|k| pa[k].abs_diff(pb[k])).collect();
        sum += d.iter().map(|&v| v as f64).sum::<f64>() / 3.0;
        differing += usize::from(d.iter().any(|&v| v > PIXEL_TOL));
        n += 1;
    }
    (sum / n as f64, differing as f64 / n as f64)
}

#[test]
fn video_has_the_frames_and_matches_the_snapshots() {
    if !have_ffmpeg("the video test") {
        return;
    }
    let scene = video_scene();
    let dir = scratch("run");
    let out = climb_run(&scene, &dir, &[], None);
    if no_adapter(&out, "`climb run`") {
        return;
    }
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let video = dir.join("climb.mp4");
    assert!(video.is_file(), "no climb.mp4: {err}");
    // No temporary file is left beside it.
    for e in std::fs::read_dir(&dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!name.contains(".tmp"), "left behind: {name}");
    }

    // floor(3 s · 10 fps) + 1 frames: t = 0, 0.1, …, 3.0 s.
    let frames = (DURATION_S * FPS).floor() as usize + 1;
    let (n, w, h, rate) = probe(&video);
    assert_eq!((n, w, h), (frames, WIDTH, HEIGHT), "ffprobe");
    assert_eq!(rate, "10/1");

    // The summary records the video and its cost.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["video"]["frames"].as_u64(), Some(frames as u64));
    assert_eq!(summary["video"]["file"].as_str(), Some("climb.mp4"));
    assert!(summary["video"]["s_per_sim_s"].as_f64().unwrap() > 0.0);

    // First and last frames against the snapshots at 0 and 3 s.
    let snaps: Vec<String> = summary["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    assert_eq!(snaps.len(), 2, "{snaps:?}");
    let mut text = climb_render::TextOverlay::new(HEIGHT);
    for (k, t, snap) in [(0, 0.0, &snaps[0]), (frames - 1, DURATION_S, &snaps[1])] {
        let decoded = decode_frame(&video, k);
        let snapshot = image::open(dir.join(snap)).unwrap().into_rgba8();
        let mask = text.rect(&climb_render::time_stamp(t), WIDTH, HEIGHT);
        let (mean, frac) = difference(&decoded, &snapshot, mask);
        eprintln!(
            "frame {k} (t = {t} s) vs {snap}: mean |Δ| {mean:.2}/255, {:.4} % beyond {PIXEL_TOL}",
            100.0 * frac
        );
        assert!(
            mean <= MEAN_ABS_TOL && frac <= MAX_DIFFERING,
            "frame {k} differs from {snap}: mean |Δ| {mean:.2} (tolerance {MEAN_ABS_TOL}), {:.3} % of pixels beyond {PIXEL_TOL} (tolerance {:.1} %)",
            100.0 * frac,
            100.0 * MAX_DIFFERING
        );
        // The time stamp is there: white text in the box.
        let white = (mask.y..mask.y + mask.height)
            .flat_map(|y| (mask.x..mask.x + mask.width).map(move |x| (x, y)))
            .filter(|&(x, y)| decoded.get_pixel(x, y)[0] > 150)
            .count();
        assert!(
            white > 20,
            "frame {k}: no time stamp ({white} white pixels)"
        );
    }
    // The tolerance sees time: the last frame against the first snapshot (3 s earlier, the
    // right hand moved) fails it.
    let last = decode_frame(&video, frames - 1);
    let first_snapshot = image::open(dir.join(&snaps[0])).unwrap().into_rgba8();
    let mask = text.rect(&climb_render::time_stamp(DURATION_S), WIDTH, HEIGHT);
    let (mean, frac) = difference(&last, &first_snapshot, mask);
    eprintln!(
        "last frame vs the first snapshot: mean |Δ| {mean:.2}/255, {:.4} % beyond {PIXEL_TOL}",
        100.0 * frac
    );
    assert!(
        mean > MEAN_ABS_TOL || frac > MAX_DIFFERING,
        "the tolerance cannot tell t = 0 from t = {DURATION_S} s (mean |Δ| {mean:.2}, {:.3} %)",
        100.0 * frac
    );
}

/// Without ffmpeg on the PATH the run succeeds, warns, and writes no video; `--no-video` writes
/// none either, silently.
#[test]
fn no_ffmpeg_or_no_video_means_no_video() {
    let scene = video_scene();
    let dir = scratch("no-ffmpeg");
    let out = climb_run(&scene, &dir, &["--no-frames"], Some("/nonexistent"));
    if no_adapter(&out, "`climb run`") {
        return;
    }
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("`ffmpeg` is not on the PATH"), "{err}");
    assert!(!dir.join("climb.mp4").exists());
    let summary = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    assert!(summary.contains("not on the PATH"), "{summary}");

    let dir = scratch("no-video");
    let out = climb_run(&scene, &dir, &["--no-frames", "--no-video"], None);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(!dir.join("climb.mp4").exists());
    assert!(!err.contains("ffmpeg"), "{err}");
}
