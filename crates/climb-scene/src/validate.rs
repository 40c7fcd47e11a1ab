//! Checks a parsed scene for values that parse but make no sense.

use crate::error::{line_col, num};
use crate::face::MAX_PANELS;
use crate::limits::{self, above, below};
use climb_robot::ContactKind;

use crate::{HoldKind, Scene, SceneError};

/// The shallowest slab a scene may ask for, degrees from the horizontal (issue 26).
pub const INCLINE_MIN_DEG: f64 = 60.0;
/// Largest friction coefficient a peg or jug may give: 2 is past any rubber on a climbing
/// hold (climbing-shoe rubber on rock is about 1 to 1.5).
pub const MAX_FRICTION: f64 = 2.0;
/// The steepest overhang a scene may ask for, degrees from the horizontal (issue 26).
pub const INCLINE_MAX_DEG: f64 = 135.0;

/// How far the panels' heights may sum from the board's height, mm (a hold's own tolerance on
/// the hole grid is 0.5 mm by default; a panel list written in whole mm sums exactly).
pub const PANEL_SUM_TOLERANCE_MM: f64 = 0.01;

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

/// Builds errors that name the scene, the place and the key.
struct Check<'a> {
    scene: &'a Scene,
    loc: Locator<'a>,
}

impl Check<'_> {
    /// Where `key` of `[table]` is written.
    fn at(&self, table: &str, key: &str) -> Option<(usize, usize)> {
        let header = format!("[{table}]");
        let start = self.loc.table(&header, 0);
        if start.is_some() {
            return self.loc.key_after(start, key);
        }
        // `[robot]`-level dotted keys such as `wall.ring.radius_mm` or a parent table.
        match table.rsplit_once('.') {
            Some((parent, last)) => self
                .loc
                .key_after(self.loc.table(&format!("[{parent}]"), 0), last),
            None => None,
        }
    }

    fn bad(&self, table: &str, key: &str, value: String, message: String) -> SceneError {
        SceneError::Invalid {
            path: self.scene.path.clone(),
            at: self.at(table, key.split(['.', '[']).next().unwrap_or(key)),
            key: if table.is_empty() {
                key.to_string()
            } else {
                format!("{table}.{key}")
            },
            value,
            message,
        }
    }

    /// `v` must be finite and in `[lo, hi]` (`lo_open`: strictly above `lo`).
    #[allow(clippy::too_many_arguments)] // the place (table, key), the value and its range
    fn range(
        &self,
        table: &str,
        key: &str,
        v: f64,
        lo: f64,
        lo_open: bool,
        hi: f64,
        unit: &str,
    ) -> Result<(), SceneError> {
        let low_ok = if lo_open { v > lo } else { v >= lo };
        if v.is_finite() && low_ok && v <= hi {
            return Ok(());
        }
        let what = if !v.is_finite() {
            "must be a finite number".to_string()
        } else if lo == 0.0 && lo_open && !low_ok {
            "must be a positive number".to_string()
        } else if lo == 0.0 && !low_ok {
            "must be zero or positive".to_string()
        } else {
            String::new()
        };
        let range = format!(
            "{}{} to {}{unit}",
            if lo_open { "above " } else { "" },
            num(lo),
            num(hi)
        );
        let message = if what.is_empty() {
            format!("must lie in {range}")
        } else {
            format!("{what} ({range})")
        };
        Err(self.bad(table, key, num(v), message))
    }

    fn positive(
        &self,
        table: &str,
        key: &str,
        v: f64,
        hi: f64,
        unit: &str,
    ) -> Result<(), SceneError> {
        self.range(table, key, v, 0.0, true, hi, unit)
    }

    fn vec3(
        &self,
        table: &str,
        key: &str,
        v: &[f64; 3],
        bound: f64,
        unit: &str,
    ) -> Result<(), SceneError> {
        if let Some(x) = v.iter().find(|x| !(x.is_finite() && x.abs() <= bound)) {
            let message = if x.is_finite() {
                format!(
                    "every component must lie in -{b} to {b}{unit}",
                    b = num(bound)
                )
            } else {
                "every component must be a finite number".to_string()
            };
            return Err(self.bad(table, key, vec_text(v), message));
        }
        Ok(())
    }

    /// A count of work that must stay under a limit.
    fn work(
        &self,
        table: &str,
        key: &str,
        value: String,
        count: f64,
        what: &str,
        limit: (&str, f64),
    ) -> Result<(), SceneError> {
        if count.is_nan() || count > limits::value(limit) {
            return Err(self.bad(
                table,
                key,
                value,
                format!("implies {} {what}, {}", num(count.ceil()), above(limit)),
            ));
        }
        Ok(())
    }
}

