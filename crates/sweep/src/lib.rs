//! The sweep driver of wheelflat: study files and their grids ([`study`]), the track
//! Green's-function cache ([`cache`]) and the engine that solves one point ([`engine`]), the
//! one checkpointed, locked job runner ([`job`]) that sweeps ([`sweep`]) and limit searches
//! ([`limit`]) share, the merge of shards ([`merge`]) and the Slurm job array ([`slurm`]), and
//! the outputs: Parquet ([`table`], [`dataset`]), SVG ([`plot`], [`map`]), what a finished sweep
//! tells ([`report`]) and the files of every command ([`outputs`]), all written atomically
//! ([`atomic`]) by one writer at a time ([`lock`]). Everything the `wheelflat` binary does is
//! here; the binary parses the command line and turns errors into messages and exit codes.
//!
//! The layers, each using only those before it (no import circle): the study description (plain
//! data: grid, zip, `choose`, `limit` and `map` blocks) → the engine (cache, a point's case to its
//! summary, a panic kept to its point) → the job runner (output lock, manifest, resumption,
//! checkpoint parts; sweeps and limit searches on it) → the outputs (tables, charts, dataset).
//! The names of the outputs' columns and a point's [`columns::Status`] are shared by all, as is
//! the one error type ([`error::SweepError`]).
//!
//! The key design decision: a sweep is cut into chunks of consecutive grid points, whose size
//! depends only on the number of points, and every finished chunk goes to disk at once as its own
//! Parquet part. So memory does not grow with the grid, a killed sweep resumes where it stopped,
//! a shard is just a set of chunks, and the final `peaks.parquet` is the parts streamed in grid
//! order: the same bytes however many threads, resumptions or shards produced them. Every point
//! is computed from the same cached plans by the same arithmetic, so results are bit-identical
//! whatever the thread count.
#![deny(missing_docs)]

pub mod atomic;
pub mod cache;
pub mod columns;
pub mod dataset;
pub mod engine;
pub mod error;
pub mod files;
pub mod job;
pub mod limit;
pub mod lock;
pub mod map;
pub mod merge;
pub mod outputs;
pub mod plot;
pub mod report;
pub mod slurm;
pub mod statistics;
pub mod study;
pub mod sweep;
pub mod table;
pub mod units;

/// An error and its causes, each once, joined by `: ` (what anyhow's `{:#}` prints): errors of
/// this crate name their file in their own message and leave the cause to [`std::error::Error::source`].
pub fn error_chain(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut cause = error.source();
    while let Some(e) = cause {
        text += ": ";
        text += &e.to_string();
        cause = e.source();
    }
    text
}
