//! `climb run --rerun`'s recording (`climb.rrd`) from the outside: the pegboard climb (planned,
//! 38.6 s, no frames or video) is recorded and `tests/rerun_check.py` loads the file with the
//! Rerun Python SDK's dataframe API and checks it against the run's own files — the entities of
//! issue 15, the time range, one CoG sample per `trace.csv` row, the CoG values and the events.
//! Also: `outputs.rerun = true` in a scene records without the flag, and `climb view` tells
//! how to open the recording and the video.
//!
//! The check needs `python3` (or `CLIMB_PYTHON`) with `rerun-sdk==0.36.3` and `datafusion`
//! : without them the check is skipped, except under CI (`CI=true`) or `CLIMB_STRICT=1`,
//! where it fails. Built only with climb-cli's `rerun` feature (off by default);
//! `scripts/test-rerun.sh` installs the SDK and runs it.
#![cfg(feature = "rerun")]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod support;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .canonicalize()
        .unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("climb-rerun-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn climb(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_climb"))
        .args(args)
        .current_dir(repo())
        .output()
        .unwrap()
}

fn python() -> String {
    std::env::var("CLIMB_PYTHON").unwrap_or_else(|_| "python3".into())
}

/// Exit status of `rerun_check.py` when the SDK cannot be imported.
const NO_SDK: i32 = 3;

/// Run the Python check on a run's folder; false when it was skipped (no SDK, not under CI).
fn python_check(dir: &Path) -> bool {
    let script = repo().join("tests/rerun_check.py");
    let urdf = repo().join("urdf/khr3hv.urdf");
    let out = match Command::new(python())
        .arg(&script)
        .arg(dir)
        .arg("--urdf")
        .arg(&urdf)
        .output()
    {
        Ok(o) => o,
        Err(e) => {
            assert!(
                !support::strict(),
                "strict (CI or CLIMB_STRICT) and `{}` cannot run: {e}",
                python()
            );
            eprintln!(
                "skipped the recording check: `{}` cannot run: {e}",
                python()
            );
            return false;
        }
    };
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    if out.status.code() == Some(NO_SDK) {
        assert!(
            !support::strict(),
            "strict (CI or CLIMB_STRICT) and the recording check needs rerun-sdk==0.36.3 and \
             datafusion (scripts/test-rerun.sh installs them): {stderr}"
        );
        eprintln!("skipped the recording check: {stderr}");
        return false;
    }
    assert!(
        out.status.success(),
        "tests/rerun_check.py {} failed:\n{stdout}\n{stderr}",
        dir.display()
    );
    eprintln!("{stdout}");
    true
}

#[test]
fn pegboard_recording_matches_its_trace() {
    let dir = scratch("pegboard");
    let d = dir.to_str().unwrap();
    let out = climb(&[
        "run",
        "scenes/pegboard_rhsa.toml",
        "--out",
        d,
        "--rerun",
        "--no-frames",
        "--no-video",
    ]);
    assert!(
        out.status.success(),
        "climb run --rerun failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rrd = dir.join("climb.rrd");
    let bytes = std::fs::metadata(&rrd).expect("climb.rrd written").len();
    assert!(bytes > 100_000, "climb.rrd is only {bytes} bytes");
    // No temporary file is left beside it.
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    // summary.json reports the recording: as many samples as trace.csv has rows.
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let rows = std::fs::read_to_string(dir.join("trace.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    let rec = &summary["rerun"];
    assert_eq!(rec["file"], "climb.rrd");
    assert_eq!(rec["samples"].as_u64(), Some(rows as u64));
    assert_eq!(rec["bytes"].as_u64(), Some(bytes));
    assert_eq!(rec["t_end_s"], summary["sim_time_s"]);

    python_check(&dir);

    // `climb view` names both files it finds and how to open them.
    let view = climb(&["view", d]);
    let text = String::from_utf8_lossy(&view.stdout);
    assert!(view.status.success(), "climb view: {text}");
    assert!(
        text.contains(&format!("rerun {}", rrd.display())),
        "climb view: {text}"
    );
    assert!(text.contains("video      none"), "climb view: {text}");
}

#[test]
fn outputs_rerun_in_the_scene_records_without_the_flag() {
    let root = repo();
    let text = std::fs::read_to_string(root.join("scenes/hang.toml")).unwrap();
    let text = text
        .replace(
            "urdf = \"../urdf/khr3hv.urdf\"",
            &format!(
                "urdf = {:?}",
                root.join("urdf/khr3hv.urdf").to_str().unwrap()
            ),
        )
        .replace("[outputs]\n", "[outputs]\nrerun = true\nvideo = false\n");
    assert!(text.contains("rerun = true"), "hang.toml has no [outputs]");
    let scene = scratch("hang-rerun.toml");
    std::fs::write(&scene, text).unwrap();
    let dir = scratch("hang");
    let out = climb(&[
        "run",
        scene.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
        "--duration",
        "0.5",
        "--no-frames",
    ]);
    assert!(
        out.status.success(),
        "climb run failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(dir.join("climb.rrd").is_file(), "no climb.rrd");
    python_check(&dir);
}

#[test]
fn view_without_outputs_is_bad_input() {
    let dir = scratch("empty");
    std::fs::create_dir_all(&dir).unwrap();
    let out = climb(&["view", dir.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("neither climb.rrd nor climb.mp4"), "{err}");
}
