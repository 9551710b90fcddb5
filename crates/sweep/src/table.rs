//! A small columnar table (named `f64` and string columns) and its Parquet I/O.
//!
//! Files are plain Parquet: flat schema, REQUIRED columns, `DOUBLE` for [`Kind::F64`] and
//! `BYTE_ARRAY` with the `String` (UTF8) logical type for [`Kind::Str`], no compression, and the
//! caller's key-value metadata in the footer. Floats are dictionary-encoded, which suits a sweep's
//! table (few distinct parameter values), or, for long series of distinct values (a time history),
//! written with [`FloatEncoding::ByteStreamSplit`] and no dictionary. Files are written through [`crate::atomic`], so the
//! final path holds either nothing (or the old file) or the whole new file.

use std::fs::{self, File};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use parquet::basic::{Compression, Encoding, LogicalType, Repetition, Type as PhysicalType};
use parquet::column::reader::{ColumnReader, ColumnReaderImpl};
use parquet::data_type::{ByteArray, ByteArrayType, DataType, DoubleType};
use parquet::errors::ParquetError;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::{EnabledStatistics, WriterProperties};
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::{ColumnPath, Type};

use crate::atomic;

/// A column of a table.
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// 64-bit floats (Parquet `DOUBLE`).
    F64(Vec<f64>),
    /// UTF-8 strings (Parquet `BYTE_ARRAY`, `String` logical type).
    Str(Vec<String>),
}

impl Column {
    /// The kind of this column.
    fn kind(&self) -> Kind {
        match self {
            Column::F64(_) => Kind::F64,
            Column::Str(_) => Kind::Str,
        }
    }

    /// The number of values.
    fn len(&self) -> usize {
        match self {
            Column::F64(v) => v.len(),
            Column::Str(v) => v.len(),
        }
    }
}

/// Column kind, for a schema.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// 64-bit floats.
    F64,
    /// UTF-8 strings.
    Str,
}

/// A table: named columns of equal length.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// Column names, one per column, unique.
    pub names: Vec<String>,
    /// The columns, in the order of `names`.
    pub columns: Vec<Column>,
}

impl Table {
    /// An empty table: no columns, no rows.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds an `f64` column at the end.
    ///
    /// # Panics
    /// If a column named `name` exists, or if the length differs from the other columns'.
    pub fn push_f64(&mut self, name: &str, v: Vec<f64>) {
        self.push(name, Column::F64(v));
    }

    /// Adds a string column at the end.
    ///
    /// # Panics
    /// If a column named `name` exists, or if the length differs from the other columns'.
    pub fn push_str(&mut self, name: &str, v: Vec<String>) {
        self.push(name, Column::Str(v));
    }

    fn push(&mut self, name: &str, column: Column) {
        assert!(self.column(name).is_none(), "table: duplicate column {name:?}");
        if let Some(first) = self.columns.first() {
            assert_eq!(first.len(), column.len(), "table: column {name:?} has a different length");
        }
        self.names.push(name.to_string());
        self.columns.push(column);
    }

