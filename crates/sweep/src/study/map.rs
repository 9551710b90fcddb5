//! A study's `map` block: which two axes and which field `map.svg` shows (the drawing is
//! [`crate::map`]'s).

use super::axes::{field_error, Axis};
use serde_json::Value;
use wheelflat_core::{Case, Result};

/// The keys of a study's `map` block.
pub const MAP_KEYS: [&str; 4] = ["x", "y", "field", "levels"];

/// A study's `map` block: what `sweep` draws in `map.svg` (each key optional: the first two
/// numeric axes, `peak_force_n`, no contours).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MapBlock {
    /// The x axis.
    pub x: Option<String>,
    /// The y axis.
    pub y: Option<String>,
    /// The field shown.
    pub field: Option<String>,
    /// The contour levels (the field's SI unit).
    pub levels: Vec<f64>,
}

/// True for a case parameter whose values are numbers.
pub fn numeric_parameter(name: &str) -> bool {
    Case::default().get(name).is_some_and(|v| !v.is_string())
}

/// The first names of the study's numeric axes, in order.
pub fn numeric_axes(axes: &[Axis]) -> Vec<String> {
    axes.iter().map(|a| a.names[0].clone()).filter(|n| numeric_parameter(n)).collect()
}

/// Parses and checks a study's `map` block.
pub(crate) fn parse_map_block(v: &Value, axes: &[Axis]) -> Result<MapBlock> {
    let obj = v
        .as_object()
        .ok_or_else(|| field_error("map", v, "expected an object with x, y, field and levels, each optional"))?;
    for key in obj.keys() {
        if !MAP_KEYS.contains(&key.as_str()) {
            return Err(field_error(
                &format!("map.{key}"),
                &obj[key],
                &format!("not a key of a map block: expected {}", MAP_KEYS.join(", ")),
            ));
        }
    }
    let name = |key: &str| -> Result<Option<String>> {
        match obj.get(key) {
            None | Some(Value::Null) => Ok(None),
            Some(Value::String(s)) => Ok(Some(s.clone())),
            Some(other) => Err(field_error(&format!("map.{key}"), other, "expected a name")),
        }
    };
    let numeric = numeric_axes(axes);
    let swept: Vec<&String> = axes.iter().flat_map(|a| &a.names).collect();
    let mut block = MapBlock { x: name("x")?, y: name("y")?, field: name("field")?, levels: Vec::new() };
    for (key, axis) in [("x", &block.x), ("y", &block.y)] {
        if let Some(n) = axis {
            if !swept.contains(&n) || !numeric_parameter(n) {
                return Err(field_error(
                    &format!("map.{key}"),
                    &obj[key],
                    &format!("must be a numeric swept parameter: one of {}", numeric.join(", ")),
                ));
            }
        }
    }
    if numeric.len() < 2 && (block.x.is_none() || block.y.is_none()) {
        return Err(field_error("map", v, "a map needs two numeric swept parameters; the study has fewer"));
    }
    if let Some(f) = &block.field {
        if !wheelflat_core::Summary::NAMES.contains(&f.as_str()) {
            return Err(field_error(
                "map.field",
                &obj["field"],
                &format!("not a summary field: expected one of {}", wheelflat_core::Summary::NAMES.join(", ")),
            ));
        }
    }
    match obj.get("levels") {
        None | Some(Value::Null) => {}
        Some(Value::Array(list)) if list.iter().all(|x| x.as_f64().is_some_and(f64::is_finite)) => {
            block.levels = list.iter().filter_map(Value::as_f64).collect();
        }
        Some(other) => return Err(field_error("map.levels", other, "expected a list of finite numbers")),
    }
    block.x = block.x.or_else(|| numeric.first().cloned());
    block.y = block.y.or_else(|| numeric.iter().find(|n| Some(*n) != block.x.as_ref()).cloned());
    Ok(block)
}
