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

use crate::cache::{GreenCache, PrepareInParallel};
use crate::columns::POINT_COLUMN;
pub use crate::columns::{
    Status, EVALUATIONS_COLUMN, EXCEEDED_AT_FROM, EXCEEDED_VALUE_COLUMN, LIMIT_VALUE_COLUMN, NEVER_EXCEEDED,
    STATUS_COLUMN,
};
use crate::engine::{guarded, solve_point};
use crate::error::SweepError;
use crate::job::fault::Fault;
pub use crate::job::Control;
use crate::job::{check_same_run, chunks, manifest, Job, JobSpec, Parts, Start, Tally};
use crate::plot::{self, Series};
use crate::study::{metadata, Study};
pub use crate::study::{Limit, LIMIT_KEYS};
use crate::table::{read_parquet, write_parquet, Column, Kind, Table};
use crate::units::{format_number, unit};
use rayon::prelude::*;
use serde_json::{json, Map, Value};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;
use wheelflat_core::error::Shown;
use wheelflat_core::{Case, Error, Result};

/// The limit table's file name.
pub const LIMITS_FILE: &str = "limits.parquet";
/// The limit chart's file name.
pub const LIMITS_CHART: &str = "limits.svg";
/// The end-of-run summary prints the table when it has at most this many rows.
pub const MAX_PRINTED_ROWS: usize = 20;

/// One combination's answer.
#[derive(Debug, Clone, PartialEq)]
pub struct LimitResult {
    /// The highest value found at or below the threshold, every scan value below it also so.
    pub limit_value: f64,
    /// The lowest value found above the threshold.
    pub exceeded_value: f64,
    /// The runs the search took.
    pub evaluations: usize,
    /// [`Status::Ok`], [`Status::NeverExceeded`], [`Status::ExceededAtFrom`], or the error.
    pub status: Status,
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
                    allowed: format!("{allowed} (searching {} = {})", limit.parameter, v.shown()),
                },
                other => other,
            })?;
        }
    }
    Ok(())
}

/// The track loads a search computes: only those its field reads (a search reads nothing else of
/// a summary), so a limit on the contact force computes none.
pub fn search_loads(limit: &Limit) -> wheelflat_core::LoadSet {
    wheelflat_core::LoadSet::for_summary_fields(&[&limit.field]).expect("a limit's field is a summary field")
}

