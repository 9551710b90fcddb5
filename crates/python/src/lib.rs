//! `wheelflat._wheelflat`: the wheelflat engine as a Python extension module (pyo3, stable ABI).
//!
//! The Python package `wheelflat` (python/wheelflat/__init__.py) is the interface a user sees; this
//! module is its thin native half. Inputs cross as JSON text (a case or study file's text, or
//! Python's `json.dumps` of a dict, exact for floats), so the engine's own parser checks them,
//! duplicate keys and all, and its messages reach Python unchanged. Outputs cross as NumPy arrays
//! (the float columns) and lists of `str`, which the Python side wraps as a `pyarrow.Table`.
//!
//! The key design decision: every computation runs with the GIL released, on the engine's own
//! thread pool, while the calling thread stays in Python. It waits for the workers' chunks in
//! slices of [`POLL`], and between them reports progress and checks for signals, so Ctrl-C (or an
//! exception raised by a progress callback) stops a sweep within a point's time: the workers see a
//! cancel flag before each point. A sweep with an output folder saves its chunks as checkpoint
//! parts as they come, exactly as the binary does, then lets `wheelflat_sweep` assemble the folder
//! (`peaks.parquet`, the dataset, the charts) from them: an interrupted sweep leaves a folder that
//! `resume=True` (or `wheelflat sweep --resume`) continues, and a finished one the binary's bytes.

use numpy::PyArray1;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde_json::{json, Map, Value};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{mpsc, Mutex};
use std::time::{Duration, Instant};
use wheelflat_core::{Case, Error, History, Summary};
use wheelflat_sweep::cache::{GreenCache, MAX_MOVING_ENTRIES};
use wheelflat_sweep::limit::{self as limits, LimitOptions, LimitResult};
use wheelflat_sweep::study::Study;
use wheelflat_sweep::sweep::{
    chunk_points, chunks, metadata, output_name, run_sweep_and_finish, schema, solve_point, Parts, SweepError,
    SweepOptions, PART_POINTS, POINT_COLUMN, REQUESTED_PASSAGES_COLUMN, STATUS_COLUMN,
};
use wheelflat_sweep::table::{read_parquet, write_parquet, Column, Kind, Table};
use wheelflat_sweep::{atomic, error_chain, lock::OutputLock, outputs};

pyo3::create_exception!(
    _wheelflat,
    InputError,
    PyValueError,
    "Bad input: a case, a study or an argument the engine refuses. The message names the parameter, its value and what is allowed."
);
pyo3::create_exception!(
    _wheelflat,
    RunError,
    PyRuntimeError,
    "A valid input whose run failed: the contact solve did not converge, the response diverged, or files could not be written."
);

/// How long the calling thread waits for the workers between two looks at Python (signals,
/// progress).
const POLL: Duration = Duration::from_millis(50);

/// Bad input, with the engine's message.
fn input(message: impl Into<String>) -> PyErr {
    InputError::new_err(message.into())
}

/// A core error: bad input, or a failed run; `origin` (a file) prefixes the message as the binary
/// does.
fn core_err(origin: Option<&str>, e: Error) -> PyErr {
    let message = match origin {
        Some(o) => format!("{o}: {e}"),
        None => e.to_string(),
    };
    if e.is_input_error() {
        InputError::new_err(message)
    } else {
        RunError::new_err(message)
    }
}

/// A sweep crate error, as the binary reports it.
fn sweep_err(origin: Option<&str>, e: SweepError) -> PyErr {
    match e {
        SweepError::Input(m) => input(origin.map_or(m.clone(), |o| format!("{o}: {m}"))),
        e if e.is_input_error() => input(error_chain(&e)),
        e => RunError::new_err(error_chain(&e)),
    }
}

/// A case from a case file's text (or the defaults), then keyword overrides (a JSON object's text).
fn build_case(case_text: Option<&str>, origin: Option<&str>, overrides: Option<&str>) -> PyResult<Case> {
    let mut case = match case_text {
        Some(text) => Case::from_json_str(text).map_err(|e| core_err(origin, e))?,
        None => Case::default(),
    };
    if let Some(text) = overrides {
        let value = wheelflat_core::json::parse(text).map_err(|e| core_err(None, e))?;
        let map = value.as_object().ok_or_else(|| input("keyword parameters: expected an object"))?;
        case.apply(map).map_err(|e| core_err(None, e))?;
    }
    case.resolve().map_err(|e| core_err(origin, e))?;
    Ok(case)
}

/// A history's columns for Python: `[(name, array)]`.
type Columns<'py> = Vec<(&'static str, Bound<'py, PyArray1<f64>>)>;

