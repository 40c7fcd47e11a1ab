//! The climb's summary (`summary.json`, beside the simulator's fields), the files written from
//! a run, and how the climb ended.

use crate::prepare::{Prepared, holds_source_name};
use crate::{PipelineError, Replan, output, video, write_atomic};
use climb_model::Model;
use climb_plan::Plan;
use climb_report::{CogTrace, PlotContext};
use climb_robot::Limb;
use climb_scene::World;
use climb_sim::{RunRecord, SimEventKind};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Wall time of each stage, s.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Timings {
    pub holds_s: f64,
    pub planning_s: f64,
    pub simulation_s: f64,
    pub rendering_s: f64,
    pub writing_s: f64,
    pub total_s: f64,
}

/// The extra summary of a planned climb, written beside the simulator's fields (read back
/// from a whole `summary.json`, whose other keys are the simulator's).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClimbSummary {
    /// Whether the right hand ends on a top-row hold, gripping, with no fall.
    pub reached_top: bool,
    /// The right-hand holds of the route as executed, in order: the plan's, or after re-plans
    /// the right hand's holds up to the last re-plan (its start hold and each grip it made),
    /// then that re-plan's route (empty when nothing was planned).
    pub route: Vec<String>,
    /// Every hold gripped at some time, sorted by number.
    pub holds_used: Vec<String>,
    /// Number of limb moves (grips made after t = 0).
    pub limb_moves: usize,
    /// Whether the climb was planned (no trajectory and no start holds in the scene).
    pub planned: bool,
    /// Where the planner's holds came from: `scene` or `kinect`.
    pub holds_source: String,
    /// Holds the planner saw (after detection, when from the Kinect).
    pub holds_seen: usize,
    /// Top-row holds (the row nearest the top edge).
    pub top_row: Vec<String>,
    pub frames: Vec<String>,
    pub timings: Timings,
    /// The video (`climb.mp4`): what was written and what it cost, or why it was skipped.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub video: Option<video::VideoReport>,
    /// Why recovery stopped (a missed or broken grip with no re-plan from the simulated
    /// state, or [`MAX_REPLANS`](crate::MAX_REPLANS) reached); absent when it never had to
    /// stop.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recovery_failed: Option<String>,
    /// The Rerun recording (`climb.rrd`), when one was written.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rerun: Option<RerunReport>,
}

/// What the Rerun recording (`climb.rrd`) holds and cost: `summary.json`'s `rerun`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RerunReport {
    /// The file, relative to the run's folder.
    pub file: String,
    /// Samples on the time line `sim_time` (the rows of `trace.csv`).
    pub samples: usize,
    /// First and last simulated time on the time line, s.
    pub t_start_s: f64,
    pub t_end_s: f64,
    pub bytes: u64,
    /// Wall time of logging and writing, s.
    pub wall_time_s: f64,
}

/// How a climb ended: the outcome a script acts on (exit 0 or 1), not an error.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// The run finished on the wall (and a planned climb reached a top-row hold).
    Done,
    /// The planner found no route or no stance sequence: nothing was simulated.
    NoPlan(String),
    /// The robot fell.
    Fell(String),
    /// A planned climb ended without a hand on a top-row hold.
    MissedTop(String),
}

/// The result of a climb.
pub struct Climb {
    pub outcome: Outcome,
    /// The simulation (absent when there was no plan).
    pub run: Option<RunRecord>,
    pub summary: ClimbSummary,
    /// The plan, when the climb was planned.
    pub plan: Option<Plan>,
    /// The re-plans replayed after the plan, in order.
    pub replans: Vec<Replan>,
    /// Whether this run was planned (so reaching the top is its goal).
    pub planned: bool,
}

/// The name of a run's summary in its folder.
pub const SUMMARY_FILE: &str = "summary.json";

/// A whole `summary.json`: the simulator's fields, then the climb's (written by
/// [`run`](crate::run), read back typed by whoever needs the figures of a finished run).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SummaryFile {
    #[serde(flatten)]
    pub sim: climb_sim::RunSummary,
    #[serde(flatten)]
    pub climb: ClimbSummary,
}

