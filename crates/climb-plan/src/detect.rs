//! Hold detection from a Kinect depth image (§6.3).
//!
//! Input: a 640 × 480 depth image in millimetres (16-bit PNG, row-major, 0 = no reading), the
//! pixel positions of the wall's corners A (top-left as the climber sees it), B (top-right),
//! C (bottom-left) and D (bottom-right), and the wall's side length a (mm).
//!
//! Two methods, both from the same first steps:
//! 1. The wall plane's depth is fitted (least squares, `z = p0 + p1 u + p2 v`, over the valid
//!    pixels inside the corner quadrilateral, refitted without the pixels nearer than the
//!    plane by more than the hold threshold). A pixel is a *hold pixel* when it is nearer than
//!    the plane by at least [`DetectOptions::min_height_mm`] (§6.3.2: "pixels whose depth
//!    value is smaller than the climbing wall's standard depth value").
//! 2. [`Method::Cells`] (the dissertation's): the wall is cut into 11 × 11 cells; a cell with
//!    hold pixels holds one hold, at its nearest pixel (§6.3.2), converted to mm by eq. 6.2.
//!    Two holds in one cell (possible on a 35 mm grid with 83 mm cells) count as one.
//! 3. [`Method::Components`] (default, better): hold pixels are grouped into 8-connected
//!    components; components whose centres lie closer than [`DetectOptions::merge_mm`] are
//!    one hold (a ring split by missing pixels); each hold is at its component's centroid,
//!    mapped to the wall by the homography of the four corners (exact for a plane seen by a
//!    pinhole camera) and corrected for parallax: a ring stands out of the wall, so its image
//!    sits farther from the principal point than its hole would (by the ratio of depths).
//!    The parallax correction assumes the optical axis is perpendicular to the wall and the
//!    principal point is the image centre (the simulated Kinect of the scene looks at the wall
//!    square on).
//!
//! The mirroring of eq. 6.1 (X_new = 640 − X) cancels in eq. 6.2 when the corners are given
//! in the same pixel coordinates as the image, so it is not applied: give the corners as they
//! appear in the PNG.
//!
//! Holds are numbered as §6.3.3 does: by distance from the top-left corner A, nearest is H1
//! (ties by x, then y — the scene crate's rule).

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::PlanError;

pub use climb_scene::depth::{
    Corners, DEPTH_IMAGE_MAX_ALLOC_BYTES, DEPTH_IMAGE_MAX_SIDE_PX, DepthImage,
};

/// Parse `"xA,yA;xB,yB;xC,yC;xD,yD"`.
pub fn parse_corners(s: &str) -> Result<Corners, PlanError> {
    let bad = |m: &str| PlanError::arg("--corners", format!("{s:?}"), m);
    let pts: Vec<[f64; 2]> = s
        .split(';')
        .map(|p| {
            let v: Vec<f64> = p
                .split(',')
                .map(|x| x.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| bad("each corner is two numbers `x,y`"))?;
            if v.len() != 2 || !v.iter().all(|x| x.is_finite()) {
                return Err(bad("each corner is two finite numbers `x,y`"));
            }
            Ok([v[0], v[1]])
        })
        .collect::<Result<_, _>>()?;
    if pts.len() != 4 {
        return Err(bad(
            "give four corners A;B;C;D (top-left, top-right, bottom-left, bottom-right)",
        ));
    }
    Ok(Corners {
        a: pts[0],
        b: pts[1],
        c: pts[2],
        d: pts[3],
    })
}

/// Read the renderer's corner file: JSON with `corners_px: {A: [x, y], B, C, D}` (other
/// keys are allowed and ignored; `side_mm`, when present, is returned too).
pub fn corners_from_json_file(path: &Path) -> Result<(Corners, Option<f64>), PlanError> {
    let text =
        climb_scene::read_text_file(path, "a corner file", climb_scene::limits::SCENE_FILE_BYTES)?;
    #[derive(Deserialize)]
    struct File {
        corners_px: Corners,
        #[serde(default)]
        side_mm: Option<f64>,
    }
    let f: File = serde_json::from_str(&text).map_err(|e| {
        PlanError::from(climb_scene::SceneError::Syntax {
            path: path.into(),
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })
    })?;
    Ok((f.corners_px, f.side_mm))
}

