//! A robot's climbing description: the data beside its URDF that says how it climbs (its
//! limbs, each limb's chain root, engagement frame, reach origin and contact kind, the joints
//! kept still, the preferred postures, where it faces the wall and where its sensors sit).
//! Read from a TOML file (`<urdf stem>.climb.toml` beside the URDF by convention, e.g.
//! `urdf/khr3hv.climb.toml`) and checked against the model; every error names the file, the
//! line and the value.
//!
//! The workspace climbs with four limbs in fixed slots ([`Limb`]): upper left, upper right,
//! lower left, lower right. A description's limbs fill them in that order and name them.

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use climb_model::{LinkId, Model};
use nalgebra::UnitQuaternion;
use serde::Deserialize;
use toml::Spanned;

use crate::{ContactKind, Limb};

/// Limbs a description must have at least (a climber hangs on three while the fourth moves).
pub const MIN_LIMBS: usize = 3;
/// Limbs this workspace climbs with: every per-limb array is `[T; 4]`.
pub const LIMB_SLOTS: usize = 4;

/// A description that cannot be used, with where it says so.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{}: {key}{}: {message}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default(), if value.is_empty() { String::new() } else { format!(" = {value}") })]
pub struct DescriptionError {
    /// The description file (`<built-in>` for one given as text).
    pub path: PathBuf,
    /// 1-based line of the offending value, when known.
    pub line: Option<usize>,
    /// The key, as written (`limbs[2].frame`).
    pub key: String,
    /// The offending value, as written (empty when the key is missing).
    pub value: String,
    pub message: String,
}

/// One limb of a description (SI, names as in the URDF).
#[derive(Debug, Clone, PartialEq)]
pub struct LimbSpec {
    /// The limb's name in the robot's own terms (`l_hand`, `lf`, …).
    pub name: String,
    /// The link the limb's kinematic chain hangs from.
    pub root: String,
    /// The fixed link whose origin engages a hold.
    pub frame: String,
    /// The link whose origin centres the limb's reach disc (§6.4).
    pub reach_origin: String,
    /// How the limb holds.
    pub contact: ContactKind,
}

/// Where the stance solver seeds the root, m: off the wall face, above the mean lower-limb
/// hold, below the mean upper-limb hold (when no lower limb holds).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StanceSeed {
    pub wall_distance_m: f64,
    pub above_lower_m: f64,
    pub below_upper_m: f64,
}

/// The contact planner's robot-scale settings (the `[planning]` table), m. Each defaults to
/// the KHR-3HV's value, set on its walls (docs/robot.md says what each does).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlanningScale {
    /// The start stance's lower limbs stand level this far apart sideways, (least, most).
    pub lower_spacing_m: [f64; 2],
    /// Of the level lower-limb pairs, those nearest this spacing are tried first.
    pub lower_spacing_preferred_m: f64,
    /// The lower upper-limb hold is at least this far above the higher lower-limb hold.
    pub upper_lower_span_m: f64,
    /// The span of the search's second pass, run when none keeps the first.
    pub relaxed_upper_lower_span_m: f64,
    /// The stance solver's base seeds: distances off the holds' plane, tried nearest first.
    pub base_distances_m: Vec<f64>,
    /// ... and offsets up the face from where the hang posture puts the root, in order.
    pub base_rises_m: Vec<f64>,
    /// ... and offsets sideways from the holds' centroid, in order.
    pub base_sides_m: Vec<f64>,
    /// The longest single-limb move the search considers.
    pub max_move_m: f64,
    /// Height the goal limb gains per limb move on average: the search heuristic's unit.
    pub climb_per_move_m: f64,
    /// A limb being unloaded for its release keeps its position Jacobian's smallest singular
    /// value at least this, m/rad (a nearly stretched limb sets the other grips chattering).
    pub min_limb_sigma_m: f64,
}

