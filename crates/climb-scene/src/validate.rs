//! Checks a parsed scene for values that parse but make no sense.

use crate::error::line_col;
use crate::{LIMBS, Scene, SceneError};

/// Finds where a key sits in the text, for errors.
struct Locator<'a> {
    text: &'a str,
}

impl Locator<'_> {
    /// Offset where table header `[name]` (or `[[name]]` number `index`) starts.
    fn table(&self, header: &str, index: usize) -> Option<usize> {
        let mut n = 0;
        let mut off = 0;
        for line in self.text.split_inclusive('\n') {
            let t = line.trim();
            if t == header
                || t.starts_with(&format!("{header} "))
                || t.starts_with(&format!("{header}#"))
            {
                if n == index {
                    return Some(off);
                }
                n += 1;
            }
            off += line.len();
        }
        None
    }

    /// Location of `key =` after `start` (within the same table), or of the table itself.
    fn key_after(&self, start: Option<usize>, key: &str) -> Option<(usize, usize)> {
        let start = start?;
        let mut off = start;
        for (i, line) in self.text[start..].split_inclusive('\n').enumerate() {
            let t = line.trim_start();
            if i > 0 && t.starts_with('[') {
                break;
            }
            let lead = line.len() - t.len();
            if t.strip_prefix(key)
                .is_some_and(|rest| rest.trim_start().starts_with('='))
            {
                return Some(line_col(self.text, off + lead));
            }
            // Inline tables: `{ id = "H1", x_mm = 1 }`.
            let inline = line
                .find(&format!("{key} ="))
                .or_else(|| line.find(&format!("{key}=")));
            if let Some(p) = inline.filter(|p| i > 0 || *p > 0) {
                return Some(line_col(self.text, off + p));
            }
            off += line.len();
        }
        Some(line_col(self.text, start))
    }
}

