//! Sweeps end to end: sweep-file errors name file, line and key; a run's parameters depend only
//! on the sweep and its index; a small pegboard sweep gives the same table with 1 and 2 workers,
//! as 3 merged shards, and after being killed half-way and restarted.

use climb_sweep::{Shard, Sweep, SweepOptions, point};
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("climb-sweep-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A sweep file beside the pegboard scene's absolute path.
fn write_sweep(dir: &Path, body: &str) -> PathBuf {
    let scene = std::fs::canonicalize(repo().join("scenes/pegboard_rhsa.toml")).unwrap();
    let text = format!("base_scene = {:?}\n{body}", scene.display().to_string());
    let p = dir.join("sweep.toml");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn sweep_file_errors_name_file_line_and_key() {
    let dir = tmp("errors");
    let cases: [(&str, &str); 8] = [
        ("draws = 2\ndrawz = 3\n", ":3:1: unknown field `drawz`"),
        ("draws = 0\n", ":2:9: `draws` = 0: must be at least 1"),
        (
            "[[parameter]]\nname = \"hold_noise\"\nvalues = [1]\n",
            ":3:8: `parameter[0].name` = \"hold_noise\": the scene has no key",
        ),
        (
            "[[parameter]]\nname = \"kp_scale\"\ndistribution = \"cauchy\"\n",
            ":4:16: `parameter[0].distribution` = \"cauchy\": must be \"normal\" or \"uniform\"",
        ),
        (
            "[[parameter]]\nname = \"kd_scale\"\ngrid = { from = 1, to = 2, steps = 0 }\n",
            ":4:8: `parameter[0].grid`",
        ),
        (
            "[[parameter]]\nname = \"dt_s\"\nvalues = [0.005]\n[[parameter]]\nname = \"kp_scale\"\nvalues = [1]\nmean = 2\n",
            ":8:8: `parameter[1].mean` = 2: only a `distribution` takes this key",
        ),
        (
            "[outputs]\nkeep = \"some\"\n",
            ":3:8: `outputs.keep` = \"some\"",
        ),
        (
            "[[parameter]]\nname = \"robot.urdf\"\nvalues = [1]\n",
            ":3:8: `parameter[0].name` = \"robot.urdf\": scene key `robot.urdf` holds a string",
        ),
    ];
    for (body, want) in cases {
        let p = write_sweep(&dir, body);
        let e = Sweep::from_file(&p).expect_err(body).to_string();
        let want = format!("{}{want}", p.display());
        assert!(e.starts_with(&want), "for\n{body}\ngot  {e}\nwant {want}…");
    }
    // A missing base scene is named with the key and the sweep file's line.
    let p = dir.join("missing.toml");
    std::fs::write(&p, "draws = 1\nbase_scene = \"nowhere.toml\"\n").unwrap();
    let e = Sweep::from_file(&p).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!("{}:2:14: `base_scene`", p.display())),
        "{e}"
    );
}

