//! A study's `statistics` block: over which swept parameter a sweep's points are realisations of
//! one thing (typically `roughness_seed`: one seed is one rail), and which summary fields and
//! quantiles `statistics.parquet` gives per combination of the other axes (the computation is
//! [`crate::statistics`]'s).

use super::axes::{field_error, Axis};
use serde_json::Value;
use wheelflat_core::{Result, Summary};

/// The keys of a study's `statistics` block.
pub const STATISTICS_KEYS: [&str; 3] = ["over", "fields", "quantiles"];

/// The fields summarised when the block names none.
pub const DEFAULT_STATISTICS_FIELDS: [&str; 1] = ["peak_force_n"];

/// The quantiles given when the block names none: the median and the 95th percentile.
pub const DEFAULT_QUANTILES: [f64; 2] = [0.5, 0.95];

/// A study's `statistics` block, checked: `over` is a swept parameter, every field a summary field
/// (each once), the quantiles increasing, distinct and in [0, 1].
#[derive(Debug, Clone, PartialEq)]
pub struct StatisticsBlock {
    /// The swept parameter whose values are the realisations (for example `roughness_seed`).
    pub over: String,
    /// The summary fields summarised, in the block's order.
    pub fields: Vec<String>,
    /// The quantiles given, increasing.
    pub quantiles: Vec<f64>,
}

/// Parses and checks a study's `statistics` block against its axes.
pub(crate) fn parse_statistics(v: &Value, axes: &[Axis]) -> Result<StatisticsBlock> {
    let obj = v.as_object().ok_or_else(|| {
        field_error("statistics", v, "expected an object with over, and optionally fields and quantiles")
    })?;
    for key in obj.keys() {
        if !STATISTICS_KEYS.contains(&key.as_str()) {
            return Err(field_error(
                &format!("statistics.{key}"),
                &obj[key],
                &format!("not a key of a statistics block: expected {}", STATISTICS_KEYS.join(", ")),
            ));
        }
    }
    let swept: Vec<&String> = axes.iter().flat_map(|a| &a.names).collect();
    let over = match obj.get("over") {
        Some(Value::String(s)) if swept.contains(&s) => s.clone(),
        other => {
            let names: Vec<&str> = swept.iter().map(|s| s.as_str()).collect();
            return Err(field_error(
                "statistics.over",
                other.unwrap_or(&Value::Null),
                &format!(
                    "must name the swept parameter whose values are the realisations: one of {}",
                    if names.is_empty() { "(none: the study sweeps nothing)".to_string() } else { names.join(", ") }
                ),
            ));
        }
    };
    let fields = match obj.get("fields") {
        None | Some(Value::Null) => DEFAULT_STATISTICS_FIELDS.iter().map(|s| s.to_string()).collect(),
        Some(Value::Array(list)) if !list.is_empty() => {
            let mut fields: Vec<String> = Vec::new();
            for (i, f) in list.iter().enumerate() {
                match f {
                    Value::String(s) if Summary::NAMES.contains(&s.as_str()) && !fields.contains(s) => {
                        fields.push(s.clone())
                    }
                    other => {
                        return Err(field_error(
                            &format!("statistics.fields[{i}]"),
                            other,
                            &format!("expected a summary field named once: one of {}", Summary::NAMES.join(", ")),
                        ))
                    }
                }
            }
            fields
        }
        Some(other) => {
            return Err(field_error("statistics.fields", other, "expected a non-empty list of summary fields"))
        }
    };
    let quantiles = match obj.get("quantiles") {
        None | Some(Value::Null) => DEFAULT_QUANTILES.to_vec(),
        Some(Value::Array(list)) if !list.is_empty() => {
            let q: Vec<Option<f64>> = list.iter().map(Value::as_f64).collect();
            let ok = q.iter().all(|x| x.is_some_and(|x| (0.0..=1.0).contains(&x))) && q.windows(2).all(|w| w[0] < w[1]);
            if !ok {
                return Err(field_error(
                    "statistics.quantiles",
                    &obj["quantiles"],
                    "expected increasing, distinct numbers from 0 to 1 (0.5 is the median)",
                ));
            }
            q.into_iter().flatten().collect()
        }
        Some(other) => return Err(field_error("statistics.quantiles", other, "expected a non-empty list of numbers")),
    };
    Ok(StatisticsBlock { over, fields, quantiles })
}
