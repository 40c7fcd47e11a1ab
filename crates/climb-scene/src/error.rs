//! The one error type of the scene crate, and the helpers that make its messages readable:
//! long values shortened, numbers written as a person writes them, no Rust type names.

use std::io::Read;
use std::path::{Path, PathBuf};

/// A scene or trajectory file that cannot be used, with the place at fault.
///
/// Each message carries the OS or parser text once: no variant has an error `source`, so a
/// chain printer (`anyhow`'s `{:#}`) does not repeat it.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("cannot read `{}`: {error}", path.display())]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    /// The path names something other than a regular file (a folder, device or pipe).
    #[error("cannot read `{}`: not a regular file (it is {kind})", path.display())]
    NotAFile { path: PathBuf, kind: &'static str },
    /// The file is larger than the cap for its kind.
    #[error("cannot read `{}`: {} is larger than the {} limit for {what} ({limit_name}; raise it with the environment variable {env})", path.display(), bytes_text(*bytes), bytes_text(*limit), env = crate::limits::env_name(limit_name))]
    TooLarge {
        path: PathBuf,
        what: &'static str,
        bytes: u64,
        limit: u64,
        limit_name: &'static str,
    },
    /// The file is not UTF-8 text.
    #[error("{}:{line}:{column}: the file is not UTF-8 text (invalid byte 0x{byte:02x})", path.display())]
    Encoding {
        path: PathBuf,
        line: usize,
        column: usize,
        byte: u8,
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
    #[error("{}{}: `{}` = {}: {message}", path.display(), at.map(|(l, c)| format!(":{l}:{c}")).unwrap_or_default(), shorten(key), shorten(value))]
    Invalid {
        path: PathBuf,
        at: Option<(usize, usize)>,
        key: String,
        value: String,
        message: String,
    },
    /// A depth image that cannot be decoded or has the wrong format.
    #[error("`{}`: {message}", path.display())]
    Image { path: PathBuf, message: String },
    /// The robot's climbing description cannot be read or parsed.
    #[error(transparent)]
    Description(Box<climb_robot::DescriptionError>),
    /// The scene asks the robot for something it cannot do (a start stance out of reach, an
    /// engagement frame the URDF lacks).
    #[error("{}", path.display())]
    Robot {
        path: PathBuf,
        #[source]
        source: Box<climb_robot::RobotError>,
    },
}

/// Values longer than this many characters are shortened in messages (the issue: a
/// 100,000-character key echoed in full).
pub const MESSAGE_VALUE_MAX_CHARS: usize = 60;
/// How many characters of a shortened value are kept.
pub const MESSAGE_VALUE_KEEP_CHARS: usize = 40;

/// `s` itself, or its first [`MESSAGE_VALUE_KEEP_CHARS`] characters and "…" when it is longer
/// than [`MESSAGE_VALUE_MAX_CHARS`].
pub fn shorten(s: &str) -> String {
    if s.chars().count() > MESSAGE_VALUE_MAX_CHARS {
        let head: String = s.chars().take(MESSAGE_VALUE_KEEP_CHARS).collect();
        format!("{head}…")
    } else {
        s.to_string()
    }
}

/// A number as a person writes it: `0.001`, `910`, `1e6`, `1e308`, `1e-9`, `nan`, `inf`.
pub fn num(v: f64) -> String {
    if v.is_nan() {
        "nan".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf".into() } else { "-inf".into() }
    } else if v != 0.0 && (v.abs() >= 1e6 || v.abs() < 1e-4) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

fn bytes_text(b: u64) -> String {
    const MIB: u64 = 1 << 20;
    if b >= MIB {
        format!("{:.1} MiB", b as f64 / MIB as f64)
    } else {
        format!("{b} bytes")
    }
}

/// Read a text file: a regular file (following links) of at most `limit`'s bytes (one of
/// [`crate::limits`]' byte caps, raised through its environment variable), UTF-8, a leading
/// byte-order mark dropped.
pub fn read_text_file(
    path: &Path,
    what: &'static str,
    limit: (&'static str, f64),
) -> Result<String, SceneError> {
    text_from_bytes(read_file_bytes(path, what, limit)?, path)
}

/// Read a file's bytes: a regular file (following links) of at most `limit` bytes (checked
/// before and while reading, so a growing file or a device cannot exhaust memory).
/// `limit_name` names the limit in the error.
pub fn read_file_bytes(
    path: &Path,
    what: &'static str,
    limit: (&'static str, f64),
) -> Result<Vec<u8>, SceneError> {
    let (limit_name, limit) = (limit.0, crate::limits::value(limit) as u64);
    let io = |error| SceneError::Io {
        path: path.to_path_buf(),
        error,
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    if !meta.is_file() {
        return Err(SceneError::NotAFile {
            path: path.to_path_buf(),
            kind: file_kind(&meta),
        });
    }
    let too_large = |bytes| SceneError::TooLarge {
        path: path.to_path_buf(),
        what,
        bytes,
        limit,
        limit_name,
    };
    if meta.len() > limit {
        return Err(too_large(meta.len()));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    std::fs::File::open(path)
        .map_err(io)?
        .take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > limit {
        return Err(too_large(bytes.len() as u64));
    }
    Ok(bytes)
}

/// UTF-8 text from bytes, a leading byte-order mark dropped; the error gives the position of
/// the first bad byte.
pub fn text_from_bytes(mut bytes: Vec<u8>, path: &Path) -> Result<String, SceneError> {
    if bytes.starts_with(b"\xEF\xBB\xBF") {
        bytes.drain(..3);
    }
    String::from_utf8(bytes).map_err(|e| {
        let good = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        let text = std::str::from_utf8(&bytes[..good]).unwrap_or("");
        let (line, column) = line_col(text, good);
        SceneError::Encoding {
            path: path.to_path_buf(),
            line,
            column,
            byte: bytes[good],
        }
    })
}

fn file_kind(meta: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_dir() {
        "a folder"
    } else if t.is_char_device() || t.is_block_device() {
        "a device"
    } else if t.is_fifo() {
        "a pipe"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a file"
    }
}

/// Allowed values of the scene's enum keys, by the key's last name.
const ENUM_VALUES: [(&str, &str); 8] = [
    ("motion", "\"paper\" or \"whole_body\""),
    ("holds_from", "\"scene\" or \"kinect\""),
    ("numbering", "\"distance\" or \"file\""),
    ("self_collision", "\"none\" or \"non_adjacent\""),
    ("servo_integration", "\"backward_euler\" or \"trapezoidal\""),
    ("interpolation", "\"linear\" or \"cubic\""),
    ("planner", "\"contact\" or \"rhsa\""),
    ("equilibrium", "\"paper\" or \"spatial\""),
];

impl SceneError {
    /// The robot cannot do what the scene at `path` asks of it (e.g. the
    /// [`climb_robot::solve_start`] of a [`World::start_request`](crate::World::start_request)).
    pub fn robot(path: &Path, source: climb_robot::RobotError) -> SceneError {
        SceneError::Robot {
            path: path.to_path_buf(),
            source: Box::new(source),
        }
    }

    pub(crate) fn from_toml(path: &Path, text: &str, e: &toml::de::Error) -> SceneError {
        let start = e.span().map(|s| s.start).unwrap_or(0);
        let (line, column) = line_col(text, start);
        let raw = e.message().trim();
        let line_text = text.lines().nth(line.saturating_sub(1)).unwrap_or("");
        let message = if raw == "duplicate key" {
            duplicate_message(text, line_text, line)
        } else if raw.starts_with("wanted string or table") {
            let key = line_text.split('=').next().unwrap_or("").trim();
            let last = key.rsplit('.').next().unwrap_or(key).trim_matches('"');
            match ENUM_VALUES.iter().find(|(k, _)| *k == last) {
                Some((_, allowed)) => format!("`{}` must be {allowed}", shorten(key)),
                None => "expected a text value in quotes".into(),
            }
        } else if raw.starts_with("unknown variant") {
            // Name the dotted key (`planning.planner`) with the allowed values.
            let key = line_text.split('=').next().unwrap_or("").trim();
            let table = text[..text.len().min(start)]
                .lines()
                .rev()
                .map(str::trim)
                .find(|l| l.starts_with('['))
                .map(|h| h.trim_matches(|c| c == '[' || c == ']').trim().to_string());
            let dotted = match table {
                Some(t) if !t.is_empty() && !key.is_empty() => format!("{t}.{key}"),
                _ => key.to_string(),
            };
            format!("`{}`: {}", shorten(&dotted), human_serde_message(raw))
        } else {
            human_serde_message(raw)
        };
        SceneError::Syntax {
            path: path.to_path_buf(),
            line,
            column,
            message,
        }
    }
}

/// "duplicate key" → which table or key is doubled and where the first one is.
fn duplicate_message(text: &str, line_text: &str, line: usize) -> String {
    let t = line_text.trim();
    let header = t.split('#').next().unwrap_or("").trim();
    if header.starts_with('[') && !header.starts_with("[[") {
        let first = text
            .lines()
            .take(line.saturating_sub(1))
            .position(|l| l.split('#').next().unwrap_or("").trim() == header);
        return match first {
            Some(i) => format!(
                "the table `{}` is written twice; the first is on line {} (merge them)",
                shorten(header),
                i + 1
            ),
            None => format!(
                "the table `{}` is written twice (or a key earlier defines it)",
                shorten(header)
            ),
        };
    }
    let key = t.split('=').next().unwrap_or("").trim();
    format!("the key `{}` is given twice", shorten(key))
}

/// serde's messages with Rust type names replaced and long quoted values shortened.
pub(crate) fn human_serde_message(raw: &str) -> String {
    let raw = raw.trim();
    // "invalid type: X, expected Y" / "invalid value: X, expected Y"
    for prefix in ["invalid type: ", "invalid value: "] {
        if let Some(rest) = raw.strip_prefix(prefix)
            && let Some((found, expected)) = rest.rsplit_once(", expected ")
        {
            return format!(
                "expected {}, found {}",
                human_type(expected),
                human_found(found)
            );
        }
    }
    shorten_backticks(&raw.replace(" as i128", ""))
}

fn human_type(t: &str) -> String {
    let t = t.trim();
    let t = t.split(" at line ").next().unwrap_or(t);
    match t {
        "usize" | "u64" | "u32" | "u16" | "u8" => "a whole number, 0 or more".into(),
        "isize" | "i64" | "i32" | "i16" | "i8" => "a whole number".into(),
        "f64" | "f32" => "a number".into(),
        "a boolean" | "bool" => "true or false".into(),
        "a string" | "a borrowed string" => "text in quotes".into(),
        "a sequence" => "an array `[...]`".into(),
        _ if t.starts_with("struct ") || t.starts_with("a map") => "a table".into(),
        _ if t.starts_with("an array of length ") || t.starts_with("a tuple of size ") => {
            let n = t.rsplit(' ').next().unwrap_or("");
            format!("an array of {n} numbers")
        }
        _ if t.contains("option") => "a value".into(),
        _ => shorten_backticks(t),
    }
}

fn human_found(f: &str) -> String {
    let f = f.trim();
    let f = f.replace(" as i128", "");
    for (p, name) in [
        ("floating point `", "the number "),
        ("integer `", "the whole number "),
        ("boolean `", ""),
    ] {
        if let Some(v) = f.strip_prefix(p) {
            let v = v.trim_end_matches('`');
            let shown = v.parse::<f64>().map(num).unwrap_or_else(|_| shorten(v));
            return format!("{name}{shown}");
        }
    }
    if let Some(v) = f.strip_prefix("string ") {
        return format!("the text {}", shorten(v));
    }
    match f.as_str() {
        "sequence" => "an array".into(),
        "map" => "a table".into(),
        _ => shorten_backticks(&f),
    }
}

/// Shorten every `quoted` part of a message.
fn shorten_backticks(s: &str) -> String {
    let mut out = String::new();
    for (i, part) in s.split('`').enumerate() {
        if i > 0 {
            out.push('`');
        }
        if i % 2 == 1 {
            out.push_str(&shorten(part));
        } else {
            out.push_str(part);
        }
    }
    if out.chars().count() > 400 {
        out = out.chars().take(400).collect::<String>() + "…";
    }
    out
}

/// 1-based line and column (in characters) of a byte offset into `text`; an offset inside a
/// character or past the end is moved back to the nearest boundary.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.chars().rev().take_while(|c| *c != '\n').count() + 1;
    (line, col)
}