/// The climb of a wall with no plan: nothing was simulated.
pub(crate) fn no_plan(world: &World, timings: Timings, why: String) -> Climb {
    let summary = ClimbSummary {
        reached_top: false,
        route: Vec::new(),
        holds_used: Vec::new(),
        limb_moves: 0,
        planned: true,
        holds_source: holds_source_name(world.planning.holds_from).into(),
        holds_seen: world.holds.len(),
        top_row: world.top_row(),
        frames: Vec::new(),
        timings,
        video: None,
        recovery_failed: None,
        rerun: None,
    };
    Climb {
        outcome: Outcome::NoPlan(why),
        run: None,
        summary,
        plan: None,
        replans: Vec::new(),
        planned: true,
    }
}

/// The climb's summary of a simulated run: the route executed, the holds used, the moves
/// made, whether a hand ended on the top row. The video, the Rerun recording, the frames and
/// `recovery_failed` are left empty.
pub(crate) fn climb_summary(
    world: &World,
    prepared: &Prepared,
    out: &RunRecord,
    replans: &[Replan],
    timings: Timings,
) -> ClimbSummary {
    let top = world.top_row();
    let mut used: std::collections::BTreeSet<String> =
        prepared.start.grips.iter().flatten().cloned().collect();
    let mut limb_moves = 0;
    for e in &out.events {
        if e.kind == SimEventKind::Grip && e.t_s > 0.0 {
            if let Some(h) = &e.hold {
                used.insert(h.clone());
            }
            limb_moves += 1;
        }
    }
    let mut holds_used: Vec<String> = used.into_iter().collect();
    holds_used.sort_by_key(|h| climb_scene::hold_number(h));
    let hand_on_top = [Limb::LHand, Limb::RHand]
        .into_iter()
        .find_map(|l| out.summary.final_grips.get(l).filter(|h| top.contains(h)));
    ClimbSummary {
        reached_top: !out.summary.fell && hand_on_top.is_some(),
        route: executed_route(prepared, out, replans),
        holds_used,
        limb_moves,
        planned: prepared.plan.is_some(),
        holds_source: holds_source_name(prepared.holds_source).into(),
        holds_seen: prepared.holds_seen,
        top_row: top,
        frames: Vec::new(),
        timings,
        video: None,
        recovery_failed: None,
        rerun: None,
    }
}

/// The summary's `route`: the plan's, or after re-plans the right hand's holds up to the last
/// re-plan (its start hold, then each grip it made), then that re-plan's route; a hold
/// repeated at once is listed once.
fn executed_route(prepared: &Prepared, out: &RunRecord, replans: &[Replan]) -> Vec<String> {
    let Some(plan) = &prepared.plan else {
        return Vec::new();
    };
    let Some(last) = replans.last() else {
        return plan.route.clone();
    };
    let grips = out.events.iter().filter(|e| {
        e.kind == SimEventKind::Grip
            && e.limb == Some(Limb::RHand)
            && e.t_s > 0.0
            && e.t_s <= last.t_s
    });
    let mut route: Vec<String> = Vec::new();
    let start = prepared.start.grips[Limb::RHand.index()].clone();
    for h in start
        .into_iter()
        .chain(grips.filter_map(|e| e.hold.clone()))
        .chain(last.route.iter().cloned())
    {
        if route.last() != Some(&h) {
            route.push(h);
        }
    }
    route
}

/// Write `cog.png` (when the scene asks for it), `trace.csv` and `events.jsonl` of a run.
pub(crate) fn write_run_files(
    world: &World,
    model: &Model,
    out: &RunRecord,
    summary: &ClimbSummary,
    dir: &Path,
) -> Result<(), PipelineError> {
    if world.outputs.cog_plot {
        let trace = CogTrace {
            t_s: out.samples.iter().map(|s| s.t_s).collect(),
            cog_m: out.samples.iter().map(|s| s.cog.coords.into()).collect(),
        };
        let title = format!(
            "{}: centre of gravity",
            if world.name.is_empty() {
                "scene"
            } else {
                &world.name
            }
        );
        // Highlight the route's right-hand holds, or for an unplanned run every hold used.
        let highlight = if summary.route.is_empty() {
            &summary.holds_used
        } else {
            &summary.route
        };
        let ctx = PlotContext {
            title: &title,
            wall: &world.wall,
            holds: world.holds.all(),
            highlight,
        };
        let png = climb_report::cog_plot_png(&trace, &ctx, &dir.join("cog.png"))?;
        write_atomic(&dir.join("cog.png"), &png)?;
    }
    write_atomic(
        &dir.join("trace.csv"),
        output::trace_csv(model, &out.samples).as_bytes(),
    )?;
    write_atomic(
        &dir.join("events.jsonl"),
        output::events_jsonl(&out.events)?.as_bytes(),
    )
}

