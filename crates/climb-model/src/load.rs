//! Building a [`Model`] from a URDF file with urdf-rs, with checks that name the place at fault.

use nalgebra::{Isometry3, Matrix3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::error::{
    Location, ModelError, URDF_FILE_MAX_BYTES, URDF_MAX_DEPTH, check_xml_depth, limit_value,
    read_capped,
};
use crate::model::{
    Geometry, Inertial, Joint, JointId, JointKind, Limits, Link, LinkId, Model, Shape,
};

/// Options for loading a URDF.
#[derive(Debug, Clone, Default)]
pub struct LoadOptions {
    /// Extra folders searched for `package://NAME/...`: a folder named NAME, or holding a
    /// `package.xml` that declares NAME, either the root itself or a direct child of it.
    pub package_roots: Vec<PathBuf>,
    /// Do not require mesh files to exist (their paths are still resolved where possible).
    pub allow_missing_meshes: bool,
    /// Accept what many published URDFs contain although it is not physical: a zero mass with
    /// a non-zero inertia (loaded as a massless frame) and inertia matrices with a negative
    /// principal moment (kept as written). Each becomes a warning instead of an error.
    pub lenient_inertials: bool,
}

impl LoadOptions {
    /// Options for looking at third-party URDFs: `ROS_PACKAGE_PATH` roots, lenient inertials.
    pub fn lenient_from_env() -> Self {
        LoadOptions {
            lenient_inertials: true,
            ..LoadOptions::from_env()
        }
    }

    /// Options with the package roots of the `ROS_PACKAGE_PATH` environment variable added.
    pub fn from_env() -> Self {
        let mut o = LoadOptions::default();
        if let Some(p) = std::env::var_os("ROS_PACKAGE_PATH") {
            o.package_roots.extend(std::env::split_paths(&p));
        }
        o
    }
}

impl Model {
    /// Load a URDF file. Mesh paths are resolved against the file's folder and packages.
    pub fn from_urdf_file(
        path: impl AsRef<Path>,
        options: &LoadOptions,
    ) -> Result<Model, ModelError> {
        let path = path.as_ref();
        let text = read_urdf_text(path)?;
        let mut m = Model::from_urdf_str(&text, path, options)?;
        m.source = Some(path.to_path_buf());
        Ok(m)
    }

    /// Load URDF text; `path` names it in errors and anchors relative mesh paths.
    pub fn from_urdf_str(
        text: &str,
        path: &Path,
        options: &LoadOptions,
    ) -> Result<Model, ModelError> {
        // urdf-rs refuses an empty `<texture/>` (no filename), which some exporters write;
        // it carries nothing, so drop it (same line count, so locations stay right).
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        // The XML parsers recurse per element: refuse deep nesting before handing them the text.
        if let Err((line, column)) = check_xml_depth(text, URDF_MAX_DEPTH) {
            return Err(ModelError::Invalid {
                path: path.to_path_buf(),
                location: Some(Location { line, column }),
                message: format!(
                    "elements nest more than {URDF_MAX_DEPTH} deep here (a URDF nests about 6 deep)"
                ),
            });
        }
        let cleaned = text.replace("<texture />", "").replace("<texture/>", "");
        let text = cleaned.as_str();
        let robot = urdf_rs::read_from_string(text).map_err(|e| ModelError::Parse {
            path: path.to_path_buf(),
            message: parse_message(text, &e.to_string()),
        })?;
        Builder {
            text,
            path,
            options,
            warnings: Default::default(),
        }
        .build(robot)
    }
}

/// Read a URDF file: a regular file of at most [`URDF_FILE_MAX_BYTES`], UTF-8.
fn read_urdf_text(path: &Path) -> Result<String, ModelError> {
    let env = "CLIMB_LIMIT_URDF_FILE_BYTES";
    let limit = limit_value(env, URDF_FILE_MAX_BYTES);
    let unreadable = |message: String| ModelError::Unreadable {
        path: path.to_path_buf(),
        message,
    };
    let bytes = read_capped(path, "the URDF", limit, env).map_err(unreadable)?;
    String::from_utf8(bytes).map_err(|e| {
        let good = e.utf8_error().valid_up_to();
        let text = std::str::from_utf8(&e.as_bytes()[..good]).unwrap_or("");
        let l = locate_offset(text, good);
        ModelError::Invalid {
            path: path.to_path_buf(),
            location: Some(l),
            message: format!(
                "the file is not UTF-8 text (invalid byte 0x{:02x})",
                e.as_bytes()[good]
            ),
        }
    })
}

/// Attributes that hold numbers (or lists of numbers) in a URDF, with their element.
const NUMERIC_ATTRS: [&str; 20] = [
    "xyz", "rpy", "size", "radius", "length", "value", "ixx", "ixy", "ixz", "iyy", "iyz", "izz",
    "lower", "upper", "effort", "velocity", "damping", "friction", "scale", "rgba",
];

/// Turn urdf-rs's message into one that names the place, the element and the value when it
/// can: an unknown joint type, an attribute that is not a number, malformed XML, an element
/// where the URDF schema does not allow it.
fn parse_message(text: &str, raw: &str) -> String {
    let raw = raw.trim();
    if raw.contains("unknown variant") {
        // An unknown joint type: find it in the text to report where.
        for t in find_attr_values(text, "type") {
            if !matches!(
                t.1.as_str(),
                "revolute"
                    | "continuous"
                    | "prismatic"
                    | "fixed"
                    | "floating"
                    | "planar"
                    | "spherical"
            ) && raw.contains(&format!("`{}`", t.1))
            {
                return format!(
                    "line {}, column {}: unknown joint type `{}` (expected revolute, continuous, prismatic or fixed)",
                    t.0.line, t.0.column, t.1
                );
            }
        }
    }
    // Malformed XML: xml-rs knows the place.
    use xml_rs::common::Position;
    let mut reader = xml_rs::EventReader::new(text.as_bytes());
    loop {
        match reader.next() {
            Ok(xml_rs::reader::XmlEvent::EndDocument) => break,
            Ok(_) => {}
            Err(e) => {
                let p = e.position();
                return format!(
                    "line {}, column {}: malformed XML: {}",
                    p.row + 1,
                    p.column + 1,
                    short(e.msg())
                );
            }
        }
    }
    // A number attribute that is not a number.
    for attr in NUMERIC_ATTRS {
        for (at, v) in find_attr_values(text, attr) {
            if v.split_whitespace().any(|x| x.parse::<f64>().is_err()) {
                let element = element_at(text, at);
                return format!(
                    "line {}, column {}: `<{element} {attr}=\"{}\">`: `{attr}` must be {}",
                    at.line,
                    at.column,
                    short(&v),
                    if matches!(attr, "xyz" | "rpy" | "size" | "scale" | "rgba") {
                        "numbers separated by spaces"
                    } else {
                        "a number"
                    }
                );
            }
        }
    }
    // serde-xml-rs: "Expected token XmlEvent::EndElement { name, .. }, found StartElement(material, …)"
    if let Some(rest) = raw.split("found StartElement(").nth(1) {
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
            .collect();
        if let Some(at) = text.find(&format!("<{name}")) {
            let l = locate_offset(text, at);
            return format!(
                "line {}, column {}: the element `<{name}>` is not allowed here by the URDF schema (first `<{name}>` of the file; check where it sits)",
                l.line, l.column
            );
        }
    }
    // serde-xml-rs: "Expected token XmlEvent::EndElement { name, .. }, found Characters(…)":
    // text inside an element that holds only elements (or none).
    if let Some(rest) = raw.split("found Characters(").nth(1) {
        let body = rest.strip_suffix(')').unwrap_or(rest);
        let shown = short(&body.trim().escape_debug().to_string());
        return match stray_text_offset(text, body.trim()) {
            Some(at) => {
                let l = locate_offset(text, at);
                format!(
                    "line {}, column {}: text `{shown}` inside `<{}>`, which the URDF schema allows only elements in",
                    l.line,
                    l.column,
                    enclosing_element(text, at)
                )
            }
            None => format!("text `{shown}` where the URDF schema allows only elements"),
        };
    }
    // "Wrong vector element count, expected 3 found 4 for [1 1 1 1]": find the value.
    if let Some(v) = raw.split(" for [").nth(1).and_then(|r| r.strip_suffix(']')) {
        let want: Vec<&str> = v.split_whitespace().collect();
        for attr in NUMERIC_ATTRS {
            if let Some((at, value)) = find_attr_values(text, attr)
                .into_iter()
                .find(|(_, value)| value.split_whitespace().collect::<Vec<_>>() == want)
            {
                let element = element_at(text, at);
                let count = raw
                    .split("expected ")
                    .nth(1)
                    .and_then(|r| r.split(' ').next());
                return format!(
                    "line {}, column {}: `<{element} {attr}=\"{}\">`: `{attr}` must have {} numbers",
                    at.line,
                    at.column,
                    short(&value),
                    count.unwrap_or("3")
                );
            }
        }
    }
    // "unknown variant `plane`, expected one of `box`, …": an unknown geometry element.
    if let Some(name) = raw
        .split("unknown variant `")
        .nth(1)
        .and_then(|r| r.split('`').next())
        && let Some(at) = text.find(&format!("<{name}"))
    {
        let l = locate_offset(text, at);
        let expected = raw.split("expected ").nth(1).unwrap_or("");
        return format!(
            "line {}, column {}: unknown element `<{}>` (expected {})",
            l.line,
            l.column,
            short(name),
            short(expected)
        );
    }
    // "duplicate field `dynamics`": the second such element is the place.
    if let Some(rest) = raw.split("duplicate field `").nth(1) {
        let name = rest.split('`').next().unwrap_or("");
        let tag = format!("<{name}");
        if let Some(second) = text
            .match_indices(&tag)
            .map(|(i, _)| i)
            .filter(|&i| {
                text[i + tag.len()..]
                    .chars()
                    .next()
                    .is_some_and(|c| c.is_whitespace() || c == '>' || c == '/')
            })
            .nth(1)
        {
            let l = locate_offset(text, second);
            return format!(
                "line {}, column {}: a second `<{}>` where only one is allowed",
                l.line,
                l.column,
                short(name)
            );
        }
    }
    if raw.contains("missing field") {
        return format!(
            "{} (an element lacks a required attribute or child)",
            short(raw)
        );
    }
    short(raw)
}

/// The element name whose tag holds the attribute at `at`.
fn element_at(text: &str, at: Location) -> String {
    let offset: usize = text
        .split_inclusive('\n')
        .take(at.line - 1)
        .map(str::len)
        .sum::<usize>()
        + at.column
        - 1;
    let head = &text[..offset.min(text.len())];
    head.rfind('<')
        .map(|p| {
            head[p + 1..]
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
                .collect()
        })
        .unwrap_or_default()
}

/// Byte offset of the first occurrence of `needle` in element content (after a `>`, not
/// inside a tag, an attribute or a comment's start).
fn stray_text_offset(text: &str, needle: &str) -> Option<usize> {
    if needle.is_empty() {
        return None;
    }
    text.match_indices(needle).map(|(i, _)| i).find(|&i| {
        let before = &text[..i];
        match (before.rfind('>'), before.rfind('<')) {
            (Some(gt), Some(lt)) => gt > lt && !before[lt..].starts_with("<!--"),
            (Some(_), None) => true,
            _ => false,
        }
    })
}

/// Name of the innermost element open at byte `at` (a scan of the tags before it).
fn enclosing_element(text: &str, at: usize) -> String {
    let mut open: Vec<String> = Vec::new();
    let before = &text[..at];
    let mut i = 0;
    while let Some(lt) = before[i..].find('<') {
        let start = i + lt;
        let Some(gt) = before[start..].find('>') else {
            break;
        };
        let tag = &before[start + 1..start + gt];
        i = start + gt + 1;
        if tag.starts_with('?') || tag.starts_with('!') || tag.ends_with('/') {
            continue;
        }
        let name: String = tag
            .trim_start_matches('/')
            .chars()
            .take_while(|c| !c.is_whitespace())
            .collect();
        if tag.starts_with('/') {
            if let Some(k) = open.iter().rposition(|n| *n == name) {
                open.truncate(k);
            }
        } else {
            open.push(name);
        }
    }
    open.pop().unwrap_or_else(|| "robot".into())
}

/// A message part shortened to 200 characters.
fn short(s: &str) -> String {
    if s.chars().count() > 200 {
        s.chars().take(160).collect::<String>() + "…"
    } else {
        s.to_string()
    }
}

/// Every `attr="value"` in the text with its location.
fn find_attr_values(text: &str, attr: &str) -> Vec<(Location, String)> {
    let needle = format!("{attr}=\"");
    let mut out = Vec::new();
    let mut start = 0;
    // Lines counted as the search goes (one pass: a fuzzed 0.5 MB file with 10,000 attributes
    // took 5 s when each location was counted from the start).
    let (mut counted, mut line, mut line_start) = (0usize, 1usize, 0usize);
    while let Some(i) = text[start..].find(&needle) {
        let at = start + i;
        for (k, c) in text.as_bytes()[counted..at].iter().enumerate() {
            if *c == b'\n' {
                line += 1;
                line_start = counted + k + 1;
            }
        }
        counted = at;
        let vstart = at + needle.len();
        if let Some(end) = text[vstart..].find('"') {
            let column = text[line_start..at].len() + 1;
            out.push((
                Location { line, column },
                text[vstart..vstart + end].to_string(),
            ));
        }
        start = vstart;
    }
    out
}

fn locate_offset(text: &str, offset: usize) -> Location {
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let column = before.len() - before.rfind('\n').map(|i| i + 1).unwrap_or(0) + 1;
    Location { line, column }
}

struct Builder<'a> {
    text: &'a str,
    path: &'a Path,
    options: &'a LoadOptions,
    warnings: std::cell::RefCell<Vec<String>>,
}

