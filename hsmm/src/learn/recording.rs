//! A demonstration as training data: positions and inputs, one row a step,
//! and its observations `zeta_t = [x_t, dx_t, ddx_t]` (conventions section 1).
use crate::HsmmError;
use csv_table::Table;
use gauss::NbDeriv;

/// One demonstration: positions `x_t` (D values a row) and inputs `u_t`
/// (the same number of rows, 0 or more values each).
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    pub(crate) positions: Vec<Vec<f64>>,
    pub(crate) inputs: Vec<Vec<f64>>,
}

/// Largest magnitude of a value `fit` learns from (a position, input or
/// derivative): the squares of larger ones, in the covariances, overflow.
pub const MAX_MAGNITUDE: f64 = 1e150;

/// A value beyond [`MAX_MAGNITUDE`], `what` naming it.
pub(crate) fn too_large(what: &str, v: f64) -> HsmmError {
    HsmmError::Data(format!(
        "{what} = {v:e} is too large to learn from (beyond {MAX_MAGNITUDE:e}, its square in a \
         covariance overflows)"
    ))
}

impl Recording {
    /// A recording from its rows; `inputs` may be empty (no input).
    ///
    /// # Errors
    /// [`HsmmError::Data`]: no row, no position column, ragged rows,
    /// non-finite values, inputs with another row count.
    pub fn new(positions: Vec<Vec<f64>>, inputs: Vec<Vec<f64>>) -> Result<Self, HsmmError> {
        let d = positions.first().map_or(0, |r| r.len());
        if positions.is_empty() || d == 0 {
            return Err(HsmmError::Data("no position data".into()));
        }
        let inputs = if inputs.is_empty() {
            vec![Vec::new(); positions.len()]
        } else {
            inputs
        };
        if inputs.len() != positions.len() {
            return Err(HsmmError::Data(format!(
                "{} input rows for {} position rows",
                inputs.len(),
                positions.len()
            )));
        }
        let m = inputs[0].len();
        for (t, (x, u)) in positions.iter().zip(&inputs).enumerate() {
            if x.len() != d || u.len() != m {
                return Err(HsmmError::Data(format!(
                    "row {t}: {} positions and {} inputs, expected {d} and {m}",
                    x.len(),
                    u.len()
                )));
            }
            if x.iter().chain(u).any(|v| !v.is_finite()) {
                return Err(HsmmError::Data(format!("row {t}: not finite")));
            }
            for (what, values) in [("position", x), ("input", u)] {
                if let Some((j, &v)) = values
                    .iter()
                    .enumerate()
                    .find(|(_, v)| v.abs() > MAX_MAGNITUDE)
                {
                    return Err(too_large(&format!("row {t}: {what} {j}"), v));
                }
            }
        }
        Ok(Recording { positions, inputs })
    }

