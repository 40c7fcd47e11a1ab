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

/// A run's summary: the simulator's fields, then the climb's.
#[derive(Serialize)]
struct FullSummary<'a> {
    #[serde(flatten)]
    sim: &'a climb_sim::RunSummary,
    #[serde(flatten)]
    climb: &'a ClimbSummary,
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
    let hand_on_top = [Limb::LHand, Limb::RHand].iter().find_map(|l| {
        out.summary
            .final_grips
            .get(l.name())
            .filter(|h| top.contains(h))
            .cloned()
    });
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
    let full = FullSummary { sim, climb };
    write_atomic(&dir.join("summary.json"), output::pretty(&full)?.as_bytes())
}

/// How a simulated climb ended.
pub(crate) fn outcome(sim: &climb_sim::RunSummary, climb: &ClimbSummary) -> Outcome {
    let hand = |limb: &str| {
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
            "{}no hand reached a top-row hold ({}); the hands end on {} and {}",
            climb
                .recovery_failed
                .as_ref()
                .map(|r| format!("{r}; "))
                .unwrap_or_default(),
            climb.top_row.join(", "),
            hand("l_hand"),
            hand("r_hand"),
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
}
