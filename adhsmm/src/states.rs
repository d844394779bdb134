//! Reading the state file `S` (conventions section 7): one column of 0-based state
//! indices, one row per step.

use crate::Error;
use csv_table::Table;
use std::path::Path;

/// Reads a state sequence for a model of `k` states.
pub fn read(path: &Path, k: usize) -> Result<Vec<usize>, Error> {
    from_table(
        &crate::budget::read_table(path)?,
        &csv_table::path_name(path),
        k,
    )
}

/// As [`read`], from a parsed table; `name` names it in errors.
pub fn from_table(table: &Table, name: &str, k: usize) -> Result<Vec<usize>, Error> {
    if table.width() != 1 {
        return Err(Error::input(format!(
            "{name}: {} columns, a state file has one",
            table.width()
        )));
    }
    if table.rows.is_empty() {
        return Err(Error::input(format!("{name}: no data row")));
    }
    table
        .rows
        .iter()
        .enumerate()
        .map(|(t, row)| {
            let v = row[0];
            if v.fract() != 0.0 || v < 0.0 || v >= k as f64 {
                // Past 2^53 the number read is not the one written: its
                // exponent form says so rather than print other digits.
                let shown = if v.abs() < 9_007_199_254_740_992.0 {
                    format!("{v}")
                } else {
                    format!("a number of about {v:e}")
                };
                Err(Error::input(format!(
                    "{name} line {}: {shown} is not a state index in 0..{k}",
                    t + 2
                )))
            } else {
                Ok(v as usize)
            }
        })
        .collect()
}
