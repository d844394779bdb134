//! The CSV files of conventions section 7: comma separated, one header row, then
//! one row per time step, numbers only. The one CSV reader and writer of the
//! workspace (observations, inputs, states, demonstrations).
//!
//! "Conventions section N" refers to `docs/CONVENTIONS.md` in the repository:
//! The conventions every crate, the CLI and outside tools share.

use std::io::Write;
use std::path::Path;
use thiserror::Error;

#[cfg(test)]
mod fuzz;
pub mod limits;

/// Errors of reading, parsing and writing CSV tables.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum CsvError {
    /// Reading or writing a file failed.
    #[error("{path}: {reason}")]
    Io { path: String, reason: String },
    /// A CSV file is malformed; `line` is 1-based, as an editor shows it.
    #[error("{source_name} line {line}: {reason}")]
    Csv {
        source_name: String,
        line: usize,
        reason: String,
    },
    /// A run or a file would need more memory than the budget allows.
    #[error("{what} needs about {needed_mib} MiB, over the memory budget of {budget_mib} MiB (set ADHSMM_MEMORY_MB to change it)")]
    Budget {
        what: String,
        needed_mib: u64,
        budget_mib: u64,
    },
    /// A CSV file as a whole is unusable (no header, no rows...).
    #[error("{source_name}: {reason}")]
    CsvFile { source_name: String, reason: String },
}

/// A CSV table of numbers: the header's column names and the rows.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table {
    /// Column names, in order.
    pub header: Vec<String>,
    /// One row per time step; every row has `header.len()` finite numbers.
    pub rows: Vec<Vec<f64>>,
}

/// Formats a number with full precision (the shortest text that reads back
/// to the same `f64`).
pub fn format_number(x: f64) -> String {
    let mut s = String::new();
    push_number(&mut s, x);
    s
}

/// Appends [`format_number`]'s text to `line`, without allocating beyond
/// `line`'s growth (the writers reuse one line buffer).
pub fn push_number(line: &mut String, x: f64) {
    use std::fmt::Write as _;
    // Writing to a String cannot fail.
    let _ = write!(line, "{x:?}");
}

impl Table {
    /// A table with the given column names and no rows.
    pub fn with_header<S: Into<String>>(header: impl IntoIterator<Item = S>) -> Self {
        Table {
            header: header.into_iter().map(Into::into).collect(),
            rows: Vec::new(),
        }
    }

    /// Parses CSV text; `source_name` names it in errors
    /// (`obs.csv line 17: expected 4 columns, found 3`).
    ///
    /// Blank lines are accepted only at the end. A file with a header and no
    /// rows is an empty table.
    ///
    /// # Errors
    /// [`CsvError::Csv`] naming the line, [`CsvError::CsvFile`] for a
    /// file without header.
    pub fn parse(text: &str, source_name: &str) -> Result<Self, CsvError> {
        let mut lines = text.lines().enumerate();
        let header_line = lines.next().ok_or_else(|| CsvError::CsvFile {
            source_name: source_name.into(),
            reason: "empty file, expected a header row".into(),
        })?;
        let header: Vec<String> = split(header_line.1).map(|s| s.to_string()).collect();
        if header.iter().any(|h| h.is_empty()) && !(header.len() == 1 && header[0].is_empty()) {
            return Err(CsvError::Csv {
                source_name: source_name.into(),
                line: 1,
                reason: "empty column name in the header".into(),
            });
        }
        let header = if header.len() == 1 && header[0].is_empty() {
            Vec::new()
        } else {
            header
        };
        if !header.is_empty() && header.iter().all(|h| h.parse::<f64>().is_ok()) {
            return Err(CsvError::Csv {
                source_name: source_name.into(),
                line: 1,
                reason: "the header is all numbers: the first row must name the columns".into(),
            });
        }
        // A row costs its numbers plus a Vec (pointer, length, capacity, and
        // the allocator's header): refuse before allocating past the budget.
        let nb_rows = text.bytes().filter(|&b| b == b'\n').count() as u64 + 1;
        let row_bytes = 8 * header.len().max(1) as u64 + 40;
        crate::limits::check_budget(
            &format!("{source_name} ({nb_rows} rows)"),
            nb_rows.saturating_mul(row_bytes),
        )?;
        let mut rows = Vec::new();
        rows.try_reserve_exact(nb_rows as usize)
            .map_err(|_| CsvError::CsvFile {
                source_name: source_name.into(),
                reason: format!("{nb_rows} rows do not fit in memory"),
            })?;
        let mut blank_at: Option<usize> = None;
        for (i, line) in lines {
            let line_no = i + 1;
            if line.trim().is_empty() {
                blank_at.get_or_insert(line_no);
                continue;
            }
            if let Some(b) = blank_at {
                return Err(CsvError::Csv {
                    source_name: source_name.into(),
                    line: b,
                    reason: "blank line before the end of the file".into(),
                });
            }
            let mut row = Vec::with_capacity(header.len());
            for (c, field) in split(line).enumerate() {
                let value: f64 = field.parse().map_err(|_| CsvError::Csv {
                    source_name: source_name.into(),
                    line: line_no,
                    reason: format!("column {}: {field:?} is not a number", c + 1),
                })?;
                if !value.is_finite() {
                    return Err(CsvError::Csv {
                        source_name: source_name.into(),
                        line: line_no,
                        reason: format!("column {}: {field:?} is not a finite number", c + 1),
                    });
                }
                row.push(value);
            }
            if row.len() != header.len() {
                return Err(CsvError::Csv {
                    source_name: source_name.into(),
                    line: line_no,
                    reason: format!("expected {} columns, found {}", header.len(), row.len()),
                });
            }
            rows.push(row);
        }
        Ok(Table { header, rows })
    }

