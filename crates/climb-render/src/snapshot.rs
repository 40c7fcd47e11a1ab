//! Reference-image comparison for tests (the wgpu examples' scheme): a failing comparison
//! writes `<name>-actual.png` and `<name>-difference.png` beside the reference; references
//! are written only when `UPDATE_GOLDEN=1` is set.

use image::{Rgba, RgbaImage};
use std::path::{Path, PathBuf};

/// How different an image may be from its reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// A pixel differs when any channel differs by more than this (0–255).
    pub channel: u8,
    /// The fraction of pixels that may differ.
    pub max_fraction: f64,
}

/// The outcome of a comparison, for the failure message.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    pub differing: usize,
    pub total: usize,
    pub max_channel_diff: u8,
}

fn sibling(reference: &Path, suffix: &str) -> PathBuf {
    let stem = reference
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    reference.with_file_name(format!("{stem}-{suffix}.png"))
}

/// Count the pixels of `a` that differ from `b` beyond `channel`.
pub fn compare(a: &RgbaImage, b: &RgbaImage, channel: u8) -> Comparison {
    let mut differing = 0;
    let mut max = 0u8;
    for (pa, pb) in a.pixels().zip(b.pixels()) {
        let d = (0..4).map(|k| pa[k].abs_diff(pb[k])).max().unwrap_or(0);
        max = max.max(d);
        if d > channel {
            differing += 1;
        }
    }
    Comparison {
        differing,
        total: (a.width() * a.height()) as usize,
        max_channel_diff: max,
    }
}

/// Check `actual` against the PNG at `reference` (see the module docs).
pub fn check(reference: &Path, actual: &RgbaImage, tol: Tolerance) -> Result<(), String> {
    let bless = std::env::var("UPDATE_GOLDEN").is_ok_and(|v| v == "1");
    check_or_bless(reference, actual, tol, bless)
}

/// [`check`], or with `bless` write `actual` as the new reference.
pub fn check_or_bless(
    reference: &Path,
    actual: &RgbaImage,
    tol: Tolerance,
    bless: bool,
) -> Result<(), String> {
    let write = |p: &Path, img: &RgbaImage| {
        img.save(p)
            .map_err(|e| format!("cannot write `{}`: {e}", p.display()))
    };
    if bless {
        if let Some(dir) = reference.parent() {
            std::fs::create_dir_all(dir).map_err(|e| e.to_string())?;
        }
        return write(reference, actual);
    }
    let expected = match image::open(reference) {
        Ok(img) => img.into_rgba8(),
        Err(e) => {
            let out = sibling(reference, "actual");
            write(&out, actual)?;
            return Err(format!(
                "cannot read reference `{}` ({e}); the actual image is in `{}`; bless it with UPDATE_GOLDEN=1",
                reference.display(),
                out.display()
            ));
        }
    };
    if expected.dimensions() != actual.dimensions() {
        let out = sibling(reference, "actual");
        write(&out, actual)?;
        return Err(format!(
            "`{}` is {:?} but the render is {:?}",
            reference.display(),
            expected.dimensions(),
            actual.dimensions()
        ));
    }
    let c = compare(actual, &expected, tol.channel);
    let fraction = c.differing as f64 / c.total as f64;
    if fraction <= tol.max_fraction {
        return Ok(());
    }
    // Difference image: grey where within the tolerance, red where beyond, brightness ∝ diff.
    let mut diff = RgbaImage::new(actual.width(), actual.height());
    for (x, y, p) in diff.enumerate_pixels_mut() {
        let (pa, pb) = (actual.get_pixel(x, y), expected.get_pixel(x, y));
        let d = (0..4).map(|k| pa[k].abs_diff(pb[k])).max().unwrap_or(0);
        let v = d.saturating_mul(4);
        *p = if d > tol.channel {
            Rgba([255, v / 2, v / 2, 255])
        } else {
            Rgba([v, v, v, 255])
        };
    }
    let (out_a, out_d) = (
        sibling(reference, "actual"),
        sibling(reference, "difference"),
    );
    write(&out_a, actual)?;
    write(&out_d, &diff)?;
    Err(format!(
        "{} of {} pixels ({:.3} %) differ from `{}` by more than {} (allowed {:.3} %; largest difference {}); see `{}` and `{}`",
        c.differing,
        c.total,
        100.0 * fraction,
        reference.display(),
        tol.channel,
        100.0 * tol.max_fraction,
        c.max_channel_diff,
        out_a.display(),
        out_d.display()
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failures_leave_actual_and_difference_images_and_only_blessing_writes_references() {
        let dir = std::env::temp_dir().join(format!("climb-snapshot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let reference = dir.join("case.png");
        let grey = RgbaImage::from_pixel(20, 10, Rgba([100, 100, 100, 255]));
        let tol = Tolerance {
            channel: 4,
            max_fraction: 0.05,
        };
        // No reference: an error, the actual image beside it, and no reference written.
        assert!(check_or_bless(&reference, &grey, tol, false).is_err());
        assert!(!reference.exists() && dir.join("case-actual.png").exists());
        check_or_bless(&reference, &grey, tol, true).unwrap();
        assert!(reference.exists());
        // Within the tolerance: 10 of 200 pixels (5 %) changed, or all by 4.
        let mut some = grey.clone();
        for x in 0..10 {
            some.put_pixel(x, 0, Rgba([200, 100, 100, 255]));
        }
        check_or_bless(&reference, &some, tol, false).unwrap();
        let faint = RgbaImage::from_pixel(20, 10, Rgba([104, 100, 96, 255]));
        check_or_bless(&reference, &faint, tol, false).unwrap();
        // Beyond it: one pixel more, and the difference image marks the changed pixels red.
        some.put_pixel(10, 0, Rgba([200, 100, 100, 255]));
        std::fs::remove_file(dir.join("case-actual.png")).unwrap();
        let e = check_or_bless(&reference, &some, tol, false).unwrap_err();
        assert!(e.contains("11 of 200"), "{e}");
        let diff = image::open(dir.join("case-difference.png"))
            .unwrap()
            .into_rgba8();
        assert_eq!(diff.get_pixel(10, 0)[0], 255);
        assert_eq!(diff.get_pixel(10, 5), &Rgba([0, 0, 0, 255]));
        assert!(dir.join("case-actual.png").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
