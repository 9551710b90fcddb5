//! `wheelflat._wheelflat`: the wheelflat engine as a Python extension module (pyo3, stable ABI).
//!
//! The Python package `wheelflat` (python/wheelflat/__init__.py) is the interface a user sees; this
//! module is its thin native half. Inputs cross as JSON text (a case or study file's text, or
//! Python's `json.dumps` of a dict, exact for floats), so the engine's own parser checks them,
//! duplicate keys and all, and its messages reach Python unchanged. Outputs cross as NumPy arrays
//! (the float columns) and lists of `str`, which the Python side wraps as a `pyarrow.Table`.
//!
//! The key design decision: every computation runs with the GIL released, on the engine's own
//! thread pool, while the calling thread stays in Python, and the engine is run only through the
//! sweep crate's public entry points ([`wheelflat_sweep::sweep::sweep_table`],
//! [`wheelflat_sweep::sweep::run_sweep_and_finish_with`], [`wheelflat_sweep::limit::limit_table`],
//! [`wheelflat_sweep::limit::run_limit_study_with`]): rows, manifests, checkpoint parts and the
//! output folder are the binary's own code, never copied here. The calling thread waits for the
//! run in slices of [`POLL`], and between them reports the progress the run's [`Control`]
//! callback counted and checks for signals; on Ctrl-C (or an exception raised by a progress
//! callback) it sets the run's cancel flag, which the workers look at before each point. A
//! cancelled run into a folder saves its finished chunks and leaves what a killed binary leaves,
//! which `resume=True` (or `wheelflat sweep --resume`) continues; a finished one has the binary's
//! bytes.

use numpy::PyArray1;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde_json::{json, Map, Value};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use wheelflat_core::{Case, Error, History};
use wheelflat_sweep::limit::{self as limits, LimitOptions};
use wheelflat_sweep::study::Study;
use wheelflat_sweep::sweep::{run_sweep_and_finish_with, sweep_table, Control, SweepError, SweepOptions};
use wheelflat_sweep::table::{read_parquet, Column, Table};
use wheelflat_sweep::{error_chain, outputs};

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
    // The files the case names, relative to the case file (or the working folder for a dict).
    let base = origin.map(std::path::Path::new).map_or(std::path::Path::new("."), wheelflat_sweep::files::base_of);
    wheelflat_sweep::files::load_case_files(&mut case, base).map_err(|e| core_err(origin, e))?;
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
        rail_height_m,
        bogie,
    } = history;
    let mut columns = vec![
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
        ("rail_height_m", rail_height_m),
    ];
    if let Some(b) = bogie {
        let wheelflat_core::BogieHistory {
            other_wheel_contact_force_n,
            other_wheel_displacement_m,
            other_wheel_rail_displacement_m,
            bogie_displacement_m,
            bogie_pitch_rad,
        } = b;
        columns.extend([
            ("other_wheel_contact_force_n", other_wheel_contact_force_n),
            ("other_wheel_displacement_m", other_wheel_displacement_m),
            ("other_wheel_rail_displacement_m", other_wheel_rail_displacement_m),
            ("bogie_displacement_m", bogie_displacement_m),
            ("bogie_pitch_rad", bogie_pitch_rad),
        ]);
    }
    assert!(columns.iter().map(|(n, _)| *n).eq(names), "the history's columns in History::columns' order");
    columns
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
    let samples = match problem.track().support() {
        wheelflat_core::Support::Discrete(sleepers) => {
            let d = sleepers.sleeper_spacing_m;
            let xi = bay_position_m.unwrap_or(0.0);
            if !(xi.is_finite() && (0.0..d).contains(&xi)) {
                return Err(input(format!("bay_position_m = {xi}: must be in [0, sleeper_spacing_m) = [0, {d}) m")));
            }
            py.detach(|| outputs::GreenSamples::discrete(&problem, &method, sleepers, xi))
                .map_err(|e| sweep_err(origin, e))?
        }
        _ => {
            if let Some(x) = bay_position_m {
                return Err(input(format!("bay_position_m = {x}: only for a case with support = \"discrete\"")));
            }
            py.detach(|| outputs::GreenSamples::new(&problem, &method)).map_err(|e| sweep_err(origin, e))?
        }
    };
    let out = PyDict::new(py);
    out.set_item("t_s", PyArray1::from_vec(py, samples.t_s))?;
    out.set_item("green_m_n_s", PyArray1::from_vec(py, samples.green_m_n_s))?;
    out.set_item("moving_green_m_n_s", PyArray1::from_vec(py, samples.moving_green_m_n_s))?;
    Ok(out)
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

