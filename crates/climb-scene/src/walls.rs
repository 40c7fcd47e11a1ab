//! Seeded wall generators for users' studies (issue 10): each returns a valid [`Scene`] in the
//! file's units (mm), ready for `climb run` to plan and climb — the pegboard with holds moved
//! by grid holes ([`perturbed_pegboard`]), random walls of a given hold count or density within a
//! vertical band ([`random_wall`]), periodic ladders of a given height and row pattern
//! ([`ladder`]) and a wall of a given size from a hold list ([`from_holds`]). [`to_toml`] writes
//! a scene as text that [`Scene::from_str_at`] reads back identically.
//!
//! Every generator is deterministic for its seed: it draws from [`SplitMix64`] (the crate's
//! [`crate::rng`]), so a seed means the same wall on every platform and for every version of
//! the dependencies.
//!
//! Every wall uses the URDF path the caller gives (relative to where the scene is written), has
//! no start holds, no initial pose and no trajectory (so `climb run` plans the climb), and a render
//! camera and simulated Kinect placed to look at the whole board ([`fit_camera`]). Holds sit on the
//! drilled grid (pitch `hole_pitch_mm`, offset 0), at least [`EDGE_MARGIN_HOLES`] holes from every
//! edge, never two in one hole. The generated walls keep the top row at [`TOP_ROW_MM`] from the
//! top edge (inside the planner's default goal band `planning.top_margin_mm` = 200 mm) and the
//! lowest holds near [`BOTTOM_CLEARANCE_MM`] above the bottom edge, as on the shipped pegboard.

pub use crate::rng::SplitMix64;
use crate::{Camera, HoldSpec, Planning, Robot, Scene, SceneError, Simulation, Wall};
use std::collections::BTreeSet;
use std::path::{Component, Path, PathBuf};

/// Height of the top row below the board's top edge, mm: the shipped pegboard's top row
/// (y = 175 mm), inside the planner's default goal band (`planning.top_margin_mm` = 200 mm).
pub const TOP_ROW_MM: f64 = 175.0;

/// Clearance of the lowest holds above the board's bottom edge, mm: the pegboard's lowest
/// holds sit at y = 840 mm on its 910 mm board.
pub const BOTTOM_CLEARANCE_MM: f64 = 70.0;

/// Holds stay at least this many grid holes from every edge of the board (a ring needs board
/// around its bolt; one hole is 35 mm on the pegboard, three times the ring radius).
pub const EDGE_MARGIN_HOLES: f64 = 1.0;

/// Width of every ladder, mm: the pegboard's side (§6.2.2).
pub const LADDER_WIDTH_MM: f64 = 910.0;

/// Horizontal spacing of neighbouring holds in a ladder row unless the caller gives one, mm
/// (the pegboard's row spacing).
pub const LADDER_HOLD_SPACING_MM: f64 = 70.0;

/// Tallest wall a generator builds, mm: issue 10's goal of climbing walls up to 3 m.
pub const MAX_WALL_HEIGHT_MM: f64 = 3000.0;

/// Shortest wall a generator builds, mm: room for a top row at [`TOP_ROW_MM`], the robot
/// (0.40 m tall) below it and the bottom clearance.
pub const MIN_WALL_HEIGHT_MM: f64 = 500.0;

/// Hole pitch of the generated walls unless the caller gives one, mm (the pegboard's grid).
pub const DEFAULT_PITCH_MM: f64 = 35.0;

/// How many directions a perturbed hold tries before it stays where it is.
const MOVE_TRIES: usize = 16;

/// Slack when comparing distances computed from grid positions, mm (far below a hole).
const GRID_EPS_MM: f64 = 1e-6;

/// A wall generator's input that cannot make a wall.
#[derive(Debug, thiserror::Error)]
pub enum WallError {
    /// An argument out of range or not finite.
    #[error("wall `{generator}`: `{argument}` = {value}: {message}")]
    Argument {
        generator: &'static str,
        argument: &'static str,
        value: String,
        message: String,
    },
    /// Valid arguments that admit no wall (too many holds for the band and spacing, …).
    #[error("wall `{generator}`: {message}")]
    Infeasible {
        generator: &'static str,
        message: String,
    },
    /// The scene cannot be written as TOML.
    #[error("cannot write the scene as TOML: {0}")]
    Serialise(String),
    /// The generated scene failed the scene file's own validation (a bug in a generator).
    /// (Not a `#[source]`: the message carries the scene error, so a printed chain says it once.)
    #[error("the generated wall is not a valid scene: {0}")]
    Scene(SceneError),
}

impl From<SceneError> for WallError {
    fn from(e: SceneError) -> WallError {
        WallError::Scene(e)
    }
}

/// How many holds a random wall gets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HoldCount {
    /// Uniform in `min..=max` for each seed.
    Range { min: u32, max: u32 },
    /// Holds per square metre of the band between the top row and the lowest holds.
    PerSquareMetre(f64),
}

/// The arguments of [`random_wall`].
#[derive(Debug, Clone, PartialEq)]
pub struct RandomWall {
    /// Board width, mm.
    pub width_mm: f64,
    /// Board height, mm.
    pub height_mm: f64,
    /// Hole grid pitch, mm.
    pub pitch_mm: f64,
    /// Number or density of holds.
    pub holds: HoldCount,
    /// No two holds closer than this, mm.
    pub min_spacing_mm: f64,
    /// Width of the vertical band, centred on the board, that holds the holds, mm: drawn
    /// uniformly in `[band_mm[0], band_mm[1]]` for each seed.
    pub band_mm: [f64; 2],
}

