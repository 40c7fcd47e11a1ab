//! From a run index to its parameter values and its derived scene. Pure functions of the
//! sweep and the index: the same index gives the same run on any worker, shard or machine.

use crate::error::DeriveError;
use crate::file::{Sweep, Variation};
use climb_scene::dotted::{get_mut, set};
use climb_scene::rng::Stream;
use std::path::Path;

/// The point and draw of a run. Runs are numbered draw-major (all points of draw 0, then all
/// of draw 1, …) so a sweep stopped early has covered every point about equally.
pub fn point_and_draw(sweep: &Sweep, index: u64) -> (u64, u64) {
    let points = sweep.points();
    (index % points, index / points)
}

/// The value of every parameter (in file order) in run `index`.
pub fn values(sweep: &Sweep, index: u64) -> Vec<f64> {
    let (mut point, _) = point_and_draw(sweep, index);
    // Mixed radix over the listed parameters, the last one varying fastest.
    let mut listed: Vec<Option<f64>> = vec![None; sweep.parameters.len()];
    for (k, p) in sweep.parameters.iter().enumerate().rev() {
        if let Some(v) = p.variation.listed() {
            let n = v.len() as u64;
            listed[k] = Some(v[(point % n) as usize]);
            point /= n;
        }
    }
    sweep
        .parameters
        .iter()
        .zip(listed)
        .map(|(p, l)| {
            let s = Stream::new(sweep.seed, index, &p.name);
            match (&p.variation, l) {
                (_, Some(v)) => v,
                (Variation::Normal { mean, std }, None) => mean + std * s.normal_at(0),
                (Variation::Uniform { low, high }, None) => low + (high - low) * s.uniform_at(0),
                (Variation::Values(_), None) => unreachable!("listed values are assigned above"),
            }
        })
        .collect()
}

/// The scene of run `index` as TOML text: the base scene written out in full (paths made
/// absolute so the file works from the run's folder), with every parameter applied.
/// `keep_all` leaves the CoG plot on; otherwise it is switched off to save time.
pub fn scene_text(sweep: &Sweep, index: u64, keep_all: bool) -> Result<String, DeriveError> {
    let scene = climb_scene::Scene::from_file(&sweep.base_scene)?;
    let mut v = toml::Value::try_from(&scene)?;
    let abs = |p: &Path| scene.resolve(p).display().to_string();
    set(
        &mut v,
        "robot.urdf",
        toml::Value::String(abs(&scene.robot.urdf)),
    )?;
    if let Some(t) = &scene.simulation.trajectory {
        set(&mut v, "simulation.trajectory", toml::Value::String(abs(t)))?;
    }
    if !keep_all {
        set(&mut v, "outputs.cog_plot", toml::Value::Boolean(false))?;
    }
    let vals = values(sweep, index);
    let mut header = format!(
        "# Run {index} of the sweep `{}` (seed {}):\n",
        sweep.path.display(),
        sweep.seed
    );
    for (p, x) in sweep.parameters.iter().zip(&vals) {
        header.push_str(&format!("#   {} = {x}\n", p.name));
        apply(&mut v, &scene, sweep.seed, index, &p.name, *x)?;
    }
    let body = toml::to_string(&v)?;
    Ok(header + &body)
}

