//! Scene files: the shipped scenes load; mistakes name the file, line, column and key.

use climb_scene::{Scene, SceneError};
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

const MINIMAL: &str = r#"
[robot]
urdf = "robot.urdf"

[wall]
width_mm = 910
height_mm = 910
hole_pitch_mm = 35

[[wall.holds]]
x_mm = 455
y_mm = 105

[[wall.holds]]
x_mm = 35
y_mm = 35
"#;

fn parse(text: &str) -> Result<Scene, SceneError> {
    Scene::from_str_at(text, Path::new("scenes/test.toml"))
}

fn err(text: &str) -> String {
    parse(text)
        .expect_err("the scene must be refused")
        .to_string()
}

#[test]
fn shipped_scenes_load() {
    for entry in std::fs::read_dir(repo().join("scenes")).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml")
            && !path
                .file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("statics")
        {
            let s = Scene::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
            assert!(
                s.urdf_path().is_file(),
                "{}: URDF {} missing",
                path.display(),
                s.urdf_path().display()
            );
        }
    }
}

#[test]
fn pegboard_has_34_holds_numbered_from_the_top_left() {
    let s = Scene::from_file(repo().join("scenes/pegboard_rhsa.toml")).unwrap();
    let holds = s.holds();
    assert_eq!(holds.len(), 34);
    assert_eq!((s.wall.width_mm, s.wall.height_mm), (910.0, 910.0));
    // §6.3.3: a smaller distance from the top-left corner means a smaller index.
    let d = |id: &str| {
        let h = holds.iter().find(|h| h.id == id).unwrap();
        h.x_mm.hypot(h.y_mm)
    };
    for k in 1..34 {
        assert!(
            d(&format!("H{k}")) <= d(&format!("H{}", k + 1)),
            "H{k} is farther than H{}",
            k + 1
        );
    }
}

#[test]
fn default_numbering_is_by_distance_and_explicit_ids_are_kept() {
    let s = parse(MINIMAL).unwrap();
    let h = s.holds();
    assert_eq!((h[0].id.as_str(), h[0].x_mm), ("H1", 35.0));
    assert_eq!((h[1].id.as_str(), h[1].x_mm), ("H2", 455.0));
    let explicit = MINIMAL.replacen("x_mm = 455", "id = \"H7\"\nx_mm = 455", 1);
    let h = parse(&explicit).unwrap().holds();
    assert_eq!(
        h.iter().map(|h| h.id.as_str()).collect::<Vec<_>>(),
        ["H1", "H7"]
    );
}

#[test]
fn wall_coordinates_map_to_the_world_frame() {
    let s = parse(MINIMAL).unwrap();
    // Top-left origin, y down; board bottom at z = 0; rings stand 20 mm out of the face y = 0.
    let p = s.wall.wall_to_world(455.0, 105.0);
    assert!(
        (p.x - 0.455).abs() < 1e-12 && (p.z - 0.805).abs() < 1e-12 && (p.y + 0.020).abs() < 1e-12
    );
    let (x, y) = s.wall.world_to_wall(&p);
    assert!((x - 455.0).abs() < 1e-9 && (y - 105.0).abs() < 1e-9);
}

#[test]
fn unknown_key_names_line_column_and_key() {
    let msg = err(&MINIMAL.replace("hole_pitch_mm = 35", "hole_pitch_mm = 35\nhole_pich = 3"));
    assert!(
        msg.starts_with("scenes/test.toml:9:1:") && msg.contains("hole_pich"),
        "{msg}"
    );
}

#[test]
fn wrong_type_names_the_place() {
    let msg = err(&MINIMAL.replace("width_mm = 910", "width_mm = \"wide\""));
    assert!(
        msg.starts_with("scenes/test.toml:6:12:") && msg.contains("expected a number"),
        "{msg}"
    );
}

#[test]
fn syntax_error_names_the_place() {
    let msg = err(&MINIMAL.replace("[wall]", "[wall"));
    assert!(msg.starts_with("scenes/test.toml:5:"), "{msg}");
}

#[test]
fn hold_off_the_board_names_key_and_value() {
    let msg = err(&MINIMAL.replace("y_mm = 105", "y_mm = 1000"));
    assert!(
        msg.contains("scenes/test.toml:12:1")
            && msg.contains("`wall.holds[0].y_mm` = 1000")
            && msg.contains("on the board"),
        "{msg}"
    );
}

#[test]
fn hold_off_the_hole_grid_is_refused() {
    let msg = err(&MINIMAL.replace("x_mm = 455", "x_mm = 460"));
    assert!(
        msg.contains("`wall.holds[0].x_mm` = 460") && msg.contains("nearest hole is at 455"),
        "{msg}"
    );
}

#[test]
fn duplicate_ids_and_shared_holes_are_refused() {
    let dup = MINIMAL
        .replacen("x_mm = 455", "id = \"H3\"\nx_mm = 455", 1)
        .replacen("x_mm = 35", "id = \"H3\"\nx_mm = 35", 1);
    assert!(err(&dup).contains("already used"));
    let same = MINIMAL.replace("x_mm = 35\ny_mm = 35", "x_mm = 455\ny_mm = 105");
    assert!(err(&same).contains("same hole"));
}

#[test]
fn bad_numbers_are_refused() {
    assert!(
        err(&MINIMAL.replace("width_mm = 910", "width_mm = -1")).contains("`wall.width_mm` = -1")
    );
    assert!(err(&format!("{MINIMAL}\n[simulation]\ndt_s = 0\n")).contains("`simulation.dt_s` = 0"));
    assert!(err(&format!("{MINIMAL}\n[simulation]\ndt_s = nan\n")).contains("simulation.dt_s"));
    assert!(
        err(&format!(
            "{MINIMAL}\n[robot.start_holds]\nr_hand = \"H99\"\n"
        ))
        .contains("no hold has this id")
    );
    assert!(
        err(&format!("{MINIMAL}\n[robot.start_holds]\ntail = \"H1\"\n")).contains("unknown limb")
    );
    assert!(
        err(&format!("{MINIMAL}\n[planning]\nplanner = \"astar\"\n"))
            .contains("`planning.planner`: unknown variant `astar`, expected `rhsa`")
    );
}

#[test]
fn trajectory_files_are_checked() {
    use climb_scene::trajectory::Trajectory;
    let p = Path::new("t.json");
    let ok = r#"{"joints": ["a", "b"], "interpolation": "linear", "waypoints": [{"t_s": 0, "q_rad": [0, 0]}, {"t_s": 1, "q_rad": [1, -1]}],
                "events": [{"t_s": 0.5, "kind": "release", "limb": "r_hand"}]}"#;
    let t = Trajectory::from_str_at(ok, p).unwrap();
    assert_eq!(t.sample(0.25), vec![0.25, -0.25]);
    let cubic = Trajectory::from_str_at(&ok.replace("linear", "cubic"), p).unwrap();
    assert!((cubic.sample(0.5)[0] - 0.5).abs() < 1e-12 && cubic.sample(0.25)[0] < 0.25);
    let e = Trajectory::from_str_at(&ok.replace("\"t_s\": 1", "\"t_s\": 0"), p)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("waypoints[1].t_s") && e.contains("increasing"),
        "{e}"
    );
    let e = Trajectory::from_str_at(&ok.replace("[1, -1]", "[1]"), p)
        .unwrap_err()
        .to_string();
    assert!(e.contains("expected 2 values"), "{e}");
    let e = Trajectory::from_str_at("{\"joints\": [", p)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("t.json:1:"), "{e}");
}
