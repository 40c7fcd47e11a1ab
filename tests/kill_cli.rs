//! `climb run` killed at random moments (issue 11): SIGINT and SIGKILL at seeded random times
//! into fresh folders and into folders reused across two scenes (the planned pegboard climb
//! with its frames, plan and trajectory; the four-grip hang, with its video when `ffmpeg` is
//! on the PATH). After every kill each folder must hold either one complete run (summary.json,
//! the marker's files and nothing else, all consistent with one scene) or nothing that looks
//! complete (no summary.json); the next uninterrupted run must leave no stale temporaries.
//! SIGINT must end with exit 130 and a message (or exit 0 when the run had already finished).
//! Signals go to the run's process group, as a terminal sends Ctrl-C (ffmpeg gets it too).

use std::collections::BTreeSet;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Kills in the test (half SIGINT, half SIGKILL, drawn by the seeded generator). Each costs
/// about one run of a short scene: 24 keep the test within a minute on the 2-core machine.
const KILLS: usize = 24;
/// The seed of the kill times, scenes, folders and signals (a failure names it).
const SEED: u64 = 0x5EED_0011;
/// Longest any single run may take before the test calls it a hang.
const RUN_TIMEOUT: Duration = Duration::from_secs(120);

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// xorshift64*: a few lines instead of a dependency.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[derive(Clone, Copy, Debug)]
enum Scene {
    Hang,
    Pegboard,
}

fn args(scene: Scene, out: &Path, video: bool) -> Vec<String> {
    let mut a: Vec<String> = match scene {
        // Three simulated seconds: short, and its video (90 frames) is worth interrupting.
        Scene::Hang => vec![
            "run".into(),
            "scenes/hang.toml".into(),
            "--duration".into(),
            "3".into(),
        ],
        Scene::Pegboard => vec!["run".into(), "scenes/pegboard_rhsa.toml".into()],
    };
    a.push("--out".into());
    a.push(out.display().to_string());
    if matches!(scene, Scene::Pegboard) || !video {
        // The pegboard's video is 17 s on this machine; its frames and plan stay.
        a.push("--no-video".into());
    }
    a
}

fn spawn(scene: Scene, out: &Path, video: bool) -> std::process::Child {
    use std::os::unix::process::CommandExt;
    Command::new(env!("CARGO_BIN_EXE_climb"))
        // Its own process group, signalled whole as a terminal's Ctrl-C is (ffmpeg included).
        .process_group(0)
        .args(args(scene, out, video))
        .current_dir(repo())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("climb starts")
}

/// Wait for `child` (killing it past [`RUN_TIMEOUT`]); (status, stderr).
fn finish(mut child: std::process::Child) -> (std::process::ExitStatus, String) {
    use std::io::Read;
    let mut pipe = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = pipe.read_to_string(&mut s);
        s
    });
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > RUN_TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            panic!("climb ran past {RUN_TIMEOUT:?}");
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    (status, reader.join().unwrap())
}

/// Every file under `dir`, relative, `/`-separated.
fn files(dir: &Path) -> BTreeSet<String> {
    fn walk(d: &Path, rel: &str, out: &mut BTreeSet<String>) {
        let Ok(rd) = std::fs::read_dir(d) else { return };
        for e in rd.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let r = if rel.is_empty() {
                name
            } else {
                format!("{rel}/{name}")
            };
            if e.file_type().unwrap().is_dir() {
                walk(&e.path(), &r, out);
            } else {
                out.insert(r);
            }
        }
    }
    let mut out = BTreeSet::new();
    walk(dir, "", &mut out);
    out
}

/// What a folder holds after a kill.
#[derive(Debug, PartialEq)]
enum Held {
    /// No folder, or no summary.json: nothing that looks complete.
    Nothing,
    /// One complete run; its summary.json's text.
    Run(String),
}