/// Write `summary.json`: the simulator's fields, then the climb's.
pub(crate) fn write_summary(
    sim: &climb_sim::RunSummary,
    climb: &ClimbSummary,
    dir: &Path,
) -> Result<(), PipelineError> {
    let full = SummaryFile {
        sim: sim.clone(),
        climb: climb.clone(),
    };
    write_atomic(&dir.join(SUMMARY_FILE), output::pretty(&full)?.as_bytes())
}

/// How a simulated climb ended.
pub(crate) fn outcome(sim: &climb_sim::RunSummary, climb: &ClimbSummary) -> Outcome {
    let hand = |limb: Limb| {
        sim.final_grips
            .get(limb)
            .map(String::as_str)
            .unwrap_or("nothing")
            .to_string()
    };
    if sim.fell {
        Outcome::Fell(format!(
            "the robot fell at t = {:.3} s ({})",
            sim.sim_time_s,
            sim.fall_reason.as_deref().unwrap_or("fall")
        ))
    } else if climb.planned && !climb.reached_top {
        Outcome::MissedTop(format!(
            "{}no upper limb reached a top-row hold ({}); {} ends on {} and {} on {}",
            climb
                .recovery_failed
                .as_ref()
                .map(|r| format!("{r}; "))
                .unwrap_or_default(),
            climb.top_row.join(", "),
            Limb::LHand,
            hand(Limb::LHand),
            Limb::RHand,
            hand(Limb::RHand),
        ))
    } else {
        Outcome::Done
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn summary() -> ClimbSummary {
        ClimbSummary {
            reached_top: true,
            route: vec!["H14".into(), "H10".into(), "H3".into()],
            holds_used: vec!["H3".into(), "H10".into(), "H14".into()],
            limb_moves: 7,
            planned: true,
            holds_source: "scene".into(),
            holds_seen: 20,
            top_row: vec!["H1".into(), "H3".into()],
            frames: vec!["frames/frame_0000_t000.000s.png".into()],
            timings: Timings {
                holds_s: 0.0,
                planning_s: 0.25,
                simulation_s: 3.5,
                rendering_s: 0.125,
                writing_s: 0.0625,
                total_s: 4.0,
            },
            video: Some(video::VideoReport {
                file: None,
                skipped: Some("no video: `ffmpeg` is not on the PATH".into()),
                frames: 0,
                fps: 30.0,
                width_px: 640,
                height_px: 480,
                msaa: 1,
                shadows: true,
                adapter: String::new(),
                wall_time_s: 0.0,
                frames_per_s: 0.0,
                s_per_sim_s: 0.0,
            }),
            recovery_failed: None,
            rerun: Some(RerunReport {
                file: "climb.rrd".into(),
                samples: 100,
                t_start_s: 0.0,
                t_end_s: 1.0,
                bytes: 4096,
                wall_time_s: 0.5,
            }),
        }
    }

    #[test]
    fn the_climb_summary_reads_back_from_summary_json() {
        let s = summary();
        let json = output::pretty(&s).unwrap();
        let back: ClimbSummary = serde_json::from_str(&json).unwrap();
        assert_eq!(back, s);
        assert_eq!(output::pretty(&back).unwrap(), json);
        // A whole `summary.json`: the simulator's keys beside the climb's are skipped.
        let mut full: serde_json::Value = serde_json::from_str(&json).unwrap();
        full["sim_time_s"] = 12.5.into();
        full["final_grips"] = serde_json::json!({ "r_hand": "H3" });
        let back: ClimbSummary = serde_json::from_value(full).unwrap();
        assert_eq!(back, s);
    }

    fn run_summary() -> climb_sim::RunSummary {
        climb_sim::RunSummary {
            scene: "pegboard".into(),
            sim_time_s: 12.5,
            steps: 2500,
            dt_s: 0.005,
            substeps: 1,
            wall_time_s: 0.75,
            ms_per_sim_s: 60.0,
            fell: true,
            fall_reason: Some("the CoG dropped".into()),
            max_tracking_error_rad: 0.03125,
            max_torque_fraction: 0.5,
            max_demand_fraction: 1.25,
            saturated_s: 0.25,
            max_cog_drift_m: 0.125,
            final_grips: climb_sim::FinalGrips::new([
                Some("H8".into()),
                Some("H3".into()),
                None,
                Some("H29".into()),
            ]),
            events: 9,
            replans: 1,
        }
    }

    fn read_back(dir: &Path) -> (String, SummaryFile) {
        let text = std::fs::read_to_string(dir.join(SUMMARY_FILE)).unwrap();
        let back = serde_json::from_str(&text).unwrap();
        (text, back)
    }

    #[test]
    fn summary_json_reads_back_typed() {
        let dir = std::env::temp_dir().join(format!("climb_summary_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (sim, climb) = (run_summary(), summary());
        write_summary(&sim, &climb, &dir).unwrap();
        let (text, back) = read_back(&dir);
        assert_eq!(back, SummaryFile { sim, climb });
        assert_eq!(output::pretty(&back).unwrap(), text);
        assert!(text.contains("\"final_grips\": {\n    \"l_hand\": \"H8\",\n    \"r_foot\": \"H29\",\n    \"r_hand\": \"H3\"\n  },"), "{text}");

        // A figure that is not finite is written `null` and read back NaN.
        let mut sim = run_summary();
        sim.max_tracking_error_rad = f64::NAN;
        sim.ms_per_sim_s = f64::INFINITY;
        write_summary(&sim, &summary(), &dir).unwrap();
        let (text, back) = read_back(&dir);
        assert!(text.contains("\"max_tracking_error_rad\": null,"), "{text}");
        assert!(back.sim.max_tracking_error_rad.is_nan() && back.sim.ms_per_sim_s.is_nan());
        assert_eq!(output::pretty(&back).unwrap(), text);
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// A `summary.json` as `climb run scenes/reach.toml` writes it.
    const REACH_SUMMARY: &str = r#"{
  "scene": "reach",
  "sim_time_s": 6.0,
  "steps": 1200,
  "dt_s": 0.005,
  "substeps": 1,
  "wall_time_s": 0.133375311,
  "ms_per_sim_s": 22.2292185,
  "fell": false,
  "max_tracking_error_rad": 0.01917402804088919,
  "max_torque_fraction": 0.600830357411041,
  "max_demand_fraction": 0.600830357411041,
  "saturated_s": 0.0,
  "max_cog_drift_m": 0.03298104331023312,
  "final_grips": {
    "l_foot": "H27",
    "l_hand": "H8",
    "r_foot": "H29",
    "r_hand": "H18"
  },
  "events": 6,
  "replans": 0,
  "reached_top": false,
  "route": [],
  "holds_used": [
    "H8",
    "H13",
    "H18",
    "H27",
    "H29"
  ],
  "limb_moves": 1,
  "planned": false,
  "holds_source": "scene",
  "holds_seen": 34,
  "top_row": [
    "H2",
    "H5",
    "H9"
  ],
  "frames": [],
  "timings": {
    "holds_s": 0.0,
    "planning_s": 0.0,
    "simulation_s": 0.133470762,
    "rendering_s": 5.8e-7,
    "writing_s": 0.01323542,
    "total_s": 0.151599736
  }
}
"#;

    #[test]
    fn a_written_summary_json_reads_back_and_writes_the_same_bytes() {
        let back: SummaryFile = serde_json::from_str(REACH_SUMMARY).unwrap();
        assert_eq!(back.sim.final_grips.get(Limb::RHand).unwrap(), "H18");
        assert_eq!(back.sim.final_grips.len(), 4);
        assert_eq!(back.climb.holds_used.len(), 5);
        assert_eq!(output::pretty(&back).unwrap(), REACH_SUMMARY);
    }
}
