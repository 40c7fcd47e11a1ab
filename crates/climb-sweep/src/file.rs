//! Sweep files: the TOML description of a study (base scene, parameters and how each varies,
//! draws, seed, outputs), read with serde and validated once, with errors at file:line:column.

use crate::error::{SweepError, line_col};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use toml::Spanned;

/// The parameters a sweep may name besides dotted scene keys, with what each does.
pub const NAMED_PARAMETERS: [(&str, &str); 8] = [
    (
        "hold_noise_mm",
        "σ of Gaussian noise added to every hold's x and y, mm",
    ),
    (
        "belief_error_mm",
        "σ of the Gaussian error, per axis, of where the planner believes every hold is, mm",
    ),
    (
        "kinect_noise_scale",
        "factor on the Kinect's measured depth noise (1: σ 1.6 mm and step 2.8 mm at 1 m)",
    ),
    ("stall_torque_scale", "factor on every servo's stall torque"),
    ("no_load_speed_scale", "factor on the servos' no-load speed"),
    ("kp_scale", "factor on every position gain"),
    ("kd_scale", "factor on every speed gain"),
    ("dt_s", "the physics step, s"),
];

/// A validated sweep. Everything a run's parameters depend on is here, so it is also the
/// manifest written beside the results (`sweep.json`).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Sweep {
    /// The sweep file (not compared when checking that two folders hold the same sweep).
    pub path: PathBuf,
    /// The base scene, resolved against the sweep file's folder.
    pub base_scene: PathBuf,
    /// Runs per point of the listed parameters.
    pub draws: u64,
    /// Seed of every random draw.
    pub seed: u64,
    pub parameters: Vec<Parameter>,
    pub outputs: Outputs,
}

/// One varied parameter.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Parameter {
    /// A name of [`NAMED_PARAMETERS`] or a dotted scene key such as `simulation.grip_break_force_n`.
    pub name: String,
    pub variation: Variation,
}

/// How a parameter varies from run to run.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub enum Variation {
    /// Each listed value in turn (one axis of the grid of points).
    Values(Vec<f64>),
    /// A random draw per run from a normal distribution.
    Normal { mean: f64, std: f64 },
    /// A random draw per run from a uniform distribution on [low, high).
    Uniform { low: f64, high: f64 },
}

impl Variation {
    /// The listed values, for a list or grid; `None` for a distribution.
    pub fn listed(&self) -> Option<&[f64]> {
        match self {
            Variation::Values(v) => Some(v),
            _ => None,
        }
    }
}

/// What each run keeps.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq)]
pub enum Keep {
    /// `summary.json`, `events.jsonl`, `plan.json` and the derived scene only.
    Summary,
    /// Everything `climb run` writes, frames and CoG plot included.
    All,
}