impl Default for PlanningScale {
    fn default() -> Self {
        PlanningScale {
            lower_spacing_m: [0.03, 0.16],
            lower_spacing_preferred_m: 0.07,
            upper_lower_span_m: 0.25,
            relaxed_upper_lower_span_m: 0.21,
            base_distances_m: vec![0.04, 0.05, 0.06, 0.075, 0.09],
            base_rises_m: vec![0.0, -0.02, 0.02, -0.04, 0.04],
            base_sides_m: vec![0.0, -0.025, 0.025],
            max_move_m: 0.2,
            climb_per_move_m: 0.035,
            min_limb_sigma_m: 0.014,
        }
    }
}

impl PlanningScale {
    /// The first value out of its range, as (key, value, why).
    fn invalid(&self) -> Option<(&'static str, String, &'static str)> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        let [lo, hi] = self.lower_spacing_m;
        if !(pos(lo) && pos(hi) && lo <= hi) {
            return Some((
                "lower_spacing_m",
                format!("{:?}", self.lower_spacing_m),
                "two positive distances, least first",
            ));
        }
        let scalars = [
            ("lower_spacing_preferred_m", self.lower_spacing_preferred_m),
            ("upper_lower_span_m", self.upper_lower_span_m),
            (
                "relaxed_upper_lower_span_m",
                self.relaxed_upper_lower_span_m,
            ),
            ("max_move_m", self.max_move_m),
            ("climb_per_move_m", self.climb_per_move_m),
            ("min_limb_sigma_m", self.min_limb_sigma_m),
        ];
        for (k, v) in scalars {
            if !pos(v) {
                return Some((k, format!("{v}"), "must be positive"));
            }
        }
        if self.relaxed_upper_lower_span_m > self.upper_lower_span_m {
            return Some((
                "relaxed_upper_lower_span_m",
                format!("{}", self.relaxed_upper_lower_span_m),
                "must not exceed upper_lower_span_m",
            ));
        }
        let lists = [
            ("base_distances_m", &self.base_distances_m, true),
            ("base_rises_m", &self.base_rises_m, false),
            ("base_sides_m", &self.base_sides_m, false),
        ];
        for (k, v, positive) in lists {
            if v.is_empty() || v.iter().any(|&x| !x.is_finite() || (positive && x <= 0.0)) {
                return Some((
                    k,
                    format!("{v:?}"),
                    "a non-empty list of finite distances (positive for base_distances_m)",
                ));
            }
        }
        None
    }
}

/// The robot's servos (the `[servos]` table): the figures a scene's `[servos]` takes when it
/// does not set them itself (a scene without them simulates the robot's own actuators).
/// Unset here, the scene's defaults (the KHR-3HV's KRS-2552HV) stand.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ServoDefaults {
    /// The actuator's name and source, for the reader.
    pub actuator: Option<String>,
    pub stall_torque_nm: Option<f64>,
    pub no_load_speed_rad_s: Option<f64>,
    pub kp_nm_per_rad: Option<f64>,
    pub kd_nm_s_per_rad: Option<f64>,
    pub armature_kg_m2: Option<f64>,
}

impl ServoDefaults {
    /// The figures it sets, by their `[servos]` key.
    pub fn values(&self) -> Vec<(&'static str, f64)> {
        [
            ("stall_torque_nm", self.stall_torque_nm),
            ("no_load_speed_rad_s", self.no_load_speed_rad_s),
            ("kp_nm_per_rad", self.kp_nm_per_rad),
            ("kd_nm_s_per_rad", self.kd_nm_s_per_rad),
            ("armature_kg_m2", self.armature_kg_m2),
        ]
        .into_iter()
        .filter_map(|(k, v)| v.map(|v| (k, v)))
        .collect()
    }
}