/// Which detection method (see the module docs).
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// §6.3.2–6.3.3 as written: 11 × 11 cells, nearest pixel, eq. 6.2.
    Cells,
    /// Connected components, centroid, homography, parallax correction.
    #[default]
    Components,
}

/// A pixel is a hold pixel when it is this much nearer than the wall plane, mm. The rings
/// stand 20 mm out (their wire 8–32 mm); the Kinect's noise is a few mm, so 8 mm is more than
/// twice the noise and well under the ring's height.
pub const MIN_HOLD_HEIGHT_MM: f64 = 8.0;
/// Components whose centres are nearer than this are one hold, mm: half the 35 mm hole pitch,
/// so two holds on neighbouring holes never merge.
pub const MERGE_MM: f64 = 17.5;
/// Components with fewer pixels are noise (a ring 1.25 m away covers tens of pixels).
pub const MIN_PIXELS: usize = 3;

/// Detection settings.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectOptions {
    /// Wall side AB, mm.
    pub width_mm: f64,
    /// Wall side AC, mm (the dissertation's wall is square: equal to `width_mm`).
    pub height_mm: f64,
    pub method: Method,
    pub min_height_mm: f64,
    pub merge_mm: f64,
    pub min_pixels: usize,
    /// Cells per side for [`Method::Cells`] (11 in §6.3.2).
    pub cells: usize,
    /// Round positions to this hole pitch, mm (None: keep measured values).
    pub snap_pitch_mm: Option<f64>,
}

impl DetectOptions {
    pub fn new(side_mm: f64) -> DetectOptions {
        DetectOptions {
            width_mm: side_mm,
            height_mm: side_mm,
            method: Method::Components,
            min_height_mm: MIN_HOLD_HEIGHT_MM,
            merge_mm: MERGE_MM,
            min_pixels: MIN_PIXELS,
            cells: 11,
            snap_pitch_mm: None,
        }
    }
}

/// One detected hold.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct DetectedHold {
    /// `H1`, `H2`, … by distance from the top-left corner (§6.3.3).
    pub id: String,
    /// Wall position, mm from A, x right, y down.
    pub x_mm: f64,
    pub y_mm: f64,
    /// Image position of the hold (centroid or nearest pixel), px.
    pub pixel: [f64; 2],
    /// Mean depth of its pixels, mm.
    pub depth_mm: f64,
    /// Number of hold pixels.
    pub pixels: usize,
}

/// Result of a detection run.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Detection {
    pub holds: Vec<DetectedHold>,
    /// Fitted wall depth at the image centre, mm.
    pub wall_depth_mm: f64,
    /// Valid pixels inside the wall, and how many were hold pixels.
    pub wall_pixels: usize,
    pub hold_pixels: usize,
}

/// Map of image pixels to wall mm.
#[derive(Debug, Clone, Copy)]
struct WallMap {
    h: Matrix3<f64>,
}

impl WallMap {
    /// The homography taking A, B, C, D to (0,0), (w,0), (0,h), (w,h).
    fn homography(c: &Corners, w: f64, h: f64) -> Result<WallMap, PlanError> {
        let src = [c.a, c.b, c.c, c.d];
        let dst = [[0.0, 0.0], [w, 0.0], [0.0, h], [w, h]];
        let mut m = SMatrix::<f64, 8, 8>::zeros();
        let mut r = SVector::<f64, 8>::zeros();
        for k in 0..4 {
            let ([x, y], [tx, ty]) = (src[k], dst[k]);
            m.set_row(
                2 * k,
                &nalgebra::RowSVector::<f64, 8>::from_row_slice(&[
                    x,
                    y,
                    1.0,
                    0.0,
                    0.0,
                    0.0,
                    -tx * x,
                    -tx * y,
                ]),
            );
            m.set_row(
                2 * k + 1,
                &nalgebra::RowSVector::<f64, 8>::from_row_slice(&[
                    0.0,
                    0.0,
                    0.0,
                    x,
                    y,
                    1.0,
                    -ty * x,
                    -ty * y,
                ]),
            );
            r[2 * k] = tx;
            r[2 * k + 1] = ty;
        }
        let s = m.lu().solve(&r).ok_or_else(|| {
            PlanError::arg(
                "corners",
                format!("{c:?}"),
                "the four corners are degenerate (three in a line?)",
            )
        })?;
        Ok(WallMap {
            h: Matrix3::new(s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], 1.0),
        })
    }

    fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let v = self.h * Vector3::new(p[0], p[1], 1.0);
        [v.x / v.z, v.y / v.z]
    }
}

