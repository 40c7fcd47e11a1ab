//! `climb inspect URDF [--json]`: a summary of any URDF.

use anyhow::Context;
use climb_model::bounds::GeometrySet;
use climb_model::nalgebra::Isometry3;
use climb_model::{LoadOptions, Model};
use serde::Serialize;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct Args {
    /// The URDF file.
    urdf: PathBuf,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Extra folder to search for `package://` URIs (repeatable; ROS_PACKAGE_PATH is also used).
    #[arg(long = "package-path", value_name = "DIR")]
    package_path: Vec<PathBuf>,
    /// Refuse a URDF whose meshes are missing (by default: a warning, and the summary
    /// without them).
    #[arg(long)]
    strict: bool,
}

#[derive(Serialize)]
struct Report {
    name: String,
    dof: usize,
    links: usize,
    total_mass_kg: f64,
    com_m: [f64; 3],
    height_m: f64,
    /// Which geometry the height was measured on: "collision", "visual" or "none".
    height_from: &'static str,
    joints: Vec<JointRow>,
}

#[derive(Serialize)]
struct JointRow {
    name: String,
    #[serde(rename = "type")]
    kind: String,
    parent: String,
    child: String,
    axis: [f64; 3],
    lower_rad: Option<f64>,
    upper_rad: Option<f64>,
    effort_nm: f64,
    velocity_rad_s: f64,
}

pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let mut opts = LoadOptions::lenient_from_env();
    opts.package_roots.extend(args.package_path.iter().cloned());
    opts.allow_missing_meshes = !args.strict;
    let model = Model::from_urdf_file(&args.urdf, &opts)?;
    for w in &model.warnings {
        eprintln!("warning: {w}");
    }
    let r = report(&model, args.strict)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(ExitCode::SUCCESS);
    }
    print_table(&r, &args);
    Ok(ExitCode::SUCCESS)
}

/// The summary of a loaded model: mass, CoG and height at the zero pose, and its joints.
fn report(model: &Model, strict: bool) -> anyhow::Result<Report> {
    let base = Isometry3::identity();
    let q = model.zero_q();
    let com = if model.total_mass() > 0.0 {
        model.center_of_mass(&base, &q)?.coords.into()
    } else {
        [0.0; 3]
    };
    // A mesh that is missing or unreadable: a warning, and the height from the other set
    // (`--strict`: an error).
    let bounds = |set: GeometrySet, what: &str| -> anyhow::Result<_> {
        match model.geometry_bounds(&base, &q, set) {
            Ok(b) => Ok(b),
            Err(e) if !strict => {
                eprintln!("warning: {what} geometry not measured: {e}");
                Ok(None)
            }
            Err(e) => Err(e).context(format!("measuring the {what} geometry")),
        }
    };
    let (height_m, height_from) = match bounds(GeometrySet::Collision, "collision")? {
        Some((lo, hi)) => (hi.z - lo.z, "collision"),
        None => match bounds(GeometrySet::Visual, "visual")? {
            Some((lo, hi)) => (hi.z - lo.z, "visual"),
            None => (0.0, "none"),
        },
    };
    // Movable joints in `q` order, then the fixed ones.
    let order = model
        .dof_joints
        .iter()
        .map(|j| &model.joints[j.0])
        .chain(model.joints.iter().filter(|j| !j.kind.is_movable()));
    let joints = order
        .map(|j| {
            let finite = |v: f64| v.is_finite().then_some(v);
            JointRow {
                name: j.name.clone(),
                kind: j.kind.as_str().to_string(),
                parent: model.links[j.parent.0].name.clone(),
                child: model.links[j.child.0].name.clone(),
                axis: j.axis.into_inner().into(),
                lower_rad: finite(j.limits.lower),
                upper_rad: finite(j.limits.upper),
                effort_nm: j.limits.effort,
                velocity_rad_s: j.limits.velocity,
            }
        })
        .collect();
    Ok(Report {
        name: model.name.clone(),
        dof: model.dof(),
        links: model.links.len(),
        total_mass_kg: model.total_mass(),
        com_m: com,
        height_m,
        height_from,
        joints,
    })
}

/// The summary as a table.
fn print_table(r: &Report, args: &Args) {
    let com = r.com_m;
    println!("robot      {}  ({})", r.name, args.urdf.display());
    println!("links      {}", r.links);
    println!("dof        {}", r.dof);
    println!("mass       {:.4} kg", r.total_mass_kg);
    println!(
        "com        [{:.4}, {:.4}, {:.4}] m (root frame, zero pose)",
        com[0], com[1], com[2]
    );
    println!(
        "height     {:.4} m ({} geometry, zero pose)",
        r.height_m, r.height_from
    );
    println!();
    println!(
        "{:<24} {:<10} {:>20} {:>9} {:>9} {:>8} {:>8}",
        "joint", "type", "axis", "lower°", "upper°", "N·m", "rad/s"
    );
    let deg = |v: Option<f64>| {
        v.map(|v| format!("{:.1}", v.to_degrees()))
            .unwrap_or_else(|| "-".into())
    };
    for j in r.joints.iter().filter(|j| j.kind != "fixed") {
        println!(
            "{:<24} {:<10} {:>20} {:>9} {:>9} {:>8.3} {:>8.2}",
            j.name,
            j.kind,
            format!("[{:.2}, {:.2}, {:.2}]", j.axis[0], j.axis[1], j.axis[2]),
            deg(j.lower_rad),
            deg(j.upper_rad),
            j.effort_nm,
            j.velocity_rad_s
        );
    }
    let fixed = r.joints.iter().filter(|j| j.kind == "fixed").count();
    if fixed > 0 {
        println!("(and {fixed} fixed joints)");
    }
}
