//! Limit searches: for every combination of a study's axes, where a summary field first exceeds a
//! threshold as one parameter rises (the speed at which a flat's impact passes 350 kN).
//!
//! A study's optional `limit` block:
//!
//! ```json
//! "limit": {"parameter": "speed_m_s", "from": 5, "to": 50, "resolution": 0.5, "tolerance": 0.05,
//!           "field": "peak_force_n", "threshold": 350000}
//! ```
//!
//! The search, per combination: the scan `from`, `from + resolution`, … (15 significant digits,
//! as a grid's range) and `to`, in order, stopping at the first value whose field is above the
//! threshold; then bisection of the interval from the last scan value at or below the threshold
//! to that one, until it is at most `tolerance` wide. The scan's values are the same for every
//! combination, so their plans come from one shared [`GreenCache`], built in parallel before the
//! search. Combinations are searched in parallel (rayon); each search is sequential and every run
//! is computed from the same plans by the same arithmetic, so the results are bit-identical at any
//! thread count.
//!
//! A search only sees the field at the values it runs: a crossing and its return between two scan
//! values closer than `resolution` is not seen. The scan stops at its first exceedance, so every
//! scan value below `limit_value` is at or below the threshold.

use crate::atomic;
use crate::cache::{GreenCache, PrepareInParallel};
use crate::plot::{self, Series};
use crate::study::{field_error, Axis, Budget, Study};
use crate::sweep::{check_same_run, chunk_points, chunks, metadata, solve_point, SweepError};
use crate::table::{write_parquet, Column, Kind, Table};
use crate::units::{format_number, unit};
use rayon::prelude::*;
use serde_json::{json, Map, Value};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;
use wheelflat_core::{Case, Error, Result, Summary};

/// The keys of a `limit` block.
pub const LIMIT_KEYS: [&str; 7] = ["parameter", "from", "to", "resolution", "tolerance", "field", "threshold"];

