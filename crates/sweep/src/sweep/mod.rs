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
pub use rows::schema;
#[cfg(test)]
pub(crate) use rows::test_rows;
use rows::{row, rows_to_table};

use crate::cache::{GreenCache, PrepareInParallel};
use crate::columns;
use crate::engine::guarded;
use crate::job::fault::Fault;
use crate::job::{manifest, Job, JobSpec, Start};
use crate::outputs::{finish_outputs, Finished};
use crate::study::Study;
use crate::table::{read_parquet, Table};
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
    let start = Instant::now();
    let (job, how) = open(study, opts)?;
    run_job(study, opts, &job, how, start)
}

/// [`run_sweep`], then, for a whole study (not a shard), the files after `peaks.parquet`: its
/// chart, dataset and design answer ([`finish_outputs`]), all under the output's lock. What
/// `wheelflat sweep` does.
pub fn run_sweep_and_finish(study: &Study, opts: &SweepOptions) -> Result<(SweepReport, Option<Finished>), SweepError> {
    let start = Instant::now();
    let (job, how) = open(study, opts)?;
    let report = run_job(study, opts, &job, how, start)?;
    let finished = match opts.shard {
        None => Some(finish_outputs(study, &opts.out_dir)?),
        Some(_) => None,
    };
    drop(job); // the lock, held until the last file is written
    Ok((report, finished))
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
                let (next, all, todo, columns, cache, bar, computed) =
                    (&next, &all, &todo, &columns, &cache, &bar, &computed);
                s.spawn(move |_| {
                    while let Some(&c) = todo.get(next.fetch_add(1, Ordering::Relaxed)) {
                        let rows: Vec<Vec<Value>> = all[c]
                            .clone()
                            .map(|i| {
                                let case = study.case(i).expect("checked above");
                                let outcome = guarded(|| {
                                    fault.at_point(i);
                                    solve_point(cache, &case)
                                });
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
