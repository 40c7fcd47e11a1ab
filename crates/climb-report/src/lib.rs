//! Reports on a run: the centre-of-gravity plot, and golden-trace comparison for regression
//! tests (where two CoG traces first diverge, and by how much on each axis).

use climb_scene::{WallGeometry, WorldHold};
use std::fmt;
use std::path::{Path, PathBuf};

/// Errors of the report crate.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("cannot read `{}`: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}:{line}: {message}", path.display())]
    Format {
        path: PathBuf,
        line: usize,
        message: String,
    },
    #[error("cannot draw `{}`: {message}", path.display())]
    Plot { path: PathBuf, message: String },
}

/// A centre-of-gravity trace: times (s) and world positions (m).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CogTrace {
    pub t_s: Vec<f64>,
    pub cog_m: Vec<[f64; 3]>,
}

/// The CSV header of a CoG trace (also the first four columns of a run's `trace.csv`).
pub const COG_HEADER: [&str; 4] = ["t_s", "cog_x_m", "cog_y_m", "cog_z_m"];

impl CogTrace {
    /// Read the `t_s, cog_x_m, cog_y_m, cog_z_m` columns of a CSV file (a golden trace or a
    /// run's `trace.csv`; other columns are ignored).
    pub fn read_csv(path: &Path) -> Result<CogTrace, ReportError> {
        let text = std::fs::read_to_string(path).map_err(|source| ReportError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let fmt_err = |line: usize, message: String| ReportError::Format {
            path: path.to_path_buf(),
            line,
            message,
        };
        let mut lines = text.lines();
        let header: Vec<&str> = lines
            .next()
            .ok_or_else(|| fmt_err(1, "empty file".into()))?
            .split(',')
            .map(str::trim)
            .collect();
        let cols: Vec<usize> = COG_HEADER
            .iter()
            .map(|name| {
                header
                    .iter()
                    .position(|h| h == name)
                    .ok_or_else(|| fmt_err(1, format!("no column `{name}`")))
            })
            .collect::<Result<_, _>>()?;
        let mut trace = CogTrace::default();
        for (i, line) in lines.enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let fields: Vec<&str> = line.split(',').collect();
            let mut v = [0.0; 4];
            for (k, &c) in cols.iter().enumerate() {
                let f = fields
                    .get(c)
                    .ok_or_else(|| fmt_err(i + 2, format!("missing column `{}`", COG_HEADER[k])))?;
                v[k] = f.trim().parse().map_err(|_| {
                    fmt_err(
                        i + 2,
                        format!(
                            "`{}` is not a number in column `{}`",
                            f.trim(),
                            COG_HEADER[k]
                        ),
                    )
                })?;
            }
            trace.t_s.push(v[0]);
            trace.cog_m.push([v[1], v[2], v[3]]);
        }
        Ok(trace)
    }

    /// The trace as CSV text with [`COG_HEADER`] (round-trippable: 17 significant digits).
    pub fn to_csv(&self) -> String {
        let mut s = COG_HEADER.join(",");
        s.push('\n');
        for (t, c) in self.t_s.iter().zip(&self.cog_m) {
            s.push_str(&format!(
                "{t:.6},{:.17e},{:.17e},{:.17e}\n",
                c[0], c[1], c[2]
            ));
        }
        s
    }

    /// Every `k`-th sample (k ≥ 1), keeping the last one.
    pub fn every(&self, k: usize) -> CogTrace {
        let k = k.max(1);
        let mut out = CogTrace::default();
        for i in (0..self.t_s.len()).filter(|i| i % k == 0 || *i + 1 == self.t_s.len()) {
            out.t_s.push(self.t_s[i]);
            out.cog_m.push(self.cog_m[i]);
        }
        out
    }

    /// Linear interpolation of the CoG at time `t` (clamped to the ends); `None` when empty.
    pub fn at(&self, t: f64) -> Option<[f64; 3]> {
        let n = self.t_s.len();
        if n == 0 {
            return None;
        }
        if t <= self.t_s[0] {
            return Some(self.cog_m[0]);
        }
        if t >= self.t_s[n - 1] {
            return Some(self.cog_m[n - 1]);
        }
        let k = self.t_s.partition_point(|x| *x <= t) - 1;
        let s = (t - self.t_s[k]) / (self.t_s[k + 1] - self.t_s[k]);
        let (a, b) = (self.cog_m[k], self.cog_m[k + 1]);
        Some([
            a[0] + s * (b[0] - a[0]),
            a[1] + s * (b[1] - a[1]),
            a[2] + s * (b[2] - a[2]),
        ])
    }
}

