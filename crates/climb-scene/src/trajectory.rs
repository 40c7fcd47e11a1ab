//! Trajectory files: timed joint waypoints with grip and release events (JSON).
//!
//! ```json
//! { "joints": ["neck_yaw", ...], "interpolation": "cubic",
//!   "waypoints": [ { "t_s": 0.0, "q_rad": [0.0, ...] }, ... ],
//!   "events": [ { "t_s": 2.0, "kind": "release", "limb": "r_hand" },
//!               { "t_s": 4.0, "kind": "grip", "limb": "r_hand", "hold": "H20" } ] }
//! ```

use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::SceneError;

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
    pub limb: String,
    /// The hold to grip (for `grip`).
    #[serde(default)]
    pub hold: Option<String>,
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

impl Trajectory {
    /// Read and validate a trajectory file: JSON, or the joints-only CSV form when the name
    /// ends in `.csv`.
    pub fn from_file(path: &Path) -> Result<Trajectory, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: path.to_path_buf(),
            source,
        })?;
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

    /// A joints-only trajectory as CSV: a header `t_s,<joint>,<joint>,...` (a `_rad` suffix on
    /// a joint name is allowed), then one waypoint a line, angles in radians; cubic
    /// interpolation, no grip events. Validated like the JSON form.
    pub fn from_csv_str_at(text: &str, path: &Path) -> Result<Trajectory, SceneError> {
        let bad = |line: usize, value: &str, message: &str| SceneError::Invalid {
            path: path.to_path_buf(),
            at: Some((line, 1)),
            key: format!("line {line}"),
            value: format!("{value:?}"),
            message: message.into(),
        };
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'));
        let (_, header) = lines.next().ok_or_else(|| {
            bad(
                1,
                "",
                "empty trajectory CSV: expected a header `t_s,<joint>,...`",
            )
        })?;
        let cols: Vec<&str> = header.split(',').map(str::trim).collect();
        if cols.first() != Some(&"t_s") || cols.len() < 2 {
            return Err(bad(
                1,
                header,
                "the header must be `t_s` followed by joint names",
            ));
        }
        let joints: Vec<String> = cols[1..]
            .iter()
            .map(|c| c.strip_suffix("_rad").unwrap_or(c).to_string())
            .collect();
        let mut waypoints = Vec::new();
        for (i, line) in lines {
            let vals: Result<Vec<f64>, _> =
                line.split(',').map(|v| v.trim().parse::<f64>()).collect();
            let vals =
                vals.map_err(|_| bad(i + 1, line, "expected numbers separated by commas"))?;
            if vals.len() != cols.len() {
                return Err(bad(
                    i + 1,
                    line,
                    &format!("expected {} values, as in the header", cols.len()),
                ));
            }
            waypoints.push(Waypoint {
                t_s: vals[0],
                q_rad: vals[1..].to_vec(),
            });
        }
        let t = Trajectory {
            joints,
            interpolation: Interpolation::Cubic,
            waypoints,
            events: Vec::new(),
            source: None,
        };
        t.validate(path)?;
        Ok(t)
    }

    /// Parse and validate trajectory JSON text.
    pub fn from_str_at(text: &str, path: &Path) -> Result<Trajectory, SceneError> {
        let t: Trajectory = serde_json::from_str(text).map_err(|e| SceneError::Syntax {
            path: path.to_path_buf(),
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })?;
        t.validate(path)?;
        Ok(t)
    }

    /// The checks every trajectory must pass.
    fn validate(&self, path: &Path) -> Result<(), SceneError> {
        let t = self;
        let bad = |key: String, value: String, message: String| SceneError::Invalid {
            path: path.to_path_buf(),
            at: None,
            key,
            value,
            message,
        };
        if t.waypoints.is_empty() {
            return Err(bad(
                "waypoints".into(),
                "[]".into(),
                "a trajectory needs at least one waypoint".into(),
            ));
        }
        let mut last = f64::NEG_INFINITY;
        for (i, w) in t.waypoints.iter().enumerate() {
            if !w.t_s.is_finite() || w.t_s <= last {
                return Err(bad(
                    format!("waypoints[{i}].t_s"),
                    w.t_s.to_string(),
                    "waypoint times must be finite and strictly increasing".into(),
                ));
            }
            last = w.t_s;
            if w.q_rad.len() != t.joints.len() {
                return Err(bad(
                    format!("waypoints[{i}].q_rad"),
                    format!("{} values", w.q_rad.len()),
                    format!("expected {} values, one per joint", t.joints.len()),
                ));
            }
            if let Some(v) = w.q_rad.iter().find(|v| !v.is_finite()) {
                return Err(bad(
                    format!("waypoints[{i}].q_rad"),
                    v.to_string(),
                    "joint angles must be finite".into(),
                ));
            }
        }
        for (i, e) in t.events.iter().enumerate() {
            if !e.t_s.is_finite() {
                return Err(bad(
                    format!("events[{i}].t_s"),
                    e.t_s.to_string(),
                    "must be finite".into(),
                ));
            }
            if !crate::LIMBS.contains(&e.limb.as_str()) {
                return Err(bad(
                    format!("events[{i}].limb"),
                    format!("{:?}", e.limb),
                    "unknown limb (use l_hand, r_hand, l_foot or r_foot)".into(),
                ));
            }
            if e.kind == EventKind::Grip && e.hold.is_none() {
                return Err(bad(
                    format!("events[{i}].hold"),
                    "none".into(),
                    "a grip event names the hold".into(),
                ));
            }
        }
        Ok(())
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
