//! The tables a case names by file (`wheel_profile_file`, `rail_profile_file`, a `rail_roughness`
//! band table): parsed from their text here, with errors naming the file and the line. The core
//! reads no file: the program that runs the case hands it the text ([`crate::Case::load_file`]).

use crate::error::{Error, Result};
use std::sync::Arc;

/// A two-column numeric table as a case file names it: its rows in file order, each with the line
/// it came from (for error messages).
#[derive(Clone, PartialEq)]
pub struct Table {
    /// The file as the case names it.
    pub(crate) file: String,
    /// The first column.
    pub(crate) x: Vec<f64>,
    /// The second column.
    pub(crate) y: Vec<f64>,
    /// The line of each row, from 1.
    pub(crate) lines: Vec<usize>,
}

impl std::fmt::Debug for Table {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // The rows are data, not identity: a key or a message shows the file and its size.
        write!(f, "Table({:?}, {} rows)", self.file, self.x.len())
    }
}

impl Table {
    /// The file as the case names it.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The number of rows.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// Whether it has no rows.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// An error about this table's file, at a row (its line) or about the whole file.
    pub(crate) fn error(&self, parameter: &str, row: Option<usize>, message: impl Into<String>) -> Error {
        Error::File {
            parameter: parameter.to_string(),
            file: self.file.clone(),
            line: row.map(|i| self.lines[i]),
            message: message.into(),
        }
    }
}

/// Parses a CSV text with the header `header` (two column names) and two finite numbers per row.
/// Blank lines and lines starting with `#` are skipped.
pub(crate) fn parse(parameter: &str, file: &str, text: &str, header: [&str; 2]) -> Result<Table> {
    let err = |line: Option<usize>, message: String| Error::File {
        parameter: parameter.to_string(),
        file: file.to_string(),
        line,
        message,
    };
    let mut rows = text.lines().enumerate().map(|(i, l)| (i + 1, l.trim().trim_start_matches('\u{feff}')));
    let want = format!("{},{}", header[0], header[1]);
    let (line, first) = rows
        .by_ref()
        .find(|(_, l)| !l.is_empty() && !l.starts_with('#'))
        .ok_or_else(|| err(None, format!("the file is empty: expected the header `{want}` and rows")))?;
    let names: Vec<&str> = first.split(',').map(str::trim).collect();
    if names != header {
        return Err(err(Some(line), format!("expected the header `{want}`, found `{first}`")));
    }
    let mut t = Table { file: file.to_string(), x: Vec::new(), y: Vec::new(), lines: Vec::new() };
    for (line, l) in rows {
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let cells: Vec<&str> = l.split(',').map(str::trim).collect();
        let number = |s: &str| s.parse::<f64>().ok().filter(|x| x.is_finite());
        match cells.as_slice() {
            [a, b] => match (number(a), number(b)) {
                (Some(a), Some(b)) => {
                    t.x.push(a);
                    t.y.push(b);
                    t.lines.push(line);
                }
                _ => return Err(err(Some(line), format!("expected two finite numbers ({want}), found `{l}`"))),
            },
            _ => return Err(err(Some(line), format!("expected 2 cells ({want}), found {}: `{l}`", cells.len()))),
        }
    }
    if t.x.is_empty() {
        return Err(err(None, format!("the file has a header but no rows of `{want}`")));
    }
    Ok(t)
}

/// Refuses a first column that does not grow strictly, naming the line.
pub(crate) fn increasing(parameter: &str, t: &Table, what: &str) -> Result<()> {
    for i in 1..t.x.len() {
        if !(t.x[i] > t.x[i - 1]) {
            return Err(t.error(
                parameter,
                Some(i),
                format!("{what} out of order: {} does not follow {} (they must grow strictly)", t.x[i], t.x[i - 1]),
            ));
        }
    }
    Ok(())
}

/// A file a case parameter names: its path as given, and its table once the program running the
/// case has loaded it ([`crate::Case::load_file`]).
#[derive(Clone, PartialEq, Default)]
pub struct FileParam {
    /// The path as the case gives it (relative to the case or study file), or none.
    pub path: Option<String>,
    /// Its parsed table, once loaded.
    pub(crate) table: Option<Arc<Table>>,
}

impl std::fmt::Debug for FileParam {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (&self.path, &self.table) {
            (None, _) => write!(f, "None"),
            (Some(p), None) => write!(f, "{p:?} (not loaded)"),
            (Some(p), Some(t)) => write!(f, "{p:?} ({} rows)", t.len()),
        }
    }
}

impl FileParam {
    /// No file.
    pub const fn none() -> FileParam {
        FileParam { path: None, table: None }
    }

    /// A file named by its path, not yet loaded.
    pub fn named(path: impl Into<String>) -> FileParam {
        FileParam { path: Some(path.into()), table: None }
    }

    /// Its table, once loaded.
    pub fn table(&self) -> Option<&Table> {
        self.table.as_deref()
    }

    /// The table, or the error saying that the file named by `parameter` was never loaded.
    pub(crate) fn loaded(&self, parameter: &str) -> Result<Option<&Table>> {
        match (&self.path, &self.table) {
            (None, _) => Ok(None),
            (Some(_), Some(t)) => Ok(Some(t)),
            (Some(p), None) => Err(Error::File {
                parameter: parameter.to_string(),
                file: p.clone(),
                line: None,
                message: "the file was not loaded: the core reads no files; the program running the case \
                          (wheelflat simulate, the Python package) loads it beside the case file"
                    .to_string(),
            }),
        }
    }
}