/// Applies parameter `name` = `x` of run `index` to the scene `v` written out from `scene`.
fn apply(
    v: &mut toml::Value,
    scene: &climb_scene::Scene,
    seed: u64,
    index: u64,
    name: &str,
    x: f64,
) -> Result<(), DeriveError> {
    match name {
        "hold_noise_mm" => {
            let s = Stream::new(seed, index, "hold_noise_mm.offsets");
            if let Some(holds) = get_mut(v, "wall.holds").and_then(|h| h.as_array_mut()) {
                for (i, h) in holds.iter_mut().enumerate() {
                    for (c, key) in ["x_mm", "y_mm"].iter().enumerate() {
                        let dz = x * s.normal_at(2 * i as u64 + c as u64);
                        if let Some(val) = h.get_mut(*key) {
                            *val = toml::Value::Float(number(val)? + dz);
                        }
                    }
                }
            }
            // Moved holds leave the drilled grid: a tolerance of half a pitch admits any
            // position (no point is farther than that from the nearest hole).
            if x > 0.0 {
                let half = scene.wall.hole_pitch_mm / 2.0;
                set(
                    v,
                    "wall.hole_tolerance_mm",
                    toml::Value::Float(scene.wall.hole_tolerance_mm.max(half)),
                )?;
            }
        }
        "belief_error_mm" if x > 0.0 => {
            // Every hold believed off by its own draw: a `[[simulation.faults]]` offset each,
            // after the scene's own faults (offsets on one hold add up).
            let s = Stream::new(seed, index, "belief_error_mm.offsets");
            let mut faults = match get_mut(v, "simulation.faults").and_then(|f| f.as_array_mut()) {
                Some(f) => std::mem::take(f),
                None => Vec::new(),
            };
            for (i, h) in scene.holds().iter().enumerate() {
                let mut f = toml::Table::new();
                f.insert("hold".into(), toml::Value::String(h.id.clone()));
                let d = [0, 1].map(|c| toml::Value::Float(x * s.normal_at(2 * i as u64 + c)));
                f.insert("offset_mm".into(), toml::Value::Array(d.to_vec()));
                faults.push(toml::Value::Table(f));
            }
            set(v, "simulation.faults", toml::Value::Array(faults))?;
        }
        "belief_error_mm" => {}
        "kinect_noise_scale" => {
            use climb_scene::depth::{KINECT_SIGMA_MM_AT_1M, KINECT_STEP_MM_AT_1M};
            let sigma = toml::Value::Float(x * KINECT_SIGMA_MM_AT_1M);
            set(v, "camera.kinect_sigma_mm_at_1m", sigma)?;
            let step = toml::Value::Float(x * KINECT_STEP_MM_AT_1M);
            set(v, "camera.kinect_step_mm_at_1m", step)?;
            // A fresh noise image per run (TOML integers are signed: 62 bits of the stream).
            let noise = Stream::new(seed, index, "kinect_noise_scale.seed").u64_at(0) >> 2;
            set(v, "camera.kinect_seed", toml::Value::Integer(noise as i64))?;
        }
        "stall_torque_scale" => scale_servo(v, "stall_torque_nm", x)?,
        "kp_scale" => scale_servo(v, "kp_nm_per_rad", x)?,
        "kd_scale" => scale_servo(v, "kd_nm_s_per_rad", x)?,
        "no_load_speed_scale" => scale(v, "servos.no_load_speed_rad_s", x)?,
        "dt_s" => set(v, "simulation.dt_s", toml::Value::Float(x))?,
        key => {
            let old = get_mut(v, key).ok_or_else(|| DeriveError::NoKey(key.to_string()))?;
            *old = match old {
                toml::Value::Integer(_) if x.fract() == 0.0 => toml::Value::Integer(x as i64),
                toml::Value::Integer(_) => {
                    let key = key.to_string();
                    return Err(DeriveError::NotWhole { key, value: x });
                }
                _ => toml::Value::Float(x),
            };
        }
    }
    Ok(())
}

/// Multiply the number at `path` by `factor`.
fn scale(v: &mut toml::Value, path: &str, factor: f64) -> Result<(), DeriveError> {
    let old = get_mut(v, path).ok_or_else(|| DeriveError::NoKey(path.to_string()))?;
    let new = number(old)? * factor;
    set(v, path, toml::Value::Float(new))?;
    Ok(())
}

/// Multiply a servo value and every override of it by `factor`.
fn scale_servo(v: &mut toml::Value, key: &str, factor: f64) -> Result<(), DeriveError> {
    scale(v, &format!("servos.{key}"), factor)?;
    if let Some(overrides) = get_mut(v, "servos.overrides").and_then(|o| o.as_table_mut()) {
        for (_, o) in overrides.iter_mut() {
            if let Some(val) = o.get_mut(key) {
                *val = toml::Value::Float(number(val)? * factor);
            }
        }
    }
    Ok(())
}

/// A TOML integer or float as a number.
fn number(v: &toml::Value) -> Result<f64, DeriveError> {
    match v {
        toml::Value::Float(x) => Ok(*x),
        toml::Value::Integer(i) => Ok(*i as f64),
        other => Err(DeriveError::NotANumber(other.type_str())),
    }
}