/// Check `dir`: one complete, self-consistent run, or nothing that looks complete.
fn check(dir: &Path, why: &str) -> Held {
    let summary_path = dir.join("summary.json");
    let Ok(text) = std::fs::read_to_string(&summary_path) else {
        return Held::Nothing;
    };
    let s: serde_json::Value = serde_json::from_str(&text)
        .unwrap_or_else(|e| panic!("{why}: `{}` is not JSON ({e})", summary_path.display()));
    let marker: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.join(".climb-run"))
            .unwrap_or_else(|e| panic!("{why}: a run without its marker: {e}")),
    )
    .unwrap();
    let listed: BTreeSet<String> = marker["files"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap().to_string())
        .collect();
    let mut present = files(dir);
    present.remove(".climb-run");
    assert_eq!(
        present,
        listed,
        "{why}: `{}` holds other files than its run's",
        dir.display()
    );
    let scene = s["scene"].as_str().unwrap();
    let planned = s["planned"].as_bool().unwrap();
    match scene {
        "pegboard_rhsa" => assert!(planned, "{why}: the pegboard climb is planned"),
        "hang" => assert!(!planned, "{why}: the hang is not planned"),
        other => panic!("{why}: unknown scene {other}"),
    }
    for f in ["trace.csv", "events.jsonl", "cog.png"] {
        assert!(listed.contains(f), "{why}: {f} missing");
    }
    assert_eq!(
        listed.contains("plan.json") && listed.contains("trajectory.json"),
        planned,
        "{why}: plan.json/trajectory.json present iff planned"
    );
    let frames: BTreeSet<String> = s["frames"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f.as_str().unwrap().to_string())
        .collect();
    let on_disk: BTreeSet<String> = listed
        .iter()
        .filter(|f| f.starts_with("frames/"))
        .cloned()
        .collect();
    assert_eq!(
        frames, on_disk,
        "{why}: frames on disk differ from the summary's"
    );
    assert_eq!(
        scene == "pegboard_rhsa",
        !frames.is_empty(),
        "{why}: frames belong to the pegboard run only"
    );
    let video = s.get("video").and_then(|v| v["file"].as_str()).is_some();
    assert_eq!(
        listed.contains("climb.mp4"),
        video,
        "{why}: climb.mp4 vs summary"
    );
    // The trace: whole rows, ending at the summary's time.
    let trace = std::fs::read_to_string(dir.join("trace.csv")).unwrap();
    let mut lines = trace.lines();
    let columns = lines.next().unwrap().split(',').count();
    let mut last = 0.0;
    for l in lines {
        assert_eq!(l.split(',').count(), columns, "{why}: a short trace row");
        last = l.split(',').next().unwrap().parse::<f64>().unwrap();
    }
    let sim = s["sim_time_s"].as_f64().unwrap();
    assert!(
        (last - sim).abs() < 0.011,
        "{why}: trace ends at {last}, summary {sim}"
    );
    for l in std::fs::read_to_string(dir.join("events.jsonl"))
        .unwrap()
        .lines()
    {
        serde_json::from_str::<serde_json::Value>(l).unwrap();
    }
    Held::Run(text)
}

/// Hidden temporaries (staging folders, `.NAME.tmpPID` files) in `dir` and its run folders.
fn temporaries(dir: &Path) -> Vec<String> {
    let mut t = Vec::new();
    for f in files(dir) {
        let name = f.rsplit('/').next().unwrap();
        if f.contains(".climb-staging-") || (name.starts_with('.') && name.contains(".tmp")) {
            t.push(f);
        }
    }
    t
}

