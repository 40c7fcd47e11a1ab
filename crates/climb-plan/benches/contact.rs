//! Contact-planner benchmark (harness = false): planning time of `climb_plan::contact::plan`
//! against wall height (the generated ladders of `climb wall ladder`, 70 mm rows, of the three
//! row patterns, seed 1, at 0.9, 1.5 and 3 m) and against hold count (random walls of the
//! pegboard's size with 30, 45 and 60 holds, seed 1). Each wall is planned three times on the
//! calling thread (the planner uses one core); it prints the median time, the peak heap the
//! plan allocated (a counting allocator: the largest live heap during the plan less the heap
//! live before it), the stances expanded, the stance and move checks run, and the planned
//! climb's simulated time per metre the pelvis rises (the trajectory's length over the rise
//! from the first stance to the last).
//! Run: `cargo bench -p climb-plan --bench contact` (add `-- --quick` for one run per wall).

use climb_model::{LoadOptions, Model};
use climb_plan::contact::{self, ContactRules, Hold, SearchParams};
use climb_scene::walls::{self, HoldCount, LadderPattern, RandomWall};
use climb_scene::{Scene, World};
use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
use std::time::{Duration, Instant};

/// The system allocator, counting the live heap and its peak.
struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: forwarded as is.
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let live = LIVE.fetch_add(layout.size(), Relaxed) + layout.size();
            PEAK.fetch_max(live, Relaxed);
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded as is.
        unsafe { System.dealloc(ptr, layout) };
        LIVE.fetch_sub(layout.size(), Relaxed);
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// A wall to plan: its name, height, holds and the scene's rules and search settings.
struct Wall {
    name: String,
    height_m: f64,
    holds: Vec<Hold>,
    rules: ContactRules,
    sp: SearchParams,
}

impl Wall {
    /// A scene's wall as `climb plan` plans it.
    fn of(name: String, scene: &Scene) -> Wall {
        let world = World::from_scene(scene);
        Wall {
            name,
            height_m: scene.wall.height_mm / 1000.0,
            holds: Hold::of_world(&world),
            rules: ContactRules::from_world(&world),
            sp: SearchParams::from_world(&world),
        }
    }
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let urdf = root.join("urdf/khr3hv.urdf");
    let model =
        Model::from_urdf_file(&urdf, &LoadOptions::default()).expect("the shipped URDF loads");
    let model = climb_robot::ClimbingRobot::new(model).expect("a climbing robot");
    let mut walls = Vec::new();
    // Wall height: the three ladder patterns.
    for (pattern, name) in [
        (LadderPattern::Pairs, "pairs"),
        (LadderPattern::Staggered, "staggered"),
        (LadderPattern::Triples, "triples"),
    ] {
        for h_mm in [900.0, 1500.0, 3000.0] {
            let scene = walls::ladder(h_mm, 70.0, pattern, 1, &urdf).expect("the ladder generates");
            walls.push(Wall::of(name.to_string(), &scene));
        }
    }
    // Hold count on one board: random walls of the pegboard's size and band.
    for n in [30, 45, 60] {
        let spec = RandomWall {
            holds: HoldCount::Range { min: n, max: n },
            ..RandomWall::default()
        };
        let scene = walls::random_wall(&spec, 1, &urdf).expect("the random wall generates");
        walls.push(Wall::of(format!("random{n}"), &scene));
    }
    println!(
        "{:>10} {:>8} {:>6} {:>6} {:>9} {:>9} {:>7} {:>9} {:>8} {:>11}",
        "wall",
        "height_m",
        "holds",
        "moves",
        "expanded",
        "stances",
        "moves?",
        "median_s",
        "peak_mb",
        "sim_s_per_m"
    );
    for w in &walls {
        let runs = if quick { 1 } else { 3 };
        let mut times: Vec<Duration> = Vec::new();
        let mut peak_bytes = 0;
        let mut last = None;
        for _ in 0..runs {
            let before = LIVE.load(Relaxed);
            PEAK.store(before, Relaxed);
            let t = Instant::now();
            let r = contact::plan(&model, &w.holds, &w.rules, &w.sp);
            times.push(t.elapsed());
            peak_bytes = peak_bytes.max(PEAK.load(Relaxed) - before);
            last = Some(r);
        }
        times.sort();
        let med = times[times.len() / 2].as_secs_f64();
        let peak_mb = peak_bytes as f64 / 1e6;
        let (name, h, holds) = (&w.name, w.height_m, w.holds.len());
        match last.expect("at least one run") {
            Ok(p) => {
                let z = |i: usize| p.stances[i].base_position_m[2];
                let rise = z(p.stances.len() - 1) - z(0);
                println!(
                    "{name:>10} {h:>8.2} {holds:>6} {:>6} {:>9} {:>9} {:>7} {med:>9.3} {peak_mb:>8.1} {:>11.1}",
                    p.stances.len() - 1,
                    p.expanded,
                    p.stance_checks,
                    p.move_checks,
                    p.trajectory.end_time() / rise
                )
            }
            Err(e) => {
                println!(
                    "{name:>10} {h:>8.2} {holds:>6}  no plan ({med:.3} s, {peak_mb:.1} MB): {e}"
                )
            }
        }
    }
}
