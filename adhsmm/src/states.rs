//! Reading the state file `S` (conventions section 7): one column of 0-based state
//! indices, one row per step; or the `state` column of a wider file, such as
//! `reproduce` and `decode` write.

use crate::{Error, Origin};
use csv_table::Table;
use std::path::Path;

/// Reads a state sequence for a model of `k` states.
pub fn read(path: &Path, k: usize) -> Result<Vec<usize>, Error> {
    from_table(
        &crate::budget::read_table(path)?,
        Origin::File(&csv_table::path_name(path)),
        k,
    )
}

/// As [`read`], from a parsed table whose rows come from `origin`.
pub fn from_table(table: &Table, origin: Origin<'_>, k: usize) -> Result<Vec<usize>, Error> {
    let name = origin.name();
    let column = match table.width() {
        1 => 0,
        n => table.column_index("state").ok_or_else(|| {
            Error::input(format!(
                "{name}: {n} columns and none named state: a state file has one column, or a \
                 state column (as reproduce and decode write)"
            ))
        })?,
    };
    if table.rows.is_empty() {
        return Err(Error::input(format!("{name}: no data row")));
    }
    table
        .rows
        .iter()
        .enumerate()
        .map(|(t, row)| {
            let v = row[column];
            if v.fract() != 0.0 || v < 0.0 || v >= k as f64 {
                // Past 2^53 the number read is not the one written: its
                // exponent form says so rather than print other digits.
                let shown = if v.abs() < 9_007_199_254_740_992.0 {
                    format!("{v}")
                } else {
                    format!("a number of about {v:e}")
                };
                Err(Error::input(format!(
                    "{}: {shown} is not a state index in 0..{k}",
                    origin.row(t)
                )))
            } else {
                Ok(v as usize)
            }
        })
        .collect()
}
