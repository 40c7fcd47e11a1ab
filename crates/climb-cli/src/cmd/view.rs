//! `climb view DIR [--open]`: how to watch a run that `climb run` wrote into DIR — the Rerun
//! recording `climb.rrd` (`rerun DIR/climb.rrd`, with the viewer of the SDK release the
//! recording was written by) and the video `climb.mp4` (any player). `--open` starts the Rerun
//! viewer on the recording when `rerun` is on the PATH. Exit 2 when DIR has neither file.

use anyhow::Context;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The Rerun release whose viewer reads the recordings this `climb` writes (the `re_sdk`
/// version climb-pipeline pins; a recording is read by the matching release).
pub const RERUN_VERSION: &str = "0.36.3";
/// The video's file name (climb-pipeline's `video::VIDEO_FILE`).
const VIDEO_FILE: &str = climb_pipeline::video::VIDEO_FILE;
/// The recording's file name (climb-pipeline's `rerun::RERUN_FILE`, which exists only in a
/// build with the `rerun` feature).
const RERUN_FILE: &str = "climb.rrd";

#[derive(clap::Args)]
pub struct Args {
    /// A folder `climb run` wrote (`--out DIR`).
    dir: PathBuf,
    /// Start the Rerun viewer on `DIR/climb.rrd` (needs `rerun` on the PATH:
    /// `pip install rerun-sdk==0.36.3`).
    #[arg(long)]
    open: bool,
}

/// An executable named `name` in one of the PATH's folders.
fn on_path(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join(name))
        .find(|p| is_executable(p))
}

fn is_executable(p: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    std::fs::metadata(p).is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
}

/// Size in MB, for the listing.
fn megabytes(p: &Path) -> f64 {
    std::fs::metadata(p).map_or(0.0, |m| m.len() as f64 / 1e6)
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let rrd = args.dir.join(RERUN_FILE);
    let mp4 = args.dir.join(VIDEO_FILE);
    let (has_rrd, has_mp4) = (rrd.is_file(), mp4.is_file());
    if !has_rrd && !has_mp4 {
        anyhow::bail!(
            "{}: neither {RERUN_FILE} nor {VIDEO_FILE} is there (write them with `climb run SCENE --out {} --rerun`)",
            args.dir.display(),
            args.dir.display()
        );
    }
    let viewer = on_path("rerun");
    if has_rrd {
        println!(
            "recording  {} ({:.1} MB): rerun {}",
            rrd.display(),
            megabytes(&rrd),
            rrd.display()
        );
        match &viewer {
            Some(v) => println!("           viewer: {}", v.display()),
            None => println!(
                "           no `rerun` on the PATH: pip install rerun-sdk=={RERUN_VERSION} (the viewer must match the recording's release)"
            ),
        }
    } else {
        println!(
            "recording  none (climb run … --rerun, or outputs.rerun = true, writes {RERUN_FILE})"
        );
    }
    if has_mp4 {
        println!(
            "video      {} ({:.1} MB): mpv {} (or ffplay, VLC, a browser)",
            mp4.display(),
            megabytes(&mp4),
            mp4.display()
        );
    } else {
        println!("video      none (needs ffmpeg on the PATH when climb run runs)");
    }
    if args.open {
        anyhow::ensure!(has_rrd, "--open: {} does not exist", rrd.display());
        let viewer = viewer.with_context(|| {
            format!("--open: no `rerun` on the PATH (pip install rerun-sdk=={RERUN_VERSION})")
        })?;
        // The viewer is a separate, long-lived GUI process: start it and return.
        std::process::Command::new(&viewer)
            .arg(&rrd)
            .spawn()
            .with_context(|| format!("starting `{} {}`", viewer.display(), rrd.display()))?;
        println!("started    {} {}", viewer.display(), rrd.display());
    }
    Ok(ExitCode::SUCCESS)
}
