//! Reading the state file `S` (conventions section 7): one column of 0-based state
//! indices, one row per step.

use crate::Error;
use csv_table::Table;
use std::path::Path;

/// Reads a state sequence for a model of `k` states.
pub fn read(path: &Path, k: usize) -> Result<Vec<usize>, Error> {
    from_table(&Table::read(path)?, &path.display().to_string(), k)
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
                Err(Error::input(format!(
                    "{name} line {}: {v} is not a state index in 0..{k}",
                    t + 2
                )))
            } else {
                Ok(v as usize)
            }
        })
        .collect()
}
