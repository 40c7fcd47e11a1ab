//! `climb plan SCENE --out plan.json`: the Right Hand Search Algorithm (§6.4) over the scene's
//! holds, then the 4-3-4 local planner (§6.5). Prints the route and the planning times;
//! writes the route, the stances and the replayable trajectory. Exit 1 when there is no route.

use anyhow::Context;
use climb_model::{LoadOptions, Model};
use climb_plan::local::{self, Test};
use climb_plan::rhsa;
use climb_scene::Scene;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use crate::cmd::Failure;

#[derive(clap::Args)]
pub struct Args {
    /// The scene file (TOML); `[planning]` holds the scan step, reach overrides, move duration
    /// and goal margin.
    scene: PathBuf,
    /// Write the plan (route, family groups, stances, trajectory) as JSON here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Also write the trajectory alone (the replay format of `simulation.trajectory`).
    #[arg(long)]
    trajectory: Option<PathBuf>,
    /// Equilibrium test every stance must pass: `paper` (the planar test of chapter 5) or
    /// `spatial` (also the 3-D friction-cone and servo-torque test); default: the scene's
    /// `planning.equilibrium`.
    #[arg(long, value_parser = ["paper", "spatial"])]
    equilibrium: Option<String>,
    /// Run only the global planner (no stances, no trajectory).
    #[arg(long)]
    global_only: bool,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let scene = Scene::from_file(&args.scene)?;
    let model = Model::from_urdf_file(scene.urdf_path(), &LoadOptions::from_env())?;
    let pl = &scene.planning;
    let equilibrium = args
        .equilibrium
        .clone()
        .unwrap_or_else(|| pl.equilibrium.clone());
    let holds = climb_plan::wall_holds(&scene);
    let params = climb_plan::rhsa_params(&model, &scene)?;
    let body = params.body;
    let t0 = Instant::now();
    let map = rhsa::scan(&holds, &params)?;
    let t_scan = t0.elapsed();
    let route = rhsa::query(&map);
    let t_global = t0.elapsed();
    let v_name = |i: usize| format!("V{}={}", i + 1, holds[map.v[i].hold].id);
    println!(
        "scene      {} ({} holds)",
        args.scene.display(),
        holds.len()
    );
    println!(
        "reach      arm {:.1} mm, leg {:.1} mm (from the model, × {}); scan step {} mm, {} scan points",
        body.arm_reach_mm,
        body.leg_reach_mm,
        rhsa::REACH_MARGIN,
        pl.scan_step_mm,
        map.scan_points
    );
    println!(
        "RHSA       {} right-hand reachable holds, St = [{}], Fi = [{}], max cost {}",
        map.v.len(),
        map.start
            .iter()
            .map(|&i| v_name(i))
            .collect::<Vec<_>>()
            .join(", "),
        map.finals
            .iter()
            .map(|&i| v_name(i))
            .collect::<Vec<_>>()
            .join(", "),
        map.max_cost
    );
    let Some(route) = route else {
        println!(
            "global     {:.2} ms (scan {:.2} ms)",
            t_global.as_secs_f64() * 1e3,
            t_scan.as_secs_f64() * 1e3
        );
        return Err(anyhow::Error::new(Failure(format!(
            "no route: no right-hand reachable hold within {} mm of the top of `{}` can be reached from the start set ({} RHRHs, {} in St, {} in Fi)",
            pl.top_margin_mm,
            args.scene.display(),
            map.v.len(),
            map.start.len(),
            map.finals.len()
        ))));
    };
    println!(
        "route      {}  (total cost {}, complemented cost {})",
        route
            .nodes
            .iter()
            .map(|&i| v_name(i))
            .collect::<Vec<_>>()
            .join(" → "),
        route.total_cost,
        route.complement_cost
    );
    println!(
        "global     {:.2} ms (scan {:.2} ms, Dijkstra {:.3} ms)",
        t_global.as_secs_f64() * 1e3,
        t_scan.as_secs_f64() * 1e3,
        (t_global - t_scan).as_secs_f64() * 1e3
    );
    let route_ids: Vec<String> = route
        .nodes
        .iter()
        .map(|&i| holds[map.v[i].hold].id.clone())
        .collect();
    let mut out = serde_json::json!({
        "scene": args.scene.display().to_string(),
        "planner": pl.planner,
        "equilibrium": equilibrium,
        "route": route_ids,
        "route_v": route.nodes.iter().map(|i| format!("V{}", i + 1)).collect::<Vec<_>>(),
        "total_cost": route.total_cost,
        "complement_cost": route.complement_cost,
        "body": body,
        "rhrh_count": map.v.len(),
        "start_set": map.start.iter().map(|&i| holds[map.v[i].hold].id.clone()).collect::<Vec<_>>(),
        "final_set": map.finals.iter().map(|&i| holds[map.v[i].hold].id.clone()).collect::<Vec<_>>(),
        "global_ms": t_global.as_secs_f64() * 1e3,
    });
    if !args.global_only {
        let t1 = Instant::now();
        let test = if equilibrium == "spatial" {
            Test::Spatial
        } else {
            Test::Paper
        };
        let lp = climb_plan::local_params(&scene, test);
        let plan = local::plan(&model, &holds, &params, &map, &route, &lp)
            .map_err(|e| anyhow::Error::new(Failure(format!("local planner: {e}"))))?;
        let t_local = t1.elapsed();
        println!("family groups (LH, RH; LF, RF), one limb move each:");
        for c in &plan.configs {
            println!(
                "  [{} {}; {} {}]",
                c["l_hand"], c["r_hand"], c["l_foot"], c["r_foot"]
            );
        }
        let worst = plan
            .stances
            .iter()
            .map(|s| s.paper.margin)
            .fold(f64::INFINITY, f64::min);
        println!(
            "local      {} stances, {:.1} s of motion, smallest planar margin {:.3}{}, {:.0} ms",
            plan.stances.len(),
            plan.trajectory.end_time(),
            worst,
            match equilibrium.as_str() {
                "spatial" => format!(
                    ", smallest torque margin {:.3}",
                    plan.stances
                        .iter()
                        .filter_map(|s| s.spatial.as_ref().map(|v| v.margin))
                        .fold(f64::INFINITY, f64::min)
                ),
                _ => String::new(),
            },
            t_local.as_secs_f64() * 1e3
        );
        out["family_groups"] = serde_json::to_value(&plan.configs)?;
        out["start_holds"] = serde_json::to_value(&plan.configs[0])?;
        out["stances"] = serde_json::to_value(&plan.stances)?;
        out["trajectory"] = serde_json::to_value(&plan.trajectory)?;
        out["local_ms"] = (t_local.as_secs_f64() * 1e3).into();
        if let Some(p) = &args.trajectory {
            crate::cmd::write_atomic(
                p,
                serde_json::to_string_pretty(&plan.trajectory)?.as_bytes(),
            )?;
        }
    }
    if let Some(p) = &args.out {
        crate::cmd::write_atomic(p, serde_json::to_string_pretty(&out)?.as_bytes())
            .with_context(|| format!("writing the plan to `{}`", p.display()))?;
        println!("wrote      {}", p.display());
    }
    Ok(ExitCode::SUCCESS)
}
