//! Hold kinds (issue 26): rings, pegs and jugs, the one rule of each limb's grip on each kind,
//! where a limb grips a jug, and the clear errors of bad kinds and of walls the hands cannot use.

use climb_scene::{GripRule, HoldKind, Limb, Scene, World};
use nalgebra::Vector3;
use std::path::Path;

/// Round-off allowed in positions and directions computed two ways.
const EPS: f64 = 1e-12;

const SCENE: &str = r#"
[robot]
urdf = "robot.urdf"
ROBOT

[wall]
width_mm = 910
height_mm = 910
hole_pitch_mm = 35
WALL

[[wall.holds]]
x_mm = 455
y_mm = 105
kind = "KIND1"

[[wall.holds]]
x_mm = 420
y_mm = 805
kind = "KIND2"
"#;

fn scene(robot: &str, wall: &str, kinds: [&str; 2]) -> Result<Scene, climb_scene::SceneError> {
    let text = SCENE
        .replace("ROBOT", robot)
        .replace("WALL", wall)
        .replace("KIND1", kinds[0])
        .replace("KIND2", kinds[1]);
    Scene::from_str_at(&text, Path::new("scenes/test.toml"))
}

#[test]
fn each_limb_grips_each_kind_by_one_rule() {
    for (hands, rubber) in [("", false), ("hands = \"rubber\"", true)] {
        let s = scene(hands, "", ["peg", "jug"]).unwrap();
        let w = World::from_scene(&s);
        let (peg, jug) = (&w.holds.all()[0], &w.holds.all()[1]);
        assert_eq!((peg.kind, jug.kind), (HoldKind::Peg, HoldKind::Jug));
        let c = &w.contact;
        for l in Limb::ALL {
            // Pegs: friction along the peg, a hook's own coefficient or a foot's.
            let mu = if l.is_upper() {
                c.peg_friction
            } else {
                c.foot_friction
            };
            assert_eq!(
                c.grip_rule(l, peg),
                Some(GripRule::Friction { axis: peg.axis, mu })
            );
            // Jugs: feet always, hands only in rubber.
            let want = (!l.is_upper() || rubber).then_some(GripRule::Friction {
                axis: jug.axis,
                mu: c.jug_friction,
            });
            assert_eq!(c.grip_rule(l, jug), want, "{l}, rubber {rubber}");
        }
        let ring = climb_scene::WorldHold::ring("R", [0.0, 0.0], peg.world_m);
        assert_eq!(c.grip_rule(Limb::LHand, &ring), Some(GripRule::Hook));
        assert_eq!(c.grip_rule(Limb::RFoot, &ring), Some(GripRule::Seated));
    }
}

/// A peg's grip point is where a ring's centre would be, its cone about the face's up; a jug's
/// grip point lies on its half-sphere, 60° from the face's normal toward the face's up, and its
/// cone is about the surface normal there, on any incline.
#[test]
fn pegs_and_jugs_are_gripped_where_their_shapes_say() {
    for incline in [75.0, 90.0, 110.0] {
        let wall = format!("incline_deg = {incline}");
        let s = scene("hands = \"rubber\"", &wall, ["peg", "jug"]).unwrap();
        let w = World::from_scene(&s);
        let (peg, jug) = (&w.holds.all()[0], &w.holds.all()[1]);
        let f = w.wall.face_of(peg.wall_mm);
        assert!((peg.world_m - w.wall.wall_to_world(peg.wall_mm)).norm() < EPS);
        assert!((peg.axis - f.up).norm() < EPS);
        let centre = w.wall.jug_centre(jug);
        assert!((centre - w.wall.face_point(jug.wall_mm)).norm() < EPS);
        assert!(((jug.world_m - centre).norm() - 0.030).abs() < EPS);
        let th = climb_scene::world::JUG_GRIP_RAD;
        assert!((jug.axis.dot(&f.normal) - th.cos()).abs() < EPS);
        assert!((jug.axis.dot(&f.up) - th.sin()).abs() < EPS);
    }
}

#[test]
fn friction_excess_is_zero_inside_the_cone_and_grows_outside() {
    let axis = Vector3::z();
    let mu = 1.0; // a 45° cone
    let at = |deg: f64| {
        let a = f64::to_radians(deg);
        Vector3::new(0.0, 2.0 * a.sin(), 2.0 * a.cos())
    };
    assert_eq!(GripRule::friction_excess(&at(0.0), &axis, mu), 0.0);
    assert_eq!(GripRule::friction_excess(&at(44.0), &axis, mu), 0.0);
    let a = GripRule::friction_excess(&at(55.0), &axis, mu);
    assert!((a - 2.0 * 10f64.to_radians().sin()).abs() < 1e-9);
    // Pulled straight off: the whole force.
    assert!((GripRule::friction_excess(&at(180.0), &axis, mu) - 2.0).abs() < 1e-9);
}

#[test]
fn bad_kinds_and_unusable_walls_are_clear_errors() {
    let m = scene("", "", ["ring", "crimp"]).unwrap_err().to_string();
    assert!(m.contains("scenes/test.toml") && m.contains("crimp"), "{m}");
    assert!(m.contains("ring") && m.contains("jug"), "{m}");
    // Bare hooks on a wall of jugs only.
    let m = scene("", "", ["jug", "jug"]).unwrap_err().to_string();
    assert!(m.contains("robot.hands") && m.contains("rubber"), "{m}");
    assert!(scene("hands = \"rubber\"", "", ["jug", "jug"]).is_ok());
    let m = scene("hands = \"gloves\"", "", ["ring", "ring"])
        .unwrap_err()
        .to_string();
    assert!(m.contains("gloves"), "{m}");
    // A peg no longer than the ring's standoff, where a limb grips it.
    let m = scene("", "[wall.peg]\nlength_mm = 15", ["peg", "ring"])
        .unwrap_err()
        .to_string();
    assert!(
        m.contains("wall.peg.length_mm") && m.contains("standoff"),
        "{m}"
    );
    let m = scene("", "[wall.jug]\nfriction = 7", ["jug", "ring"])
        .unwrap_err()
        .to_string();
    assert!(m.contains("wall.jug.friction") && m.contains("7"), "{m}");
    // A hand started on a jug with bare hooks.
    let m = scene("[robot.start_holds]\nl_hand = \"H2\"", "", ["ring", "jug"])
        .unwrap_err()
        .to_string();
    assert!(
        m.contains("robot.start_holds.l_hand") && m.contains("jug"),
        "{m}"
    );
}

/// Scenes without kinds serialise as before: the kind, pegs, jugs and hands are written only
/// when they are not the defaults.
#[test]
fn default_kinds_are_not_written() {
    let s = scene("", "", ["ring", "ring"]).unwrap();
    let text = toml::to_string(&s).unwrap();
    for key in ["kind", "[wall.peg]", "[wall.jug]", "hands"] {
        assert!(!text.contains(key), "{key} in\n{text}");
    }
}