#[test]
fn parameters_depend_only_on_the_index() {
    let dir = tmp("determinism");
    let p = write_sweep(
        &dir,
        "draws = 3\nseed = 99\n\
         [[parameter]]\nname = \"hold_noise_mm\"\nvalues = [0, 5]\n\
         [[parameter]]\nname = \"kp_scale\"\ngrid = { from = 0.8, to = 1.2, steps = 3 }\n\
         [[parameter]]\nname = \"stall_torque_scale\"\ndistribution = \"normal\"\nmean = 1.0\nstd = 0.1\n\
         [[parameter]]\nname = \"simulation.grip_break_force_n\"\ndistribution = \"uniform\"\nlow = 20\nhigh = 40\n",
    );
    let sweep = Sweep::from_file(&p).unwrap();
    assert_eq!(sweep.points(), 6);
    assert_eq!(sweep.runs(), 18);
    let forward: Vec<Vec<f64>> = (0..18).map(|i| point::values(&sweep, i)).collect();
    let backward: Vec<Vec<f64>> = (0..18).rev().map(|i| point::values(&sweep, i)).collect();
    let again = Sweep::from_file(&p).unwrap();
    for i in 0..18u64 {
        let a = &forward[i as usize];
        assert_eq!(a, &backward[17 - i as usize], "run {i}");
        assert_eq!(a, &point::values(&again, i), "run {i} re-read");
        assert_eq!(
            point::scene_text(&sweep, i, false).unwrap(),
            point::scene_text(&again, i, false).unwrap()
        );
    }
    // Each draw covers every listed point once; random values differ from run to run.
    for d in 0..3 {
        let mut pts: Vec<(f64, f64)> = (0..6)
            .map(|k| (forward[d * 6 + k][0], forward[d * 6 + k][1]))
            .collect();
        pts.sort_by(|a, b| a.partial_cmp(b).unwrap());
        let v: Vec<(f64, f64)> = [0.0, 5.0]
            .iter()
            .flat_map(|n| [0.8, 1.0, 1.2].map(|k| (*n, k)))
            .collect();
        for (a, b) in pts.iter().zip(&v) {
            assert!(
                (a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12,
                "{pts:?}"
            );
        }
    }
    let stall: Vec<f64> = forward.iter().map(|v| v[2]).collect();
    assert!(stall.windows(2).all(|w| w[0] != w[1]));
    assert!(forward.iter().all(|v| (20.0..40.0).contains(&v[3])));
    // Another seed gives other draws.
    let p2 = write_sweep(
        &dir,
        &std::fs::read_to_string(&p)
            .unwrap()
            .lines()
            .skip(1)
            .collect::<Vec<_>>()
            .join("\n")
            .replace("seed = 99", "seed = 100"),
    );
    let other = Sweep::from_file(&p2).unwrap();
    assert_ne!(point::values(&other, 0)[2], forward[0][2]);
    // The derived scene loads, and its holds moved by about the noise.
    let text = point::scene_text(&sweep, 1, false).unwrap();
    let scene = climb_scene::Scene::from_str_at(&text, &dir.join("s.toml")).unwrap();
    let base = climb_scene::Scene::from_file(&sweep.base_scene).unwrap();
    let sigma = forward[1][0];
    let moved: Vec<f64> = scene
        .wall
        .holds
        .iter()
        .zip(&base.wall.holds)
        .flat_map(|(a, b)| [a.x_mm - b.x_mm, a.y_mm - b.y_mm])
        .collect();
    let rms = (moved.iter().map(|d| d * d).sum::<f64>() / moved.len() as f64).sqrt();
    if sigma > 0.0 {
        // 68 offsets: the sample σ is within 30 % of the true one (about 2.5 standard errors).
        assert!(
            (rms / sigma - 1.0).abs() < 0.3,
            "rms {rms} for sigma {sigma}"
        );
    } else {
        assert_eq!(rms, 0.0);
    }
}

/// `runs.csv` without its wall-time column (the only column allowed to differ).
fn table_without_wall_time(dir: &Path) -> String {
    let text = std::fs::read_to_string(dir.join("runs.csv")).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let w = header.iter().position(|h| *h == "wall_time_s").unwrap();
    text.lines()
        .map(|l| {
            let mut c: Vec<&str> = l.split(',').collect();
            c.remove(w);
            c.join(",")
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn options(out: &Path, jobs: usize, shard: Option<Shard>, stop_after: Option<u64>) -> SweepOptions {
    SweepOptions {
        out_dir: out.to_path_buf(),
        jobs,
        shard,
        stop_after,
    }
}

/// Four whole pegboard climbs (hold noise 0 and 6 mm, two draws), summaries only.
#[test]
fn small_sweep_same_table_for_jobs_shards_and_restart() {
    let dir = tmp("small");
    let p = write_sweep(
        &dir,
        "draws = 2\nseed = 5\n[[parameter]]\nname = \"hold_noise_mm\"\nvalues = [0, 6]\n",
    );
    let sweep = Sweep::from_file(&p).unwrap();
    let none = |_: u64, _: u64| {};

    let one = dir.join("one");
    let o = climb_sweep::run_sweep(&sweep, &options(&one, 1, None, None), &none).unwrap();
    assert_eq!((o.total, o.executed, o.skipped), (4, 4, 0));
    // The nominal board (runs 0 and 2, noise 0) climbs as `climb run` does: eight limb moves.
    for i in [0, 2] {
        let r = &o.rows[i];
        assert!(
            r.reached_top && !r.fell && r.limb_moves == 8,
            "run {i}: {r:?}"
        );
    }
    assert!(one.join("runs/0/scene.toml").exists() && !one.join("runs/0/trace.csv").exists());
    let reference = table_without_wall_time(&one);
    assert_eq!(reference.lines().count(), 5, "{reference}");

    let two = dir.join("two");
    climb_sweep::run_sweep(&sweep, &options(&two, 2, None, None), &none).unwrap();
    assert_eq!(table_without_wall_time(&two), reference, "2 workers");

    let shards: Vec<PathBuf> = (0..3).map(|i| dir.join(format!("shard{i}"))).collect();
    for (i, s) in shards.iter().enumerate() {
        let shard = Shard {
            index: i as u64,
            count: 3,
        };
        let o = climb_sweep::run_sweep(&sweep, &options(s, 1, Some(shard), None), &none).unwrap();
        assert_eq!(o.total, if i == 0 { 2 } else { 1 });
    }
    let merged = dir.join("merged");
    let m = climb_sweep::merge(&shards, &merged).unwrap();
    assert!(m.missing.is_empty());
    assert_eq!(
        table_without_wall_time(&merged),
        reference,
        "3 shards merged"
    );

    // Killed after 2 runs, then restarted: only the other 2 run.
    let restart = dir.join("restart");
    let o = climb_sweep::run_sweep(&sweep, &options(&restart, 2, None, Some(2)), &none).unwrap();
    assert_eq!((o.executed, o.rows.len()), (2, 2));
    let first: Vec<u64> = o.rows.iter().map(|r| r.index).collect();
    let stamp = |i: u64| {
        std::fs::metadata(restart.join(format!("runs/{i}/summary.json")))
            .unwrap()
            .modified()
            .unwrap()
    };
    let before: Vec<_> = first.iter().map(|&i| stamp(i)).collect();
    let o = climb_sweep::run_sweep(&sweep, &options(&restart, 2, None, None), &none).unwrap();
    assert_eq!((o.executed, o.skipped), (2, 2));
    let after: Vec<_> = first.iter().map(|&i| stamp(i)).collect();
    assert_eq!(before, after, "finished runs were not rerun");
    assert_eq!(
        table_without_wall_time(&restart),
        reference,
        "killed and restarted"
    );

    // The report: one group per noise level, with Wilson intervals.
    let table = climb_sweep::report::report(&merged).unwrap();
    assert!(table.contains("hold_noise_mm"), "{table}");
    assert!(merged.join("report.png").exists());
}

/// A run whose scene cannot be used is a row with its cause; the sweep goes on.
#[test]
fn failing_runs_are_rows() {
    let dir = tmp("failing");
    let p = write_sweep(
        &dir,
        "[[parameter]]\nname = \"wall.width_mm\"\nvalues = [100, 200]\n",
    );
    let sweep = Sweep::from_file(&p).unwrap();
    let out = dir.join("out");
    let o = climb_sweep::run_sweep(&sweep, &options(&out, 2, None, None), &|_, _| {}).unwrap();
    assert_eq!(o.rows.len(), 2);
    for r in &o.rows {
        assert!(!r.success() && r.failure.contains("wall.holds"), "{r:?}");
    }
    let csv = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    assert!(
        csv.lines()
            .nth(1)
            .unwrap()
            .contains("the hold must lie on the board"),
        "{csv}"
    );
    // Restart: failed runs count as finished.
    let o = climb_sweep::run_sweep(&sweep, &options(&out, 2, None, None), &|_, _| {}).unwrap();
    assert_eq!(o.skipped, 2);
    // A folder of one sweep refuses another.
    let p2 = write_sweep(&dir, "draws = 2\n");
    let other = Sweep::from_file(&p2).unwrap();
    let e = climb_sweep::run_sweep(&other, &options(&out, 1, None, None), &|_, _| {}).unwrap_err();
    assert!(e.to_string().contains("another sweep"), "{e}");
    // A run's `summary.json` that is not a climb's is an error naming it.
    let bad = out.join("runs/0/summary.json");
    std::fs::write(&bad, "{\"total\": 3}").unwrap();
    let e = climb_sweep::read_rows(&out).unwrap_err().to_string();
    let want = format!("`{}`: not a run summary: missing field", bad.display());
    assert!(e.starts_with(&want), "{e}");
}

#[test]
fn shards_from_the_environment() {
    let env = |pairs: &'static [(&'static str, &'static str)]| {
        move |k: &str| {
            pairs
                .iter()
                .find(|(a, _)| *a == k)
                .map(|(_, v)| v.to_string())
        }
    };
    let s = Shard::from_env(env(&[
        ("SLURM_ARRAY_TASK_ID", "3"),
        ("SLURM_ARRAY_TASK_COUNT", "4"),
    ]))
    .unwrap();
    assert_eq!(s, Some(Shard { index: 3, count: 4 }));
    let s = Shard::from_env(env(&[
        ("SLURM_ARRAY_TASK_ID", "5"),
        ("SLURM_ARRAY_TASK_COUNT", "4"),
        ("SLURM_ARRAY_TASK_MIN", "2"),
    ]))
    .unwrap();
    assert_eq!(s, Some(Shard { index: 3, count: 4 }));
    let s = Shard::from_env(env(&[
        ("JOB_COMPLETION_INDEX", "1"),
        ("CLIMB_SHARD_COUNT", "2"),
    ]))
    .unwrap();
    assert_eq!(s, Some(Shard { index: 1, count: 2 }));
    assert!(Shard::from_env(env(&[("JOB_COMPLETION_INDEX", "1")])).is_err());
    assert!(
        Shard::from_env(env(&[
            ("SLURM_ARRAY_TASK_ID", "4"),
            ("SLURM_ARRAY_TASK_COUNT", "4")
        ]))
        .is_err()
    );
    assert_eq!(Shard::from_env(env(&[])).unwrap(), None);
    assert_eq!(Shard::parse("2/3").unwrap(), Shard { index: 2, count: 3 });
    assert!(Shard::parse("3/3").is_err() && Shard::parse("x").is_err());
}

/// Issue 27's sweep parameters: `belief_error_mm` gives every hold its own believed offset (a
/// `[[simulation.faults]]` entry, σ per axis), which the planner's world has and the true one
/// not; `kinect_noise_scale` sets the Kinect's noise from its published figures, with a seed of
/// the run's own.
#[test]
fn belief_error_and_kinect_noise_derive_per_run_scenes() {
    let dir = tmp("belief");
    let p = write_sweep(
        &dir,
        "draws = 2\nseed = 3\n\
         [[parameter]]\nname = \"belief_error_mm\"\nvalues = [0, 6]\n\
         [[parameter]]\nname = \"kinect_noise_scale\"\nvalues = [2]\n",
    );
    let sweep = Sweep::from_file(&p).unwrap();
    let scene_of = |i: u64| {
        let text = point::scene_text(&sweep, i, false).unwrap();
        climb_scene::Scene::from_str_at(&text, &dir.join(format!("s{i}.toml"))).unwrap()
    };
    let base = climb_scene::Scene::from_file(&sweep.base_scene).unwrap();
    assert!(base.simulation.faults.is_empty());
    let mut seeds = Vec::new();
    for i in 0..4 {
        let sigma = point::values(&sweep, i)[0];
        let s = scene_of(i);
        assert_eq!(s.camera.kinect_sigma_mm_at_1m, 3.2, "run {i}");
        assert_eq!(s.camera.kinect_step_mm_at_1m, 5.6, "run {i}");
        seeds.push(s.camera.kinect_seed);
        // The true holds stay; the believed ones move by about σ.
        assert_eq!(s.holds(), base.holds(), "run {i}");
        if sigma == 0.0 {
            assert!(s.simulation.faults.is_empty(), "run {i}");
            continue;
        }
        assert_eq!(s.simulation.faults.len(), base.holds().len());
        let world = climb_scene::World::from_scene(&s);
        let believed = world.believed();
        let d: Vec<f64> = believed
            .holds
            .all()
            .iter()
            .zip(world.holds.all())
            .flat_map(|(b, t)| [b.wall_mm[0] - t.wall_mm[0], b.wall_mm[1] - t.wall_mm[1]])
            .collect();
        let rms = (d.iter().map(|x| x * x).sum::<f64>() / d.len() as f64).sqrt();
        // 68 offsets: the sample σ is within 30 % of the true one (about 2.5 standard errors).
        assert!((rms / sigma - 1.0).abs() < 0.3, "rms {rms} for σ {sigma}");
    }
    seeds.sort();
    seeds.dedup();
    assert_eq!(seeds.len(), 4, "a Kinect noise seed per run");
    // Two draws at the same σ believe the holds off differently.
    let (a, b) = (scene_of(1), scene_of(3));
    assert_ne!(a.simulation.faults, b.simulation.faults);
    // Negative values are refused at the parameter's name.
    let bad = write_sweep(
        &dir,
        "[[parameter]]\nname = \"belief_error_mm\"\nvalues = [-1]\n",
    );
    let e = Sweep::from_file(&bad).unwrap_err().to_string();
    assert!(e.contains("must be zero or positive"), "{e}");
}

/// Issue 27: with every pegboard hold believed off (run 5 of a `belief_error_mm` sweep:
/// σ = 3 mm, draw 1), geometric grips and the head camera, the corrected grips re-plan from
/// where the camera saw their holds (`planning.recovery`) and the climb reaches the top;
/// the same run with the corrections alone (no re-plans) falls or misses the top.
#[test]
fn corrected_grips_replan_where_the_camera_saw_the_holds() {
    let dir = tmp("corrected");
    let urdf = repo().join("urdf/khr3hv.urdf");
    let text = std::fs::read_to_string(repo().join("scenes/pegboard_noisy.toml"))
        .unwrap()
        .replace(
            "\"../urdf/khr3hv.urdf\"",
            &format!("{:?}", urdf.to_str().unwrap()),
        )
        .replace("[[simulation.faults]]\nhold = \"H17\"\n", "")
        .replace("offset_mm = [7.0, -7.0]\n", "")
        .replace("recovery = false", "recovery = true");
    let base = dir.join("camera.toml");
    std::fs::write(&base, &text).unwrap();
    let sweep_file = dir.join("sweep.toml");
    std::fs::write(
        &sweep_file,
        "base_scene = \"camera.toml\"\ndraws = 5\nseed = 1\n\
         [[parameter]]\nname = \"belief_error_mm\"\nvalues = [0, 3, 6, 10]\n",
    )
    .unwrap();
    let sweep = Sweep::from_file(&sweep_file).unwrap();
    assert_eq!(point::values(&sweep, 5), [3.0]);
    let run = |recovery: bool| {
        let mut text = point::scene_text(&sweep, 5, false).unwrap();
        if !recovery {
            text = text.replace("recovery = true", "recovery = false");
        }
        let scene = dir.join(format!("run5-{recovery}.toml"));
        std::fs::write(&scene, text).unwrap();
        let options = climb_pipeline::ClimbOptions {
            out_dir: dir.join(format!("out-{recovery}")),
            no_frames: true,
            no_video: true,
            ..Default::default()
        };
        climb_pipeline::run(&scene, &options, &mut |_, _, _| {}).unwrap()
    };
    let closed = run(true);
    let out = closed.run.as_ref().unwrap();
    let seen: Vec<&str> = out
        .events
        .iter()
        .filter_map(|e| e.detail.as_deref())
        .filter(|d| d.contains("seen by the head camera") && d.contains("re-planned"))
        .collect();
    assert!(
        closed.summary.reached_top && !out.summary.fell && !seen.is_empty(),
        "{:?}",
        closed.outcome
    );
    let open = run(false);
    let fell = open.run.as_ref().is_some_and(|r| r.summary.fell);
    assert!(fell || !open.summary.reached_top, "{:?}", open.outcome);
}
