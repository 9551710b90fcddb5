//! `wheelflat merge`: the shard files of a study's output folder checked and merged into the
//! `peaks.parquet` a single machine would have written, byte for byte.

use crate::lock::OutputLock;
use crate::outputs::{finish_outputs, Finished};
use crate::study::Study;
use crate::sweep::{chunks, io_err, metadata, output_name, OutputWriter, SweepError, POINT_COLUMN};
use crate::table::{read_parquet, Table};
use serde_json::Value;
use std::path::{Path, PathBuf};

/// What a merge did.
#[derive(Debug, Clone, PartialEq)]
pub struct MergeReport {
    /// The number of shards merged.
    pub shards: usize,
    /// The study's points.
    pub points: usize,
    /// The `peaks.parquet` written.
    pub output: PathBuf,
    /// The chart, dataset and design answer written after it.
    pub finished: Finished,
}

fn meta_get<'a>(meta: &'a [(String, String)], key: &str) -> Option<&'a str> {
    meta.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
}

/// A [`SweepError::Input`] about the folder `dir`.
fn bad(dir: &Path, what: impl std::fmt::Display) -> SweepError {
    SweepError::Input(format!("{}: {what}", dir.display()))
}

/// The shard files `shard-K-of-N.parquet` in `dir`, sorted by K: they must be all of one N, K
/// from 0 to N − 1 (missing shards are named).
fn shard_files(dir: &Path) -> Result<Vec<(usize, usize, PathBuf)>, SweepError> {
    let mut shards: Vec<(usize, usize, PathBuf)> = Vec::new();
    let entries = std::fs::read_dir(dir).map_err(|e| bad(dir, format!("cannot read the folder: {e}")))?;
    for entry in entries {
        let path = entry.map_err(io_err(dir))?.path();
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let parsed = name
            .strip_prefix("shard-")
            .and_then(|r| r.strip_suffix(".parquet"))
            .and_then(|r| r.split_once("-of-"))
            .and_then(|(k, n)| Some((k.parse::<usize>().ok()?, n.parse::<usize>().ok()?)));
        if let Some((k, n)) = parsed {
            shards.push((k, n, path));
        }
    }
    if shards.is_empty() {
        return Err(bad(dir, "no shard-K-of-N.parquet files to merge"));
    }
    let n = shards[0].1;
    if let Some((_, other, _)) = shards.iter().find(|s| s.1 != n) {
        return Err(bad(dir, format!("shard files of different shard counts ({n} and {other})")));
    }
    let missing: Vec<String> =
        (0..n).filter(|k| !shards.iter().any(|s| s.0 == *k)).map(|k| format!("{k}/{n}")).collect();
    if !missing.is_empty() {
        return Err(bad(dir, format!("missing shards {} (of {n})", missing.join(", "))));
    }
    shards.sort();
    Ok(shards)
}

/// Checks that the shard files in `dir` cover every point exactly once, for one study and this
/// engine version, and writes the `peaks.parquet` a single-machine run would have written, then
/// its chart, dataset and design answer. Holds the lock of `peaks.parquet` while it writes, so it
/// cannot run beside an unsharded sweep or another merge into the same folder.
pub fn merge(dir: &Path) -> Result<MergeReport, SweepError> {
    let shards = shard_files(dir)?;
    let _lock = OutputLock::acquire(dir, &output_name(None))?;
    let mut all = Table::new();
    let mut reference: Option<Vec<(String, String)>> = None;
    for (k, _, path) in &shards {
        let (table, meta) = read_parquet(path)?;
        if let Some(r) = &reference {
            for key in ["wheelflat.study", "wheelflat.engine_version", crate::study::FILES_METADATA_KEY] {
                if meta_get(&meta, key) != meta_get(r, key) {
                    return Err(bad(path, format!("shard {k} has another {key} than shard 0")));
                }
            }
        } else {
            reference = Some(meta.clone());
        }
        all.append(&table)?;
    }
    let meta = reference.expect("at least one shard");
    let version = meta_get(&meta, "wheelflat.engine_version").unwrap_or("unknown");
    if version != wheelflat_core::VERSION {
        return Err(bad(
            dir,
            format!(
                "the shards were computed by engine version {version}, this is {}: merge them with that version",
                wheelflat_core::VERSION
            ),
        ));
    }
    let study_json: Value = serde_json::from_str(meta_get(&meta, "wheelflat.study").unwrap_or("null"))
        .map_err(|e| bad(dir, format!("the shards' study: {e}")))?;
    let mut study = Study::from_json(study_json).map_err(|e| bad(dir, format!("the shards' study: {e}")))?;
    // The shards' files, as their metadata records them (the merge runs no point: no table).
    if let Some(files) = meta_get(&meta, crate::study::FILES_METADATA_KEY) {
        let files: Value = serde_json::from_str(files).map_err(|e| bad(dir, format!("the shards' files: {e}")))?;
        let text = |f: &Value, k: &str| f.get(k).and_then(Value::as_str).unwrap_or_default().to_string();
        study.files = files
            .as_array()
            .into_iter()
            .flatten()
            .map(|f| crate::study::StudyFile {
                parameter: text(f, "parameter"),
                path: text(f, "path"),
                content_fnv1a64: text(f, "fnv1a64"),
                table: None,
            })
            .collect();
    }
    let index = all.f64s(POINT_COLUMN).ok_or_else(|| bad(dir, "the shards have no point column"))?;
    let count = study.count();
    let mut row_of = vec![usize::MAX; count];
    for (r, &i) in index.iter().enumerate() {
        let i = i as usize;
        if i >= count {
            return Err(bad(dir, format!("point {i} is outside the study's {count} points")));
        }
        if row_of[i] != usize::MAX {
            return Err(bad(dir, format!("point {i} appears in more than one shard")));
        }
        row_of[i] = r;
    }
    if let Some(i) = row_of.iter().position(|&r| r == usize::MAX) {
        return Err(bad(dir, format!("point {i} is in no shard")));
    }
    let sorted = all.take(&row_of);
    let output = dir.join(output_name(None));
    let mut writer = OutputWriter::create(&output, &metadata(&study))?;
    // Every chunk of the grid in order, gathered into row groups as a single-machine run does.
    for chunk in chunks(count) {
        writer.push(sorted.take(&chunk.collect::<Vec<_>>()))?;
    }
    writer.finish()?;
    let finished = finish_outputs(&study, dir)?;
    Ok(MergeReport { shards: shards.len(), points: count, output, finished })
}
