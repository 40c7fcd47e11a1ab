//! Messages for the parsers' errors that name the line, the column, the element and the value.

use crate::error::Location;

/// Attributes that hold numbers (or lists of numbers) in a URDF, with their element.
const NUMERIC_ATTRS: [&str; 20] = [
    "xyz", "rpy", "size", "radius", "length", "value", "ixx", "ixy", "ixz", "iyy", "iyz", "izz",
    "lower", "upper", "effort", "velocity", "damping", "friction", "scale", "rgba",
];

/// Turn urdf-rs's message into one that names the place, the element and the value when it
/// can: an unknown joint type, an attribute that is not a number, malformed XML, an element
/// where the URDF schema does not allow it.
pub(super) fn parse_message(text: &str, raw: &str) -> String {
    let raw = raw.trim();
    unknown_joint_type(text, raw)
        .or_else(|| malformed_xml(text))
        .or_else(|| not_a_number(text))
        .or_else(|| misplaced_element(text, raw))
        .or_else(|| stray_text(text, raw))
        .or_else(|| missing_child(text, raw))
        .or_else(|| wrong_count(text, raw))
        .or_else(|| unknown_element(text, raw))
        .or_else(|| second_element(text, raw))
        .unwrap_or_else(|| {
            if raw.contains("missing field") {
                format!(
                    "{} (an element lacks a required attribute or child)",
                    short(raw)
                )
            } else {
                short(raw)
            }
        })
}

/// An unknown joint type: found in the text to report where.
fn unknown_joint_type(text: &str, raw: &str) -> Option<String> {
    if !raw.contains("unknown variant") {
        return None;
    }
    find_attr_values(text, "type").into_iter().find_map(|t| {
        let known = matches!(
            t.1.as_str(),
            "revolute" | "continuous" | "prismatic" | "fixed" | "floating" | "planar" | "spherical"
        );
        (!known && raw.contains(&format!("`{}`", t.1))).then(|| {
            format!(
                "line {}, column {}: unknown joint type `{}` (expected revolute, continuous, prismatic or fixed)",
                t.0.line, t.0.column, t.1
            )
        })
    })
}

/// Malformed XML: xml-rs knows the place.
fn malformed_xml(text: &str) -> Option<String> {
    use xml_rs::common::Position;
    let mut reader = xml_rs::EventReader::new(text.as_bytes());
    loop {
        match reader.next() {
            Ok(xml_rs::reader::XmlEvent::EndDocument) => return None,
            Ok(_) => {}
            Err(e) => {
                let p = e.position();
                return Some(format!(
                    "line {}, column {}: malformed XML: {}",
                    p.row + 1,
                    p.column + 1,
                    short(e.msg())
                ));
            }
        }
    }
}

/// A number attribute that is not a number.
fn not_a_number(text: &str) -> Option<String> {
    for attr in NUMERIC_ATTRS {
        for (at, v) in find_attr_values(text, attr) {
            if v.split_whitespace().any(|x| x.parse::<f64>().is_err()) {
                let element = element_at(text, at);
                return Some(format!(
                    "line {}, column {}: `<{element} {attr}=\"{}\">`: `{attr}` must be {}",
                    at.line,
                    at.column,
                    short(&v),
                    if matches!(attr, "xyz" | "rpy" | "size" | "scale" | "rgba") {
                        "numbers separated by spaces"
                    } else {
                        "a number"
                    }
                ));
            }
        }
    }
    None
}

/// serde-xml-rs: "Expected token XmlEvent::EndElement { name, .. }, found StartElement(material, …)".
fn misplaced_element(text: &str, raw: &str) -> Option<String> {
    let rest = raw.split("found StartElement(").nth(1)?;
    let name: String = rest
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
        .collect();
    let at = text.find(&format!("<{name}"))?;
    let l = locate_offset(text, at);
    Some(format!(
        "line {}, column {}: the element `<{name}>` is not allowed here by the URDF schema (first `<{name}>` of the file; check where it sits)",
        l.line, l.column
    ))
}