fn vec_text(v: &[f64]) -> String {
    format!(
        "[{}]",
        v.iter().map(|x| num(*x)).collect::<Vec<_>>().join(", ")
    )
}

impl Check<'_> {
    /// An error at a place found by the caller, with the key written out in full.
    fn bad_at(
        &self,
        at: Option<(usize, usize)>,
        key: &str,
        value: String,
        message: &str,
    ) -> SceneError {
        SceneError::Invalid {
            path: self.scene.path.clone(),
            at,
            key: key.to_string(),
            value,
            message: message.to_string(),
        }
    }

    /// A positive `v` at most the limit `limit`, reported as above the limit when it exceeds it.
    fn positive_within(
        &self,
        table: &str,
        key: &str,
        v: f64,
        limit: (&str, f64),
        unit: &str,
    ) -> Result<(), SceneError> {
        let hi = limits::value(limit);
        if v.is_finite() && v > hi {
            return Err(self.bad(table, key, num(v), above(limit)));
        }
        self.positive(table, key, v, hi, unit)
    }

    /// A positive `v` must not lie below the limit `limit` (`why` follows the message).
    fn not_below(
        &self,
        table: &str,
        key: &str,
        v: f64,
        limit: (&str, f64),
        why: &str,
    ) -> Result<(), SceneError> {
        if v.is_finite() && v > 0.0 && v < limits::value(limit) {
            return Err(self.bad(table, key, num(v), format!("{}{why}", below(limit))));
        }
        Ok(())
    }

    // [robot]

    /// The base pose and the initial joint angles.
    fn robot(&self) -> Result<(), SceneError> {
        let r = &self.scene.robot;
        if let Some(p) = &r.base_position_m {
            let far = limits::value(limits::POSITION_M);
            self.vec3("robot", "base_position_m", p, far, " m")?;
        }
        if let Some(rpy) = &r.base_rpy_deg {
            self.vec3("robot", "base_rpy_deg", rpy, 360.0, "°")?;
        }
        for (j, v) in &r.joints_deg {
            if !(v.is_finite() && v.abs() <= 360.0) {
                let at = self
                    .loc
                    .key_after(self.loc.table("[robot.joints_deg]", 0), j);
                return Err(self.bad_at(
                    at,
                    &format!("robot.joints_deg.{j}"),
                    num(*v),
                    "must be a finite angle in degrees (-360 to 360)",
                ));
            }
        }
        Ok(())
    }

    /// `robot.start_holds`: known limbs on holds the wall has.
    fn start_holds(&self) -> Result<(), SceneError> {
        let loc = &self.loc;
        let holds = self.scene.holds();
        let ids: Vec<&str> = holds.iter().map(|h| h.id.as_str()).collect();
        let hooks = self.scene.robot.hands == crate::Hands::Hooks;
        let d = &self.scene.description;
        let names = d
            .limbs
            .iter()
            .map(|l| l.name.as_str())
            .collect::<Vec<_>>()
            .join(", ");
        for (limb, hold) in &self.scene.robot.start_holds {
            let slot = d.limb_named(limb);
            let contact = slot.map(|l| d.limb(l).contact);
            let ring = holds
                .iter()
                .any(|h| &h.id == hold && h.kind == HoldKind::Ring);
            let jug = holds
                .iter()
                .any(|h| &h.id == hold && h.kind == HoldKind::Jug);
            let at = loc
                .key_after(loc.table("[robot.start_holds]", 0), limb)
                .or_else(|| loc.key_after(loc.table("[robot]", 0), "start_holds"));
            let message = if slot.is_none() {
                format!("unknown limb (the robot's limbs: {names})")
            } else if !ids.contains(&hold.as_str()) {
                "no hold has this id".into()
            } else if jug && hooks && contact == Some(ContactKind::Hook) {
                "the hold is a jug, and a bare hook cannot press on it (set `[robot] hands = \"rubber\"`)".into()
            } else if ring && contact == Some(ContactKind::Pad) {
                "the hold is a ring, and this limb's pad cannot use rings (it presses on pegs and jugs)".into()
            } else {
                continue;
            };
            return Err(self.bad_at(
                at,
                &format!("robot.start_holds.{limb}"),
                format!("{hold:?}"),
                &message,
            ));
        }
        Ok(())
    }

    // [wall]

    /// The board, its hole grid and the ring.
    fn wall(&self) -> Result<(), SceneError> {
        let w = &self.scene.wall;
        let side = limits::value(limits::WALL_SIDE_MM);
        self.positive_within("wall", "width_mm", w.width_mm, limits::WALL_SIDE_MM, " mm")?;
        self.positive_within(
            "wall",
            "height_mm",
            w.height_mm,
            limits::WALL_SIDE_MM,
            " mm",
        )?;
        self.positive("wall", "thickness_mm", w.thickness_mm, side, " mm")?;
        self.range("wall", "bottom_mm", w.bottom_mm, 0.0, false, side, " mm")?;
        self.range(
            "wall",
            "incline_deg",
            w.incline_deg,
            INCLINE_MIN_DEG,
            false,
            INCLINE_MAX_DEG,
            "° (from the horizontal: 90 vertical, below a slab, above an overhang)",
        )?;
        let board = w.width_mm.max(w.height_mm);
        self.positive("wall", "hole_pitch_mm", w.hole_pitch_mm, board, " mm")?;
        for (k, v) in w.hole_offset_mm.iter().enumerate() {
            if !(v.is_finite() && v.abs() <= side) {
                return Err(self.bad(
                    "wall",
                    "hole_offset_mm",
                    vec_text(&w.hole_offset_mm),
                    format!(
                        "the {} offset must be a finite number of mm (at most {} mm either way)",
                        ["x", "y"][k],
                        num(side)
                    ),
                ));
            }
        }
        self.range(
            "wall",
            "hole_tolerance_mm",
            w.hole_tolerance_mm,
            0.0,
            false,
            0.5 * w.hole_pitch_mm,
            " mm (half the hole pitch)",
        )?;
        let ring = &w.ring;
        self.positive("wall.ring", "radius_mm", ring.radius_mm, 1000.0, " mm")?;
        self.positive(
            "wall.ring",
            "wire_radius_mm",
            ring.wire_radius_mm,
            ring.radius_mm,
            " mm (the ring radius)",
        )?;
        self.positive("wall.ring", "standoff_mm", ring.standoff_mm, 1000.0, " mm")?;
        self.hold_kinds()
    }

    /// `[wall.peg]` and `[wall.jug]`: sizes, friction and force limits.
    fn hold_kinds(&self) -> Result<(), SceneError> {
        let (peg, jug) = (&self.scene.wall.peg, &self.scene.wall.jug);
        let standoff = self.scene.wall.ring.standoff_mm;
        self.positive("wall.peg", "radius_mm", peg.radius_mm, 100.0, " mm")?;
        if !(peg.length_mm.is_finite() && peg.length_mm > standoff && peg.length_mm <= 1000.0) {
            return Err(self.bad(
                "wall.peg",
                "length_mm",
                num(peg.length_mm),
                format!(
                    "must be longer than the ring's standoff_mm ({} mm), where a limb grips the peg, and at most 1000 mm",
                    num(standoff)
                ),
            ));
        }
        self.positive("wall.jug", "radius_mm", jug.radius_mm, 500.0, " mm")?;
        for (table, friction, force) in [
            ("wall.peg", peg.friction, peg.max_force_n),
            ("wall.jug", jug.friction, jug.max_force_n),
        ] {
            self.positive(
                table,
                "friction",
                friction,
                MAX_FRICTION,
                " (a Coulomb coefficient)",
            )?;
            self.positive(table, "max_force_n", force, 1e4, " N")?;
        }
        Ok(())
    }

    /// Every limb has a hold it can use: bare hooks cannot press on jugs.
    fn usable_holds(&self) -> Result<(), SceneError> {
        let holds = &self.scene.wall.holds;
        let hooks = self.scene.robot.hands == crate::Hands::Hooks;
        if holds.is_empty() || !hooks || holds.iter().any(|h| h.kind != HoldKind::Jug) {
            return Ok(());
        }
        Err(self.bad(
            "robot",
            "hands",
            "\"hooks\"".into(),
            "every hold of the wall is a jug, and bare hooks cannot press on a jug; set `hands = \"rubber\"` (§7.2) or give the hands rings or pegs".into(),
        ))
    }

    // [[wall.panels]]

    /// The panels: in range each, heights summing to the board's, and not beside an incline.
    fn panels(&self) -> Result<(), SceneError> {
        let w = &self.scene.wall;
        if w.panels.is_empty() {
            return Ok(());
        }
        if w.incline_deg != 90.0 {
            return Err(self.bad(
                "wall",
                "incline_deg",
                num(w.incline_deg),
                "give either `incline_deg` or `[[wall.panels]]` (each with its own incline), not both".into(),
            ));
        }
        if w.panels.len() > MAX_PANELS {
            return Err(self.bad(
                "",
                "wall.panels",
                format!("{} panels", w.panels.len()),
                format!("a wall stacks at most {MAX_PANELS} panels"),
            ));
        }
        let mut sum = 0.0;
        for (i, p) in w.panels.iter().enumerate() {
            let at = |k: &str| self.loc.key_after(self.loc.table("[[wall.panels]]", i), k);
            let key = |k: &str| format!("wall.panels[{i}].{k}");
            if !(p.height_mm.is_finite() && p.height_mm > 0.0 && p.height_mm <= w.height_mm) {
                let message = format!(
                    "must be a positive number of mm, at most the board's height_mm ({} mm)",
                    num(w.height_mm)
                );
                let k = "height_mm";
                return Err(self.bad_at(at(k), &key(k), num(p.height_mm), &message));
            }
            let steep = INCLINE_MIN_DEG..=INCLINE_MAX_DEG;
            if !(p.incline_deg.is_finite() && steep.contains(&p.incline_deg)) {
                let message = format!(
                    "must lie in {} to {}° (from the horizontal: 90 vertical, below a slab, above an overhang)",
                    num(INCLINE_MIN_DEG),
                    num(INCLINE_MAX_DEG)
                );
                let k = "incline_deg";
                return Err(self.bad_at(at(k), &key(k), num(p.incline_deg), &message));
            }
            sum += p.height_mm;
        }
        if (sum - w.height_mm).abs() > PANEL_SUM_TOLERANCE_MM {
            let heights: Vec<f64> = w.panels.iter().map(|p| p.height_mm).collect();
            return Err(self.bad(
                "",
                "wall.panels",
                format!("heights {} mm", vec_text(&heights)),
                format!(
                    "the panels' heights sum to {} mm, but the board's height_mm is {} mm; they must be equal (hold y is measured along the panels)",
                    num(sum),
                    num(w.height_mm)
                ),
            ));
        }
        Ok(())
    }

    // [[wall.holds]]

    /// Every hold on the board and the grid, with a well-formed unique id, one per hole.
    fn holds(&self) -> Result<(), SceneError> {
        let w = &self.scene.wall;
        if w.holds.len() as f64 > limits::value(limits::HOLDS) {
            return Err(self.bad(
                "",
                "wall.holds",
                format!("{} holds", w.holds.len()),
                above(limits::HOLDS),
            ));
        }
        let mut seen: std::collections::BTreeMap<String, usize> = Default::default();
        for (i, h) in w.holds.iter().enumerate() {
            // Found only for an error: a scan of the text per hold would be quadratic.
            let at = |k: &str| self.loc.key_after(self.loc.table("[[wall.holds]]", i), k);
            let key = |k: &str| format!("wall.holds[{i}].{k}");
            let fail = |k: &str, value: String, message: &str| {
                Err(self.bad_at(at(k), &key(k), value, message))
            };
            for (k, v, size) in [("x_mm", h.x_mm, w.width_mm), ("y_mm", h.y_mm, w.height_mm)] {
                if !(v.is_finite() && (0.0..=size).contains(&v)) {
                    let message = format!("the hold must lie on the board (0 to {} mm)", num(size));
                    return fail(k, num(v), &message);
                }
            }
            for (k, v, o) in [
                ("x_mm", h.x_mm, w.hole_offset_mm[0]),
                ("y_mm", h.y_mm, w.hole_offset_mm[1]),
            ] {
                let r = (v - o) / w.hole_pitch_mm;
                let off_grid = (r - r.round()).abs() * w.hole_pitch_mm;
                if off_grid.is_nan() || off_grid > w.hole_tolerance_mm {
                    let message = format!(
                        "not on the hole grid (pitch {} mm, offset {} mm); nearest hole is at {} mm",
                        num(w.hole_pitch_mm),
                        num(o),
                        num(o + r.round() * w.hole_pitch_mm)
                    );
                    return fail(k, num(v), &message);
                }
            }
            if let Some(id) = &h.id {
                if !hold_id_ok(id) {
                    return fail(
                        "id",
                        format!("{id:?}"),
                        "a hold id is a letter followed by up to 31 letters, digits or `_`, such as `H17`",
                    );
                }
                if let Some(j) = seen.insert(id.clone(), i) {
                    let message = format!("the id is already used by wall.holds[{j}]");
                    return fail("id", format!("{id:?}"), &message);
                }
            }
        }
        self.one_hold_per_hole()
    }

    /// No two holds in the same hole (sorted by x so the check stays near-linear for big walls).
    fn one_hold_per_hole(&self) -> Result<(), SceneError> {
        let w = &self.scene.wall;
        let mut by_x: Vec<usize> = (0..w.holds.len()).collect();
        by_x.sort_by(|&a, &b| w.holds[a].x_mm.total_cmp(&w.holds[b].x_mm));
        let near = 0.5 * w.hole_pitch_mm;
        for (n, &i) in by_x.iter().enumerate() {
            let a = &w.holds[i];
            for &j in &by_x[n + 1..] {
                let b = &w.holds[j];
                if b.x_mm - a.x_mm >= near {
                    break;
                }
                if (a.x_mm - b.x_mm).hypot(a.y_mm - b.y_mm) < near {
                    let (first, second) = (i.min(j), i.max(j));
                    let h2 = &w.holds[second];
                    let start = self.loc.table("[[wall.holds]]", second);
                    return Err(self.bad_at(
                        self.loc.key_after(start, "x_mm"),
                        &format!("wall.holds[{second}]"),
                        format!("({}, {})", num(h2.x_mm), num(h2.y_mm)),
                        &format!("sits in the same hole as wall.holds[{first}]"),
                    ));
                }
            }
        }
        Ok(())
    }

    // [servos]

    /// The servo model and its per-joint overrides.
    fn servos(&self) -> Result<(), SceneError> {
        let s = &self.scene.servos;
        let t = "servos";
        self.positive(t, "stall_torque_nm", s.stall_torque_nm, 1000.0, " N·m")?;
        self.not_below(
            t,
            "no_load_speed_rad_s",
            s.no_load_speed_rad_s,
            limits::NO_LOAD_SPEED_MIN_RAD_S,
            " (so slow a servo makes every move last for ages)",
        )?;
        self.positive(
            t,
            "no_load_speed_rad_s",
            s.no_load_speed_rad_s,
            1000.0,
            " rad/s",
        )?;
        self.positive(t, "kp_nm_per_rad", s.kp_nm_per_rad, 1.0e4, " N·m/rad")?;
        let kd = s.kd_nm_s_per_rad;
        self.range(t, "kd_nm_s_per_rad", kd, 0.0, false, 1.0e3, " N·m·s/rad")?;
        self.range(
            t,
            "armature_kg_m2",
            s.armature_kg_m2,
            0.0,
            false,
            1.0,
            " kg·m²",
        )?;
        for (j, o) in &s.overrides {
            let table = format!("servos.overrides.{j}");
            for (k, v, hi) in [
                ("kp_nm_per_rad", o.kp_nm_per_rad, 1.0e4),
                ("kd_nm_s_per_rad", o.kd_nm_s_per_rad, 1.0e3),
                ("stall_torque_nm", o.stall_torque_nm, 1000.0),
                ("armature_kg_m2", o.armature_kg_m2, 1.0),
                ("damping_nm_s_per_rad", o.damping_nm_s_per_rad, 1.0e3),
            ] {
                if let Some(v) = v {
                    self.range(&table, k, v, 0.0, false, hi, "")?;
                }
            }
        }
        Ok(())
    }

    // [simulation]

    /// Duration, step and solver settings, and the contact model.
    fn simulation(&self) -> Result<(), SceneError> {
        let sim = &self.scene.simulation;
        let t = "simulation";
        self.positive_within(t, "duration_s", sim.duration_s, limits::DURATION_S, " s")?;
        self.not_below(t, "dt_s", sim.dt_s, limits::DT_MIN_S, "")?;
        self.positive(
            t,
            "dt_s",
            sim.dt_s,
            0.02,
            " s; a step above 0.02 s is unstable for this robot",
        )?;
        self.work(
            t,
            "dt_s",
            num(sim.dt_s),
            sim.duration_s / sim.dt_s,
            "physics steps (duration_s / dt_s)",
            limits::SIM_STEPS,
        )?;
        if sim.substeps == 0 {
            return Err(self.bad(t, "substeps", "0".into(), "must be at least 1".into()));
        }
        if sim.substeps as f64 > limits::value(limits::SUBSTEPS) {
            let n = num(sim.substeps as f64);
            return Err(self.bad(t, "substeps", n, above(limits::SUBSTEPS)));
        }
        let capture = sim.capture_radius_mm;
        self.positive(t, "capture_radius_mm", capture, 1000.0, " mm")?;
        let break_n = sim.grip_break_force_n;
        self.positive(t, "grip_break_force_n", break_n, 1.0e6, " N")?;
        self.positive(t, "hook_cone_deg", sim.hook_cone_deg, 180.0, "°")?;
        self.vec3(t, "gravity_m_s2", &sim.gravity_m_s2, 1000.0, " m/s²")
    }

    // [[simulation.faults]]

    /// Each fault names a hold of the wall and a belief offset or a break time.
    fn faults(&self) -> Result<(), SceneError> {
        let w = &self.scene.wall;
        let hold_ids: Vec<String> = self.scene.holds().into_iter().map(|h| h.id).collect();
        for (i, f) in self.scene.simulation.faults.iter().enumerate() {
            let at = |k: &str| {
                self.loc
                    .key_after(self.loc.table("[[simulation.faults]]", i), k)
            };
            let fail = |k: &str, value: String, message: &str| {
                Err(self.bad_at(
                    at(k),
                    &format!("simulation.faults[{i}].{k}"),
                    value,
                    message,
                ))
            };
            if !hold_ids.contains(&f.hold) {
                let hold = format!("{:?}", f.hold);
                return fail("hold", hold, "the wall has no hold of this id");
            }
            let size = w.width_mm.max(w.height_mm);
            if let Some(x) = f
                .offset_mm
                .iter()
                .find(|x| !(x.is_finite() && x.abs() <= size))
            {
                return fail(
                    "offset_mm",
                    num(*x),
                    "every component must be a finite distance within the wall's size, mm",
                );
            }
            if let Some(t) = f.breaks_at_s
                && !(t.is_finite() && t >= 0.0)
            {
                return fail("breaks_at_s", num(t), "must be a time of zero or more, s");
            }
            if f.offset_mm == [0.0, 0.0] && f.breaks_at_s.is_none() {
                return fail(
                    "hold",
                    format!("{:?}", f.hold),
                    "a fault needs `offset_mm` (a belief error) or `breaks_at_s` (the hold breaks off)",
                );
            }
        }
        Ok(())
    }

    // [planning]

    /// The planner's scan grid, reaches, goal band and move duration.
    fn planning(&self) -> Result<(), SceneError> {
        let w = &self.scene.wall;
        let p = &self.scene.planning;
        let t = "planning";
        let side = limits::value(limits::WALL_SIDE_MM);
        let board = w.width_mm.max(w.height_mm);
        self.positive(t, "scan_step_mm", p.scan_step_mm, board, " mm (the wall)")?;
        self.work(
            t,
            "scan_step_mm",
            num(p.scan_step_mm),
            (w.width_mm / p.scan_step_mm).ceil() * (w.height_mm / p.scan_step_mm).ceil(),
            "scan points",
            limits::SCAN_POINTS,
        )?;
        for (k, v) in [
            ("arm_reach_mm", p.arm_reach_mm),
            ("leg_reach_mm", p.leg_reach_mm),
        ] {
            self.range(t, k, v, 0.0, false, side, " mm; 0 takes it from the robot")?;
        }
        for (k, v, unit) in [
            ("top_margin_mm", p.top_margin_mm, " mm (the wall height)"),
            (
                "max_rise_mm",
                p.max_rise_mm,
                " mm (the wall height); 0 sets no limit",
            ),
        ] {
            self.range(t, k, v, 0.0, false, w.height_mm, unit)?;
        }
        let move_s = p.move_duration_s;
        self.positive_within(t, "move_duration_s", move_s, limits::MOVE_DURATION_S, " s")
    }

    // [camera]

    /// The render camera and the simulated Kinect: finite points, a view and an image size.
    fn camera(&self) -> Result<(), SceneError> {
        let cam = &self.scene.camera;
        let far = limits::value(limits::POSITION_M);
        self.vec3("camera", "eye_m", &cam.eye_m, far, " m")?;
        self.vec3("camera", "target_m", &cam.target_m, far, " m")?;
        self.vec3("camera", "up", &cam.up, 1.0e6, "")?;
        self.vec3("camera", "kinect_eye_m", &cam.kinect_eye_m, far, " m")?;
        self.vec3("camera", "kinect_target_m", &cam.kinect_target_m, far, " m")?;
        if !(cam.fov_deg > 1.0 && cam.fov_deg < 179.0) {
            return Err(self.bad(
                "camera",
                "fov_deg",
                num(cam.fov_deg),
                "must lie between 1 and 179 degrees".into(),
            ));
        }
        self.view(cam.eye_m, cam.target_m, "target_m")?;
        self.view(cam.kinect_eye_m, cam.kinect_target_m, "kinect_target_m")?;
        let (sigma, step) = (cam.kinect_sigma_mm_at_1m, cam.kinect_step_mm_at_1m);
        self.range(
            "camera",
            "kinect_sigma_mm_at_1m",
            sigma,
            0.0,
            false,
            100.0,
            " mm",
        )?;
        self.range(
            "camera",
            "kinect_step_mm_at_1m",
            step,
            0.0,
            false,
            100.0,
            " mm",
        )?;
        if cam.width_px == 0 || cam.height_px == 0 || cam.width_px > 8192 || cam.height_px > 8192 {
            return Err(self.bad(
                "camera",
                "width_px",
                format!("{}x{}", cam.width_px, cam.height_px),
                "image size must be 1 to 8192 pixels a side".into(),
            ));
        }
        Ok(())
    }

    /// Eye, target and up make a camera: a view direction, and (for the render camera,
    /// `target_key` = `target_m`) an up not along it.
    fn view(&self, eye: [f64; 3], target: [f64; 3], target_key: &str) -> Result<(), SceneError> {
        let up = self.scene.camera.up;
        let view: Vec<f64> = (0..3).map(|k| target[k] - eye[k]).collect();
        let cross = [
            up[1] * view[2] - up[2] * view[1],
            up[2] * view[0] - up[0] * view[2],
            up[0] * view[1] - up[1] * view[0],
        ];
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm(&view) <= 1e-9 {
            return Err(self.bad(
                "camera",
                target_key,
                vec_text(&target),
                "the camera needs a target away from its eye".into(),
            ));
        }
        let sin = norm(&cross) / (norm(&view) * norm(&up));
        if target_key == "target_m" && (sin.is_nan() || sin <= 1e-6) {
            return Err(self.bad(
                "camera",
                "up",
                vec_text(&up),
                "the up direction must not lie along the view direction".into(),
            ));
        }
        Ok(())
    }

    // [outputs]

    /// Trace rate, video rate and snapshots, each within its work limit.
    fn outputs(&self) -> Result<(), SceneError> {
        let o = &self.scene.outputs;
        let duration_s = self.scene.simulation.duration_s;
        let max_duration = limits::value(limits::DURATION_S);
        self.positive("outputs", "trace_rate_hz", o.trace_rate_hz, 1.0e6, " Hz")?;
        self.positive("outputs", "video_fps", o.video_fps, 240.0, " frames/s")?;
        self.work(
            "outputs",
            "trace_rate_hz",
            num(o.trace_rate_hz),
            o.trace_rate_hz * duration_s,
            "trace rows (trace_rate_hz × simulation.duration_s)",
            limits::TRACE_ROWS,
        )?;
        if o.video {
            let c = &self.scene.camera;
            self.work(
                "outputs",
                "video_fps",
                num(o.video_fps),
                limits::video_pixels(c.width_px, c.height_px, o.video_fps, duration_s),
                "video pixels (camera.width_px × camera.height_px × frames over simulation.duration_s)",
                limits::VIDEO_PIXELS,
            )?;
        }
        self.range(
            "outputs",
            "snapshot_every_s",
            o.snapshot_every_s,
            0.0,
            false,
            max_duration,
            " s; 0: none",
        )?;
        if let Some(t) = o
            .snapshots_s
            .iter()
            .find(|t| !(t.is_finite() && **t >= 0.0 && **t <= max_duration))
        {
            return Err(self.bad(
                "outputs",
                "snapshots_s",
                num(*t),
                format!("snapshot times must lie in 0 to {} s", num(max_duration)),
            ));
        }
        let periodic = if o.snapshot_every_s > 0.0 {
            (duration_s / o.snapshot_every_s).floor() + 1.0
        } else {
            0.0
        };
        let frames = o.snapshots_s.len() as f64 + periodic;
        if frames > limits::value(limits::SNAPSHOTS) {
            let (key, value) = if periodic > 0.0 {
                ("snapshot_every_s", num(o.snapshot_every_s))
            } else {
                ("snapshots_s", format!("{} times", o.snapshots_s.len()))
            };
            let what = "snapshot frames";
            self.work("outputs", key, value, frames, what, limits::SNAPSHOTS)?;
        }
        Ok(())
    }
}