/// The highest value found with the field at or below the threshold (NaN for `exceeded at from`).
pub const LIMIT_VALUE_COLUMN: &str = "limit_value";
/// The lowest value found with the field above the threshold (NaN for `never exceeded`).
pub const EXCEEDED_VALUE_COLUMN: &str = "exceeded_value";
/// The runs a combination's search took.
pub const EVALUATIONS_COLUMN: &str = "evaluations";
/// `ok`, [`NEVER_EXCEEDED`], [`EXCEEDED_AT_FROM`], or the combination's error (the same name as
/// a sweep's status column).
pub use crate::sweep::STATUS_COLUMN;
/// The status of a combination whose field stays at or below the threshold up to `to`.
pub const NEVER_EXCEEDED: &str = "never exceeded";
/// The status of a combination whose field is already above the threshold at `from`.
pub const EXCEEDED_AT_FROM: &str = "exceeded at from";
/// The limit table's file name.
pub const LIMITS_FILE: &str = "limits.parquet";
/// The limit chart's file name.
pub const LIMITS_CHART: &str = "limits.svg";
/// The end-of-run summary prints the table when it has at most this many rows.
pub const MAX_PRINTED_ROWS: usize = 20;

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
        let range = crate::study::Values::Range { start: self.from, step: self.resolution, len: n + 1 };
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

    /// The runs a plain grid of the scan's resolution takes: combinations × scan values.
    pub fn plain_grid_runs(&self, study: &Study) -> usize {
        study.count() * self.scan_values().len()
    }

    /// The index of `field` in [`Summary::NAMES`].
    fn field_index(&self) -> usize {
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
        return Err(field_error("limit.to", get("to"), &format!("must be above limit.from = {from}")));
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
            &format!("must be at most limit.resolution = {resolution} (the bisection narrows a scan interval)"),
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

/// One combination's answer.
#[derive(Debug, Clone, PartialEq)]
pub struct LimitResult {
    /// The highest value found at or below the threshold, every scan value below it also so.
    pub limit_value: f64,
    /// The lowest value found above the threshold.
    pub exceeded_value: f64,
    /// The runs the search took.
    pub evaluations: usize,
    /// `ok`, [`NEVER_EXCEEDED`], [`EXCEEDED_AT_FROM`], or the error.
    pub status: String,
}

/// The case of combination `index` with the parameter at `value`.
fn case_at(study: &Study, limit: &Limit, index: usize, value: f64) -> Result<Case> {
    let mut case = study.case(index)?;
    case.set(&limit.parameter, &json!(value))?;
    Ok(case)
}

/// Checks every combination's case at every scan value against the allowed ranges (bisection
/// values lie between scan values); the first bad one is the error, named with its combination.
pub fn check_cases(study: &Study, limit: &Limit) -> Result<()> {
    let scan = limit.scan_values();
    for index in 0..study.count() {
        for &v in &scan {
            let case = case_at(study, limit, index, v)?;
            case.resolve().map_err(|e| match study.at_point(index, e) {
                Error::InvalidParameter { field, value, allowed } => Error::InvalidParameter {
                    field,
                    value,
                    allowed: format!("{allowed} (searching {} = {v})", limit.parameter),
                },
                other => other,
            })?;
        }
    }
    Ok(())
}

/// Searches one combination.
pub fn search(study: &Study, limit: &Limit, cache: &GreenCache, index: usize) -> LimitResult {
    let k = limit.field_index();
    let mut evaluations = 0;
    let mut above = |v: f64| -> std::result::Result<bool, String> {
        evaluations += 1;
        let case = case_at(study, limit, index, v).map_err(|e| e.to_string())?;
        let summary = solve_point(cache, &case).map_err(|e| format!("{} = {v}: {e}", limit.parameter))?;
        let x = summary.values()[k];
        if x.is_nan() {
            return Err(format!("{} = {v}: {} is NaN", limit.parameter, limit.field));
        }
        Ok(x > limit.threshold)
    };
    let scan = limit.scan_values();
    let mut first_above = None;
    for (i, &v) in scan.iter().enumerate() {
        match above(v) {
            Ok(true) => {
                first_above = Some(i);
                break;
            }
            Ok(false) => {}
            Err(status) => return LimitResult { limit_value: f64::NAN, exceeded_value: f64::NAN, evaluations, status },
        }
    }
    let (lo, hi) = match first_above {
        None => {
            return LimitResult {
                limit_value: limit.to,
                exceeded_value: f64::NAN,
                evaluations,
                status: NEVER_EXCEEDED.into(),
            }
        }
        Some(0) => {
            return LimitResult {
                limit_value: f64::NAN,
                exceeded_value: limit.from,
                evaluations,
                status: EXCEEDED_AT_FROM.into(),
            }
        }
        Some(i) => (scan[i - 1], scan[i]),
    };
    let (mut lo, mut hi) = (lo, hi);
    while hi - lo > limit.tolerance {
        let mid = lo + 0.5 * (hi - lo);
        if !(mid > lo && mid < hi) {
            break; // no representable value between them
        }
        match above(mid) {
            Ok(true) => hi = mid,
            Ok(false) => lo = mid,
            Err(status) => return LimitResult { limit_value: lo, exceeded_value: hi, evaluations, status },
        }
    }
    LimitResult { limit_value: lo, exceeded_value: hi, evaluations, status: "ok".into() }
}

/// How a limit study runs.
#[derive(Debug, Clone)]
pub struct LimitOptions {
    /// The output folder.
    pub out_dir: PathBuf,
    /// Continue from the checkpoints of an interrupted run (see [`run_limit_study`]).
    pub resume: bool,
    /// `--shard K/N` was given (refused).
    pub shard: Option<(usize, usize)>,
}

/// What a limit study did.
#[derive(Debug, Clone)]
pub struct LimitReport {
    /// The combinations searched (rows of the table).
    pub combinations: usize,
    /// Combinations searched by this run (fewer than `combinations` when resuming).
    pub computed: usize,
    /// The runs of every search together.
    pub evaluations: usize,
    /// The runs a plain grid of the scan's resolution would take.
    pub plain_grid_runs: usize,
    /// Combinations whose status is an error (not `ok`, `never exceeded` or `exceeded at from`).
    pub failures: usize,
    /// Track Green's functions computed.
    pub track_builds: usize,
    /// Wall time (s).
    pub wall_s: f64,
    /// The table written.
    pub output: PathBuf,
    /// The chart written, if the study has a numeric axis to draw it against.
    pub chart: Option<PathBuf>,
    /// The table's rows as text, when there are at most [`MAX_PRINTED_ROWS`].
    pub printed: Option<String>,
}

impl LimitReport {
    /// The end-of-run summary: counts, files, and the table when it is short.
    pub fn text(&self, name: &str) -> String {
        let mut s = format!(
            "{name}: {} combinations ({} computed), {} runs (a plain grid at the scan's resolution: {}), {} failed, {} track Green's functions, {:.2} s wall; wrote {}{}",
            self.combinations,
            self.computed,
            self.evaluations,
            self.plain_grid_runs,
            self.failures,
            self.track_builds,
            self.wall_s,
            self.output.display(),
            self.chart.as_ref().map(|c| format!(" and {}", c.display())).unwrap_or_default()
        );
        if let Some(table) = &self.printed {
            s.push('\n');
            s.push_str(table);
        }
        s
    }
}

/// The message refusing `--shard` or `slurm` for a limit study.
pub fn refusal(flag: &str) -> String {
    format!(
        "{flag} does not apply to a limit study: it is not cut into shards (its table is written whole at the end, and `--resume` continues an interrupted run); run it with `wheelflat sweep STUDY` on one machine, without {flag}"
    )
}

/// The schema of `limits.parquet`: every case parameter but the searched one, then the answer.
pub fn schema(limit: &Limit) -> Vec<(String, Kind)> {
    let defaults = Case::default();
    let mut s: Vec<(String, Kind)> = Case::NAMES
        .iter()
        .filter(|n| **n != limit.parameter)
        .map(|n| (n.to_string(), if defaults.get(n).is_some_and(|v| v.is_string()) { Kind::Str } else { Kind::F64 }))
        .collect();
    for name in [LIMIT_VALUE_COLUMN, EXCEEDED_VALUE_COLUMN, EVALUATIONS_COLUMN] {
        s.push((name.to_string(), Kind::F64));
    }
    s.push((STATUS_COLUMN.to_string(), Kind::Str));
    s
}

/// The table: one row per combination, in grid order. A parameter derived from the searched one
/// (a fresh flat's depth from its length, the body mass from the load) is NaN: it has no single
/// value over the search.
pub fn limits_table(study: &Study, limit: &Limit, results: &[LimitResult]) -> Table {
    let columns = schema(limit);
    let cases: Vec<(Map<String, Value>, Map<String, Value>)> = (0..study.count())
        .map(|i| {
            let at = |v| case_at(study, limit, i, v).map(|c| c.to_json()).unwrap_or_default();
            (at(limit.from), at(limit.to))
        })
        .collect();
    let mut t = Table::new();
    for (name, kind) in &columns {
        let cell = |(a, b): &(Map<String, Value>, Map<String, Value>)| -> Value {
            match (a.get(name), b.get(name)) {
                (Some(x), Some(y)) if x == y => x.clone(),
                _ => Value::Null,
            }
        };
        match (name.as_str(), kind) {
            (LIMIT_VALUE_COLUMN, _) => t.push_f64(name, results.iter().map(|r| r.limit_value).collect()),
            (EXCEEDED_VALUE_COLUMN, _) => t.push_f64(name, results.iter().map(|r| r.exceeded_value).collect()),
            (EVALUATIONS_COLUMN, _) => t.push_f64(name, results.iter().map(|r| r.evaluations as f64).collect()),
            (STATUS_COLUMN, _) => t.push_str(name, results.iter().map(|r| r.status.clone()).collect()),
            (_, Kind::F64) => t.push_f64(name, cases.iter().map(|c| cell(c).as_f64().unwrap_or(f64::NAN)).collect()),
            (_, Kind::Str) => {
                t.push_str(name, cases.iter().map(|c| cell(c).as_str().unwrap_or("").to_string()).collect())
            }
        }
    }
    t
}

/// The key-value metadata of `limits.parquet`: a sweep's, and `wheelflat.limit`, the limit block.
pub fn limits_metadata(study: &Study, limit: &Limit) -> Vec<(String, String)> {
    let mut meta = metadata(study);
    meta.push(("wheelflat.limit".to_string(), limit.json.to_string()));
    meta
}

/// The checkpoint folder of a limit study, in its output folder.
pub const PARTS_DIR: &str = "limits.parts";

/// What the checkpoints belong to.
fn manifest(study: &Study) -> Value {
    json!({
        "study": study.json,
        "engine_version": wheelflat_core::VERSION,
        "combinations": study.count(),
        "chunk_combinations": chunk_points(study.count()),
    })
}

/// One saved result: exact (the numbers as their bits; NaN is not JSON).
fn result_json(index: usize, r: &LimitResult) -> Value {
    json!({"combination": index, "limit_value_bits": r.limit_value.to_bits(),
           "exceeded_value_bits": r.exceeded_value.to_bits(), "evaluations": r.evaluations, "status": r.status})
}

fn result_from_json(v: &Value) -> Option<(usize, LimitResult)> {
    Some((
        v.get("combination")?.as_u64()? as usize,
        LimitResult {
            limit_value: f64::from_bits(v.get("limit_value_bits")?.as_u64()?),
            exceeded_value: f64::from_bits(v.get("exceeded_value_bits")?.as_u64()?),
            evaluations: v.get("evaluations")?.as_u64()? as usize,
            status: v.get("status")?.as_str()?.to_string(),
        },
    ))
}

/// The results saved in the checkpoint folder, by combination.
fn saved_results(dir: &Path) -> std::result::Result<HashMap<usize, LimitResult>, SweepError> {
    let mut saved = HashMap::new();
    for entry in std::fs::read_dir(dir).map_err(io_err(dir))? {
        let path = entry.map_err(io_err(dir))?.path();
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        if !(name.starts_with("part-") && name.ends_with(".json")) {
            continue;
        }
        let text = std::fs::read_to_string(&path).map_err(io_err(&path))?;
        let rows: Vec<Value> = serde_json::from_str(&text).unwrap_or_default();
        for row in &rows {
            let (i, r) = result_from_json(row).ok_or_else(|| {
                SweepError::Input(format!(
                    "{} is not a limit checkpoint; delete its folder to start over",
                    path.display()
                ))
            })?;
            saved.insert(i, r);
        }
    }
    Ok(saved)
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> SweepError + '_ {
    move |source| SweepError::Io { path: path.display().to_string(), source }
}

/// Runs a limit study: the searches, `limits.parquet` and `limits.svg`; see the module docs.
///
/// Checkpoints: the combinations are cut into chunks (as a grid's points are) and every finished
/// chunk's results are saved at once in `limits.parts/part-NNNNNN.json` (atomically, exactly),
/// with `limits.parts/manifest.json` recording the study and engine. `--resume` computes only
/// the chunks not saved and writes the same `limits.parquet` as an uninterrupted run; a changed
/// study is refused, as are left-over checkpoints without `--resume`. The checkpoints are removed
/// once the table is written. `--shard` is refused (bad input).
pub fn run_limit_study(study: &Study, opts: &LimitOptions) -> std::result::Result<LimitReport, SweepError> {
    let start = Instant::now();
    let limit = study.limit.as_ref().ok_or_else(|| SweepError::Input("the study has no limit block".into()))?;
    if opts.shard.is_some() {
        return Err(SweepError::Input(refusal("--shard")));
    }
    check_cases(study, limit).map_err(|e| SweepError::Input(e.to_string()))?;
    let dir = &opts.out_dir;
    atomic::check_writable(dir)
        .map_err(|e| SweepError::Input(format!("output folder {} is not writable: {e}", dir.display())))?;
    let output = dir.join(LIMITS_FILE);
    let parts_dir = dir.join(PARTS_DIR);
    let manifest_path = parts_dir.join("manifest.json");
    atomic::remove_stale_temps(&parts_dir);
    atomic::remove_stale_temps(&output);
    let now = manifest(study);
    let meta = limits_metadata(study, limit);
    let mut saved = HashMap::new();
    if opts.resume && output.exists() && !manifest_path.exists() {
        // A finished run: accepted when it is of this study and engine; nothing is computed.
        let (table, old) = crate::table::read_parquet(&output)?;
        check_same_run(&output, &old, &meta)?;
        let col = |n: &str| table.f64s(n).map(<[f64]>::to_vec).unwrap_or_default();
        let (lo, hi, ev) = (col(LIMIT_VALUE_COLUMN), col(EXCEEDED_VALUE_COLUMN), col(EVALUATIONS_COLUMN));
        let status = table.strs(STATUS_COLUMN).map(<[String]>::to_vec).unwrap_or_default();
        for i in 0..table.rows().min(lo.len()).min(hi.len()).min(ev.len()).min(status.len()) {
            let r = LimitResult {
                limit_value: lo[i],
                exceeded_value: hi[i],
                evaluations: ev[i] as usize,
                status: status[i].clone(),
            };
            saved.insert(i, r);
        }
    } else if manifest_path.exists() {
        if !opts.resume {
            return Err(SweepError::Input(format!(
                "{} holds checkpoints of an unfinished limit study: run again with --resume to continue it, or delete that folder to start over",
                parts_dir.display()
            )));
        }
        let text = std::fs::read_to_string(&manifest_path).map_err(io_err(&manifest_path))?;
        let expected = now.to_string();
        if text.trim() != expected.as_str() {
            return Err(SweepError::Input(format!(
                "cannot resume: the study or engine has changed since the checkpoints in {} were written; delete that folder to start over",
                parts_dir.display()
            )));
        }
        saved = saved_results(&parts_dir)?;
    } else {
        if parts_dir.exists() {
            std::fs::remove_dir_all(&parts_dir).map_err(io_err(&parts_dir))?;
        }
        std::fs::create_dir_all(&parts_dir).map_err(io_err(&parts_dir))?;
        atomic::write_atomic(&manifest_path, now.to_string().as_bytes()).map_err(io_err(&manifest_path))?;
    }
    let count = study.count();
    let finished = saved.len() >= count && (0..count).all(|i| saved.contains_key(&i));
    let todo: Vec<std::ops::Range<usize>> =
        chunks(count).into_iter().filter(|r| !r.clone().all(|i| saved.contains_key(&i))).collect();
    let cache = GreenCache::new();
    if !todo.is_empty() {
        // The scan's plans, built in parallel before the searches (half the cache: the rest on demand).
        let scan = limit.scan_values();
        let points = scan.iter().flat_map(|&v| (0..study.count()).map(move |index| (index, v)));
        let cases = points.filter_map(|(index, v)| case_at(study, limit, index, v).and_then(|c| c.resolve()).ok());
        cache.prepare(cases, crate::cache::MAX_MOVING_ENTRIES / 2);
    }
    let computed: Vec<(usize, LimitResult)> = todo
        .par_iter()
        .map(|range| -> std::result::Result<Vec<(usize, LimitResult)>, SweepError> {
            let results: Vec<(usize, LimitResult)> =
                range.clone().map(|i| (i, search(study, limit, &cache, i))).collect();
            let rows: Vec<Value> = results.iter().map(|(i, r)| result_json(*i, r)).collect();
            let part = parts_dir.join(format!("part-{:06}.json", range.start));
            atomic::write_atomic(&part, Value::Array(rows).to_string().as_bytes()).map_err(io_err(&part))?;
            Ok(results)
        })
        .collect::<std::result::Result<Vec<_>, _>>()?
        .into_iter()
        .flatten()
        .collect();
    let computed_combinations = computed.len();
    saved.extend(computed);
    let results: Vec<LimitResult> = (0..count)
        .map(|i| saved.remove(&i).ok_or_else(|| SweepError::Input(format!("combination {i} was not computed"))))
        .collect::<std::result::Result<_, _>>()?;
    let table = limits_table(study, limit, &results);
    if !finished {
        write_parquet(&output, &table, &meta, table.rows().max(1))?;
    }
    let chart = dir.join(LIMITS_CHART);
    let chart = limits_svg(&chart, study, limit, &table)
        .map_err(|e| SweepError::Io {
            path: chart.display().to_string(),
            source: std::io::Error::other(e.to_string()),
        })?
        .then_some(chart);
    if parts_dir.exists() {
        // Retired in one atomic step (a rename), then deleted, as a sweep's checkpoints are.
        let retired = atomic::temp_path(&parts_dir);
        std::fs::rename(&parts_dir, &retired).map_err(io_err(&parts_dir))?;
        std::fs::remove_dir_all(&retired).map_err(io_err(&retired))?;
    }
    let failures =
        results.iter().filter(|r| !["ok", NEVER_EXCEEDED, EXCEEDED_AT_FROM].contains(&r.status.as_str())).count();
    Ok(LimitReport {
        combinations: results.len(),
        computed: computed_combinations,
        evaluations: results.iter().map(|r| r.evaluations).sum(),
        plain_grid_runs: limit.plain_grid_runs(study),
        failures,
        track_builds: cache.track_builds(),
        wall_s: start.elapsed().as_secs_f64(),
        output,
        chart,
        printed: (results.len() <= MAX_PRINTED_ROWS).then(|| table_text(study, limit, &table)),
    })
}

/// The swept names the chart and the printed table show: the first name of each axis (a zip
/// group's other names vary with it).
fn axis_names(study: &Study) -> Vec<String> {
    study.axes.iter().map(|a| a.names[0].clone()).collect()
}

/// A value of column `name` at `row`, in its display unit.
fn shown(table: &Table, name: &str, row: usize) -> String {
    match table.column(name) {
        Some(Column::F64(v)) => unit(name).show(v[row]),
        Some(Column::Str(v)) => v[row].clone(),
        None => String::new(),
    }
}

/// `limit` against the first numeric axis, one line per combination of the others. Returns
/// false (and draws nothing) when the study has no numeric axis or no combination has a limit.
pub fn limits_svg(
    path: &Path,
    study: &Study,
    limit: &Limit,
    table: &Table,
) -> std::result::Result<bool, plot::PlotError> {
    let names = axis_names(study);
    let Some(x_name) = names.iter().find(|n| matches!(table.column(n), Some(Column::F64(_)))) else {
        return Ok(false);
    };
    let (xs, ys, status) = (
        table.f64s(x_name).expect("numeric"),
        table.f64s(LIMIT_VALUE_COLUMN).expect("written"),
        table.strs(STATUS_COLUMN).expect("written"),
    );
    let (xu, yu) = (unit(x_name), unit(&limit.parameter));
    let others: Vec<&String> = names.iter().filter(|n| *n != x_name).collect();
    let mut series: Vec<Series> = Vec::new();
    for r in 0..table.rows() {
        let label = if others.is_empty() {
            format!("{} limit", yu.words)
        } else {
            others.iter().map(|n| format!("{} = {}", unit(n).words, shown(table, n, r))).collect::<Vec<_>>().join(", ")
        };
        let i = match series.iter().position(|s| s.label == label) {
            Some(i) => i,
            None => {
                series.push(Series { label, x: Vec::new(), y: Vec::new() });
                series.len() - 1
            }
        };
        let y = if ["ok", NEVER_EXCEEDED].contains(&status[r].as_str()) { ys[r] * yu.scale } else { f64::NAN };
        series[i].x.push(xs[r] * xu.scale);
        series[i].y.push(y);
    }
    if series.iter().all(|s| s.y.iter().all(|y| !y.is_finite())) {
        return Ok(false);
    }
    let mut notes = Vec::new();
    if status.iter().any(|s| s == NEVER_EXCEEDED) {
        notes.push(format!("never exceeded: drawn at {}", yu.show(limit.to)));
    }
    if status.iter().any(|s| s == EXCEEDED_AT_FROM) {
        notes.push(format!("exceeded at {}: not drawn", yu.show(limit.from)));
    }
    let title = format!(
        "{}: highest {} with {} ≤ {}",
        study.name,
        yu.words,
        limit.field,
        unit(&limit.field).show(limit.threshold)
    );
    let y_desc = format!("{} limit ({})", yu.words, yu.unit);
    plot::lines_svg(path, &title, (&xu.label(), &y_desc), &series, &notes)?;
    Ok(true)
}

/// The table as aligned text: the axes (display units), then the answer.
pub fn table_text(study: &Study, limit: &Limit, table: &Table) -> String {
    let names = axis_names(study);
    let pu = unit(&limit.parameter);
    let mut header: Vec<String> = names.iter().map(|n| unit(n).label()).collect();
    header.extend([
        format!("{LIMIT_VALUE_COLUMN} ({})", pu.unit),
        format!("{EXCEEDED_VALUE_COLUMN} ({})", pu.unit),
        EVALUATIONS_COLUMN.to_string(),
        STATUS_COLUMN.to_string(),
    ]);
    let value = |name: &str, r: usize| -> String {
        let v = table.f64s(name).expect("written")[r];
        if v.is_nan() {
            "-".into()
        } else {
            format_number(v * pu.scale)
        }
    };
    let mut rows = vec![header];
    for r in 0..table.rows() {
        let mut row: Vec<String> = names
            .iter()
            .map(|n| match table.column(n) {
                Some(Column::F64(v)) => format_number(v[r] * unit(n).scale),
                _ => shown(table, n, r),
            })
            .collect();
        row.push(value(LIMIT_VALUE_COLUMN, r));
        row.push(value(EXCEEDED_VALUE_COLUMN, r));
        row.push(format!("{}", table.f64s(EVALUATIONS_COLUMN).expect("written")[r]));
        row.push(table.strs(STATUS_COLUMN).expect("written")[r].clone());
        rows.push(row);
    }
    let widths: Vec<usize> =
        (0..rows[0].len()).map(|c| rows.iter().map(|r| r[c].chars().count()).max().unwrap_or(0)).collect();
    rows.iter()
        .map(|r| {
            r.iter().zip(&widths).map(|(s, w)| format!("{s:>w$}")).collect::<Vec<_>>().join("  ").trim_end().to_string()
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limit(block: &str) -> std::result::Result<Study, Error> {
        Study::from_json_str(&format!(r#"{{"name":"l","grid":{{"static_load_n":[44000,100000]}},"limit":{block}}}"#))
    }

    const GOOD: &str = r#"{"parameter":"speed_m_s","from":5,"to":7,"resolution":0.5,"tolerance":0.05,"field":"peak_force_n","threshold":350000}"#;

    #[test]
    fn scan_values_end_at_to() {
        let s = limit(GOOD).unwrap();
        assert_eq!(s.limit.as_ref().unwrap().scan_values(), vec![5.0, 5.5, 6.0, 6.5, 7.0]);
        let s = limit(&GOOD.replace("\"to\":7", "\"to\":6.8")).unwrap();
        assert_eq!(s.limit.as_ref().unwrap().scan_values(), vec![5.0, 5.5, 6.0, 6.5, 6.8]);
        let s = limit(&GOOD.replace("\"resolution\":0.5", "\"resolution\":0.1")).unwrap();
        let v = s.limit.as_ref().unwrap().scan_values();
        assert_eq!((v.len(), v[3], *v.last().unwrap()), (21, 5.3, 7.0));
        assert_eq!(s.limit.as_ref().unwrap().plain_grid_runs(&s), 42);
    }

    #[test]
    fn bad_limit_blocks_name_the_field() {
        let field = |from: &str, to: &str| limit(&GOOD.replace(from, to)).unwrap_err().field().map(String::from);
        let f = |s: &str| Some(s.to_string());
        assert_eq!(field("\"field\":\"peak_force_n\"", "\"field\":\"peak_forse_n\""), f("limit.field"));
        assert_eq!(field("\"parameter\":\"speed_m_s\"", "\"parameter\":\"static_load_n\""), f("limit.parameter"));
        assert_eq!(field("\"parameter\":\"speed_m_s\"", "\"parameter\":\"vehicle_model\""), f("limit.parameter"));
        assert_eq!(field("\"parameter\":\"speed_m_s\"", "\"parameter\":\"flat_passages\""), f("limit.parameter"));
        assert_eq!(field("\"parameter\":\"speed_m_s\"", "\"parameter\":\"sped_m_s\""), f("limit.parameter"));
        assert_eq!(field("\"from\":5", "\"from\":7"), f("limit.to"));
        assert_eq!(field("\"resolution\":0.5", "\"resolution\":0"), f("limit.resolution"));
        assert_eq!(field("\"tolerance\":0.05", "\"tolerance\":-1"), f("limit.tolerance"));
        assert_eq!(field("\"tolerance\":0.05", "\"tolerance\":0.6"), f("limit.tolerance"));
        assert_eq!(field("\"threshold\":350000", "\"threshold\":\"high\""), f("limit.threshold"));
        assert_eq!(field("\"threshold\":350000", "\"treshold\":350000"), f("limit.treshold"));
        assert_eq!(field(GOOD, "[1]"), f("limit"));
        let msg = limit(&GOOD.replace("\"treshold\"", "x").replace("\"threshold\"", "\"treshold\"")).unwrap_err();
        assert!(msg.to_string().contains("did you mean `threshold`"), "{msg}");
    }
}

#[cfg(test)]
mod properties {
    use super::*;
    use proptest::prelude::*;

    /// Numbers at the edges as well as ordinary ones.
    fn number() -> impl Strategy<Value = f64> {
        prop_oneof![
            -100.0..100.0f64,
            1e-12..1e-3f64,
            prop::sample::select(vec![0.0, -0.0, 1e-300, 5e-324, 1e300, f64::MAX, f64::MIN, 1.0, 50.0]),
        ]
    }

    proptest! {
        /// No limit block panics the parser; an accepted one scans from `from` upwards, strictly
        /// increasing, ending at `to`, within the study's point budget.
        #[test]
        fn limit_blocks_parse_or_refuse_and_scans_are_sound(
            from in number(), to in number(), resolution in number(), tolerance in number(), threshold in number()
        ) {
            let block = json!({"parameter": "speed_m_s", "from": from, "to": to, "resolution": resolution,
                               "tolerance": tolerance, "field": "peak_force_n", "threshold": threshold});
            let study = json!({"name": "p", "max_points": 100_000, "grid": {"static_load_n": [44000, 100000]},
                               "limit": block});
            if let Ok(s) = Study::from_json(study) {
                let l = s.limit.as_ref().unwrap();
                let scan = l.scan_values();
                prop_assert!(!scan.is_empty() && scan.len() * 2 <= 100_000 + 4);
                prop_assert_eq!(scan[0], from);
                prop_assert_eq!(*scan.last().unwrap(), to);
                prop_assert!(scan.windows(2).all(|w| w[0] < w[1]), "{:?}", &scan[..scan.len().min(5)]);
                prop_assert!(l.tolerance <= l.resolution && l.tolerance > 0.0 && l.to > l.from);
            }
        }
    }
}
