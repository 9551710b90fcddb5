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

use crate::atomic;
use crate::cache::GreenCache;
use crate::lock::{LockError, OutputLock};
use crate::outputs::{finish_outputs, Finished};
use crate::plot::PlotError;
use crate::study::Study;
use crate::table::{read_parquet, Column, Kind, ParquetWriter, Table, TableError};
use rayon::prelude::*;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;
use wheelflat_core::{solve_summary, Case, Error, Summary};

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
    pub shard: Option<(usize, usize)>,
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

/// The number of points per chunk: a function of the grid size only.
pub fn chunk_points(total: usize) -> usize {
    total.div_ceil(128).clamp(1, 512)
}

/// The schema of a sweep's table: point, every case parameter (with `flat_passages` as the
/// summary's count), the remaining summary fields, and status.
pub fn schema() -> Vec<(String, Kind)> {
    let mut s = vec![(POINT_COLUMN.to_string(), Kind::F64)];
    let defaults = Case::default();
    for name in Case::NAMES {
        let kind = if defaults.get(name).is_some_and(|v| v.is_string()) { Kind::Str } else { Kind::F64 };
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
fn row(schema: &[(String, Kind)], index: usize, case: &Case, outcome: &Result<Summary, Error>) -> Vec<Value> {
    let filled = case.to_json();
    let summary = outcome.as_ref().ok();
    schema
        .iter()
        .map(|(name, _)| match name.as_str() {
            POINT_COLUMN => json!(index),
            REQUESTED_PASSAGES_COLUMN => json!(case.flat_passages),
            STATUS_COLUMN => json!(match outcome {
                Ok(_) => "ok".to_string(),
                Err(e) => e.to_string(),
            }),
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

fn rows_to_table(schema: &[(String, Kind)], rows: &[Vec<Value>]) -> Table {
    let mut t = Table::new();
    for (c, (name, kind)) in schema.iter().enumerate() {
        match kind {
            Kind::F64 => t.push_f64(name, rows.iter().map(|r| r[c].as_f64().unwrap_or(f64::NAN)).collect()),
            Kind::Str => t.push_str(name, rows.iter().map(|r| r[c].as_str().unwrap_or("").to_string()).collect()),
        }
    }
    t
}

/// Solves one grid point; every failure becomes its status, so one bad point never stops a sweep.
pub fn solve_point(cache: &GreenCache, case: &Case) -> Result<Summary, Error> {
    let (problem, method) = case.resolve()?;
    let plan = cache.plan(&problem, &method);
    solve_summary(&problem, &method, &plan)
}

/// The chunks (ranges of point indices) of a grid.
pub fn chunks(total: usize) -> Vec<std::ops::Range<usize>> {
    let size = chunk_points(total);
    (0..total.div_ceil(size)).map(|c| c * size..((c + 1) * size).min(total)).collect()
}

/// The chunks of shard `k` of `n`: chunks are dealt to shards by estimated cost (simulated steps),
/// largest first to the least loaded shard, so shards take about the same time.
pub fn shard_chunks(study: &Study, k: usize, n: usize) -> Vec<usize> {
    let all = chunks(study.count());
    let cost = |r: &std::ops::Range<usize>| -> f64 {
        r.clone().map(|i| study.case(i).map(|c| c.end_time_s() / c.time_step_s).unwrap_or(1.0)).sum()
    };
    let mut order: Vec<(f64, usize)> = all.iter().enumerate().map(|(i, r)| (cost(r), i)).collect();
    order.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let mut load = vec![0.0_f64; n];
    let mut mine = Vec::new();
    for (c, i) in order {
        let s = (0..n).min_by(|&a, &b| load[a].total_cmp(&load[b]).then(a.cmp(&b))).expect("n >= 1");
        load[s] += c;
        if s == k {
            mine.push(i);
        }
    }
    mine.sort_unstable();
    mine
}

/// Builds the speed plans of the points to compute, in parallel, before the points run: otherwise
/// threads that reach the same speed at the same moment wait for one another's plan, and plan
/// building becomes serial. Plans past the cache's capacity are left to be built on demand.
fn prepare_plans(study: &Study, todo: &[usize], all: &[std::ops::Range<usize>], cache: &GreenCache) {
    let mut seen = std::collections::HashSet::new();
    let mut first_points = Vec::new();
    for &c in todo {
        for i in all[c].clone() {
            let Ok((problem, method)) = study.case(i).and_then(|case| case.resolve()) else { continue };
            if seen.insert(crate::cache::plan_key(&problem, &method)) {
                first_points.push((problem, method));
                if first_points.len() >= crate::cache::MAX_MOVING_ENTRIES {
                    break;
                }
            }
        }
    }
    first_points.par_iter().for_each(|(problem, method)| {
        let plan = cache.plan(problem, method);
        if method.solver == wheelflat_core::SolverMethod::Fast {
            plan.fast_track();
        }
    });
}

/// Points a checkpoint part holds at least (the last one of a run may hold fewer): small chunks
/// are saved several to a part. Every part costs a file, its fsyncs and a Parquet encoding on the
/// assembler thread, which shares the cores with the workers, so parts of a few points would cost
/// the sweep's compute time (README, Performance). The chunks themselves (what threads take, what
/// shards are dealt) stay as small as they are.
pub const PART_POINTS: usize = 32;

/// Points a row group of the output holds at least (the last may hold fewer): consecutive chunks
/// are gathered into one. A row group has a fixed cost for the assembler whatever its size, and
/// one per small chunk would also make the footer long.
pub const ROW_GROUP_POINTS: usize = 64;

/// The output file of a run or a merge: whole chunks appended in grid order, gathered into row
/// groups of at least [`ROW_GROUP_POINTS`] points. The grouping depends only on the sequence of
/// chunks, so a merge of shards, which appends every chunk of the grid in order, writes the same
/// file as a single run, byte for byte.
pub struct OutputWriter {
    writer: ParquetWriter,
    /// Chunks appended and not yet written, fewer than ROW_GROUP_POINTS rows.
    pending: Option<Table>,
}

impl OutputWriter {
    /// Starts the output at a temporary name beside `path` (see [`ParquetWriter::create`]).
    pub fn create(path: &Path, metadata: &[(String, String)]) -> Result<OutputWriter, TableError> {
        Ok(OutputWriter { writer: ParquetWriter::create(path, &schema(), metadata)?, pending: None })
    }

    /// Appends the next chunk, writing a row group once the chunks appended hold enough points.
    pub fn push(&mut self, chunk: Table) -> Result<(), TableError> {
        let group = match self.pending.take() {
            Some(mut group) => {
                group.append(&chunk)?;
                group
            }
            None => chunk,
        };
        if group.rows() >= ROW_GROUP_POINTS {
            self.writer.write(&group)
        } else {
            self.pending = Some(group);
            Ok(())
        }
    }

    /// Writes what is left, then puts the file in place (see [`ParquetWriter::finish`]).
    pub fn finish(mut self) -> Result<(), TableError> {
        if let Some(group) = self.pending.take() {
            self.writer.write(&group)?;
        }
        self.writer.finish()
    }
}

/// Chunks that arrived before their turn and are kept in memory; beyond that many, saved ones are
/// read back from their parts when their turn comes. With the channel's 2 per thread, one being
/// computed per thread and fewer than [`PART_POINTS`] rows not yet saved, memory holds a bounded
/// number of chunks whatever the grid.
const MAX_PENDING_CHUNKS: usize = 16;

/// The checkpoint parts of a run: files `part-NNNNNN.parquet` in one folder, each holding whole
/// chunks (NNNNNN the first), their rows in point order.
pub struct Parts<'a> {
    dir: &'a Path,
    chunks: &'a [std::ops::Range<usize>],
    meta: &'a [(String, String)],
}

impl<'a> Parts<'a> {
    /// The parts in `dir` of a grid cut into `chunks`.
    pub fn new(dir: &'a Path, chunks: &'a [std::ops::Range<usize>], meta: &'a [(String, String)]) -> Parts<'a> {
        Parts { dir, chunks, meta }
    }

    /// Which chunks the parts already in the folder hold, and where.
    pub fn saved(&self) -> Result<std::collections::HashMap<usize, PathBuf>, SweepError> {
        let mut saved = std::collections::HashMap::new();
        let size = self.chunks.first().map_or(1, |r| r.len().max(1));
        for entry in std::fs::read_dir(self.dir).map_err(io_err(self.dir))? {
            let path = entry.map_err(io_err(self.dir))?.path();
            let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            if !(name.starts_with("part-") && name.ends_with(".parquet")) {
                continue;
            }
            let (table, _) = read_parquet(&path)?;
            for &p in table.f64s(POINT_COLUMN).unwrap_or(&[]) {
                saved.insert(p as usize / size, path.clone());
            }
        }
        Ok(saved)
    }

    /// Saves chunks (their index and rows) as one part, atomically; returns its path.
    fn save(&self, chunks: &mut [(usize, &Table)]) -> Result<PathBuf, SweepError> {
        chunks.sort_by_key(|(c, _)| *c);
        let path = self.dir.join(format!("part-{:06}.parquet", chunks[0].0));
        let tables: Vec<&Table> = chunks.iter().map(|(_, t)| *t).collect();
        let table = Table::concat(&tables)?;
        crate::table::write_parquet(&path, &table, self.meta, table.rows().max(1))?;
        Ok(path)
    }

    /// Chunk `c`'s rows, from the part at `path`.
    fn read(&self, path: &Path, c: usize) -> Result<Table, SweepError> {
        let (table, _) = read_parquet(path)?;
        let points = table.f64s(POINT_COLUMN).unwrap_or(&[]);
        let range = &self.chunks[c];
        let start = points.iter().position(|&p| p as usize == range.start);
        match start {
            Some(s) if s + range.len() <= points.len() => Ok(table.slice(s..s + range.len())),
            _ => Err(SweepError::Input(format!(
                "{} does not hold chunk {c}; delete its folder to start over",
                path.display()
            ))),
        }
    }
}

/// Appends the chunks `mine` (in increasing order) to `output`, and saves the chunks computed by
/// this run (all but those a killed run left in `saved`, arriving on `rx` in any order) in parts of
/// at least [`PART_POINTS`] points as they come. The others are read back from their parts.
/// Returns the number of failed points.
fn assemble(
    output: &Path,
    parts: &Parts,
    mine: &[usize],
    saved: &std::collections::HashMap<usize, PathBuf>,
    rx: std::sync::mpsc::Receiver<(usize, Table)>,
) -> Result<usize, SweepError> {
    use std::collections::{BTreeMap, HashMap};
    debug_assert!(mine.windows(2).all(|w| w[0] < w[1]));
    let mut writer = OutputWriter::create(output, parts.meta)?;
    // Received chunks still needed in memory: not yet written to the output, or not yet saved.
    let mut held: BTreeMap<usize, Table> = BTreeMap::new();
    // Received chunks not yet saved, and their rows; where each saved chunk is.
    let (mut unsaved, mut unsaved_rows) = (Vec::<usize>::new(), 0);
    let mut on_disk: HashMap<usize, PathBuf> = saved.clone();
    // The chunks below this one are in the output (`mine` increases).
    let mut written_below = 0;
    let mut failures = 0;
    // Saves the unsaved chunks as one part, and lets go of those already in the output.
    let save = |held: &mut BTreeMap<usize, Table>,
                unsaved: &mut Vec<usize>,
                on_disk: &mut HashMap<usize, PathBuf>,
                written_below: usize|
     -> Result<(), SweepError> {
        if unsaved.is_empty() {
            return Ok(());
        }
        let mut chunks: Vec<(usize, &Table)> = unsaved.iter().map(|c| (*c, &held[c])).collect();
        let path = parts.save(&mut chunks)?;
        for c in unsaved.drain(..) {
            on_disk.insert(c, path.clone());
            if c < written_below {
                held.remove(&c);
            }
        }
        Ok(())
    };
    let mut run = || -> Result<(), SweepError> {
        for &c in mine {
            let part = if saved.contains_key(&c) {
                parts.read(&saved[&c], c)?
            } else {
                while !held.contains_key(&c) && !on_disk.contains_key(&c) {
                    let Ok((k, table)) = rx.recv() else {
                        return Err(SweepError::Input("the sweep stopped before every point was computed".into()));
                    };
                    unsaved_rows += table.rows();
                    held.insert(k, table);
                    unsaved.push(k);
                    if unsaved_rows >= PART_POINTS {
                        save(&mut held, &mut unsaved, &mut on_disk, written_below)?;
                        unsaved_rows = 0;
                    }
                    // Too many early chunks: let go of the saved ones furthest ahead.
                    while held.len() > MAX_PENDING_CHUNKS {
                        let Some(&far) = held.keys().rev().find(|k| **k != c && on_disk.contains_key(k)) else { break };
                        held.remove(&far);
                    }
                }
                match held.get(&c) {
                    Some(table) => table.clone(),
                    None => parts.read(&on_disk[&c], c)?,
                }
            };
            if let Some(Column::Str(status)) = part.column(STATUS_COLUMN) {
                failures += status.iter().filter(|s| *s != "ok").count();
            }
            writer.push(part)?;
            written_below = c + 1;
            if on_disk.contains_key(&c) {
                held.remove(&c);
            }
        }
        Ok(())
    };
    let looped = run();
    // What is not saved yet is saved, whether the loop ended or failed: before the output is
    // complete a kill loses nothing, and an error throws no computed point away.
    let saved_rest = save(&mut held, &mut unsaved, &mut on_disk, written_below);
    looped?;
    saved_rest?;
    writer.finish()?;
    Ok(failures)
}

/// The output file of a run: `peaks.parquet`, or `shard-K-of-N.parquet`.
pub fn output_name(shard: Option<(usize, usize)>) -> String {
    match shard {
        None => "peaks.parquet".to_string(),
        Some((k, n)) => format!("shard-{k}-of-{n}.parquet"),
    }
}

/// The key-value metadata of every output: the study, the engine version, the method settings.
pub fn metadata(study: &Study) -> Vec<(String, String)> {
    let mut base = Case::default();
    let _ = base.apply(&study.base); // checked when the study was parsed
    let base = base.to_json();
    let method: serde_json::Map<String, Value> =
        ["time_step_s", "green_horizon_s", "green_max_frequency_hz", "green_frequency_step_hz", "solver_method"]
            .iter()
            .map(|k| (k.to_string(), base[*k].clone()))
            .collect();
    vec![
        ("wheelflat.study".to_string(), study.json.to_string()),
        ("wheelflat.engine_version".to_string(), wheelflat_core::VERSION.to_string()),
        ("wheelflat.method".to_string(), Value::Object(method).to_string()),
        ("wheelflat.swept".to_string(), json!(study.swept_names()).to_string()),
        ("wheelflat.peak_refinement".to_string(), crate::outputs::PEAK_REFINEMENT.to_string()),
    ]
}

/// The checkpoint manifest: what the parts belong to.
fn manifest(study: &Study, shard: Option<(usize, usize)>) -> Value {
    json!({
        "study": study.json,
        "engine_version": wheelflat_core::VERSION,
        "points": study.count(),
        "chunk_points": chunk_points(study.count()),
        "shard": shard.map(|(k, n)| json!([k, n])),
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

fn finished(study: &Study, output: &Path, start: Instant) -> Result<SweepReport, SweepError> {
    let (table, meta) = read_parquet(output)?;
    let expected = metadata(study);
    for key in ["wheelflat.study", "wheelflat.engine_version"] {
        let get = |m: &[(String, String)]| m.iter().find(|(k, _)| k == key).map(|(_, v)| v.clone());
        if get(&meta) != get(&expected) {
            return Err(SweepError::Input(format!(
                "cannot resume: {} was written by another study or engine version ({key} differs); delete it to start over",
                output.display()
            )));
        }
    }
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
        Some((k, n)) => format!("shard-{k}-of-{n}.parts"),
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
        Some((k, n)) => shard_chunks(study, k, n),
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
    prepare_plans(study, &todo, &all, &cache);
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows for the points `range` of chunk `c`: every column of the schema, the point index in
    /// `point`, some failures in `status`.
    fn rows_of(c: usize, range: std::ops::Range<usize>) -> Table {
        let columns = schema();
        let rows: Vec<Vec<Value>> = range
            .enumerate()
            .map(|(r, point)| {
                columns
                    .iter()
                    .map(|(name, kind)| match (name.as_str(), kind) {
                        (POINT_COLUMN, _) => json!(point as f64),
                        (STATUS_COLUMN, _) => json!(if (c + r).is_multiple_of(5) { "failed" } else { "ok" }),
                        (_, Kind::Str) => json!("x"),
                        (_, Kind::F64) => json!((c * 10 + r) as f64),
                    })
                    .collect()
            })
            .collect();
        rows_to_table(&columns, &rows)
    }

    /// Chunk `c` of a grid of 3-point chunks.
    fn chunk_table(c: usize) -> Table {
        rows_of(c, 3 * c..3 * c + 3)
    }

    /// A part may hold chunks that are not neighbours (a shard's), and the grid's last chunk may
    /// be shorter: `saved` and `read` find each of them.
    #[test]
    fn parts_find_short_and_scattered_chunks() {
        let dir = tempfile::tempdir().unwrap();
        let all = chunks(301); // 3-point chunks, the last (100) of 1 point
        assert_eq!((all.len(), all[100].clone()), (101, 300..301));
        let meta = vec![];
        let parts = Parts::new(dir.path(), &all, &meta);
        let table = |c: usize| rows_of(c, all[c].clone());
        let (t3, t50, t99, t100) = (table(3), table(50), table(99), table(100));
        parts.save(&mut [(50, &t50), (3, &t3)]).unwrap();
        parts.save(&mut [(100, &t100), (99, &t99)]).unwrap();
        let saved = parts.saved().unwrap();
        assert_eq!(saved.len(), 4);
        assert_eq!(saved[&3], saved[&50]);
        assert_eq!(saved[&3], dir.path().join("part-000003.parquet"));
        assert_eq!(saved[&100], dir.path().join("part-000099.parquet"));
        for (c, t) in [(3, &t3), (50, &t50), (99, &t99), (100, &t100)] {
            assert_eq!(&parts.read(&saved[&c], c).unwrap(), t, "chunk {c}");
        }
        // A part that does not hold the chunk asked for is an error, not wrong rows.
        assert!(parts.read(&saved[&3], 4).is_err());
    }

    /// The assembler saves the chunks it is sent in parts of at least PART_POINTS points, and
    /// writes the output in grid order whatever order they arrive in (holding at most
    /// MAX_PENDING_CHUNKS, reading the rest back); chunks a killed run saved come from its parts.
    #[test]
    fn the_assembler_saves_parts_and_writes_grid_order_from_any_arrival_order() {
        let root = tempfile::tempdir().unwrap();
        let n = 3 * MAX_PENDING_CHUNKS;
        let all: Vec<std::ops::Range<usize>> = (0..n).map(|c| 3 * c..3 * c + 3).collect();
        let meta = vec![("k".to_string(), "v".to_string())];
        let mine: Vec<usize> = (0..n).collect();
        let none = std::collections::HashMap::new();
        let send = |order: &[usize]| {
            let (tx, rx) = std::sync::mpsc::sync_channel(n);
            for &c in order {
                tx.send((c, chunk_table(c))).unwrap();
            }
            rx
        };
        let fresh = |name: &str| {
            let dir = root.path().join(name);
            std::fs::create_dir_all(&dir).unwrap();
            dir
        };
        let part_files = |dir: &Path| std::fs::read_dir(dir).unwrap().count();
        // In order, from nothing on disk: every chunk saved, as few 3-point chunks a part as make
        // PART_POINTS.
        let dir_a = fresh("a");
        let parts = Parts::new(&dir_a, &all, &meta);
        let expected = root.path().join("expected.parquet");
        assemble(&expected, &parts, &mine, &none, send(&mine)).unwrap();
        let saved = parts.saved().unwrap();
        assert_eq!(saved.len(), n);
        assert_eq!(part_files(&dir_a), n.div_ceil(PART_POINTS.div_ceil(3)));
        for c in 0..n {
            assert_eq!(parts.read(&saved[&c], c).unwrap(), chunk_table(c), "chunk {c}");
        }
        // The output's row groups: whole 3-point chunks, as few as make ROW_GROUP_POINTS, the last
        // one shorter.
        use parquet::file::reader::FileReader;
        let reader = parquet::file::reader::SerializedFileReader::new(std::fs::File::open(&expected).unwrap()).unwrap();
        let rows: Vec<i64> = reader.metadata().row_groups().iter().map(|g| g.num_rows()).collect();
        let group = 3 * ROW_GROUP_POINTS.div_ceil(3) as i64;
        let mut want = vec![group; 3 * n / group as usize];
        want.extend(Some(3 * n as i64 % group).filter(|&r| r > 0));
        assert_eq!(rows, want);
        // Chunks 1 and 7 saved by a killed run; the others arrive last first, so all but one
        // arrive before their turn and many are read back.
        let dir_b = fresh("b");
        let parts = Parts::new(&dir_b, &all, &meta);
        for c in [1, 7] {
            parts.save(&mut [(c, &chunk_table(c))]).unwrap();
        }
        let saved = parts.saved().unwrap();
        assert_eq!(saved.keys().copied().collect::<std::collections::BTreeSet<_>>(), [1, 7].into());
        let todo: Vec<usize> = mine.iter().copied().filter(|c| !saved.contains_key(c)).collect();
        let reversed: Vec<usize> = todo.iter().rev().copied().collect();
        let out = root.path().join("out.parquet");
        let failures = assemble(&out, &parts, &mine, &saved, send(&reversed)).unwrap();
        assert_eq!(failures, (0..n).map(|c| (0..3).filter(|r| (c + r).is_multiple_of(5)).count()).sum::<usize>());
        assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(&expected).unwrap());
        assert_eq!(parts.saved().unwrap().len(), n);
        // A chunk that never arrives is an error, and no output is left.
        let dir_c = fresh("c");
        let parts = Parts::new(&dir_c, &all, &meta);
        let short = root.path().join("short.parquet");
        assert!(assemble(&short, &parts, &mine, &none, send(&[0])).is_err());
        assert!(!short.exists());
    }
}