/// Eq. 6.2: x = (x_H − x_A)·a/(x_B − x_A), y = (y_H − y_A)·a/(y_C − y_A).
pub fn eq_6_2(c: &Corners, width_mm: f64, height_mm: f64, p: [f64; 2]) -> [f64; 2] {
    [
        (p[0] - c.a[0]) * width_mm / (c.b[0] - c.a[0]),
        (p[1] - c.a[1]) * height_mm / (c.c[1] - c.a[1]),
    ]
}

/// A hold found in the image before numbering: wall x and y (mm), its pixel, its mean depth
/// (mm) and its pixel count.
type Found = (f64, f64, [f64; 2], f64, usize);

/// The depth image split into wall and hold pixels by the fitted wall plane.
struct Segmentation {
    /// Per pixel: inside the corners, with a reading, nearer than the plane by `min_height_mm`.
    is_hold: Vec<bool>,
    wall_pixels: usize,
    hold_pixels: usize,
    /// The plane's depth at the image centre, mm.
    wall_depth_mm: f64,
}

/// Detect the holds (see the module docs).
pub fn detect(
    img: &DepthImage,
    corners: &Corners,
    opt: &DetectOptions,
) -> Result<Detection, PlanError> {
    check_input(img, corners, opt)?;
    let map = WallMap::homography(corners, opt.width_mm, opt.height_mm)?;
    let seg = segment(img, &map, opt)?;
    let mut found = match opt.method {
        Method::Cells => holds_by_cells(img, corners, opt, &seg.is_hold),
        Method::Components => holds_by_components(img, &map, opt, &seg),
    };
    if let Some(pitch) = opt.snap_pitch_mm.filter(|p| *p > 0.0) {
        for f in &mut found {
            f.0 = (f.0 / pitch).round() * pitch;
            f.1 = (f.1 / pitch).round() * pitch;
        }
    }
    // §6.3.3: number by distance from A; ties by x then y.
    found.sort_by(|a, b| {
        a.0.hypot(a.1)
            .total_cmp(&b.0.hypot(b.1))
            .then(a.0.total_cmp(&b.0))
            .then(a.1.total_cmp(&b.1))
    });
    let holds = found
        .into_iter()
        .enumerate()
        .map(|(i, (x, y, pixel, depth_mm, pixels))| DetectedHold {
            id: format!("H{}", i + 1),
            x_mm: x,
            y_mm: y,
            pixel,
            depth_mm,
            pixels,
        })
        .collect();
    Ok(Detection {
        holds,
        wall_depth_mm: seg.wall_depth_mm,
        wall_pixels: seg.wall_pixels,
        hold_pixels: seg.hold_pixels,
    })
}

