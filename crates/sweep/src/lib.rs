//! The sweep driver of wheelflat: study files, grid expansion, the track Green's-function cache,
//! the parallel fan-out, progress, and the Parquet and SVG outputs.
#![deny(missing_docs)]

pub mod atomic;
pub mod table;
pub mod plot;
pub mod cache;
pub mod study;
pub mod sweep;
pub mod report;
pub mod dataset;
