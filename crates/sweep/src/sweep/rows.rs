//! One grid point's row of a sweep's table: the case parameters, the summary, the status.

use crate::columns::{Status, POINT_COLUMN, REQUESTED_PASSAGES_COLUMN, STATUS_COLUMN};
use crate::engine::PointError;
use crate::table::{Kind, Table};
use serde_json::{json, Value};
use wheelflat_core::{Case, Summary};

/// Whether a case parameter's column holds text: a choice, or a file's path (whose default is
/// none, null).
pub fn text_column(defaults: &Case, name: &str) -> bool {
    defaults.get(name).is_some_and(|v| v.is_string())
        || Case::PARAMETERS.iter().any(|p| p.name == name && p.kind == wheelflat_core::ParameterKind::Text)
}

/// The schema of a sweep's table: point, every case parameter (with `flat_passages` as the
/// summary's count), the remaining summary fields, and status.
pub fn schema() -> Vec<(String, Kind)> {
    let mut s = vec![(POINT_COLUMN.to_string(), Kind::F64)];
    let defaults = Case::default();
    for name in Case::NAMES {
        let kind = if text_column(&defaults, name) { Kind::Str } else { Kind::F64 };
        s.push((name.to_string(), kind));
    }
    for name in Summary::NAMES {
        if !Case::NAMES.contains(&name) {
            s.push((name.to_string(), Kind::F64));
        }
    }
    s.push((REQUESTED_PASSAGES_COLUMN.to_string(), Kind::F64));
    s.push((STATUS_COLUMN.to_string(), Kind::Str));
    s
}

/// One point's row: its case (filled) and its summary, or the error.
pub(crate) fn row(
    schema: &[(String, Kind)],
    index: usize,
    case: &Case,
    outcome: &Result<Summary, PointError>,
) -> Vec<Value> {
    let filled = case.to_json();
    let summary = outcome.as_ref().ok();
    schema
        .iter()
        .map(|(name, _)| match name.as_str() {
            POINT_COLUMN => json!(index),
            REQUESTED_PASSAGES_COLUMN => json!(case.flat_passages),
            STATUS_COLUMN => {
                let status = match outcome {
                    Ok(_) => Status::Ok,
                    Err(e) => Status::Failed(e.to_string()),
                };
                json!(status.as_str())
            }
            n => {
                match (Summary::NAMES.iter().position(|s| *s == n), summary) {
                    (Some(i), Some(s)) => json!(s.values()[i]),
                    (Some(_), None) => Value::Null, // a failed point has no summary
                    (None, _) => filled.get(n).cloned().unwrap_or(Value::Null),
                }
            }
        })
        .collect()
}

pub(crate) fn rows_to_table(schema: &[(String, Kind)], rows: &[Vec<Value>]) -> Table {
    let mut t = Table::new();
    for (c, (name, kind)) in schema.iter().enumerate() {
        match kind {
            Kind::F64 => t.push_f64(name, rows.iter().map(|r| r[c].as_f64().unwrap_or(f64::NAN)).collect()),
            Kind::Str => t.push_str(name, rows.iter().map(|r| r[c].as_str().unwrap_or("").to_string()).collect()),
        }
    }
    t
}

/// Test rows: every column of the schema, for chunks of a made-up grid.
#[cfg(test)]
pub(crate) mod test_rows {
    use super::*;

    /// Rows for the points `range` of chunk `c`: every column of the schema, the point index in
    /// `point`, some failures in `status`.
    pub(crate) fn rows_of(c: usize, range: std::ops::Range<usize>) -> Table {
        let columns = schema();
        let rows: Vec<Vec<Value>> = range
            .enumerate()
            .map(|(r, point)| {
                columns
                    .iter()
                    .map(|(name, kind)| match (name.as_str(), kind) {
                        (POINT_COLUMN, _) => json!(point as f64),
                        (STATUS_COLUMN, _) => {
                            json!(if (c + r).is_multiple_of(5) { Status::Failed("failed".into()) } else { Status::Ok }
                                .as_str())
                        }
                        (_, Kind::Str) => json!("x"),
                        (_, Kind::F64) => json!((c * 10 + r) as f64),
                    })
                    .collect()
            })
            .collect();
        rows_to_table(&columns, &rows)
    }

    /// Chunk `c` of a grid of 3-point chunks.
    pub(crate) fn chunk_table(c: usize) -> Table {
        rows_of(c, 3 * c..3 * c + 3)
    }
}