impl Check<'_> {
    // [sensors]

    /// Every noise figure is zero or positive and below a bound no sensor comes near; the
    /// IMU's link is checked against the URDF when the simulator is built.
    fn sensors(&self) -> Result<(), SceneError> {
        let Some(s) = &self.scene.sensors else {
            return Ok(());
        };
        for (key, v) in s.figures() {
            self.range("sensors", key, v, 0.0, false, SENSOR_FIGURE_MAX, "")?;
        }
        if let Some(link) = s.imu_link.as_deref().filter(|l| l.trim().is_empty()) {
            let message = "must name a link of the robot".to_string();
            return Err(self.bad("sensors", "imu_link", format!("{link:?}"), message));
        }
        Ok(())
    }
}

impl Check<'_> {
    // [control]

    /// The camera's noise is zero or positive and its link named; the link is checked against
    /// the URDF when the simulator is built.
    fn control(&self) -> Result<(), SceneError> {
        let c = &self.scene.control;
        let sigma = c.camera_sigma_mm_at_1m;
        self.range(
            "control",
            "camera_sigma_mm_at_1m",
            sigma,
            0.0,
            false,
            100.0,
            " mm",
        )?;
        if let Some(link) = &c.head_camera_link
            && link.trim().is_empty()
        {
            let (value, message) = (format!("{link:?}"), "must name a link");
            return Err(self.bad("control", "head_camera_link", value, message.into()));
        }
        Ok(())
    }
}

