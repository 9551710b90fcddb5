//! Checkpoints: the chunks a run has computed, saved as they come in Parquet parts. Sweeps and
//! limit studies save theirs alike: a part is a table with a [`POINT_COLUMN`] (the grid point, or
//! the limit study's combination) and whatever else the run keeps per point.

use super::fault::{Fault, ABORT_EXIT_CODE, FAULT_VARIABLE};
use crate::columns::POINT_COLUMN;
use crate::error::{io_err, SweepError};
use crate::table::{read_parquet, Table};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Points a checkpoint part holds at least (the last one of a run may hold fewer): small chunks
/// are saved several to a part. Every part costs a file, its fsyncs and a Parquet encoding on the
/// assembler thread, which shares the cores with the workers, so parts of a few points would cost
/// the sweep's compute time (docs/performance.md). The chunks themselves (what threads take, what
/// shards are dealt) stay as small as they are.
pub const PART_POINTS: usize = 32;

/// The checkpoint parts of a run: files `part-NNNNNN.parquet` in one folder, each holding whole
/// chunks (NNNNNN the first), their rows in point order.
pub struct Parts<'a> {
    dir: &'a Path,
    chunks: &'a [std::ops::Range<usize>],
    pub(crate) meta: &'a [(String, String)],
    /// The faults injected (tests only, [`super::fault`]).
    fault: Fault,
    /// Parts saved by this run; held while a part is saved, so that parts are saved one at a time.
    saved_by_this_run: Mutex<usize>,
}

impl<'a> Parts<'a> {
    /// The parts in `dir` of a grid cut into `chunks`.
    pub fn new(dir: &'a Path, chunks: &'a [std::ops::Range<usize>], meta: &'a [(String, String)]) -> Parts<'a> {
        let fault = Fault::from_env().unwrap_or_default();
        Parts { dir, chunks, meta, fault, saved_by_this_run: Mutex::new(0) }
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

    /// Saves chunks (their index and rows) as one part, atomically; returns its path. Parts are
    /// saved one at a time, from any thread.
    pub(crate) fn save(&self, chunks: &mut [(usize, &Table)]) -> Result<PathBuf, SweepError> {
        let mut saved = self.saved_by_this_run.lock().unwrap_or_else(|e| e.into_inner());
        chunks.sort_by_key(|(c, _)| *c);
        let path = self.dir.join(format!("part-{:06}.parquet", chunks[0].0));
        if self.fault.fail_write_after_part.is_some_and(|k| *saved >= k) {
            let why = format!("{FAULT_VARIABLE}: injected write failure after part {}", *saved);
            return Err(SweepError::Io { path: path.display().to_string(), source: std::io::Error::other(why) });
        }
        let tables: Vec<&Table> = chunks.iter().map(|(_, t)| *t).collect();
        let table = Table::concat(&tables)?;
        crate::table::write_parquet(&path, &table, self.meta, table.rows().max(1))?;
        *saved += 1;
        if self.fault.abort_after_part == Some(*saved) {
            eprintln!("wheelflat: fault: aborting after part {}", *saved);
            std::process::exit(ABORT_EXIT_CODE);
        }
        if self.fault.hold_after_part == Some(*saved) {
            use std::io::Read;
            eprintln!("wheelflat: fault: holding after part {}", *saved);
            let _ = std::io::stdin().read_to_end(&mut Vec::new());
        }
        Ok(path)
    }

    /// Chunk `c`'s rows, from the part at `path`.
    pub(crate) fn read(&self, path: &Path, c: usize) -> Result<Table, SweepError> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::job::chunks;
    use crate::sweep::test_rows::rows_of;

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
}
