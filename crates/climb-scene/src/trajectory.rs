//! Trajectory files: timed joint waypoints with grip and release events (JSON), or joints
//! only (CSV).
//!
//! ```json
//! { "joints": ["neck_yaw", ...], "interpolation": "cubic",
//!   "waypoints": [ { "t_s": 0.0, "q_rad": [0.0, ...] }, ... ],
//!   "events": [ { "t_s": 2.0, "kind": "release", "limb": "r_hand" },
//!               { "t_s": 4.0, "kind": "grip", "limb": "r_hand", "hold": "H20" } ] }
//! ```

use climb_robot::{HoldId, Limb};
use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::error::human_serde_message;
use crate::{SceneError, limits, num, read_text_file};

/// How far past a joint limit a setpoint may lie (the planner writes limits back rounded to
/// f64; 1e-6 rad is far below a servo's resolution of ~0.002 rad).
pub const JOINT_LIMIT_TOL_RAD: f64 = 1e-6;

fn kind_name(k: EventKind) -> &'static str {
    match k {
        EventKind::Grip => "grip",
        EventKind::Release => "release",
    }
}

fn other(k: EventKind) -> EventKind {
    match k {
        EventKind::Grip => EventKind::Release,
        EventKind::Release => EventKind::Grip,
    }
}

/// How positions are interpolated between waypoints.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "snake_case")]
pub enum Interpolation {
    Linear,
    /// C¹ cubic Hermite with zero velocity at the first and last waypoint.
    #[default]
    Cubic,
}

/// One timed joint-space waypoint.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Waypoint {
    pub t_s: f64,
    pub q_rad: Vec<f64>,
}

/// A grip or release of a limb.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Event {
    pub t_s: f64,
    pub kind: EventKind,
    pub limb: Limb,
    /// The hold to grip (for `grip`).
    #[serde(default)]
    pub hold: Option<HoldId>,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    Grip,
    Release,
}

/// A whole trajectory.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Trajectory {
    /// Joint names, the order of every `q_rad`.
    pub joints: Vec<String>,
    #[serde(default)]
    pub interpolation: Interpolation,
    pub waypoints: Vec<Waypoint>,
    #[serde(default)]
    pub events: Vec<Event>,
    /// The file the trajectory was read from, for messages (not a key of the file).
    #[serde(skip)]
    pub source: Option<std::path::PathBuf>,
}

/// A trajectory bound to a robot model: each joint as its index in the model's `q`, the
/// events in time order (file order at equal times). What the simulator replays, as it is:
/// [`Trajectory::resolve`] makes one from a file's trajectory (its joints and grip holds
/// checked against the robot and the wall), [`Resolved::in_model_order`] from a planner's.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    trajectory: Trajectory,
    dofs: Vec<usize>,
    events: Vec<Event>,
}

impl Resolved {
    /// A trajectory whose joints are the model's movable joints in `q` order (what the
    /// planners write): no lookup, nothing to check.
    pub fn in_model_order(trajectory: Trajectory) -> Resolved {
        let dofs = (0..trajectory.joints.len()).collect();
        Resolved::with_dofs(trajectory, dofs)
    }

    fn with_dofs(trajectory: Trajectory, dofs: Vec<usize>) -> Resolved {
        let mut events = trajectory.events.clone();
        events.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
        Resolved {
            trajectory,
            dofs,
            events,
        }
    }

    /// The trajectory as read or planned.
    pub fn trajectory(&self) -> &Trajectory {
        &self.trajectory
    }

    /// The model's `q` index of each of the trajectory's joints.
    pub fn dofs(&self) -> &[usize] {
        &self.dofs
    }

    /// The grip and release events in time order.
    pub fn events(&self) -> &[Event] {
        &self.events
    }
}

impl std::ops::Deref for Resolved {
    type Target = Trajectory;
    fn deref(&self) -> &Trajectory {
        &self.trajectory
    }
}

/// An invalid value in the trajectory file `path`, at `at` where known.
fn invalid(
    path: &Path,
    at: Option<(usize, usize)>,
    key: String,
    value: String,
    message: String,
) -> SceneError {
    SceneError::Invalid {
        path: path.to_path_buf(),
        at,
        key,
        value,
        message,
    }
}