    /// The number of rows (0 for a table without columns).
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, Column::len)
    }

    /// The column named `name`.
    pub fn column(&self, name: &str) -> Option<&Column> {
        self.names.iter().position(|n| n == name).map(|i| &self.columns[i])
    }

    /// The values of the `f64` column named `name` (`None` if missing or not `f64`).
    pub fn f64s(&self, name: &str) -> Option<&[f64]> {
        match self.column(name)? {
            Column::F64(v) => Some(v),
            Column::Str(_) => None,
        }
    }

    /// The values of the string column named `name` (`None` if missing or not a string column).
    pub fn strs(&self, name: &str) -> Option<&[String]> {
        match self.column(name)? {
            Column::Str(v) => Some(v),
            Column::F64(_) => None,
        }
    }

    /// Rows `range` of the table, every column.
    pub fn slice(&self, range: Range<usize>) -> Table {
        let columns = self
            .columns
            .iter()
            .map(|c| match c {
                Column::F64(v) => Column::F64(v[range.clone()].to_vec()),
                Column::Str(v) => Column::Str(v[range.clone()].to_vec()),
            })
            .collect();
        Table { names: self.names.clone(), columns }
    }

    /// The rows of `tables`, one after another. They must have the same columns (checked).
    pub fn concat(tables: &[&Table]) -> Result<Table, TableError> {
        let Some(first) = tables.first() else { return Ok(Table::new()) };
        let differ = || TableError::Schema("tables to join have different columns".into());
        let mut out = Table { names: first.names.clone(), columns: Vec::new() };
        for (i, c) in first.columns.iter().enumerate() {
            let mut joined = match c {
                Column::F64(_) => Column::F64(Vec::new()),
                Column::Str(_) => Column::Str(Vec::new()),
            };
            for t in tables {
                if t.names != first.names {
                    return Err(differ());
                }
                match (&mut joined, &t.columns[i]) {
                    (Column::F64(a), Column::F64(b)) => a.extend_from_slice(b),
                    (Column::Str(a), Column::Str(b)) => a.extend(b.iter().cloned()),
                    _ => return Err(differ()),
                }
            }
            out.columns.push(joined);
        }
        Ok(out)
    }

    /// The names and kinds of the columns, in order.
    pub fn schema(&self) -> Vec<(String, Kind)> {
        self.names.iter().cloned().zip(self.columns.iter().map(Column::kind)).collect()
    }

    /// Appends all rows of `other`, which must have the same schema (names and kinds in order).
    /// A table without columns takes the schema of `other`.
    pub fn append(&mut self, other: &Table) -> Result<(), TableError> {
        if self.columns.is_empty() {
            *self = other.clone();
            return Ok(());
        }
        check_schema(&self.schema(), other)?;
        for (a, b) in self.columns.iter_mut().zip(&other.columns) {
            match (a, b) {
                (Column::F64(a), Column::F64(b)) => a.extend_from_slice(b),
                (Column::Str(a), Column::Str(b)) => a.extend_from_slice(b),
                _ => unreachable!("schemas checked"),
            }
        }
        Ok(())
    }

    /// A sub-table of the rows with the given indices, in that order.
    ///
    /// # Panics
    /// If an index is out of range.
    pub fn take(&self, rows: &[usize]) -> Table {
        let columns = self
            .columns
            .iter()
            .map(|c| match c {
                Column::F64(v) => Column::F64(rows.iter().map(|&i| v[i]).collect()),
                Column::Str(v) => Column::Str(rows.iter().map(|&i| v[i].clone()).collect()),
            })
            .collect();
        Table { names: self.names.clone(), columns }
    }

    /// The columns named `names`, in that order (names the table lacks are left out).
    pub fn select(&self, names: &[String]) -> Table {
        let mut out = Table::new();
        for n in names {
            if let Some(c) = self.column(n) {
                out.push(n, c.clone());
            }
        }
        out
    }
}

/// Errors
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// A file system error on `path`. The message names the file; the cause is the source, so
    /// that a printed chain of causes (`{:#}` of anyhow, or [`crate::error_chain`]) says each once.
    #[error("{path}")]
    Io {
        /// The file concerned.
        path: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The parquet library failed on `path`, or the file is not one this module reads.
    #[error("{path}: parquet: {message}")]
    Parquet {
        /// The file concerned.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// Tables or schemas that do not fit together.
    #[error("{0}")]
    Schema(String),
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> TableError + '_ {
    move |source| TableError::Io { path: path.display().to_string(), source }
}

fn pq_err(path: &Path) -> impl FnOnce(ParquetError) -> TableError + '_ {
    move |e| TableError::Parquet { path: path.display().to_string(), message: e.to_string() }
}

/// Checks that `table` has exactly `schema` and columns of equal length.
fn check_schema(schema: &[(String, Kind)], table: &Table) -> Result<(), TableError> {
    if table.names.len() != table.columns.len() {
        return Err(TableError::Schema(format!(
            "table has {} names for {} columns",
            table.names.len(),
            table.columns.len()
        )));
    }
    let got = table.schema();
    if got != schema {
        let show = |s: &[(String, Kind)]| s.iter().map(|(n, k)| format!("{n}: {k:?}")).collect::<Vec<_>>().join(", ");
        return Err(TableError::Schema(format!("schema mismatch: expected [{}], got [{}]", show(schema), show(&got))));
    }
    let rows = table.rows();
    if let Some((name, _)) = table.names.iter().zip(&table.columns).find(|(_, c)| c.len() != rows) {
        return Err(TableError::Schema(format!("column {name:?} has a different length")));
    }
    Ok(())
}

