//! Building a [`Model`] from a URDF file with urdf-rs, with checks that name the place at fault.
//!
//! `messages` turns the parsers' errors into messages that name the place, `builder` checks
//! the parsed robot and builds the model, `packages` finds the files that mesh URIs name.

mod builder;
mod messages;
mod packages;

use std::path::{Path, PathBuf};

use crate::error::{
    Location, ModelError, URDF_FILE_MAX_BYTES, URDF_MAX_DEPTH, check_xml_depth, limit_value,
    read_capped,
};
use crate::model::Model;
use builder::Builder;
use messages::{locate_offset, parse_message};
pub use packages::mesh_candidates;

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