impl Default for RandomWall {
    /// The pegboard's density as issue 10 tried it: 910 × 910 mm, 35 mm grid, 30–45 holds at
    /// least 70 mm apart in a band 300–650 mm wide.
    fn default() -> Self {
        RandomWall {
            width_mm: 910.0,
            height_mm: 910.0,
            pitch_mm: DEFAULT_PITCH_MM,
            holds: HoldCount::Range { min: 30, max: 45 },
            min_spacing_mm: 70.0,
            band_mm: [300.0, 650.0],
        }
    }
}

/// Row pattern of a [`ladder`]; `c` is the ladder's centre line and the spacing
/// [`LADDER_HOLD_SPACING_MM`] (or [`ladder_spaced`]'s).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LadderPattern {
    /// Two holds a row, [`LADDER_HOLD_SPACING_MM`] apart: x = c ± 35 mm.
    Pairs,
    /// Rows alternately offset by half the hold spacing, so each row's holds sit between the
    /// next row's: a pair at c ± 35 mm, then a triple at c − 70, c, c + 70 mm (the shipped
    /// pegboard's pattern).
    Staggered,
    /// Three holds a row, 70 mm apart: x = c − 70, c, c + 70 mm.
    Triples,
}

impl LadderPattern {
    /// The pattern's name as the CLI spells it.
    pub fn name(self) -> &'static str {
        match self {
            LadderPattern::Pairs => "pairs",
            LadderPattern::Staggered => "staggered",
            LadderPattern::Triples => "triples",
        }
    }
}

impl std::str::FromStr for LadderPattern {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "pairs" => Ok(LadderPattern::Pairs),
            "staggered" => Ok(LadderPattern::Staggered),
            "triples" => Ok(LadderPattern::Triples),
            _ => Err(format!(
                "unknown ladder pattern {s:?} (use pairs, staggered or triples)"
            )),
        }
    }
}

/// Check that `v` is finite and within `lo..=hi`.
fn in_range(
    generator: &'static str,
    argument: &'static str,
    v: f64,
    lo: f64,
    hi: f64,
) -> Result<(), WallError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(WallError::Argument {
            generator,
            argument,
            value: v.to_string(),
            message: format!("must be a finite number from {lo} to {hi}"),
        })
    }
}

/// The hole grid of a board: integer hole indices ↔ wall mm (offset 0), and the holes that keep
/// the edge margin.
#[derive(Debug, Clone, Copy)]
struct Grid {
    pitch_mm: f64,
    width_mm: f64,
    height_mm: f64,
}

impl Grid {
    /// Smallest and largest hole index along a side of `len_mm` that keep the edge margin.
    fn span(&self, len_mm: f64) -> (i64, i64) {
        let lo = EDGE_MARGIN_HOLES.ceil() as i64;
        let hi = ((len_mm + GRID_EPS_MM) / self.pitch_mm).floor() as i64 - lo;
        (lo, hi)
    }
    fn on_board(&self, (i, j): (i64, i64)) -> bool {
        let (xl, xh) = self.span(self.width_mm);
        let (yl, yh) = self.span(self.height_mm);
        (xl..=xh).contains(&i) && (yl..=yh).contains(&j)
    }
    fn mm(&self, (i, j): (i64, i64)) -> (f64, f64) {
        (i as f64 * self.pitch_mm, j as f64 * self.pitch_mm)
    }
    /// Holds without ids in the given holes.
    fn holds(&self, holes: Vec<(i64, i64)>) -> Vec<HoldSpec> {
        holes
            .into_iter()
            .map(|h| {
                let (x_mm, y_mm) = self.mm(h);
                HoldSpec {
                    id: None,
                    x_mm,
                    y_mm,
                    kind: Default::default(),
                }
            })
            .collect()
    }
    /// The nearest hole to a wall point.
    fn hole(&self, x_mm: f64, y_mm: f64) -> (i64, i64) {
        (
            (x_mm / self.pitch_mm).round() as i64,
            (y_mm / self.pitch_mm).round() as i64,
        )
    }
}

/// A scene of the given board with the generators' defaults: the pegboard's simulation step
/// (5 ms, one substep, as `scenes/pegboard_rhsa.toml`), the default planner settings, a camera and
/// Kinect fitted to the board, no start holds and no trajectory.
fn blank_scene(name: String, urdf: &Path, width_mm: f64, height_mm: f64, pitch_mm: f64) -> Scene {
    Scene {
        name,
        robot: Robot {
            urdf: urdf.to_path_buf(),
            joints_deg: Default::default(),
            start_holds: Default::default(),
            base_position_m: None,
            base_rpy_deg: None,
            description: None,
            hands: Default::default(),
        },
        wall: Wall {
            width_mm,
            height_mm,
            thickness_mm: 18.0,
            incline_deg: 90.0,
            panels: Vec::new(),
            bottom_mm: 0.0,
            hole_pitch_mm: pitch_mm,
            hole_offset_mm: [0.0, 0.0],
            hole_tolerance_mm: 0.5,
            ring: Default::default(),
            peg: Default::default(),
            jug: Default::default(),
            numbering: Default::default(),
            holds: Vec::new(),
        },
        servos: Default::default(),
        simulation: Simulation {
            dt_s: 0.005,
            substeps: 1,
            ..Default::default()
        },
        planning: Planning::default(),
        camera: fit_camera(width_mm, height_mm, 0.0),
        outputs: crate::Outputs {
            snapshot_every_s: 4.0,
            ..Default::default()
        },
        sensors: None,
        control: Default::default(),
        path: PathBuf::new(),
        description: climb_robot::khr3hv::description(),
    }
}

