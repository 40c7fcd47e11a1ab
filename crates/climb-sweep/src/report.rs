//! The report of a sweep: the success rate against each varied parameter, with Wilson score
//! intervals, as a text table and a PNG plot.

use crate::error::SweepError;
use crate::exec::Row;
use crate::file::{Sweep, Variation};
use std::path::Path;

/// z of a two-sided 95 % normal interval.
pub const Z95: f64 = 1.959_963_984_540_054;

/// Distinct values of a parameter drawn from a distribution are grouped into this many
/// equal-width bins.
pub const BINS: usize = 8;

/// The Wilson score interval of `successes` out of `n` at normal quantile `z`:
/// (p̂ + z²/2n ± z·√(p̂(1−p̂)/n + z²/4n²)) / (1 + z²/n). Unlike p̂ ± z·√(p̂(1−p̂)/n) it stays
/// inside [0, 1] and is not empty at 0 or n successes. `(0, 1)` for n = 0.
pub fn wilson(successes: u64, n: u64, z: f64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let n_f = n as f64;
    let p = successes as f64 / n_f;
    let z2 = z * z;
    let denom = 1.0 + z2 / n_f;
    let centre = (p + z2 / (2.0 * n_f)) / denom;
    let half = z / denom * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// One group of runs: those with a parameter value in [lo, hi] (lo = hi for a listed value).
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    pub lo: f64,
    pub hi: f64,
    pub runs: u64,
    pub successes: u64,
    pub rate: f64,
    pub ci_lo: f64,
    pub ci_hi: f64,
}

/// Success against one parameter.
#[derive(Debug, Clone)]
pub struct Curve {
    pub parameter: String,
    pub groups: Vec<Group>,
}

fn group(lo: f64, hi: f64, rows: &[&Row]) -> Group {
    let runs = rows.len() as u64;
    let successes = rows.iter().filter(|r| r.success()).count() as u64;
    let (ci_lo, ci_hi) = wilson(successes, runs, Z95);
    Group {
        lo,
        hi,
        runs,
        successes,
        rate: if runs > 0 {
            successes as f64 / runs as f64
        } else {
            f64::NAN
        },
        ci_lo,
        ci_hi,
    }
}

/// The success rate against each varied parameter: by listed value, or in [`BINS`] bins of a
/// drawn one. Other parameters are marginalised (every run counts in each curve).
pub fn curves(sweep: &Sweep, rows: &[Row]) -> Vec<Curve> {
    sweep
        .parameters
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let groups = match &p.variation {
                Variation::Values(values) => {
                    let mut distinct: Vec<f64> = values.clone();
                    distinct.sort_by(f64::total_cmp);
                    distinct.dedup();
                    distinct
                        .iter()
                        .map(|v| {
                            let g: Vec<&Row> = rows.iter().filter(|r| r.values[k] == *v).collect();
                            group(*v, *v, &g)
                        })
                        .collect()
                }
                _ => {
                    let lo = rows
                        .iter()
                        .map(|r| r.values[k])
                        .fold(f64::INFINITY, f64::min);
                    let hi = rows
                        .iter()
                        .map(|r| r.values[k])
                        .fold(f64::NEG_INFINITY, f64::max);
                    if !lo.is_finite() {
                        Vec::new()
                    } else {
                        let w = ((hi - lo) / BINS as f64).max(f64::MIN_POSITIVE);
                        (0..BINS)
                            .map(|b| {
                                let a = lo + w * b as f64;
                                let z = if b + 1 == BINS { hi } else { a + w };
                                let g: Vec<&Row> = rows
                                    .iter()
                                    .filter(|r| {
                                        let v = r.values[k];
                                        v >= a && (v < z || (b + 1 == BINS && v <= z))
                                    })
                                    .collect();
                                group(a, z, &g)
                            })
                            .filter(|g| g.runs > 0)
                            .collect()
                    }
                }
            };
            Curve {
                parameter: p.name.clone(),
                groups,
            }
        })
        .collect()
}

/// The curves as a text table.
pub fn table(rows: &[Row], curves: &[Curve]) -> String {
    let ok = rows.iter().filter(|r| r.success()).count();
    let (lo, hi) = wilson(ok as u64, rows.len() as u64, Z95);
    let mut s = format!(
        "{} runs, {} succeeded ({:.1} %, 95 % Wilson interval {:.1}–{:.1} %)\n",
        rows.len(),
        ok,
        100.0 * ok as f64 / rows.len().max(1) as f64,
        100.0 * lo,
        100.0 * hi
    );
    for c in curves {
        s.push_str(&format!(
            "\n{:>22}  {:>5}  {:>5}  {:>7}  {:>15}\n",
            c.parameter, "runs", "ok", "rate %", "95 % CI %"
        ));
        for g in &c.groups {
            let value = if g.lo == g.hi {
                format!("{}", g.lo)
            } else {
                format!("{:.4}–{:.4}", g.lo, g.hi)
            };
            s.push_str(&format!(
                "{:>22}  {:>5}  {:>5}  {:>7.1}  {:>6.1} – {:>5.1}\n",
                value,
                g.runs,
                g.successes,
                100.0 * g.rate,
                100.0 * g.ci_lo,
                100.0 * g.ci_hi
            ));
        }
    }
    let mut causes: std::collections::BTreeMap<String, usize> = Default::default();
    for r in rows.iter().filter(|r| !r.success()) {
        *causes.entry(cause_kind(&r.failure)).or_default() += 1;
    }
    if !causes.is_empty() {
        s.push_str("\nfailure causes (numbers as #):\n");
        for (c, n) in causes {
            s.push_str(&format!("{n:>6}  {c}\n"));
        }
    }
    s
}

