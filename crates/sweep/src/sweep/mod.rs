//! Running a study: the fan-out over threads, checkpoints, and the assembled `peaks.parquet`.
//!
//! The grid is cut into chunks of consecutive points (their size depends only on the number of
//! points, so a resumed or sharded run cuts it the same way). Threads take whole chunks, in grid
//! order, and hand each finished one to an assembler thread, which does all the file I/O. It saves
//! the chunks as they come in checkpoint parts under `parts/` (atomically; small chunks several to
//! a part, at least [`PART_POINTS`] points each), so a killed sweep loses at most the chunks in
//! flight (being computed, or queued for the assembler: up to 3 per thread) and fewer than
//! [`PART_POINTS`] points not yet saved. And it appends the chunks to `peaks.parquet` (a temporary
//! name until it is whole) in grid order, consecutive chunks gathered into row groups of at least
//! [`ROW_GROUP_POINTS`] points ([`OutputWriter`]). So the output is written while the
//! points run, no compute thread waits on the disk, and memory holds a bounded number of chunks
//! whatever the grid's size. The parts are removed once the output is in place.

mod chunks;
mod output;
mod parts;
mod rows;

pub use chunks::{chunk_points, chunks, shard_chunks, Shard};
use output::assemble;
pub use output::{metadata, output_name, OutputWriter, ROW_GROUP_POINTS};
pub use parts::{Parts, PART_POINTS};
use rows::{row, rows_to_table};
pub use rows::{schema, solve_point};

use crate::atomic;
use crate::cache::{GreenCache, PrepareInParallel};
use crate::lock::{LockError, OutputLock};
use crate::outputs::{finish_outputs, Finished};
use crate::plot::PlotError;
use crate::study::Study;
use crate::table::{read_parquet, Table, TableError};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// The columns of a sweep's output besides the case parameters: the point index and the status.
pub const POINT_COLUMN: &str = "point";
/// `ok`, or the error of that point.
pub const STATUS_COLUMN: &str = "status";
/// The `flat_passages` parameter as the case gave it (NaN when the run was set by `duration_s`):
/// the `flat_passages` column holds the summary's count of the passages covered.
pub const REQUESTED_PASSAGES_COLUMN: &str = "flat_passages_requested";

/// How a sweep runs.
#[derive(Debug, Clone)]
pub struct SweepOptions {
    /// The output folder.
    pub out_dir: PathBuf,
    /// Show a progress bar (the caller decides: only on a terminal, not when quiet).
    pub progress: bool,
    /// Continue from the checkpoints of an interrupted run of the same study.
    pub resume: bool,
    /// Compute only shard K of N (0-based K).
    pub shard: Option<Shard>,
}

/// What a sweep did.
#[derive(Debug, Clone)]
pub struct SweepReport {
    /// Grid points in this run's share (the whole grid, or the shard's).
    pub points: usize,
    /// Points whose status is not `ok`.
    pub failures: usize,
    /// Points computed by this run (fewer than `points` when resuming).
    pub computed: usize,
    /// Track Green's functions computed by this run.
    pub track_builds: usize,
    /// Wall time (s).
    pub wall_s: f64,
    /// The Parquet file written.
    pub output: PathBuf,
}

/// Errors of a sweep run.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// Bad study or bad flag: nothing was computed.
    #[error("{0}")]
    Input(String),
    /// Files could not be read or written (the table error itself, not wrapped in a second message).
    #[error(transparent)]
    Table(#[from] TableError),
    /// An I/O error on a named path: the message names the path, the cause is the source.
    #[error("{path}")]
    Io {
        /// The path.
        path: String,
        /// The error.
        #[source]
        source: std::io::Error,
    },
    /// The output is locked by another run ([`LockError::Held`], bad input: nothing was
    /// written), or its lock file could not be made.
    #[error(transparent)]
    Lock(#[from] LockError),
    /// A chart could not be drawn or written.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// Something the run needed failed, not tied to one file (such as running `sbatch`).
    #[error("{0}")]
    Run(String),
}

impl SweepError {
    /// Whether the error is the input's (a bad study, flag or folder, an output another run
    /// holds): the binary's exit code 2.
    pub fn is_input_error(&self) -> bool {
        matches!(self, SweepError::Input(_) | SweepError::Lock(LockError::Held { .. }))
    }
}

/// Turns an I/O error on `path` into a [`SweepError::Io`].
pub(crate) fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> SweepError + '_ {
    move |source| SweepError::Io { path: path.display().to_string(), source }
}

/// The checkpoint manifest: what the parts belong to.
fn manifest(study: &Study, shard: Option<Shard>) -> Value {
    json!({
        "study": study.json,
        "engine_version": wheelflat_core::VERSION,
        "points": study.count(),
        "chunk_points": chunk_points(study.count()),
        "shard": shard.map(|s| json!([s.index, s.count])),
    })
}

/// A JSON value as its text, in its own key order (which `Value`'s `==` ignores).
fn as_text(v: &Value) -> String {
    v.to_string()
}

