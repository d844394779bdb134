//! Reading the input file `U` (conventions section 7): `input_dim` columns, one row
//! per step, or a single row for a constant input.

use crate::Error;
use csv_table::Table;
use duration::DurationKind;
use hsmm::{Emission, Model};
use std::path::Path;

/// The input `u_t` of every step.
#[derive(Debug, Clone, PartialEq)]
pub struct Inputs {
    rows: Vec<Vec<f64>>,
    names: Vec<String>,
    source: String,
}

impl Inputs {
    /// Reads `path` for `model`: it must have `model.input_dim()` columns
    /// (any, ignored, when the model reads no input) and at least one row.
    pub fn read<E: Emission>(path: &Path, model: &Model<E, DurationKind>) -> Result<Self, Error> {
        let table = crate::budget::read_table(path)?;
        Self::from_table(table, &csv_table::path_name(path), model)
    }

    /// As [`Self::read`], from a parsed table; `source` names it in errors.
    pub fn from_table<E: Emission>(
        table: Table,
        source: &str,
        model: &Model<E, DurationKind>,
    ) -> Result<Self, Error> {
        let m = model.input_dim();
        if m > 0 && table.width() != m {
            return Err(Error::input(format!(
                "{source}: {} columns, the model's durations take an input of {m}",
                table.width()
            )));
        }
        if table.rows.is_empty() {
            return Err(Error::input(format!("{source}: no data row")));
        }
        let rows = if m == 0 {
            vec![Vec::new(); table.rows.len()]
        } else {
            table.rows
        };
        Ok(Inputs {
            rows,
            names: table.header,
            source: source.into(),
        })
    }

    /// The bytes its rows take ([`csv_table::limits::table_bytes`]).
    pub fn bytes(&self) -> u64 {
        let width = self.rows.first().map_or(0, Vec::len);
        csv_table::limits::table_bytes(self.rows.len() as u64, width)
    }

    /// Number of rows in the file.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Never true (an input has at least one row).
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Whether the input is one row, held for every step.
    pub fn is_constant(&self) -> bool {
        self.rows.len() == 1
    }

    /// The rows as read.
    pub fn rows(&self) -> &[Vec<f64>] {
        &self.rows
    }

    /// Where the input came from.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The note a command prints once on stderr when some row lies outside
    /// a state's learned input range (by more than [`duration::RANGE_MARGIN`]),
    /// so that its duration is conditioned on the input clamped: the first
    /// such row, state and input value, and the range.
    pub fn clamp_note<E: Emission>(&self, model: &Model<E, DurationKind>) -> Option<String> {
        let ranges: Vec<(usize, &duration::LearnedRange)> = (model.durations().iter())
            .enumerate()
            .filter_map(|(i, d)| d.learned_range().map(|r| (i, r)))
            .filter(|(_, r)| !r.input().is_empty())
            .collect();
        let (t, (i, r), j) = self.rows.iter().enumerate().find_map(|(t, u)| {
            ranges
                .iter()
                .find_map(|&(i, r)| r.outside(u).map(|j| (t, (i, r), j)))
        })?;
        let [lo, hi] = r.input()[j];
        // Six significant digits, in the CSV's number style.
        let n = |x: f64| {
            let x: f64 = format!("{x:.5e}").parse().unwrap_or(x);
            format!("{x:?}")
        };
        let name = self
            .names
            .get(j)
            .map_or_else(|| format!("u{j}"), Clone::clone);
        // The file name only: the path is the user's own --input.
        let file = Path::new(&self.source)
            .file_name()
            .map_or_else(|| self.source.clone(), |f| f.to_string_lossy().into_owned());
        Some(format!(
            "{file} row {}: {name} = {} is outside [{}, {}], learned by state {i}; \
             durations clamp inputs to learned ranges +- {}% of their width",
            t + 2,
            n(self.rows[t][j]),
            n(lo),
            n(hi),
            duration::RANGE_MARGIN * 100.0,
        ))
    }

    /// `u_t`: row `t`, the single row of a constant input, or `None` past
    /// the end of a time-varying input.
    pub fn at(&self, t: usize) -> Option<&[f64]> {
        if self.is_constant() {
            self.rows.first().map(Vec::as_slice)
        } else {
            self.rows.get(t).map(Vec::as_slice)
        }
    }
}
