//! `climb detect DEPTH.png (--corners "xA,yA;xB,yB;xC,yC;xD,yD" | --corners-file F.json)
//! --side-mm 910 --out holds.toml`: find the ring holds in a Kinect depth image (§6.3) and
//! write them as `[[wall.holds]]` entries, numbered by distance from the top-left corner.

use anyhow::Context;
use climb_plan::detect::{self, DepthImage, DetectOptions, Method};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// Depth image: 16-bit grayscale PNG, millimetres, 0 = no reading.
    depth: PathBuf,
    /// Wall corner pixels A (top-left as the climber sees it), B (top-right), C (bottom-left),
    /// D (bottom-right): "xA,yA;xB,yB;xC,yC;xD,yD".
    #[arg(long, conflicts_with = "corners_file")]
    corners: Option<String>,
    /// JSON with `corners_px: {"A": [x, y], "B": …, "C": …, "D": …}` (and optionally
    /// `side_mm`). Default: `<depth stem>.json` (as `climb depth` writes it) or
    /// `<depth stem>.corners.json` beside the image, when present.
    #[arg(long)]
    corners_file: Option<PathBuf>,
    /// Wall side length a, mm (eq. 6.2); default from the corners file, else 910.
    #[arg(long)]
    side_mm: Option<f64>,
    /// Detection method: `components` (default) or `cells` (the dissertation's 11 × 11 cells).
    #[arg(long, default_value = "components", value_parser = ["components", "cells"])]
    method: String,
    /// Round the positions to this hole pitch, mm (so that a scene accepts them).
    #[arg(long)]
    snap_mm: Option<f64>,
    /// Output TOML (`[[wall.holds]]` entries); without it, print them.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the detection as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let img = DepthImage::from_png(&args.depth)?;
    // `climb depth` writes `<stem>.json` beside the image; `<stem>.corners.json` is also read.
    let stem = args
        .depth
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let candidates = [
        args.depth.with_file_name(format!("{stem}.json")),
        args.depth.with_file_name(format!("{stem}.corners.json")),
    ];
    let default_file = candidates
        .iter()
        .find(|p| p.exists())
        .unwrap_or(&candidates[0])
        .clone();
    let (corners, file_side) = match (&args.corners, &args.corners_file) {
        (Some(s), _) => (detect::parse_corners(s)?, None),
        (None, Some(f)) => detect::corners_from_json_file(f)?,
        (None, None) if default_file.exists() => detect::corners_from_json_file(&default_file)?,
        (None, None) => anyhow::bail!(
            "no wall corners: give --corners \"xA,yA;xB,yB;xC,yC;xD,yD\" or --corners-file (looked for `{}`)",
            default_file.display()
        ),
    };
    let side = args.side_mm.or(file_side).unwrap_or(910.0);
    let mut opt = DetectOptions::new(side);
    opt.method = if args.method == "cells" {
        Method::Cells
    } else {
        Method::Components
    };
    opt.snap_pitch_mm = args.snap_mm;
    let d = detect::detect(&img, &corners, &opt)
        .with_context(|| format!("detecting holds in `{}`", args.depth.display()))?;
    let toml = detect::holds_toml(&d, &args.depth.display().to_string());
    if args.json {
        println!("{}", serde_json::to_string_pretty(&d)?);
    } else {
        println!(
            "detect     {} ({}×{}), wall at {:.0} mm, {} of {} wall pixels nearer than the wall",
            args.depth.display(),
            img.width,
            img.height,
            d.wall_depth_mm,
            d.hold_pixels,
            d.wall_pixels
        );
        for h in &d.holds {
            println!(
                "  {:<5} x = {:>6.1} mm  y = {:>6.1} mm  (pixel {:.1}, {:.1}; {} px)",
                h.id, h.x_mm, h.y_mm, h.pixel[0], h.pixel[1], h.pixels
            );
        }
        println!("{} holds", d.holds.len());
    }
    if let Some(out) = &args.out {
        crate::cmd::write_atomic(out, toml.as_bytes())?;
    }
    Ok(ExitCode::SUCCESS)
}
