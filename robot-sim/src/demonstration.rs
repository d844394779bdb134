//! A recorded demonstration: named columns, one row per time step, written
//! as the CSV that `adhsmm fit` reads (SPEC sections 7-8).

use std::io::Write;

use crate::error::{all_finite, SimError};

/// A table of numbers with a header: one row per time step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Demonstration {
    /// Column names.
    pub header: Vec<String>,
    /// Rows, each as long as the header.
    pub rows: Vec<Vec<f64>>,
}

impl Demonstration {
    /// An empty demonstration with columns `header`.
    pub fn new(header: &[&str]) -> Self {
        Demonstration {
            header: header.iter().map(|s| s.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row.
    ///
    /// # Errors
    /// A row of the wrong length or with a non-finite value.
    pub fn push(&mut self, row: Vec<f64>) -> Result<(), SimError> {
        if row.len() != self.header.len() {
            return Err(SimError::Dimension {
                what: format!("demonstration row {}", self.rows.len()),
                expected: self.header.len(),
                found: row.len(),
            });
        }
        all_finite(
            &format!("demonstration row {}", self.rows.len()),
            row.iter(),
        )?;
        self.rows.push(row);
        Ok(())
    }

    /// The values of column `name`, if there is one.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.header.iter().position(|h| h == name)?;
        Some(self.rows.iter().map(|r| r[k]).collect())
    }

    /// Writes the CSV: the header row, then one row per step, values
    /// comma-separated in full precision (`{:?}`, which round-trips).
    ///
    /// # Errors
    /// [`SimError::Io`] when the writer fails.
    pub fn write_csv<W: Write>(&self, out: W) -> Result<(), SimError> {
        model::csv::write(out, &self.header, &self.rows).map_err(|e| SimError::Io {
            what: "demonstration CSV",
            message: e.to_string(),
        })
    }
}

impl From<Demonstration> for model::Table {
    /// The demonstration as the CSV table `adhsmm fit` reads.
    fn from(d: Demonstration) -> Self {
        model::Table {
            header: d.header,
            rows: d.rows,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_round_trips_full_precision() {
        let mut d = Demonstration::new(&["u0", "q6", "q7"]);
        d.push(vec![0.1, 1.0 / 3.0, -2.5e-17]).unwrap();
        d.push(vec![0.1, 2.0, 3.0]).unwrap();
        assert!(d.push(vec![1.0]).is_err());
        assert!(d.push(vec![1.0, f64::NAN, 0.0]).is_err());
        let mut buf = Vec::new();
        d.write_csv(&mut buf).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "u0,q6,q7");
        let back: Vec<f64> = lines[1].split(',').map(|v| v.parse().unwrap()).collect();
        assert_eq!(back, d.rows[0]);
        assert_eq!(lines.len(), 3);
        assert_eq!(d.column("q7").unwrap(), vec![-2.5e-17, 3.0]);
    }
}
