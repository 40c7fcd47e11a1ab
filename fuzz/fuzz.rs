//! An in-repo mutation fuzzer for the input readers (stable Rust: no cargo-fuzz, no nightly).
//!
//! Targets: `scene` (`Scene::from_str_at` and the model checks), `urdf`
//! (`Model::from_urdf_str`, then mass, centre of mass and bounds), `traj_json` and `traj_csv`
//! (the trajectory readers, then sampling and the joint-limit check), `depth`
//! (`DepthImage::from_png_bytes`, then hold detection). Each input must give `Ok` or an error
//! — never a panic, an abort or a hang (more than [`PER_INPUT_TIMEOUT`]).
//!
//! Modes (one test binary, `harness = false`):
//! - `cargo test --release -p climb-cli --test fuzz`: replays `fuzz/corpus/<target>/` and
//!   `fuzz/regressions/<target>/` and a fixed, seeded batch of [`REPLAY_MUTATIONS`] mutants of
//!   each; fails on any panic or overrun.
//! - `CLIMB_FUZZ_SECONDS=N` (what `fuzz/run.sh N` sets): fuzzes each target for N seconds in a
//!   child process, so that an abort (stack overflow) is caught too; every failing input is
//!   written to `fuzz/regressions/<target>/<kind>-<hash>` (commit it: the replay keeps it).
//!   `CLIMB_FUZZ_TARGETS=scene,urdf` picks targets. Counts are printed per target.

use climb_model::nalgebra::Isometry3;
use climb_model::{LoadOptions, Model};
use climb_plan::detect::{Corners, DepthImage, DetectOptions};
use climb_scene::Scene;
use climb_scene::trajectory::Trajectory;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Longest time one input may take (release build; the slowest corpus input, a pegboard
/// scene with its checks or a 640 × 480 detection, takes ~20 ms).
const PER_INPUT_TIMEOUT: Duration = Duration::from_secs(5);
/// Mutants are cut to this size (the readers' own caps are tested by the unit tests).
const MAX_INPUT_BYTES: usize = 512 * 1024;
/// Inputs larger than this are not used as mutation seeds by the fuzz workers.
const SEED_MAX_BYTES: usize = 64 * 1024;
/// Mutants of each target tried by the plain `cargo test` replay.
const REPLAY_MUTATIONS: usize = 300;
/// An error message longer than this is counted as unclear.
const CLEAR_MESSAGE_MAX_CHARS: usize = 1000;

const TARGETS: [&str; 5] = ["scene", "urdf", "traj_json", "traj_csv", "depth"];

/// The KHR-3HV's movable joints (REFERENCE.md order), for the model checks.
const KHR_JOINTS: [&str; 22] = climb_robot::khr3hv::JOINT_NAMES;

fn fuzz_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../fuzz")
}

/// Run one input through a target: `Ok` or the error's message.
fn run_target(target: &str, bytes: &[u8]) -> Result<(), String> {
    let dir = fuzz_dir().join("corpus").join(target);
    match target {
        "scene" => {
            let path = dir.join("input.toml");
            let text =
                climb_scene::text_from_bytes(bytes.to_vec(), &path).map_err(|e| e.to_string())?;
            let s = Scene::from_str_at(&text, &path).map_err(|e| e.to_string())?;
            s.check_against_joints(&KHR_JOINTS)
                .map_err(|e| e.to_string())?;
            let _ = s.holds_world();
            Ok(())
        }
        "urdf" => {
            let path = dir.join("input.urdf");
            let text =
                std::str::from_utf8(bytes).map_err(|e| format!("{}: {e}", path.display()))?;
            let opts = LoadOptions {
                allow_missing_meshes: true,
                lenient_inertials: true,
                ..LoadOptions::default()
            };
            let m = Model::from_urdf_str(text, &path, &opts).map_err(|e| e.to_string())?;
            let base = Isometry3::identity();
            let q = m.zero_q();
            let _ = m.total_mass();
            m.center_of_mass(&base, &q).map_err(|e| e.to_string())?;
            m.geometry_bounds(&base, &q, climb_model::bounds::GeometrySet::Collision)
                .map_err(|e| e.to_string())?;
            Ok(())
        }
        "traj_json" | "traj_csv" => {
            let json = target == "traj_json";
            let path = dir.join(if json { "input.json" } else { "input.csv" });
            let text =
                climb_scene::text_from_bytes(bytes.to_vec(), &path).map_err(|e| e.to_string())?;
            let t = if json {
                Trajectory::from_str_at(&text, &path)
            } else {
                Trajectory::from_csv_str_at(&text, &path)
            }
            .map_err(|e| e.to_string())?;
            let end = t.end_time();
            for s in [-1.0, 0.0, 0.37 * end, end, end + 1.0] {
                let q = t.sample(s);
                assert_eq!(q.len(), t.joints.len(), "sample length");
            }
            let joints: Vec<(&str, f64, f64)> =
                KHR_JOINTS.iter().map(|j| (*j, -3.2, 3.2)).collect();
            t.check_against_model_at(&path, &joints)
                .map_err(|e| e.to_string())?;
            Ok(())
        }
        "depth" => {
            let path = dir.join("input.png");
            let img = DepthImage::from_png_bytes(bytes, &path).map_err(|e| e.to_string())?;
            if img.width as u64 * img.height as u64 <= 640 * 480 {
                let (w, h) = (img.width as f64, img.height as f64);
                let corners = Corners {
                    a: [0.0, 0.0],
                    b: [w - 1.0, 0.0],
                    c: [0.0, h - 1.0],
                    d: [w - 1.0, h - 1.0],
                };
                climb_plan::detect::detect(&img, &corners, &DetectOptions::new(910.0))
                    .map_err(|e| e.to_string())?;
            }
            Ok(())
        }
        other => Err(format!("unknown fuzz target {other}")),
    }
}