/// A robot's climbing description, parsed; [`Description::check`] ties it to a model. Two
/// descriptions are equal when they say the same, wherever they were read from.
#[derive(Debug, Clone)]
pub struct Description {
    /// The file it came from.
    pub path: PathBuf,
    /// The URDF robot name it is written for, when it says.
    pub robot: Option<String>,
    /// The four limbs in slot order ([`Limb::ALL`]).
    pub limbs: [LimbSpec; LIMB_SLOTS],
    /// Limbs that end a climb asking for the goal limb on a top-row hold.
    pub goal_limbs: Vec<Limb>,
    /// Joints the stance solver keeps still, by name.
    pub locked_joints: Vec<String>,
    /// The root's orientation facing the wall (world +Y), upright.
    pub facing_wall: UnitQuaternion<f64>,
    pub imu_link: String,
    pub camera_link: String,
    pub stance_seed: StanceSeed,
    /// The contact planner's robot-scale settings.
    pub planning: PlanningScale,
    /// The robot's servos, where the description says.
    pub servos: ServoDefaults,
    /// The hang posture, rad by joint name.
    pub hang_posture: Vec<(String, f64)>,
    /// The local planner's reach posture, rad by joint name.
    pub reach_posture: Vec<(String, f64)>,
    /// Where each checked value sits in the file: key → (line, value as shown in errors).
    places: BTreeMap<String, (usize, String)>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLimb {
    name: Spanned<String>,
    root: Spanned<String>,
    frame: Spanned<String>,
    reach_origin: Spanned<String>,
    contact: Spanned<ContactKind>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Raw {
    robot: Option<String>,
    goal_limbs: Spanned<Vec<Spanned<String>>>,
    #[serde(default)]
    locked_joints: Vec<Spanned<String>>,
    facing_wall_rpy_deg: [f64; 3],
    imu_link: Spanned<String>,
    camera_link: Spanned<String>,
    stance_seed: StanceSeed,
    #[serde(default)]
    planning: Option<Spanned<PlanningScale>>,
    #[serde(default)]
    servos: Option<Spanned<ServoDefaults>>,
    limbs: Spanned<Vec<RawLimb>>,
    #[serde(default)]
    hang_posture_rad: BTreeMap<Spanned<String>, f64>,
    #[serde(default)]
    reach_posture_deg: BTreeMap<Spanned<String>, f64>,
}

impl PartialEq for Description {
    fn eq(&self, o: &Description) -> bool {
        self.robot == o.robot
            && self.limbs == o.limbs
            && self.goal_limbs == o.goal_limbs
            && self.locked_joints == o.locked_joints
            && self.facing_wall == o.facing_wall
            && self.imu_link == o.imu_link
            && self.camera_link == o.camera_link
            && self.stance_seed == o.stance_seed
            && self.planning == o.planning
            && self.servos == o.servos
            && self.hang_posture == o.hang_posture
            && self.reach_posture == o.reach_posture
    }
}

/// 1-based line of a byte offset.
fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// A description's text being read: where it came from, and the place (line, value as
/// written) of every value read so far, for errors found later ([`Description::check`]).
struct Reading<'a> {
    path: &'a Path,
    text: &'a str,
    places: BTreeMap<String, (usize, String)>,
}

impl Reading<'_> {
    /// An error at `line` about `key` = `value`.
    fn err(
        &self,
        line: Option<usize>,
        key: &str,
        value: String,
        message: String,
    ) -> DescriptionError {
        DescriptionError {
            path: self.path.to_path_buf(),
            line,
            key: key.to_string(),
            value,
            message,
        }
    }

    /// The line of a value read.
    fn line<T>(&self, s: &Spanned<T>) -> Option<usize> {
        Some(line_of(self.text, s.span().start))
    }

    /// Keep the place of the text value `s` under `key`.
    fn place(&mut self, key: String, s: &Spanned<String>) {
        let at = line_of(self.text, s.span().start);
        self.places.insert(key, (at, format!("{:?}", s.get_ref())));
    }

