//! `climb statics FILE.toml [--json]`: the four-limb statics of §5.2 — force magnitudes
//! (eq. 5.5), the equilibrium line x = −E/mg (eq. 5.7), its part inside the reachable area and
//! the two-link torques of eq. 5.8.

use climb_plan::statics::StaticsProblem;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// The statics problem (TOML: mg_n, w, reach_m, [[holds]] with x_m, y_m, phi_deg).
    file: PathBuf,
    /// Print JSON (`forces_n`, `equilibrium_x_m`, `segment_y_m`, `torques`, …) instead of text.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let problem = StaticsProblem::from_file(&args.file)?;
    let s = problem.solve()?;
    if args.json {
        let mut v = serde_json::to_value(&s)?;
        v["name"] = problem.name.clone().into();
        v["holds"] = problem
            .limbs
            .iter()
            .map(|l| l.name.clone())
            .collect::<Vec<_>>()
            .into();
        println!("{}", serde_json::to_string_pretty(&v)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!(
        "statics    {} ({})",
        if problem.name.is_empty() {
            "unnamed"
        } else {
            &problem.name
        },
        args.file.display()
    );
    println!("weight     mg = {} N, w = {:?}", problem.mg_n, problem.w);
    println!("forces (eq. 5.5, F = A⁺B + (I − A⁺A)w):");
    for (l, f) in problem.limbs.iter().zip(&s.forces_n) {
        println!(
            "  {:<16} f = {:>9.2} N  along φ = {:>7.2}°  at ({:.3}, {:.3}) m",
            l.name,
            f,
            l.phi_rad.to_degrees(),
            l.x_m,
            l.y_m
        );
    }
    println!("balance    |AF − B| = {:.2e} N", s.force_residual_n);
    println!(
        "line       x = −E/mg = {:.4} m  (E = {:.4} N·m)",
        s.equilibrium_x_m, s.e_nm
    );
    match s.segment_y_m {
        Some((lo, hi)) => {
            println!("segment    inside the reachable area for y ∈ [{lo:.4}, {hi:.4}] m")
        }
        None => println!("segment    none: the equilibrium line misses the reachable area"),
    }
    if let Some(t) = &s.torques {
        let (lo, hi) = s.segment_y_m.unwrap_or((0.0, 0.0));
        println!(
            "torques (eq. 5.8) with the body at ({:.4}, {:.4}) m:",
            s.equilibrium_x_m,
            0.5 * (lo + hi)
        );
        for l in t {
            println!(
                "  {:<16} θ = ({:>8.2}°, {:>8.2}°)  τ = ({:>8.3}, {:>8.3}) N·m  (L = {:.3} m)",
                l.name,
                l.angles_rad[0].to_degrees(),
                l.angles_rad[1].to_degrees(),
                l.torques_nm[0],
                l.torques_nm[1],
                l.link_m
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