/// The options, the image's size and the corners make sense, or the error says which does not.
fn check_input(img: &DepthImage, corners: &Corners, opt: &DetectOptions) -> Result<(), PlanError> {
    if !(opt.width_mm > 0.0 && opt.height_mm > 0.0) {
        return Err(PlanError::arg(
            "--side-mm",
            opt.width_mm,
            "the wall side must be positive",
        ));
    }
    if img.depth_mm.len() != (img.width * img.height) as usize || img.width == 0 {
        return Err(PlanError::arg(
            "depth image",
            format!("{}×{}", img.width, img.height),
            "pixel count does not match the size",
        ));
    }
    for (name, p) in [
        ("A", corners.a),
        ("B", corners.b),
        ("C", corners.c),
        ("D", corners.d),
    ] {
        if !(p[0] >= 0.0 && p[1] >= 0.0 && p[0] <= img.width as f64 && p[1] <= img.height as f64) {
            return Err(PlanError::arg(
                "corners",
                format!("{name} = ({}, {})", p[0], p[1]),
                format!(
                    "the corner lies outside the {}×{} image",
                    img.width, img.height
                ),
            ));
        }
    }
    if (corners.b[0] - corners.a[0]).abs() < 1.0 || (corners.c[1] - corners.a[1]).abs() < 1.0 {
        return Err(PlanError::arg(
            "corners",
            format!("{corners:?}"),
            "A–B must span x and A–C must span y",
        ));
    }
    Ok(())
}

/// Wall and hold pixels: the wall plane z = p0 + p1 u + p2 v is fitted twice (the second time
/// without the pixels the first fit puts in front of it), and a hold pixel stands more than
/// `min_height_mm` in front of the second.
fn segment(
    img: &DepthImage,
    map: &WallMap,
    opt: &DetectOptions,
) -> Result<Segmentation, PlanError> {
    let (w, h) = (img.width as usize, img.height as usize);
    // Wall membership of every pixel centre.
    let mut inside = vec![false; w * h];
    for v in 0..h {
        for u in 0..w {
            let p = map.apply([u as f64 + 0.5, v as f64 + 0.5]);
            let k = v * w + u;
            inside[k] = p[0] >= 0.0
                && p[1] >= 0.0
                && p[0] <= opt.width_mm
                && p[1] <= opt.height_mm
                && img.depth_mm[k] > 0;
        }
    }
    let fit = |keep: &dyn Fn(usize) -> bool| -> Option<Vector3<f64>> {
        let mut ata = Matrix3::<f64>::zeros();
        let mut atb = Vector3::<f64>::zeros();
        for k in (0..w * h).filter(|&k| inside[k] && keep(k)) {
            let row = Vector3::new(1.0, (k % w) as f64, (k / w) as f64);
            ata += row * row.transpose();
            atb += row * img.depth_mm[k] as f64;
        }
        ata.lu().solve(&atb)
    };
    let plane_at =
        |p: &Vector3<f64>, k: usize| p[0] + p[1] * (k % w) as f64 + p[2] * (k / w) as f64;
    let first = fit(&|_| true).ok_or_else(|| {
        PlanError::arg(
            "depth image",
            "no readings",
            "no valid depth pixels inside the wall corners",
        )
    })?;
    let plane =
        fit(&|k| img.depth_mm[k] as f64 > plane_at(&first, k) - opt.min_height_mm).unwrap_or(first);
    let is_hold: Vec<bool> = (0..w * h)
        .map(|k| inside[k] && (img.depth_mm[k] as f64) < plane_at(&plane, k) - opt.min_height_mm)
        .collect();
    let centre = [w as f64 / 2.0, h as f64 / 2.0];
    Ok(Segmentation {
        wall_pixels: inside.iter().filter(|b| **b).count(),
        hold_pixels: is_hold.iter().filter(|b| **b).count(),
        wall_depth_mm: plane[0] + plane[1] * centre[0] + plane[2] * centre[1],
        is_hold,
    })
}