/// A failure cause with its numbers replaced by `#`, so causes that differ only in a time or
/// a distance count together.
pub fn cause_kind(failure: &str) -> String {
    let mut out = String::new();
    let mut in_number = false;
    for c in failure.chars() {
        let digit = c.is_ascii_digit() || (in_number && matches!(c, '.' | 'e' | '-'));
        if digit && !in_number {
            out.push('#');
        } else if !digit {
            out.push(c);
        }
        in_number = digit;
    }
    out
}

static FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// The curves as a PNG: one panel per parameter, the success rate with its 95 % interval.
pub fn plot_png(
    title: &str,
    curves: &[Curve],
    path_for_errors: &Path,
) -> Result<Vec<u8>, SweepError> {
    use plotters::prelude::*;
    let err = |e: &dyn std::fmt::Display| SweepError::Plot {
        path: path_for_errors.to_path_buf(),
        message: e.to_string(),
    };
    let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    let panels = curves.len().max(1);
    let (w, h) = (560u32 * panels as u32, 480u32);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let root = root
            .titled(title, ("sans-serif", 22))
            .map_err(|e| err(&e))?;
        let areas = root.split_evenly((1, panels));
        for (c, area) in curves.iter().zip(areas.iter()) {
            let xs: Vec<f64> = c.groups.iter().map(|g| 0.5 * (g.lo + g.hi)).collect();
            let (mut lo, mut hi) = xs
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                    (a.min(*x), b.max(*x))
                });
            if !lo.is_finite() {
                (lo, hi) = (0.0, 1.0);
            }
            let pad = ((hi - lo) * 0.08).max(1e-3 * hi.abs().max(1.0));
            let mut chart = ChartBuilder::on(area)
                .margin(16)
                .x_label_area_size(44)
                .y_label_area_size(56)
                .build_cartesian_2d((lo - pad)..(hi + pad), 0.0..105.0)
                .map_err(|e| err(&e))?;
            chart
                .configure_mesh()
                .x_desc(c.parameter.as_str())
                .y_desc("success rate (%), 95 % Wilson interval")
                .label_style(("sans-serif", 14))
                .draw()
                .map_err(|e| err(&e))?;
            let blue = RGBColor(40, 70, 200);
            // Error bars by hand (plotters' ErrorBar needs a feature the tree does not build):
            // the interval as a vertical line with caps, the rate as a dot.
            let cap = 0.01 * (hi - lo + 2.0 * pad);
            chart
                .draw_series(c.groups.iter().zip(&xs).flat_map(|(g, x)| {
                    let (a, b) = (100.0 * g.ci_lo, 100.0 * g.ci_hi);
                    [
                        PathElement::new(vec![(*x, a), (*x, b)], blue.stroke_width(2)),
                        PathElement::new(vec![(x - cap, a), (x + cap, a)], blue.stroke_width(2)),
                        PathElement::new(vec![(x - cap, b), (x + cap, b)], blue.stroke_width(2)),
                    ]
                }))
                .map_err(|e| err(&e))?;
            chart
                .draw_series(
                    c.groups
                        .iter()
                        .zip(&xs)
                        .map(|(g, x)| Circle::new((*x, 100.0 * g.rate), 5, blue.filled())),
                )
                .map_err(|e| err(&e))?;
            chart
                .draw_series(LineSeries::new(
                    c.groups.iter().zip(&xs).map(|(g, x)| (*x, 100.0 * g.rate)),
                    blue.stroke_width(2),
                ))
                .map_err(|e| err(&e))?;
        }
        root.present().map_err(|e| err(&e))?;
    }
    let img = image::RgbImage::from_raw(w, h, buf).ok_or_else(|| err(&"image buffer size"))?;
    let mut png = std::io::Cursor::new(Vec::new());
    img.write_to(&mut png, image::ImageFormat::Png)
        .map_err(|e| err(&e))?;
    Ok(png.into_inner())
}

/// Report on a results folder: the table (returned) and `report.png` in the folder.
pub fn report(dir: &Path) -> Result<String, SweepError> {
    let (sweep, rows) = crate::exec::read_rows(dir)?;
    let curves = curves(&sweep, &rows);
    let path = dir.join("report.png");
    let name = sweep
        .path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let png = plot_png(
        &format!("{name}: success rate, {} runs", rows.len()),
        &curves,
        &path,
    )?;
    crate::exec::write_atomic(&path, &png)?;
    Ok(table(&rows, &curves))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Wilson intervals against published values (Newcombe 1998, table I: 81/263 gives
    /// 0.2553–0.3662; 0/10 gives 0–0.2775).
    #[test]
    fn causes_count_together() {
        assert_eq!(
            cause_kind("motion at t = 41.40 s: stays 5.383e-3 m from H12"),
            "motion at t = # s: stays # m from H#"
        );
    }

    #[test]
    fn wilson_reference() {
        let (lo, hi) = wilson(81, 263, Z95);
        assert!(
            (lo - 0.2553).abs() < 5e-4 && (hi - 0.3662).abs() < 5e-4,
            "{lo} {hi}"
        );
        let (lo, hi) = wilson(0, 10, Z95);
        assert!(lo == 0.0 && (hi - 0.2775).abs() < 5e-4, "{lo} {hi}");
    }
}
