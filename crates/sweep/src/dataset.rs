//! The hive-partitioned copy of a sweep's table: `dataset/vehicle_model=<value>/part-0.parquet`.
//!
//! The partition column lives in the folder names (the hive convention), so DuckDB, polars and
//! Spark read the folder as one table with the same rows as `peaks.parquet`. The folder is built
//! under a temporary name and renamed into place, so a crash never leaves a partial dataset there.

use crate::table::{write_parquet, Table, TableError};
use std::path::Path;

/// The column the dataset is partitioned by.
pub const PARTITION_COLUMN: &str = "vehicle_model";

/// Writes `table` as a hive-partitioned dataset in the folder `dir` (replacing it).
pub fn write_dataset(table: &Table, dir: &Path, metadata: &[(String, String)]) -> Result<(), TableError> {
    let io = |path: &Path| {
        let path = path.display().to_string();
        move |source| TableError::Io { path, source }
    };
    crate::atomic::remove_stale_temps(dir);
    let tmp = crate::atomic::temp_path(dir);
    let keys =
        table.strs(PARTITION_COLUMN).ok_or_else(|| TableError::Schema(format!("no {PARTITION_COLUMN} column")))?;
    let mut values: Vec<&String> = Vec::new();
    for k in keys {
        if !values.contains(&k) {
            values.push(k);
        }
    }
    for value in values {
        let rows: Vec<usize> = (0..table.rows()).filter(|&r| &keys[r] == value).collect();
        let part = table.take(&rows);
        let mut without = Table::new();
        for (name, column) in part.names.iter().zip(&part.columns) {
            if name != PARTITION_COLUMN {
                without.names.push(name.clone());
                without.columns.push(column.clone());
            }
        }
        let folder = tmp.join(format!("{PARTITION_COLUMN}={value}"));
        std::fs::create_dir_all(&folder).map_err(io(&folder))?;
        write_parquet(&folder.join("part-0.parquet"), &without, metadata, 1 << 16)?;
    }
    if dir.exists() {
        std::fs::remove_dir_all(dir).map_err(io(dir))?;
    }
    std::fs::rename(&tmp, dir).map_err(io(dir))
}
