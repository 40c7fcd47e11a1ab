//! Planner generality study (issue 10): for a range of seeds, write walls of each family with
//! `climb wall`, climb each with `climb run WALL --out DIR --no-frames`, print one line per wall
//! and a table of success rates per family.
//!
//! ```sh
//! cargo build --release -p climb-cli
//! cargo run --release -p climb-cli --example wall_study -- --seeds 0..5
//! ```
//!
//! Options: `--seeds A..B` (default 0..5), `--families perturbed,random,ladder-pairs,…` (default
//! all five), `--height-mm H` of perturbed/random walls (910; the pegboard stays 910),
//! `--ladder-height-mm H[,H…]` (1500; several heights make one family each, `ladder-pairs@3000`), `--climb PATH` (default `target/release/climb` of this
//! repository), `--dir DIR` (default a fresh folder under the system's temp folder; the walls,
//! run folders and `study.csv` stay there). A wall succeeds when `climb run` exits 0 and its
//! summary says `reached_top`.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The families the study knows, with the `climb wall` arguments of each (height filled in).
const FAMILIES: [&str; 5] = [
    "perturbed",
    "random",
    "ladder-pairs",
    "ladder-staggered",
    "ladder-triples",
];

struct Options {
    seeds: std::ops::Range<u64>,
    families: Vec<String>,
    height_mm: f64,
    ladder_heights_mm: Vec<f64>,
    climb: PathBuf,
    dir: PathBuf,
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn parse_args() -> Result<Options, String> {
    let mut o = Options {
        seeds: 0..5,
        families: FAMILIES.iter().map(|s| s.to_string()).collect(),
        height_mm: 910.0,
        ladder_heights_mm: vec![1500.0],
        climb: repo().join("target/release/climb"),
        dir: std::env::temp_dir().join(format!("climb-wall-study-{}", std::process::id())),
    };
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = || {
            it.next()
                .cloned()
                .ok_or_else(|| format!("`{a}` needs a value"))
        };
        let num = |v: String| {
            v.parse::<f64>()
                .map_err(|_| format!("`{a}` = {v:?} is not a number"))
        };
        match a.as_str() {
            "--seeds" => {
                let v = value()?;
                let (lo, hi) = v
                    .split_once("..")
                    .ok_or_else(|| format!("`--seeds` = {v:?}: use A..B"))?;
                let p = |s: &str| {
                    s.parse::<u64>()
                        .map_err(|_| format!("`--seeds` = {v:?}: {s:?} is not a seed"))
                };
                o.seeds = p(lo)?..p(hi)?;
            }
            "--families" => {
                o.families = value()?.split(',').map(|s| s.trim().to_string()).collect();
                if let Some(f) = o.families.iter().find(|f| !FAMILIES.contains(&f.as_str())) {
                    return Err(format!(
                        "unknown family {f:?} (known: {})",
                        FAMILIES.join(", ")
                    ));
                }
            }
            "--height-mm" => o.height_mm = num(value()?)?,
            "--ladder-height-mm" => {
                o.ladder_heights_mm = value()?
                    .split(',')
                    .map(|v| num(v.trim().to_string()))
                    .collect::<Result<_, _>>()?;
            }
            "--climb" => o.climb = PathBuf::from(value()?),
            "--dir" => o.dir = PathBuf::from(value()?),
            "-h" | "--help" => {
                return Err(
                    "usage: wall_study [--seeds A..B] [--families F,…] [--height-mm H] \
                            [--ladder-height-mm H,…] [--climb PATH] [--dir DIR]"
                        .into(),
                );
            }
            _ => return Err(format!("unknown argument `{a}`")),
        }
    }
    Ok(o)
}

/// One wall's outcome.
struct Outcome {
    family: String,
    seed: u64,
    code: Option<i32>,
    reached_top: Option<bool>,
    limb_moves: Option<u64>,
    fell: Option<bool>,
    max_torque_fraction: Option<f64>,
    failure: String,
    wall_s: f64,
}

impl Outcome {
    fn success(&self) -> bool {
        self.code == Some(0) && self.reached_top == Some(true)
    }
}

/// The `climb wall` arguments of a family.
fn wall_args(family: &str, ladder_height_mm: f64, o: &Options) -> Vec<String> {
    let h = |v: f64| v.to_string();
    let mut a: Vec<String> = match family {
        "perturbed" => vec![
            "pegboard-perturbed".into(),
            "--base".into(),
            repo()
                .join("scenes/pegboard_rhsa.toml")
                .display()
                .to_string(),
            "--p".into(),
            "0.3".into(),
            "--max-holes".into(),
            "2".into(),
        ],
        "random" => vec![
            "random".into(),
            "--holds".into(),
            "30..45".into(),
            "--min-spacing-mm".into(),
            "70".into(),
            "--band-mm".into(),
            "300..650".into(),
            "--height-mm".into(),
            h(o.height_mm),
        ],
        ladder => vec![
            "ladder".into(),
            "--height-mm".into(),
            h(ladder_height_mm),
            "--row-mm".into(),
            "70".into(),
            "--pattern".into(),
            ladder.trim_start_matches("ladder-").into(),
        ],
    };
    a.extend([
        "--urdf".into(),
        repo().join("urdf/khr3hv.urdf").display().to_string(),
    ]);
    a
}

/// The last non-empty line of a process's stderr.
fn last_line(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes)
        .lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("")
        .trim()
        .to_string()
}