/// A message a person can act on: it names the file, is short, and carries no Rust type names.
fn clear(target: &str, message: &str) -> bool {
    let names_file = message.contains("input.") || target == "depth";
    names_file
        && message.chars().count() <= CLEAR_MESSAGE_MAX_CHARS
        && ![
            "f64",
            "usize",
            "u32",
            "i128",
            "wanted string or table",
            "XmlEvent",
        ]
        .iter()
        .any(|t| contains_word(message, t))
        && message.matches("os error").count() <= 1
}

/// `word` occurs in `text` not inside a longer word or number (a Rust type name leaking into
/// a message, not the hex digits `…f64…` of a checksum).
fn contains_word(text: &str, word: &str) -> bool {
    text.match_indices(word).any(|(i, _)| {
        let before = text[..i].chars().next_back();
        let after = text[i + word.len()..].chars().next();
        !before.is_some_and(|c| c.is_alphanumeric() || c == '_')
            && !after.is_some_and(|c| c.is_alphanumeric() || c == '_')
    })
}

/// xorshift64*: a small deterministic generator.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

const NUMBERS: [&str; 18] = [
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1e308",
    "1e400",
    "-1",
    "0",
    "-0",
    "1e-9",
    "1e9",
    "0.1",
    "1.5",
    "99999999999999999999999",
    "1e-300",
    "4294967296",
    "\"x\"",
    "true",
];
const TOKENS: [&str; 22] = [
    "nan",
    "null",
    "[",
    "]",
    "{",
    "}",
    "\"",
    "=",
    ",",
    "\n",
    "\n[simulation]\n",
    "\n[[wall.holds]]\nx_mm = 35\ny_mm = 35\n",
    "<",
    ">",
    "/>",
    "</link>",
    "<link name=\"a\">",
    "\u{feff}",
    "\u{00e9}",
    "#",
    "'",
    "1e308",
];

fn is_num_char(c: u8) -> bool {
    c.is_ascii_digit() || matches!(c, b'.' | b'-' | b'+' | b'e' | b'E')
}