/// Says what differs between a saved manifest and the current one.
fn manifest_difference(saved: &Value, now: &Value) -> Option<String> {
    // Compared as text: key order matters (the grid's order is the order of the points), and
    // serde_json's maps compare equal whatever their order.
    if as_text(saved) == as_text(now) {
        return None;
    }
    let mut what = Vec::new();
    for key in ["engine_version", "points", "chunk_points", "shard"] {
        if saved.get(key) != now.get(key) {
            what.push(format!("{key}: was {}, now {}", saved.get(key).unwrap_or(&Value::Null), now[key]));
        }
    }
    let (a, b) = (saved.get("study").cloned().unwrap_or(Value::Null), now["study"].clone());
    if as_text(&a) != as_text(&b) {
        let keys: std::collections::BTreeSet<String> =
            a.as_object().into_iter().chain(b.as_object()).flat_map(|m| m.keys().cloned()).collect();
        for k in keys {
            let (x, y) = (a.get(&k).map(Value::to_string), b.get(&k).map(Value::to_string));
            if x != y {
                let order = if a.get(&k) == b.get(&k) { " (the same entries in another order)" } else { "" };
                what.push(format!(
                    "study `{k}`{order}: was {}, now {}",
                    x.unwrap_or_else(|| "absent".into()),
                    y.unwrap_or_else(|| "absent".into())
                ));
            }
        }
    }
    Some(what.join("; "))
}

/// Refuses to resume from a finished output whose metadata `found` is of another study or engine
/// version than `expected`.
pub(crate) fn check_same_run(
    output: &Path,
    found: &[(String, String)],
    expected: &[(String, String)],
) -> Result<(), SweepError> {
    for key in ["wheelflat.study", "wheelflat.engine_version"] {
        let get = |m: &[(String, String)]| m.iter().find(|(k, _)| k == key).map(|(_, v)| v.clone());
        if get(found) != get(expected) {
            return Err(SweepError::Input(format!(
                "cannot resume: {} was written by another study or engine version ({key} differs); delete it to start over",
                output.display()
            )));
        }
    }
    Ok(())
}

fn finished(study: &Study, output: &Path, start: Instant) -> Result<SweepReport, SweepError> {
    let (table, meta) = read_parquet(output)?;
    let expected = metadata(study);
    check_same_run(output, &meta, &expected)?;
    let failures = table.strs(STATUS_COLUMN).map(|s| s.iter().filter(|x| *x != "ok").count()).unwrap_or(0);
    Ok(SweepReport {
        points: table.rows(),
        failures,
        computed: 0,
        track_builds: 0,
        wall_s: start.elapsed().as_secs_f64(),
        output: output.to_path_buf(),
    })
}

/// Runs a study (or one shard of it) and writes its Parquet file; see the module docs. Holds the
/// lock of its output ([`crate::lock`]) while it runs: a second run on the same output is refused.
pub fn run_sweep(study: &Study, opts: &SweepOptions) -> Result<SweepReport, SweepError> {
    let start = Instant::now();
    let _lock = check_and_lock(study, opts)?;
    run_locked(study, opts, start)
}

/// [`run_sweep`], then, for a whole study (not a shard), the files after `peaks.parquet`: its
/// chart, dataset and design answer ([`finish_outputs`]), all under the output's lock. What
/// `wheelflat sweep` does.
pub fn run_sweep_and_finish(study: &Study, opts: &SweepOptions) -> Result<(SweepReport, Option<Finished>), SweepError> {
    let start = Instant::now();
    let _lock = check_and_lock(study, opts)?;
    let report = run_locked(study, opts, start)?;
    let finished = match opts.shard {
        None => Some(finish_outputs(study, &opts.out_dir)?),
        Some(_) => None,
    };
    Ok((report, finished))
}

/// Checks every point and the output folder before any work starts, then takes the output's lock
/// before the folder is touched.
fn check_and_lock(study: &Study, opts: &SweepOptions) -> Result<OutputLock, SweepError> {
    study.check_points().map_err(|e| SweepError::Input(e.to_string()))?;
    let dir = &opts.out_dir;
    atomic::check_writable(dir)
        .map_err(|e| SweepError::Input(format!("output folder {} is not writable: {e}", dir.display())))?;
    Ok(OutputLock::acquire(dir, &output_name(opts.shard))?)
}