/// Searches one combination, with the loads of the cache's plans ([`search_loads`] when the
/// cache is made for it).
pub fn search(study: &Study, limit: &Limit, cache: &GreenCache, index: usize) -> LimitResult {
    let k = limit.field_index();
    let fault = Fault::from_env().unwrap_or_default();
    let mut evaluations = 0;
    let mut above = |v: f64| -> std::result::Result<bool, Status> {
        evaluations += 1;
        let at = || format!("{} = {}", limit.parameter, v.shown());
        let case = case_at(study, limit, index, v).map_err(|e| Status::Failed(e.to_string()))?;
        let summary = guarded(|| {
            fault.at_point(index);
            solve_point(cache, &case)
        })
        .map_err(|e| Status::Failed(format!("{}: {e}", at())))?;
        let x = summary.values()[k];
        if x.is_nan() {
            return Err(Status::Failed(format!("{}: {} is NaN", at(), limit.field)));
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
                status: Status::NeverExceeded,
            }
        }
        Some(0) => {
            return LimitResult {
                limit_value: f64::NAN,
                exceeded_value: limit.from,
                evaluations,
                status: Status::ExceededAtFrom,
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
    LimitResult { limit_value: lo, exceeded_value: hi, evaluations, status: Status::Ok }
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
        .map(|n| (n.to_string(), if crate::sweep::text_column(&defaults, n) { Kind::Str } else { Kind::F64 }))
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
            (STATUS_COLUMN, _) => t.push_str(name, results.iter().map(|r| r.status.as_str().to_string()).collect()),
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

/// The columns of a limit study's checkpoint part: the combination, then its answer, exact.
fn part_table(indices: std::ops::Range<usize>, results: &[LimitResult]) -> Table {
    let mut t = Table::new();
    t.push_f64(POINT_COLUMN, indices.map(|i| i as f64).collect());
    t.push_f64(LIMIT_VALUE_COLUMN, results.iter().map(|r| r.limit_value).collect());
    t.push_f64(EXCEEDED_VALUE_COLUMN, results.iter().map(|r| r.exceeded_value).collect());
    t.push_f64(EVALUATIONS_COLUMN, results.iter().map(|r| r.evaluations as f64).collect());
    t.push_str(STATUS_COLUMN, results.iter().map(|r| r.status.as_str().to_string()).collect());
    t
}

/// The answers a table holds (a checkpoint part, or a finished `limits.parquet`), in its row order.
fn results_of(table: &Table) -> Vec<LimitResult> {
    let col = |n: &str| table.f64s(n).map(<[f64]>::to_vec).unwrap_or_default();
    let (lo, hi, ev) = (col(LIMIT_VALUE_COLUMN), col(EXCEEDED_VALUE_COLUMN), col(EVALUATIONS_COLUMN));
    let status = table.strs(STATUS_COLUMN).map(<[String]>::to_vec).unwrap_or_default();
    let rows = table.rows().min(lo.len()).min(hi.len()).min(ev.len()).min(status.len());
    (0..rows)
        .map(|i| LimitResult {
            limit_value: lo[i],
            exceeded_value: hi[i],
            evaluations: ev[i] as usize,
            status: Status::parse(&status[i]),
        })
        .collect()
}

/// Runs a limit study: the searches, `limits.parquet` and `limits.svg`; see the module docs.
///
/// It is a job of the shared runner ([`crate::job`]), as a sweep is: it holds the lock of
/// `limits.parquet` while it runs (a second run on the folder is refused, bad input), the
/// combinations are cut into chunks (as a grid's points are) and every finished chunk's results
/// are saved at once as a checkpoint part in `limits.parts/` (Parquet, exactly), with the
/// manifest recording the study and engine. `--resume` computes only the chunks not saved and
/// writes the same `limits.parquet` as an uninterrupted run; a changed study is refused, as are
/// left-over checkpoints without `--resume`. The checkpoints are removed once the table is
/// written. `--shard` is refused (bad input).
pub fn run_limit_study(study: &Study, opts: &LimitOptions) -> std::result::Result<LimitReport, SweepError> {
    run_limit_study_with(study, opts, Control::default())
}

/// [`run_limit_study`], watched and stoppable through `control` ([`Control`]; progress counts
/// combinations): a cancelled run saves its finished chunks and ends with
/// [`SweepError::Cancelled`], a folder `resume` continues. What the Python binding's
/// `wheelflat.limit(study, out=...)` does.
pub fn run_limit_study_with(
    study: &Study,
    opts: &LimitOptions,
    control: Control,
) -> std::result::Result<LimitReport, SweepError> {
    let start = Instant::now();
    let limit = study.limit.as_ref().ok_or_else(|| SweepError::Input("the study has no limit block".into()))?;
    if opts.shard.is_some() {
        return Err(SweepError::Input(refusal("--shard")));
    }
    check_cases(study, limit).map_err(|e| SweepError::Input(e.to_string()))?;
    let spec = JobSpec {
        dir: &opts.out_dir,
        output: LIMITS_FILE.to_string(),
        parts: PARTS_DIR.to_string(),
        manifest: manifest(study, None),
        resume: opts.resume,
        what: "limit study",
    };
    let (job, how) = Job::open(&spec)?;
    let output = job.output().to_path_buf();
    let meta = limits_metadata(study, limit);
    let count = study.count();
    let all = chunks(count);
    let mut saved: HashMap<usize, LimitResult> = HashMap::new();
    let parts = Parts::new(job.parts_dir(), &all, &meta);
    match how {
        Start::Finished => {
            // A finished run: accepted when it is of this study and engine; nothing is computed.
            let (table, old) = read_parquet(&output)?;
            check_same_run(&output, &old, &meta)?;
            saved.extend(results_of(&table).into_iter().enumerate());
        }
        Start::Run => {
            for (c, path) in parts.saved()? {
                let rows = results_of(&parts.read(&path, c)?);
                saved.extend(all[c].clone().zip(rows));
            }
        }
    }
    let finished = how == Start::Finished && (0..count).all(|i| saved.contains_key(&i));
    let todo: Vec<usize> = (0..all.len()).filter(|&c| !all[c].clone().all(|i| saved.contains_key(&i))).collect();
    let cache = GreenCache::for_loads(search_loads(limit));
    if !todo.is_empty() {
        prepare_scan(study, limit, &cache, control);
    }
    let tally = Tally::new(control, count - todo.iter().map(|&c| all[c].len()).sum::<usize>(), count, None);
    // Chunks of combinations in parallel, each saved as its own checkpoint part once searched.
    let computed: Vec<(usize, LimitResult)> = todo
        .par_iter()
        .map(|&c| -> std::result::Result<Vec<(usize, LimitResult)>, SweepError> {
            let range = all[c].clone();
            let results = search_chunk(study, limit, &cache, range.clone(), &tally).ok_or(SweepError::Cancelled)?;
            parts.save(&mut [(c, &part_table(range.clone(), &results))])?;
            Ok(range.zip(results).collect())
        })
        .collect::<std::result::Result<Vec<_>, _>>()?
        .into_iter()
        .flatten()
        .collect();
    drop(tally);
    let computed_combinations = computed.len();
    saved.extend(computed);
    let results: Vec<LimitResult> = (0..count)
        .map(|i| saved.remove(&i).ok_or_else(|| SweepError::Input(format!("combination {i} was not computed"))))
        .collect::<std::result::Result<_, _>>()?;
    let table = limits_table(study, limit, &results);
    if !finished {
        write_parquet(&output, &table, &meta, table.rows().max(1))?;
    }
    let chart = opts.out_dir.join(LIMITS_CHART);
    let chart = limits_svg(&chart, study, limit, &table)?.then_some(chart);
    job.retire()?;
    drop(job); // the lock, held until the chart is written
    let failures = results.iter().filter(|r| r.status.is_failure()).count();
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

/// Runs a limit study in memory and returns its table: the rows `limits.parquet` would hold, the
/// same bits, with nothing written to disk. Watched and stoppable through `control`; a cancelled
/// run returns [`SweepError::Cancelled`] and keeps nothing. What the Python binding's
/// `wheelflat.limit(study)` does.
pub fn limit_table(study: &Study, control: Control) -> std::result::Result<Table, SweepError> {
    let limit = study.limit.as_ref().ok_or_else(|| SweepError::Input("the study has no limit block".into()))?;
    check_cases(study, limit).map_err(|e| SweepError::Input(e.to_string()))?;
    let all = chunks(study.count());
    let cache = GreenCache::for_loads(search_loads(limit));
    prepare_scan(study, limit, &cache, control);
    let tally = Tally::new(control, 0, study.count(), None);
    let results: Option<Vec<Vec<LimitResult>>> =
        all.par_iter().map(|range| search_chunk(study, limit, &cache, range.clone(), &tally)).collect();
    let results: Vec<LimitResult> = results.ok_or(SweepError::Cancelled)?.into_iter().flatten().collect();
    Ok(limits_table(study, limit, &results))
}

/// The scan's plans, built in parallel before the searches (half the cache: the rest on demand),
/// unless the run is cancelled meanwhile.
fn prepare_scan(study: &Study, limit: &Limit, cache: &GreenCache, control: Control) {
    let scan = limit.scan_values();
    let points = scan.iter().flat_map(|&v| (0..study.count()).map(move |index| (index, v)));
    let cases = points.filter_map(|(index, v)| case_at(study, limit, index, v).and_then(|c| c.resolve()).ok());
    let fault = Fault::from_env().unwrap_or_default();
    cache.prepare_unless(cases, crate::cache::MAX_MOVING_ENTRIES / 2, &|k| {
        fault.at_plan(k);
        control.cancelled()
    });
}

/// The searches of the combinations `range` (one chunk), or `None` when the run is cancelled
/// before one of them.
fn search_chunk(
    study: &Study,
    limit: &Limit,
    cache: &GreenCache,
    range: std::ops::Range<usize>,
    tally: &Tally,
) -> Option<Vec<LimitResult>> {
    let mut results = Vec::with_capacity(range.len());
    for i in range {
        if tally.cancelled() {
            return None;
        }
        results.push(search(study, limit, cache, i));
        tally.one_done();
    }
    Some(results)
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
        let drawn = matches!(Status::parse(&status[r]), Status::Ok | Status::NeverExceeded);
        let y = if drawn { ys[r] * yu.scale } else { f64::NAN };
        series[i].x.push(xs[r] * xu.scale);
        series[i].y.push(y);
    }
    if series.iter().all(|s| s.y.iter().all(|y| !y.is_finite())) {
        return Ok(false);
    }
    let mut notes = Vec::new();
    if status.iter().any(|s| Status::parse(s) == Status::NeverExceeded) {
        notes.push(format!("never exceeded: drawn at {}", yu.show(limit.to)));
    }
    if status.iter().any(|s| Status::parse(s) == Status::ExceededAtFrom) {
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