/// Runs one case: `(summary.json's text, [(column, array)] of the history)`.
#[pyfunction]
#[pyo3(signature = (case_text, origin, overrides))]
fn simulate<'py>(
    py: Python<'py>,
    case_text: Option<&str>,
    origin: Option<&str>,
    overrides: Option<&str>,
) -> PyResult<(String, Columns<'py>)> {
    let case = build_case(case_text, origin, overrides)?;
    let solution = py
        .detach(|| {
            let (problem, method) = case.resolve()?;
            wheelflat_core::solve(&problem, &method)
        })
        .map_err(|e| core_err(origin, e))?;
    let summary = outputs::summary_json(&case, &solution.summary).to_string();
    let columns = history_columns(solution.history).into_iter().map(|(n, v)| (n, PyArray1::from_vec(py, v))).collect();
    Ok((summary, columns))
}

/// The history's columns, moved out (NumPy takes the vectors as they are: copying 13 fresh
/// columns of a 1.5 s run cost 2 to 9 ms of page faults, more than the budget of the call), named
/// and ordered as [`History::columns`] (history.parquet's columns). Exhaustive: a column added
/// to `History` does not compile until it is listed here. (The core could offer this as
/// `History::into_columns`.)
fn history_columns(history: History) -> Vec<(&'static str, Vec<f64>)> {
    let names: Vec<&'static str> = history.columns().iter().map(|(n, _)| *n).collect();
    let History {
        t_s,
        contact_force_n,
        wheel_displacement_m,
        body_displacement_m,
        rail_displacement_m,
        flat_drop_m,
        hertz_deflection_m,
        rail_bending_moment_nm,
        sleeper_displacement_m,
        pad_force_n_m,
        ballast_force_n_m,
        rail_seat_force_n,
        sleeper_ballast_force_n,
    } = history;
    let columns = [
        ("t_s", t_s),
        ("contact_force_n", contact_force_n),
        ("wheel_displacement_m", wheel_displacement_m),
        ("body_displacement_m", body_displacement_m),
        ("rail_displacement_m", rail_displacement_m),
        ("flat_drop_m", flat_drop_m),
        ("hertz_deflection_m", hertz_deflection_m),
        ("rail_bending_moment_nm", rail_bending_moment_nm),
        ("sleeper_displacement_m", sleeper_displacement_m),
        ("pad_force_n_m", pad_force_n_m),
        ("ballast_force_n_m", ballast_force_n_m),
        ("rail_seat_force_n", rail_seat_force_n),
        ("sleeper_ballast_force_n", sleeper_ballast_force_n),
    ];
    assert!(columns.iter().map(|(n, _)| *n).eq(names), "the history's columns in History::columns' order");
    columns.into()
}

/// The engine's own cost of one case, for the benchmark: the median wall time (s) of `repeats`
/// resolves and solves, no Python in between.
#[pyfunction]
fn solve_seconds(py: Python<'_>, case_text: Option<&str>, repeats: usize) -> PyResult<f64> {
    let case = build_case(case_text, None, None)?;
    py.detach(|| {
        let mut times: Vec<f64> = (0..repeats.max(1))
            .map(|_| {
                let start = Instant::now();
                let (problem, method) = case.resolve()?;
                std::hint::black_box(wheelflat_core::solve(&problem, &method)?);
                Ok(start.elapsed().as_secs_f64())
            })
            .collect::<Result<_, Error>>()?;
        times.sort_by(f64::total_cmp);
        Ok(times[times.len() / 2])
    })
    .map_err(|e| core_err(None, e))
}

/// The track's Green's functions of a case: `{t_s, green_m_n_s, moving_green_m_n_s}` (what
/// `wheelflat green` writes in green.parquet), for a force at `bay_position_m` on sleepers.
#[pyfunction]
#[pyo3(signature = (case_text, origin, overrides, bay_position_m))]
fn green<'py>(
    py: Python<'py>,
    case_text: Option<&str>,
    origin: Option<&str>,
    overrides: Option<&str>,
    bay_position_m: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let case = build_case(case_text, origin, overrides)?;
    let (problem, method) = case.resolve().map_err(|e| core_err(origin, e))?;
    let samples = match problem.track.support {
        wheelflat_core::Support::Discrete(sleepers) => {
            use wheelflat_core::track::discrete::{DiscreteTrack, FrequencyGrid, FrequencyRule};
            let d = sleepers.sleeper_spacing_m;
            let xi = bay_position_m.unwrap_or(0.0);
            if !(xi.is_finite() && (0.0..d).contains(&xi)) {
                return Err(input(format!("bay_position_m = {xi}: must be in [0, sleeper_spacing_m) = [0, {d}) m")));
            }
            py.detach(|| -> Result<outputs::GreenSamples, Error> {
                // As `wheelflat green` on sleepers (wheelflat_sweep::outputs::write_green_discrete).
                let track = DiscreteTrack::new(problem.track, d, 0.0)?;
                let grid = FrequencyGrid {
                    max_frequency_hz: method.green_max_frequency_hz,
                    frequency_step_hz: method.green_frequency_step_hz,
                    rule: FrequencyRule::EdgeCorrected,
                };
                let (dt, horizon) = (method.time_step_s, method.green_horizon_s);
                let point = track.moving_green(0.0, dt, horizon, &grid, &[xi])?.samples.remove(0);
                let moving = track.moving_green(problem.speed_m_s, dt, horizon, &grid, &[xi])?.samples.remove(0);
                let t_s = (0..point.len()).map(|k| k as f64 * dt).collect();
                Ok(outputs::GreenSamples { t_s, green_m_n_s: point, moving_green_m_n_s: moving })
            })
            .map_err(|e| core_err(origin, e))?
        }
        _ => {
            if let Some(x) = bay_position_m {
                return Err(input(format!("bay_position_m = {x}: only for a case with support = \"discrete\"")));
            }
            py.detach(|| outputs::GreenSamples::new(&problem, &method))
        }
    };
    let out = PyDict::new(py);
    out.set_item("t_s", PyArray1::from_vec(py, samples.t_s))?;
    out.set_item("green_m_n_s", PyArray1::from_vec(py, samples.green_m_n_s))?;
    out.set_item("moving_green_m_n_s", PyArray1::from_vec(py, samples.moving_green_m_n_s))?;
    Ok(out)
}