/// A render camera and Kinect pose that see the whole board of `width_mm` × `height_mm` whose
/// bottom edge is `bottom_mm` above the floor. The defaults (made for the 910 mm pegboard) are
/// scaled by the board's larger side / 910 mm: eye 1.6 m (scaled) in front of the board's centre
/// line and 0.3 m (scaled) above the point it looks at, 0.45 m up the board scaled by its height.
/// The Kinect looks square-on at the board's middle from 1.25 m scaled by height / 910 mm (so its
/// 43° vertical view spans the board with 10 % to spare), at most 3.6 m: its readings end at 4 m,
/// so on boards taller than about 2.6 m it sees the middle only (`planning.holds_from = "kinect"`
/// then fails with a clear error; the default plans on the scene's holds).
pub fn fit_camera(width_mm: f64, height_mm: f64, bottom_mm: f64) -> Camera {
    /// The side the default camera was set up for, m.
    const BASE_SIDE_M: f64 = 0.91;
    /// The default Kinect distance (its 43° vertical view spans the 910 mm board with 10 % to
    /// spare), m.
    const KINECT_MIN_M: f64 = 1.25;
    /// Kinect v1 readings end at 4 m (`climb_render::KINECT_MAX_MM`); keep the board's middle
    /// well inside, m.
    const KINECT_MAX_M: f64 = 3.6;
    let (w, h, b) = (width_mm / 1000.0, height_mm / 1000.0, bottom_mm / 1000.0);
    let s = w.max(h) / BASE_SIDE_M;
    let cx = w / 2.0;
    let mid = b + h / 2.0;
    let target_z = b + 0.45 * h / BASE_SIDE_M;
    let kinect_m = (KINECT_MIN_M * h / BASE_SIDE_M).clamp(KINECT_MIN_M, KINECT_MAX_M);
    // Rounded to 0.1 mm so the file reads cleanly; the view does not care.
    let r = |v: f64| (v * 1e4).round() / 1e4;
    Camera {
        eye_m: [r(cx), r(-1.6 * s), r(target_z + 0.3 * s)],
        target_m: [r(cx), 0.0, r(target_z)],
        kinect_eye_m: [r(cx), r(-kinect_m), r(mid)],
        kinect_target_m: [r(cx), 0.0, r(mid)],
        ..Default::default()
    }
}

/// The generators' names, as errors (and `climb wall`) call them.
mod generator {
    pub const PEGBOARD_PERTURBED: &str = "pegboard-perturbed";
    pub const RANDOM: &str = "random";
    pub const LADDER: &str = "ladder";
    pub const FROM_HOLDS: &str = "from-holds";
}

/// Check the generated scene by the file's own rules (writing and reading it back).
fn validated(scene: Scene) -> Result<Scene, WallError> {
    let text = to_toml(&scene)?;
    // Read at the scene's own path, so that a relative URDF finds its climbing description.
    let at = if scene.path.as_os_str().is_empty() {
        Path::new("<generated wall>")
    } else {
        scene.path.as_path()
    };
    let mut read = Scene::from_str_at(&text, at)?;
    // As read back: the robot's climbing description and servos are the URDF's.
    read.path = scene.path;
    Ok(read)
}