/// The sweep itself, its output's lock held.
fn run_locked(study: &Study, opts: &SweepOptions, start: Instant) -> Result<SweepReport, SweepError> {
    let dir = &opts.out_dir;
    let output = dir.join(output_name(opts.shard));
    let parts_dir = dir.join(match opts.shard {
        None => "parts".to_string(),
        Some(Shard { index, count }) => format!("shard-{index}-of-{count}.parts"),
    });
    let manifest_path = parts_dir.join("manifest.json");
    let now = manifest(study, opts.shard);
    // Checkpoint folders retired by a run killed while deleting them.
    atomic::remove_stale_temps(&parts_dir);
    // What a run killed while writing the output left behind.
    atomic::remove_stale_temps(&output);
    if opts.resume && output.exists() && !manifest_path.exists() {
        // A finished run: accept it if it is of this study and engine, compute nothing.
        return finished(study, &output, start);
    }
    if manifest_path.exists() {
        if !opts.resume {
            return Err(SweepError::Input(format!(
                "{} holds checkpoints of an unfinished sweep: run again with --resume to continue it, or delete that folder to start over",
                parts_dir.display()
            )));
        }
        let text = std::fs::read_to_string(&manifest_path).map_err(io_err(&manifest_path))?;
        let saved: Value = serde_json::from_str(&text).unwrap_or(Value::Null);
        if let Some(diff) = manifest_difference(&saved, &now) {
            return Err(SweepError::Input(format!(
                "cannot resume: the study has changed since the checkpoints in {} were written ({diff}); delete that folder to start over",
                parts_dir.display()
            )));
        }
    } else {
        // A fresh start: parts without a manifest cannot be trusted to belong to this study.
        if parts_dir.exists() {
            std::fs::remove_dir_all(&parts_dir).map_err(io_err(&parts_dir))?;
        }
        std::fs::create_dir_all(&parts_dir).map_err(io_err(&parts_dir))?;
        atomic::write_atomic(&manifest_path, serde_json::to_string_pretty(&now).expect("json").as_bytes())
            .map_err(io_err(&manifest_path))?;
    }
    let all = chunks(study.count());
    let mine: Vec<usize> = match opts.shard {
        None => (0..all.len()).collect(),
        Some(s) => shard_chunks(study, s.index, s.count),
    };
    let meta = metadata(study);
    let parts = Parts::new(&parts_dir, &all, &meta);
    let saved = parts.saved()?;
    let todo: Vec<usize> = mine.iter().copied().filter(|c| !saved.contains_key(c)).collect();
    let points: usize = mine.iter().map(|&c| all[c].len()).sum();
    let bar = if opts.progress {
        let bar = indicatif::ProgressBar::new(points as u64);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} points  {per_sec}  ETA {eta}")
                .expect("template"),
        );
        bar.set_position((points - todo.iter().map(|&c| all[c].len()).sum::<usize>()) as u64);
        Some(bar)
    } else {
        None
    };
    let cache = GreenCache::new();
    // The points' plans, built in parallel before they run.
    let indices = todo.iter().flat_map(|&c| all[c].clone());
    let cases = indices.filter_map(|i| study.case(i).and_then(|case| case.resolve()).ok());
    cache.prepare(cases, crate::cache::MAX_MOVING_ENTRIES);
    let computed = AtomicUsize::new(0);
    let columns = schema();
    // Workers take the chunks to compute in grid order and hand their rows to the assembler, which
    // saves them in parts (the checkpoints) as they come and appends the chunks to the output in
    // grid order. All the file I/O is on that thread: no worker waits on the disk.
    let next = AtomicUsize::new(0);
    let threads = rayon::current_num_threads();
    let (tx, rx) = std::sync::mpsc::sync_channel::<(usize, Table)>(2 * threads);
    let assembled = std::thread::scope(|scope| {
        let assembler = scope.spawn(|| assemble(&output, &parts, &mine, &saved, rx));
        rayon::scope(|s| {
            for _ in 0..threads {
                let tx = tx.clone();
                let (next, all, todo, columns, cache, bar, computed) =
                    (&next, &all, &todo, &columns, &cache, &bar, &computed);
                s.spawn(move |_| {
                    while let Some(&c) = todo.get(next.fetch_add(1, Ordering::Relaxed)) {
                        let rows: Vec<Vec<Value>> = all[c]
                            .clone()
                            .map(|i| {
                                let case = study.case(i).expect("checked above");
                                let outcome = solve_point(cache, &case);
                                if let Some(b) = bar {
                                    b.inc(1);
                                }
                                row(columns, i, &case, &outcome)
                            })
                            .collect();
                        computed.fetch_add(rows.len(), Ordering::Relaxed);
                        if tx.send((c, rows_to_table(columns, &rows))).is_err() {
                            break; // the assembler has stopped on an error
                        }
                    }
                });
            }
        });
        drop(tx);
        assembler.join().expect("the assembler does not panic")
    });
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let failures = assembled?;
    // Retire the checkpoints in one atomic step (a rename), then delete them: a kill in between
    // leaves only a temporary folder, which the next run removes.
    let retired = atomic::temp_path(&parts_dir);
    std::fs::rename(&parts_dir, &retired).map_err(io_err(&parts_dir))?;
    std::fs::remove_dir_all(&retired).map_err(io_err(&retired))?;
    Ok(SweepReport {
        points,
        failures,
        computed: computed.load(Ordering::Relaxed),
        track_builds: cache.track_builds(),
        wall_s: start.elapsed().as_secs_f64(),
        output,
    })
}