/// One to four stacked mutations of `input`; `other` gives splice material.
fn mutate(rng: &mut Rng, input: &[u8], other: &[u8]) -> Vec<u8> {
    let mut v = input.to_vec();
    for _ in 0..1 + rng.below(4) {
        let n = v.len();
        match rng.below(11) {
            0 if n > 0 => {
                let i = rng.below(n);
                v[i] ^= 1 << rng.below(8);
            }
            1 if n > 0 => {
                let i = rng.below(n);
                v[i] = [
                    0u8, 0xff, b'<', b'>', b'"', b'[', b']', b'=', b'\n', b'-', b'9', 0x80,
                ][rng.below(12)];
            }
            2 if n > 0 => {
                let i = rng.below(n);
                let len = 1 + rng.below(64.min(n - i));
                v.drain(i..i + len);
            }
            3 if n > 0 => {
                let i = rng.below(n);
                let len = 1 + rng.below(256.min(n - i));
                let chunk = v[i..i + len].to_vec();
                let at = rng.below(n);
                v.splice(at..at, chunk);
            }
            4 if !other.is_empty() && n > 0 => {
                let i = rng.below(other.len());
                let len = 1 + rng.below(512.min(other.len() - i));
                let at = rng.below(n);
                let end = (at + rng.below(64)).min(n);
                v.splice(at..end, other[i..i + len].iter().copied());
            }
            5 | 6 => {
                // Replace a number with a hostile one.
                let starts: Vec<usize> = (0..n)
                    .filter(|&i| v[i].is_ascii_digit() && (i == 0 || !is_num_char(v[i - 1])))
                    .collect();
                if !starts.is_empty() {
                    let s = starts[rng.below(starts.len())];
                    let s = if s > 0 && v[s - 1] == b'-' { s - 1 } else { s };
                    let mut e = s + 1;
                    while e < n && is_num_char(v[e]) {
                        e += 1;
                    }
                    let t = NUMBERS[rng.below(NUMBERS.len())];
                    v.splice(s..e, t.bytes());
                }
            }
            7 => {
                let at = rng.below(n + 1);
                let t = TOKENS[rng.below(TOKENS.len())];
                v.splice(at..at, t.bytes());
            }
            8 if n > 0 => {
                let at = rng.below(n);
                v.truncate(at);
            }
            9 if n > 0 => {
                // Repeat a line many times.
                let i = rng.below(n);
                let s = v[..i]
                    .iter()
                    .rposition(|&c| c == b'\n')
                    .map(|p| p + 1)
                    .unwrap_or(0);
                let e = v[i..]
                    .iter()
                    .position(|&c| c == b'\n')
                    .map(|p| i + p + 1)
                    .unwrap_or(n);
                let line = v[s..e].to_vec();
                let times = [10, 100, 1000, 10_000][rng.below(4)];
                let mut rep = Vec::new();
                for _ in 0..times {
                    if rep.len() + line.len() > MAX_INPUT_BYTES {
                        break;
                    }
                    rep.extend_from_slice(&line);
                }
                v.splice(e..e, rep);
            }
            _ if n > 1 => {
                // Swap two lines' worth of bytes.
                let a = rng.below(n);
                let b = rng.below(n);
                v.swap(a, b);
            }
            _ => {}
        }
        v.truncate(MAX_INPUT_BYTES);
    }
    v
}

fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ *b as u64).wrapping_mul(0x100_0000_01b3)
    })
}

fn read_dir_files(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.is_file())
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    files
        .into_iter()
        .filter_map(|p| std::fs::read(&p).ok().map(|b| (p, b)))
        .collect()
}

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic".into())
}

#[derive(Default, Debug, Clone, Copy)]
struct Counts {
    tried: u64,
    ok: u64,
    errors: u64,
    unclear: u64,
    panics: u64,
    hangs: u64,
    crashes: u64,
}

impl Counts {
    fn add(&mut self, o: &Counts) {
        self.tried += o.tried;
        self.ok += o.ok;
        self.errors += o.errors;
        self.unclear += o.unclear;
        self.panics += o.panics;
        self.hangs += o.hangs;
        self.crashes += o.crashes;
    }
    fn line(&self, target: &str) -> String {
        format!(
            "{{\"target\": \"{target}\", \"tried\": {}, \"ok\": {}, \"errors\": {}, \"unclear\": {}, \"panics\": {}, \"hangs\": {}, \"crashes\": {}}}",
            self.tried, self.ok, self.errors, self.unclear, self.panics, self.hangs, self.crashes
        )
    }
    fn parse(line: &str) -> Option<Counts> {
        let v: serde_json::Value = serde_json::from_str(line).ok()?;
        let g = |k: &str| v.get(k).and_then(|x| x.as_u64()).unwrap_or(0);
        Some(Counts {
            tried: g("tried"),
            ok: g("ok"),
            errors: g("errors"),
            unclear: g("unclear"),
            panics: g("panics"),
            hangs: g("hangs"),
            crashes: g("crashes"),
        })
    }
}

/// Milliseconds since the start, when the current input started (0: none running).
static STARTED_MS: AtomicU64 = AtomicU64::new(0);

/// A thread that calls `on_hang` when one input runs past the timeout.
fn watchdog(t0: Instant, on_hang: impl Fn() + Send + 'static) {
    std::thread::spawn(move || {
        loop {
            std::thread::sleep(Duration::from_millis(100));
            let s = STARTED_MS.load(Ordering::SeqCst);
            if s > 0 && t0.elapsed().as_millis() as u64 > s + PER_INPUT_TIMEOUT.as_millis() as u64 {
                on_hang();
            }
        }
    });
}