/// The pegboard `base` with each hold, with probability `p_move`, moved by 1..=`max_holes`
/// grid holes in one of the eight grid directions (diagonals move that many holes along both
/// axes). A move that would leave the board (or its edge margin) or put two holds in one hole
/// is drawn again, up to 16 times; after that the hold stays. Holds are visited in the file's
/// order. The base's board, servos, simulation, planning and outputs are kept; its URDF is
/// replaced by `urdf`, and its start holds, initial pose and trajectory are dropped, so that
/// `climb run` plans the climb. Holds keep explicit ids; the others are numbered again by the
/// wall's rule.
pub fn perturbed_pegboard(
    base: &Scene,
    p_move: f64,
    max_holes: u32,
    seed: u64,
    urdf: &Path,
) -> Result<Scene, WallError> {
    in_range(generator::PEGBOARD_PERTURBED, "p", p_move, 0.0, 1.0)?;
    if !(1..=10).contains(&max_holes) {
        return Err(WallError::Argument {
            generator: generator::PEGBOARD_PERTURBED,
            argument: "max_holes",
            value: max_holes.to_string(),
            message: "must be from 1 to 10 grid holes".into(),
        });
    }
    let w = &base.wall;
    if w.hole_offset_mm != [0.0, 0.0] {
        return Err(WallError::Argument {
            generator: generator::PEGBOARD_PERTURBED,
            argument: "base.wall.hole_offset_mm",
            value: format!("{:?}", w.hole_offset_mm),
            message: "the generators use a hole grid with offset 0".into(),
        });
    }
    let grid = Grid {
        pitch_mm: w.hole_pitch_mm,
        width_mm: w.width_mm,
        height_mm: w.height_mm,
    };
    let mut holes: Vec<(i64, i64)> = w.holds.iter().map(|h| grid.hole(h.x_mm, h.y_mm)).collect();
    let mut rng = SplitMix64::new(seed);
    const DIRS: [(i64, i64); 8] = [
        (1, 0),
        (1, 1),
        (0, 1),
        (-1, 1),
        (-1, 0),
        (-1, -1),
        (0, -1),
        (1, -1),
    ];
    for k in 0..holes.len() {
        if rng.next_f64() >= p_move {
            continue;
        }
        for _ in 0..MOVE_TRIES {
            let (dx, dy) = DIRS[rng.below(8) as usize];
            let n = rng.range_inclusive(1, max_holes as u64) as i64;
            let to = (holes[k].0 + dx * n, holes[k].1 + dy * n);
            if grid.on_board(to) && !holes.contains(&to) {
                holes[k] = to;
                break;
            }
        }
    }
    let mut scene = base.clone();
    scene.name = format!(
        "{} perturbed (p = {p_move}, up to {max_holes} holes, seed {seed})",
        if base.name.is_empty() {
            "pegboard"
        } else {
            &base.name
        }
    );
    scene.robot.urdf = urdf.to_path_buf();
    scene.robot.start_holds.clear();
    scene.robot.joints_deg.clear();
    scene.robot.base_position_m = None;
    scene.simulation.trajectory = None;
    scene.wall.holds = w
        .holds
        .iter()
        .zip(&holes)
        .map(|(h, &hole)| {
            let (x_mm, y_mm) = grid.mm(hole);
            HoldSpec {
                id: h.id.clone(),
                x_mm,
                y_mm,
                kind: h.kind,
            }
        })
        .collect();
    scene.camera = fit_camera(w.width_mm, w.height_mm, w.bottom_mm);
    scene.path = PathBuf::new();
    validated(scene)
}

/// Check a board's size and pitch.
fn check_board(
    g: &'static str,
    width_mm: f64,
    height_mm: f64,
    pitch_mm: f64,
) -> Result<Grid, WallError> {
    in_range(g, "width_mm", width_mm, 300.0, 5000.0)?;
    in_range(
        g,
        "height_mm",
        height_mm,
        MIN_WALL_HEIGHT_MM,
        MAX_WALL_HEIGHT_MM,
    )?;
    in_range(g, "pitch_mm", pitch_mm, 5.0, 100.0)?;
    Ok(Grid {
        pitch_mm,
        width_mm,
        height_mm,
    })
}

/// Hole rows of the top row and the lowest holds: the grid row nearest [`TOP_ROW_MM`] and the
/// lowest grid row at least [`BOTTOM_CLEARANCE_MM`] above the bottom edge.
fn top_and_bottom_rows(grid: &Grid) -> (i64, i64) {
    let top = (TOP_ROW_MM / grid.pitch_mm).round() as i64;
    let low = ((grid.height_mm - BOTTOM_CLEARANCE_MM + GRID_EPS_MM) / grid.pitch_mm).floor() as i64;
    let (yl, yh) = grid.span(grid.height_mm);
    (top.max(yl), low.min(yh))
}