/// Principal moments are compared with this fraction of the largest one (rounding of the
/// printed inertia values; 1e-9 passes every real URDF we tried, e.g. −2e-22 next to 3e-6).
const INERTIA_REL_TOL: f64 = 1e-9;

impl Builder<'_> {
    /// Location of `<tag name="name"` in the text.
    fn locate(&self, tag: &str, name: &str) -> Option<Location> {
        let mut start = 0;
        while let Some(i) = self.text[start..].find(&format!("<{tag}")) {
            let at = start + i;
            let end = self.text[at..]
                .find('>')
                .map(|e| at + e)
                .unwrap_or(self.text.len());
            let head = &self.text[at..end];
            if head.contains(&format!("name=\"{name}\""))
                || head.contains(&format!("name='{name}'"))
            {
                return Some(locate_offset(self.text, at));
            }
            start = at + 1;
        }
        None
    }

    fn invalid(&self, tag: &str, name: &str, message: String) -> ModelError {
        ModelError::Invalid {
            path: self.path.to_path_buf(),
            location: self.locate(tag, name),
            message,
        }
    }

    fn finite(&self, tag: &str, name: &str, what: &str, values: &[f64]) -> Result<(), ModelError> {
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Err(self.invalid(
                tag,
                name,
                format!("{tag} `{name}`: {what} has a non-finite value `{v}`"),
            ));
        }
        Ok(())
    }

    fn pose(
        &self,
        tag: &str,
        name: &str,
        what: &str,
        p: &urdf_rs::Pose,
    ) -> Result<Isometry3<f64>, ModelError> {
        self.finite(tag, name, &format!("{what} xyz"), &p.xyz.0)?;
        self.finite(tag, name, &format!("{what} rpy"), &p.rpy.0)?;
        Ok(pose_to_iso(p))
    }

    fn build(&self, robot: urdf_rs::Robot) -> Result<Model, ModelError> {
        if robot.links.is_empty() {
            return Err(ModelError::Invalid {
                path: self.path.to_path_buf(),
                location: None,
                message: "the robot has no links".into(),
            });
        }
        // Names must be unique.
        let mut link_index: HashMap<&str, usize> = HashMap::new();
        for (i, l) in robot.links.iter().enumerate() {
            if link_index.insert(l.name.as_str(), i).is_some() {
                return Err(self.invalid(
                    "link",
                    &l.name,
                    format!("two links are named `{}`", l.name),
                ));
            }
        }
        let mut joint_names: HashMap<&str, usize> = HashMap::new();
        for (i, j) in robot.joints.iter().enumerate() {
            if joint_names.insert(j.name.as_str(), i).is_some() {
                return Err(self.invalid(
                    "joint",
                    &j.name,
                    format!("two joints are named `{}`", j.name),
                ));
            }
        }
        // Parent and child must exist; each child has one parent.
        let mut parent_of: Vec<Option<usize>> = vec![None; robot.links.len()];
        for (ji, j) in robot.joints.iter().enumerate() {
            let p = *link_index.get(j.parent.link.as_str()).ok_or_else(|| {
                self.invalid(
                    "joint",
                    &j.name,
                    format!(
                        "joint `{}` names an unknown parent link `{}`",
                        j.name, j.parent.link
                    ),
                )
            })?;
            let c = *link_index.get(j.child.link.as_str()).ok_or_else(|| {
                self.invalid(
                    "joint",
                    &j.name,
                    format!(
                        "joint `{}` names an unknown child link `{}`",
                        j.name, j.child.link
                    ),
                )
            })?;
            if p == c {
                return Err(self.invalid(
                    "joint",
                    &j.name,
                    format!(
                        "joint `{}` connects link `{}` to itself",
                        j.name, j.parent.link
                    ),
                ));
            }
            if let Some(other) = parent_of[c] {
                return Err(self.invalid(
                    "joint",
                    &j.name,
                    format!(
                        "link `{}` is the child of two joints, `{}` and `{}` (a URDF must be a tree)",
                        j.child.link, robot.joints[other].name, j.name
                    ),
                ));
            }
            parent_of[c] = Some(ji);
            let _ = p;
        }
        let roots: Vec<usize> = (0..robot.links.len())
            .filter(|&i| parent_of[i].is_none())
            .collect();
        if roots.is_empty() {
            return Err(ModelError::Invalid {
                path: self.path.to_path_buf(),
                location: None,
                message:
                    "the joints form a cycle: every link has a parent, so there is no root link"
                        .into(),
            });
        }
        if roots.len() > 1 {
            let names: Vec<String> = roots
                .iter()
                .map(|&i| format!("`{}`", robot.links[i].name))
                .collect();
            return Err(self.invalid(
                "link",
                &robot.links[roots[1]].name,
                format!(
                    "the URDF has {} root links ({}); it must have exactly one",
                    roots.len(),
                    names.join(", ")
                ),
            ));
        }
        // Breadth-first order from the root; links not reached lie on a cycle.
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
        for (ji, j) in robot.joints.iter().enumerate() {
            children[link_index[j.parent.link.as_str()]].push(ji);
        }
        let mut order = vec![roots[0]];
        let mut k = 0;
        while k < order.len() {
            let l = order[k];
            for &ji in &children[l] {
                order.push(link_index[robot.joints[ji].child.link.as_str()]);
            }
            k += 1;
        }
        if order.len() != robot.links.len() {
            let lost = (0..robot.links.len())
                .find(|i| !order.contains(i))
                .unwrap_or(0);
            return Err(self.invalid(
                "link",
                &robot.links[lost].name,
                format!(
                    "link `{}` lies on a cycle of joints and cannot be reached from the root `{}`",
                    robot.links[lost].name, robot.links[roots[0]].name
                ),
            ));
        }
        let mut new_index = vec![0usize; robot.links.len()];
        for (ni, &oi) in order.iter().enumerate() {
            new_index[oi] = ni;
        }

        let mut links = Vec::with_capacity(order.len());
        for &oi in &order {
            links.push(self.link(&robot.links[oi], &robot.materials)?);
        }
        // Joints in the order of their child links; DOFs in file order.
        let mut joint_order: Vec<usize> = order
            .iter()
            .skip(1)
            .map(|&l| parent_of[l].expect("non-root has a parent"))
            .collect();
        let mut joints = Vec::with_capacity(joint_order.len());
        let mut file_to_new = vec![0usize; robot.joints.len()];
        for (ni, &ji) in joint_order.iter().enumerate() {
            file_to_new[ji] = ni;
        }
        for &ji in &joint_order {
            let j = &robot.joints[ji];
            joints.push(self.joint(
                j,
                LinkId(new_index[link_index[j.parent.link.as_str()]]),
                LinkId(new_index[link_index[j.child.link.as_str()]]),
            )?);
        }
        let mut dof_joints = Vec::new();
        for &nj in &file_to_new {
            if joints[nj].kind.is_movable() {
                joints[nj].dof = Some(dof_joints.len());
                dof_joints.push(JointId(nj));
            }
        }
        for (i, j) in joints.iter().enumerate() {
            links[j.child.0].parent_joint = Some(JointId(i));
            links[j.parent.0].child_joints.push(JointId(i));
        }
        joint_order.clear();
        Ok(Model {
            name: robot.name.clone(),
            links,
            joints,
            dof_joints,
            source: None,
            warnings: self.warnings.take(),
        })
    }

    fn link(&self, l: &urdf_rs::Link, materials: &[urdf_rs::Material]) -> Result<Link, ModelError> {
        let i = &l.inertial;
        let m = i.mass.value;
        let inertia = [
            i.inertia.ixx,
            i.inertia.ixy,
            i.inertia.ixz,
            i.inertia.iyy,
            i.inertia.iyz,
            i.inertia.izz,
        ];
        self.finite("link", &l.name, "mass", &[m])?;
        self.finite("link", &l.name, "inertia", &inertia)?;
        let com = self.pose("link", &l.name, "inertial origin", &i.origin)?;
        let i_local = Matrix3::new(
            inertia[0], inertia[1], inertia[2], inertia[1], inertia[3], inertia[4], inertia[2],
            inertia[4], inertia[5],
        );
        let has_inertia = inertia.iter().any(|v| *v != 0.0);
        let lenient = self.options.lenient_inertials;
        if m == 0.0 && has_inertia && lenient {
            self.warnings.borrow_mut().push(format!(
                "{}: link `{}` has mass 0 with a non-zero inertia; loaded as a massless frame",
                self.path.display(),
                l.name
            ));
        } else if m < 0.0 || (m == 0.0 && has_inertia) {
            return Err(self.invalid(
                "link",
                &l.name,
                format!("link `{}` has a non-positive mass `{m}` kg (omit <inertial> for a massless frame)", l.name),
            ));
        }
        if m > 0.0 {
            // Principal moments must be non-negative (an error) and obey the triangle
            // inequality (a warning: many published URDFs carry placeholder inertias).
            let eig = i_local.symmetric_eigen().eigenvalues;
            let tol = INERTIA_REL_TOL * eig.iter().map(|v| v.abs()).fold(0.0, f64::max);
            let (a, b, c) = (eig[0], eig[1], eig[2]);
            let moments = format!("principal moments {a:.3e}, {b:.3e}, {c:.3e} kg·m²");
            if (a < -tol || b < -tol || c < -tol) && lenient {
                self.warnings.borrow_mut().push(format!(
                    "{}: link `{}`: inertia has a negative principal moment ({moments}); kept as written",
                    self.path.display(),
                    l.name
                ));
            } else if a < -tol || b < -tol || c < -tol {
                return Err(self.invalid(
                    "link",
                    &l.name,
                    format!(
                        "link `{}` has an impossible inertia: {moments}, one is negative",
                        l.name
                    ),
                ));
            }
            if a + b < c - tol || a + c < b - tol || b + c < a - tol {
                self.warnings.borrow_mut().push(format!(
                    "{}: link `{}`: inertia violates the triangle inequality ({moments})",
                    self.path.display(),
                    l.name
                ));
            }
        }
        let rot = com.rotation.to_rotation_matrix();
        let inertia_kg_m2 = rot.matrix() * i_local * rot.matrix().transpose();
        let mut visuals = Vec::new();
        for v in &l.visual {
            // A visual's own colour, else the robot-level material it names.
            let rgba = v.material.as_ref().and_then(|m| {
                m.color.as_ref().map(|c| c.rgba.0).or_else(|| {
                    materials
                        .iter()
                        .find(|g| g.name == m.name)
                        .and_then(|g| g.color.as_ref())
                        .map(|c| c.rgba.0)
                })
            });
            visuals.push(self.geometry(&l.name, &v.origin, &v.geometry, rgba)?);
        }
        let mut collisions = Vec::new();
        for c in &l.collision {
            collisions.push(self.geometry(&l.name, &c.origin, &c.geometry, None)?);
        }
        let massless = m == 0.0;
        Ok(Link {
            name: l.name.clone(),
            inertial: Inertial {
                mass_kg: m,
                com_in_link: Point3::from(com.translation.vector),
                inertia_kg_m2: if massless {
                    Matrix3::zeros()
                } else {
                    inertia_kg_m2
                },
            },
            visuals,
            collisions,
            parent_joint: None,
            child_joints: Vec::new(),
        })
    }

    fn geometry(
        &self,
        link: &str,
        origin: &urdf_rs::Pose,
        g: &urdf_rs::Geometry,
        rgba: Option<[f64; 4]>,
    ) -> Result<Geometry, ModelError> {
        let iso = self.pose("link", link, "geometry origin", origin)?;
        let positive = |what: &str, v: &[f64]| -> Result<(), ModelError> {
            self.finite("link", link, what, v)?;
            if let Some(x) = v.iter().find(|x| **x < 0.0) {
                return Err(self.invalid(
                    "link",
                    link,
                    format!("link `{link}`: {what} must not be negative, got `{x}`"),
                ));
            }
            Ok(())
        };
        let shape = match g {
            urdf_rs::Geometry::Box { size } => {
                positive("box size", &size.0)?;
                Shape::Box {
                    size_m: Vector3::from(size.0),
                }
            }
            urdf_rs::Geometry::Cylinder { radius, length } => {
                positive("cylinder", &[*radius, *length])?;
                Shape::Cylinder {
                    radius_m: *radius,
                    length_m: *length,
                }
            }
            urdf_rs::Geometry::Capsule { radius, length } => {
                positive("capsule", &[*radius, *length])?;
                Shape::Capsule {
                    radius_m: *radius,
                    length_m: *length,
                }
            }
            urdf_rs::Geometry::Sphere { radius } => {
                positive("sphere radius", &[*radius])?;
                Shape::Sphere { radius_m: *radius }
            }
            urdf_rs::Geometry::Mesh { filename, scale } => {
                let scale = scale.as_ref().map(|s| s.0).unwrap_or([1.0; 3]);
                self.finite("link", link, "mesh scale", &scale)?;
                let path = self.resolve_mesh(link, filename)?;
                Shape::Mesh {
                    uri: filename.clone(),
                    path,
                    scale: Vector3::from(scale),
                }
            }
        };
        Ok(Geometry {
            link_from_geometry: iso,
            shape,
            rgba,
        })
    }

    fn resolve_mesh(&self, link: &str, uri: &str) -> Result<PathBuf, ModelError> {
        let candidates = mesh_candidates(uri, self.path, &self.options.package_roots);
        if let Some(found) = candidates.iter().find(|p| p.is_file()) {
            return Ok(found.clone());
        }
        if self.options.allow_missing_meshes {
            self.warnings.borrow_mut().push(format!(
                "{}: mesh `{uri}` of link `{link}` not found (looked for {}); loaded without it",
                self.path.display(),
                candidates
                    .iter()
                    .take(4)
                    .map(|p| format!("`{}`", p.display()))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
            return Ok(candidates
                .into_iter()
                .next()
                .unwrap_or_else(|| PathBuf::from(uri)));
        }
        Err(ModelError::MissingMesh {
            path: self.path.to_path_buf(),
            location: self.locate("link", link),
            link: link.to_string(),
            uri: uri.to_string(),
            looked: candidates,
        })
    }

    fn joint(
        &self,
        j: &urdf_rs::Joint,
        parent: LinkId,
        child: LinkId,
    ) -> Result<Joint, ModelError> {
        let kind = match j.joint_type {
            urdf_rs::JointType::Revolute => JointKind::Revolute,
            urdf_rs::JointType::Continuous => JointKind::Continuous,
            urdf_rs::JointType::Prismatic => JointKind::Prismatic,
            urdf_rs::JointType::Fixed => JointKind::Fixed,
            ref other => {
                return Err(self.invalid(
                    "joint",
                    &j.name,
                    format!("joint `{}` has type `{}`, which this model does not support (use revolute, continuous, prismatic or fixed)", j.name, format!("{other:?}").to_lowercase()),
                ));
            }
        };
        let origin = self.pose("joint", &j.name, "origin", &j.origin)?;
        self.finite("joint", &j.name, "axis", &j.axis.xyz.0)?;
        let axis_v = Vector3::from(j.axis.xyz.0);
        let axis = if kind.is_movable() {
            Unit::try_new(axis_v, 1e-12).ok_or_else(|| {
                self.invalid(
                    "joint",
                    &j.name,
                    format!("joint `{}` has a zero axis", j.name),
                )
            })?
        } else {
            Unit::try_new(axis_v, 1e-12).unwrap_or(Vector3::x_axis())
        };
        let l = &j.limit;
        let (lower, upper) = match kind {
            JointKind::Continuous | JointKind::Fixed => (f64::NEG_INFINITY, f64::INFINITY),
            _ => {
                if l.lower.is_nan() || l.upper.is_nan() {
                    return Err(self.invalid(
                        "joint",
                        &j.name,
                        format!("joint `{}`: limit is not a number", j.name),
                    ));
                }
                if l.lower > l.upper {
                    return Err(self.invalid(
                        "joint",
                        &j.name,
                        format!(
                            "joint `{}`: lower limit `{}` is above upper limit `{}`",
                            j.name, l.lower, l.upper
                        ),
                    ));
                }
                (l.lower, l.upper)
            }
        };
        if l.effort.is_nan() || l.velocity.is_nan() || l.effort < 0.0 || l.velocity < 0.0 {
            return Err(self.invalid(
                "joint",
                &j.name,
                format!(
                    "joint `{}`: effort `{}` and velocity `{}` must be non-negative numbers",
                    j.name, l.effort, l.velocity
                ),
            ));
        }
        let (damping, friction) = j
            .dynamics
            .as_ref()
            .map(|d| (d.damping, d.friction))
            .unwrap_or((0.0, 0.0));
        self.finite("joint", &j.name, "dynamics", &[damping, friction])?;
        Ok(Joint {
            name: j.name.clone(),
            kind,
            parent,
            child,
            parent_from_joint: origin,
            axis,
            limits: Limits {
                lower,
                upper,
                effort: l.effort,
                velocity: l.velocity,
            },
            damping,
            friction,
            dof: None,
        })
    }
}

fn pose_to_iso(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [r, pi, y] = p.rpy.0;
    Isometry3::from_parts(
        Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        UnitQuaternion::from_euler_angles(r, pi, y),
    )
}

/// Where a mesh URI may live, most likely first.
///
/// `package://NAME/rest` is looked for under: an ancestor folder of the URDF named NAME or
/// holding a `package.xml` that declares NAME; then each extra root (the root itself when it is
/// that package, or `root/NAME`, or a direct child declaring NAME). `file://` and plain paths
/// are taken relative to the URDF's folder.
pub fn mesh_candidates(uri: &str, urdf_path: &Path, roots: &[PathBuf]) -> Vec<PathBuf> {
    let urdf_dir = urdf_path
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    if let Some(rest) = uri.strip_prefix("package://") {
        // Some exporters write `package:///name/...`.
        let rest = rest.trim_start_matches('/');
        let (pkg, rel) = rest.split_once('/').unwrap_or((rest, ""));
        let mut out = Vec::new();
        let abs_dir = std::fs::canonicalize(&urdf_dir).unwrap_or(urdf_dir.clone());
        for anc in abs_dir.ancestors() {
            if package_name(anc).as_deref() == Some(pkg)
                || anc.file_name().map(|n| n == pkg).unwrap_or(false)
            {
                out.push(anc.join(rel));
            }
            // A package folder beside the URDF or one of its ancestors (the xarm layout:
            // `<dir>/xarm_description/...` next to `<dir>/xarm.urdf`).
            let beside = anc.join(pkg);
            if beside.is_dir() {
                out.push(beside.join(rel));
            }
        }
        for root in roots {
            if package_name(root).as_deref() == Some(pkg)
                || root.file_name().map(|n| n == pkg).unwrap_or(false)
            {
                out.push(root.join(rel));
            }
            out.push(root.join(pkg).join(rel));
            if let Ok(rd) = std::fs::read_dir(root) {
                let mut kids: Vec<PathBuf> = rd.filter_map(|e| e.ok().map(|e| e.path())).collect();
                kids.sort();
                for k in kids {
                    if package_name(&k).as_deref() == Some(pkg) {
                        out.push(k.join(rel));
                    }
                }
            }
        }
        // Last resort: the URDF's folder and its parent, as many exported description packages
        // expect; and `package://meshes/x.stl` read as a bare path from the URDF's folder
        // (ROS tools do so when no package is named so).
        out.push(urdf_dir.join(rel));
        out.push(urdf_dir.join(pkg).join(rel));
        if let Some(up) = urdf_dir.parent() {
            out.push(up.join(rel));
        }
        out.dedup();
        out
    } else {
        let p = uri.strip_prefix("file://").unwrap_or(uri);
        let p = Path::new(p);
        if p.is_absolute() {
            vec![p.to_path_buf()]
        } else {
            vec![urdf_dir.join(p)]
        }
    }
}

/// The `<name>` declared by `dir/package.xml`, if there is one.
fn package_name(dir: &Path) -> Option<String> {
    let bytes = read_capped(&dir.join("package.xml"), "package.xml", 1 << 20, "").ok()?;
    let text = String::from_utf8(bytes).ok()?;
    let start = text.find("<name>")? + "<name>".len();
    let end = text[start..].find("</name>")? + start;
    Some(text[start..end].trim().to_string())
}