/// §6.3.2: one hold per cell of an `opt.cells` × `opt.cells` grid with hold pixels, at its
/// nearest pixel, placed by eq. 6.2.
fn holds_by_cells(
    img: &DepthImage,
    corners: &Corners,
    opt: &DetectOptions,
    is_hold: &[bool],
) -> Vec<Found> {
    let w = img.width as usize;
    let n = opt.cells.max(1);
    // Per cell: the nearest depth and its pixel, the depth sum and the pixel count.
    let mut best: Vec<Option<(u16, usize, f64, usize)>> = vec![None; n * n];
    for k in (0..is_hold.len()).filter(|&k| is_hold[k]) {
        let p = eq_6_2(
            corners,
            opt.width_mm,
            opt.height_mm,
            [(k % w) as f64, (k / w) as f64],
        );
        let (ci, cj) = (
            (p[0] / opt.width_mm * n as f64) as usize,
            (p[1] / opt.height_mm * n as f64) as usize,
        );
        let cell = cj.min(n - 1) * n + ci.min(n - 1);
        let d = img.depth_mm[k];
        let e = best[cell].get_or_insert((d, k, 0.0, 0));
        if d < e.0 {
            (e.0, e.1) = (d, k);
        }
        e.2 += d as f64;
        e.3 += 1;
    }
    let mut found = Vec::new();
    for (_, k, sum, count) in best.into_iter().flatten() {
        if count < opt.min_pixels {
            continue;
        }
        let px = [(k % w) as f64, (k / w) as f64];
        let p = eq_6_2(corners, opt.width_mm, opt.height_mm, px);
        found.push((p[0], p[1], px, sum / count as f64, count));
    }
    found
}

/// Holds as connected components of hold pixels, merged when nearer than `opt.merge_mm`, each
/// placed at its centroid through the homography with the parallax of its depth removed.
fn holds_by_components(
    img: &DepthImage,
    map: &WallMap,
    opt: &DetectOptions,
    seg: &Segmentation,
) -> Vec<Found> {
    let (w, h) = (img.width as usize, img.height as usize);
    let groups = merge_components(map, opt, components(img, &seg.is_hold));
    let foot = map.apply([w as f64 / 2.0, h as f64 / 2.0]);
    let mut found = Vec::new();
    for g in groups {
        if g.3 < opt.min_pixels {
            continue;
        }
        let px = [g.0 / g.3 as f64, g.1 / g.3 as f64];
        let z = g.2 / g.3 as f64;
        let p = map.apply(px);
        // Parallax: the hold's image lies on the ray through its point z from the
        // camera; the wall point behind it is farther out by wall_depth / z.
        let s = (z / seg.wall_depth_mm).clamp(0.5, 1.0);
        found.push((
            foot[0] + (p[0] - foot[0]) * s,
            foot[1] + (p[1] - foot[1]) * s,
            px,
            z,
            g.3,
        ));
    }
    found
}

/// The 8-connected components of hold pixels, each as (Σu, Σv, Σz, count) over its pixel
/// centres, in the order of their first pixel.
fn components(img: &DepthImage, is_hold: &[bool]) -> Vec<(f64, f64, f64, usize)> {
    let (w, h) = (img.width as usize, img.height as usize);
    let mut label = vec![usize::MAX; w * h];
    let mut comps: Vec<(f64, f64, f64, usize)> = Vec::new();
    let mut stack = Vec::new();
    for start in 0..w * h {
        if !is_hold[start] || label[start] != usize::MAX {
            continue;
        }
        let id = comps.len();
        let mut acc = (0.0, 0.0, 0.0, 0usize);
        label[start] = id;
        stack.push(start);
        while let Some(k) = stack.pop() {
            let (u, v) = ((k % w) as i64, (k / w) as i64);
            acc.0 += u as f64 + 0.5;
            acc.1 += v as f64 + 0.5;
            acc.2 += img.depth_mm[k] as f64;
            acc.3 += 1;
            for (du, dv) in [
                (-1, -1),
                (0, -1),
                (1, -1),
                (-1, 0),
                (1, 0),
                (-1, 1),
                (0, 1),
                (1, 1),
            ] {
                let (uu, vv) = (u + du, v + dv);
                if uu < 0 || vv < 0 || uu >= w as i64 || vv >= h as i64 {
                    continue;
                }
                let kk = vv as usize * w + uu as usize;
                if is_hold[kk] && label[kk] == usize::MAX {
                    label[kk] = id;
                    stack.push(kk);
                }
            }
        }
        comps.push(acc);
    }
    comps
}