/// A random wall: a board of `spec.width_mm` × `spec.height_mm` drilled on a `spec.pitch_mm`
/// grid, with holds on grid holes inside a vertical band centred on the board (its width drawn
/// uniformly from `spec.band_mm`) between the top row ([`TOP_ROW_MM`]) and the lowest row
/// ([`BOTTOM_CLEARANCE_MM`] above the bottom edge). It always has a pair of holds in the top row
/// and a pair in the lowest row (each pair the minimum spacing apart, rounded up to whole holes,
/// either side of the centre line), so a start and a goal exist; the other holds are drawn one
/// at a time uniformly among the holes at least `spec.min_spacing_mm` from every hold placed.
/// The count is drawn once from `spec.holds` (or is the density times the band's area between
/// the top and lowest rows, rounded). When the holes run out before the count is reached (random
/// packing fills about 60 % of a hexagonal one: 45 holds 70 mm apart need a band of about
/// 480 mm on a 910 mm board), the band and the positions are drawn again, up to 64 times, so
/// dense requests get the wider bands of their range.
pub fn random_wall(spec: &RandomWall, seed: u64, urdf: &Path) -> Result<Scene, WallError> {
    let grid = check_board(
        generator::RANDOM,
        spec.width_mm,
        spec.height_mm,
        spec.pitch_mm,
    )?;
    in_range(
        generator::RANDOM,
        "min_spacing_mm",
        spec.min_spacing_mm,
        0.0,
        500.0,
    )?;
    let usable_mm = spec.width_mm - 2.0 * EDGE_MARGIN_HOLES * spec.pitch_mm;
    in_range(
        generator::RANDOM,
        "band_mm (lower)",
        spec.band_mm[0],
        2.0 * spec.pitch_mm,
        usable_mm,
    )?;
    in_range(
        generator::RANDOM,
        "band_mm (upper)",
        spec.band_mm[1],
        spec.band_mm[0],
        usable_mm,
    )?;
    let mut rng = SplitMix64::new(seed);
    let (top, low) = top_and_bottom_rows(&grid);
    let rows_mm = (low - top) as f64 * spec.pitch_mm;
    let n = match spec.holds {
        HoldCount::Range { min, max } => {
            if min < 4 || max < min || max > 10_000 {
                return Err(WallError::Argument {
                    generator: generator::RANDOM,
                    argument: "holds",
                    value: format!("{min}..{max}"),
                    message: "must be a range min..max with 4 ≤ min ≤ max ≤ 10000".into(),
                });
            }
            Some(rng.range_inclusive(min as u64, max as u64) as usize)
        }
        HoldCount::PerSquareMetre(d) => {
            in_range(generator::RANDOM, "density_per_m2", d, 1.0, 10_000.0)?;
            None
        }
    };
    let mut last = None;
    for _ in 0..RANDOM_TRIES {
        let band_mm = spec.band_mm[0] + (spec.band_mm[1] - spec.band_mm[0]) * rng.next_f64();
        let n = n.unwrap_or_else(|| match spec.holds {
            HoldCount::PerSquareMetre(d) => ((d * band_mm * rows_mm / 1e6).round() as usize).max(4),
            HoldCount::Range { min, .. } => min as usize,
        });
        match place_random(spec, &grid, (top, low), band_mm, n, &mut rng)? {
            Ok(placed) => return finish_random(spec, seed, urdf, &grid, band_mm, placed),
            Err(short) => last = Some((short, n, band_mm)),
        }
    }
    let (short, n, band_mm) = last.unwrap_or((0, 0, 0.0));
    Err(WallError::Infeasible {
        generator: generator::RANDOM,
        message: format!(
            "only {short} of {n} holds fit at least {} mm apart in a band {band_mm:.0} mm wide \
             ({RANDOM_TRIES} draws, seed {seed}); ask for fewer holds, a wider band or a smaller spacing",
            spec.min_spacing_mm
        ),
    })
}

/// Draws of band and positions a random wall makes before it gives up.
const RANDOM_TRIES: usize = 64;

/// One draw of a random wall's holes in a band `band_mm` wide: `Ok(holes)`, or `Err(count)`
/// when only `count` holes fit.
fn place_random(
    spec: &RandomWall,
    grid: &Grid,
    (top, low): (i64, i64),
    band_mm: f64,
    n: usize,
    rng: &mut SplitMix64,
) -> Result<Result<Vec<(i64, i64)>, usize>, WallError> {
    let centre_mm = spec.width_mm / 2.0;
    let (x_lo, x_hi) = (centre_mm - band_mm / 2.0, centre_mm + band_mm / 2.0);
    // The pairs at the top and the bottom: holes either side of the centre line, the spacing apart.
    let half_holes = ((spec.min_spacing_mm - GRID_EPS_MM) / spec.pitch_mm / 2.0)
        .ceil()
        .max(1.0) as i64;
    let centre = (centre_mm / spec.pitch_mm).floor() as i64;
    // An even centre hole count puts the pair symmetric about the centre hole's middle.
    let (left, right) = if (centre_mm / spec.pitch_mm).fract().abs() < 1e-9 {
        (centre - half_holes, centre + half_holes)
    } else {
        (centre + 1 - half_holes, centre + half_holes)
    };
    let mut placed: Vec<(i64, i64)> = vec![(left, top), (right, top), (left, low), (right, low)];
    let in_band = |i: i64| {
        let x = i as f64 * spec.pitch_mm;
        x >= x_lo - GRID_EPS_MM && x <= x_hi + GRID_EPS_MM
    };
    if !placed.iter().all(|&h| in_band(h.0) && grid.on_board(h)) {
        return Err(WallError::Infeasible {
            generator: generator::RANDOM,
            message: format!(
                "a pair of holds {} mm apart does not fit in a band {band_mm:.0} mm wide \
                 (widen the band or lower the spacing)",
                2 * half_holes * spec.pitch_mm as i64
            ),
        });
    }
    let (xl, xh) = grid.span(spec.width_mm);
    let mut free: Vec<(i64, i64)> = (top..=low)
        .flat_map(|j| (xl..=xh).filter(|&i| in_band(i)).map(move |i| (i, j)))
        .collect();
    let far_enough = |a: (i64, i64), b: (i64, i64)| {
        let d = ((a.0 - b.0) as f64).hypot((a.1 - b.1) as f64) * spec.pitch_mm;
        a != b && d >= spec.min_spacing_mm - GRID_EPS_MM
    };
    free.retain(|&h| placed.iter().all(|&p| far_enough(h, p)));
    while placed.len() < n {
        if free.is_empty() {
            return Ok(Err(placed.len()));
        }
        let h = free.swap_remove(rng.below(free.len() as u64) as usize);
        placed.push(h);
        free.retain(|&f| far_enough(f, h));
    }
    Ok(Ok(placed))
}

