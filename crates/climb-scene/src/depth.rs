//! Depth images and the board's corner pixels: the values the simulated Kinect
//! (`climb_render`) produces and the hold detection (`climb_plan::detect`) reads, defined once.
//!
//! Pixels are row-major from the top-left pixel of the file (k = j·width + i, 0-based, x right,
//! y down); readings are millimetres along the optical axis, 0 = no reading.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::SceneError;

/// The Kinect's depth noise σ at 1 m, mm (Khoshelham & Oude Elberink, Sensors 12(2), 2012:
/// about 1.6 mm at 1 m, growing with the square of the depth).
pub const KINECT_SIGMA_MM_AT_1M: f64 = 1.6;
/// The Kinect's depth step at 1 m, mm (the same paper: about 2.8 mm at 1 m, 7 cm at 5 m).
pub const KINECT_STEP_MM_AT_1M: f64 = 2.8;

/// Largest depth image side decoded, px (a Kinect v1 image is 640 × 480).
pub const DEPTH_IMAGE_MAX_SIDE_PX: u32 = 8192;
/// Most memory the PNG decoder may allocate for one depth image, bytes (8192² × 2 bytes).
pub const DEPTH_IMAGE_MAX_ALLOC_BYTES: u64 = 8192 * 8192 * 2;

/// A 16-bit depth image, mm, row-major from the top-left pixel; 0 = no reading.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    pub width: u32,
    pub height: u32,
    pub depth_mm: Vec<u16>,
}

impl DepthImage {
    /// The image as a Kinect would read it (Khoshelham & Oude Elberink, Sensors 12(2), 2012):
    /// every reading z (mm) moved by Gaussian noise of σ = `sigma_mm_at_1m` · (z / 1 m)² and
    /// rounded to a step of `step_mm_at_1m` · (z / 1 m)² (at least 1 mm); no reading stays 0.
    /// Seeded: the same seed gives the same image.
    pub fn with_kinect_noise(&self, sigma_mm_at_1m: f64, step_mm_at_1m: f64, seed: u64) -> Self {
        let mut rng = crate::rng::SplitMix64::new(seed);
        let depth_mm = self
            .depth_mm
            .iter()
            .map(|&z| {
                if z == 0 {
                    return 0;
                }
                let m2 = (z as f64 / 1000.0).powi(2);
                let noisy = z as f64 + sigma_mm_at_1m * m2 * rng.normal();
                let step = (step_mm_at_1m * m2).max(1.0);
                ((noisy / step).round() * step)
                    .round()
                    .clamp(1.0, u16::MAX as f64) as u16
            })
            .collect();
        DepthImage {
            depth_mm,
            ..self.clone()
        }
    }

    /// The reading at column `i`, row `j` (0-based, file orientation), mm.
    pub fn at(&self, i: u32, j: u32) -> u16 {
        self.depth_mm[(j * self.width + i) as usize]
    }

    /// Read a 16-bit greyscale PNG of depths in mm: a regular file of at most
    /// [`crate::limits::DEPTH_FILE_BYTES`], decoded with [`DepthImage::from_png_bytes`]'s caps.
    pub fn from_png(path: &Path) -> Result<DepthImage, SceneError> {
        let bytes = crate::read_file_bytes(path, "a depth image", crate::limits::DEPTH_FILE_BYTES)?;
        DepthImage::from_png_bytes(&bytes, path)
    }

    /// Decode a 16-bit greyscale PNG (values in mm) from memory; `path` names it in errors.
    /// Images larger than [`DEPTH_IMAGE_MAX_SIDE_PX`] a side are refused before decoding.
    pub fn from_png_bytes(bytes: &[u8], path: &Path) -> Result<DepthImage, SceneError> {
        let bad = |message: String| SceneError::Image {
            path: path.into(),
            message,
        };
        let mut reader =
            image::ImageReader::with_format(std::io::Cursor::new(bytes), image::ImageFormat::Png);
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(DEPTH_IMAGE_MAX_SIDE_PX);
        limits.max_image_height = Some(DEPTH_IMAGE_MAX_SIDE_PX);
        limits.max_alloc = Some(DEPTH_IMAGE_MAX_ALLOC_BYTES);
        reader.limits(limits);
        let img = reader.decode().map_err(|e| {
            bad(format!(
                "cannot decode the PNG: {}",
                png_message(&e.to_string())
            ))
        })?;
        let image::DynamicImage::ImageLuma16(buf) = img else {
            return Err(bad(format!(
                "expected a 16-bit greyscale PNG of depths in mm, found {:?}",
                img.color()
            )));
        };
        let (width, height) = buf.dimensions();
        Ok(DepthImage {
            width,
            height,
            depth_mm: buf.into_raw(),
        })
    }

    /// The image as 16-bit greyscale PNG bytes (values in mm).
    pub fn to_png_bytes(&self) -> Vec<u8> {
        let buf = image::ImageBuffer::<image::Luma<u16>, _>::from_raw(
            self.width,
            self.height,
            self.depth_mm.clone(),
        )
        .expect("the buffer holds width × height readings");
        let mut out = std::io::Cursor::new(Vec::new());
        image::DynamicImage::ImageLuma16(buf)
            .write_to(&mut out, image::ImageFormat::Png)
            .expect("PNG encoding into memory cannot fail");
        out.into_inner()
    }
}

