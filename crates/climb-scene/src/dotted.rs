//! A scene written out as a TOML value, read and written by dotted key as the file spells it
//! (`wall.width_mm`, `servos.overrides.r_knee.kp_nm_per_rad`).

/// A dotted key that cannot be set where it points.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DottedKeyError {
    /// A part of the key's path holds a value that is not a table.
    #[error("`{key}`: `{part}` is not a table")]
    NotATable { key: String, part: String },
    /// The value the key's path ends in is not a table.
    #[error("`{key}`: not inside a table")]
    NotInsideATable { key: String },
}

/// The value at the dotted `key`, if every part of its path is there.
pub fn get<'a>(v: &'a toml::Value, key: &str) -> Option<&'a toml::Value> {
    key.split('.').try_fold(v, |v, part| v.get(part))
}

/// The value at the dotted `key`, mutable, if every part of its path is there.
pub fn get_mut<'a>(v: &'a mut toml::Value, key: &str) -> Option<&'a mut toml::Value> {
    key.split('.').try_fold(v, |v, part| v.get_mut(part))
}

/// Sets the dotted `key` to `value`, creating the tables on the way.
pub fn set(v: &mut toml::Value, key: &str, value: toml::Value) -> Result<(), DottedKeyError> {
    let mut parts: Vec<&str> = key.split('.').collect();
    let last = parts.pop().unwrap_or(key);
    let mut t = v;
    for part in parts {
        let table = t.as_table_mut().ok_or_else(|| DottedKeyError::NotATable {
            key: key.to_string(),
            part: part.to_string(),
        })?;
        t = table
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(Default::default()));
    }
    t.as_table_mut()
        .ok_or_else(|| DottedKeyError::NotInsideATable {
            key: key.to_string(),
        })?
        .insert(last.to_string(), value);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn get_and_set_by_dotted_key() {
        let mut v: toml::Value = toml::from_str("[wall]\nwidth_mm = 910.0\n").unwrap();
        assert_eq!(get(&v, "wall.width_mm"), Some(&toml::Value::Float(910.0)));
        assert_eq!(get(&v, "wall.height_mm"), None);
        set(&mut v, "servos.overrides.r_knee.kp_nm_per_rad", 2.0.into()).unwrap();
        let kp = get_mut(&mut v, "servos.overrides.r_knee.kp_nm_per_rad").unwrap();
        assert_eq!(*kp, toml::Value::Float(2.0));
        let e = set(&mut v, "wall.width_mm.x", 1.into()).unwrap_err();
        assert_eq!(e.to_string(), "`wall.width_mm.x`: not inside a table");
        let e = set(&mut v, "wall.width_mm.x.y", 1.into()).unwrap_err();
        assert_eq!(e.to_string(), "`wall.width_mm.x.y`: `x` is not a table");
    }
}