/// The scene of a random wall's holes.
fn finish_random(
    spec: &RandomWall,
    seed: u64,
    urdf: &Path,
    grid: &Grid,
    band_mm: f64,
    placed: Vec<(i64, i64)>,
) -> Result<Scene, WallError> {
    let n = placed.len();
    let mut scene = blank_scene(
        format!(
            "random wall {:.0} × {:.0} mm, {n} holds ≥ {} mm apart, band {band_mm:.0} mm (seed {seed})",
            spec.width_mm, spec.height_mm, spec.min_spacing_mm
        ),
        urdf,
        spec.width_mm,
        spec.height_mm,
        spec.pitch_mm,
    );
    scene.wall.holds = grid.holds(placed);
    validated(scene)
}

/// A periodic ladder [`LADDER_WIDTH_MM`] wide and `height_mm` tall (500–3000 mm) on the 35 mm
/// grid: rows `row_spacing_mm` apart (a whole number of holes) from the top row at
/// [`TOP_ROW_MM`] down to the lowest row at least [`BOTTOM_CLEARANCE_MM`] above the bottom
/// edge, each row laid out by `pattern` about the centre line. The seed shifts the whole ladder
/// sideways by −2..=2 holes and, for `staggered`, picks whether the top row is a pair or a triple.
/// Neighbouring holds of a row are [`LADDER_HOLD_SPACING_MM`] apart ([`ladder_spaced`] takes
/// another spacing).
pub fn ladder(
    height_mm: f64,
    row_spacing_mm: f64,
    pattern: LadderPattern,
    seed: u64,
    urdf: &Path,
) -> Result<Scene, WallError> {
    ladder_spaced(
        height_mm,
        row_spacing_mm,
        pattern,
        LADDER_HOLD_SPACING_MM,
        seed,
        urdf,
    )
}

/// [`ladder`] with neighbouring holds of a row `hold_spacing_mm` apart (an even number of
/// 35 mm holes, so that a pair sits symmetric about the centre line; 70 mm suits the
/// KHR-3HV's hands, 350 mm the quadruped's limbs). Every hold stays a grid hole inside the
/// board's edges.
pub fn ladder_spaced(
    height_mm: f64,
    row_spacing_mm: f64,
    pattern: LadderPattern,
    hold_spacing_mm: f64,
    seed: u64,
    urdf: &Path,
) -> Result<Scene, WallError> {
    let grid = check_board(
        generator::LADDER,
        LADDER_WIDTH_MM,
        height_mm,
        DEFAULT_PITCH_MM,
    )?;
    let p = DEFAULT_PITCH_MM;
    in_range(
        generator::LADDER,
        "row_spacing_mm",
        row_spacing_mm,
        p,
        10.0 * p,
    )?;
    let row_holes = (row_spacing_mm / p).round();
    if (row_holes * p - row_spacing_mm).abs() > GRID_EPS_MM {
        return Err(WallError::Argument {
            generator: generator::LADDER,
            argument: "row_spacing_mm",
            value: row_spacing_mm.to_string(),
            message: format!("must be a whole number of {p} mm grid holes"),
        });
    }
    // A triple shifted two holes keeps the edge margin: 350 mm on the 35 mm grid.
    let widest_mm = ((LADDER_WIDTH_MM / 2.0 / p).round() - 2.0 - EDGE_MARGIN_HOLES) * p;
    in_range(
        generator::LADDER,
        "hold_spacing_mm",
        hold_spacing_mm,
        2.0 * p,
        widest_mm,
    )?;
    let spacing_holes = (hold_spacing_mm / p).round();
    if (spacing_holes * p - hold_spacing_mm).abs() > GRID_EPS_MM || spacing_holes as i64 % 2 != 0 {
        return Err(WallError::Argument {
            generator: generator::LADDER,
            argument: "hold_spacing_mm",
            value: hold_spacing_mm.to_string(),
            message: format!("must be an even number of {p} mm grid holes"),
        });
    }
    let mut rng = SplitMix64::new(seed);
    let shift = rng.range_inclusive(0, 4) as i64 - 2;
    let phase = rng.below(2) as i64;
    let centre = (LADDER_WIDTH_MM / 2.0 / p).round() as i64 + shift;
    let step = spacing_holes as i64;
    let half = step / 2;
    let pair = [centre - half, centre + step - half];
    let triple = [centre - step, centre, centre + step];
    let (top, low) = top_and_bottom_rows(&grid);
    let mut holes = Vec::new();
    for (r, j) in (top..=low).step_by(row_holes as usize).enumerate() {
        let row: &[i64] = match pattern {
            LadderPattern::Pairs => &pair,
            LadderPattern::Triples => &triple,
            LadderPattern::Staggered if (r as i64 + phase) % 2 == 0 => &pair,
            LadderPattern::Staggered => &triple,
        };
        holes.extend(row.iter().map(|&i| (i, j)));
    }
    let mut scene = blank_scene(
        format!(
            "ladder {} {height_mm:.0} mm, rows {row_spacing_mm} mm apart (seed {seed})",
            pattern.name()
        ),
        urdf,
        LADDER_WIDTH_MM,
        height_mm,
        p,
    );
    scene.wall.holds = grid.holds(holes);
    validated(scene)
}