/// The four board corners in a depth image (file pixel coordinates, continuous, x right, y
/// down). A is the top-left corner as the climber sees it, B top-right, C bottom-left, D
/// bottom-right (§6.3.3, Fig. 6.6). Serialised as `{"A": [x, y], "B": …}`.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Corners {
    /// Top-left as the climber sees the wall.
    #[serde(rename = "A")]
    pub a: [f64; 2],
    /// Top-right.
    #[serde(rename = "B")]
    pub b: [f64; 2],
    /// Bottom-left.
    #[serde(rename = "C")]
    pub c: [f64; 2],
    /// Bottom-right.
    #[serde(rename = "D")]
    pub d: [f64; 2],
}

/// The PNG decoder's message without its Rust debug dump: `ChunkType { type: IDAT, critical:
/// true, … }` becomes the chunk's name, and a CRC mismatch says the file is damaged.
fn png_message(raw: &str) -> String {
    let mut m = raw
        .trim()
        .trim_start_matches("Format error decoding Png: ")
        .to_string();
    while let Some(i) = m.find("ChunkType { type: ") {
        let rest = &m[i + "ChunkType { type: ".len()..];
        let name: String = rest
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric())
            .collect();
        let end = rest
            .find('}')
            .map_or(m.len(), |j| i + "ChunkType { type: ".len() + j + 1);
        m.replace_range(i..end, &format!("`{name}`"));
    }
    if m.starts_with("CRC error") {
        m = m.trim_end_matches('.').to_string() + " (the file is damaged)";
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 3 × 2 image with the extreme readings.
    fn sample() -> DepthImage {
        DepthImage {
            width: 3,
            height: 2,
            depth_mm: vec![0, 1, 500, 65535, 1200, 7],
        }
    }

    #[test]
    fn png_round_trip_keeps_every_reading() {
        let img = sample();
        let back = DepthImage::from_png_bytes(&img.to_png_bytes(), Path::new("mem.png")).unwrap();
        assert_eq!(back, img);
        assert_eq!(back.at(2, 1), 7);
    }

    #[test]
    fn a_damaged_png_names_the_chunk_not_the_decoders_types() {
        let img = sample();
        let mut bytes = img.to_png_bytes();
        // The first byte of IHDR's width (8-byte signature, 4 length, 4 type): its CRC fails.
        bytes[16] ^= 0x40;
        let err = DepthImage::from_png_bytes(&bytes, Path::new("d.png")).unwrap_err();
        let msg = err.to_string();
        assert!(
            msg.contains("d.png")
                && msg.contains("CRC error")
                && msg.contains("`IHDR`")
                && msg.contains("damaged")
                && !msg.contains("ChunkType"),
            "{msg}"
        );
    }

    #[test]
    fn an_rgb_png_is_refused_with_its_colour_type() {
        let rgb = image::RgbImage::new(2, 2);
        let mut bytes = std::io::Cursor::new(Vec::new());
        rgb.write_to(&mut bytes, image::ImageFormat::Png).unwrap();
        let err = DepthImage::from_png_bytes(bytes.get_ref(), Path::new("x.png")).unwrap_err();
        assert!(err.to_string().contains("16-bit greyscale"), "{err}");
        assert!(err.to_string().contains("x.png"), "{err}");
    }

    /// The Kinect's noise at 1.25 m (the pegboard's distance): σ 1.6 mm × 1.5625 = 2.5 mm and a
    /// step of 2.8 mm × 1.5625 = 4.375 mm give readings spread by √(2.5² + 4.375²/12) = 2.80 mm
    /// about the truth; 300,000 pixels estimate that within 0.2 %, so 5 % is generous.
    #[test]
    fn kinect_noise_has_its_sigma_and_step() {
        let (w, h) = (640u32, 480u32);
        let mut depth_mm = vec![1250u16; (w * h) as usize];
        depth_mm[0] = 0;
        let img = DepthImage {
            width: w,
            height: h,
            depth_mm,
        };
        let noisy = img.with_kinect_noise(1.6, 2.8, 7);
        assert_eq!(noisy.depth_mm[0], 0, "no reading stays none");
        assert_eq!(noisy, img.with_kinect_noise(1.6, 2.8, 7), "seeded");
        assert_ne!(noisy, img.with_kinect_noise(1.6, 2.8, 8));
        let v: Vec<f64> = noisy.depth_mm[1..].iter().map(|&z| z as f64).collect();
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let sd = (v.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let expect = 2.5f64.hypot(4.375 / 12f64.sqrt());
        assert!((mean - 1250.0).abs() < 0.1, "mean {mean}");
        assert!((sd / expect - 1.0).abs() < 0.05, "σ {sd} for {expect}");
        // Readings sit on the step (rounded to whole millimetres).
        let step = 2.8 * 1.5625;
        for z in &v[..1000] {
            let k = (z / step).round();
            assert!((z - k * step).abs() <= 0.5 + 1e-9, "{z}");
        }
        // Without noise and step the image is unchanged.
        assert_eq!(img.with_kinect_noise(0.0, 0.0, 7), img);
    }
}