    /// `[[limbs]]`: four, named apart, each name usable in files.
    fn limbs(
        &mut self,
        raw: Spanned<Vec<RawLimb>>,
    ) -> Result<[LimbSpec; LIMB_SLOTS], DescriptionError> {
        let n = raw.get_ref().len();
        if n != LIMB_SLOTS {
            let why = if n < MIN_LIMBS {
                format!(
                    "a climber needs at least {MIN_LIMBS} limbs (it hangs on three while one moves)"
                )
            } else {
                format!(
                    "this workbench climbs with {LIMB_SLOTS} limbs (upper left, upper right, lower left, lower right); more or fewer is not supported yet"
                )
            };
            return Err(self.err(self.line(&raw), "limbs", format!("{n} limbs"), why));
        }
        let mut limbs = Vec::new();
        for (i, l) in raw.into_inner().into_iter().enumerate() {
            let k = |f: &str| format!("limbs[{i}].{f}");
            let same = limbs
                .iter()
                .position(|o: &LimbSpec| o.name == *l.name.get_ref())
                .map(|j| format!("limbs[{j}] has the same name"));
            if let Some(why) = same.or_else(|| name_problem(l.name.get_ref(), i)) {
                let value = format!("{:?}", l.name.get_ref());
                return Err(self.err(self.line(&l.name), &k("name"), value, why));
            }
            self.place(k("name"), &l.name);
            self.place(k("root"), &l.root);
            self.place(k("frame"), &l.frame);
            self.place(k("reach_origin"), &l.reach_origin);
            limbs.push(LimbSpec {
                name: l.name.into_inner(),
                root: l.root.into_inner(),
                frame: l.frame.into_inner(),
                reach_origin: l.reach_origin.into_inner(),
                contact: l.contact.into_inner(),
            });
        }
        Ok(limbs.try_into().expect("four limbs checked above"))
    }

    /// `goal_limbs`: at least one, each a limb's name.
    fn goal_limbs(
        &self,
        raw: &Spanned<Vec<Spanned<String>>>,
        limbs: &[LimbSpec; LIMB_SLOTS],
    ) -> Result<Vec<Limb>, DescriptionError> {
        let mut goal_limbs = Vec::new();
        for g in raw.get_ref() {
            let Some(i) = limbs.iter().position(|l| l.name == *g.get_ref()) else {
                let names: Vec<&str> = limbs.iter().map(|l| l.name.as_str()).collect();
                return Err(self.err(
                    self.line(g),
                    "goal_limbs",
                    format!("{:?}", g.get_ref()),
                    format!("no limb has this name (limbs: {})", names.join(", ")),
                ));
            };
            goal_limbs.push(Limb::ALL[i]);
        }
        if goal_limbs.is_empty() {
            return Err(self.err(
                self.line(raw),
                "goal_limbs",
                "[]".into(),
                "name at least one limb".into(),
            ));
        }
        Ok(goal_limbs)
    }

    /// A posture table (joint → angle) in radians, its places kept under `section`.
    fn posture(
        &mut self,
        table: BTreeMap<Spanned<String>, f64>,
        section: &str,
        degrees: bool,
    ) -> Vec<(String, f64)> {
        table
            .into_iter()
            .map(|(name, v)| {
                self.places.insert(
                    format!("{section}.{}", name.get_ref()),
                    (line_of(self.text, name.span().start), format!("{v}")),
                );
                let v = if degrees { v.to_radians() } else { v };
                (name.into_inner(), v)
            })
            .collect()
    }

    /// `[planning]`, checked ([`PlanningScale::invalid`]); the KHR-3HV's scale without one.
    fn planning(
        &self,
        raw: Option<Spanned<PlanningScale>>,
    ) -> Result<PlanningScale, DescriptionError> {
        let Some(sp) = raw else {
            return Ok(PlanningScale::default());
        };
        let line = self.line(&sp);
        let sp = sp.into_inner();
        if let Some((key, value, why)) = sp.invalid() {
            return Err(self.err(line, &format!("planning.{key}"), value, why.to_string()));
        }
        Ok(sp)
    }

    /// `[servos]`: finite and positive (armature and damping gain may be zero); the KHR-3HV's
    /// servo without one.
    fn servos(
        &self,
        raw: Option<Spanned<ServoDefaults>>,
    ) -> Result<ServoDefaults, DescriptionError> {
        let Some(sv) = raw else {
            return Ok(ServoDefaults::default());
        };
        let line = self.line(&sv);
        let sv = sv.into_inner();
        let may_be_zero = |k: &str| k == "armature_kg_m2" || k == "kd_nm_s_per_rad";
        let bad = sv
            .values()
            .into_iter()
            .find(|&(k, v)| !v.is_finite() || v < 0.0 || (v == 0.0 && !may_be_zero(k)));
        if let Some((k, v)) = bad {
            let why = "must be a finite positive number".to_string();
            return Err(self.err(line, &format!("servos.{k}"), format!("{v}"), why));
        }
        Ok(sv)
    }
}