/// A wall `width_mm` × `height_mm` drilled on a `pitch_mm` grid carrying `holds` (wall mm, from
/// the top-left corner, y down; ids kept where given). Each hold must lie on the board and
/// within the scene's hole tolerance (0.5 mm) of a grid hole, and is written at that hole;
/// two holds in one hole are an error.
pub fn from_holds(
    height_mm: f64,
    width_mm: f64,
    pitch_mm: f64,
    holds: &[HoldSpec],
    urdf: &Path,
) -> Result<Scene, WallError> {
    let grid = check_board(generator::FROM_HOLDS, width_mm, height_mm, pitch_mm)?;
    if holds.is_empty() {
        return Err(WallError::Argument {
            generator: generator::FROM_HOLDS,
            argument: "holds",
            value: "[]".into(),
            message: "the hold list is empty".into(),
        });
    }
    let tolerance_mm = 0.5;
    let mut seen = BTreeSet::new();
    let mut out = Vec::with_capacity(holds.len());
    for (k, h) in holds.iter().enumerate() {
        let name = h.id.clone().unwrap_or_else(|| format!("holds[{k}]"));
        let hole = grid.hole(h.x_mm, h.y_mm);
        let (x_mm, y_mm) = grid.mm(hole);
        let ok_finite = h.x_mm.is_finite() && h.y_mm.is_finite();
        let on_board =
            ok_finite && (0.0..=width_mm).contains(&h.x_mm) && (0.0..=height_mm).contains(&h.y_mm);
        if !on_board {
            return Err(WallError::Argument {
                generator: generator::FROM_HOLDS,
                argument: "holds",
                value: format!("{name} at ({}, {}) mm", h.x_mm, h.y_mm),
                message: format!("the hold must lie on the {width_mm} × {height_mm} mm board"),
            });
        }
        if (x_mm - h.x_mm).abs() > tolerance_mm || (y_mm - h.y_mm).abs() > tolerance_mm {
            return Err(WallError::Argument {
                generator: generator::FROM_HOLDS,
                argument: "holds",
                value: format!("{name} at ({}, {}) mm", h.x_mm, h.y_mm),
                message: format!(
                    "not on the {pitch_mm} mm hole grid; the nearest hole is at ({x_mm}, {y_mm}) mm"
                ),
            });
        }
        if !seen.insert(hole) {
            return Err(WallError::Argument {
                generator: generator::FROM_HOLDS,
                argument: "holds",
                value: format!("{name} at ({}, {}) mm", h.x_mm, h.y_mm),
                message: "another hold already sits in this hole".into(),
            });
        }
        out.push(HoldSpec {
            id: h.id.clone(),
            x_mm,
            y_mm,
            kind: h.kind,
        });
    }
    let mut scene = blank_scene(
        format!(
            "wall {width_mm:.0} × {height_mm:.0} mm with {} holds",
            out.len()
        ),
        urdf,
        width_mm,
        height_mm,
        pitch_mm,
    );
    scene.wall.holds = out;
    validated(scene)
}

/// The generated `scene` on a face of `incline_deg` from the horizontal (issue 26: below 90 a
/// slab, above an overhang), hinged at its bottom edge; the holds keep their wall coordinates,
/// measured along the face. 90 leaves the scene as it is.
pub fn inclined(mut scene: Scene, incline_deg: f64) -> Result<Scene, WallError> {
    use crate::validate::{INCLINE_MAX_DEG, INCLINE_MIN_DEG};
    if !(incline_deg.is_finite() && (INCLINE_MIN_DEG..=INCLINE_MAX_DEG).contains(&incline_deg)) {
        return Err(WallError::Argument {
            generator: "inclined",
            argument: "incline_deg",
            value: crate::num(incline_deg),
            message: format!(
                "the face's angle from the horizontal must lie in {} to {}° (90 vertical)",
                crate::num(INCLINE_MIN_DEG),
                crate::num(INCLINE_MAX_DEG)
            ),
        });
    }
    scene.wall.incline_deg = incline_deg;
    Ok(scene)
}

/// The generated `scene` on flat panels stacked from the bottom up, each `(incline_deg,
/// height_mm)`; the last one's height may be `None`: the rest of the board. The holds keep
/// their wall coordinates, measured along the faces unfolded flat. Checked by the scene file's
/// own rules ([`Scene`] validation of `[[wall.panels]]`).
pub fn panelled(mut scene: Scene, panels: &[(f64, Option<f64>)]) -> Result<Scene, WallError> {
    let bad = |value: String, message: String| WallError::Argument {
        generator: "panelled",
        argument: "panels",
        value,
        message,
    };
    let mut specs = Vec::new();
    let mut used = 0.0;
    for (k, &(incline_deg, height)) in panels.iter().enumerate() {
        let height_mm = match height {
            Some(h) => h,
            None if k + 1 == panels.len() => scene.wall.height_mm - used,
            None => {
                return Err(bad(
                    format!("panel {}", k + 1),
                    "only the top panel may leave out its height (it takes the rest)".into(),
                ));
            }
        };
        if !(height_mm.is_finite() && height_mm > 0.0) {
            return Err(bad(
                format!("panel {}: {} mm", k + 1, crate::num(height_mm)),
                format!(
                    "each panel needs a positive height, and together at most the board's {} mm",
                    crate::num(scene.wall.height_mm)
                ),
            ));
        }
        used += height_mm;
        specs.push(crate::PanelSpec {
            height_mm,
            incline_deg,
        });
    }
    scene.wall.panels = specs;
    validated(scene)
}