/// Every case parameter, in docs/model.md's order, from core's one table ([`Case::PARAMETERS`]):
/// `[{name, default, unit, kind, choices, allowed, meaning}]` as JSON text.
#[pyfunction]
fn parameters() -> String {
    let filled = Case::default().to_json();
    let list: Vec<Value> = Case::PARAMETERS
        .iter()
        .map(|p| {
            json!({"name": p.name, "default": p.default_json(), "unit": p.unit, "kind": p.kind.as_str(),
                   "choices": p.choices, "allowed": allowed(p.name, &filled[p.name]), "meaning": p.meaning()})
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

/// How the calling thread reports progress: a Python callable `(done, total)`, the engine's own
/// bar on stderr, or nothing.
struct Progress {
    callback: Option<Py<PyAny>>,
    bar: Option<indicatif::ProgressBar>,
    shown: (usize, usize),
}

impl Progress {
    fn new(callback: Option<Py<PyAny>>, engine_bar: bool, label: &str) -> Progress {
        let bar = engine_bar.then(|| {
            let bar = indicatif::ProgressBar::new(0);
            let template = format!("{{bar:40}} {{pos}}/{{len}} {label}  {{per_sec}}  ETA {{eta}}");
            bar.set_style(indicatif::ProgressStyle::with_template(&template).expect("template"));
            bar
        });
        Progress { callback, bar, shown: (usize::MAX, usize::MAX) }
    }

    /// Reports `done` of `total`, if the engine has said anything (`total` is `usize::MAX` until
    /// then) and it is news.
    fn report(&mut self, py: Python<'_>, done: usize, total: usize) -> PyResult<()> {
        if total == usize::MAX || (done, total) == self.shown {
            return Ok(());
        }
        self.shown = (done, total);
        if let Some(bar) = &self.bar {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        }
        if let Some(cb) = &self.callback {
            cb.call1(py, (done, total))?;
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

/// Runs `work` (an entry point of `wheelflat_sweep`) with the GIL released, on a pool of
/// `threads` (all cores when `None`), while the calling thread looks at Python every [`POLL`]:
/// it reports the engine's progress and checks for signals. On an error there (Ctrl-C, a
/// callback's exception) it sets the run's cancel flag, waits for the run to stop (the workers
/// look at the flag before each point; a run into a folder saves its finished chunks, as a
/// killed run leaves them) and returns that error.
fn run_observed<T: Send>(
    py: Python<'_>,
    threads: Option<usize>,
    mut progress: Progress,
    origin: Option<&str>,
    work: impl FnOnce(Control) -> Result<T, SweepError> + Send,
) -> PyResult<T> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
        .map_err(|e| RunError::new_err(format!("cannot start the thread pool: {e}")))?;
    let cancel = AtomicBool::new(false);
    let (done, total) = (AtomicUsize::new(0), AtomicUsize::new(usize::MAX));
    let told = |d: usize, t: usize| {
        done.fetch_max(d, Ordering::Relaxed);
        total.store(t, Ordering::Relaxed);
    };
    let control = Control { progress: Some(&told), cancel: Some(&cancel) };
    let look = |progress: &mut Progress| {
        py.check_signals()
            .and_then(|()| progress.report(py, done.load(Ordering::Relaxed), total.load(Ordering::Relaxed)))
    };
    let mut error: Option<PyErr> = None;
    let ran = std::thread::scope(|scope| {
        let (tx, rx) = mpsc::channel::<()>();
        let rx = std::sync::Mutex::new(rx);
        let run = scope.spawn(move || {
            let result = pool.install(|| work(control));
            drop(tx);
            result
        });
        while let Err(mpsc::RecvTimeoutError::Timeout) = py.detach(|| rx.lock().expect("receiver").recv_timeout(POLL)) {
            if error.is_none() {
                if let Err(e) = look(&mut progress) {
                    cancel.store(true, Ordering::Relaxed);
                    error = Some(e);
                }
            }
        }
        run.join()
    });
    let ran = ran.map_err(|_| RunError::new_err("a worker thread panicked"))?;
    if let Some(e) = error {
        return Err(e);
    }
    let value = ran.map_err(|e| sweep_err(origin, e))?;
    look(&mut progress)?;
    Ok(value)
}

/// Checks the arguments of a sweep or a limit study; the study.
fn study_of(study_text: &str, origin: Option<&str>, threads: Option<usize>, limit: bool) -> PyResult<Study> {
    let mut study = Study::from_json_str(study_text).map_err(|e| core_err(origin, e))?;
    // The files its points name, relative to the study file (or the working folder for a dict).
    let base = origin.map(std::path::Path::new).map_or(std::path::Path::new("."), wheelflat_sweep::files::base_of);
    study.load_files(base).map_err(|e| core_err(origin, e))?;
    match (study.limit.is_some(), limit) {
        (true, false) => return Err(input("the study has a limit block: run it with wheelflat.limit")),
        (false, true) => return Err(input("the study has no limit block: give one, or run it with wheelflat.sweep")),
        _ => {}
    }
    if threads == Some(0) {
        return Err(input("threads = 0: expected at least 1 thread, or None for all cores"));
    }
    Ok(study)
}

/// Runs a study (no limit block): the peaks table as columns. With `out`, the binary's folder
/// (`wheelflat_sweep::sweep::run_sweep_and_finish_with`); without it, nothing written
/// (`sweep_table`).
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
    let study = study_of(study_text, origin, threads, false)?;
    let progress = Progress::new(callback, engine_bar, "points");
    let table = match out {
        None => run_observed(py, threads, progress, origin, |control| sweep_table(&study, control))?,
        Some(dir) => {
            let opts = SweepOptions { out_dir: dir, progress: false, resume, shard: None };
            let (report, _) = run_observed(py, threads, progress, origin, |control| {
                run_sweep_and_finish_with(&study, &opts, control)
            })?;
            read_parquet(&report.output).map_err(|e| sweep_err(origin, e.into()))?.0
        }
    };
    table_to_py(py, &table)
}

/// Runs a limit study: the limits table as columns. With `out`, the binary's folder
/// (`wheelflat_sweep::limit::run_limit_study_with`); without it, nothing written (`limit_table`).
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
    let study = study_of(study_text, origin, threads, true)?;
    let progress = Progress::new(callback, engine_bar, "combinations");
    let table = match out {
        None => run_observed(py, threads, progress, origin, |control| limits::limit_table(&study, control))?,
        Some(dir) => {
            let opts = LimitOptions { out_dir: dir, resume, shard: None };
            let report = run_observed(py, threads, progress, origin, |control| {
                limits::run_limit_study_with(&study, &opts, control)
            })?;
            read_parquet(&report.output).map_err(|e| sweep_err(origin, e.into()))?.0
        }
    };
    table_to_py(py, &table)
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
