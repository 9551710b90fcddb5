//! Running a study's grid: the fan-out over threads and the assembled `peaks.parquet`, on the
//! shared job runner ([`crate::job`]: the output's lock, the checkpoints, resumption).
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

mod output;
mod rows;

pub use crate::columns::{POINT_COLUMN, REQUESTED_PASSAGES_COLUMN, STATUS_COLUMN};
pub use crate::engine::solve_point;
pub(crate) use crate::error::io_err;
pub use crate::error::SweepError;
pub use crate::job::{check_same_run, chunk_points, chunks, shard_chunks, Parts, Shard, PART_POINTS};
pub use crate::study::metadata;
use output::assemble;
pub use output::{output_name, OutputWriter, ROW_GROUP_POINTS};
#[cfg(test)]
pub(crate) use rows::test_rows;
use rows::{row, rows_to_table};
pub use rows::{schema, text_column};

use crate::cache::{GreenCache, PrepareInParallel};
use crate::columns;
use crate::engine::guarded;
use crate::job::fault::Fault;
pub use crate::job::Control;
use crate::job::{manifest, Job, JobSpec, Start, Tally};
use crate::outputs::{finish_outputs, Finished};
use crate::study::Study;
use crate::table::{read_parquet, Kind, Table};
use serde_json::Value;
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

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

fn finished(study: &Study, job: &Job, start: Instant) -> Result<SweepReport, SweepError> {
    let output = job.output();
    let (table, meta) = read_parquet(output)?;
    let expected = metadata(study);
    check_same_run(output, &meta, &expected)?;
    let failures = table.strs(STATUS_COLUMN).map(columns::failures).unwrap_or(0);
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
    run_sweep_with(study, opts, Control::default())
}

/// [`run_sweep`], watched and stoppable through `control` ([`Control`]): a cancelled run saves
/// its finished chunks and ends with [`SweepError::Cancelled`], a folder `resume` continues.
pub fn run_sweep_with(study: &Study, opts: &SweepOptions, control: Control) -> Result<SweepReport, SweepError> {
    let start = Instant::now();
    let (job, how) = open(study, opts)?;
    run_job(study, opts, &job, how, start, control)
}

/// [`run_sweep`], then, for a whole study (not a shard), the files after `peaks.parquet`: its
/// chart, dataset and design answer ([`finish_outputs`]), all under the output's lock. What
/// `wheelflat sweep` does.
pub fn run_sweep_and_finish(study: &Study, opts: &SweepOptions) -> Result<(SweepReport, Option<Finished>), SweepError> {
    run_sweep_and_finish_with(study, opts, Control::default())
}

/// [`run_sweep_and_finish`], watched and stoppable through `control` (see [`run_sweep_with`]):
/// what the Python binding's `wheelflat.sweep(study, out=...)` does.
pub fn run_sweep_and_finish_with(
    study: &Study,
    opts: &SweepOptions,
    control: Control,
) -> Result<(SweepReport, Option<Finished>), SweepError> {
    let start = Instant::now();
    let (job, how) = open(study, opts)?;
    let report = run_job(study, opts, &job, how, start, control)?;
    let finished = match opts.shard {
        None => Some(finish_outputs(study, &opts.out_dir)?),
        Some(_) => None,
    };
    drop(job); // the lock, held until the last file is written
    Ok((report, finished))
}

/// Runs a whole study in memory and returns its table: the rows `peaks.parquet` would hold, the
/// same bits, with nothing written to disk (no folder, no lock, no checkpoints). Watched and
/// stoppable through `control`; a cancelled run returns [`SweepError::Cancelled`] and keeps
/// nothing. What the Python binding's `wheelflat.sweep(study)` does.
pub fn sweep_table(study: &Study, control: Control) -> Result<Table, SweepError> {
    study.check_points().map_err(|e| SweepError::Input(e.to_string()))?;
    let all = chunks(study.count());
    let todo: Vec<usize> = (0..all.len()).collect();
    let cache = GreenCache::for_loads(study.loads());
    prepare(study, &all, &todo, &cache, control);
    let (columns, fault) = (schema(), Fault::from_env().unwrap_or_default());
    let tally = Tally::new(control, 0, study.count(), None);
    // As a run into a folder: threads take the chunks in grid order.
    let next = AtomicUsize::new(0);
    let slots: Vec<std::sync::Mutex<Option<Table>>> = todo.iter().map(|_| std::sync::Mutex::new(None)).collect();
    rayon::scope(|s| {
        for _ in 0..rayon::current_num_threads() {
            let (next, all, todo, columns, cache, tally, slots) =
                (&next, &all, &todo, &columns, &cache, &tally, &slots);
            s.spawn(move |_| {
                while let Some(&c) = todo.get(next.fetch_add(1, Ordering::Relaxed)) {
                    let Some(table) = compute_chunk(study, columns, all[c].clone(), cache, fault, tally) else {
                        break; // cancelled
                    };
                    *slots[c].lock().unwrap_or_else(|e| e.into_inner()) = Some(table);
                }
            });
        }
    });
    let tables: Option<Vec<Table>> =
        slots.into_iter().map(|m| m.into_inner().unwrap_or_else(|e| e.into_inner())).collect();
    let tables = tables.ok_or(SweepError::Cancelled)?;
    if tables.is_empty() {
        return Ok(rows_to_table(&columns, &[]));
    }
    Ok(Table::concat(&tables.iter().collect::<Vec<_>>())?)
}