#[test]
fn killed_runs_leave_one_complete_run_or_nothing_complete() {
    let root = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("kill_cli");
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    let video = Command::new("ffmpeg")
        .arg("-version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    let reused = [root.join("reused_a"), root.join("reused_b")];

    // Calibrate: one uninterrupted run of each scene (its length sets the kill times).
    let mut length_s = [0.0; 2];
    for (k, scene) in [Scene::Hang, Scene::Pegboard].into_iter().enumerate() {
        let t0 = Instant::now();
        let (status, err) = finish(spawn(scene, &reused[k], video));
        length_s[k] = t0.elapsed().as_secs_f64();
        assert!(status.success(), "{scene:?}: {err}");
        assert!(matches!(check(&reused[k], "calibration"), Held::Run(_)));
    }

    // Kill times uniform over 1.3 run lengths: most land inside the run (planning, simulation,
    // frames, video, the final moves), some after it ended.
    let mut rng = Rng(SEED);
    let (mut sigint, mut sigkill, mut complete, mut unchanged, mut nothing) = (0, 0, 0, 0, 0);
    for i in 0..KILLS {
        let k = (rng.next() % 2) as usize;
        let scene = [Scene::Hang, Scene::Pegboard][k];
        let fresh = rng.next().is_multiple_of(3);
        let dir = if fresh {
            root.join(format!("fresh_{i}"))
        } else {
            reused[(rng.next() % 2) as usize].clone()
        };
        let int = rng.next().is_multiple_of(2);
        let delay = rng.unit() * 1.3 * length_s[k];
        let why = format!(
            "seed {SEED:#x} kill {i}: {} {scene:?} into {} after {delay:.3} s",
            if int { "SIGINT" } else { "SIGKILL" },
            dir.display()
        );
        let before = check(&dir, &why);
        let child = spawn(scene, &dir, video);
        let pid = child.id() as i32;
        std::thread::sleep(Duration::from_secs_f64(delay));
        // SAFETY: kill(2) on our own child's process group; the child is not yet waited for,
        // so its pid (and group id) is still ours.
        unsafe {
            libc::kill(-pid, if int { libc::SIGINT } else { libc::SIGKILL });
        }
        let (status, err) = finish(child);
        if int {
            sigint += 1;
            let ok = status.success()
                || (status.code() == Some(130) && err.contains("interrupted"))
                // Before the handler is installed SIGINT ends the process as by default.
                || status.signal() == Some(libc::SIGINT);
            assert!(ok, "{why}: SIGINT gave {status:?}: {err}");
        } else {
            sigkill += 1;
        }
        let after = check(&dir, &why);
        match (&before, &after) {
            (_, Held::Run(_)) if after == before => unchanged += 1,
            (_, Held::Run(_)) => complete += 1,
            (Held::Nothing, Held::Nothing) => nothing += 1,
            (Held::Run(_), Held::Nothing) => {
                // Only a kill inside the final moves may do this (the old summary goes first).
                nothing += 1;
            }
        }
        if status.code() == Some(130) {
            assert_eq!(
                after, before,
                "{why}: an interrupted run changed the folder"
            );
        }
        if status.success() {
            assert!(matches!(after, Held::Run(_)), "{why}: exit 0 without a run");
        }
    }

    // The next uninterrupted run into each reused folder removes every stale temporary beside
    // and inside it (all of this test's folders share one parent) and leaves a complete run.
    for (k, dir) in reused.iter().enumerate() {
        let scene = [Scene::Pegboard, Scene::Hang][k];
        let (status, err) = finish(spawn(scene, dir, video));
        assert!(status.success(), "final {scene:?}: {err}");
        assert!(matches!(check(dir, "final"), Held::Run(_)));
    }
    let left = temporaries(&root);
    assert!(left.is_empty(), "stale temporaries left: {left:?}");
    for e in std::fs::read_dir(&root).unwrap().flatten() {
        check(&e.path(), "final look at every folder");
    }
    eprintln!(
        "kill test (seed {SEED:#x}): {sigint} SIGINT + {sigkill} SIGKILL; afterwards {complete} \
         folders held the new complete run, {unchanged} the earlier run unchanged, {nothing} \
         nothing complete; calibration runs {:.2} s (hang) and {:.2} s (pegboard)",
        length_s[0], length_s[1]
    );
}
