//! `climb render` and `climb depth` from the outside: reference images on both CPU backends,
//! the depth image's format and corner file, and bad input.
//!
//! Reference images live in `tests/golden/render/`; a failing comparison writes
//! `<name>-actual.png` and `<name>-difference.png` beside the reference. Bless new references
//! with `UPDATE_GOLDEN=1 cargo test --release -p climb-cli --test render_cli`.

use climb_render::image::{self, GenericImageView};
use climb_render::snapshot::{self, Tolerance};
use std::path::PathBuf;
use std::process::{Command, Output};

mod support;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn climb(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_climb"))
        .args(args)
        .current_dir(repo())
        .output()
        .expect("climb runs")
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("climb-render-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Whether a failed run means "this machine has no such adapter": then the test is skipped,
/// except under CI (`CI=true`), where it fails.
fn no_adapter(out: &Output, what: &str) -> bool {
    let err = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() && err.contains("no graphics adapter found") {
        if support::strict() {
            panic!("strict (CI or CLIMB_STRICT) and {what} found no adapter: {err}");
        }
        eprintln!("skipped {what}: {err}");
        return true;
    }
    false
}

/// Reference-image tolerance: a pixel differs when a channel is more than 16/255 off, and at
/// most 0.01 % of the pixels (7 of 320 × 240) may differ. Set by measurement on Mesa 22.3.6:
/// lavapipe (Vulkan) and llvmpipe (GL) renders differ in 1 pixel by 1/255; one ring fewer on
/// the board changes 38 pixels beyond the threshold, which
/// `reference_tolerance_sees_one_missing_ring` checks stays caught.
const IMAGE_TOL: Tolerance = Tolerance {
    channel: 16,
    max_fraction: 1e-4,
};

fn render_and_compare(backend: &str) {
    let out_png = scratch(&format!("pegboard-{backend}.png"));
    let out = climb(&[
        "render",
        "scenes/pegboard_rhsa.toml",
        "--time",
        "0",
        "--backend",
        backend,
        "--width",
        "320",
        "--height",
        "240",
        "--cog",
        "--out",
        out_png.to_str().unwrap(),
    ]);
    if no_adapter(&out, &format!("`climb render --backend {backend}`")) {
        return;
    }
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("adapter: "),
        "the adapter is not stated: {err}"
    );
    let img = image::open(&out_png).unwrap();
    assert_eq!(img.dimensions(), (320, 240));
    let reference = repo().join("tests/golden/render/pegboard-320x240.png");
    if let Err(e) = snapshot::check(&reference, &img.into_rgba8(), IMAGE_TOL) {
        panic!("{backend}: {e}");
    }
}

#[test]
fn pegboard_matches_reference_vulkan() {
    render_and_compare("vulkan");
}

#[test]
fn pegboard_matches_reference_gl() {
    render_and_compare("gl");
}

/// At T > 0 the simulator's state is drawn: the hang scene at 0.2 s with its grip forces shows
/// the green arrows (the holds carry the robot's weight, about 15 N), and without `--forces`
/// none.
#[test]
fn render_at_a_time_draws_the_simulated_grip_forces() {
    let green = |forces: bool| -> Option<usize> {
        let png = scratch(&format!("hang-{forces}.png"));
        let mut args = vec![
            "render",
            "scenes/hang.toml",
            "--time",
            "0.2",
            "--width",
            "320",
            "--height",
            "240",
        ];
        if forces {
            args.push("--forces");
        }
        args.extend(["--out", png.to_str().unwrap()]);
        let out = climb(&args);
        if no_adapter(&out, "`climb render`") {
            return None;
        }
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{err}");
        assert!(err.contains("t = 0.200 s"), "{err}");
        let img = image::open(&png).unwrap().into_rgba8();
        Some(
            img.pixels()
                .filter(|p| p[1] as i32 > p[0] as i32 + 80 && p[1] as i32 > p[2] as i32 + 60)
                .count(),
        )
    };
    let (Some(with), Some(without)) = (green(true), green(false)) else {
        return;
    };
    assert_eq!(without, 0, "green pixels without --forces");
    assert!(with >= 40, "only {with} arrow pixels with --forces");
}

/// The tolerance is tight enough to see one ring fewer on the board.
#[test]
fn reference_tolerance_sees_one_missing_ring() {
    let text = std::fs::read_to_string(repo().join("scenes/pegboard_rhsa.toml")).unwrap();
    let urdf = repo().join("urdf/khr3hv.urdf");
    let text = text.replace(
        "\"../urdf/khr3hv.urdf\"",
        &format!("{:?}", urdf.to_str().unwrap()),
    );
    let first = text.find("[[wall.holds]]").unwrap();
    let second = first + 1 + text[first + 1..].find("[[wall.holds]]").unwrap();
    let scene = scratch("one-fewer.toml");
    std::fs::write(&scene, format!("{}{}", &text[..first], &text[second..])).unwrap();
    let out_png = scratch("one-fewer.png");
    let out = climb(&[
        "render",
        scene.to_str().unwrap(),
        "--width",
        "320",
        "--height",
        "240",
        "--cog",
        "--out",
        out_png.to_str().unwrap(),
    ]);
    if no_adapter(&out, "`climb render`") {
        return;
    }
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let reference = image::open(repo().join("tests/golden/render/pegboard-320x240.png"))
        .unwrap()
        .into_rgba8();
    let c = snapshot::compare(
        &image::open(&out_png).unwrap().into_rgba8(),
        &reference,
        IMAGE_TOL.channel,
    );
    let fraction = c.differing as f64 / c.total as f64;
    assert!(
        fraction > IMAGE_TOL.max_fraction,
        "one ring fewer changes only {:.3} % of the pixels",
        100.0 * fraction
    );
    eprintln!(
        "one ring fewer: {:.3} % of the pixels differ",
        100.0 * fraction
    );
}

#[test]
fn depth_writes_kinect_png_and_corner_file() {
    let png = scratch("depth.png");
    let out = climb(&[
        "depth",
        "scenes/pegboard_rhsa.toml",
        "--out",
        png.to_str().unwrap(),
    ]);
    if no_adapter(&out, "`climb depth`") {
        return;
    }
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(&png).unwrap();
    assert_eq!(
        img.color(),
        image::ColorType::L16,
        "the depth PNG must be 16-bit grey"
    );
    let depth = img.into_luma16();
    assert_eq!(depth.dimensions(), (640, 480));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(png.with_file_name("depth.json")).unwrap())
            .unwrap();
    assert_eq!(json["side_mm"], 910.0);
    assert_eq!(json["mirrored_x"], true);
    let corner = |k: &str| {
        [
            json["corners_px"][k][0].as_f64().unwrap(),
            json["corners_px"][k][1].as_f64().unwrap(),
        ]
    };
    let (a, b, c, d) = (corner("A"), corner("B"), corner("C"), corner("D"));
    // Mirrored as the Kinect delivers it: A (top-left as the climber sees it) on the right.
    assert!(
        a[0] > b[0] && c[0] > d[0] && a[1] < c[1] && b[1] < d[1],
        "{a:?} {b:?} {c:?} {d:?}"
    );
    // The pegboard's Kinect looks square on at the board's centre from 1.25 m: the centre
    // pixel reads 1250 mm, and just inside the corners the board is read, just outside (above
    // the board, where nothing is behind it) nothing.
    assert_eq!(depth.get_pixel(320, 240)[0], 1250);
    let at = |p: [f64; 2]| depth.get_pixel(p[0] as u32, p[1] as u32)[0];
    assert!(
        (1250..1500).contains(&at([a[0] - 3.0, a[1] + 3.0])),
        "inside A: {}",
        at([a[0] - 3.0, a[1] + 3.0])
    );
    assert_eq!(at([a[0] + 3.0, a[1] - 3.0]), 0);
    assert!((1250..1500).contains(&at([d[0] + 3.0, d[1] - 3.0])));
    // Intrinsics of the 57° × 43° field of view at 640 × 480.
    let fx = json["intrinsics"]["fx"].as_f64().unwrap();
    assert!((fx - 320.0 / 28.5f64.to_radians().tan()).abs() < 1e-9);
}