/// Every case parameter's meaning as its doc comment in core's `case_params!` table (case.rs), read
/// from that file when this module is compiled: (name, meaning).
fn parameter_docs() -> Vec<(String, String)> {
    const CASE_RS: &str = include_str!("../../core/src/case.rs");
    let table = CASE_RS.split("case_params! {").nth(1).unwrap_or("");
    let table = table.split("\n}").next().unwrap_or("");
    let mut docs = Vec::new();
    let mut doc = String::new();
    for line in table.lines().map(str::trim) {
        if let Some(text) = line.strip_prefix("///") {
            if !doc.is_empty() {
                doc.push(' ');
            }
            doc.push_str(text.trim());
        } else if let Some((name, _)) = line.split_once(':') {
            if !name.is_empty() && name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
                docs.push((name.to_string(), std::mem::take(&mut doc)));
            }
        }
    }
    docs
}

/// A parameter's SI unit, read from its name's suffix (names carry their unit).
fn si_unit(name: &str) -> &'static str {
    const SUFFIXES: [(&str, &str); 15] = [
        ("_n_s_m2", "N·s/m²"),
        ("_n_s_m", "N·s/m"),
        ("_n_m1_5", "N/m^1.5"),
        ("_kg_m3", "kg/m³"),
        ("_n_m2", "N/m²"),
        ("_kg_m", "kg/m"),
        ("_n_m", "N/m"),
        ("_m_s", "m/s"),
        ("_m4", "m⁴"),
        ("_hz", "Hz"),
        ("_pa", "Pa"),
        ("_kg", "kg"),
        ("_n", "N"),
        ("_m", "m"),
        ("_s", "s"),
    ];
    SUFFIXES.iter().find(|(s, _)| name.ends_with(s)).map_or("", |(_, u)| u)
}

/// What the engine refuses for one parameter, in its own words: its messages for values below,
/// at and far above any range (for a number), or for a name not among the choices.
fn allowed(name: &str, default: &Value) -> Vec<String> {
    let probes: Vec<Value> =
        if default.is_string() { vec![json!("?")] } else { vec![json!(-1.0), json!(0.0), json!(1e300)] };
    let mut said = Vec::new();
    for probe in probes {
        let mut case = Case::default();
        let refused = case.set(name, &probe).err().or_else(|| case.validate().err());
        if let Some(Error::InvalidParameter { field, allowed, .. }) = refused {
            if field == name && !said.contains(&allowed) {
                said.push(allowed);
            }
        }
    }
    said
}

/// Every case parameter, in MODEL.md's order: `[{name, default, unit, kind, choices, allowed,
/// meaning}]` as JSON text.
#[pyfunction]
fn parameters() -> String {
    let defaults = Case::default();
    let filled = defaults.to_json();
    let docs = parameter_docs();
    let list: Vec<Value> = Case::NAMES
        .iter()
        .map(|name| {
            let default = defaults.get(name).unwrap_or(Value::Null);
            let allowed = allowed(name, &filled[*name]);
            let choices: Vec<String> = allowed
                .iter()
                .filter_map(|a| a.strip_prefix("expected one of "))
                .flat_map(|list| list.split(", ").map(|s| s.trim_matches('"').to_string()))
                .collect();
            let kind = if !choices.is_empty() {
                "choice"
            } else if *name == "flat_passages" {
                "integer"
            } else {
                "number"
            };
            let meaning = docs.iter().find(|(n, _)| n == name).map(|(_, d)| d.clone()).unwrap_or_default();
            json!({"name": name, "default": default, "unit": si_unit(name), "kind": kind,
                   "choices": choices, "allowed": allowed, "meaning": meaning})
        })
        .collect();
    Value::Array(list).to_string()
}