    /// A recording from a CSV table: the columns named in `input_cols` are the
    /// input u (in that order), all others positions (conventions section 8).
    ///
    /// # Errors
    /// Two columns of one name, a named column missing from the header;
    /// those of [`Recording::new`].
    pub fn from_table<S: AsRef<str>>(table: &Table, input_cols: &[S]) -> Result<Self, HsmmError> {
        // Columns are chosen by name: two of one name would be ambiguous.
        for (j, name) in table.header.iter().enumerate() {
            if let Some(i) = table.header[..j].iter().position(|h| h == name) {
                return Err(HsmmError::Data(format!(
                    "columns {} and {} are both named {name:?}",
                    i + 1,
                    j + 1
                )));
            }
        }
        let mut idx = Vec::with_capacity(input_cols.len());
        for c in input_cols {
            let c = c.as_ref();
            idx.push(table.column_index(c).ok_or_else(|| {
                HsmmError::Data(format!("input column {c:?} is not in the header"))
            })?);
        }
        let pos: Vec<usize> = (0..table.width()).filter(|j| !idx.contains(j)).collect();
        let positions = table
            .rows
            .iter()
            .map(|r| pos.iter().map(|&j| r[j]).collect())
            .collect();
        let inputs = table
            .rows
            .iter()
            .map(|r| idx.iter().map(|&j| r[j]).collect())
            .collect();
        Recording::new(positions, inputs)
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Never true (a recording has at least one row).
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Position dimension D.
    pub fn position_dim(&self) -> usize {
        self.positions[0].len()
    }

    /// Input dimension.
    pub fn input_dim(&self) -> usize {
        self.inputs[0].len()
    }

    /// [`Self::observations`], refused where a derivative is beyond
    /// [`MAX_MAGNITUDE`] (large differences over a small `dt`), naming it.
    ///
    /// # Errors
    /// [`HsmmError::Data`] naming the row and the derivative.
    pub fn checked_observations(
        &self,
        nb_deriv: NbDeriv,
        dt: f64,
    ) -> Result<Vec<Vec<f64>>, HsmmError> {
        let o = self.observations(nb_deriv, dt);
        let d = self.position_dim();
        for (t, z) in o.iter().enumerate() {
            // NaN too (inf - inf); the positions themselves are checked by [`Self::new`].
            if let Some((j, &v)) = z
                .iter()
                .enumerate()
                .find(|(_, v)| v.is_nan() || v.abs() > MAX_MAGNITUDE)
            {
                let name = ["x", "dx", "ddx"][(j / d).min(2)];
                return Err(too_large(
                    &format!("row {t}: {name}{} (dt = {dt:e})", j % d),
                    v,
                ));
            }
        }
        Ok(o)
    }

    /// `zeta_t = [x_t, dx_t, ddx_t]` (conventions section 1) for the rows that have
    /// every difference: `len - (nb_deriv - 1)` of them.
    pub fn observations(&self, nb_deriv: NbDeriv, dt: f64) -> Vec<Vec<f64>> {
        let nb_deriv = nb_deriv.get();
        let n = self.len().saturating_sub(nb_deriv - 1);
        (0..n)
            .map(|t| {
                let x = &self.positions;
                let mut z = x[t].clone();
                if nb_deriv >= 2 {
                    z.extend(x[t].iter().zip(&x[t + 1]).map(|(a, b)| (b - a) / dt));
                }
                if nb_deriv >= 3 {
                    z.extend(
                        (0..x[t].len())
                            .map(|j| (x[t + 2][j] - 2.0 * x[t + 1][j] + x[t][j]) / (dt * dt)),
                    );
                }
                z
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_too_large_to_learn_from_are_named() {
        let rows = |x: f64| vec![vec![0.0], vec![x], vec![0.5]];
        let e = Recording::new(rows(2e150), vec![]).unwrap_err().to_string();
        assert!(e.contains("row 1: position 0 = 2e150 is too large"), "{e}");
        let e = Recording::new(rows(0.1), vec![vec![1.0], vec![1.0], vec![-3e200]])
            .unwrap_err()
            .to_string();
        assert!(e.contains("row 2: input 0 = -3e200 is too large"), "{e}");
        // 1e149 is fine, but not its difference over dt = 1e-5.
        let rec = Recording::new(rows(1e149), vec![]).unwrap();
        let nb = NbDeriv::new(2).unwrap();
        assert_eq!(
            rec.checked_observations(nb, 0.1).unwrap(),
            rec.observations(nb, 0.1)
        );
        let e = rec.checked_observations(nb, 1e-5).unwrap_err().to_string();
        assert!(
            e.contains("row 0: dx0 (dt = 1e-5) = 1e154 is too large"),
            "{e}"
        );
    }

    #[test]
    fn columns_of_one_name_are_refused() {
        let table = Table::parse("x,u,x\n1,2,3\n", "demo.csv").unwrap();
        let e = Recording::from_table(&table, &["u"])
            .unwrap_err()
            .to_string();
        assert_eq!(e, "columns 1 and 3 are both named \"x\"");
        let table = Table::parse("x,u,y\n1,2,3\n", "demo.csv").unwrap();
        assert!(Recording::from_table(&table, &["u"]).is_ok());
    }
}