/// Run one input, timed by the watchdog; a panic is caught and returned.
fn run_one(t0: Instant, target: &str, input: &[u8]) -> Result<Result<(), String>, String> {
    STARTED_MS.store(t0.elapsed().as_millis() as u64 + 1, Ordering::SeqCst);
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run_target(target, input)));
    STARTED_MS.store(0, Ordering::SeqCst);
    r.map_err(|p| panic_text(&*p))
}

fn save_failure(target: &str, kind: &str, input: &[u8]) -> PathBuf {
    let dir = fuzz_dir().join("regressions").join(target);
    let _ = std::fs::create_dir_all(&dir);
    let p = dir.join(format!("{kind}-{:016x}", fnv(input)));
    let _ = std::fs::write(&p, input);
    p
}

/// Replay corpus, regressions and seeded mutants in this process (the `cargo test` mode).
fn replay() -> bool {
    let t0 = Instant::now();
    std::panic::set_hook(Box::new(|_| {}));
    let current = std::sync::Arc::new(std::sync::Mutex::new(String::new()));
    let c2 = current.clone();
    watchdog(t0, move || {
        eprintln!(
            "fuzz replay: HANG (over {PER_INPUT_TIMEOUT:?}) on {}",
            c2.lock().map(|s| s.clone()).unwrap_or_default()
        );
        std::process::exit(1);
    });
    let mut all_ok = true;
    for target in TARGETS {
        let corpus = read_dir_files(&fuzz_dir().join("corpus").join(target));
        let regressions = read_dir_files(&fuzz_dir().join("regressions").join(target));
        assert!(!corpus.is_empty(), "fuzz/corpus/{target}/ is empty");
        let mut counts = Counts::default();
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15 ^ fnv(target.as_bytes()));
        let mutants: Vec<(PathBuf, Vec<u8>)> = (0..REPLAY_MUTATIONS)
            .map(|i| {
                let a = &corpus[rng.below(corpus.len())].1;
                let b = &corpus[rng.below(corpus.len())].1;
                (PathBuf::from(format!("mutant {i}")), mutate(&mut rng, a, b))
            })
            .collect();
        for (name, input) in corpus.iter().chain(&regressions).chain(&mutants) {
            if let Ok(mut c) = current.lock() {
                *c = format!("{target}: {}", name.display());
            }
            counts.tried += 1;
            match run_one(t0, target, input) {
                Ok(Ok(())) => counts.ok += 1,
                Ok(Err(m)) => {
                    counts.errors += 1;
                    if !clear(target, &m) {
                        counts.unclear += 1;
                    }
                }
                Err(p) => {
                    counts.panics += 1;
                    all_ok = false;
                    let saved = if name.starts_with("mutant") {
                        format!(
                            " (saved as {})",
                            save_failure(target, "panic", input).display()
                        )
                    } else {
                        String::new()
                    };
                    eprintln!(
                        "fuzz replay: PANIC in {target} on {}{saved}: {p}",
                        name.display()
                    );
                }
            }
        }
        println!("{}", counts.line(target));
    }
    all_ok
}

