//! `climb plan SCENE --out plan.json`: the scene's `planning.planner` — the contact planner
//! (`climb_plan::contact`, the default) or the Right Hand Search Algorithm (§6.4) over the
//! scene's holds, then the 4-3-4 local planner (§6.5); RHSA's roadmap and route are printed
//! either way. Prints the planning times; writes the route, the stances and the replayable
//! trajectory. Exit 1 when there is no plan.

use anyhow::Context;
use climb_plan::rhsa;
use climb_robot::Limb;
use climb_scene::{Equilibrium, World};
use std::path::PathBuf;
use std::process::ExitCode;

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
    let world = World::from_file(&args.scene)?;
    // Output and messages name the limbs by the robot's names.
    let _names = world.description.limb_names().scope();
    let robot = climb_pipeline::load_robot(&world)?;
    let equilibrium = match args.equilibrium.as_deref() {
        Some("spatial") => Equilibrium::Spatial,
        Some(_) => Equilibrium::Paper,
        None => world.planning.equilibrium,
    };
    let (global, map, route) = climb_plan::global_plan(&world, &robot)?;
    print_roadmap(&args, &world, &global, &map);
    let v_name = |i: usize| vertex_name(&world, &map, i);
    let rhsa_only = world.planning.planner == climb_scene::Planner::Rhsa || args.global_only;
    match &route {
        Some(route) => println!(
            "route      {}  (total cost {}, complemented cost {})",
            route
                .nodes
                .iter()
                .map(|&i| v_name(i))
                .collect::<Vec<_>>()
                .join(" → "),
            route.total_cost,
            route.complement_cost
        ),
        None if !rhsa_only => println!("route      RHSA finds none; the contact planner plans"),
        None => {}
    }
    if route.is_none() && rhsa_only {
        println!("global     {:.2} ms", global.global_ms);
        return Err(anyhow::Error::new(Failure(format!(
            "no route: no right-hand reachable hold within {:.0} mm of the top of `{}` can be reached from the start set ({} RHRHs, {} in St, {} in Fi)",
            world.planning.top_margin_m * 1000.0,
            args.scene.display(),
            map.v.len(),
            map.start.len(),
            map.finals.len()
        ))));
    }
    println!("global     {:.2} ms", global.global_ms);
    if args.global_only {
        if let Some(p) = &args.out {
            crate::cmd::write_atomic(p, climb_pipeline::output::pretty(&global)?.as_bytes())
                .with_context(|| format!("writing the plan to `{}`", p.display()))?;
            println!("wrote      {}", p.display());
        }
        return Ok(ExitCode::SUCCESS);
    }
    let plan = match climb_plan::plan(&world, &robot, equilibrium)? {
        Ok(p) => p,
        Err(no) => return Err(anyhow::Error::new(Failure(no.to_string()))),
    };
    print_local(&plan, equilibrium);
    // The motion `climb run` replays for this scene.
    if let Some(p) = &args.trajectory {
        crate::cmd::write_atomic(
            p,
            climb_pipeline::output::pretty(&plan.trajectory)?.as_bytes(),
        )?;
    }
    if let Some(p) = &args.out {
        crate::cmd::write_atomic(p, climb_pipeline::output::plan_json(&plan)?.as_bytes())
            .with_context(|| format!("writing the plan to `{}`", p.display()))?;
        println!("wrote      {}", p.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// `V3=H12`: RHSA's vertex `i` and its hold.
fn vertex_name(world: &World, map: &rhsa::Roadmap, i: usize) -> String {
    format!("V{}={}", i + 1, world.holds.all()[map.v[i].hold].id)
}

/// The scene, the reach and RHSA's roadmap.
fn print_roadmap(args: &Args, world: &World, global: &climb_plan::GlobalPlan, map: &rhsa::Roadmap) {
    let v_name = |i: usize| vertex_name(world, map, i);
    println!(
        "scene      {} ({} holds)",
        args.scene.display(),
        world.holds.len()
    );
    println!(
        "reach      arm {:.1} mm, leg {:.1} mm (from the model, × {}); scan step {} mm, {} scan points",
        global.body.arm_reach_mm,
        global.body.leg_reach_mm,
        rhsa::REACH_MARGIN,
        world.planning.scan_step_m * 1000.0,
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
}

/// The local planner's family groups and stances.
fn print_local(plan: &climb_plan::Plan, equilibrium: Equilibrium) {
    println!("family groups (LH, RH; LF, RF), one limb move each:");
    for c in &plan.family_groups {
        let h = |l: Limb| c.get(&l).map(String::as_str).unwrap_or("-");
        println!(
            "  [{} {}; {} {}]",
            h(Limb::LHand),
            h(Limb::RHand),
            h(Limb::LFoot),
            h(Limb::RFoot)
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
        match equilibrium {
            Equilibrium::Spatial => format!(
                ", smallest torque margin {:.3}",
                plan.stances
                    .iter()
                    .filter_map(|s| s.spatial.as_ref().map(|v| v.margin))
                    .fold(f64::INFINITY, f64::min)
            ),
            Equilibrium::Paper => String::new(),
        },
        plan.local_ms
    );
}
