//! The one error type of the robot-model crate.

use std::path::PathBuf;

/// Where in a URDF file a problem was found (1-based line and column), when known.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Location {
    pub line: usize,
    pub column: usize,
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}", self.line, self.column)
    }
}

/// Everything that can go wrong while loading a robot model or asking it a question.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The OS text is in the message once (no `source`, so chain printers do not repeat it).
    #[error("cannot read `{}`: {error}", path.display())]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    /// A file that is not a regular file, too large, or not UTF-8 text.
    #[error("cannot read `{}`: {message}", path.display())]
    Unreadable { path: PathBuf, message: String },
    #[error("{}: not a valid URDF: {message}", path.display())]
    Parse { path: PathBuf, message: String },
    #[error("{}: {message}", at(path, location))]
    Invalid {
        path: PathBuf,
        location: Option<Location>,
        message: String,
    },
    #[error("{}: mesh `{uri}` of link `{link}` not found (looked for {})", at(path, location), looked.iter().map(|p| format!("`{}`", p.display())).collect::<Vec<_>>().join(", "))]
    MissingMesh {
        path: PathBuf,
        location: Option<Location>,
        link: String,
        uri: String,
        looked: Vec<PathBuf>,
    },
    #[error("cannot read mesh `{}`: {message}", path.display())]
    Mesh { path: PathBuf, message: String },
    #[error("no link named `{0}` in the model")]
    UnknownLink(String),
    #[error("no joint named `{0}` in the model")]
    UnknownJoint(String),
    #[error("expected {expected} joint positions, got {got}")]
    WrongDof { expected: usize, got: usize },
    #[error("{0}")]
    Kinematics(String),
}

fn at(path: &std::path::Path, l: &Option<Location>) -> String {
    match l {
        Some(l) => format!("{}:{l}", path.display()),
        None => path.display().to_string(),
    }
}

/// Largest URDF file read, bytes (the KHR-3HV's is 30 kB; the largest pybullet_data URDF
/// is a few MB). Raise with the environment variable `CLIMB_LIMIT_URDF_FILE_BYTES`.
pub const URDF_FILE_MAX_BYTES: u64 = 64 << 20;
/// Largest mesh file read, bytes. Raise with `CLIMB_LIMIT_MESH_FILE_BYTES`.
pub const MESH_FILE_MAX_BYTES: u64 = 256 << 20;
/// Deepest XML element nesting accepted in a URDF (real URDFs nest 5–6 deep; the XML
/// parsers recurse, and a 30,000-deep file overflowed the stack).
pub const URDF_MAX_DEPTH: usize = 100;
/// Deepest XML element nesting accepted in a COLLADA mesh (node hierarchies of exported
/// scenes nest a few dozen deep).
pub const COLLADA_MAX_DEPTH: usize = 256;
/// Most triangles a mesh may expand to (COLLADA nodes can instance one geometry many
/// times). Raise with `CLIMB_LIMIT_MESH_TRIANGLES`.
pub const MESH_MAX_TRIANGLES: u64 = 20_000_000;

/// A limit's value: `default`, or the positive number in the environment variable `env`.
pub fn limit_value(env: &str, default: u64) -> u64 {
    std::env::var(env)
        .ok()
        .and_then(|v| v.trim().parse::<f64>().ok())
        .filter(|v| v.is_finite() && *v >= 1.0)
        .map(|v| v as u64)
        .unwrap_or(default)
}

/// Read a whole file that must be a regular file (links followed) of at most `limit` bytes;
/// the error says what is wrong without repeating the OS text.
pub(crate) fn read_capped(
    path: &std::path::Path,
    what: &str,
    limit: u64,
    env: &str,
) -> Result<Vec<u8>, String> {
    use std::io::Read;
    let meta = std::fs::metadata(path).map_err(|e| e.to_string())?;
    if !meta.is_file() {
        let kind = if meta.is_dir() {
            "a folder"
        } else {
            "a device, pipe or socket"
        };
        return Err(format!("not a regular file (it is {kind})"));
    }
    let too_big = |n: u64| {
        format!(
            "{what} of {:.1} MiB is larger than the limit of {:.1} MiB (raise it with the environment variable {env})",
            n as f64 / 1048576.0,
            limit as f64 / 1048576.0
        )
    };
    if meta.len() > limit {
        return Err(too_big(meta.len()));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    std::fs::File::open(path)
        .and_then(|f| f.take(limit + 1).read_to_end(&mut bytes))
        .map_err(|e| e.to_string())?;
    if bytes.len() as u64 > limit {
        return Err(too_big(bytes.len() as u64));
    }
    Ok(bytes)
}

/// The deepest element nesting of XML text, stopping with the place where it first exceeds
/// `max`. Comments, processing instructions, CDATA and declarations are skipped, and quoted
/// attribute values may hold `>`. Runs in one pass without recursion.
pub(crate) fn check_xml_depth(text: &str, max: usize) -> Result<(), (usize, usize)> {
    let b = text.as_bytes();
    let mut depth = 0usize;
    let mut i = 0usize;
    let find = |from: usize, pat: &[u8]| -> usize {
        b[from..]
            .windows(pat.len())
            .position(|w| w == pat)
            .map(|p| from + p + pat.len())
            .unwrap_or(b.len())
    };
    while i < b.len() {
        if b[i] != b'<' {
            i += 1;
            continue;
        }
        let rest = &b[i..];
        if rest.starts_with(b"<!--") {
            i = find(i + 4, b"-->");
        } else if rest.starts_with(b"<![CDATA[") {
            i = find(i + 9, b"]]>");
        } else if rest.starts_with(b"<?") {
            i = find(i + 2, b"?>");
        } else if rest.starts_with(b"<!") {
            i = find(i + 2, b">");
        } else if rest.starts_with(b"</") {
            depth = depth.saturating_sub(1);
            i = find(i + 2, b">");
        } else {
            // An opening tag: find its end outside quotes.
            let start = i;
            let mut j = i + 1;
            let mut quote = 0u8;
            while j < b.len() {
                let c = b[j];
                if quote != 0 {
                    if c == quote {
                        quote = 0;
                    }
                } else if c == b'"' || c == b'\'' {
                    quote = c;
                } else if c == b'>' {
                    break;
                }
                j += 1;
            }
            let self_closing = j > 0 && j < b.len() && b[j - 1] == b'/';
            if !self_closing {
                depth += 1;
                if depth > max {
                    let before = &text[..start];
                    let line = before.matches('\n').count() + 1;
                    let column = before.len() - before.rfind('\n').map(|p| p + 1).unwrap_or(0) + 1;
                    return Err((line, column));
                }
            }
            i = j + 1;
        }
    }
    Ok(())
}
