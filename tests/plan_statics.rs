//! `climb statics` on the dissertation's worked example (§5.2.4, Fig. 5.4): the forces and the
//! equilibrium line must agree with the printed values to every printed digit.

use std::process::Command;

fn climb() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_climb"));
    c.current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    c
}

#[test]
fn statics_paper_example_json() {
    let out = climb()
        .args(["statics", "scenes/statics_paper.toml", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let forces: Vec<f64> = v["forces_n"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    let printed = ["37.68", "41.17", "35.40", "26.46"];
    assert_eq!(forces.len(), 4);
    for (f, p) in forces.iter().zip(printed) {
        assert_eq!(format!("{f:.2}"), p, "forces {forces:?}");
    }
    let x = v["equilibrium_x_m"].as_f64().unwrap();
    assert_eq!(format!("{x:.4}"), "-0.0671");
    // Fig. 5.4: the line crosses the reachable area.
    let seg = v["segment_y_m"]
        .as_array()
        .expect("a segment inside the reachable area");
    assert!(seg[0].as_f64().unwrap() < seg[1].as_f64().unwrap());
}

#[test]
fn statics_paper_example_text() {
    let out = climb()
        .args(["statics", "scenes/statics_paper.toml"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let s = String::from_utf8_lossy(&out.stdout);
    for want in ["37.68", "41.17", "35.40", "26.46", "-0.0671"] {
        assert!(s.contains(want), "missing {want} in:\n{s}");
    }
}

#[test]
fn statics_bad_input_exits_2_naming_the_key() {
    let dir = std::env::temp_dir().join(format!("climb_statics_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("bad.toml");
    std::fs::write(
        &f,
        "mg_n = 100\nw = [1, 2]\nreach_m = 1\n[[holds]]\nx_m = 0\ny_m = 0\nphi_deg = 90\n",
    )
    .unwrap();
    let out = climb()
        .args(["statics", f.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("`w`") && e.contains("bad.toml"), "stderr: {e}");
}