/// The plans of the chunks `todo`'s points, built in parallel before they run (unless the run is
/// cancelled meanwhile).
fn prepare(study: &Study, all: &[std::ops::Range<usize>], todo: &[usize], cache: &GreenCache, control: Control) {
    let indices = todo.iter().flat_map(|&c| all[c].clone());
    let cases = indices.filter_map(|i| study.case(i).and_then(|case| case.resolve()).ok());
    let fault = Fault::from_env().unwrap_or_default();
    cache.prepare_unless(cases, crate::cache::MAX_MOVING_ENTRIES, &|k| {
        fault.at_plan(k);
        control.cancelled()
    });
}

/// The rows of the points `range` (one chunk), or `None` when the run is cancelled before one of
/// them.
fn compute_chunk(
    study: &Study,
    columns: &[(String, Kind)],
    range: std::ops::Range<usize>,
    cache: &GreenCache,
    fault: Fault,
    tally: &Tally,
) -> Option<Table> {
    let mut rows: Vec<Vec<Value>> = Vec::with_capacity(range.len());
    for i in range {
        if tally.cancelled() {
            return None;
        }
        let case = study.case(i).expect("checked above");
        let outcome = guarded(|| {
            fault.at_point(i);
            solve_point(cache, &case)
        });
        tally.one_done();
        rows.push(row(columns, i, &case, &outcome));
    }
    Some(rows_to_table(columns, &rows))
}

/// Checks every point before any work starts, then opens the job (the folder checked, its lock
/// taken, the checkpoints ready).
fn open(study: &Study, opts: &SweepOptions) -> Result<(Job, Start), SweepError> {
    study.check_points().map_err(|e| SweepError::Input(e.to_string()))?;
    let parts = match opts.shard {
        None => "parts".to_string(),
        Some(Shard { index, count }) => format!("shard-{index}-of-{count}.parts"),
    };
    let spec = JobSpec {
        dir: &opts.out_dir,
        output: output_name(opts.shard),
        parts,
        manifest: manifest(study, opts.shard),
        resume: opts.resume,
        what: "sweep",
    };
    Job::open(&spec)
}

/// The sweep itself, in an opened job.
fn run_job(
    study: &Study,
    opts: &SweepOptions,
    job: &Job,
    how: Start,
    start: Instant,
    control: Control,
) -> Result<SweepReport, SweepError> {
    if how == Start::Finished {
        // A finished run: accept it if it is of this study and engine, compute nothing.
        return finished(study, job, start);
    }
    let output = job.output().to_path_buf();
    let all = chunks(study.count());
    let mine: Vec<usize> = match opts.shard {
        None => (0..all.len()).collect(),
        Some(s) => shard_chunks(study, s.index, s.count),
    };
    let meta = metadata(study);
    let parts = Parts::new(job.parts_dir(), &all, &meta);
    let saved = parts.saved()?;
    let todo: Vec<usize> = mine.iter().copied().filter(|c| !saved.contains_key(c)).collect();
    let points: usize = mine.iter().map(|&c| all[c].len()).sum();
    let done_before = points - todo.iter().map(|&c| all[c].len()).sum::<usize>();
    let tally = Tally::new(control, done_before, points, opts.progress.then_some("points"));
    let cache = GreenCache::for_loads(study.loads());
    prepare(study, &all, &todo, &cache, control);
    let computed = AtomicUsize::new(0);
    let columns = schema();
    let fault = Fault::from_env().unwrap_or_default();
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
                let (next, all, todo, columns, cache, tally, computed) =
                    (&next, &all, &todo, &columns, &cache, &tally, &computed);
                s.spawn(move |_| {
                    while let Some(&c) = todo.get(next.fetch_add(1, Ordering::Relaxed)) {
                        let Some(table) = compute_chunk(study, columns, all[c].clone(), cache, fault, tally) else {
                            break; // cancelled: the chunk is not finished
                        };
                        computed.fetch_add(table.rows(), Ordering::Relaxed);
                        if tx.send((c, table)).is_err() {
                            break; // the assembler has stopped on an error
                        }
                    }
                });
            }
        });
        drop(tx);
        assembler.join().expect("the assembler does not panic")
    });
    drop(tally);
    let failures = match assembled {
        // The assembler saved every chunk it was sent and stopped short of the output.
        Err(_) if control.cancelled() => return Err(SweepError::Cancelled),
        other => other?,
    };
    job.retire()?;
    Ok(SweepReport {
        points,
        failures,
        computed: computed.load(Ordering::Relaxed),
        track_builds: cache.track_builds(),
        wall_s: start.elapsed().as_secs_f64(),
        output,
    })
}
