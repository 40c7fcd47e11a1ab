//! `climb sweep SWEEP.toml --out DIR [--jobs N] [--shard I/N]`, `climb sweep merge DIR… --out
//! DIR`, `climb sweep report DIR`: Monte Carlo sweeps (climb-sweep). Each run is a whole climb
//! in `DIR/runs/<index>/`; `DIR/runs.csv` has one row per run. A killed sweep restarted with the
//! same command skips the runs already finished.
//!
//! Exit codes: 0 every run of the slice finished (whether or not it climbed); 1 a merge found
//! runs missing; 2 bad input.

use crate::cmd::Failure;
use climb_sweep::{Shard, Sweep, SweepOptions};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    #[command(subcommand)]
    action: Option<Action>,
    /// The sweep file (TOML).
    #[arg(required = true)]
    sweep: Option<PathBuf>,
    /// Results folder (created if missing; a restart continues in it).
    #[arg(long, value_name = "DIR", required = true)]
    out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    jobs: Option<usize>,
    /// Run the I-th of N slices (default: from SLURM_ARRAY_TASK_ID/SLURM_ARRAY_TASK_COUNT or
    /// JOB_COMPLETION_INDEX/CLIMB_SHARD_COUNT when set, else the whole sweep).
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
}

#[derive(clap::Subcommand)]
enum Action {
    /// Merge shard folders of one sweep into one folder and table.
    Merge {
        /// Shard folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// The merged folder.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
    },
    /// Success rate against each varied parameter (table on stdout, DIR/report.png).
    Report {
        /// A results folder.
        dir: PathBuf,
    },
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    match args.action {
        Some(Action::Merge { dirs, out }) => {
            let m = climb_sweep::merge(&dirs, &out)?;
            println!(
                "merged {} runs from {} folders -> {}",
                m.rows.len(),
                dirs.len(),
                out.join("runs.csv").display()
            );
            if !m.missing.is_empty() {
                let first: Vec<String> = m.missing.iter().take(10).map(u64::to_string).collect();
                return Err(anyhow::Error::new(Failure(format!(
                    "{} runs are missing (first: {}); rerun their shards and merge again",
                    m.missing.len(),
                    first.join(", ")
                ))));
            }
            Ok(ExitCode::SUCCESS)
        }
        Some(Action::Report { dir }) => {
            print!("{}", climb_sweep::report::report(&dir)?);
            println!("plot -> {}", dir.join("report.png").display());
            Ok(ExitCode::SUCCESS)
        }
        None => sweep(args),
    }
}

fn sweep(args: Args) -> anyhow::Result<ExitCode> {
    let (Some(path), Some(out)) = (args.sweep, args.out) else {
        anyhow::bail!("give a sweep file and --out DIR");
    };
    // Kept runs render frames through wgpu: keep Mesa's device-select layer quiet (before
    // any worker thread starts).
    super::render::quiet_device_select();
    let sweep = Sweep::from_file(&path)?;
    let shard = match &args.shard {
        Some(s) => Some(Shard::parse(s)?),
        None => Shard::from_env(|k| std::env::var(k).ok())?,
    };
    let jobs = match args.jobs {
        Some(0) => anyhow::bail!("--jobs 0: give at least one worker"),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let options = SweepOptions {
        out_dir: out.clone(),
        jobs,
        shard,
        stop_after: None,
    };
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} runs, {elapsed} elapsed, ETA {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let started = std::time::Instant::now();
    let outcome = climb_sweep::run_sweep(&sweep, &options, &|done, total| {
        bar.set_length(total);
        bar.set_position(done);
    });
    bar.finish_and_clear();
    let o = outcome?;
    let ok = o.rows.iter().filter(|r| r.success()).count();
    let secs = started.elapsed().as_secs_f64();
    println!(
        "{} runs{}: {} made now, {} found finished; {} succeeded; {:.1} s ({:.0} runs per hour on {jobs} workers) -> {}",
        o.total,
        shard
            .map(|s| format!(" (shard {}/{})", s.index, s.count))
            .unwrap_or_default(),
        o.executed,
        o.skipped,
        ok,
        secs,
        if o.executed > 0 {
            o.executed as f64 * 3600.0 / secs
        } else {
            0.0
        },
        out.join("runs.csv").display()
    );
    Ok(ExitCode::SUCCESS)
}
