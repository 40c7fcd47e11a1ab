//! `climb wall` and the generators of `climb_scene::walls` (issue 10, "walls for users'
//! studies"): every wall is a valid scene that reads back identically, is the same for the same
//! seed and different for another, keeps its holds on the grid and on the board, one to a hole,
//! and has a start at the bottom and a top row inside the planner's goal band.

use climb_scene::walls::{self, HoldCount, LadderPattern, RandomWall};
use climb_scene::{HoldSpec, Scene};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn urdf() -> PathBuf {
    repo().join("urdf/khr3hv.urdf")
}

fn tmp(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("wall_cli")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn climb(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_climb"))
        .args(args)
        .current_dir(repo())
        .output()
        .expect("climb runs")
}

fn pegboard() -> Scene {
    Scene::from_file(repo().join("scenes/pegboard_rhsa.toml")).unwrap()
}

const SEEDS: std::ops::Range<u64> = 0..8;

/// Every wall of every generator for the test seeds, with a label.
fn all_walls() -> Vec<(String, Scene)> {
    let mut out = Vec::new();
    let base = pegboard();
    for seed in SEEDS {
        out.push((
            format!("perturbed/{seed}"),
            walls::perturbed_pegboard(&base, 0.3, 2, seed, &urdf()).unwrap(),
        ));
        out.push((
            format!("random/{seed}"),
            walls::random_wall(&RandomWall::default(), seed, &urdf()).unwrap(),
        ));
        for p in [
            LadderPattern::Pairs,
            LadderPattern::Staggered,
            LadderPattern::Triples,
        ] {
            out.push((
                format!("ladder-{}/{seed}", p.name()),
                walls::ladder(1500.0, 70.0, p, seed, &urdf()).unwrap(),
            ));
        }
    }
    out
}

/// Grid index of a coordinate, asserting it is exactly on the grid.
fn hole(label: &str, v: f64, pitch: f64) -> i64 {
    let k = (v / pitch).round();
    assert!(
        (k * pitch - v).abs() < 1e-9,
        "{label}: {v} mm is off the {pitch} mm grid"
    );
    k as i64
}

#[test]
fn every_generated_wall_reads_back_identically() {
    let path = Path::new("/some/folder/wall.toml");
    for (label, mut scene) in all_walls() {
        let text = walls::to_toml(&scene).unwrap();
        let back =
            Scene::from_str_at(&text, path).unwrap_or_else(|e| panic!("{label}: {e}\n{text}"));
        scene.path = path.to_path_buf();
        assert_eq!(back, scene, "{label}: the round trip changed the scene");
        assert!(scene.robot.start_holds.is_empty() && scene.simulation.trajectory.is_none());
    }
    // The shipped scenes too, with all their keys.
    for name in ["pegboard", "hang", "reach"] {
        let s = Scene::from_file(repo().join(format!("scenes/{name}.toml"))).unwrap();
        let back = Scene::from_str_at(&walls::to_toml(&s).unwrap(), &s.path).unwrap();
        assert_eq!(back, s, "{name}");
    }
}

#[test]
fn holds_are_on_the_grid_on_the_board_one_to_a_hole_with_a_start_and_a_top_row() {
    for (label, scene) in all_walls() {
        let w = &scene.wall;
        let p = w.hole_pitch_mm;
        let mut seen = BTreeSet::new();
        for h in &w.holds {
            let (i, j) = (hole(&label, h.x_mm, p), hole(&label, h.y_mm, p));
            assert!(seen.insert((i, j)), "{label}: two holds in hole {i},{j}");
            // One hole of margin from every edge.
            assert!(
                h.x_mm >= p && h.x_mm <= w.width_mm - p && h.y_mm >= p && h.y_mm <= w.height_mm - p,
                "{label}: ({}, {}) within a hole of the edge",
                h.x_mm,
                h.y_mm
            );
        }
        let top = w.holds.iter().map(|h| h.y_mm).fold(f64::MAX, f64::min);
        let low = w.holds.iter().map(|h| h.y_mm).fold(f64::MIN, f64::max);
        let top_row = w.holds.iter().filter(|h| h.y_mm <= top + p / 2.0).count();
        // A perturbed pegboard's top row may be one hold moved up; the others keep a pair.
        let want = if label.starts_with("perturbed") { 1 } else { 2 };
        assert!(
            top <= scene.planning.top_margin_mm && top_row >= want,
            "{label}: top row at {top} mm with {top_row} holds"
        );
        // The lowest holds within 140 mm (two pegboard rows) of the bottom edge, for the feet.
        assert!(
            w.height_mm - low <= 140.0 + 1e-9,
            "{label}: lowest hold {low} mm"
        );
    }
}

#[test]
fn random_walls_keep_their_count_band_and_spacing() {
    let spec = RandomWall::default();
    let mut walls_seen = BTreeSet::new();
    for seed in 0..20 {
        let s = walls::random_wall(&spec, seed, &urdf()).unwrap();
        let holds = &s.wall.holds;
        assert!(
            (30..=45).contains(&holds.len()),
            "seed {seed}: {}",
            holds.len()
        );
        let (xmin, xmax) = holds.iter().fold((f64::MAX, f64::MIN), |(a, b), h| {
            (a.min(h.x_mm), b.max(h.x_mm))
        });
        assert!(
            xmax - xmin <= 650.0 + 1e-9,
            "seed {seed}: band {} mm",
            xmax - xmin
        );
        // Centred: the band's half width either side of the centre line.
        assert!((455.0 - xmin) <= 325.0 && (xmax - 455.0) <= 325.0);
        for (k, a) in holds.iter().enumerate() {
            for b in &holds[k + 1..] {
                let d = (a.x_mm - b.x_mm).hypot(a.y_mm - b.y_mm);
                assert!(d >= 70.0 - 1e-9, "seed {seed}: holds {d} mm apart");
            }
        }
        let key: Vec<(i64, i64)> = holds
            .iter()
            .map(|h| (h.x_mm as i64, h.y_mm as i64))
            .collect();
        assert!(
            walls_seen.insert(key),
            "seed {seed} repeats an earlier wall"
        );
    }
    // A density instead of a count, on a taller board.
    let dense = RandomWall {
        height_mm: 1500.0,
        holds: HoldCount::PerSquareMetre(120.0),
        ..RandomWall::default()
    };
    let s = walls::random_wall(&dense, 3, &urdf()).unwrap();
    assert!(s.wall.holds.len() > 40, "{}", s.wall.holds.len());
    // Asking for more than fits is an error that says what to change, not a hang or a panic.
    let impossible = RandomWall {
        holds: HoldCount::Range { min: 200, max: 200 },
        ..RandomWall::default()
    };
    let e = walls::random_wall(&impossible, 1, &urdf())
        .unwrap_err()
        .to_string();
    assert!(e.contains("fewer holds"), "{e}");
}

#[test]
fn perturbation_moves_about_p_of_the_holds_by_whole_holes() {
    let base = pegboard();
    let pitch = base.wall.hole_pitch_mm;
    let (mut moved, mut total) = (0usize, 0usize);
    let mut seen = BTreeSet::new();
    for seed in 0..20 {
        let s = walls::perturbed_pegboard(&base, 0.3, 2, seed, &urdf()).unwrap();
        assert_eq!(s.wall.holds.len(), base.wall.holds.len());
        for (a, b) in base.wall.holds.iter().zip(&s.wall.holds) {
            let (dx, dy) = ((b.x_mm - a.x_mm) / pitch, (b.y_mm - a.y_mm) / pitch);
            total += 1;
            if dx != 0.0 || dy != 0.0 {
                moved += 1;
                // Along one of the eight directions, by 1 or 2 holes.
                let n = dx.abs().max(dy.abs());
                assert!(
                    (n == 1.0 || n == 2.0)
                        && (dx == 0.0 || dx.abs() == n)
                        && (dy == 0.0 || dy.abs() == n),
                    "seed {seed}: moved by ({dx}, {dy}) holes"
                );
            }
        }
        let key: Vec<(i64, i64)> = s
            .wall
            .holds
            .iter()
            .map(|h| (h.x_mm as i64, h.y_mm as i64))
            .collect();
        assert!(seen.insert(key), "seed {seed} repeats an earlier wall");
    }
    // 680 draws at p = 0.3 (σ ≈ 0.018): a few holds stay put when every move is blocked.
    let f = moved as f64 / total as f64;
    assert!((0.22..=0.36).contains(&f), "moved fraction {f}");
    // p = 0 is the base board.
    let same = walls::perturbed_pegboard(&base, 0.0, 2, 9, &urdf()).unwrap();
    assert_eq!(same.wall.holds, base.wall.holds);
    // Bad arguments name themselves.
    let e = walls::perturbed_pegboard(&base, 1.5, 2, 0, &urdf())
        .unwrap_err()
        .to_string();
    assert!(e.contains("`p` = 1.5"), "{e}");
}

#[test]
fn a_3_m_ladder_is_periodic_with_its_top_row_in_the_goal_band() {
    for p in [
        LadderPattern::Pairs,
        LadderPattern::Staggered,
        LadderPattern::Triples,
    ] {
        let s = walls::ladder(3000.0, 70.0, p, 5, &urdf()).unwrap();
        assert_eq!(s.wall.width_mm, 910.0);
        assert_eq!(s.wall.height_mm, 3000.0);
        let rows: BTreeSet<i64> = s.wall.holds.iter().map(|h| h.y_mm as i64).collect();
        let rows: Vec<i64> = rows.into_iter().collect();
        assert!(rows.windows(2).all(|w| w[1] - w[0] == 70), "{rows:?}");
        assert!(
            rows[0] as f64 <= s.planning.top_margin_mm,
            "top row {}",
            rows[0]
        );
        assert!(
            3000 - rows[rows.len() - 1] <= 140,
            "lowest row {:?}",
            rows.last()
        );
        let per_row = s.wall.holds.len() as f64 / rows.len() as f64;
        let want = match p {
            LadderPattern::Pairs => 2.0,
            LadderPattern::Staggered => 2.5,
            LadderPattern::Triples => 3.0,
        };
        assert!(
            (per_row - want).abs() <= 0.5 / rows.len() as f64 + 1e-9,
            "{per_row}"
        );
    }
    // Rows must fall on the grid, the height within 0.5–3 m.
    assert!(walls::ladder(1500.0, 50.0, LadderPattern::Pairs, 0, &urdf()).is_err());
    assert!(walls::ladder(3500.0, 70.0, LadderPattern::Pairs, 0, &urdf()).is_err());
    assert!(walls::ladder(f64::NAN, 70.0, LadderPattern::Pairs, 0, &urdf()).is_err());
}

#[test]
fn from_holds_keeps_ids_and_refuses_off_grid_or_shared_holes() {
    let holds = vec![
        HoldSpec {
            id: Some("A1".into()),
            x_mm: 420.0,
            y_mm: 175.0,
            kind: Default::default(),
        },
        HoldSpec {
            id: None,
            x_mm: 490.2,
            y_mm: 1190.0,
            kind: Default::default(),
        },
    ];
    let s = walls::from_holds(1300.0, 910.0, 35.0, &holds, &urdf()).unwrap();
    assert_eq!(s.wall.holds[0].id.as_deref(), Some("A1"));
    assert_eq!(s.wall.holds[1].x_mm, 490.0);
    let mut off = holds.clone();
    off[1].x_mm = 500.0;
    let e = walls::from_holds(1300.0, 910.0, 35.0, &off, &urdf())
        .unwrap_err()
        .to_string();
    assert!(e.contains("nearest hole is at (490, 1190)"), "{e}");
    let mut twice = holds.clone();
    twice[1].x_mm = 420.0;
    twice[1].y_mm = 175.0;
    assert!(walls::from_holds(1300.0, 910.0, 35.0, &twice, &urdf()).is_err());
    assert!(walls::from_holds(1000.0, 910.0, 35.0, &holds, &urdf()).is_err());
}

#[test]
fn cli_writes_checkable_walls_with_a_relative_urdf_deterministically() {
    let dir = tmp("cli");
    let sub = dir.join("deeper/folder");
    let d = |f: &str| sub.join(f).to_string_lossy().into_owned();
    let cases: Vec<(&str, Vec<&str>)> = vec![
        (
            "peg",
            vec![
                "pegboard-perturbed",
                "--base",
                "scenes/pegboard.toml",
                "--p",
                "0.3",
                "--max-holes",
                "2",
            ],
        ),
        (
            "random",
            vec![
                "random",
                "--holds",
                "30..45",
                "--min-spacing-mm",
                "70",
                "--band-mm",
                "300..650",
            ],
        ),
        (
            "ladder",
            vec![
                "ladder",
                "--height-mm",
                "3000",
                "--row-mm",
                "70",
                "--pattern",
                "staggered",
            ],
        ),
    ];
    for (name, args) in &cases {
        let mut bytes = Vec::new();
        for (k, seed) in ["11", "11", "12"].iter().enumerate() {
            let out = d(&format!("{name}-{k}.toml"));
            let mut a = vec!["wall"];
            a.extend(args.iter());
            a.extend(["--seed", seed, "--out", &out]);
            let o = climb(&a);
            assert!(
                o.status.success(),
                "{name}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            let c = climb(&["check", &out]);
            assert!(
                c.status.success(),
                "{name}: {}",
                String::from_utf8_lossy(&c.stderr)
            );
            let s = Scene::from_file(&out).unwrap();
            assert!(s.robot.urdf.is_relative(), "{:?}", s.robot.urdf);
            assert_eq!(
                s.urdf_path().canonicalize().unwrap(),
                urdf().canonicalize().unwrap()
            );
            bytes.push(std::fs::read(&out).unwrap());
        }
        assert_eq!(bytes[0], bytes[1], "{name}: same seed, different bytes");
        assert_ne!(bytes[0], bytes[2], "{name}: another seed, the same wall");
    }
    // from-holds with `climb detect`'s hold-list format.
    let list = dir.join("holds.toml");
    std::fs::write(
        &list,
        "[[wall.holds]]\nid = \"H1\"\nx_mm = 420.0\ny_mm = 175.0\n\n[[wall.holds]]\nid = \"H2\"\nx_mm = 490.0\ny_mm = 1085.0\n",
    )
    .unwrap();
    let out = d("from.toml");
    let o = climb(&[
        "wall",
        "from-holds",
        "--height-mm",
        "1200",
        "--holds-file",
        &list.to_string_lossy(),
        "--out",
        &out,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(climb(&["check", &out]).status.success());
    // Bad input: exit 2 with the argument and value named.
    let o = climb(&[
        "wall",
        "ladder",
        "--height-mm",
        "1500",
        "--row-mm",
        "50",
        "--seed",
        "1",
        "--out",
        &out,
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("row_spacing_mm") && e.contains("50"), "{e}");
    let o = climb(&[
        "wall", "random", "--holds", "30..x", "--seed", "1", "--out", &out,
    ]);
    assert_eq!(o.status.code(), Some(2));
}

/// A pegboard "perturbed" with p = 0 is the shipped board in the generators' file form (fitted
/// camera, defaults left out, no start holds): `climb run` must plan and climb it exactly as
/// it climbs `scenes/pegboard.toml` (the default `--base`) — the generated settings change
/// nothing in the planning or the physics.
#[test]
fn an_unperturbed_generated_pegboard_climbs_like_the_shipped_one() {
    let dir = tmp("climb");
    let wall = dir.join("p0.toml").to_string_lossy().into_owned();
    let o = climb(&[
        "wall",
        "pegboard-perturbed",
        "--p",
        "0",
        "--seed",
        "1",
        "--out",
        &wall,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let run_dir = dir.join("run").to_string_lossy().into_owned();
    let o = climb(&["run", &wall, "--out", &run_dir, "--no-frames", "--no-video"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("run/summary.json")).unwrap()).unwrap();
    assert_eq!(v["reached_top"], true, "{v}");
    assert_eq!(v["fell"], false, "{v}");
    assert_eq!(
        v["route"],
        serde_json::json!(["H19", "H18", "H17", "H11", "H5", "H12"]),
        "{v}"
    );
    assert_eq!(v["limb_moves"], 16, "{v}");
}

/// Image-plane position of a world point seen by a camera, as tangents (right, up) of the angle
/// off the view axis, and its distance along the view axis, m.
fn view_tangents(eye: [f64; 3], target: [f64; 3], up: [f64; 3], p: [f64; 3]) -> (f64, f64, f64) {
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let unit = |a: [f64; 3]| {
        let n = dot(a, a).sqrt();
        [a[0] / n, a[1] / n, a[2] / n]
    };
    let f = unit(sub(target, eye));
    let r = unit(cross(f, up));
    let u = cross(r, f);
    let d = sub(p, eye);
    let z = dot(d, f);
    (dot(d, r) / z, dot(d, u) / z, z)
}

/// The fitted render camera frames the whole board (its four corners inside the 40° × 53°
/// view) at every generated height, and the Kinect sees the whole board, within its 4 m
/// range, up to the 2.6 m the docs promise.
#[test]
fn the_fitted_cameras_see_the_whole_board() {
    for h_mm in [500.0, 910.0, 1500.0, 2200.0, 2600.0, 3000.0] {
        let s = walls::ladder(h_mm, 70.0, LadderPattern::Pairs, 0, &urdf()).unwrap();
        let c = &s.camera;
        let (w, h) = (s.wall.width_mm / 1000.0, s.wall.height_mm / 1000.0);
        let corners = [[0.0, 0.0, 0.0], [w, 0.0, 0.0], [0.0, 0.0, h], [w, 0.0, h]];
        let tv = (c.fov_deg.to_radians() / 2.0).tan();
        let th = tv * c.width_px as f64 / c.height_px as f64;
        for p in corners {
            let (x, y, _) = view_tangents(c.eye_m, c.target_m, c.up, p);
            assert!(
                x.abs() < th && y.abs() < tv,
                "{h_mm} mm: corner {p:?} at ({x}, {y})"
            );
            if h_mm <= 2600.0 {
                // Kinect v1: 57° × 43°, readings to 4 m.
                let (x, y, _) = view_tangents(c.kinect_eye_m, c.kinect_target_m, c.up, p);
                let eye = c.kinect_eye_m;
                let range =
                    ((p[0] - eye[0]).powi(2) + (p[1] - eye[1]).powi(2) + (p[2] - eye[2]).powi(2))
                        .sqrt();
                assert!(
                    x.abs() < 28.5f64.to_radians().tan()
                        && y.abs() < 21.5f64.to_radians().tan()
                        && range < 4.0,
                    "{h_mm} mm: Kinect sees corner {p:?} at ({x}, {y}), {range} m"
                );
            }
        }
    }
}

/// `--incline-deg` (issue 26): the same wall on a leaning face, written with its incline and
/// read back identically; 90 writes no key; outside 60–135 the command fails naming the option.
#[test]
fn cli_writes_an_inclined_wall() {
    let d = tmp("incline");
    let out = d.join("l100.toml");
    let base = [
        "wall",
        "ladder",
        "--height-mm",
        "910",
        "--row-mm",
        "70",
        "--seed",
        "1",
    ];
    let run = |extra: &[&str], out: &Path| {
        let mut a: Vec<&str> = base.to_vec();
        a.extend_from_slice(extra);
        a.extend_from_slice(&["--out", out.to_str().unwrap()]);
        climb(&a)
    };
    let o = run(&["--incline-deg", "100"], &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = Scene::from_file(&out).unwrap();
    assert_eq!(s.wall.incline_deg, 100.0);
    let vertical = walls::ladder(910.0, 70.0, LadderPattern::Pairs, 1, &urdf()).unwrap();
    assert_eq!(s.wall.holds, vertical.wall.holds);
    let flat = d.join("l90.toml");
    let o = run(&[], &flat);
    assert!(o.status.success());
    assert!(!std::fs::read_to_string(&flat).unwrap().contains("incline"));
    let o = run(&["--incline-deg", "150"], &d.join("bad.toml"));
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("incline_deg") && e.contains("60 to 135"), "{e}");
}