/// `scene` with each hold's kind drawn from `mix` (kinds with positive weights, any scale) by a
/// stream seeded with `seed`, and the hands given: the same seed gives the same kinds. One
/// kind with any weight makes every hold that kind.
pub fn with_kinds(
    mut scene: Scene,
    mix: &[(crate::HoldKind, f64)],
    hands: crate::Hands,
    seed: u64,
) -> Result<Scene, WallError> {
    let bad = |value: String, message: &str| WallError::Argument {
        generator: "with_kinds",
        argument: "kinds",
        value,
        message: message.into(),
    };
    if mix.is_empty() {
        return Err(bad("(none)".into(), "give at least one hold kind"));
    }
    if let Some((k, w)) = mix.iter().find(|(_, w)| !(w.is_finite() && *w > 0.0)) {
        return Err(bad(
            format!("{k}:{w}"),
            "a kind's weight must be a positive number",
        ));
    }
    let total: f64 = mix.iter().map(|(_, w)| w).sum();
    let stream = crate::rng::Stream::new(seed, 0, "hold_kinds");
    for (i, h) in scene.wall.holds.iter_mut().enumerate() {
        let mut u = stream.uniform_at(i as u64) * total;
        h.kind = mix[mix.len() - 1].0;
        for (k, w) in mix {
            if u < *w {
                h.kind = *k;
                break;
            }
            u -= w;
        }
    }
    scene.robot.hands = hands;
    validated(scene)
}

/// Keys that a scene file must carry even when they equal the parse defaults' placeholders.
const REQUIRED_KEYS: [&str; 4] = [
    "robot.urdf",
    "wall.width_mm",
    "wall.height_mm",
    "wall.hole_pitch_mm",
];

/// Remove from `t` every key whose value equals the same key's in `defaults` (recursing into
/// tables; a table left empty goes too), except the required keys.
fn strip_defaults(t: &mut toml::Table, defaults: &toml::Table, prefix: &str) {
    let keys: Vec<String> = t.keys().cloned().collect();
    for k in keys {
        let dotted = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        if REQUIRED_KEYS.contains(&dotted.as_str()) {
            continue;
        }
        let Some(d) = defaults.get(&k) else { continue };
        let remove = match (t.get_mut(&k), d) {
            (Some(toml::Value::Table(sub)), toml::Value::Table(dsub)) => {
                strip_defaults(sub, dsub, &dotted);
                sub.is_empty()
            }
            (Some(v), d) => v == d,
            (None, _) => false,
        };
        if remove {
            t.remove(&k);
        }
    }
}

/// The scene as TOML text that [`Scene::from_str_at`] reads back into an equal scene (its
/// `path` aside, which is not part of the file). Keys equal to the file's defaults are left
/// out, so the file says what is particular to the wall and follows the defaults of the
/// version that reads it for everything else.
pub fn to_toml(scene: &Scene) -> Result<String, WallError> {
    let ser = |e: toml::ser::Error| WallError::Serialise(e.to_string());
    let mut table = toml::Table::try_from(scene).map_err(ser)?;
    let minimal = "[robot]\nurdf = \"\"\n[wall]\nwidth_mm = 0\nheight_mm = 0\nhole_pitch_mm = 0\n";
    let defaults: Scene =
        toml::from_str(minimal).map_err(|e| WallError::Serialise(e.to_string()))?;
    let defaults = toml::Table::try_from(&defaults).map_err(ser)?;
    strip_defaults(&mut table, &defaults, "");
    toml::to_string(&table).map_err(ser)
}

/// `to` relative to the folder `from_dir` (both made absolute against the current folder and
/// normalised lexically: `.` dropped, `..` taken against the preceding name). Used to write a
/// scene's `robot.urdf` relative to the scene's own folder. Paths on different roots (Windows
/// drives) come back absolute.
pub fn relative_path(from_dir: &Path, to: &Path) -> std::io::Result<PathBuf> {
    let cwd = std::env::current_dir()?;
    let norm = |p: &Path| -> PathBuf {
        let abs = if p.is_absolute() {
            p.to_path_buf()
        } else {
            cwd.join(p)
        };
        let mut out = PathBuf::new();
        for c in abs.components() {
            match c {
                Component::CurDir => {}
                Component::ParentDir => {
                    out.pop();
                }
                c => out.push(c),
            }
        }
        out
    };
    let (from, to) = (norm(from_dir), norm(to));
    let (fc, tc): (Vec<_>, Vec<_>) = (from.components().collect(), to.components().collect());
    if fc.first() != tc.first() {
        return Ok(to);
    }
    let common = fc.iter().zip(&tc).take_while(|(a, b)| a == b).count();
    let mut rel = PathBuf::new();
    for _ in common..fc.len() {
        rel.push("..");
    }
    for c in &tc[common..] {
        rel.push(c);
    }
    Ok(rel)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths() {
        let p = relative_path(Path::new("/a/b/out"), Path::new("/a/urdf/k.urdf")).unwrap();
        assert_eq!(p, PathBuf::from("../../urdf/k.urdf"));
        let p = relative_path(Path::new("/a/./b"), Path::new("/a/b/c/../k.urdf")).unwrap();
        assert_eq!(p, PathBuf::from("k.urdf"));
    }
}
