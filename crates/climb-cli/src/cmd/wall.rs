//! `climb wall KIND … --out FILE.toml`: write a seeded wall scene for a study (issue 10) — the
//! pegboard with holds moved by grid holes, a random wall, a periodic ladder, or a wall from a
//! hold list. The generators are `climb_scene::walls`; this file parses arguments, computes the
//! URDF path relative to the output's folder, writes the scene atomically and reads it back.

use anyhow::{Context, bail};
use climb_scene::walls::{self, HoldCount, LadderPattern, RandomWall};
use climb_scene::{HoldSpec, Scene};
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The robot every generated wall uses unless `--urdf` says otherwise (relative to the
/// current folder, as when `climb` runs from the repository root).
const DEFAULT_URDF: &str = "urdf/khr3hv.urdf";

#[derive(clap::Args)]
pub struct Args {
    #[command(subcommand)]
    kind: Kind,
}

#[derive(clap::Subcommand)]
enum Kind {
    /// A pegboard with each hold moved, with probability P, by 1..=MAX_HOLES grid holes.
    PegboardPerturbed(Perturbed),
    /// Random holds on the grid within a vertical band, at least a spacing apart, with a top
    /// row and holds near the bottom.
    Random(Random),
    /// A periodic ladder 910 mm wide: rows of a pattern, a row spacing apart.
    Ladder(Ladder),
    /// A wall of a given size carrying the holds of a file (`[[wall.holds]]`, as `climb detect` writes).
    FromHolds(FromHolds),
}

/// Options every kind takes.
#[derive(clap::Args)]
struct Output {
    /// The scene file to write (TOML).
    #[arg(long)]
    out: PathBuf,
    /// The robot's URDF (written relative to the output's folder) [default: the base scene's
    /// for pegboard-perturbed, else urdf/khr3hv.urdf].
    #[arg(long)]
    urdf: Option<PathBuf>,
    /// The face's angle from the horizontal, degrees: 90 vertical, below a slab leaning away,
    /// above an overhang (60–135); the holds keep their wall coordinates along the face.
    #[arg(long, default_value_t = 90.0)]
    incline_deg: f64,
    /// Flat panels from the bottom up instead of one face, each `INCLINE_DEG@HEIGHT_MM`, the
    /// top one's height left out to take the rest: `120@600,90` is a 600 mm overhang of 30°
    /// under a vertical headwall (a kicker). The holds keep their wall coordinates, measured
    /// along the panels unfolded flat.
    #[arg(long, conflicts_with = "incline_deg")]
    panels: Option<String>,
    /// The holds' kinds: one kind (`ring`, `peg` or `jug`) for all, or a seeded mix of
    /// `KIND:WEIGHT` pairs, `ring:3,jug:1` (drawn with the generator's seed).
    #[arg(long, default_value = "ring")]
    kinds: String,
    /// The robot's hands: `hooks` (rings and pegs) or `rubber` (jugs too, §7.2).
    #[arg(long, default_value = "hooks")]
    hands: String,
}

/// `--kinds`: `KIND` or `KIND:WEIGHT` pairs separated by commas.
fn parse_kinds(text: &str) -> anyhow::Result<Vec<(climb_scene::HoldKind, f64)>> {
    text.split(',')
        .map(|part| {
            let (kind, weight) = part.split_once(':').unwrap_or((part, "1"));
            let kind = kind
                .trim()
                .parse()
                .map_err(|e| anyhow::anyhow!("--kinds `{text}`: {e}"))?;
            let weight = weight.trim().parse::<f64>().map_err(|_| {
                anyhow::anyhow!("--kinds `{text}`: `{weight}` is not a number (a weight)")
            })?;
            Ok((kind, weight))
        })
        .collect()
}

/// `--panels`: `INCLINE_DEG@HEIGHT_MM` pairs separated by commas, the last height optional.
fn parse_panels(text: &str) -> anyhow::Result<Vec<(f64, Option<f64>)>> {
    let number = |s: &str, what: &str| -> anyhow::Result<f64> {
        s.trim()
            .parse::<f64>()
            .map_err(|_| anyhow::anyhow!("--panels `{text}`: `{s}` is not a number ({what})"))
    };
    text.split(',')
        .map(|part| match part.split_once('@') {
            Some((deg, h)) => Ok((
                number(deg, "an incline, degrees")?,
                Some(number(h, "a height, mm")?),
            )),
            None => Ok((number(part, "an incline, degrees")?, None)),
        })
        .collect()
}

/// The board's width and hole grid of the kinds that take a board size (after its height).
#[derive(clap::Args)]
struct Board {
    /// Board width, mm.
    #[arg(long, default_value_t = 910.0)]
    width_mm: f64,
    /// Hole grid pitch, mm.
    #[arg(long, default_value_t = walls::DEFAULT_PITCH_MM)]
    pitch_mm: f64,
}

#[derive(clap::Args)]
struct Perturbed {
    /// The pegboard to perturb (its board, servos, simulation, planning and outputs are kept:
    /// the shipped one is planned by the contact planner, row by row).
    #[arg(long, default_value = "scenes/pegboard.toml")]
    base: PathBuf,
    /// Probability that a hold moves.
    #[arg(long, default_value_t = 0.3)]
    p: f64,
    /// Largest move, grid holes.
    #[arg(long, default_value_t = 2)]
    max_holes: u32,
    /// Seed of the generator.
    #[arg(long)]
    seed: u64,
    #[command(flatten)]
    output: Output,
}

#[derive(clap::Args)]
struct Random {
    /// Number of holds, MIN..MAX (or N), drawn per seed.
    #[arg(long, default_value = "30..45", conflicts_with = "density_per_m2")]
    holds: String,
    /// Holds per square metre of the band instead of --holds.
    #[arg(long)]
    density_per_m2: Option<f64>,
    /// No two holds closer than this, mm.
    #[arg(long, default_value_t = 70.0)]
    min_spacing_mm: f64,
    /// Width of the band centred on the board that holds the holds, MIN..MAX (or W) mm, drawn per seed.
    #[arg(long, default_value = "300..650")]
    band_mm: String,
    /// Board height, mm.
    #[arg(long, default_value_t = 910.0)]
    height_mm: f64,
    #[command(flatten)]
    board: Board,
    /// Seed of the generator.
    #[arg(long)]
    seed: u64,
    #[command(flatten)]
    output: Output,
}

#[derive(clap::Args)]
struct Ladder {
    /// Board height, mm (500 to 3000).
    #[arg(long)]
    height_mm: f64,
    /// Row spacing, mm (a whole number of 35 mm holes).
    #[arg(long, default_value_t = 70.0)]
    row_mm: f64,
    /// Row pattern: pairs, staggered or triples.
    #[arg(long, default_value = "pairs")]
    pattern: LadderPattern,
    /// Spacing of neighbouring holds in a row, mm (an even number of 35 mm holes, at most
    /// 350): 70 for the KHR-3HV's hands, 350 for the quadruped's limbs.
    #[arg(long, default_value_t = climb_scene::walls::LADDER_HOLD_SPACING_MM)]
    spacing_mm: f64,
    /// Seed of the generator (a sideways shift, and the phase of `staggered`).
    #[arg(long)]
    seed: u64,
    #[command(flatten)]
    output: Output,
}

#[derive(clap::Args)]
struct FromHolds {
    /// Board height, mm.
    #[arg(long)]
    height_mm: f64,
    #[command(flatten)]
    board: Board,
    /// TOML file of `[[wall.holds]]` (or `[[holds]]`) entries with `x_mm`, `y_mm` and an optional `id`.
    #[arg(long)]
    holds_file: PathBuf,
    #[command(flatten)]
    output: Output,
}

/// A hold list file: `climb detect`'s `[[wall.holds]]`, a scene file, or bare `[[holds]]`.
#[derive(Deserialize)]
struct HoldsFile {
    #[serde(default)]
    wall: Option<HoldsWall>,
    #[serde(default)]
    holds: Vec<HoldSpec>,
}

#[derive(Deserialize)]
struct HoldsWall {
    #[serde(default)]
    holds: Vec<HoldSpec>,
}

/// Parse `MIN..MAX` (or a single value, meaning MIN = MAX).
fn parse_range<T: std::str::FromStr>(option: &str, s: &str) -> anyhow::Result<(T, T)> {
    let parse = |v: &str| {
        v.trim()
            .parse::<T>()
            .map_err(|_| anyhow::anyhow!("`{option}` = {s:?}: {v:?} is not a number"))
    };
    match s.split_once("..") {
        Some((a, b)) => Ok((parse(a)?, parse(b.trim_start_matches('='))?)),
        None => Ok((parse(s)?, parse(s)?)),
    }
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let mut seed = 0;
    let (scene, output, what) = match args.kind {
        Kind::PegboardPerturbed(a) => {
            let base = Scene::from_file(&a.base)?;
            let urdf = a.output.urdf.clone().unwrap_or_else(|| base.urdf_path());
            let s = walls::perturbed_pegboard(&base, a.p, a.max_holes, a.seed, &urdf)?;
            seed = a.seed;
            (s, a.output, format!("pegboard-perturbed (seed {})", a.seed))
        }
        Kind::Random(a) => {
            let holds = match a.density_per_m2 {
                Some(d) => HoldCount::PerSquareMetre(d),
                None => {
                    let (min, max) = parse_range::<u32>("--holds", &a.holds)?;
                    HoldCount::Range { min, max }
                }
            };
            let (lo, hi) = parse_range::<f64>("--band-mm", &a.band_mm)?;
            let spec = RandomWall {
                width_mm: a.board.width_mm,
                height_mm: a.height_mm,
                pitch_mm: a.board.pitch_mm,
                holds,
                min_spacing_mm: a.min_spacing_mm,
                band_mm: [lo, hi],
            };
            let urdf = default_urdf(&a.output)?;
            let s = walls::random_wall(&spec, a.seed, &urdf)?;
            seed = a.seed;
            (s, a.output, format!("random (seed {})", a.seed))
        }
        Kind::Ladder(a) => {
            let urdf = default_urdf(&a.output)?;
            let s = walls::ladder_spaced(
                a.height_mm,
                a.row_mm,
                a.pattern,
                a.spacing_mm,
                a.seed,
                &urdf,
            )?;
            seed = a.seed;
            (s, a.output, format!("ladder (seed {})", a.seed))
        }
        Kind::FromHolds(a) => {
            let text = std::fs::read_to_string(&a.holds_file)
                .with_context(|| format!("cannot read `{}`", a.holds_file.display()))?;
            let file: HoldsFile = toml::from_str(&text)
                .with_context(|| format!("`{}` is not a hold list", a.holds_file.display()))?;
            let mut holds = file.holds;
            holds.extend(file.wall.map(|w| w.holds).unwrap_or_default());
            let urdf = default_urdf(&a.output)?;
            let s = walls::from_holds(
                a.height_mm,
                a.board.width_mm,
                a.board.pitch_mm,
                &holds,
                &urdf,
            )
            .with_context(|| format!("holds of `{}`", a.holds_file.display()))?;
            (s, a.output, "from-holds".to_string())
        }
    };
    let scene = match &output.panels {
        Some(p) => walls::panelled(scene, &parse_panels(p)?)?,
        None => walls::inclined(scene, output.incline_deg)?,
    };
    let hands = match output.hands.as_str() {
        "hooks" => climb_scene::Hands::Hooks,
        "rubber" => climb_scene::Hands::Rubber,
        other => bail!("--hands `{other}`: use hooks or rubber"),
    };
    let scene = if output.kinds == "ring" && hands.is_hooks() {
        scene
    } else {
        walls::with_kinds(scene, &parse_kinds(&output.kinds)?, hands, seed)?
    };
    write(scene, &output, &what)
}

/// The URDF to use: `--urdf`, else [`DEFAULT_URDF`].
fn default_urdf(o: &Output) -> anyhow::Result<PathBuf> {
    Ok(o.urdf
        .clone()
        .unwrap_or_else(|| PathBuf::from(DEFAULT_URDF)))
}

/// Write the scene to `--out` with its URDF relative to the output's folder, and read it back.
fn write(mut scene: Scene, o: &Output, what: &str) -> anyhow::Result<ExitCode> {
    if !scene.robot.urdf.is_file() {
        bail!(
            "the robot's URDF `{}` does not exist (pass --urdf PATH)",
            scene.robot.urdf.display()
        );
    }
    let dir = match o.out.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    scene.robot.urdf =
        walls::relative_path(&dir, &scene.robot.urdf).context("cannot find the current folder")?;
    let body = walls::to_toml(&scene)?;
    let text = format!(
        "# Generated by `climb wall {what}`: {}.\n# {} {}holds; wall mm from the top-left \
         corner, x right, y down. No start holds: `climb run` plans the climb.\n\n{body}",
        scene.name,
        scene.wall.holds.len(),
        if scene.wall.holds.iter().all(|h| h.kind.is_ring()) {
            "ring "
        } else {
            ""
        }
    );
    crate::cmd::write_atomic(&o.out, text.as_bytes())?;
    let back = Scene::from_file(&o.out)?;
    if !back.urdf_path().is_file() {
        bail!(
            "{}: `robot.urdf` = {:?} does not resolve to a file",
            o.out.display(),
            back.robot.urdf
        );
    }
    let top = back
        .holds()
        .iter()
        .map(|h| h.y_mm)
        .fold(f64::INFINITY, f64::min);
    println!(
        "wall       {} × {} mm, {} holds, top row at y = {top} mm ({})",
        back.wall.width_mm,
        back.wall.height_mm,
        back.wall.holds.len(),
        Path::new(&o.out).display()
    );
    Ok(ExitCode::SUCCESS)
}