/// Components nearer than `opt.merge_mm` on the wall (pixel-weighted) merged, greedily in order
/// of size so a ring's main part absorbs its fragments.
fn merge_components(
    map: &WallMap,
    opt: &DetectOptions,
    comps: Vec<(f64, f64, f64, usize)>,
) -> Vec<(f64, f64, f64, usize)> {
    let mut order: Vec<usize> = (0..comps.len()).collect();
    order.sort_by(|&a, &b| comps[b].3.cmp(&comps[a].3).then(a.cmp(&b)));
    let mut groups: Vec<(f64, f64, f64, usize)> = Vec::new();
    for i in order {
        let c = comps[i];
        let pc = map.apply([c.0 / c.3 as f64, c.1 / c.3 as f64]);
        let hit = groups.iter_mut().find(|g| {
            let pg = map.apply([g.0 / g.3 as f64, g.1 / g.3 as f64]);
            (pg[0] - pc[0]).hypot(pg[1] - pc[1]) < opt.merge_mm
        });
        match hit {
            Some(g) => {
                g.0 += c.0;
                g.1 += c.1;
                g.2 += c.2;
                g.3 += c.3;
            }
            None => groups.push(c),
        }
    }
    groups
}

/// The holds as `[[wall.holds]]` TOML entries of a scene file.
pub fn holds_toml(d: &Detection, source: &str) -> String {
    let mut s = format!(
        "# {} holds detected by `climb detect` from {source}; mm from the top-left corner A, x right, y down.\n",
        d.holds.len()
    );
    for h in &d.holds {
        s.push_str(&format!(
            "\n[[wall.holds]]\nid = \"{}\"\nx_mm = {:.1}\ny_mm = {:.1}\n",
            h.id, h.x_mm, h.y_mm
        ));
    }
    s
}

/// Synthetic Kinect depth images of a ring-hold wall, for tests and benchmarks.
pub mod synthetic {
    use super::{Corners, DepthImage};

    /// A square-on pinhole view of a wall with torus rings.
    #[derive(Debug, Clone)]
    pub struct Setup {
        pub width_px: u32,
        pub height_px: u32,
        /// Horizontal field of view, degrees (Kinect v1: about 57°).
        pub hfov_deg: f64,
        /// Camera distance from the wall face, mm.
        pub distance_mm: f64,
        /// Camera position over the wall, mm from A (x right, y down).
        pub eye_on_wall_mm: [f64; 2],
        pub wall_w_mm: f64,
        pub wall_h_mm: f64,
        /// Ring centre-line radius, wire radius, standoff, mm.
        pub ring_mm: [f64; 3],
        /// Depth seen beyond the wall's edges, mm.
        pub background_mm: f64,
        /// Uniform depth noise amplitude, mm (±).
        pub noise_mm: f64,
        /// Fraction of pixels with no reading.
        pub missing: f64,
        pub seed: u64,
    }

    impl Default for Setup {
        fn default() -> Self {
            Setup {
                width_px: 640,
                height_px: 480,
                hfov_deg: 57.0,
                distance_mm: 1250.0,
                eye_on_wall_mm: [455.0, 455.0],
                wall_w_mm: 910.0,
                wall_h_mm: 910.0,
                ring_mm: [12.0, 2.5, 20.0],
                background_mm: 2500.0,
                noise_mm: 3.0,
                missing: 0.05,
                seed: 1,
            }
        }
    }

    impl Setup {
        fn focal(&self) -> f64 {
            self.width_px as f64 / 2.0 / (self.hfov_deg.to_radians() / 2.0).tan()
        }

        /// Pixel of a point at wall position (x, y) mm and `depth` mm from the camera plane.
        pub fn project(&self, x_mm: f64, y_mm: f64, depth_mm: f64) -> [f64; 2] {
            let f = self.focal();
            [
                self.width_px as f64 / 2.0 + f * (x_mm - self.eye_on_wall_mm[0]) / depth_mm,
                self.height_px as f64 / 2.0 + f * (y_mm - self.eye_on_wall_mm[1]) / depth_mm,
            ]
        }