/// A table as `[(column, array or list of str)]`, in its column order.
fn table_to_py<'py>(py: Python<'py>, table: &Table) -> PyResult<Vec<(String, Bound<'py, PyAny>)>> {
    table
        .schema()
        .into_iter()
        .map(|(name, _)| {
            let column: Bound<'py, PyAny> = match table.column(&name) {
                Some(Column::F64(v)) => PyArray1::from_slice(py, v).into_any(),
                Some(Column::Str(v)) => PyList::new(py, v)?.into_any(),
                None => PyList::empty(py).into_any(),
            };
            Ok((name, column))
        })
        .collect()
}

/// One point's row of a sweep's table: what `wheelflat_sweep::sweep`'s (crate-private) `row` and
/// `rows_to_table` make, column for column.
fn point_row(columns: &[(String, Kind)], index: usize, case: &Case, outcome: &Result<Summary, Error>) -> Vec<Value> {
    let filled = case.to_json();
    columns
        .iter()
        .map(|(name, _)| match name.as_str() {
            POINT_COLUMN => json!(index),
            REQUESTED_PASSAGES_COLUMN => json!(case.flat_passages),
            STATUS_COLUMN => json!(match outcome {
                Ok(_) => "ok".to_string(),
                Err(e) => e.to_string(),
            }),
            n => match (Summary::NAMES.iter().position(|s| *s == n), outcome) {
                (Some(i), Ok(s)) => json!(s.values()[i]),
                (Some(_), Err(_)) => Value::Null,
                (None, _) => filled.get(n).cloned().unwrap_or(Value::Null),
            },
        })
        .collect()
}

fn rows_to_table(columns: &[(String, Kind)], rows: &[Vec<Value>]) -> Table {
    let mut t = Table::new();
    for (c, (name, kind)) in columns.iter().enumerate() {
        match kind {
            Kind::F64 => t.push_f64(name, rows.iter().map(|r| r[c].as_f64().unwrap_or(f64::NAN)).collect()),
            Kind::Str => t.push_str(name, rows.iter().map(|r| r[c].as_str().unwrap_or("").to_string()).collect()),
        }
    }
    t
}

/// How the calling thread reports progress: a Python callable `(done, total)`, the engine's own
/// bar on stderr, or nothing.
struct Progress {
    callback: Option<Py<PyAny>>,
    bar: Option<indicatif::ProgressBar>,
    total: usize,
    shown: usize,
}

impl Progress {
    fn new(callback: Option<Py<PyAny>>, engine_bar: bool, total: usize, label: &str) -> Progress {
        let bar = engine_bar.then(|| {
            let bar = indicatif::ProgressBar::new(total as u64);
            let template = format!("{{bar:40}} {{pos}}/{{len}} {label}  {{per_sec}}  ETA {{eta}}");
            bar.set_style(indicatif::ProgressStyle::with_template(&template).expect("template"));
            bar
        });
        Progress { callback, bar, total, shown: usize::MAX }
    }

