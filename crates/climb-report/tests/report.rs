//! CoG traces: CSV round trip, divergence reports, and the plot.

use climb_report::{CogTrace, PlotContext, Tolerance, compare};
use std::path::{Path, PathBuf};

fn synthetic(n: usize, bump_at: Option<usize>) -> CogTrace {
    let mut t = CogTrace::default();
    for i in 0..n {
        let s = i as f64 * 0.01;
        let mut c = [0.455 + 0.01 * s, -0.08, 0.35 + 0.02 * s];
        if bump_at.is_some_and(|b| i >= b) {
            c[2] += 0.003;
        }
        t.t_s.push(s);
        t.cog_m.push(c);
    }
    t
}

#[test]
fn csv_round_trip_is_exact() {
    let t = synthetic(50, None);
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR"));
    let p = dir.join("cog_round_trip.csv");
    std::fs::write(&p, t.to_csv()).unwrap();
    let back = CogTrace::read_csv(&p).unwrap();
    assert_eq!(back.cog_m, t.cog_m);
    std::fs::write(&p, "t_s,cog_x_m,cog_y_m\n0,1,2\n").unwrap();
    assert!(
        CogTrace::read_csv(&p)
            .unwrap_err()
            .to_string()
            .contains("no column `cog_z_m`")
    );
    std::fs::write(&p, "t_s,cog_x_m,cog_y_m,cog_z_m\n0,1,2,x\n").unwrap();
    assert!(
        CogTrace::read_csv(&p)
            .unwrap_err()
            .to_string()
            .contains(":2:")
    );
}

#[test]
fn divergence_is_located_and_sized() {
    let tol = Tolerance {
        position_m: 1e-3,
        duration_s: 1e-9,
    };
    let golden = synthetic(100, None);
    assert!(compare(&golden, &golden, tol).passed());
    let bumped = synthetic(100, Some(40));
    let c = compare(&golden, &bumped, tol);
    assert!(!c.passed());
    let (t, i, d) = c.first_divergence.unwrap();
    assert_eq!(i, 40);
    assert!((t - 0.40).abs() < 1e-12 && (d[2] - 0.003).abs() < 1e-12);
    assert!((c.per_axis[2].max_m - 0.003).abs() < 1e-12 && c.per_axis[0].max_m < 1e-12);
    let report = c.to_string();
    assert!(
        report.contains("first diverge at t = 0.400 s") && report.contains("z 3.0000 mm"),
        "{report}"
    );
    // A shorter run is a failure too.
    assert!(!compare(&golden, &synthetic(60, None), tol).passed());
}

/// Columns of `img` (left of `below_x`) holding a pixel within 6 per channel of `rgb`.
fn columns_of(img: &image::RgbImage, rgb: [u8; 3], below_x: u32) -> Vec<u32> {
    (0..below_x.min(img.width()))
        .filter(|&x| {
            (0..img.height()).any(|y| {
                let p = img.get_pixel(x, y).0;
                (0..3).all(|c| p[c].abs_diff(rgb[c]) <= 6)
            })
        })
        .collect()
}

/// The plot shows what it should: 1280 × 560 pixels, mostly drawn on, the x coordinate's
/// trace (red) across the left panel's time axis, and the CoG path (blue) on the wall panel.
#[test]
fn cog_plot_shows_the_trace() {
    let world = climb_scene::World::from_file(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenes/pegboard_rhsa.toml"),
    )
    .unwrap();
    let ctx = PlotContext {
        title: "test",
        wall: &world.wall,
        holds: world.holds.all(),
        highlight: &["H17".to_string()],
    };
    let png =
        climb_report::cog_plot_png(&synthetic(300, None), &ctx, Path::new("cog.png")).unwrap();
    std::fs::write(
        PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("cog_plot_test.png"),
        &png,
    )
    .unwrap();
    let img = image::load_from_memory_with_format(&png, image::ImageFormat::Png)
        .expect("the plot decodes as PNG")
        .to_rgb8();
    assert_eq!(img.dimensions(), (1280, 560));
    let drawn = img.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    let share = drawn as f64 / (1280.0 * 560.0);
    assert!(
        share > 0.2,
        "only {:.1} % of the plot is drawn on",
        100.0 * share
    );
    // The time axis takes the left panel (760 px) less its margins and the y labels (88 px):
    // the trace runs from t = 0 to the end, so its columns span nearly all of that.
    let red = columns_of(&img, [200, 40, 40], 760);
    let span = red.last().unwrap_or(&0) - red.first().unwrap_or(&0);
    assert!(
        span >= 640,
        "the x trace spans {span} px of the 672 px time axis ({} columns)",
        red.len()
    );
    // The legend's translucent box pales the trace where it passes under it (about 200 px).
    assert!(
        red.len() >= 480,
        "the x trace shows in {} columns",
        red.len()
    );
    // On the wall panel the CoG path (3 px wide, 30 mm of travel) is drawn.
    let blue = columns_of(&img, [30, 60, 200], 1280);
    assert!(
        blue.iter().any(|&x| x > 760),
        "no CoG path on the wall panel"
    );
}