/// Why a limb's name cannot be the name of slot `slot`'s limb, if it cannot: files use it as
/// a column prefix and a JSON key, and read a slot's name (`l_hand`, …) as that slot's.
fn name_problem(name: &str, slot: usize) -> Option<String> {
    if name.is_empty()
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        return Some(
            "a limb's name is made of letters, digits, `_` and `-` (files use it as a column prefix)"
                .into(),
        );
    }
    match Limb::from_name(name) {
        Some(l) if l.index() != slot => Some(format!(
            "`{name}` is the name of slot {} in every robot's files; this limb fills slot {} ({}): name it otherwise",
            l.index(),
            slot,
            Limb::ALL[slot].name()
        )),
        _ => None,
    }
}

impl Description {
    /// Read and parse a description file (not yet checked against a model).
    pub fn from_file(path: &Path) -> Result<Description, DescriptionError> {
        let text = std::fs::read_to_string(path).map_err(|e| DescriptionError {
            path: path.to_path_buf(),
            line: None,
            key: "file".into(),
            value: String::new(),
            message: format!("cannot read the climbing description: {e}"),
        })?;
        Description::parse(path, &text)
    }

    /// The description beside a URDF by convention: `<dir>/<stem>.climb.toml`.
    pub fn path_for_urdf(urdf: &Path) -> PathBuf {
        let stem = urdf.file_stem().map(|s| s.to_string_lossy().into_owned());
        urdf.with_file_name(format!("{}.climb.toml", stem.unwrap_or_default()))
    }

    /// Parse description text; `path` names it in errors.
    pub fn parse(path: &Path, text: &str) -> Result<Description, DescriptionError> {
        let mut r = Reading {
            path,
            text,
            places: BTreeMap::new(),
        };
        let raw: Raw = toml::from_str(text).map_err(|e| {
            r.err(
                e.span().map(|s| line_of(text, s.start)),
                "toml",
                String::new(),
                e.message().to_string(),
            )
        })?;
        let limbs = r.limbs(raw.limbs)?;
        let goal_limbs = r.goal_limbs(&raw.goal_limbs, &limbs)?;
        for (i, j) in raw.locked_joints.iter().enumerate() {
            r.place(format!("locked_joints[{i}]"), j);
        }
        r.place("imu_link".into(), &raw.imu_link);
        r.place("camera_link".into(), &raw.camera_link);
        let hang_posture = r.posture(raw.hang_posture_rad, "hang_posture_rad", false);
        let reach_posture = r.posture(raw.reach_posture_deg, "reach_posture_deg", true);
        let planning = r.planning(raw.planning)?;
        let servos = r.servos(raw.servos)?;
        let [roll, pitch, yaw] = raw.facing_wall_rpy_deg;
        Ok(Description {
            path: path.to_path_buf(),
            robot: raw.robot,
            limbs,
            goal_limbs,
            locked_joints: raw
                .locked_joints
                .into_iter()
                .map(|j| j.into_inner())
                .collect(),
            facing_wall: UnitQuaternion::from_euler_angles(
                roll.to_radians(),
                pitch.to_radians(),
                yaw.to_radians(),
            ),
            imu_link: raw.imu_link.into_inner(),
            camera_link: raw.camera_link.into_inner(),
            stance_seed: raw.stance_seed,
            planning,
            servos,
            hang_posture,
            reach_posture,
            places: r.places,
        })
    }

    /// An error about `key` at its place in the file.
    fn error(&self, key: &str, message: String) -> DescriptionError {
        let (line, value) = self
            .places
            .get(key)
            .map(|(l, v)| (Some(*l), v.clone()))
            .unwrap_or((None, String::new()));
        DescriptionError {
            path: self.path.clone(),
            line,
            key: key.to_string(),
            value,
            message,
        }
    }

