//! The grid's axes: their values (a list, or a range kept short) and the running count of points
//! against the study's limit. The leaf of `study/`: the blocks (`limit.rs`, `map.rs`) and the
//! study itself (`mod.rs`) build on it.

use serde_json::Value;
use wheelflat_core::error::shown_fixed;
use wheelflat_core::{Error, Result};

/// One parameter's values along an axis: a list, or a range kept as start, step and length (so a
/// long range takes no memory).
#[derive(Debug, Clone, PartialEq)]
pub enum Values {
    /// The values as listed.
    List(Vec<Value>),
    /// start + k·step for k = 0..len, rounded to 15 significant digits.
    Range {
        /// The first value.
        start: f64,
        /// The step, not 0.
        step: f64,
        /// The number of values, at least 1.
        len: usize,
    },
}

impl Values {
    /// The number of values.
    pub fn len(&self) -> usize {
        match self {
            Values::List(v) => v.len(),
            Values::Range { len, .. } => *len,
        }
    }

    /// True when there are no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The k-th value.
    pub fn get(&self, k: usize) -> Value {
        match self {
            Values::List(v) => v[k].clone(),
            Values::Range { start, step, .. } => {
                let raw = start + k as f64 * step;
                // 0.1·3 is 0.3, not 0.30000000000000004; near ±f64::MAX keep the unrounded value.
                let x: f64 = format!("{raw:.14e}").parse().unwrap_or(raw);
                let x = if x.is_finite() { x } else { raw };
                serde_json::Number::from_f64(x).map(Value::Number).unwrap_or(Value::Null)
            }
        }
    }
}

/// One axis of the Cartesian product: one or more parameters that take their values together.
///
/// Invariant: every column has the same, non-zero length.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The parameter names (one for a grid axis, several for a zip group).
    pub names: Vec<String>,
    /// `columns[i]` holds the values of `names[i]`.
    pub columns: Vec<Values>,
}

impl Axis {
    /// The number of positions along the axis.
    pub fn len(&self) -> usize {
        self.columns[0].len()
    }

    /// True when the axis has no positions (never, for a parsed study).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The error for a study field: its name, its value as given, and what is allowed.
pub(crate) fn field_error(field: &str, value: &Value, allowed: &str) -> Error {
    Error::invalid(field, value, allowed)
}

/// The running count of grid points against the study's limit.
pub(crate) struct Budget {
    pub(crate) limit: usize,
    pub(crate) stated: bool,
    pub(crate) points: usize,
}

impl Budget {
    /// How many values the next axis may have.
    pub(super) fn room(&self) -> usize {
        self.limit / self.points
    }

    /// Counts an axis of `len` values in.
    pub(super) fn take(&mut self, field: &str, len: usize) -> Result<()> {
        if len > self.room() {
            return Err(self.over(field, len as f64));
        }
        self.points *= len;
        Ok(())
    }

    /// The error for an axis of `len` values that does not fit.
    pub(super) fn over(&self, field: &str, len: f64) -> Error {
        let points = len * self.points as f64;
        if self.stated {
            let allowed = format!(
                "the grid has {} points ({field} has {} values), more than max_points = {}",
                shown_fixed(points, 0),
                shown_fixed(len, 0),
                self.limit
            );
            field_error("max_points", &Value::from(self.limit), &allowed)
        } else {
            let allowed = format!(
                "{} values: more values than a study may have ({} points in all)",
                shown_fixed(len, 0),
                self.limit
            );
            field_error(field, &Value::from(points), &allowed)
        }
    }
}
