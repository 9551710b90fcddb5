//! The sweep driver of wheelflat: study files, grid expansion, the track Green's-function cache,
//! the parallel fan-out, progress, and the Parquet and SVG outputs.
#![deny(missing_docs)]

pub mod atomic;
