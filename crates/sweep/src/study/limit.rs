//! A study's `limit` block: plain data, parsed and checked against the study's axes (the search
//! itself is [`crate::limit`]'s).

use super::axes::{field_error, Axis, Budget};
use serde_json::{json, Value};
use wheelflat_core::error::Shown;
use wheelflat_core::{Case, Result, Summary};

/// The keys of a `limit` block.
pub const LIMIT_KEYS: [&str; 7] = ["parameter", "from", "to", "resolution", "tolerance", "field", "threshold"];

/// A parsed `limit` block.
///
/// Invariant: `parameter` is a numeric case parameter that takes any real value and is not one of
/// the study's axes; `from < to`; `0 < tolerance <= resolution`; `field` is a summary field;
/// `threshold` is finite.
#[derive(Debug, Clone, PartialEq)]
pub struct Limit {
    /// The case parameter searched, for example `speed_m_s`.
    pub parameter: String,
    /// The search starts here (the parameter's unit).
    pub from: f64,
    /// And ends here.
    pub to: f64,
    /// The scan's step.
    pub resolution: f64,
    /// The widest final interval.
    pub tolerance: f64,
    /// The summary field compared, for example `peak_force_n`.
    pub field: String,
    /// The field's limit, in its unit (N for a force).
    pub threshold: f64,
    /// The block as given (recorded in the outputs).
    pub json: Value,
}

impl Limit {
    /// The scan's values: `from`, then `from + k·resolution` below `to` (rounded as a grid's range
    /// to 15 significant digits), then `to`.
    pub fn scan_values(&self) -> Vec<f64> {
        let n = scan_steps(self.from, self.to, self.resolution);
        let range = super::axes::Values::Range { start: self.from, step: self.resolution, len: n + 1 };
        // `from` exactly, then the rounded values strictly between it and `to`, then `to`.
        let mut v = vec![self.from];
        for k in 1..=n {
            let x = range.get(k).as_f64().unwrap_or(f64::NAN);
            if x > v[v.len() - 1] && x < self.to {
                v.push(x);
            }
        }
        v.push(self.to);
        v
    }

    /// The index of `field` in [`Summary::NAMES`].
    pub fn field_index(&self) -> usize {
        Summary::NAMES.iter().position(|n| *n == self.field).expect("checked when parsed")
    }
}

/// The number of whole steps of `resolution` from `from` to `to`.
fn scan_steps(from: f64, to: f64, resolution: f64) -> usize {
    ((to - from) / resolution + 1e-9).floor().max(0.0) as usize
}

/// Parses and checks a `limit` block against the study's axes and base.
pub(crate) fn parse_limit(v: &Value, axes: &[Axis], budget: &Budget) -> Result<Limit> {
    let obj = v.as_object().ok_or_else(|| {
        field_error("limit", v, "expected an object with parameter, from, to, resolution, tolerance, field, threshold")
    })?;
    for key in obj.keys() {
        if !LIMIT_KEYS.contains(&key.as_str()) {
            let hint = wheelflat_core::case::suggest(key, &LIMIT_KEYS)
                .map(|s| format!("; did you mean `{s}`?"))
                .unwrap_or_default();
            return Err(field_error(
                &format!("limit.{key}"),
                &obj[key],
                &format!("not a key of a limit block: expected {}{hint}", LIMIT_KEYS.join(", ")),
            ));
        }
    }
    let get = |key: &str| obj.get(key).unwrap_or(&Value::Null);
    let text = |key: &str| -> Result<String> {
        match get(key) {
            Value::String(s) if !s.is_empty() => Ok(s.clone()),
            other => Err(field_error(&format!("limit.{key}"), other, "expected a non-empty string (a name)")),
        }
    };
    let number = |key: &str| -> Result<f64> {
        get(key)
            .as_f64()
            .filter(|x| x.is_finite())
            .ok_or_else(|| field_error(&format!("limit.{key}"), get(key), "expected a finite number"))
    };
    let parameter = text("parameter")?;
    if !Case::NAMES.contains(&parameter.as_str()) {
        let hint = wheelflat_core::case::suggest(&parameter, Case::NAMES)
            .map(|s| format!("; did you mean `{s}`?"))
            .unwrap_or_default();
        return Err(field_error("limit.parameter", get("parameter"), &format!("not a case parameter{hint}")));
    }
    // A numeric parameter that takes any real value: a choice or a count cannot be bisected.
    if Case::default().set(&parameter, &json!(1.5)).is_err() {
        return Err(field_error(
            "limit.parameter",
            get("parameter"),
            "must be a numeric case parameter that takes any real value (not a choice such as vehicle_model, nor the count flat_passages)",
        ));
    }
    if let Some(axis) = axes.iter().find(|a| a.names.contains(&parameter)) {
        let which = if axis.names.len() > 1 { "a zip group" } else { "the grid" };
        return Err(field_error(
            "limit.parameter",
            get("parameter"),
            &format!("is also an axis of the study ({which}): the limit searches it, so remove it from the axes"),
        ));
    }
    let from = number("from")?;
    let to = number("to")?;
    if !(to > from) {
        return Err(field_error("limit.to", get("to"), &format!("must be above limit.from = {}", from.shown())));
    }
    let resolution = number("resolution")?;
    if !(resolution > 0.0) {
        return Err(field_error("limit.resolution", get("resolution"), "must be above 0"));
    }
    let tolerance = number("tolerance")?;
    if !(tolerance > 0.0) {
        return Err(field_error("limit.tolerance", get("tolerance"), "must be above 0"));
    }
    if tolerance > resolution {
        return Err(field_error(
            "limit.tolerance",
            get("tolerance"),
            &format!(
                "must be at most limit.resolution = {} (the bisection narrows a scan interval)",
                resolution.shown()
            ),
        ));
    }
    let field = text("field")?;
    if !Summary::NAMES.contains(&field.as_str()) {
        let hint = wheelflat_core::case::suggest(&field, &Summary::NAMES)
            .map(|s| format!("; did you mean `{s}`?"))
            .unwrap_or_default();
        return Err(field_error(
            "limit.field",
            get("field"),
            &format!("not a summary field: expected one of {}{hint}", Summary::NAMES.join(", ")),
        ));
    }
    let threshold = number("threshold")?;
    // The scan, over every combination, may run as many points as a grid may have.
    let steps = scan_steps(from, to, resolution) as f64 + 2.0;
    if steps * budget.points as f64 > budget.limit as f64 {
        let what = if budget.stated { "max_points" } else { "the most points a study may have" };
        return Err(field_error(
            "limit.resolution",
            get("resolution"),
            &format!(
                "gives {steps:.0} scan values × {} combinations, more runs than {what} ({})",
                budget.points, budget.limit
            ),
        ));
    }
    Ok(Limit { parameter, from, to, resolution, tolerance, field, threshold, json: v.clone() })
}
