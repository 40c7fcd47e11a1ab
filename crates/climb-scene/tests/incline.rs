//! `[wall] incline_deg` (issue 26, first step): one climbing face hinged at its bottom edge and
//! leaning from the horizontal; hold coordinates run along the face from corner A, and the ring
//! centres stand off along the face's normal. At 90° every position is today's.

use climb_scene::{Scene, World, walls};
use nalgebra::{Point3, Vector3};
use std::path::Path;

const SCENE: &str = r#"
[robot]
urdf = "robot.urdf"

[wall]
width_mm = 910
height_mm = 910
bottom_mm = 100
hole_pitch_mm = 35
INCLINE

[[wall.holds]]
x_mm = 455
y_mm = 105

[[wall.holds]]
x_mm = 420
y_mm = 735
"#;

fn scene(incline: &str) -> Result<Scene, climb_scene::SceneError> {
    Scene::from_str_at(
        &SCENE.replace("INCLINE", incline),
        Path::new("scenes/test.toml"),
    )
}

/// Hold positions on a 75° slab and a 110° overhang: a point `height − y` along the face from
/// the bottom edge (the hinge at z = bottom), the ring centre `standoff` out along the normal.
#[test]
fn holds_lie_along_the_inclined_face() {
    for deg in [75.0f64, 110.0] {
        let s = scene(&format!("incline_deg = {deg}")).unwrap();
        let w = World::from_scene(&s);
        let face = w.wall.profile.faces()[0];
        let th = deg.to_radians();
        let up = Vector3::new(0.0, th.cos(), th.sin());
        let normal = Vector3::new(0.0, -th.sin(), th.cos());
        assert!((face.up - up).norm() < 1e-15 && (face.normal - normal).norm() < 1e-15);
        assert!(face.normal.dot(&face.up).abs() < 1e-15);
        // Slab: the top leans away from the climber (+Y); overhang: over them (−Y).
        assert_eq!(face.up.y > 0.0, deg < 90.0);
        let hinge = Point3::new(0.0, 0.0, 0.1);
        for h in w.holds.all() {
            let along = 0.91 - h.wall_mm[1] / 1000.0;
            let want =
                hinge + Vector3::new(h.wall_mm[0] / 1000.0, 0.0, 0.0) + up * along + normal * 0.02;
            assert!(
                (h.world_m - want).norm() < 1e-12,
                "{deg}°: {} at {:?}, want {want:?}",
                h.id,
                h.world_m
            );
            // Normal distance of the ring centre from the face: the standoff.
            assert!((face.distance_m(&h.world_m) - 0.02).abs() < 1e-12);
            // Along the face from the hinge, and back to the same wall coordinates.
            assert!(((h.world_m - hinge).dot(&up) - along).abs() < 1e-12);
            let back = w.wall.world_to_wall(&h.world_m);
            assert!((back[0] - h.wall_mm[0]).abs() < 1e-9 && (back[1] - h.wall_mm[1]).abs() < 1e-9);
            // The scene's own conversion agrees with the world's.
            let p = s.wall.wall_to_world(h.wall_mm[0], h.wall_mm[1]);
            assert_eq!(p, h.world_m);
        }
        // The top edge is height·sin θ above the hinge.
        assert!((w.wall.top_m() - (0.1 + 0.91 * th.sin())).abs() < 1e-12);
    }
}

/// At the default 90° (and when written out) the positions are bit-identical to the vertical
/// formulas: x = x_mm, y = −standoff, z = (bottom + height − y_mm) / 1000.
#[test]
fn a_vertical_face_is_today_bit_for_bit() {
    for text in ["", "incline_deg = 90", "incline_deg = 90.0"] {
        let s = scene(text).unwrap();
        let w = World::from_scene(&s);
        assert!(w.wall.is_vertical() && w.wall.profile.faces()[0].vertical);
        for h in w.holds.all() {
            let want = Point3::new(
                h.wall_mm[0] / 1000.0,
                -20.0 / 1000.0,
                (100.0 + 910.0 - h.wall_mm[1]) / 1000.0,
            );
            assert_eq!(h.world_m, want);
            let g = w.wall.wall_to_world(h.wall_mm);
            let old = Point3::new(
                h.wall_mm[0] / 1000.0,
                -0.02,
                0.1 + 0.91 - h.wall_mm[1] / 1000.0,
            );
            assert_eq!(g, old);
        }
        assert_eq!(
            w.wall.profile.faces()[0].normal,
            Vector3::new(0.0, -1.0, 0.0)
        );
        assert_eq!(w.wall.profile.faces()[0].up, Vector3::new(0.0, 0.0, 1.0));
    }
    // Written by the generators, a vertical wall carries no incline key.
    let text = walls::to_toml(&scene("").unwrap()).unwrap();
    assert!(!text.contains("incline"), "{text}");
    let text = walls::to_toml(&scene("incline_deg = 110").unwrap()).unwrap();
    assert!(text.contains("incline_deg = 110"), "{text}");
}

/// Outside 60–135° the validator names the file, the line, the key and the value.
#[test]
fn an_incline_out_of_range_is_refused_with_file_line_and_key() {
    for (v, shown) in [
        ("59.9", "59.9"),
        ("136", "136"),
        ("-90", "-90"),
        ("nan", "nan"),
        ("inf", "inf"),
    ] {
        let m = scene(&format!("incline_deg = {v}"))
            .unwrap_err()
            .to_string();
        assert!(m.starts_with("scenes/test.toml:"), "{m}");
        assert!(m.contains(":10:1:"), "line of the key: {m}");
        assert!(m.contains("`wall.incline_deg`"), "{m}");
        assert!(m.contains(shown) && m.contains("60 to 135"), "{m}");
    }
    for v in ["60", "135"] {
        scene(&format!("incline_deg = {v}")).unwrap();
    }
    let e = walls::inclined(scene("").unwrap(), 150.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("incline_deg") && e.contains("60 to 135"), "{e}");
    let s = walls::inclined(scene("").unwrap(), 100.0).unwrap();
    assert_eq!(s.wall.incline_deg, 100.0);
}

/// The face's helpers: offsets and distances in its own frame.
#[test]
fn the_face_frame_maps_offsets_out_and_up() {
    let s = scene("incline_deg = 120").unwrap();
    let f = World::from_scene(&s).wall.profile.faces()[0];
    let p = Point3::new(0.3, -0.2, 0.5);
    let q = p + f.offset(0.1, 0.05, 0.2);
    assert!((f.distance_m(&q) - f.distance_m(&p) - 0.05).abs() < 1e-12);
    assert!(((q - p).dot(&f.up) - 0.2).abs() < 1e-12);
    let r = f.at_distance(p.coords, 0.07);
    assert!((f.distance_m(&Point3::from(r)) - 0.07).abs() < 1e-12);
    // The tilt turns the vertical board's up and normal onto the face's.
    let t = f.tilt();
    assert!((t * Vector3::z() - f.up).norm() < 1e-12);
    assert!((t * -Vector3::y() - f.normal).norm() < 1e-12);
}