/// `[outputs]`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct Outputs {
    pub keep: Keep,
    /// Runs with an index below this keep everything even when `keep = "summary"`.
    pub keep_first: u64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSweep {
    base_scene: Spanned<String>,
    #[serde(default)]
    draws: Option<Spanned<i64>>,
    #[serde(default)]
    seed: Option<Spanned<i64>>,
    #[serde(default)]
    parameter: Vec<RawParameter>,
    #[serde(default)]
    outputs: Option<RawOutputs>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawParameter {
    name: Spanned<String>,
    #[serde(default)]
    values: Option<Spanned<Vec<f64>>>,
    #[serde(default)]
    grid: Option<Spanned<RawGrid>>,
    #[serde(default)]
    distribution: Option<Spanned<String>>,
    #[serde(default)]
    mean: Option<Spanned<f64>>,
    #[serde(default)]
    std: Option<Spanned<f64>>,
    #[serde(default)]
    low: Option<Spanned<f64>>,
    #[serde(default)]
    high: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGrid {
    from: f64,
    to: f64,
    steps: i64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOutputs {
    #[serde(default)]
    keep: Option<Spanned<String>>,
    #[serde(default)]
    keep_first: Option<Spanned<i64>>,
}

/// Most runs one sweep may define (a guard against a typo such as `draws = 1e9`).
pub const MAX_RUNS: u64 = 100_000_000;

impl Sweep {
    /// Read and validate a sweep file, and the base scene it names.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Sweep, SweepError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| SweepError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        Sweep::from_str_at(&text, path)
    }

    /// Parse and validate sweep text; `path` names it in errors and anchors `base_scene`.
    pub fn from_str_at(text: &str, path: &Path) -> Result<Sweep, SweepError> {
        let raw: RawSweep = toml::from_str(text).map_err(|e| {
            let (line, column) = e.span().map(|s| line_col(text, s.start)).unwrap_or((1, 1));
            SweepError::Syntax(climb_scene::SceneError::Syntax {
                path: path.to_path_buf(),
                line,
                column,
                message: e.message().trim().to_string(),
            })
        })?;
        let r = Reader { text, path };
        let (base, scene_value) = r.base_scene(&raw.base_scene)?;
        let draws = r.whole(&raw.draws, "draws", 1, "must be at least 1")?;
        let seed = r.whole(&raw.seed, "seed", 0, "must be zero or positive")?;
        let mut parameters: Vec<Parameter> = Vec::new();
        for (i, p) in raw.parameter.iter().enumerate() {
            let parameter = r.parameter(i, p, &scene_value, &parameters)?;
            parameters.push(parameter);
        }
        let outputs = match &raw.outputs {
            None => Outputs {
                keep: Keep::Summary,
                keep_first: 0,
            },
            Some(o) => r.outputs(o)?,
        };
        let sweep = Sweep {
            path: path.to_path_buf(),
            base_scene: base,
            draws,
            seed,
            parameters,
            outputs,
        };
        let runs = sweep.points().saturating_mul(draws);
        if runs > MAX_RUNS {
            let span = raw.draws.as_ref().map(|d| d.span()).unwrap_or(0..0);
            return Err(r.bad(
                span,
                "draws",
                draws.to_string(),
                &format!("the sweep would have {runs} runs (at most {MAX_RUNS})"),
            ));
        }
        Ok(sweep)
    }

    /// Number of points of the listed parameters (the product of the list lengths; 1 if none).
    pub fn points(&self) -> u64 {
        self.parameters
            .iter()
            .filter_map(|p| p.variation.listed())
            .fold(1u64, |n, v| n.saturating_mul(v.len() as u64))
    }

    /// Number of runs: every point `draws` times.
    pub fn runs(&self) -> u64 {
        self.points() * self.draws
    }

    /// Whether two sweeps define the same runs (the file's own path aside).
    pub fn same_runs(&self, other: &Sweep) -> bool {
        let mut o = other.clone();
        o.path = self.path.clone();
        *self == o
    }
}

/// Reads the tables of one sweep file's text, with errors at their file:line:column.
struct Reader<'a> {
    text: &'a str,
    path: &'a Path,
}

impl Reader<'_> {
    /// The value at `span` of `key` makes no sense.
    fn bad(
        &self,
        span: std::ops::Range<usize>,
        key: &str,
        value: String,
        message: &str,
    ) -> SweepError {
        let (line, column) = line_col(self.text, span.start);
        SweepError::Invalid {
            path: self.path.to_path_buf(),
            line,
            column,
            key: key.to_string(),
            value,
            message: message.to_string(),
        }
    }

    /// A whole number of at least `default` (the value when the key is absent).
    fn whole(
        &self,
        v: &Option<Spanned<i64>>,
        key: &str,
        default: u64,
        message: &str,
    ) -> Result<u64, SweepError> {
        match v {
            None => Ok(default),
            Some(d) if *d.get_ref() >= default as i64 => Ok(*d.get_ref() as u64),
            Some(d) => Err(self.bad(d.span(), key, d.get_ref().to_string(), message)),
        }
    }

    /// The base scene's path, resolved against the sweep's folder, and the scene written out
    /// in full. It must load: a sweep of a broken scene would fail every run.
    fn base_scene(&self, name: &Spanned<String>) -> Result<(PathBuf, toml::Value), SweepError> {
        let dir = self.path.parent().unwrap_or(Path::new(""));
        let base = dir.join(name.get_ref());
        let bad = |message: &str| {
            let value = format!("\"{}\"", name.get_ref());
            self.bad(name.span(), "base_scene", value, message)
        };
        let base = std::fs::canonicalize(&base)
            .map_err(|e| bad(&format!("cannot open `{}`: {e}", base.display())))?;
        let scene = climb_scene::Scene::from_file(&base)?;
        let scene_value = toml::Value::try_from(&scene)
            .map_err(|e| bad(&format!("the scene cannot be re-written as TOML: {e}")))?;
        Ok((base, scene_value))
    }

    /// `[[parameter]]` number `i`: a new name, one way of varying, and values in range.
    fn parameter(
        &self,
        i: usize,
        p: &RawParameter,
        scene_value: &toml::Value,
        earlier: &[Parameter],
    ) -> Result<Parameter, SweepError> {
        let key = |k: &str| format!("parameter[{i}].{k}");
        let name = p.name.get_ref().clone();
        let bad_name =
            |message: &str| self.bad(p.name.span(), &key("name"), format!("\"{name}\""), message);
        if earlier.iter().any(|q| q.name == name) {
            return Err(bad_name("this parameter is already varied above"));
        }
        let named = NAMED_PARAMETERS.iter().any(|(n, _)| *n == name);
        if !named {
            check_scene_key(scene_value, &name).map_err(|m| {
                let known: Vec<&str> = NAMED_PARAMETERS.iter().map(|(n, _)| *n).collect();
                bad_name(&format!(
                    "{m}; a parameter is one of {} or a dotted scene key holding a number",
                    known.join(", ")
                ))
            })?;
        }
        let given = [
            p.values.is_some(),
            p.grid.is_some(),
            p.distribution.is_some(),
        ];
        if given.iter().filter(|g| **g).count() != 1 {
            return Err(bad_name(
                "give exactly one of `values = [...]`, `grid = {from, to, steps}` or `distribution = \"normal\"|\"uniform\"`",
            ));
        }
        let variation = if let Some(v) = &p.values {
            self.values(i, v)?
        } else if let Some(g) = &p.grid {
            self.grid(i, g)?
        } else if let Some(d) = &p.distribution {
            self.distribution(i, p, d)?
        } else {
            unreachable!("exactly one variation was checked above")
        };
        if variation.listed().is_some() || p.distribution.is_none() {
            for (v, k) in [
                (&p.mean, "mean"),
                (&p.std, "std"),
                (&p.low, "low"),
                (&p.high, "high"),
            ] {
                if let Some(x) = v {
                    let message = "only a `distribution` takes this key";
                    return Err(self.bad(x.span(), &key(k), x.get_ref().to_string(), message));
                }
            }
        }
        self.named_range(i, p, &variation)?;
        Ok(Parameter { name, variation })
    }

    /// `values = [...]`: a non-empty list of finite numbers.
    fn values(&self, i: usize, v: &Spanned<Vec<f64>>) -> Result<Variation, SweepError> {
        if v.get_ref().is_empty() || v.get_ref().iter().any(|x| !x.is_finite()) {
            return Err(self.bad(
                v.span(),
                &format!("parameter[{i}].values"),
                format!("{:?}", v.get_ref()),
                "must be a non-empty list of finite numbers",
            ));
        }
        Ok(Variation::Values(v.get_ref().clone()))
    }

    /// `grid = { from, to, steps }`: `steps` evenly spaced values from `from` to `to`.
    fn grid(&self, i: usize, g: &Spanned<RawGrid>) -> Result<Variation, SweepError> {
        let r = g.get_ref();
        if !(r.from.is_finite() && r.to.is_finite())
            || r.steps < 1
            || (r.steps == 1 && r.from != r.to)
        {
            return Err(self.bad(
                g.span(),
                &format!("parameter[{i}].grid"),
                format!(
                    "{{ from = {}, to = {}, steps = {} }}",
                    r.from, r.to, r.steps
                ),
                "needs finite `from` and `to` and `steps` >= 2 (1 only when from = to)",
            ));
        }
        let n = r.steps as usize;
        Ok(Variation::Values(
            (0..n)
                .map(|k| {
                    if n == 1 {
                        r.from
                    } else {
                        r.from + (r.to - r.from) * k as f64 / (n - 1) as f64
                    }
                })
                .collect(),
        ))
    }

    /// `distribution = "normal"` (with `mean`, `std`) or `"uniform"` (with `low`, `high`).
    fn distribution(
        &self,
        i: usize,
        p: &RawParameter,
        d: &Spanned<String>,
    ) -> Result<Variation, SweepError> {
        let key = |k: &str| format!("parameter[{i}].{k}");
        let finite = |v: &Option<Spanned<f64>>, k: &str| -> Result<f64, SweepError> {
            match v {
                Some(x) if x.get_ref().is_finite() => Ok(*x.get_ref()),
                Some(x) => Err(self.bad(
                    x.span(),
                    &key(k),
                    x.get_ref().to_string(),
                    "must be a finite number",
                )),
                None => Err(self.bad(
                    p.name.span(),
                    &key(k),
                    "(missing)".into(),
                    &format!("this distribution needs `{k}`"),
                )),
            }
        };
        let unused = |v: &Option<Spanned<f64>>, k: &str| -> Result<(), SweepError> {
            match v {
                Some(x) => Err(self.bad(
                    x.span(),
                    &key(k),
                    x.get_ref().to_string(),
                    &format!("not a parameter of the {} distribution", d.get_ref()),
                )),
                None => Ok(()),
            }
        };
        // The value's place, or the parameter's name where the key is absent.
        let span = |v: &Option<Spanned<f64>>| v.as_ref().map_or(p.name.span(), |s| s.span());
        match d.get_ref().as_str() {
            "normal" => {
                unused(&p.low, "low")?;
                unused(&p.high, "high")?;
                let mean = finite(&p.mean, "mean")?;
                let std = finite(&p.std, "std")?;
                if std < 0.0 {
                    return Err(self.bad(
                        span(&p.std),
                        &key("std"),
                        std.to_string(),
                        "must be zero or positive",
                    ));
                }
                Ok(Variation::Normal { mean, std })
            }
            "uniform" => {
                unused(&p.mean, "mean")?;
                unused(&p.std, "std")?;
                let low = finite(&p.low, "low")?;
                let high = finite(&p.high, "high")?;
                if high < low {
                    return Err(self.bad(
                        span(&p.high),
                        &key("high"),
                        high.to_string(),
                        &format!("must not be below `low` = {low}"),
                    ));
                }
                Ok(Variation::Uniform { low, high })
            }
            other => Err(self.bad(
                d.span(),
                &key("distribution"),
                format!("\"{other}\""),
                "must be \"normal\" or \"uniform\"",
            )),
        }
    }

    /// The physical ranges of the named parameters, checked on every value a list can give.
    fn named_range(
        &self,
        i: usize,
        p: &RawParameter,
        variation: &Variation,
    ) -> Result<(), SweepError> {
        let name = p.name.get_ref().as_str();
        let positive = matches!(name, "stall_torque_scale" | "no_load_speed_scale" | "dt_s");
        let nonnegative = matches!(
            name,
            "hold_noise_mm" | "belief_error_mm" | "kinect_noise_scale" | "kp_scale" | "kd_scale"
        );
        let (lo, hi) = match variation {
            Variation::Values(v) => (
                v.iter().copied().fold(f64::INFINITY, f64::min),
                v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            ),
            Variation::Uniform { low, high } => (*low, *high),
            // A normal draw can be anything; the run that gets a bad one fails on its own.
            Variation::Normal { mean, .. } => (*mean, *mean),
        };
        if (positive && lo <= 0.0) || (nonnegative && lo < 0.0) || (name == "dt_s" && hi > 0.1) {
            return Err(self.bad(
                p.name.span(),
                &format!("parameter[{i}].name"),
                format!("\"{name}\" from {lo} to {hi}"),
                if name == "dt_s" {
                    "a step must be positive and at most 0.1 s"
                } else if positive {
                    "must be positive"
                } else {
                    "must be zero or positive"
                },
            ));
        }
        Ok(())
    }

    /// `[outputs]`: what each run keeps.
    fn outputs(&self, o: &RawOutputs) -> Result<Outputs, SweepError> {
        let keep = match &o.keep {
            None => Keep::Summary,
            Some(k) => match k.get_ref().as_str() {
                "summary" => Keep::Summary,
                "all" => Keep::All,
                other => {
                    return Err(self.bad(
                        k.span(),
                        "outputs.keep",
                        format!("\"{other}\""),
                        "must be \"summary\" or \"all\"",
                    ));
                }
            },
        };
        let keep_first = self.whole(
            &o.keep_first,
            "outputs.keep_first",
            0,
            "must be zero or positive",
        )?;
        Ok(Outputs { keep, keep_first })
    }
}

/// Why a dotted key names no number of the scene.
#[derive(Debug, thiserror::Error)]
enum SceneKeyError {
    /// A part of the key's path is not in the scene.
    #[error("the scene has no key `{key}` (at `{part}`)")]
    Missing { key: String, part: String },
    /// The key holds a value of another type (its TOML name).
    #[error("scene key `{key}` holds a {found}, not a number")]
    NotANumber { key: String, found: &'static str },
}

/// Check that `key` (dotted) names a number in the scene as written out in full.
fn check_scene_key(scene: &toml::Value, key: &str) -> Result<(), SceneKeyError> {
    let mut v = scene;
    for part in key.split('.') {
        v = v.get(part).ok_or_else(|| SceneKeyError::Missing {
            key: key.to_string(),
            part: part.to_string(),
        })?;
    }
    match v {
        toml::Value::Float(_) | toml::Value::Integer(_) => Ok(()),
        other => Err(SceneKeyError::NotANumber {
            key: key.to_string(),
            found: other.type_str(),
        }),
    }
}
