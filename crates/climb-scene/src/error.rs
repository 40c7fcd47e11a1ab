//! The one error type of the scene crate.

use std::path::PathBuf;

/// A scene or trajectory file that cannot be used, with the place at fault.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("cannot read `{}`: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A syntax error, an unknown key, or a value of the wrong type.
    #[error("{}:{line}:{column}: {message}", path.display())]
    Syntax {
        path: PathBuf,
        line: usize,
        column: usize,
        message: String,
    },
    /// A well-formed file with a value that makes no sense; `key` is its dotted path.
    #[error("{}{}: `{key}` = {value}: {message}", path.display(), at.map(|(l, c)| format!(":{l}:{c}")).unwrap_or_default())]
    Invalid {
        path: PathBuf,
        at: Option<(usize, usize)>,
        key: String,
        value: String,
        message: String,
    },
    /// The scene asks the robot for something it cannot do (a start stance out of reach, an
    /// engagement frame the URDF lacks).
    #[error("{}", path.display())]
    Robot {
        path: PathBuf,
        #[source]
        source: Box<climb_robot::RobotError>,
    },
}

impl SceneError {
    pub(crate) fn from_toml(path: &std::path::Path, text: &str, e: &toml::de::Error) -> SceneError {
        let (line, column) = e.span().map(|s| line_col(text, s.start)).unwrap_or((1, 1));
        let message = e.message().trim().to_string();
        // Name the dotted key whose value is at fault, when the error points at a `key = value`.
        let message = match e.span().and_then(|s| dotted_key_at(text, s.start)) {
            Some(key) if !message.contains(&key) => format!("`{key}`: {message}"),
            _ => message,
        };
        SceneError::Syntax {
            path: path.to_path_buf(),
            line,
            column,
            message,
        }
    }
}

/// 1-based line and column of a byte offset.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.chars().rev().take_while(|c| *c != '\n').count() + 1;
    (line, col)
}

/// The dotted key (`planning.equilibrium`) of the `key = value` line holding byte `offset`,
/// prefixed by the nearest table header above it.
pub(crate) fn dotted_key_at(text: &str, offset: usize) -> Option<String> {
    let offset = offset.min(text.len());
    let start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let line = text[start..].lines().next()?.trim();
    let (key, _) = line.split_once('=')?;
    let key = key.trim();
    if key.is_empty() || key.starts_with('[') || key.starts_with('#') {
        return None;
    }
    let table = text[..start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .map(|h| h.trim_matches(|c| c == '[' || c == ']').trim().to_string());
    Some(match table {
        Some(t) if !t.is_empty() => format!("{t}.{key}"),
        _ => key.to_string(),
    })
}