    /// Check the description against a model: every link and joint it names exists, each
    /// limb's root is an ancestor of its frame, no two limbs share a joint, locked joints
    /// move, and the robot name matches when given.
    pub fn check(&self, model: &Model) -> Result<(), DescriptionError> {
        if let Some(name) = &self.robot
            && *name != model.name
        {
            return Err(DescriptionError {
                path: self.path.clone(),
                line: Some(1),
                key: "robot".into(),
                value: format!("{name:?}"),
                message: format!("the URDF's robot is `{}`", model.name),
            });
        }
        let link = |key: String, name: &str| -> Result<LinkId, DescriptionError> {
            model.link_id(name).map_err(|_| {
                self.error(
                    &key,
                    format!("the robot `{}` has no link of this name", model.name),
                )
            })
        };
        let mut chains: Vec<Vec<usize>> = Vec::new();
        for (i, l) in self.limbs.iter().enumerate() {
            let k = |f: &str| format!("limbs[{i}].{f}");
            let frame = link(k("frame"), &l.frame)?;
            let root = link(k("root"), &l.root)?;
            link(k("reach_origin"), &l.reach_origin)?;
            if !model.is_ancestor(root, frame) {
                return Err(self.error(
                    &k("root"),
                    format!("is not an ancestor of the limb's frame `{}`", l.frame),
                ));
            }
            let above: Vec<_> = model.chain_to(root);
            let dofs: Vec<usize> = model
                .chain_to(frame)
                .into_iter()
                .filter(|j| !above.contains(j))
                .filter_map(|j| model.joint(j).dof)
                .collect();
            if dofs.is_empty() {
                return Err(self.error(
                    &k("frame"),
                    format!("no movable joint lies between `{}` and this frame", l.root),
                ));
            }
            if let Some((o, d)) = chains
                .iter()
                .enumerate()
                .find_map(|(o, c)| c.iter().find(|d| dofs.contains(d)).map(|d| (o, *d)))
            {
                return Err(self.error(
                    &k("frame"),
                    format!(
                        "shares the joint `{}` with limbs[{o}] (`{}`): limbs need their own joints",
                        model.dof_names()[d],
                        self.limbs[o].name
                    ),
                ));
            }
            chains.push(dofs);
        }
        link("imu_link".into(), &self.imu_link)?;
        link("camera_link".into(), &self.camera_link)?;
        for (i, j) in self.locked_joints.iter().enumerate() {
            if model.dof_index(j).is_err() {
                return Err(self.error(
                    &format!("locked_joints[{i}]"),
                    format!(
                        "the robot `{}` has no movable joint of this name",
                        model.name
                    ),
                ));
            }
        }
        for (section, table) in [
            ("hang_posture_rad", &self.hang_posture),
            ("reach_posture_deg", &self.reach_posture),
        ] {
            for (j, _) in table {
                if model.dof_index(j).is_err() {
                    return Err(self.error(
                        &format!("{section}.{j}"),
                        format!(
                            "the robot `{}` has no movable joint of this name",
                            model.name
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The spec of a limb slot.
    pub fn limb(&self, limb: Limb) -> &LimbSpec {
        &self.limbs[limb.index()]
    }

    /// The slot of a limb by the robot's name for it, or by its slot name (`l_hand`, …).
    pub fn limb_named(&self, name: &str) -> Option<Limb> {
        self.limb_names().limb(name)
    }

    /// The robot's names for its limbs, by slot: those its files use (see
    /// [`LimbNames::scope`](crate::LimbNames::scope)).
    pub fn limb_names(&self) -> crate::LimbNames {
        crate::LimbNames::new(std::array::from_fn(|i| self.limbs[i].name.clone()))
    }

    /// A posture table as a joint vector of `model` (joints not listed at 0).
    fn posture_q(model: &Model, table: &[(String, f64)]) -> Vec<f64> {
        let mut q = model.zero_q();
        for (name, v) in table {
            if let Ok(d) = model.dof_index(name) {
                q[d] = *v;
            }
        }
        q
    }

    /// The hang posture as a joint vector of `model`.
    pub fn hang_q(&self, model: &Model) -> Vec<f64> {
        Description::posture_q(model, &self.hang_posture)
    }

    /// The reach posture as a joint vector of `model`.
    pub fn reach_q(&self, model: &Model) -> Vec<f64> {
        Description::posture_q(model, &self.reach_posture)
    }
}

impl fmt::Display for LimbSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name)
    }
}