fn study_one(label: &str, family: &str, ladder_height_mm: f64, seed: u64, o: &Options) -> Outcome {
    let wall = o.dir.join(format!("{label}-{seed}.toml"));
    let run_dir = o.dir.join(format!("{label}-{seed}"));
    let mut out = Outcome {
        family: label.to_string(),
        seed,
        code: None,
        reached_top: None,
        limb_moves: None,
        fell: None,
        max_torque_fraction: None,
        failure: String::new(),
        wall_s: 0.0,
    };
    let gen_out = Command::new(&o.climb)
        .arg("wall")
        .args(wall_args(family, ladder_height_mm, o))
        .args(["--seed", &seed.to_string(), "--out"])
        .arg(&wall)
        .output();
    match gen_out {
        Ok(g) if g.status.success() => {}
        Ok(g) => {
            out.code = g.status.code();
            out.failure = format!("climb wall: {}", last_line(&g.stderr));
            return out;
        }
        Err(e) => {
            out.failure = format!("cannot start {}: {e}", o.climb.display());
            return out;
        }
    }
    let t0 = std::time::Instant::now();
    let run = Command::new(&o.climb)
        .arg("run")
        .arg(&wall)
        .arg("--out")
        .arg(&run_dir)
        .arg("--no-frames")
        .output();
    out.wall_s = t0.elapsed().as_secs_f64();
    let run = match run {
        Ok(r) => r,
        Err(e) => {
            out.failure = format!("cannot start {}: {e}", o.climb.display());
            return out;
        }
    };
    out.code = run.status.code();
    if !run.status.success() {
        out.failure = last_line(&run.stderr);
    }
    if let Some(v) = std::fs::read(run_dir.join("summary.json"))
        .ok()
        .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok())
    {
        out.reached_top = v["reached_top"].as_bool();
        out.limb_moves = v["limb_moves"].as_u64();
        out.fell = v["fell"].as_bool();
        out.max_torque_fraction = v["max_torque_fraction"].as_f64();
    }
    out
}

fn opt<T: std::fmt::Display>(v: &Option<T>) -> String {
    v.as_ref()
        .map(|v| v.to_string())
        .unwrap_or_else(|| "-".into())
}

fn csv_field(s: &str) -> String {
    format!("\"{}\"", s.replace('"', "\"\""))
}

fn write_csv(path: &Path, rows: &[Outcome]) -> std::io::Result<()> {
    let mut s = String::from(
        "family,seed,exit_code,reached_top,limb_moves,fell,max_torque_fraction,run_s,failure\n",
    );
    for r in rows {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{:.2},{}\n",
            r.family,
            r.seed,
            opt(&r.code),
            opt(&r.reached_top),
            opt(&r.limb_moves),
            opt(&r.fell),
            r.max_torque_fraction
                .map(|f| format!("{f:.3}"))
                .unwrap_or_else(|| "-".into()),
            r.wall_s,
            csv_field(&r.failure)
        ));
    }
    let tmp = path.with_extension("csv.tmp");
    std::fs::write(&tmp, s)?;
    std::fs::rename(&tmp, path)
}

fn main() -> std::process::ExitCode {
    let o = match parse_args() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("error: {e}");
            return std::process::ExitCode::from(2);
        }
    };
    if !o.climb.is_file() {
        eprintln!(
            "error: `{}` does not exist; build it with `cargo build --release -p climb-cli` or pass --climb PATH",
            o.climb.display()
        );
        return std::process::ExitCode::from(2);
    }
    if let Err(e) = std::fs::create_dir_all(&o.dir) {
        eprintln!("error: cannot create `{}`: {e}", o.dir.display());
        return std::process::ExitCode::from(2);
    }
    println!("walls and runs in {}", o.dir.display());
    println!(
        "{:<22} {:>4} {:>4} {:>7} {:>5} {:>5} {:>6} {:>6}  failure",
        "family", "seed", "exit", "top", "moves", "fell", "torque", "run_s"
    );
    // (label, family, ladder height): one entry per ladder height when several are asked for.
    let mut groups: Vec<(String, String, f64)> = Vec::new();
    for family in &o.families {
        if family.starts_with("ladder") && o.ladder_heights_mm.len() > 1 {
            for &h in &o.ladder_heights_mm {
                groups.push((format!("{family}@{h}"), family.clone(), h));
            }
        } else {
            groups.push((family.clone(), family.clone(), o.ladder_heights_mm[0]));
        }
    }
    let mut rows = Vec::new();
    for (label, family, height) in &groups {
        for seed in o.seeds.clone() {
            let r = study_one(label, family, *height, seed, &o);
            println!(
                "{:<22} {:>4} {:>4} {:>7} {:>5} {:>5} {:>6} {:>6.1}  {}",
                r.family,
                r.seed,
                opt(&r.code),
                opt(&r.reached_top),
                opt(&r.limb_moves),
                opt(&r.fell),
                r.max_torque_fraction
                    .map(|f| format!("{f:.3}"))
                    .unwrap_or_else(|| "-".into()),
                r.wall_s,
                r.failure
            );
            rows.push(r);
        }
    }
    println!();
    println!(
        "| family | walls | exit 0 | reached top | fell | success |\n|---|---|---|---|---|---|"
    );
    for (family, _, _) in &groups {
        let f: Vec<&Outcome> = rows.iter().filter(|r| &r.family == family).collect();
        let n = f.len();
        let ok = f.iter().filter(|r| r.success()).count();
        println!(
            "| {family} | {n} | {} | {} | {} | {ok}/{n} ({:.0} %) |",
            f.iter().filter(|r| r.code == Some(0)).count(),
            f.iter().filter(|r| r.reached_top == Some(true)).count(),
            f.iter().filter(|r| r.fell == Some(true)).count(),
            100.0 * ok as f64 / n.max(1) as f64
        );
    }
    let csv = o.dir.join("study.csv");
    match write_csv(&csv, &rows) {
        Ok(()) => println!("\nwrote {}", csv.display()),
        Err(e) => eprintln!("cannot write `{}`: {e}", csv.display()),
    }
    std::process::ExitCode::SUCCESS
}
