//! The sweep driver of wheelflat: study files and their grids ([`study`]), the track
//! Green's-function cache ([`cache`]), the parallel fan-out with checkpoints ([`sweep`]), and the
//! outputs: Parquet ([`table`], [`dataset`]), SVG ([`plot`]) and what a finished sweep tells
//! ([`report`]), all written atomically ([`atomic`]).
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
pub mod dataset;
pub mod limit;
pub mod map;
pub mod plot;
pub mod report;
pub mod study;
pub mod sweep;
pub mod table;
pub mod units;