    /// Reads and parses a CSV file; errors name the file.
    ///
    /// # Errors
    /// [`CsvError::Io`], or those of [`Self::parse`].
    pub fn read(path: impl AsRef<Path>) -> Result<Self, CsvError> {
        let path = path.as_ref();
        let name = path.display().to_string();
        // One bounded read of the whole file; fields are parsed in place.
        let text = limits::read_text(path).map_err(|reason| CsvError::Io {
            path: name.clone(),
            reason,
        })?;
        Self::parse(&text, &name)
    }

    /// Number of columns.
    pub fn width(&self) -> usize {
        self.header.len()
    }

    /// The values of column `name`, if there is one.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.column_index(name)?;
        Some(self.rows.iter().map(|r| r[k]).collect())
    }

    /// Index of the column named `name`.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// Appends a row.
    ///
    /// # Errors
    /// [`CsvError::CsvFile`] when its length is not the header's or a value
    /// is not finite.
    pub fn push(&mut self, row: Vec<f64>) -> Result<(), CsvError> {
        if row.len() != self.width() {
            return Err(CsvError::CsvFile {
                source_name: "table".into(),
                reason: format!(
                    "row {}: expected {} values, found {}",
                    self.rows.len(),
                    self.width(),
                    row.len()
                ),
            });
        }
        if row.iter().any(|x| !x.is_finite()) {
            return Err(CsvError::CsvFile {
                source_name: "table".into(),
                reason: format!("row {}: a value is not finite", self.rows.len()),
            });
        }
        self.rows.push(row);
        Ok(())
    }

    /// Writes the table as CSV, numbers at full precision.
    ///
    /// # Errors
    /// The writer's I/O error.
    pub fn write_to<W: Write>(&self, w: W) -> std::io::Result<()> {
        write(w, &self.header, &self.rows)
    }

    /// Writes the table to a file.
    ///
    /// # Errors
    /// [`CsvError::Io`] naming the file.
    pub fn write_file(&self, path: impl AsRef<Path>) -> Result<(), CsvError> {
        let path = path.as_ref();
        let io = |e: std::io::Error| CsvError::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        };
        let file = std::fs::File::create(path).map_err(io)?;
        let mut w = std::io::BufWriter::new(file);
        self.write_to(&mut w).map_err(io)?;
        w.flush().map_err(io)
    }
}

/// Writes a CSV: the header row, then the rows, numbers at full precision
/// ([`format_number`]). The one CSV writer of the workspace.
///
/// # Errors
/// The writer's I/O error.
pub fn write<W: Write, S: AsRef<str>, R: AsRef<[f64]>>(
    mut w: W,
    header: &[S],
    rows: &[R],
) -> std::io::Result<()> {
    let mut line = String::new();
    for (i, h) in header.iter().enumerate() {
        if i > 0 {
            line.push(',');
        }
        line.push_str(h.as_ref());
    }
    line.push('\n');
    w.write_all(line.as_bytes())?;
    for row in rows {
        line.clear();
        for (i, x) in row.as_ref().iter().enumerate() {
            if i > 0 {
                line.push(',');
            }
            push_number(&mut line, *x);
        }
        line.push('\n');
        w.write_all(line.as_bytes())?;
    }
    w.flush()
}

fn split(line: &str) -> impl Iterator<Item = &str> {
    line.split(',').map(str::trim)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn parses_and_names_bad_lines() {
        let t = Table::parse("a,b\n1,2\n3.5,-4e-3\r\n\n", "x.csv").unwrap();
        assert_eq!(t.header, vec!["a", "b"]);
        assert_eq!(t.rows, vec![vec![1.0, 2.0], vec![3.5, -4e-3]]);
        let e = Table::parse("a,b\n1,2\n3\n", "obs.csv").unwrap_err();
        assert_eq!(e.to_string(), "obs.csv line 3: expected 2 columns, found 1");
        let e = Table::parse("a\n1\nx\n", "u.csv").unwrap_err();
        assert_eq!(
            e.to_string(),
            "u.csv line 3: column 1: \"x\" is not a number"
        );
        let e = Table::parse("a\nNaN\n", "u.csv").unwrap_err();
        assert!(e.to_string().contains("not a finite number"));
        assert!(Table::parse("", "e.csv").is_err());
        assert!(Table::parse("a\n1\n\n2\n", "b.csv")
            .unwrap_err()
            .to_string()
            .contains("line 3"));
        assert!(Table::parse("a,,b\n", "h.csv").is_err());
    }

    proptest! {
        #[test]
        fn write_then_parse_is_exact(rows in proptest::collection::vec(proptest::collection::vec(-1e300f64..1e300, 3), 0..20)) {
            let mut t = Table::with_header(["x0", "x1", "x2"]);
            for r in &rows { t.push(r.clone()).unwrap(); }
            let mut buf = Vec::new();
            t.write_to(&mut buf).unwrap();
            let back = Table::parse(std::str::from_utf8(&buf).unwrap(), "t").unwrap();
            prop_assert_eq!(back, t);
        }

        #[test]
        fn numbers_read_back_bit_for_bit(bits in any::<u64>()) {
            let x = f64::from_bits(bits);
            prop_assume!(x.is_finite());
            let mut line = String::from("x,");
            push_number(&mut line, x);
            prop_assert_eq!(&line[2..], format!("{x:?}"));
            let back: f64 = line[2..].parse().unwrap();
            prop_assert_eq!(back.to_bits(), x.to_bits());
        }
    }
}
