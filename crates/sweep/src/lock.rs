//! One writer per output: an exclusive OS lock on a small file beside what a run writes.
//!
//! Two runs writing one output (a Slurm task requeued while its first run still lives, a second
//! `--resume` started by hand) would remove each other's temporary files. So a sweep, a shard and
//! a merge each take the lock of their output before they touch the folder, and hold it until
//! their last file is written. The lock is per output (`.lock-peaks`, `.lock-shard-K-of-N`), not
//! per folder, so shards still run side by side into one folder. It is the kernel's
//! ([`std::fs::File::try_lock`]): released when the process ends, however it ends, so a killed run
//! leaves no stale lock. The holder writes its PID into the file, so a refused run can name it.
//! The file itself stays (removing it would let a third run lock a new file while a second still
//! holds the old one).

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The name of the lock file of the output `output_name` (such as `peaks.parquet`).
pub fn lock_name(output_name: &str) -> String {
    format!(".lock-{}", output_name.strip_suffix(".parquet").unwrap_or(output_name))
}

/// Why a lock could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another process holds it.
    #[error(
        "{dir}: {output} is being written by another wheelflat process (PID {pid}); wait for it to finish or stop it"
    )]
    Held {
        /// The output folder.
        dir: String,
        /// The output it writes.
        output: String,
        /// The holder's PID, as it wrote it (`unknown` if it has not yet).
        pid: String,
    },
    /// The lock file could not be opened or locked.
    #[error("{path}: cannot lock")]
    Io {
        /// The lock file.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
}

/// A held lock on one output; released when dropped (or when the process ends).
#[derive(Debug)]
pub struct OutputLock {
    file: File,
    path: PathBuf,
}

impl OutputLock {
    /// Takes the lock of the output `output_name` in `dir` (which must exist), or fails at once if
    /// another process holds it.
    pub fn acquire(dir: &Path, output_name: &str) -> Result<OutputLock, LockError> {
        let path = dir.join(lock_name(output_name));
        let io = |source| LockError::Io { path: path.display().to_string(), source };
        let mut file =
            OpenOptions::new().read(true).write(true).create(true).truncate(false).open(&path).map_err(io)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                return Err(LockError::Held {
                    dir: dir.display().to_string(),
                    output: output_name.to_string(),
                    pid: holder_pid(&mut file),
                })
            }
            Err(TryLockError::Error(e)) => return Err(io(e)),
        }
        let pid = std::process::id().to_string();
        (|| {
            file.set_len(0)?;
            file.seek(SeekFrom::Start(0))?;
            file.write_all(pid.as_bytes())
        })()
        .map_err(io)?;
        Ok(OutputLock { file, path })
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for OutputLock {
    fn drop(&mut self) {
        let _ = self.file.unlock();
    }
}

/// The PID the holder wrote; it writes it just after taking the lock, so a moment is allowed.
fn holder_pid(file: &mut File) -> String {
    let start = Instant::now();
    loop {
        let mut text = String::new();
        let read = file.seek(SeekFrom::Start(0)).and_then(|_| file.read_to_string(&mut text));
        let pid = text.trim();
        if read.is_ok() && !pid.is_empty() && pid.chars().all(|c| c.is_ascii_digit()) {
            return pid.to_string();
        }
        if start.elapsed() > Duration::from_millis(200) {
            return "unknown".to_string();
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_on_one_output_is_refused_naming_the_holder_and_others_are_free() {
        let dir = tempfile::tempdir().unwrap();
        let first = OutputLock::acquire(dir.path(), "peaks.parquet").unwrap();
        assert_eq!(first.path(), dir.path().join(".lock-peaks"));
        assert_eq!(std::fs::read_to_string(first.path()).unwrap(), std::process::id().to_string());
        // The kernel's lock is per open file: a second open in this process is refused as another
        // process would be.
        match OutputLock::acquire(dir.path(), "peaks.parquet") {
            Err(LockError::Held { pid, .. }) => assert_eq!(pid, std::process::id().to_string()),
            other => panic!("expected Held, got {other:?}"),
        }
        // Another output in the same folder (a shard) is free.
        let shard = OutputLock::acquire(dir.path(), "shard-0-of-2.parquet").unwrap();
        assert_eq!(shard.path(), dir.path().join(".lock-shard-0-of-2"));
        drop(first);
        OutputLock::acquire(dir.path(), "peaks.parquet").unwrap();
    }
}