/// How far an actual trace may stray from its golden one.
#[derive(Debug, Clone, Copy)]
pub struct Tolerance {
    /// Largest allowed distance per axis, m.
    pub position_m: f64,
    /// Largest allowed difference in duration, s.
    pub duration_s: f64,
}

/// Per-axis largest error and where it happened.
#[derive(Debug, Clone, Copy, Default)]
pub struct AxisError {
    pub max_m: f64,
    pub at_t_s: f64,
}

/// The result of comparing a trace with its golden.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// Time and sample index of the first golden sample outside the tolerance, if any.
    pub first_divergence: Option<(f64, usize, [f64; 3])>,
    pub per_axis: [AxisError; 3],
    pub golden_duration_s: f64,
    pub actual_duration_s: f64,
    pub tolerance: Tolerance,
}

impl Comparison {
    /// Whether the trace is within tolerance everywhere.
    pub fn passed(&self) -> bool {
        self.first_divergence.is_none()
            && (self.golden_duration_s - self.actual_duration_s).abs() <= self.tolerance.duration_s
    }
}

impl fmt::Display for Comparison {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let axes = ["x", "y", "z"];
        match self.first_divergence {
            Some((t, i, d)) => writeln!(
                f,
                "traces first diverge at t = {t:.3} s (golden sample {i}): error ({:.3}, {:.3}, {:.3}) mm exceeds {:.3} mm",
                d[0] * 1e3,
                d[1] * 1e3,
                d[2] * 1e3,
                self.tolerance.position_m * 1e3
            )?,
            None => writeln!(
                f,
                "traces agree within {:.3} mm",
                self.tolerance.position_m * 1e3
            )?,
        }
        write!(f, "largest error per axis:")?;
        for (a, e) in axes.iter().zip(&self.per_axis) {
            write!(f, " {a} {:.4} mm at {:.3} s;", e.max_m * 1e3, e.at_t_s)?;
        }
        write!(
            f,
            " duration golden {:.3} s, actual {:.3} s",
            self.golden_duration_s, self.actual_duration_s
        )
    }
}

/// Compare `actual` against `golden` at the golden's sample times (actual interpolated).
pub fn compare(golden: &CogTrace, actual: &CogTrace, tolerance: Tolerance) -> Comparison {
    let mut per_axis = [AxisError::default(); 3];
    let mut first = None;
    for (i, (t, g)) in golden.t_s.iter().zip(&golden.cog_m).enumerate() {
        let Some(a) = actual.at(*t) else { break };
        let d = [a[0] - g[0], a[1] - g[1], a[2] - g[2]];
        for k in 0..3 {
            if d[k].abs() > per_axis[k].max_m {
                per_axis[k] = AxisError {
                    max_m: d[k].abs(),
                    at_t_s: *t,
                };
            }
        }
        if first.is_none() && d.iter().any(|e| e.abs() > tolerance.position_m) {
            first = Some((*t, i, d));
        }
    }
    Comparison {
        first_divergence: first,
        per_axis,
        golden_duration_s: golden.t_s.last().copied().unwrap_or(0.0),
        actual_duration_s: actual.t_s.last().copied().unwrap_or(0.0),
        tolerance,
    }
}

/// What the CoG plot draws besides the trace.
pub struct PlotContext<'a> {
    pub title: &'a str,
    pub wall: &'a WallGeometry,
    pub holds: &'a [WorldHold],
    /// Hold ids drawn highlighted (the route's right-hand holds).
    pub highlight: &'a [String],
}

static FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