/// The worker: fuzz one target until the deadline; prints its counts as the last line.
fn worker(target: &str, seconds: f64, seed: u64) {
    let t0 = Instant::now();
    std::panic::set_hook(Box::new(|_| {}));
    let corpus: Vec<Vec<u8>> = read_dir_files(&fuzz_dir().join("corpus").join(target))
        .into_iter()
        .chain(read_dir_files(&fuzz_dir().join("regressions").join(target)))
        .map(|(_, b)| b)
        // Big regressions (0.5 MB of repeated lines) are replayed, not mutated: they would
        // slow every mutant down twentyfold.
        .filter(|b| b.len() <= SEED_MAX_BYTES)
        .collect();
    let out = fuzz_dir().join("out");
    let _ = std::fs::create_dir_all(&out);
    let current_path = out.join(format!("{target}.current"));
    static TRIED: AtomicU64 = AtomicU64::new(0);
    let counts = std::sync::Arc::new(std::sync::Mutex::new(Counts::default()));
    let (c2, t2, cp2) = (counts.clone(), target.to_string(), current_path.clone());
    watchdog(t0, move || {
        let input = std::fs::read(&cp2).unwrap_or_default();
        let p = save_failure(&t2, "hang", &input);
        eprintln!("fuzz {t2}: HANG, saved {}", p.display());
        let mut c = c2.lock().map(|c| *c).unwrap_or_default();
        c.hangs += 1;
        c.tried = TRIED.load(Ordering::SeqCst);
        println!("{}", c.line(&t2));
        let _ = std::io::stdout().flush();
        std::process::exit(3);
    });
    let mut rng = Rng(seed | 1);
    let mut unclear_saved = 0;
    while t0.elapsed().as_secs_f64() < seconds {
        let a = &corpus[rng.below(corpus.len())];
        let b = &corpus[rng.below(corpus.len())];
        let input = mutate(&mut rng, a, b);
        // Kept on disk so the supervisor can save it if this process dies on it.
        let _ = std::fs::write(&current_path, &input);
        TRIED.fetch_add(1, Ordering::SeqCst);
        let r = run_one(t0, target, &input);
        let mut c = counts.lock().unwrap();
        c.tried += 1;
        match r {
            Ok(Ok(())) => c.ok += 1,
            Ok(Err(m)) => {
                c.errors += 1;
                if !clear(target, &m) {
                    c.unclear += 1;
                    if unclear_saved < 20 {
                        unclear_saved += 1;
                        let d = out.join("unclear").join(target);
                        let _ = std::fs::create_dir_all(&d);
                        let h = fnv(&input);
                        let _ = std::fs::write(d.join(format!("{h:016x}")), &input);
                        let _ = std::fs::write(d.join(format!("{h:016x}.message")), &m);
                    }
                }
            }
            Err(p) => {
                c.panics += 1;
                let saved = save_failure(target, "panic", &input);
                eprintln!("fuzz {target}: PANIC ({p}), saved {}", saved.display());
            }
        }
    }
    let _ = std::fs::remove_file(&current_path);
    println!("{}", counts.lock().unwrap().line(target));
}

/// The supervisor: runs a worker per target for `seconds`, restarting it after a crash.
fn supervise(seconds: f64) -> bool {
    let exe = std::env::current_exe().expect("own path");
    let wanted = std::env::var("CLIMB_FUZZ_TARGETS").unwrap_or_default();
    let targets: Vec<&str> = TARGETS
        .iter()
        .copied()
        .filter(|t| wanted.is_empty() || wanted.split(',').any(|w| w.trim() == *t))
        .collect();
    let mut total = Counts::default();
    for (k, target) in targets.iter().enumerate() {
        let t0 = Instant::now();
        let mut counts = Counts::default();
        let mut seed = 0x5eed_0000 + k as u64 * 7919 + std::process::id() as u64;
        while t0.elapsed().as_secs_f64() < seconds {
            let left = seconds - t0.elapsed().as_secs_f64();
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
            let out = std::process::Command::new(&exe)
                .env("CLIMB_FUZZ_WORKER", target)
                .env("CLIMB_FUZZ_WORKER_SECONDS", format!("{left}"))
                .env("CLIMB_FUZZ_WORKER_SEED", format!("{seed}"))
                .env_remove("CLIMB_FUZZ_SECONDS")
                .stderr(std::process::Stdio::inherit())
                .output()
                .expect("start the fuzz worker");
            let stdout = String::from_utf8_lossy(&out.stdout);
            match stdout.lines().rev().find_map(Counts::parse) {
                Some(c) => counts.add(&c),
                None => {
                    // Died without its counts: an abort such as a stack overflow.
                    counts.crashes += 1;
                    let cur = fuzz_dir().join("out").join(format!("{target}.current"));
                    let input = std::fs::read(&cur).unwrap_or_default();
                    let p = save_failure(target, "crash", &input);
                    eprintln!(
                        "fuzz {target}: CRASH ({}), saved {}",
                        out.status,
                        p.display()
                    );
                }
            }
        }
        println!("{}", counts.line(target));
        total.add(&counts);
    }
    println!("{}", total.line("all"));
    total.panics == 0 && total.hangs == 0 && total.crashes == 0
}

fn main() -> std::process::ExitCode {
    let ok = if let Ok(target) = std::env::var("CLIMB_FUZZ_WORKER") {
        let secs = std::env::var("CLIMB_FUZZ_WORKER_SECONDS")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(1.0);
        let seed = std::env::var("CLIMB_FUZZ_WORKER_SEED")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(1);
        worker(&target, secs, seed);
        true
    } else if let Some(secs) = std::env::var("CLIMB_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
    {
        supervise(secs)
    } else {
        replay()
    };
    if ok {
        std::process::ExitCode::SUCCESS
    } else {
        std::process::ExitCode::FAILURE
    }
}