/// How the `f64` columns of a file are encoded. Either way the values read back bit for bit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FloatEncoding {
    /// Parquet's default: a dictionary of the distinct values (plain once it grows too large).
    /// Small and fast for a sweep's columns, which hold few distinct values.
    #[default]
    Dictionary,
    /// No dictionary; the bytes of the values grouped by significance (`BYTE_STREAM_SPLIT`), and
    /// min/max statistics for the first column only.
    /// For series of distinct values, such as a time history, where building a dictionary costs
    /// more than the solve and saves nothing.
    ByteStreamSplit,
}

/// Streaming writer: rows are appended as row groups; the file appears at its final path only on finish().
pub struct ParquetWriter {
    path: PathBuf,
    tmp: PathBuf,
    schema: Vec<(String, Kind)>,
    /// `None` once finished (or after a failed finish).
    writer: Option<SerializedFileWriter<File>>,
    committed: bool,
}

impl ParquetWriter {
    /// Creates the temporary file (use crate::atomic::temp_path(path)) and writes nothing final yet.
    pub fn create(path: &Path, schema: &[(String, Kind)], metadata: &[(String, String)]) -> Result<Self, TableError> {
        Self::create_with(path, schema, metadata, FloatEncoding::Dictionary)
    }

    /// [`ParquetWriter::create`], with the `f64` columns encoded as `floats` says.
    pub fn create_with(
        path: &Path,
        schema: &[(String, Kind)],
        metadata: &[(String, String)],
        floats: FloatEncoding,
    ) -> Result<Self, TableError> {
        let fields = schema
            .iter()
            .map(|(name, kind)| {
                let builder = match kind {
                    Kind::F64 => Type::primitive_type_builder(name, PhysicalType::DOUBLE),
                    Kind::Str => Type::primitive_type_builder(name, PhysicalType::BYTE_ARRAY)
                        .with_logical_type(Some(LogicalType::String)),
                };
                builder.with_repetition(Repetition::REQUIRED).build().map(Arc::new)
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(pq_err(path))?;
        let root = Type::group_type_builder("schema").with_fields(fields).build().map_err(pq_err(path))?;
        let kv = metadata.iter().map(|(k, v)| KeyValue::new(k.clone(), v.clone())).collect();
        let mut props =
            WriterProperties::builder().set_compression(Compression::UNCOMPRESSED).set_key_value_metadata(Some(kv));
        if floats == FloatEncoding::ByteStreamSplit {
            for (k, (name, _)) in schema.iter().enumerate().filter(|(_, (_, kind))| *kind == Kind::F64) {
                let column = ColumnPath::from(name.as_str());
                props = props
                    .set_column_dictionary_enabled(column.clone(), false)
                    .set_column_encoding(column.clone(), Encoding::BYTE_STREAM_SPLIT);
                // The first column (time, a frequency) keeps its min/max, for readers that select
                // a range; the others' would cost more to compute than the encoding.
                if k > 0 {
                    props = props.set_column_statistics_enabled(column, EnabledStatistics::None);
                }
            }
        }
        let props = props.build();

        let tmp = atomic::temp_path(path);
        let file = File::create(&tmp).map_err(io_err(&tmp))?;
        let writer = match SerializedFileWriter::new(file, Arc::new(root), Arc::new(props)) {
            Ok(w) => w,
            Err(e) => {
                let _ = fs::remove_file(&tmp);
                return Err(pq_err(path)(e));
            }
        };
        Ok(Self { path: path.to_path_buf(), tmp, schema: schema.to_vec(), writer: Some(writer), committed: false })
    }

    /// Writes one row group (schema must match: same names and kinds in order).
    pub fn write(&mut self, table: &Table) -> Result<(), TableError> {
        check_schema(&self.schema, table)?;
        self.write_group(table, 0..table.rows())
    }

    /// Writes rows `range` of `table` (schema already checked) as one row group.
    fn write_group(&mut self, table: &Table, range: Range<usize>) -> Result<(), TableError> {
        let err = pq_err(&self.path);
        let writer = self.writer.as_mut().expect("writer is open until finish()");
        let result = (|| {
            let mut group = writer.next_row_group()?;
            for column in &table.columns {
                let mut col =
                    group.next_column()?.ok_or_else(|| ParquetError::General("more columns than the schema".into()))?;
                match column {
                    Column::F64(v) => {
                        col.typed::<DoubleType>().write_batch(&v[range.clone()], None, None)?;
                    }
                    Column::Str(v) => {
                        let values: Vec<ByteArray> =
                            v[range.clone()].iter().map(|s| ByteArray::from(s.as_str())).collect();
                        col.typed::<ByteArrayType>().write_batch(&values, None, None)?;
                    }
                }
                col.close()?;
            }
            group.close()?;
            Ok(())
        })();
        result.map_err(err)
    }

    /// Writes borrowed `f64` columns, in the schema's order and all of one length, as row groups of
    /// at most `row_group_rows` rows: for a long series held elsewhere (a run's history), without
    /// copying it into a [`Table`] first.
    pub fn write_f64_columns(&mut self, columns: &[&[f64]], row_group_rows: usize) -> Result<(), TableError> {
        let kinds_ok = self.schema.len() == columns.len() && self.schema.iter().all(|(_, k)| *k == Kind::F64);
        let rows = columns.first().map_or(0, |c| c.len());
        if !kinds_ok || columns.iter().any(|c| c.len() != rows) {
            return Err(TableError::Schema(format!(
                "{} f64 columns of lengths {:?} for the schema {:?}",
                columns.len(),
                columns.iter().map(|c| c.len()).collect::<Vec<_>>(),
                self.schema
            )));
        }
        let path = &self.path;
        let writer = self.writer.as_mut().expect("writer is open until finish()");
        let step = row_group_rows.max(1);
        let mut start = 0;
        loop {
            let end = (start + step).min(rows);
            let result = (|| {
                let mut group = writer.next_row_group()?;
                for column in columns {
                    let mut col = group
                        .next_column()?
                        .ok_or_else(|| ParquetError::General("more columns than the schema".into()))?;
                    col.typed::<DoubleType>().write_batch(&column[start..end], None, None)?;
                    col.close()?;
                }
                group.close()?;
                Ok(())
            })();
            result.map_err(pq_err(path))?;
            start = end;
            if start >= rows {
                return Ok(());
            }
        }
    }

    /// Closes, fsyncs and renames onto the final path (use crate::atomic::commit(tmp, path)).
    pub fn finish(self) -> Result<(), TableError> {
        let (tmp, path) = self.finish_staged()?;
        atomic::commit(&tmp, &path).map_err(|e| {
            let _ = fs::remove_file(&tmp);
            io_err(&path)(e)
        })
    }

    /// [`ParquetWriter::finish`] but for the rename: the file is complete and fsynced at its
    /// temporary name, returned with the final path, for [`atomic::commit_all`] with other files
    /// (or for removal).
    pub fn finish_staged(mut self) -> Result<(PathBuf, PathBuf), TableError> {
        let writer = self.writer.take().expect("writer is open until finish()");
        let file = writer.into_inner().map_err(pq_err(&self.path))?;
        file.sync_all().map_err(io_err(&self.tmp))?;
        drop(file);
        self.committed = true; // from here on the caller owns the temporary file
        Ok((self.tmp.clone(), self.path.clone()))
    }
}

impl Drop for ParquetWriter {
    /// An unfinished (or failed) writer removes its temporary file.
    fn drop(&mut self) {
        if !self.committed {
            drop(self.writer.take());
            let _ = fs::remove_file(&self.tmp);
        }
    }
}

/// Writes a whole table atomically, one row group per `row_group_rows` rows (at least 1 group even if empty).
///
/// A `row_group_rows` of 0 is taken as 1.
pub fn write_parquet(
    path: &Path,
    table: &Table,
    metadata: &[(String, String)],
    row_group_rows: usize,
) -> Result<(), TableError> {
    write_parquet_with(path, table, metadata, row_group_rows, FloatEncoding::Dictionary)
}

/// [`write_parquet`], with the `f64` columns encoded as `floats` says.
pub fn write_parquet_with(
    path: &Path,
    table: &Table,
    metadata: &[(String, String)],
    row_group_rows: usize,
    floats: FloatEncoding,
) -> Result<(), TableError> {
    let schema = table.schema();
    check_schema(&schema, table)?;
    let mut writer = ParquetWriter::create_with(path, &schema, metadata, floats)?;
    let rows = table.rows();
    let step = row_group_rows.max(1);
    let mut start = 0;
    loop {
        let end = (start + step).min(rows);
        writer.write_group(table, start..end)?;
        start = end;
        if start >= rows {
            break;
        }
    }
    writer.finish()
}

/// Reads all remaining values of a REQUIRED, non-repeated column chunk of `rows` rows.
fn read_values<T: DataType>(reader: &mut ColumnReaderImpl<T>, rows: usize) -> Result<Vec<T::T>, ParquetError> {
    let mut out = Vec::with_capacity(rows);
    while out.len() < rows {
        let (records, _, _) = reader.read_records(rows - out.len(), None, None, &mut out)?;
        if records == 0 {
            break;
        }
    }
    if out.len() != rows {
        return Err(ParquetError::General(format!("column chunk has {} values for {rows} rows", out.len())));
    }
    Ok(out)
}

/// Reads a whole file: the table (all row groups concatenated) and its key-value metadata.
pub fn read_parquet(path: &Path) -> Result<(Table, Vec<(String, String)>), TableError> {
    let file = File::open(path).map_err(io_err(path))?;
    let reader = SerializedFileReader::new(file).map_err(pq_err(path))?;
    let meta = reader.metadata().file_metadata();
    let kv = meta
        .key_value_metadata()
        .map(|kv| kv.iter().map(|e| (e.key.clone(), e.value.clone().unwrap_or_default())).collect())
        .unwrap_or_default();

    let unsupported = |message: String| TableError::Parquet { path: path.display().to_string(), message };
    let mut table = Table::new();
    for col in meta.schema_descr().columns() {
        if col.max_def_level() != 0 || col.max_rep_level() != 0 {
            return Err(unsupported(format!("column {:?} is nullable, repeated or nested", col.name())));
        }
        let column = match col.physical_type() {
            PhysicalType::DOUBLE => Column::F64(Vec::new()),
            PhysicalType::BYTE_ARRAY => Column::Str(Vec::new()),
            other => return Err(unsupported(format!("column {:?} has type {other}", col.name()))),
        };
        table.names.push(col.name().to_string());
        table.columns.push(column);
    }

    for g in 0..reader.num_row_groups() {
        let group = reader.get_row_group(g).map_err(pq_err(path))?;
        let rows = usize::try_from(group.metadata().num_rows()).unwrap_or(0);
        for (i, column) in table.columns.iter_mut().enumerate() {
            let result = match (group.get_column_reader(i), column) {
                (Ok(ColumnReader::DoubleColumnReader(mut r)), Column::F64(out)) => {
                    read_values(&mut r, rows).map(|v| out.extend(v))
                }
                (Ok(ColumnReader::ByteArrayColumnReader(mut r)), Column::Str(out)) => read_values(&mut r, rows)
                    .and_then(|v| {
                        for b in v {
                            out.push(b.as_utf8()?.to_string());
                        }
                        Ok(())
                    }),
                (Ok(_), _) => Err(ParquetError::General("unexpected column reader".into())),
                (Err(e), _) => Err(e),
            };
            result.map_err(pq_err(path))?;
        }
    }
    Ok((table, kv))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh, empty folder for one test.
    fn test_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("wheelflat-table-test-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// A series written from borrowed columns with BYTE_STREAM_SPLIT reads back bit for bit, in row
    /// groups of the size asked, with statistics on the first column only; mismatched columns are
    /// refused.
    #[test]
    fn borrowed_f64_columns_round_trip_bit_for_bit() {
        use parquet::basic::Encoding;
        let dir = test_dir("series");
        let path = dir.join("series.parquet");
        let t: Vec<f64> = (0..10).map(|k| k as f64 * 4e-5).collect();
        let p: Vec<f64> = (0..10).map(|k| 1e5 + (k as f64).sin() * 1e3).collect();
        let odd = vec![-0.0, f64::MIN_POSITIVE, 1e-300, -1e300, 0.1, 0.2, 0.3, f64::EPSILON, 7.0, f64::MAX];
        let schema: Vec<(String, Kind)> = ["t_s", "p", "odd"].iter().map(|n| (n.to_string(), Kind::F64)).collect();
        let mut w = ParquetWriter::create_with(&path, &schema, &[], FloatEncoding::ByteStreamSplit).unwrap();
        w.write_f64_columns(&[&t, &p, &odd], 4).unwrap();
        w.finish().unwrap();
        let (back, _) = read_parquet(&path).unwrap();
        for (name, v) in [("t_s", &t), ("p", &p), ("odd", &odd)] {
            let bits = |x: &[f64]| x.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(back.f64s(name).unwrap()), bits(v), "{name}");
        }
        let reader = SerializedFileReader::new(File::open(&path).unwrap()).unwrap();
        let groups = reader.metadata().row_groups();
        assert_eq!(groups.iter().map(|g| g.num_rows()).collect::<Vec<_>>(), vec![4, 4, 2]);
        let first = groups[0].column(0);
        assert!(first.encodings().any(|e| e == Encoding::BYTE_STREAM_SPLIT));
        assert!(first.dictionary_page_offset().is_none(), "no dictionary");
        assert!(first.statistics().is_some() && groups[0].column(1).statistics().is_none());
        let mut w = ParquetWriter::create_with(&path, &schema, &[], FloatEncoding::ByteStreamSplit).unwrap();
        assert!(matches!(w.write_f64_columns(&[&t, &p, &odd[..9]], 4), Err(TableError::Schema(_))));
        assert!(matches!(w.write_f64_columns(&[&t, &p], 4), Err(TableError::Schema(_))));
        drop(w);
        fs::remove_dir_all(&dir).unwrap();
    }

    fn names_in(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> =
            fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    }

    fn sample(n: usize) -> Table {
        let mut t = Table::new();
        t.push_f64("speed", (0..n).map(|i| i as f64 * 0.5).collect());
        t.push_str("label", (0..n).map(|i| if i % 3 == 0 { String::new() } else { format!("ré-{i}") }).collect());
        t.push_f64("force", (0..n).map(|i| (i as f64).sqrt()).collect());
        t
    }

    #[test]
    fn table_basics() {
        let mut t = sample(5);
        assert_eq!(t.rows(), 5);
        assert_eq!(t.f64s("speed").unwrap()[2], 1.0);
        assert!(t.f64s("label").is_none());
        assert_eq!(t.strs("label").unwrap()[1], "ré-1");
        assert!(t.column("nope").is_none());
        assert_eq!(
            t.schema(),
            vec![("speed".into(), Kind::F64), ("label".into(), Kind::Str), ("force".into(), Kind::F64)]
        );
        let sub = t.take(&[4, 1]);
        assert_eq!(sub.f64s("speed").unwrap(), &[2.0, 0.5]);
        assert_eq!(sub.strs("label").unwrap(), &["ré-4".to_string(), "ré-1".to_string()]);
        t.append(&sub).unwrap();
        assert_eq!(t.rows(), 7);
        assert_eq!(t.f64s("speed").unwrap()[5..], [2.0, 0.5]);
        let mut other = Table::new();
        other.push_f64("speed", vec![1.0]);
        assert!(matches!(t.append(&other), Err(TableError::Schema(_))));
        let mut empty = Table::new();
        empty.append(&sub).unwrap();
        assert_eq!(empty, sub);
    }

    #[test]
    fn table_round_trip_row_groups_and_metadata() {
        let dir = test_dir("round-trip");
        let path = dir.join("out.parquet");
        let t = sample(10);
        let meta = vec![("study".to_string(), "{\"a\": 1}".to_string()), ("version".into(), "0.1".into())];
        write_parquet(&path, &t, &meta, 3).unwrap();
        assert_eq!(names_in(&dir), vec!["out.parquet"]);

        let reader = SerializedFileReader::new(File::open(&path).unwrap()).unwrap();
        assert_eq!(reader.num_row_groups(), 4);
        let (back, back_meta) = read_parquet(&path).unwrap();
        assert_eq!(back, t);
        assert_eq!(back_meta, meta);

        // Overwriting an existing file works too.
        write_parquet(&path, &sample(2), &[], 100).unwrap();
        assert_eq!(read_parquet(&path).unwrap(), (sample(2), vec![]));
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn table_f64_bit_exact() {
        let dir = test_dir("bits");
        let path = dir.join("bits.parquet");
        let values = vec![
            f64::NAN,
            -f64::NAN,
            f64::from_bits(0x7ff8_0000_dead_beef),
            -0.0,
            0.0,
            1e-300,
            5e-324,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            -1.0 / 3.0,
        ];
        let mut t = Table::new();
        t.push_f64("x", values.clone());
        write_parquet(&path, &t, &[], 4).unwrap();
        let (back, _) = read_parquet(&path).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(back.f64s("x").unwrap()), bits(&values));
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn table_empty() {
        let dir = test_dir("empty");
        let path = dir.join("empty.parquet");
        let t = sample(0);
        write_parquet(&path, &t, &[("k".into(), "v".into())], 10).unwrap();
        let reader = SerializedFileReader::new(File::open(&path).unwrap()).unwrap();
        assert_eq!(reader.num_row_groups(), 1);
        let (back, meta) = read_parquet(&path).unwrap();
        assert_eq!(back, t);
        assert_eq!(back.schema(), t.schema());
        assert_eq!(meta, vec![("k".to_string(), "v".to_string())]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn table_schema_mismatch_on_write() {
        let dir = test_dir("mismatch");
        let path = dir.join("m.parquet");
        let mut w = ParquetWriter::create(&path, &sample(0).schema(), &[]).unwrap();
        w.write(&sample(2)).unwrap();

        let mut wrong_kind = Table::new();
        wrong_kind.push_f64("speed", vec![1.0]);
        wrong_kind.push_f64("label", vec![1.0]);
        wrong_kind.push_f64("force", vec![1.0]);
        assert!(matches!(w.write(&wrong_kind), Err(TableError::Schema(_))));
        let mut missing = Table::new();
        missing.push_f64("speed", vec![1.0]);
        assert!(matches!(w.write(&missing), Err(TableError::Schema(_))));
        let mut ragged = sample(2);
        if let Column::F64(v) = &mut ragged.columns[2] {
            v.pop();
        }
        assert!(matches!(w.write(&ragged), Err(TableError::Schema(_))));

        // The writer is still usable after a rejected table.
        w.write(&sample(3)).unwrap();
        w.finish().unwrap();
        let (back, _) = read_parquet(&path).unwrap();
        let mut expected = sample(2);
        expected.append(&sample(3)).unwrap();
        assert_eq!(back, expected);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn table_writer_atomic_and_drop_cleans_up() {
        let dir = test_dir("atomic");
        let path = dir.join("a.parquet");
        let meta = [("m".to_string(), "1".to_string())];
        let mut w = ParquetWriter::create(&path, &sample(0).schema(), &meta).unwrap();
        w.write(&sample(4)).unwrap();
        w.write(&sample(1)).unwrap();
        assert!(!path.exists());
        assert!(atomic::temp_path(&path).exists());
        w.finish().unwrap();
        assert!(path.exists());
        assert_eq!(names_in(&dir), vec!["a.parquet"]);
        assert_eq!(read_parquet(&path).unwrap().0.rows(), 5);

        // A dropped writer leaves no temporary file and does not touch the existing file.
        let before = fs::read(&path).unwrap();
        let mut w = ParquetWriter::create(&path, &sample(0).schema(), &[]).unwrap();
        w.write(&sample(7)).unwrap();
        assert!(atomic::temp_path(&path).exists());
        drop(w);
        assert_eq!(names_in(&dir), vec!["a.parquet"]);
        assert_eq!(fs::read(&path).unwrap(), before);

        let other = dir.join("never.parquet");
        drop(ParquetWriter::create(&other, &sample(0).schema(), &[]).unwrap());
        assert!(!other.exists());
        assert_eq!(names_in(&dir), vec!["a.parquet"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn table_read_errors() {
        let dir = test_dir("read-errors");
        let missing = dir.join("missing.parquet");
        assert!(matches!(read_parquet(&missing), Err(TableError::Io { .. })));
        let junk = dir.join("junk.parquet");
        fs::write(&junk, b"not a parquet file").unwrap();
        assert!(matches!(read_parquet(&junk), Err(TableError::Parquet { .. })));
        fs::remove_dir_all(&dir).unwrap();
    }
}
