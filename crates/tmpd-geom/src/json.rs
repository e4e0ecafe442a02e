//! Strict readers for JSON values that name the offending field in every error.

use crate::Vec2;
use crate::error::{GeomError, field_err};
use serde_json::{Map, Value};

/// A JSON object whose keys are checked against an allowed list.
pub(crate) struct Obj<'a> {
    pub map: &'a Map<String, Value>,
    pub path: String,
}

impl<'a> Obj<'a> {
    /// Reads `v` as an object at `path`, rejecting keys not in `allowed`.
    pub fn new(v: &'a Value, path: &str, allowed: &[&str]) -> Result<Self, GeomError> {
        let map = v.as_object().ok_or_else(|| field_err(display(path), "expected a JSON object"))?;
        for k in map.keys() {
            if !allowed.contains(&k.as_str()) {
                return Err(field_err(join(path, k), format!("unknown field (allowed: {})", allowed.join(", "))));
            }
        }
        Ok(Self { map, path: path.to_string() })
    }

    pub fn field_path(&self, key: &str) -> String {
        join(&self.path, key)
    }

    pub fn get(&self, key: &str) -> Result<&'a Value, GeomError> {
        self.map.get(key).ok_or_else(|| field_err(self.field_path(key), "missing field"))
    }

    pub fn opt(&self, key: &str) -> Option<&'a Value> {
        self.map.get(key)
    }

    pub fn number(&self, key: &str) -> Result<f64, GeomError> {
        number(self.get(key)?, &self.field_path(key))
    }

    pub fn vec2(&self, key: &str) -> Result<Vec2, GeomError> {
        vec2(self.get(key)?, &self.field_path(key))
    }

    pub fn opt_string(&self, key: &str) -> Result<Option<String>, GeomError> {
        self.opt(key)
            .map(|v| v.as_str().map(str::to_string).ok_or_else(|| field_err(self.field_path(key), "expected a string")))
            .transpose()
    }

    pub fn opt_bool(&self, key: &str) -> Result<Option<bool>, GeomError> {
        self.opt(key)
            .map(|v| v.as_bool().ok_or_else(|| field_err(self.field_path(key), "expected true or false")))
            .transpose()
    }

    pub fn array(&self, key: &str) -> Result<&'a Vec<Value>, GeomError> {
        self.get(key)?.as_array().ok_or_else(|| field_err(self.field_path(key), "expected an array"))
    }
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() { key.to_string() } else { format!("{path}.{key}") }
}

fn display(path: &str) -> String {
    if path.is_empty() { "(top level)".to_string() } else { path.to_string() }
}

/// A finite number at `path`.
pub(crate) fn number(v: &Value, path: &str) -> Result<f64, GeomError> {
    let x = v.as_f64().ok_or_else(|| field_err(path, format!("expected a number, got {v}")))?;
    if x.is_finite() { Ok(x) } else { Err(field_err(path, "must be finite")) }
}

/// A finite `[x, y]` pair at `path`.
pub(crate) fn vec2(v: &Value, path: &str) -> Result<Vec2, GeomError> {
    match v.as_array() {
        Some(a) if a.len() == 2 => {
            Ok(Vec2::new(number(&a[0], &format!("{path}[0]"))?, number(&a[1], &format!("{path}[1]"))?))
        }
        _ => Err(field_err(path, format!("expected [x, y], got {v}"))),
    }
}
