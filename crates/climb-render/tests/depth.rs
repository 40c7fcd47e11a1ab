//! The simulated Kinect against exact ray casts: every pixel whose footprint sees one surface
//! must read the analytic depth of the board plane, the floor or a ring (torus), in mm.

mod common;

use climb_render::depth::{KINECT_MAX_MM, KINECT_MIN_MM};
use climb_render::raycast::{AnalyticScene, Surface};
use climb_render::{BackendPreference, Frame, KinectCamera, RendererOptions};
use climb_scene::Scene;

/// Allowed difference between a rendered reading and the analytic one, mm: both are rounded
/// to whole millimetres, so values straddling a half-millimetre differ by 1; the tessellation
/// of the rings (48 × 12 facets) moves their surface by at most 0.05 mm.
const DEPTH_TOL_MM: i32 = 1;
/// Pixels whose footprint straddles two surfaces or a depth step of more than
/// [`STEP_MM`] (silhouettes, including a ring's front arc over its own back arc) are not
/// compared; they must stay a small fraction of the image. Planes (board, floor) are
/// compared whatever their slope: they have no facets.
const MAX_EDGE_FRACTION: f64 = 0.03;
/// A depth step within a pixel's footprint that makes it a silhouette pixel, mm. Across the
/// 0.9 mm footprint a smooth surface steeper than this is seen at grazing incidence, where
/// the facets' 0.05 mm sagitta is magnified beyond the tolerance.
const STEP_MM: f64 = 3.0;
/// Sub-pixel offsets at which a pixel's footprint is probed, px.
const PROBE_PX: f64 = 0.45;

fn check_backend(backend: BackendPreference) {
    check_backend_at(backend, 90.0);
}

/// [`check_backend`] with the pegboard's face at `incline_deg` from the horizontal.
fn check_backend_at(backend: BackendPreference, incline_deg: f64) {
    let Some(mut r) = common::renderer(backend, RendererOptions::default()) else {
        return;
    };
    let mut scene = Scene::from_file(common::root().join("scenes/pegboard_rhsa.toml")).unwrap();
    scene.wall.incline_deg = incline_deg;
    // The pegboard's holds are symmetric left–right; one more near the left edge makes a
    // mirrored image fail.
    scene.wall.holds.push(climb_scene::HoldSpec {
        id: Some("LEFT".into()),
        x_mm: 105.0,
        y_mm: 455.0,
        kind: Default::default(),
    });
    let kinect = KinectCamera::from_scene(&scene.camera).unwrap();
    let wall = climb_render::scene_wall(&climb_scene::World::from_scene(&scene));
    let rings = wall.rings_m.clone();
    let frame = Frame::of_wall(kinect.pinhole.clone(), wall);
    let img = r.depth_image(&frame, &kinect).unwrap();
    assert_eq!((img.width, img.height), (640, 480));

    let truth = AnalyticScene {
        wall: &climb_scene::World::from_scene(&scene).wall,
        rings_m: &rings,
        floor: true,
    };
    let forward = kinect.pinhole.forward();
    let mirror = |u: f64| if kinect.mirror_x { 640.0 - u } else { u };
    let cast = |u_file: f64, v: f64| {
        let (o, d) = kinect.pinhole.ray(mirror(u_file), v);
        truth.cast(&o, &d).map(|(t, s)| (t * d.dot(&forward), s))
    };
    let (mut edges, mut compared, mut worst) = (0usize, 0usize, 0i32);
    let mut ring_pixels = vec![0usize; rings.len()];
    for j in 0..480u32 {
        for i in 0..640u32 {
            let (u, v) = (i as f64 + 0.5, j as f64 + 0.5);
            let centre = cast(u, v);
            let surface = centre.map(|c| c.1);
            let same = [(-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0), (1.0, 1.0)]
                .iter()
                .all(
                    |(a, b)| match (cast(u + a * PROBE_PX, v + b * PROBE_PX), centre) {
                        (None, None) => true,
                        (Some(p), Some(c)) => {
                            let planar = matches!(c.1, Surface::Board | Surface::Floor);
                            p.1 == c.1 && (planar || (p.0 - c.0).abs() * 1000.0 <= STEP_MM)
                        }
                        _ => false,
                    },
                );
            // Readings within a millimetre of the range limits may round either side of them.
            let at_limit = centre.is_some_and(|c| {
                let mm = c.0 * 1000.0;
                (mm - KINECT_MIN_MM).abs() < 1.0 || (mm - KINECT_MAX_MM).abs() < 1.0
            });
            if !same || at_limit {
                edges += 1;
                continue;
            }
            let want = centre.map(|c| KinectCamera::reading_mm(c.0)).unwrap_or(0);
            let got = img.at(i, j);
            let diff = (got as i32 - want as i32).abs();
            assert!(
                diff <= DEPTH_TOL_MM,
                "{backend:?}: pixel ({i}, {j}) reads {got} mm, the ray cast gives {want} mm ({surface:?})"
            );
            worst = worst.max(diff);
            compared += 1;
            if let Some(Surface::Ring(k)) = surface {
                ring_pixels[k] += 1;
            }
        }
    }
    let edge_fraction = edges as f64 / (640.0 * 480.0);
    assert!(
        edge_fraction <= MAX_EDGE_FRACTION,
        "{backend:?}: {edges} silhouette pixels"
    );
    // Every ring is seen, as more than a speck, in front of the board.
    for (k, n) in ring_pixels.iter().enumerate() {
        assert!(
            *n >= 10,
            "{backend:?}: ring {k} covers only {n} compared pixels"
        );
    }
    eprintln!(
        "{backend:?}: {compared} pixels compared, worst {worst} mm, {edges} silhouette pixels"
    );
}