        /// The wall corners' pixels.
        pub fn corners(&self) -> Corners {
            let d = self.distance_mm;
            Corners {
                a: self.project(0.0, 0.0, d),
                b: self.project(self.wall_w_mm, 0.0, d),
                c: self.project(0.0, self.wall_h_mm, d),
                d: self.project(self.wall_w_mm, self.wall_h_mm, d),
            }
        }

        /// Render holds at wall positions (mm) to a depth image.
        pub fn render(&self, holds_mm: &[[f64; 2]]) -> DepthImage {
            let (w, h) = (self.width_px as usize, self.height_px as usize);
            let f = self.focal();
            let mut z = vec![f64::INFINITY; w * h];
            for v in 0..h {
                for u in 0..w {
                    let x = self.eye_on_wall_mm[0]
                        + (u as f64 + 0.5 - w as f64 / 2.0) * self.distance_mm / f;
                    let y = self.eye_on_wall_mm[1]
                        + (v as f64 + 0.5 - h as f64 / 2.0) * self.distance_mm / f;
                    let on = x >= 0.0 && y >= 0.0 && x <= self.wall_w_mm && y <= self.wall_h_mm;
                    z[v * w + u] = if on {
                        self.distance_mm
                    } else {
                        self.background_mm
                    };
                }
            }
            // Splat dense samples of each ring (axis normal to the wall) into a z-buffer.
            let [rr, wr, so] = self.ring_mm;
            for hp in holds_mm {
                for i in 0..360 {
                    let a = i as f64 * std::f64::consts::TAU / 360.0;
                    for j in 0..24 {
                        let b = j as f64 * std::f64::consts::TAU / 24.0;
                        let r = rr + wr * b.cos();
                        let (x, y) = (hp[0] + r * a.cos(), hp[1] + r * a.sin());
                        let depth = self.distance_mm - so + wr * b.sin();
                        let p = self.project(x, y, depth);
                        let (u, v) = (p[0].floor(), p[1].floor());
                        if u >= 0.0 && v >= 0.0 && (u as usize) < w && (v as usize) < h {
                            let k = v as usize * w + u as usize;
                            z[k] = z[k].min(depth);
                        }
                    }
                }
            }
            // Noise and dropouts from a small deterministic generator.
            let mut s = self
                .seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let mut next = move || {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((s >> 11) as f64) / ((1u64 << 53) as f64)
            };
            let depth_mm = z
                .into_iter()
                .map(|d| {
                    let noise = (next() * 2.0 - 1.0) * self.noise_mm;
                    if next() < self.missing {
                        0
                    } else {
                        (d + noise).round().clamp(1.0, 65535.0) as u16
                    }
                })
                .collect();
            DepthImage {
                width: self.width_px,
                height: self.height_px,
                depth_mm,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::synthetic::Setup;
    use super::*;

    /// Detection within this distance of the true hole, mm (issue #3: "each within 5 mm").
    const POSITION_TOL_MM: f64 = 5.0;

    fn random_wall(seed: u64, n: usize) -> Vec<[f64; 2]> {
        // Distinct holes of the 35 mm grid, inside a margin of the board.
        let mut s = seed;
        let mut out: Vec<[f64; 2]> = Vec::new();
        while out.len() < n {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let (i, j) = ((s >> 33) % 24 + 1, (s >> 17) % 24 + 1);
            let p = [i as f64 * 35.0, j as f64 * 35.0];
            if !out.contains(&p) {
                out.push(p);
            }
        }
        out
    }

    fn check(truth: &[[f64; 2]], det: &Detection) {
        assert_eq!(
            det.holds.len(),
            truth.len(),
            "found {} holds, expected {}",
            det.holds.len(),
            truth.len()
        );
        for t in truth {
            let best = det
                .holds
                .iter()
                .map(|h| (h.x_mm - t[0]).hypot(h.y_mm - t[1]))
                .fold(f64::INFINITY, f64::min);
            assert!(
                best <= POSITION_TOL_MM,
                "hold at {t:?}: nearest detection {best:.2} mm away"
            );
        }
    }

    #[test]
    fn finds_every_hold_within_5mm_with_noise_and_dropouts() {
        for seed in 1..=4 {
            let truth = random_wall(seed, 30);
            let setup = Setup {
                seed,
                noise_mm: 3.0,
                missing: 0.08,
                ..Setup::default()
            };
            let img = setup.render(&truth);
            let det = detect(&img, &setup.corners(), &DetectOptions::new(910.0)).unwrap();
            check(&truth, &det);
        }
    }

    #[test]
    fn numbering_is_by_distance_from_top_left() {
        let truth = random_wall(9, 20);
        let setup = Setup::default();
        let det = detect(
            &setup.render(&truth),
            &setup.corners(),
            &DetectOptions::new(910.0),
        )
        .unwrap();
        let d: Vec<f64> = det.holds.iter().map(|h| h.x_mm.hypot(h.y_mm)).collect();
        assert!(d.windows(2).all(|p| p[0] <= p[1]));
        assert_eq!(det.holds[0].id, "H1");
    }

    #[test]
    fn empty_wall_has_no_holds() {
        let setup = Setup {
            noise_mm: 3.0,
            missing: 0.2,
            ..Setup::default()
        };
        let det = detect(
            &setup.render(&[]),
            &setup.corners(),
            &DetectOptions::new(910.0),
        )
        .unwrap();
        assert!(det.holds.is_empty(), "invented {:?}", det.holds);
        assert!((det.wall_depth_mm - 1250.0).abs() < 1.0);
    }

    #[test]
    fn paper_cells_method_finds_one_hold_per_occupied_cell() {
        // Holds at cell centres, one per cell: the cell method sees each once; its nearest
        // pixel lies on the ring, so it is off by up to the ring radius plus parallax.
        let cell = 910.0 / 11.0;
        let truth: Vec<[f64; 2]> = [(1, 1), (3, 7), (5, 5), (9, 2), (7, 9)]
            .iter()
            .map(|&(i, j)| [(i as f64 + 0.5) * cell, (j as f64 + 0.5) * cell])
            .collect();
        let setup = Setup::default();
        let opt = DetectOptions {
            method: Method::Cells,
            ..DetectOptions::new(910.0)
        };
        let det = detect(&setup.render(&truth), &setup.corners(), &opt).unwrap();
        assert_eq!(det.holds.len(), truth.len());
        for t in &truth {
            let best = det
                .holds
                .iter()
                .map(|h| (h.x_mm - t[0]).hypot(h.y_mm - t[1]))
                .fold(f64::INFINITY, f64::min);
            // Ring radius + wire (14.5 mm) + parallax at the board's edge (≈ 8 mm).
            assert!(best < 25.0, "{t:?}: {best}");
        }
    }

    #[test]
    fn eq_6_2_maps_corners() {
        let c = Corners {
            a: [100.0, 50.0],
            b: [500.0, 50.0],
            c: [100.0, 450.0],
            d: [500.0, 450.0],
        };
        assert_eq!(eq_6_2(&c, 910.0, 910.0, [100.0, 50.0]), [0.0, 0.0]);
        assert_eq!(eq_6_2(&c, 910.0, 910.0, [500.0, 450.0]), [910.0, 910.0]);
    }

    #[test]
    fn corners_parse_and_reject() {
        let c = parse_corners("1,2;3,4;5,6;7,8").unwrap();
        assert_eq!(c.d, [7.0, 8.0]);
        assert!(parse_corners("1,2;3,4;5,6").is_err());
        assert!(parse_corners("1,2;3,x;5,6;7,8").is_err());
    }

    #[test]
    fn png_round_trip() {
        let setup = Setup {
            width_px: 64,
            height_px: 48,
            ..Setup::default()
        };
        let img = setup.render(&[[455.0, 455.0]]);
        let dir = std::env::temp_dir().join(format!("climb_detect_png_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("d.png");
        std::fs::write(&p, img.to_png_bytes()).unwrap();
        assert_eq!(DepthImage::from_png(&p).unwrap(), img);
    }
}
