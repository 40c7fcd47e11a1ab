//! `climb detect` on a synthetic Kinect depth image (pinhole camera square on to the wall,
//! ring holds, a few mm of noise and missing pixels): every hold found, none invented, each
//! within 5 mm, and the output is `[[wall.holds]]` TOML numbered by distance from A (§6.3.3).

use climb_plan::detect::synthetic::Setup;
use std::process::Command;

/// Issue #3: each detected hold within 5 mm of the true one.
const POSITION_TOL_MM: f64 = 5.0;

fn climb() -> Command {
    Command::new(env!("CARGO_BIN_EXE_climb"))
}

fn tmpdir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("climb_plan_detect_{tag}_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn read_holds(path: &std::path::Path) -> Vec<(String, f64, f64)> {
    // The file is `[[wall.holds]]` tables of `id`, `x_mm`, `y_mm`, one key a line.
    let text = std::fs::read_to_string(path).unwrap();
    let mut out: Vec<(String, f64, f64)> = Vec::new();
    for line in text.lines().map(str::trim) {
        if line == "[[wall.holds]]" {
            out.push((String::new(), f64::NAN, f64::NAN));
        } else if let Some((k, v)) = line.split_once(" = ") {
            let h = out.last_mut().expect("key before the first table");
            match k {
                "id" => h.0 = v.trim_matches('"').to_string(),
                "x_mm" => h.1 = v.parse().unwrap(),
                "y_mm" => h.2 = v.parse().unwrap(),
                _ => panic!("unexpected key {k}"),
            }
        }
    }
    out
}

#[test]
fn detect_pegboard_like_wall_from_png() {
    let truth: Vec<[f64; 2]> = (0..6)
        .flat_map(|i| {
            (0..5).map(move |j| {
                [
                    280.0 + 70.0 * j as f64 + 35.0 * (i % 2) as f64,
                    105.0 + 140.0 * i as f64,
                ]
            })
        })
        .collect();
    let setup = Setup {
        noise_mm: 3.0,
        missing: 0.05,
        seed: 7,
        ..Setup::default()
    };
    let dir = tmpdir("png");
    let png = dir.join("depth.png");
    std::fs::write(&png, setup.render(&truth).to_png_bytes()).unwrap();
    // The renderer's corner file beside the image.
    let c = setup.corners();
    let json = serde_json::json!({ "corners_px": { "A": c.a, "B": c.b, "C": c.c, "D": c.d }, "side_mm": 910.0 });
    std::fs::write(dir.join("depth.corners.json"), json.to_string()).unwrap();
    let out = dir.join("holds.toml");
    let r = climb()
        .args([
            "detect",
            png.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        r.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&r.stderr)
    );
    let holds = read_holds(&out);
    assert_eq!(holds.len(), truth.len(), "found {holds:?}");
    for t in &truth {
        let d = holds
            .iter()
            .map(|h| (h.1 - t[0]).hypot(h.2 - t[1]))
            .fold(f64::INFINITY, f64::min);
        assert!(
            d <= POSITION_TOL_MM,
            "hold {t:?}: nearest detection {d:.2} mm away"
        );
    }
    // §6.3.3 numbering: H1 nearest A, increasing distance.
    for (k, h) in holds.iter().enumerate() {
        assert_eq!(h.0, format!("H{}", k + 1));
    }
    let dist: Vec<f64> = holds.iter().map(|h| h.1.hypot(h.2)).collect();
    assert!(dist.windows(2).all(|w| w[0] <= w[1]));

    // The same with the corners on the command line and snapping to the 35 mm grid.
    let corners = format!(
        "{},{};{},{};{},{};{},{}",
        c.a[0], c.a[1], c.b[0], c.b[1], c.c[0], c.c[1], c.d[0], c.d[1]
    );
    let out2 = dir.join("snapped.toml");
    let r = climb()
        .args([
            "detect",
            png.to_str().unwrap(),
            "--corners",
            &corners,
            "--side-mm",
            "910",
            "--snap-mm",
            "35",
            "--out",
            out2.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(r.status.success());
    let snapped = read_holds(&out2);
    for t in &truth {
        assert!(
            snapped.iter().any(|h| h.1 == t[0] && h.2 == t[1]),
            "{t:?} missing after snapping"
        );
    }
}

#[test]
fn detect_without_corners_is_bad_input() {
    let dir = tmpdir("nocorners");
    let png = dir.join("d.png");
    std::fs::write(&png, Setup::default().render(&[]).to_png_bytes()).unwrap();
    let r = climb()
        .args(["detect", png.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("--corners"));
}