#[test]
fn kinect_depth_matches_ray_casts_vulkan() {
    check_backend(BackendPreference::Vulkan);
}

#[test]
fn kinect_depth_matches_ray_casts_gl() {
    check_backend(BackendPreference::Gl);
}

/// The simulated Kinect sees an inclined board (issue 26): on a 75° slab and a 110° overhang
/// every pixel reads the ray cast's depth of the tilted board, floor and rings; and the ray
/// cast meets the board at the face point World gives.
#[test]
fn kinect_depth_of_an_inclined_wall_matches_ray_casts() {
    for deg in [75.0, 110.0] {
        let mut scene = Scene::from_file(common::root().join("scenes/pegboard_rhsa.toml")).unwrap();
        scene.wall.incline_deg = deg;
        let world = climb_scene::World::from_scene(&scene);
        let kinect = KinectCamera::from_scene(&scene.camera).unwrap();
        let rings: Vec<_> = world.holds.all().iter().map(|h| h.world_m).collect();
        let truth = AnalyticScene {
            wall: &world.wall,
            rings_m: &rings,
            floor: true,
        };
        // Off every hold: corner C's neighbourhood and the board's left middle.
        for wall_mm in [[20.0, 890.0], [20.0, 455.0], [890.0, 20.0]] {
            let p = world.wall.face_point(wall_mm);
            let o = kinect.pinhole.eye_m;
            let d = (p - o).normalize();
            let (t, s) = truth.cast(&o, &d).expect("the board is hit");
            assert_eq!(s, Surface::Board, "{deg}°: {wall_mm:?}");
            assert!(
                (t - (p - o).norm()).abs() < 1e-9,
                "{deg}°: {wall_mm:?} at {t} m"
            );
        }
        check_backend_at(BackendPreference::Auto, deg);
    }
}

/// The image is mirrored as the Kinect delivers it: the board's top-left corner A (world
/// x = 0) and hold H1, the hold nearest A, land in the right half of the file; eq. 6.1
/// (X_new = 640 − X) brings them back to the left.
#[test]
fn image_is_mirrored_like_the_kinect() {
    let scene = Scene::from_file(common::root().join("scenes/pegboard_rhsa.toml")).unwrap();
    let kinect = KinectCamera::from_scene(&scene.camera).unwrap();
    let c = kinect
        .board_corners(&climb_scene::World::from_scene(&scene).wall)
        .unwrap();
    assert!(c.a[0] > 320.0 && c.b[0] < 320.0, "A {:?} B {:?}", c.a, c.b);
    assert!(c.a[1] < c.c[1] && (c.a[0] - c.c[0]).abs() < 1e-9);
    let h1 = climb_scene::World::from_scene(&scene)
        .holds
        .get("H1")
        .unwrap()
        .world_m;
    let p = kinect.project_file(&h1).unwrap();
    assert!(p[0] > 320.0, "H1 at {p:?}");
    let mut straight = kinect.clone();
    straight.mirror_x = false;
    let q = straight.project_file(&h1).unwrap();
    assert!((640.0 - p[0] - q[0]).abs() < 1e-9 && (p[1] - q[1]).abs() < 1e-12);

    let Some(mut r) = common::renderer(BackendPreference::Auto, RendererOptions::default()) else {
        return;
    };
    let frame = Frame::of_wall(
        kinect.pinhole.clone(),
        climb_render::scene_wall(&climb_scene::World::from_scene(&scene)),
    );
    let a = r.depth_image(&frame, &kinect).unwrap();
    let b = r.depth_image(&frame, &straight).unwrap();
    for j in 0..480 {
        for i in 0..640 {
            assert_eq!(a.at(i, j), b.at(639 - i, j), "pixel ({i}, {j})");
        }
    }
    // The 16-bit PNG round trip keeps every millimetre.
    let back = climb_render::DepthImage::from_png_bytes(
        &a.to_png_bytes(),
        std::path::Path::new("mem.png"),
    )
    .unwrap();
    assert_eq!(back, a);
}
