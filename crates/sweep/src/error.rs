//! The error of every run, merge and output of this crate.

use crate::lock::LockError;
use crate::plot::PlotError;
use crate::table::TableError;
use std::path::Path;

/// Errors of a sweep, a limit study, a merge or the files they write.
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
    /// The caller cancelled the run ([`crate::job::Control::cancel`]): the chunks finished are
    /// saved as checkpoints, which a resumed run continues.
    #[error("cancelled: the points computed are saved as checkpoints; resume to continue")]
    Cancelled,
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
pub fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> SweepError + '_ {
    move |source| SweepError::Io { path: path.display().to_string(), source }
}
