//! Text drawn onto a read-back RGBA image (the video's time stamp): glyphs rasterised on the
//! CPU from the repository's DejaVu Sans (`assets/fonts`), cached per character, and blended
//! over a dark box so the text reads on any background.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};
use image::RgbaImage;
use std::collections::HashMap;

/// The font, embedded so no run depends on the working directory.
static FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// Text height (em size) per image height: 480 px images get 20 px text.
pub const TEXT_PX_PER_IMAGE_PX: f32 = 20.0 / 480.0;
/// Smallest text size, px (below this the digits blur together).
pub const MIN_TEXT_PX: f32 = 12.0;
/// Box margin around the text and offset from the image corner, in text heights.
const PAD_EM: f32 = 0.3;
/// Opacity of the box behind the text (0–1).
const BOX_ALPHA: f32 = 0.6;

/// A rectangle of an image, px (left, top, width, height).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PixelRect {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

impl PixelRect {
    /// Whether pixel (x, y) lies inside.
    pub fn contains(&self, x: u32, y: u32) -> bool {
        x >= self.x && y >= self.y && x < self.x + self.width && y < self.y + self.height
    }
}

/// One rasterised glyph: coverage 0–1, row-major, placed at `(left, top)` from the pen
/// position on the baseline, then the pen advance.
#[derive(Debug, Clone)]
struct Glyph {
    left: i32,
    top: i32,
    width: u32,
    height: u32,
    coverage: Vec<f32>,
    advance: f32,
}

/// Draws short lines of text (white on a translucent dark box) onto images of one size.
pub struct TextOverlay {
    font: FontRef<'static>,
    px: f32,
    glyphs: HashMap<char, Glyph>,
}

impl TextOverlay {
    /// An overlay for images `image_height_px` tall (text size [`TEXT_PX_PER_IMAGE_PX`] of it).
    pub fn new(image_height_px: u32) -> TextOverlay {
        // The embedded font is a valid TrueType file; the test `font_parses` checks it.
        let font = FontRef::try_from_slice(FONT).expect("embedded DejaVu Sans parses");
        TextOverlay {
            font,
            px: (image_height_px as f32 * TEXT_PX_PER_IMAGE_PX).max(MIN_TEXT_PX),
            glyphs: HashMap::new(),
        }
    }

    /// Text size, px.
    pub fn text_px(&self) -> f32 {
        self.px
    }

    fn glyph(&mut self, c: char) -> &Glyph {
        let (font, px) = (&self.font, self.px);
        self.glyphs.entry(c).or_insert_with(|| {
            let scaled = font.as_scaled(PxScale::from(px));
            let id = font.glyph_id(c);
            let advance = scaled.h_advance(id);
            let g = id.with_scale_and_position(px, ab_glyph::point(0.0, 0.0));
            match font.outline_glyph(g) {
                Some(o) => {
                    let b = o.px_bounds();
                    let (w, h) = (b.width() as u32, b.height() as u32);
                    let mut coverage = vec![0.0; (w * h) as usize];
                    o.draw(|x, y, v| {
                        if x < w && y < h {
                            coverage[(y * w + x) as usize] = v;
                        }
                    });
                    Glyph {
                        left: b.min.x as i32,
                        top: b.min.y as i32,
                        width: w,
                        height: h,
                        coverage,
                        advance,
                    }
                }
                // A space (no outline): only the advance.
                None => Glyph {
                    left: 0,
                    top: 0,
                    width: 0,
                    height: 0,
                    coverage: Vec::new(),
                    advance,
                },
            }
        })
    }

    /// The box [`TextOverlay::draw`] covers for `text` at the top-left corner of an image of
    /// `width` × `height` px (clipped to the image).
    pub fn rect(&mut self, text: &str, width: u32, height: u32) -> PixelRect {
        let advance: f32 = text.chars().map(|c| self.glyph(c).advance).sum();
        let pad = (PAD_EM * self.px).round();
        let scaled = self.font.as_scaled(PxScale::from(self.px));
        let line = scaled.ascent() - scaled.descent();
        let (x, y) = (pad as u32, pad as u32);
        PixelRect {
            x: x.min(width),
            y: y.min(height),
            width: ((advance + 2.0 * pad).ceil() as u32).min(width.saturating_sub(x)),
            height: ((line + 2.0 * pad).ceil() as u32).min(height.saturating_sub(y)),
        }
    }

    /// Draw `text` in the image's top-left corner: a dark box (opacity `BOX_ALPHA`), then the
    /// glyphs in white, blended by their coverage. Returns the box.
    pub fn draw(&mut self, img: &mut RgbaImage, text: &str) -> PixelRect {
        let (w, h) = img.dimensions();
        let rect = self.rect(text, w, h);
        for y in rect.y..rect.y + rect.height {
            for x in rect.x..rect.x + rect.width {
                let p = img.get_pixel_mut(x, y);
                for k in 0..3 {
                    p[k] = (p[k] as f32 * (1.0 - BOX_ALPHA)).round() as u8;
                }
            }
        }
        let pad = (PAD_EM * self.px).round();
        let ascent = self.font.as_scaled(PxScale::from(self.px)).ascent();
        let mut pen_x = rect.x as f32 + pad;
        let baseline = (rect.y as f32 + pad + ascent).round() as i32;
        for c in text.chars() {
            let g = self.glyph(c).clone();
            let (ox, oy) = (pen_x.round() as i32 + g.left, baseline + g.top);
            for gy in 0..g.height {
                for gx in 0..g.width {
                    let (x, y) = (ox + gx as i32, oy + gy as i32);
                    if x < 0 || y < 0 || !rect.contains(x as u32, y as u32) {
                        continue;
                    }
                    let a = g.coverage[(gy * g.width + gx) as usize].clamp(0.0, 1.0);
                    let p = img.get_pixel_mut(x as u32, y as u32);
                    for k in 0..3 {
                        p[k] = (p[k] as f32 * (1.0 - a) + 255.0 * a).round() as u8;
                    }
                }
            }
            pen_x += g.advance;
        }
        rect
    }
}

/// The video's time stamp text for simulated time `t_s`: `t = 12.34 s`.
pub fn time_stamp(t_s: f64) -> String {
    format!("t = {t_s:.2} s")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn font_parses() {
        assert!(FontRef::try_from_slice(FONT).is_ok());
    }

    /// The digits come out legible: white strokes inside the box, nothing outside it, and
    /// different times give different pixels.
    #[test]
    fn time_stamp_draws_inside_its_box() {
        let grey = image::Rgba([120, 120, 120, 255]);
        let mut a = RgbaImage::from_pixel(640, 480, grey);
        let mut overlay = TextOverlay::new(480);
        let rect = overlay.draw(&mut a, &time_stamp(12.34));
        assert!(rect.width > 60 && rect.height >= 20, "{rect:?}");
        let mut white = 0;
        for (x, y, p) in a.enumerate_pixels() {
            if rect.contains(x, y) {
                white += usize::from(p[0] > 200);
            } else {
                assert_eq!(*p, grey, "pixel ({x}, {y}) outside the box changed");
            }
        }
        // A 20 px "t = 12.34 s" has a few hundred fully covered pixels.
        assert!(white > 100, "{white} white pixels");
        let mut b = RgbaImage::from_pixel(640, 480, grey);
        overlay.draw(&mut b, &time_stamp(12.35));
        assert_ne!(a, b);
    }
}