fn plot_err(path: &Path, e: impl fmt::Display) -> ReportError {
    ReportError::Plot {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Size of the CoG plot, pixels, and the width of its left panel (the coordinates over time).
const PLOT_PX: (u32, u32) = (1280, 560);
const PLOT_LEFT_PX: u32 = 760;

/// The plot's drawing area and the error its drawing returns.
type Area<'b> =
    plotters::drawing::DrawingArea<plotters::backend::BitMapBackend<'b>, plotters::coord::Shift>;
type DrawResult<T> = Result<T, Box<dyn std::error::Error>>;

/// Draw the CoG plot as PNG bytes: on the left x, y, z of the CoG against time; on the right
/// the wall (mm, as the climber sees it) with its holds and the CoG path projected onto it.
pub fn cog_plot_png(
    trace: &CogTrace,
    ctx: &PlotContext,
    path_for_errors: &Path,
) -> Result<Vec<u8>, ReportError> {
    let (w, h) = PLOT_PX;
    let buf = draw_cog_plot(trace, ctx).map_err(|e| plot_err(path_for_errors, e))?;
    let img = image::RgbImage::from_raw(w, h, buf)
        .ok_or_else(|| plot_err(path_for_errors, "plot buffer has the wrong size"))?;
    let mut png = std::io::Cursor::new(Vec::new());
    img.write_to(&mut png, image::ImageFormat::Png)
        .map_err(|e| plot_err(path_for_errors, e))?;
    Ok(png.into_inner())
}

/// The CoG plot as RGB pixels, [`PLOT_PX`] in size.
fn draw_cog_plot(trace: &CogTrace, ctx: &PlotContext) -> DrawResult<Vec<u8>> {
    use plotters::prelude::*;
    let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    let (w, h) = PLOT_PX;
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let root = root.titled(ctx.title, ("sans-serif", 22))?;
        let (left, right) = root.split_horizontally(PLOT_LEFT_PX);
        draw_coordinates(&left, trace)?;
        draw_wall(&right, trace, ctx)?;
        root.present()?;
    }
    Ok(buf)
}

/// The left panel: the three coordinates over time, relative to their start so all fit one
/// axis.
fn draw_coordinates(area: &Area, trace: &CogTrace) -> DrawResult<()> {
    use plotters::prelude::*;
    let t_end = trace.t_s.last().copied().unwrap_or(1.0).max(1e-3);
    let start = trace.cog_m.first().copied().unwrap_or([0.0; 3]);
    let rel: Vec<[f64; 3]> = trace
        .cog_m
        .iter()
        .map(|c| {
            [
                (c[0] - start[0]) * 1e3,
                (c[1] - start[1]) * 1e3,
                (c[2] - start[2]) * 1e3,
            ]
        })
        .collect();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for c in &rel {
        for v in c {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
    }
    if !lo.is_finite() {
        (lo, hi) = (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(0.5);
    let mut chart = ChartBuilder::on(area)
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc("CoG change from start (mm)")
        .label_style(("sans-serif", 14))
        .draw()?;
    let colors = [
        RGBColor(200, 40, 40),
        RGBColor(40, 140, 40),
        RGBColor(40, 70, 200),
    ];
    for (k, name) in ["x (along the wall)", "y (away from the wall: −)", "z (up)"]
        .iter()
        .enumerate()
    {
        let color = colors[k];
        chart
            .draw_series(LineSeries::new(
                trace.t_s.iter().zip(&rel).map(|(t, c)| (*t, c[k])),
                color.stroke_width(2),
            ))?
            .label(*name)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()?;
    Ok(())
}

/// The right panel: the wall in wall coordinates (mm from the top-left corner, y down), its
/// holds, and the CoG path from its start (green) to its end (blue).
fn draw_wall(area: &Area, trace: &CogTrace, ctx: &PlotContext) -> DrawResult<()> {
    use plotters::prelude::*;
    let wall = ctx.wall;
    let (width_mm, height_mm) = (wall.width_m * 1e3, wall.height_m * 1e3);
    let mut board = ChartBuilder::on(area)
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..width_mm, height_mm..0.0)?;
    board
        .configure_mesh()
        .disable_mesh()
        .x_desc("x on the wall (mm)")
        .y_desc("y on the wall, down (mm)")
        .label_style(("sans-serif", 13))
        .draw()?;
    board.draw_series(std::iter::once(Rectangle::new(
        [(0.0, 0.0), (width_mm, height_mm)],
        RGBColor(222, 196, 150).filled(),
    )))?;
    for hold in ctx.holds {
        let on_route = ctx.highlight.contains(&hold.id);
        let style = if on_route {
            RGBColor(220, 60, 20).filled()
        } else {
            RGBColor(90, 90, 100).filled()
        };
        board.draw_series(std::iter::once(Circle::new(
            (hold.wall_mm[0], hold.wall_mm[1]),
            if on_route { 6 } else { 4 },
            style,
        )))?;
        board.draw_series(std::iter::once(Text::new(
            hold.id.clone(),
            (hold.wall_mm[0] + 9.0, hold.wall_mm[1] - 6.0),
            ("sans-serif", 11),
        )))?;
    }
    let path: Vec<(f64, f64)> = trace
        .cog_m
        .iter()
        .map(|c| (c[0] * 1e3, (wall.top_m() - c[2]) * 1e3))
        .collect();
    board.draw_series(LineSeries::new(
        path.clone(),
        RGBColor(30, 60, 200).stroke_width(3),
    ))?;
    if let (Some(a), Some(b)) = (path.first(), path.last()) {
        board.draw_series([
            Circle::new(*a, 5, GREEN.filled()),
            Circle::new(*b, 5, BLUE.filled()),
        ])?;
    }
    Ok(())
}