/// serde-xml-rs: "Expected token XmlEvent::EndElement { name, .. }, found Characters(…)":
/// text inside an element that holds only elements (or none).
fn stray_text(text: &str, raw: &str) -> Option<String> {
    let rest = raw.split("found Characters(").nth(1)?;
    let body = rest.strip_suffix(')').unwrap_or(rest);
    let shown = short(&body.trim().escape_debug().to_string());
    Some(match stray_text_offset(text, body.trim()) {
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
    })
}

/// serde-xml-rs: "Expected token … StartElement …, found EndElement(geometry)": an element
/// that ends where the schema requires a child element (an empty `<geometry>`).
fn missing_child(text: &str, raw: &str) -> Option<String> {
    let rest = raw.split("found EndElement(").nth(1)?;
    let name: String = rest
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
        .collect();
    if name.is_empty() {
        return None;
    }
    let open = format!("<{name}");
    let close = format!("</{name}>");
    // The first such element with no child: self-closed, or nothing but text before its end.
    let empty = text.match_indices(&open).map(|(i, _)| i).find(|&i| {
        let after = &text[i + open.len()..];
        if !after.starts_with(|c: char| c == '>' || c == '/' || c.is_whitespace()) {
            return false;
        }
        let Some(gt) = after.find('>') else {
            return false;
        };
        let body = &after[gt + 1..];
        after[..gt].ends_with('/') || body.find(&close).is_some_and(|e| !body[..e].contains('<'))
    });
    Some(match empty {
        Some(at) => {
            let l = locate_offset(text, at);
            format!(
                "line {}, column {}: `<{name}>` has no child element where the URDF schema requires one",
                l.line, l.column
            )
        }
        None => format!("`<{name}>` ends where the URDF schema requires a child element"),
    })
}

/// "Wrong vector element count, expected 3 found 4 for [1 1 1 1]": find the value.
fn wrong_count(text: &str, raw: &str) -> Option<String> {
    let v = raw.split(" for [").nth(1)?.strip_suffix(']')?;
    let want: Vec<&str> = v.split_whitespace().collect();
    NUMERIC_ATTRS.into_iter().find_map(|attr| {
        let (at, value) = find_attr_values(text, attr)
            .into_iter()
            .find(|(_, value)| value.split_whitespace().collect::<Vec<_>>() == want)?;
        let element = element_at(text, at);
        let count = raw
            .split("expected ")
            .nth(1)
            .and_then(|r| r.split(' ').next());
        Some(format!(
            "line {}, column {}: `<{element} {attr}=\"{}\">`: `{attr}` must have {} numbers",
            at.line,
            at.column,
            short(&value),
            count.unwrap_or("3")
        ))
    })
}

/// "unknown variant `plane`, expected one of `box`, …": an unknown geometry element.
fn unknown_element(text: &str, raw: &str) -> Option<String> {
    let name = raw
        .split("unknown variant `")
        .nth(1)
        .and_then(|r| r.split('`').next())?;
    let at = text.find(&format!("<{name}"))?;
    let l = locate_offset(text, at);
    let expected = raw.split("expected ").nth(1).unwrap_or("");
    Some(format!(
        "line {}, column {}: unknown element `<{}>` (expected {})",
        l.line,
        l.column,
        short(name),
        short(expected)
    ))
}

/// "duplicate field `dynamics`": the second such element is the place.
fn second_element(text: &str, raw: &str) -> Option<String> {
    let rest = raw.split("duplicate field `").nth(1)?;
    let name = rest.split('`').next().unwrap_or("");
    let tag = format!("<{name}");
    let second = text
        .match_indices(&tag)
        .map(|(i, _)| i)
        .filter(|&i| {
            text[i + tag.len()..]
                .chars()
                .next()
                .is_some_and(|c| c.is_whitespace() || c == '>' || c == '/')
        })
        .nth(1)?;
    let l = locate_offset(text, second);
    Some(format!(
        "line {}, column {}: a second `<{}>` where only one is allowed",
        l.line,
        l.column,
        short(name)
    ))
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

/// Line and column of byte `offset`.
pub(super) fn locate_offset(text: &str, offset: usize) -> Location {
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let column = before.len() - before.rfind('\n').map(|i| i + 1).unwrap_or(0) + 1;
    Location { line, column }
}
