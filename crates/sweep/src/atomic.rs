//! Atomic output: write to a temporary name in the same folder, fsync, then rename.
//!
//! A crash at any moment leaves either the old file, or no file, or the whole new file at the final
//! path, never a half-written one. Temporary names start with `.` and end with `.tmp`.

use std::fs::{self, File};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// The temporary path used while `path` is being written.
pub fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// Removes what killed runs left of `path`'s temporary names (files or folders), of any process.
pub fn remove_stale_temps(path: &Path) {
    let (Some(dir), Some(name)) = (path.parent(), path.file_name()) else { return };
    let dir = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
    let prefix = format!(".{}.", name.to_string_lossy());
    for entry in fs::read_dir(dir).into_iter().flatten().flatten() {
        let n = entry.file_name().to_string_lossy().into_owned();
        if n.starts_with(&prefix) && n.ends_with(".tmp") {
            let p = entry.path();
            let _ = if p.is_dir() { fs::remove_dir_all(&p) } else { fs::remove_file(&p) };
        }
    }
}

/// Writes `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let tmp = write_temp(path, bytes)?;
    let result = commit(&tmp, path);
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// The first half of [`write_atomic`]: writes `bytes` to `path`'s temporary name and fsyncs it,
/// leaving the final path untouched; returns the temporary path, for [`commit`] (or removal).
/// Several files can so be made durable side by side and put in place only once all are.
pub fn write_temp(path: &Path, bytes: &[u8]) -> io::Result<PathBuf> {
    let tmp = temp_path(path);
    let result = (|| {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()
    })();
    match result {
        Ok(()) => Ok(tmp),
        Err(e) => {
            let _ = fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// Renames a finished, fsynced temporary file onto its final path and fsyncs the folder.
pub fn commit(tmp: &Path, path: &Path) -> io::Result<()> {
    commit_all(&[(tmp.to_path_buf(), path.to_path_buf())]).map_err(|(_, e)| e)
}

/// [`commit`] for several (temporary, final) pairs: renames each, then fsyncs each folder once.
/// On an error (returned with the final path it concerns) the pairs not yet renamed are left at
/// their temporary names.
pub fn commit_all(pairs: &[(PathBuf, PathBuf)]) -> Result<(), (PathBuf, io::Error)> {
    let mut folders: Vec<&Path> = Vec::new();
    for (tmp, path) in pairs {
        fs::rename(tmp, path).map_err(|e| (path.clone(), e))?;
        let dir = path.parent().map(|d| if d.as_os_str().is_empty() { Path::new(".") } else { d });
        if let Some(dir) = dir.filter(|d| !folders.contains(d)) {
            folders.push(dir);
        }
    }
    for dir in folders {
        // Make the renames themselves durable; some file systems refuse to open a folder, which is fine.
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

/// Checks that files can be created in `dir` (creating it if needed), before any work starts.
pub fn check_writable(dir: &Path) -> io::Result<()> {
    fs::create_dir_all(dir)?;
    let probe = dir.join(format!(".wheelflat-write-check.{}.tmp", std::process::id()));
    File::create(&probe)?;
    fs::remove_file(&probe)
}