impl Scene {
    pub(crate) fn validate(&self, text: &str) -> Result<(), SceneError> {
        let loc = Locator { text };
        let bad = |at: Option<(usize, usize)>, key: &str, value: String, message: &str| {
            SceneError::Invalid {
                path: self.path.clone(),
                at,
                key: key.to_string(),
                value,
                message: message.to_string(),
            }
        };
        let positive = |table: &str, key: &str, v: f64| -> Result<(), SceneError> {
            if !(v.is_finite() && v > 0.0) {
                let at = loc.key_after(loc.table(&format!("[{table}]"), 0), key);
                return Err(bad(
                    at,
                    &format!("{table}.{key}"),
                    v.to_string(),
                    "must be a positive number",
                ));
            }
            Ok(())
        };
        let w = &self.wall;
        positive("wall", "width_mm", w.width_mm)?;
        positive("wall", "height_mm", w.height_mm)?;
        positive("wall", "thickness_mm", w.thickness_mm)?;
        positive("wall", "hole_pitch_mm", w.hole_pitch_mm)?;
        if !w.bottom_mm.is_finite() || w.bottom_mm < 0.0 {
            let at = loc.key_after(loc.table("[wall]", 0), "bottom_mm");
            return Err(bad(
                at,
                "wall.bottom_mm",
                w.bottom_mm.to_string(),
                "must be zero or positive",
            ));
        }
        positive("wall.ring", "radius_mm", w.ring.radius_mm)?;
        positive("wall.ring", "wire_radius_mm", w.ring.wire_radius_mm)?;
        positive("wall.ring", "standoff_mm", w.ring.standoff_mm)?;
        let mut seen: std::collections::BTreeMap<String, usize> = Default::default();
        for (i, h) in w.holds.iter().enumerate() {
            let start = loc.table("[[wall.holds]]", i);
            let key = |k: &str| format!("wall.holds[{i}].{k}");
            if !(h.x_mm.is_finite() && (0.0..=w.width_mm).contains(&h.x_mm)) {
                return Err(bad(
                    loc.key_after(start, "x_mm"),
                    &key("x_mm"),
                    h.x_mm.to_string(),
                    &format!("the hold must lie on the board (0 to {} mm)", w.width_mm),
                ));
            }
            if !(h.y_mm.is_finite() && (0.0..=w.height_mm).contains(&h.y_mm)) {
                return Err(bad(
                    loc.key_after(start, "y_mm"),
                    &key("y_mm"),
                    h.y_mm.to_string(),
                    &format!("the hold must lie on the board (0 to {} mm)", w.height_mm),
                ));
            }
            for (k, v, o) in [
                ("x_mm", h.x_mm, w.hole_offset_mm[0]),
                ("y_mm", h.y_mm, w.hole_offset_mm[1]),
            ] {
                let r = (v - o) / w.hole_pitch_mm;
                if (r - r.round()).abs() * w.hole_pitch_mm > w.hole_tolerance_mm {
                    return Err(bad(
                        loc.key_after(start, k),
                        &key(k),
                        v.to_string(),
                        &format!(
                            "not on the hole grid (pitch {} mm, offset {} mm); nearest hole is at {} mm",
                            w.hole_pitch_mm,
                            o,
                            o + r.round() * w.hole_pitch_mm
                        ),
                    ));
                }
            }
            if let Some(id) = &h.id {
                let ok = id.len() > 1
                    && id.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
                    && id.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
                if !ok {
                    return Err(bad(
                        loc.key_after(start, "id"),
                        &key("id"),
                        format!("{id:?}"),
                        "a hold id is a letter followed by letters, digits or `_`, such as `H17`",
                    ));
                }
                if let Some(j) = seen.insert(id.clone(), i) {
                    return Err(bad(
                        loc.key_after(start, "id"),
                        &key("id"),
                        format!("{id:?}"),
                        &format!("the id is already used by wall.holds[{j}]"),
                    ));
                }
            }
        }
        // Two holds in the same hole.
        for (i, a) in w.holds.iter().enumerate() {
            for (j, b) in w.holds.iter().enumerate().skip(i + 1) {
                if (a.x_mm - b.x_mm).hypot(a.y_mm - b.y_mm) < 0.5 * w.hole_pitch_mm {
                    let start = loc.table("[[wall.holds]]", j);
                    return Err(bad(
                        loc.key_after(start, "x_mm"),
                        &format!("wall.holds[{j}]"),
                        format!("({}, {})", b.x_mm, b.y_mm),
                        &format!("sits in the same hole as wall.holds[{i}]"),
                    ));
                }
            }
        }
        let ids: Vec<String> = self.holds().into_iter().map(|h| h.id).collect();
        for (limb, hold) in &self.robot.start_holds {
            let at = loc
                .key_after(loc.table("[robot.start_holds]", 0), limb)
                .or_else(|| loc.key_after(loc.table("[robot]", 0), "start_holds"));
            if !LIMBS.contains(&limb.as_str()) {
                return Err(bad(
                    at,
                    &format!("robot.start_holds.{limb}"),
                    format!("{hold:?}"),
                    "unknown limb (use l_hand, r_hand, l_foot or r_foot)",
                ));
            }
            if !ids.contains(hold) {
                return Err(bad(
                    at,
                    &format!("robot.start_holds.{limb}"),
                    format!("{hold:?}"),
                    "no hold has this id",
                ));
            }
        }
        for (j, v) in &self.robot.joints_deg {
            if !v.is_finite() {
                let at = loc.key_after(loc.table("[robot.joints_deg]", 0), j);
                return Err(bad(
                    at,
                    &format!("robot.joints_deg.{j}"),
                    v.to_string(),
                    "must be a finite angle in degrees",
                ));
            }
        }
        let s = &self.servos;
        positive("servos", "stall_torque_nm", s.stall_torque_nm)?;
        positive("servos", "no_load_speed_rad_s", s.no_load_speed_rad_s)?;
        positive("servos", "kp_nm_per_rad", s.kp_nm_per_rad)?;
        if !(s.kd_nm_s_per_rad.is_finite() && s.kd_nm_s_per_rad >= 0.0) {
            let at = loc.key_after(loc.table("[servos]", 0), "kd_nm_s_per_rad");
            return Err(bad(
                at,
                "servos.kd_nm_s_per_rad",
                s.kd_nm_s_per_rad.to_string(),
                "must be zero or positive",
            ));
        }
        let nonneg = |key: String, v: Option<f64>, table: &str| -> Result<(), SceneError> {
            match v {
                Some(v) if !(v.is_finite() && v >= 0.0) => {
                    let at =
                        loc.key_after(loc.table(table, 0), key.rsplit('.').next().unwrap_or(&key));
                    Err(bad(at, &key, v.to_string(), "must be zero or positive"))
                }
                _ => Ok(()),
            }
        };
        nonneg(
            "servos.armature_kg_m2".into(),
            Some(s.armature_kg_m2),
            "[servos]",
        )?;
        for (j, o) in &s.overrides {
            let table = format!("[servos.overrides.{j}]");
            for (k, v) in [
                ("kp_nm_per_rad", o.kp_nm_per_rad),
                ("kd_nm_s_per_rad", o.kd_nm_s_per_rad),
                ("stall_torque_nm", o.stall_torque_nm),
                ("armature_kg_m2", o.armature_kg_m2),
                ("damping_nm_s_per_rad", o.damping_nm_s_per_rad),
            ] {
                nonneg(format!("servos.overrides.{j}.{k}"), v, &table)?;
            }
        }
        let sim = &self.simulation;
        positive("simulation", "duration_s", sim.duration_s)?;
        positive("simulation", "dt_s", sim.dt_s)?;
        if sim.dt_s > 0.02 {
            let at = loc.key_after(loc.table("[simulation]", 0), "dt_s");
            return Err(bad(
                at,
                "simulation.dt_s",
                sim.dt_s.to_string(),
                "a step above 0.02 s is unstable for this robot",
            ));
        }
        if sim.substeps == 0 {
            let at = loc.key_after(loc.table("[simulation]", 0), "substeps");
            return Err(bad(
                at,
                "simulation.substeps",
                "0".into(),
                "must be at least 1",
            ));
        }
        positive("simulation", "capture_radius_mm", sim.capture_radius_mm)?;
        positive("simulation", "grip_break_force_n", sim.grip_break_force_n)?;
        if !(sim.hook_cone_deg > 0.0 && sim.hook_cone_deg <= 180.0) {
            let at = loc.key_after(loc.table("[simulation]", 0), "hook_cone_deg");
            return Err(bad(
                at,
                "simulation.hook_cone_deg",
                sim.hook_cone_deg.to_string(),
                "must lie in (0, 180] degrees",
            ));
        }
        if sim.gravity_m_s2.iter().any(|g| !g.is_finite()) {
            let at = loc.key_after(loc.table("[simulation]", 0), "gravity_m_s2");
            return Err(bad(
                at,
                "simulation.gravity_m_s2",
                format!("{:?}", sim.gravity_m_s2),
                "must be finite",
            ));
        }
        let p = &self.planning;
        positive("planning", "scan_step_mm", p.scan_step_mm)?;
        positive("planning", "move_duration_s", p.move_duration_s)?;
        if p.planner != "rhsa" {
            let at = loc.key_after(loc.table("[planning]", 0), "planner");
            return Err(bad(
                at,
                "planning.planner",
                format!("{:?}", p.planner),
                "unknown planner (available: \"rhsa\")",
            ));
        }
        if p.equilibrium != "paper" && p.equilibrium != "spatial" {
            let at = loc.key_after(loc.table("[planning]", 0), "equilibrium");
            return Err(bad(
                at,
                "planning.equilibrium",
                format!("{:?}", p.equilibrium),
                "unknown equilibrium test (use \"paper\" or \"spatial\")",
            ));
        }
        let c = &self.camera;
        if !(c.fov_deg > 1.0 && c.fov_deg < 179.0) {
            let at = loc.key_after(loc.table("[camera]", 0), "fov_deg");
            return Err(bad(
                at,
                "camera.fov_deg",
                c.fov_deg.to_string(),
                "must lie between 1 and 179 degrees",
            ));
        }
        // Eye, target and up must make a camera: a view direction, and an up not along it.
        let view: Vec<f64> = (0..3).map(|k| c.target_m[k] - c.eye_m[k]).collect();
        let cross = [
            c.up[1] * view[2] - c.up[2] * view[1],
            c.up[2] * view[0] - c.up[0] * view[2],
            c.up[0] * view[1] - c.up[1] * view[0],
        ];
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let sin = norm(&cross) / (norm(&view) * norm(&c.up));
        if sin.is_nan() || sin <= 1e-6 {
            let key = if norm(&view) > 0.0 { "up" } else { "target_m" };
            let at = loc.key_after(loc.table("[camera]", 0), key);
            return Err(bad(
                at,
                &format!("camera.{key}"),
                format!("{:?}", if key == "up" { c.up } else { c.target_m }),
                "the camera needs a target away from its eye and an up direction not along the view",
            ));
        }
        if c.width_px == 0 || c.height_px == 0 || c.width_px > 8192 || c.height_px > 8192 {
            let at = loc.key_after(loc.table("[camera]", 0), "width_px");
            return Err(bad(
                at,
                "camera.width_px",
                format!("{}x{}", c.width_px, c.height_px),
                "image size must be 1 to 8192 pixels a side",
            ));
        }
        positive("outputs", "trace_rate_hz", self.outputs.trace_rate_hz)?;
        positive("outputs", "video_fps", self.outputs.video_fps)?;
        let o = &self.outputs;
        if !(o.snapshot_every_s.is_finite() && o.snapshot_every_s >= 0.0) {
            let at = loc.key_after(loc.table("[outputs]", 0), "snapshot_every_s");
            return Err(bad(
                at,
                "outputs.snapshot_every_s",
                o.snapshot_every_s.to_string(),
                "must be zero (none) or a positive interval in seconds",
            ));
        }
        if let Some(t) = o
            .snapshots_s
            .iter()
            .find(|t| !(t.is_finite() && **t >= 0.0))
        {
            let at = loc.key_after(loc.table("[outputs]", 0), "snapshots_s");
            return Err(bad(
                at,
                "outputs.snapshots_s",
                t.to_string(),
                "snapshot times must be zero or more seconds",
            ));
        }
        Ok(())
    }
}
