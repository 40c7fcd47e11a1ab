//! `[[wall.panels]]` (issue 26): flat panels stacked from the bottom up, each hinged on the top
//! edge of the one below; hold coordinates run along the faces unfolded flat, and each ring
//! stands off along its own panel's normal. Bad panel lists name the file, line and key.

use climb_scene::{Scene, World, walls};
use nalgebra::{Point3, Vector3};
use std::path::Path;

/// Round-off allowed in positions computed two ways, m.
const POSITION_EPS_M: f64 = 1e-12;

const SCENE: &str = r#"
[robot]
urdf = "robot.urdf"

[wall]
width_mm = 910
height_mm = 1400
bottom_mm = 100
hole_pitch_mm = 35
EXTRA

[[wall.holds]]
x_mm = 455
y_mm = 105

[[wall.holds]]
x_mm = 420
y_mm = 1295
"#;

/// A kicker: 490 mm of 120° overhang under 910 mm of vertical headwall.
const KICKER: &str = "
[[wall.panels]]
height_mm = 490
incline_deg = 120

[[wall.panels]]
height_mm = 910
";

fn scene(extra: &str) -> Result<Scene, climb_scene::SceneError> {
    Scene::from_str_at(
        &SCENE.replace("EXTRA", extra),
        Path::new("scenes/test.toml"),
    )
}

/// The lower hold (y 1295 mm: 105 mm up the overhang) stands off the overhang's face, the
/// upper one (y 105 mm: 1295 mm up the unfolded faces) off the headwall, which starts at the
/// overhang's lip, 245 mm out and 424 mm above the hinge.
#[test]
fn holds_lie_on_their_own_panel() {
    let s = scene(KICKER).unwrap();
    let w = World::from_scene(&s);
    let faces = w.wall.profile.faces();
    assert_eq!(faces.len(), 2);
    let th = 120f64.to_radians();
    let lip = Point3::new(0.0, 0.49 * th.cos(), 0.1 + 0.49 * th.sin());
    assert!((faces[1].origin_m - lip).norm() < POSITION_EPS_M);
    let so = w.wall.standoff_m;
    for (h, panel, along) in [("H2", 0, 0.105), ("H1", 1, 1.295 - 0.49)] {
        let f = faces[panel];
        let hold = w.holds.get(h).unwrap();
        let want = f.origin_m + Vector3::new(hold.wall_mm[0] / 1000.0, 0.0, 0.0) + f.up * along;
        assert!(
            (hold.world_m - (want + f.normal * so)).norm() < POSITION_EPS_M,
            "{h}: {:?}",
            hold.world_m
        );
        // Back to wall coordinates through the nearest panel.
        let back = w.wall.world_to_wall(&hold.world_m);
        assert!(
            (back[0] - hold.wall_mm[0]).abs() < 1e-9 && (back[1] - hold.wall_mm[1]).abs() < 1e-9
        );
        assert!((w.wall.profile.distance_m(&hold.world_m) - so).abs() < POSITION_EPS_M);
    }
    // One board per panel, its climbing face's corners on the panel's face.
    let boards = w.wall.boards();
    assert_eq!(boards.len(), 2);
    for (b, f) in boards.iter().zip(faces) {
        for c in b.face_corners_m() {
            assert!(f.distance_m(&c).abs() < POSITION_EPS_M, "{c:?}");
        }
    }
    assert!((w.wall.top_m() - (lip.z + 0.91)).abs() < POSITION_EPS_M);
}

/// One vertical panel of the board's height is the wall without panels, to the bit.
#[test]
fn one_vertical_panel_is_todays_wall() {
    let plain = World::from_scene(&scene("").unwrap());
    let one = World::from_scene(&scene("[[wall.panels]]\nheight_mm = 1400\n").unwrap());
    for (a, b) in plain.holds.all().iter().zip(one.holds.all()) {
        assert_eq!(a.world_m, b.world_m);
    }
    assert!(one.wall.is_vertical());
    assert_eq!(plain.wall.boards(), one.wall.boards());
}

/// Panel lists that make no wall: the error names the file, the line of the key and the value.
#[test]
fn bad_panels_are_refused_with_file_line_and_key() {
    let cases = [
        (
            "[[wall.panels]]\nheight_mm = 490\nincline_deg = 120\n\n[[wall.panels]]\nheight_mm = 900\n",
            "`wall.panels`",
            "sum to 1390 mm",
        ),
        (
            "[[wall.panels]]\nheight_mm = 490\nincline_deg = 150\n\n[[wall.panels]]\nheight_mm = 910\n",
            "`wall.panels[0].incline_deg`",
            "60 to 135",
        ),
        (
            "[[wall.panels]]\nheight_mm = 1400\n\n[[wall.panels]]\nheight_mm = -5\n",
            "`wall.panels[1].height_mm`",
            "positive",
        ),
        (
            "incline_deg = 100\n[[wall.panels]]\nheight_mm = 1400\n",
            "`wall.incline_deg`",
            "not both",
        ),
    ];
    for (extra, key, says) in cases {
        let m = scene(extra).unwrap_err().to_string();
        assert!(m.starts_with("scenes/test.toml:"), "{m}");
        assert!(m.contains(key) && m.contains(says), "{m}");
    }
    // The line of a panel's key.
    let m = scene(
        "[[wall.panels]]\nheight_mm = 490\nincline_deg = 150\n\n[[wall.panels]]\nheight_mm = 910\n",
    )
    .unwrap_err()
    .to_string();
    assert!(m.contains(":12:1:"), "line of the key: {m}");
    // Too many panels, and a key no panel has.
    let many = "[[wall.panels]]\nheight_mm = 140\n".repeat(10);
    let m = scene(&many).unwrap_err().to_string();
    assert!(m.contains("at most 8 panels"), "{m}");
    let m = scene("[[wall.panels]]\nheight_mm = 1400\nangle = 3\n")
        .unwrap_err()
        .to_string();
    assert!(m.contains("angle"), "{m}");
}

/// The generator's panels: the top panel takes the rest; a wrong list says which panel.
#[test]
fn the_panelled_generator_stacks_and_checks() {
    let s = walls::panelled(scene("").unwrap(), &[(120.0, Some(490.0)), (90.0, None)]).unwrap();
    assert_eq!(s.wall.panels.len(), 2);
    assert_eq!(s.wall.panels[1].height_mm, 910.0);
    let text = walls::to_toml(&s).unwrap();
    assert!(text.contains("[[wall.panels]]"), "{text}");
    let e = walls::panelled(scene("").unwrap(), &[(90.0, None), (120.0, Some(400.0))])
        .unwrap_err()
        .to_string();
    assert!(e.contains("only the top panel"), "{e}");
    let e = walls::panelled(scene("").unwrap(), &[(120.0, Some(1500.0)), (90.0, None)])
        .unwrap_err()
        .to_string();
    assert!(e.contains("panel 2") && e.contains("positive"), "{e}");
}