    fn report(&mut self, py: Python<'_>, done: usize) -> PyResult<()> {
        if done == self.shown {
            return Ok(());
        }
        self.shown = done;
        if let Some(bar) = &self.bar {
            bar.set_position(done as u64);
        }
        if let Some(cb) = &self.callback {
            cb.call1(py, (done, self.total))?;
        }
        Ok(())
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

/// Runs `work` on the chunks `todo` on a pool of `threads` (all cores when `None`), after
/// `prepare`, and hands each finished chunk to `on_chunk` on the calling thread, which also reports
/// progress (`done` counts the points, including those done before) and checks for signals every
/// [`POLL`]. On an error there (Ctrl-C, a callback's exception, a failed `on_chunk`), the workers
/// stop before their next point; the chunks they finished still reach `on_chunk`; then the first
/// error is returned. `work` returns `None` for a chunk it stopped.
#[allow(clippy::too_many_arguments)]
fn run_chunks<T: Send>(
    py: Python<'_>,
    threads: Option<usize>,
    todo: &[usize],
    done: &AtomicUsize,
    progress: &mut Progress,
    prepare: impl FnOnce() + Send,
    work: impl Fn(usize, &AtomicBool) -> Option<T> + Sync,
    mut on_chunk: impl FnMut(usize, T) -> PyResult<()>,
) -> PyResult<()> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| RunError::new_err(format!("cannot start the thread pool: {e}")))?;
    let cancel = AtomicBool::new(false);
    let next = AtomicUsize::new(0);
    let (tx, rx) = mpsc::channel::<(usize, T)>();
    let rx = Mutex::new(rx);
    let mut error: Option<PyErr> = None;
    let fail = |e: PyErr, error: &mut Option<PyErr>| {
        cancel.store(true, Ordering::Relaxed);
        error.get_or_insert(e);
    };
    std::thread::scope(|scope| {
        let (cancel, next, work) = (&cancel, &next, &work);
        let workers = scope.spawn(move || {
            pool.install(|| {
                prepare();
                let threads = rayon::current_num_threads();
                rayon::scope(|s| {
                    for _ in 0..threads {
                        let tx = tx.clone();
                        s.spawn(move |_| {
                            while !cancel.load(Ordering::Relaxed) {
                                let Some(&c) = todo.get(next.fetch_add(1, Ordering::Relaxed)) else { break };
                                match work(c, cancel) {
                                    Some(result) => {
                                        if tx.send((c, result)).is_err() {
                                            break;
                                        }
                                    }
                                    None => break,
                                }
                            }
                        });
                    }
                });
            })
        });
        // Python is looked at every POLL, however often chunks arrive.
        let mut looked = Instant::now();
        loop {
            let wait = POLL.saturating_sub(looked.elapsed());
            let received = py.detach(|| rx.lock().expect("receiver").recv_timeout(wait));
            match received {
                Ok((c, result)) => {
                    if let Err(e) = on_chunk(c, result) {
                        fail(e, &mut error);
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
            if looked.elapsed() >= POLL {
                looked = Instant::now();
                if error.is_none() {
                    let looked_at = py.check_signals().and_then(|()| progress.report(py, done.load(Ordering::Relaxed)));
                    if let Err(e) = looked_at {
                        fail(e, &mut error);
                    }
                }
            }
        }
        if workers.join().is_err() {
            error.get_or_insert_with(|| RunError::new_err("a worker thread panicked"));
        }
    });
    match error {
        Some(e) => Err(e),
        None => py.check_signals().and_then(|()| progress.report(py, done.load(Ordering::Relaxed))),
    }
}

/// The checkpoint manifest of a whole (unsharded) sweep: what the sweep crate's (private)
/// `manifest` writes in `parts/manifest.json`.
fn sweep_manifest(study: &Study) -> Value {
    json!({
        "study": study.json,
        "engine_version": wheelflat_core::VERSION,
        "points": study.count(),
        "chunk_points": chunk_points(study.count()),
        "shard": Value::Null,
    })
}

/// Runs a study (no limit block): the peaks table as columns. With `out`, the binary's folder.
#[pyfunction]
#[pyo3(signature = (study_text, origin, out, threads, callback, engine_bar, resume))]
#[allow(clippy::too_many_arguments)]
fn sweep<'py>(
    py: Python<'py>,
    study_text: &str,
    origin: Option<&str>,
    out: Option<PathBuf>,
    threads: Option<usize>,
    callback: Option<Py<PyAny>>,
    engine_bar: bool,
    resume: bool,
) -> PyResult<Vec<(String, Bound<'py, PyAny>)>> {
    let study = Study::from_json_str(study_text).map_err(|e| core_err(origin, e))?;
    if study.limit.is_some() {
        return Err(input("the study has a limit block: run it with wheelflat.limit"));
    }
    if threads == Some(0) {
        return Err(input("threads = 0: expected at least 1 thread, or None for all cores"));
    }
    study.check_points().map_err(|e| core_err(origin, e))?;
    let all = chunks(study.count());
    let columns = schema();
    let cache = GreenCache::new();
    let done = AtomicUsize::new(0);
    let compute = |c: usize, cancel: &AtomicBool| -> Option<Table> {
        let mut rows = Vec::with_capacity(all[c].len());
        for i in all[c].clone() {
            if cancel.load(Ordering::Relaxed) {
                return None;
            }
            let case = study.case(i).expect("checked above");
            rows.push(point_row(&columns, i, &case, &solve_point(&cache, &case)));
            done.fetch_add(1, Ordering::Relaxed);
        }
        Some(rows_to_table(&columns, &rows))
    };
    let prepare = |todo: &[usize]| {
        let cases =
            todo.iter().flat_map(|&c| all[c].clone()).filter_map(|i| study.case(i).and_then(|c| c.resolve()).ok());
        cache.prepare(cases, MAX_MOVING_ENTRIES);
    };
    let Some(dir) = out else {
        let todo: Vec<usize> = (0..all.len()).collect();
        let mut progress = Progress::new(callback, engine_bar, study.count(), "points");
        let mut got: Vec<Option<Table>> = vec![None; all.len()];
        run_chunks(
            py,
            threads,
            &todo,
            &done,
            &mut progress,
            || prepare(&todo),
            compute,
            |c, t| {
                got[c] = Some(t);
                Ok(())
            },
        )?;
        let tables: Vec<&Table> = got.iter().map(|t| t.as_ref().expect("every chunk")).collect();
        let table = Table::concat(&tables).map_err(|e| RunError::new_err(e.to_string()))?;
        return table_to_py(py, &table);
    };
    let err = |e: SweepError| sweep_err(origin, e);
    let output = dir.join(output_name(None));
    let parts_dir = dir.join("parts");
    let manifest_path = parts_dir.join("manifest.json");
    let finished_before = resume && output.exists() && !manifest_path.exists();
    if !finished_before {
        atomic::check_writable(&dir)
            .map_err(|e| input(format!("output folder {} is not writable: {e}", dir.display())))?;
        let lock = OutputLock::acquire(&dir, &output_name(None)).map_err(|e| err(e.into()))?;
        atomic::remove_stale_temps(&parts_dir);
        atomic::remove_stale_temps(&output);
        let now = sweep_manifest(&study);
        let fill = if manifest_path.exists() {
            if !resume {
                return Err(input(format!(
                    "{} holds checkpoints of an unfinished sweep: run again with resume=True to continue it, or delete that folder to start over",
                    parts_dir.display()
                )));
            }
            // A changed study: the sweep crate refuses it below, saying what changed.
            let saved =
                std::fs::read_to_string(&manifest_path).ok().and_then(|t| serde_json::from_str::<Value>(&t).ok());
            let now_text = serde_json::to_string(&now).expect("json");
            saved.is_some_and(|s| serde_json::to_string(&s).is_ok_and(|t| t == now_text))
        } else {
            if parts_dir.exists() {
                std::fs::remove_dir_all(&parts_dir)
                    .map_err(|e| RunError::new_err(format!("{}: {e}", parts_dir.display())))?;
            }
            std::fs::create_dir_all(&parts_dir)
                .map_err(|e| RunError::new_err(format!("{}: {e}", parts_dir.display())))?;
            atomic::write_atomic(&manifest_path, serde_json::to_string_pretty(&now).expect("json").as_bytes())
                .map_err(|e| RunError::new_err(format!("{}: {e}", manifest_path.display())))?;
            true
        };
        if fill {
            let meta = metadata(&study);
            let parts = Parts::new(&parts_dir, &all, &meta);
            let saved = parts.saved().map_err(err)?;
            let todo: Vec<usize> = (0..all.len()).filter(|c| !saved.contains_key(c)).collect();
            done.store(saved.keys().map(|&c| all[c].len()).sum(), Ordering::Relaxed);
            let mut progress = Progress::new(callback, engine_bar, study.count(), "points");
            // Chunks received and not yet saved: saved as one part once they hold PART_POINTS.
            let mut pending: Vec<(usize, Table)> = Vec::new();
            let save = |pending: &mut Vec<(usize, Table)>| -> PyResult<()> {
                if pending.is_empty() {
                    return Ok(());
                }
                // As the sweep crate's `Parts::save`: the chunks in order, named by the first.
                pending.sort_by_key(|(c, _)| *c);
                let path = parts_dir.join(format!("part-{:06}.parquet", pending[0].0));
                let tables: Vec<&Table> = pending.iter().map(|(_, t)| t).collect();
                let table = Table::concat(&tables).map_err(|e| RunError::new_err(e.to_string()))?;
                write_parquet(&path, &table, &meta, table.rows().max(1)).map_err(|e| err(e.into()))?;
                pending.clear();
                Ok(())
            };
            let ran = run_chunks(
                py,
                threads,
                &todo,
                &done,
                &mut progress,
                || prepare(&todo),
                compute,
                |c, t| {
                    pending.push((c, t));
                    if pending.iter().map(|(_, t)| t.rows()).sum::<usize>() >= PART_POINTS {
                        save(&mut pending)?;
                    }
                    Ok(())
                },
            );
            // Whatever stopped the run, the chunks computed are saved: a resume continues from them.
            let saved_rest = save(&mut pending);
            ran?;
            saved_rest?;
        }
        drop(lock);
    }
    // Every chunk is in the checkpoints: the sweep crate assembles peaks.parquet from them (the
    // binary's bytes), writes the dataset and charts, and retires the checkpoints.
    let opts = SweepOptions { out_dir: dir.clone(), progress: false, resume: true, shard: None };
    py.detach(|| run_sweep_and_finish(&study, &opts)).map_err(err)?;
    let (table, _) = read_parquet(&output).map_err(|e| err(e.into()))?;
    table_to_py(py, &table)
}

/// The limit checkpoint manifest: what the sweep crate's (private) `limit::manifest` writes.
fn limit_manifest(study: &Study) -> Value {
    json!({
        "study": study.json,
        "engine_version": wheelflat_core::VERSION,
        "combinations": study.count(),
        "chunk_combinations": chunk_points(study.count()),
    })
}

/// One saved limit result, as the sweep crate's (private) `limit::result_json` writes it.
fn limit_result_json(index: usize, r: &LimitResult) -> Value {
    json!({"combination": index, "limit_value_bits": r.limit_value.to_bits(),
           "exceeded_value_bits": r.exceeded_value.to_bits(), "evaluations": r.evaluations, "status": r.status})
}

/// Runs a limit study: the limits table as columns. With `out`, the binary's folder.
#[pyfunction]
#[pyo3(signature = (study_text, origin, out, threads, callback, engine_bar, resume))]
#[allow(clippy::too_many_arguments)]
fn limit<'py>(
    py: Python<'py>,
    study_text: &str,
    origin: Option<&str>,
    out: Option<PathBuf>,
    threads: Option<usize>,
    callback: Option<Py<PyAny>>,
    engine_bar: bool,
    resume: bool,
) -> PyResult<Vec<(String, Bound<'py, PyAny>)>> {
    let study = Study::from_json_str(study_text).map_err(|e| core_err(origin, e))?;
    let Some(block) = study.limit.as_ref() else {
        return Err(input("the study has no limit block: give one, or run it with wheelflat.sweep"));
    };
    if threads == Some(0) {
        return Err(input("threads = 0: expected at least 1 thread, or None for all cores"));
    }
    limits::check_cases(&study, block).map_err(|e| core_err(origin, e))?;
    let count = study.count();
    let all = chunks(count);
    let cache = GreenCache::new();
    let done = AtomicUsize::new(0);
    let search = |c: usize, cancel: &AtomicBool| -> Option<Vec<LimitResult>> {
        let mut results = Vec::with_capacity(all[c].len());
        for i in all[c].clone() {
            if cancel.load(Ordering::Relaxed) {
                return None;
            }
            results.push(limits::search(&study, block, &cache, i));
            done.fetch_add(1, Ordering::Relaxed);
        }
        Some(results)
    };
    // As run_limit_study: the scan's plans, built in parallel first (half the cache).
    let prepare = || {
        let scan = block.scan_values();
        let cases = scan.iter().flat_map(|&v| (0..count).map(move |i| (i, v))).filter_map(|(i, v)| {
            let mut case = study.case(i).ok()?;
            case.set(&block.parameter, &json!(v)).ok()?;
            case.resolve().ok()
        });
        cache.prepare(cases, MAX_MOVING_ENTRIES / 2);
    };
    let mut progress = Progress::new(callback, engine_bar, count, "combinations");
    let Some(dir) = out else {
        let todo: Vec<usize> = (0..all.len()).collect();
        let mut got: Vec<Option<Vec<LimitResult>>> = vec![None; all.len()];
        run_chunks(py, threads, &todo, &done, &mut progress, prepare, search, |c, r| {
            got[c] = Some(r);
            Ok(())
        })?;
        let results: Vec<LimitResult> = got.into_iter().flat_map(|r| r.expect("every chunk")).collect();
        return table_to_py(py, &limits::limits_table(&study, block, &results));
    };
    let err = |e: SweepError| sweep_err(origin, e);
    let output = dir.join(limits::LIMITS_FILE);
    let parts_dir = dir.join(limits::PARTS_DIR);
    let manifest_path = parts_dir.join("manifest.json");
    let finished_before = resume && output.exists() && !manifest_path.exists();
    if !finished_before {
        atomic::check_writable(&dir)
            .map_err(|e| input(format!("output folder {} is not writable: {e}", dir.display())))?;
        atomic::remove_stale_temps(&parts_dir);
        let now = limit_manifest(&study).to_string();
        let fill = if manifest_path.exists() {
            if !resume {
                return Err(input(format!(
                    "{} holds checkpoints of an unfinished limit study: run again with resume=True to continue it, or delete that folder to start over",
                    parts_dir.display()
                )));
            }
            std::fs::read_to_string(&manifest_path).is_ok_and(|t| t.trim() == now)
        } else {
            if parts_dir.exists() {
                std::fs::remove_dir_all(&parts_dir)
                    .map_err(|e| RunError::new_err(format!("{}: {e}", parts_dir.display())))?;
            }
            std::fs::create_dir_all(&parts_dir)
                .map_err(|e| RunError::new_err(format!("{}: {e}", parts_dir.display())))?;
            atomic::write_atomic(&manifest_path, now.as_bytes())
                .map_err(|e| RunError::new_err(format!("{}: {e}", manifest_path.display())))?;
            true
        };
        if fill {
            let saved = saved_limit_chunks(&parts_dir);
            let todo: Vec<usize> = (0..all.len()).filter(|c| !saved.contains(&all[*c].start)).collect();
            done.store(count - todo.iter().map(|&c| all[c].len()).sum::<usize>(), Ordering::Relaxed);
            run_chunks(py, threads, &todo, &done, &mut progress, prepare, search, |c, results| {
                let rows: Vec<Value> = all[c].clone().zip(&results).map(|(i, r)| limit_result_json(i, r)).collect();
                let part = parts_dir.join(format!("part-{:06}.json", all[c].start));
                atomic::write_atomic(&part, Value::Array(rows).to_string().as_bytes())
                    .map_err(|e| RunError::new_err(format!("{}: {e}", part.display())))
            })?;
            // limits.parquet from the checkpoints, as run_limit_study writes it: that function does
            // not write it when every combination comes from checkpoints (see the crate's report).
            let results = saved_limit_results(&parts_dir, count)?;
            let table = limits::limits_table(&study, block, &results);
            let meta = limits::limits_metadata(&study, block);
            write_parquet(&output, &table, &meta, table.rows().max(1)).map_err(|e| err(e.into()))?;
        }
    }
    // Every combination is in the checkpoints: the sweep crate writes limits.parquet and the chart.
    let opts = LimitOptions { out_dir: dir.clone(), resume: true, shard: None };
    py.detach(|| limits::run_limit_study(&study, &opts)).map_err(err)?;
    let (table, _) = read_parquet(&output).map_err(|e| err(e.into()))?;
    table_to_py(py, &table)
}

/// The first combination of each limit checkpoint part in `dir` (parts hold whole chunks).
fn saved_limit_chunks(dir: &Path) -> std::collections::HashSet<usize> {
    let names = std::fs::read_dir(dir).into_iter().flatten().flatten().map(|e| e.file_name());
    names
        .filter_map(|n| {
            let n = n.to_string_lossy().into_owned();
            n.strip_prefix("part-")?.strip_suffix(".json")?.parse().ok()
        })
        .collect()
}

/// Every combination's result from the limit checkpoint parts in `dir` (the format of the sweep
/// crate's private `limit::result_json`), in combination order.
fn saved_limit_results(dir: &Path, count: usize) -> PyResult<Vec<LimitResult>> {
    let mut saved: Vec<Option<LimitResult>> = vec![None; count];
    let bad = |p: &Path| {
        RunError::new_err(format!("{} is not a limit checkpoint; delete its folder to start over", p.display()))
    };
    for entry in std::fs::read_dir(dir).map_err(|e| RunError::new_err(format!("{}: {e}", dir.display())))? {
        let path = entry.map_err(|e| RunError::new_err(format!("{}: {e}", dir.display())))?.path();
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        if !(name.starts_with("part-") && name.ends_with(".json")) {
            continue;
        }
        let text = std::fs::read_to_string(&path).map_err(|e| RunError::new_err(format!("{}: {e}", path.display())))?;
        let rows: Vec<Value> = serde_json::from_str(&text).map_err(|_| bad(&path))?;
        for v in rows {
            let bits = |k: &str| v.get(k).and_then(Value::as_u64).map(f64::from_bits);
            let (Some(i), Some(lo), Some(hi), Some(ev), Some(status)) = (
                v.get("combination").and_then(Value::as_u64),
                bits("limit_value_bits"),
                bits("exceeded_value_bits"),
                v.get("evaluations").and_then(Value::as_u64),
                v.get("status").and_then(Value::as_str),
            ) else {
                return Err(bad(&path));
            };
            let slot = saved.get_mut(i as usize).ok_or_else(|| bad(&path))?;
            *slot = Some(LimitResult {
                limit_value: lo,
                exceeded_value: hi,
                evaluations: ev as usize,
                status: status.to_string(),
            });
        }
    }
    saved
        .into_iter()
        .enumerate()
        .map(|(i, r)| r.ok_or_else(|| RunError::new_err(format!("combination {i} was not computed"))))
        .collect()
}

/// The case a case file and keyword overrides resolve to: the JSON object's text, defaults filled.
#[pyfunction]
#[pyo3(signature = (case_text, origin, overrides))]
fn resolve_case(case_text: Option<&str>, origin: Option<&str>, overrides: Option<&str>) -> PyResult<String> {
    let case = build_case(case_text, origin, overrides)?;
    Ok(Value::Object(Map::from_iter(case.to_json())).to_string())
}

/// The native half of the `wheelflat` package.
#[pymodule]
fn _wheelflat(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("ENGINE_VERSION", wheelflat_core::VERSION)?;
    m.add("VERSION", env!("CARGO_PKG_VERSION"))?;
    m.add("InputError", m.py().get_type::<InputError>())?;
    m.add("RunError", m.py().get_type::<RunError>())?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(solve_seconds, m)?)?;
    m.add_function(wrap_pyfunction!(green, m)?)?;
    m.add_function(wrap_pyfunction!(parameters, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(limit, m)?)?;
    m.add_function(wrap_pyfunction!(resolve_case, m)?)?;
    Ok(())
}