impl Trajectory {
    /// Read and validate a trajectory file: CSV when the name ends in `.csv` (any case),
    /// JSON otherwise. At most [`limits::TRAJECTORY_FILE_BYTES`] are read.
    pub fn from_file(path: &Path) -> Result<Trajectory, SceneError> {
        let text = read_text_file(path, "a trajectory", limits::TRAJECTORY_FILE_BYTES)?;
        let mut t = if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("csv"))
        {
            Trajectory::from_csv_str_at(&text, path)?
        } else {
            Trajectory::from_str_at(&text, path)?
        };
        t.source = Some(path.to_path_buf());
        Ok(t)
    }

    /// Parse and validate trajectory JSON text.
    pub fn from_str_at(text: &str, path: &Path) -> Result<Trajectory, SceneError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let t: Trajectory = serde_json::from_str(text).map_err(|e| {
            let raw = e.to_string();
            let raw = raw.rsplit_once(" at line ").map(|(m, _)| m).unwrap_or(&raw);
            SceneError::Syntax {
                path: path.to_path_buf(),
                line: e.line(),
                column: e.column(),
                message: human_serde_message(raw),
            }
        })?;
        t.validate(path, &|_| None)?;
        Ok(t)
    }

    /// A joints-only trajectory as CSV: a header `t_s,<joint>,<joint>,...` (a `_rad` suffix
    /// on a joint name is allowed), then one waypoint a line, angles in radians; blank lines
    /// and lines starting with `#` are skipped. Cubic interpolation, no grip events.
    /// Validated like the JSON form; errors name the CSV line and the joint.
    pub fn from_csv_str_at(text: &str, path: &Path) -> Result<Trajectory, SceneError> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let bad = |line: usize, key: String, value: &str, message: String| SceneError::Invalid {
            path: path.to_path_buf(),
            at: Some((line, 1)),
            key,
            value: format!("{value:?}"),
            message,
        };
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
        let (header_at, header) = lines.next().ok_or_else(|| {
            bad(
                1,
                "header".into(),
                "",
                "empty trajectory CSV: expected a header `t_s,<joint>,...`".into(),
            )
        })?;
        let cols: Vec<&str> = header.split(',').map(str::trim).collect();
        if cols.first() != Some(&"t_s") || cols.len() < 2 {
            return Err(bad(
                header_at + 1,
                "header".into(),
                header,
                "the header must be `t_s` followed by joint names".into(),
            ));
        }
        let joints: Vec<String> = cols[1..]
            .iter()
            .map(|c| c.strip_suffix("_rad").unwrap_or(c).to_string())
            .collect();
        let mut waypoints = Vec::new();
        let mut csv_lines = Vec::new();
        for (i, line) in lines {
            let fields: Vec<&str> = line.split(',').map(str::trim).collect();
            if fields.len() != cols.len() {
                return Err(bad(
                    i + 1,
                    format!("line {}", i + 1),
                    line,
                    format!(
                        "expected {} values, as in the header, found {}",
                        cols.len(),
                        fields.len()
                    ),
                ));
            }
            let mut vals = Vec::with_capacity(fields.len());
            for (k, f) in fields.iter().enumerate() {
                let name = if k == 0 {
                    "t_s"
                } else {
                    joints[k - 1].as_str()
                };
                let v: f64 = f.parse().map_err(|_| {
                    bad(
                        i + 1,
                        format!("line {}, {name}", i + 1),
                        f,
                        "expected a number".into(),
                    )
                })?;
                if !v.is_finite() {
                    return Err(bad(
                        i + 1,
                        format!("line {}, {name}", i + 1),
                        f,
                        "must be finite".into(),
                    ));
                }
                vals.push(v);
            }
            waypoints.push(Waypoint {
                t_s: vals[0],
                q_rad: vals[1..].to_vec(),
            });
            csv_lines.push(i + 1);
        }
        let t = Trajectory {
            joints,
            interpolation: Interpolation::Cubic,
            waypoints,
            events: Vec::new(),
            source: None,
        };
        t.validate(path, &|w| csv_lines.get(w).map(|l| (*l, 1)))?;
        Ok(t)
    }

    /// The checks every trajectory passes; `waypoint_at` places waypoint `i` in the file
    /// where known (CSV lines).
    fn validate(
        &self,
        path: &Path,
        waypoint_at: &dyn Fn(usize) -> Option<(usize, usize)>,
    ) -> Result<(), SceneError> {
        self.validate_joints(path)?;
        self.validate_waypoints(path, waypoint_at)?;
        self.validate_events(path)?;
        self.validate_event_order(path)
    }

    /// At least one joint, each listed once.
    fn validate_joints(&self, path: &Path) -> Result<(), SceneError> {
        if self.joints.is_empty() {
            return Err(invalid(
                path,
                None,
                "joints".into(),
                "[]".into(),
                "a trajectory drives at least one joint".into(),
            ));
        }
        let mut first: std::collections::HashMap<&str, usize> = Default::default();
        for (i, j) in self.joints.iter().enumerate() {
            if let Some(k) = first.insert(j.as_str(), i) {
                return Err(invalid(
                    path,
                    None,
                    format!("joints[{i}]"),
                    format!("{j:?}"),
                    format!("the joint is already listed as joints[{k}]; each joint once"),
                ));
            }
        }
        Ok(())
    }

    /// At least one waypoint; times increasing within the limit, one finite setpoint a joint.
    fn validate_waypoints(
        &self,
        path: &Path,
        waypoint_at: &dyn Fn(usize) -> Option<(usize, usize)>,
    ) -> Result<(), SceneError> {
        if self.waypoints.is_empty() {
            return Err(invalid(
                path,
                None,
                "waypoints".into(),
                "[]".into(),
                "a trajectory needs at least one waypoint".into(),
            ));
        }
        let end_max = limits::value(limits::TRAJECTORY_END_S);
        let q_max = limits::value(limits::SETPOINT_RAD);
        let mut last = f64::NEG_INFINITY;
        for (i, w) in self.waypoints.iter().enumerate() {
            let at = waypoint_at(i);
            let bad = |key: String, value: String, message: String| {
                Err(invalid(path, at, key, value, message))
            };
            if !w.t_s.is_finite() || w.t_s <= last || w.t_s < 0.0 {
                return bad(
                    format!("waypoints[{i}].t_s"),
                    num(w.t_s),
                    "waypoint times must be finite, 0 or more, and strictly increasing".into(),
                );
            }
            if w.t_s > end_max {
                return bad(
                    format!("waypoints[{i}].t_s"),
                    num(w.t_s),
                    format!(
                        "the trajectory ends too late: {}",
                        limits::above(limits::TRAJECTORY_END_S)
                    ),
                );
            }
            last = w.t_s;
            if w.q_rad.len() != self.joints.len() {
                return bad(
                    format!("waypoints[{i}].q_rad"),
                    format!("{} values", w.q_rad.len()),
                    format!("expected {} values, one per joint", self.joints.len()),
                );
            }
            for (j, v) in w.q_rad.iter().enumerate() {
                if !(v.is_finite() && v.abs() <= q_max) {
                    let message = if v.is_finite() {
                        format!(
                            "joint `{}`: the setpoint is {}",
                            self.joints[j],
                            limits::above(limits::SETPOINT_RAD)
                        )
                    } else {
                        format!("joint `{}`: must be finite", self.joints[j])
                    };
                    return bad(format!("waypoints[{i}].q_rad[{j}]"), num(*v), message);
                }
            }
        }
        Ok(())
    }

    /// Each event at a time within the limit, a grip naming its hold.
    fn validate_events(&self, path: &Path) -> Result<(), SceneError> {
        let end_max = limits::value(limits::TRAJECTORY_END_S);
        for (i, e) in self.events.iter().enumerate() {
            let bad = |key: &str, value: String, message: String| {
                Err(invalid(
                    path,
                    None,
                    format!("events[{i}].{key}"),
                    value,
                    message,
                ))
            };
            if !(e.t_s.is_finite() && e.t_s >= 0.0) {
                let message = "event times must be finite and 0 or more".into();
                return bad("t_s", num(e.t_s), message);
            }
            if e.t_s > end_max {
                let message = format!(
                    "the event is too late: {}",
                    limits::above(limits::TRAJECTORY_END_S)
                );
                return bad("t_s", num(e.t_s), message);
            }
            if e.kind == EventKind::Grip && e.hold.is_none() {
                return bad("hold", "none".into(), "a grip event names the hold".into());
            }
        }
        Ok(())
    }

    /// Replays the events in time order (file order at equal times): a limb alternates
    /// grip and release, and two hands never hold one ring at once.
    fn validate_event_order(&self, path: &Path) -> Result<(), SceneError> {
        let events = &self.events;
        let mut order: Vec<usize> = (0..events.len()).collect();
        order.sort_by(|&a, &b| events[a].t_s.total_cmp(&events[b].t_s));
        let mut state: std::collections::BTreeMap<Limb, (EventKind, usize, Option<&HoldId>)> =
            Default::default();
        for &i in &order {
            let e = &events[i];
            if let Some((kind, k, _)) = state.get(&e.limb)
                && *kind == e.kind
            {
                let what = match e.kind {
                    EventKind::Grip => "grips while already gripping",
                    EventKind::Release => "is released twice",
                };
                return Err(invalid(
                    path,
                    None,
                    format!("events[{i}]"),
                    format!("{} {} at {} s", kind_name(e.kind), e.limb, num(e.t_s)),
                    format!(
                        "the limb {what} (events[{k}] at {} s; no {} between)",
                        num(events[*k].t_s),
                        kind_name(other(e.kind))
                    ),
                ));
            }
            if e.kind == EventKind::Grip && e.limb.is_upper() {
                let hold = e.hold.as_ref();
                if let Some((limb, (_, k, _))) = state.iter().find(|(l, (kind, _, h))| {
                    l.is_upper() && **l != e.limb && *kind == EventKind::Grip && *h == hold
                }) {
                    return Err(invalid(
                        path,
                        None,
                        format!("events[{i}]"),
                        format!(
                            "grip {} on {} at {} s",
                            e.limb,
                            hold.map_or("", HoldId::as_str),
                            num(e.t_s)
                        ),
                        format!(
                            "two hands on one hold: {limb} holds it since events[{k}] at {} s",
                            num(events[*k].t_s)
                        ),
                    ));
                }
            }
            state.insert(e.limb, (e.kind, i, e.hold.as_ref()));
        }
        Ok(())
    }

    /// Checks the trajectory against the robot: every joint exists among `joints` (name,
    /// lower and upper limit in rad; infinite for a continuous joint) and every setpoint lies
    /// within its joint's limits (by [`JOINT_LIMIT_TOL_RAD`]). `climb check` and `climb run`
    /// call this once the URDF is loaded. Errors name the file as `trajectory`; use
    /// [`Trajectory::check_against_model_at`] to name it.
    pub fn check_against_model(&self, joints: &[(&str, f64, f64)]) -> Result<(), SceneError> {
        self.check_against_model_at(Path::new("trajectory"), joints)
    }

    /// [`Trajectory::check_against_model`], with `path` naming the trajectory in errors.
    pub fn check_against_model_at(
        &self,
        path: &Path,
        joints: &[(&str, f64, f64)],
    ) -> Result<(), SceneError> {
        let mut limits_of = Vec::with_capacity(self.joints.len());
        for (i, name) in self.joints.iter().enumerate() {
            match joints.iter().find(|(n, _, _)| n == name) {
                Some(&(_, lo, hi)) => limits_of.push((lo, hi)),
                None => {
                    return Err(SceneError::Invalid {
                        path: path.to_path_buf(),
                        at: None,
                        key: format!("joints[{i}]"),
                        value: format!("{name:?}"),
                        message: "the robot has no movable joint of this name".into(),
                    });
                }
            }
        }
        for (i, w) in self.waypoints.iter().enumerate() {
            for (j, (&q, &(lo, hi))) in w.q_rad.iter().zip(&limits_of).enumerate() {
                if q < lo - JOINT_LIMIT_TOL_RAD || q > hi + JOINT_LIMIT_TOL_RAD {
                    return Err(SceneError::Invalid {
                        path: path.to_path_buf(),
                        at: None,
                        key: format!("waypoints[{i}].q_rad[{j}]"),
                        value: num(q),
                        message: format!(
                            "joint `{}` at t = {} s is outside its limits {} to {} rad ({:.1}° to {:.1}°)",
                            self.joints[j],
                            num(w.t_s),
                            num(lo),
                            num(hi),
                            lo.to_degrees(),
                            hi.to_degrees()
                        ),
                    });
                }
            }
        }
        Ok(())
    }

    /// Bind the trajectory to `model` and the wall's `holds`: every joint a movable joint of
    /// the model, every grip's hold on the wall. Errors name the trajectory's file (or "the
    /// planned trajectory") and the key.
    pub fn resolve(
        &self,
        model: &climb_model::Model,
        holds: &crate::world::Holds,
    ) -> Result<Resolved, SceneError> {
        let path: std::path::PathBuf = self
            .source
            .clone()
            .unwrap_or_else(|| "the planned trajectory".into());
        let mut dofs = Vec::with_capacity(self.joints.len());
        for (i, name) in self.joints.iter().enumerate() {
            let d = model.dof_index(name).map_err(|_| {
                invalid(
                    &path,
                    None,
                    format!("joints[{i}]"),
                    format!("{name:?}"),
                    "the robot has no movable joint of this name".into(),
                )
            })?;
            dofs.push(d);
        }
        for (i, e) in self.events.iter().enumerate() {
            if e.kind == EventKind::Grip
                && e.hold
                    .as_ref()
                    .is_none_or(|h| holds.get(h.as_str()).is_none())
            {
                return Err(invalid(
                    &path,
                    None,
                    format!("events[{i}].hold"),
                    format!("{:?}", e.hold.as_ref().map_or("", HoldId::as_str)),
                    "the wall has no hold of this id".into(),
                ));
            }
        }
        Ok(Resolved::with_dofs(self.clone(), dofs))
    }

    /// Interpolated joint positions at time `t` (held constant outside the waypoints).
    pub fn sample(&self, t: f64) -> Vec<f64> {
        let w = &self.waypoints;
        if t <= w[0].t_s {
            return w[0].q_rad.clone();
        }
        let last = w.len() - 1;
        if t >= w[last].t_s {
            return w[last].q_rad.clone();
        }
        let k = w.partition_point(|p| p.t_s <= t) - 1;
        let (a, b) = (&w[k], &w[k + 1]);
        let h = b.t_s - a.t_s;
        let s = (t - a.t_s) / h;
        match self.interpolation {
            Interpolation::Linear => a
                .q_rad
                .iter()
                .zip(&b.q_rad)
                .map(|(x, y)| x + (y - x) * s)
                .collect(),
            Interpolation::Cubic => {
                // Catmull-Rom style tangents (zero at the ends) in a cubic Hermite basis.
                let tangent = |i: usize, j: usize| -> f64 {
                    if i == 0 || i == last {
                        0.0
                    } else {
                        (w[i + 1].q_rad[j] - w[i - 1].q_rad[j]) / (w[i + 1].t_s - w[i - 1].t_s)
                    }
                };
                let (h00, h10, h01, h11) = (
                    2.0 * s * s * s - 3.0 * s * s + 1.0,
                    s * s * s - 2.0 * s * s + s,
                    -2.0 * s * s * s + 3.0 * s * s,
                    s * s * s - s * s,
                );
                (0..self.joints.len())
                    .map(|j| {
                        h00 * a.q_rad[j]
                            + h10 * h * tangent(k, j)
                            + h01 * b.q_rad[j]
                            + h11 * h * tangent(k + 1, j)
                    })
                    .collect()
            }
        }
    }

    /// Time of the last waypoint or event, s.
    pub fn end_time(&self) -> f64 {
        let w = self.waypoints.last().map(|w| w.t_s).unwrap_or(0.0);
        self.events.iter().map(|e| e.t_s).fold(w, f64::max)
    }
}
