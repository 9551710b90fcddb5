//! The assembled output: chunks in grid order, from the workers or from the parts, into
//! `peaks.parquet` (or a shard's file), in row groups of whole chunks.

use super::schema;
use crate::columns::{self, STATUS_COLUMN};
use crate::error::SweepError;
use crate::job::{Parts, Shard, PART_POINTS};
use crate::table::{Column, ParquetWriter, Table, TableError};
use std::path::{Path, PathBuf};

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

/// Appends the chunks `mine` (in increasing order) to `output`, and saves the chunks computed by
/// this run (all but those a killed run left in `saved`, arriving on `rx` in any order) in parts of
/// at least [`PART_POINTS`] points as they come. The others are read back from their parts.
/// Returns the number of failed points.
pub(super) fn assemble(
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
                failures += columns::failures(status);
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
pub fn output_name(shard: Option<Shard>) -> String {
    match shard {
        None => "peaks.parquet".to_string(),
        Some(Shard { index, count }) => format!("shard-{index}-of-{count}.parquet"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::job::Parts;
    use crate::sweep::rows::test_rows::chunk_table;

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