/// The largest noise figure or resolution `[sensors]` takes, in its unit (° for angles, N, N·m,
/// °/s, m/s²): past it a reading says nothing (a count of 100° or a noise of 100 N on a 1.6 kg
/// robot).
const SENSOR_FIGURE_MAX: f64 = 100.0;

/// A hold id: a letter followed by up to 31 letters, digits or `_` (two characters at least).
fn hold_id_ok(id: &str) -> bool {
    id.len() > 1
        && id.len() <= 32
        && id.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && id.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

impl Scene {
    /// Checks every table in file order; the first value that makes no sense is the error.
    pub(crate) fn validate(&self, text: &str) -> Result<(), SceneError> {
        let c = Check {
            scene: self,
            loc: Locator { text },
        };
        c.robot()?;
        c.wall()?;
        c.panels()?;
        c.holds()?;
        c.usable_holds()?;
        c.start_holds()?;
        c.servos()?;
        c.simulation()?;
        c.faults()?;
        c.planning()?;
        c.camera()?;
        c.outputs()?;
        c.sensors()?;
        c.control()
    }

    /// Checks the scene's joint names against the robot's movable joints: every
    /// `robot.joints_deg` key must be a joint, and every `servos.overrides` key a joint or a
    /// group prefix of at least one joint (`r_shoulder` for `r_shoulder_pitch`, …).
    /// `climb check` and `climb run` call this once the URDF is loaded.
    pub fn check_against_joints(&self, joint_names: &[&str]) -> Result<(), SceneError> {
        // The text only places the error; a scene built from text without a file has none.
        let text = crate::read_text_file(&self.path, "a scene", limits::SCENE_FILE_BYTES)
            .unwrap_or_default();
        let c = Check {
            scene: self,
            loc: Locator { text: &text },
        };
        let list = |names: &[&str]| {
            let mut shown: Vec<&str> = names.iter().take(8).copied().collect();
            if names.len() > 8 {
                shown.push("…");
            }
            shown.join(", ")
        };
        for j in self.robot.joints_deg.keys() {
            if !joint_names.contains(&j.as_str()) {
                return Err(c.bad(
                    "robot.joints_deg",
                    j,
                    num(self.robot.joints_deg[j]),
                    format!(
                        "the robot has no movable joint of this name (it has {})",
                        list(joint_names)
                    ),
                ));
            }
        }
        for key in self.servos.overrides.keys() {
            let hit = joint_names
                .iter()
                .any(|n| *n == key || n.starts_with(&format!("{key}_")));
            if !hit {
                let at = c
                    .loc
                    .table(&format!("[servos.overrides.{key}]"), 0)
                    .map(|o| line_col(&text, o))
                    .or_else(|| c.at("servos.overrides", key));
                return Err(SceneError::Invalid {
                    path: self.path.clone(),
                    at,
                    key: format!("servos.overrides.{key}"),
                    value: "{ … }".into(),
                    message: format!(
                        "names no joint and no group of joints (a group key is a prefix such as `r_shoulder`; joints: {})",
                        list(joint_names)
                    ),
                });
            }
        }
        Ok(())
    }
}