/// Detection must put every hold within this distance of the scene's, mm (issue #4's depth
/// round trip, the planner issue's "each within 5 mm").
const ROUND_TRIP_TOL_MM: f64 = 5.0;

/// Depth round trip: the holds `climb detect` finds in `climb depth`'s image of a scene, with
/// the corner file written beside it, are the scene's holds, one for one, each within 5 mm.
#[test]
fn detect_finds_the_scene_holds_in_the_rendered_depth_image() {
    let png = scratch("round-trip.png");
    let out = climb(&[
        "depth",
        "scenes/pegboard_rhsa.toml",
        "--out",
        png.to_str().unwrap(),
    ]);
    if no_adapter(&out, "`climb depth`") {
        return;
    }
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json = png.with_file_name("round-trip.json");
    let det = climb(&[
        "detect",
        png.to_str().unwrap(),
        "--corners-file",
        json.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        det.status.success(),
        "{}",
        String::from_utf8_lossy(&det.stderr)
    );
    let d: serde_json::Value = serde_json::from_slice(&det.stdout).unwrap();
    let found: Vec<[f64; 2]> = d["holds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|h| [h["x_mm"].as_f64().unwrap(), h["y_mm"].as_f64().unwrap()])
        .collect();
    let scene = climb_scene::Scene::from_file(repo().join("scenes/pegboard_rhsa.toml")).unwrap();
    let truth = scene.holds();
    assert_eq!(found.len(), truth.len(), "found {found:?}");
    let mut worst: f64 = 0.0;
    for h in &truth {
        let best = found
            .iter()
            .map(|f| (f[0] - h.x_mm).hypot(f[1] - h.y_mm))
            .fold(f64::INFINITY, f64::min);
        assert!(
            best <= ROUND_TRIP_TOL_MM,
            "{} at ({}, {}): nearest detection {best:.2} mm away",
            h.id,
            h.x_mm,
            h.y_mm
        );
        worst = worst.max(best);
    }
    eprintln!(
        "depth round trip: {} holds, worst {worst:.2} mm",
        truth.len()
    );
}

#[test]
fn bad_input_exits_2_and_writes_nothing() {
    let png = scratch("never.png");
    // A camera whose up direction is its view direction names the key and its place.
    let text = std::fs::read_to_string(repo().join("scenes/pegboard_rhsa.toml")).unwrap();
    let urdf = repo().join("urdf/khr3hv.urdf");
    let text = text.replace(
        "\"../urdf/khr3hv.urdf\"",
        &format!("{:?}", urdf.to_str().unwrap()),
    );
    let scene = scratch("bad-up.toml");
    std::fs::write(&scene, format!("{text}\n[camera]\neye_m = [0.455, -1.6, 0.45]\ntarget_m = [0.455, 0.0, 0.45]\nup = [0.0, 1.0, 0.0]\n")).unwrap();
    let out = climb(&[
        "render",
        scene.to_str().unwrap(),
        "--out",
        png.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("camera.up") && err.contains("bad-up.toml:"),
        "{err}"
    );
    assert!(!png.exists());
    for args in [
        vec!["render", "scenes/missing.toml", "--out"],
        vec!["render", "scenes/pegboard_rhsa.toml", "--time=-1", "--out"],
        vec![
            "render",
            "scenes/pegboard_rhsa.toml",
            "--time",
            "nan",
            "--out",
        ],
        vec!["depth", "scenes/missing.toml", "--out"],
        vec![
            "render",
            "scenes/pegboard_rhsa.toml",
            "--width",
            "40000",
            "--out",
        ],
    ] {
        let mut a = args.clone();
        a.push(png.to_str().unwrap());
        let out = climb(&a);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.lines().last().is_some_and(|l| l.starts_with("error: ")),
            "{args:?}: {err}"
        );
        assert!(!png.exists(), "{args:?} left `{}` behind", png.display());
    }
}
