//! A demonstration as training data: positions and inputs, one row a step,
//! and its observations `zeta_t = [x_t, dx_t, ddx_t]` (conventions section 1).
use crate::HsmmError;
use csv_table::Table;
use gauss::{Frame, NbDeriv};

/// One demonstration: positions `x_t` (D values a row) and inputs `u_t`
/// (the same number of rows, 0 or more values each); for a
/// task-parameterised model, the task frames of every row
/// ([`Recording::with_frames`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    pub(crate) positions: Vec<Vec<f64>>,
    pub(crate) inputs: Vec<Vec<f64>>,
    /// Empty, or the `P` frames of every row.
    pub(crate) frames: Vec<Vec<Frame>>,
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
        Ok(Recording {
            positions,
            inputs,
            frames: Vec::new(),
        })
    }

    /// This recording with the task frames of every row (`frames[t]`: the
    /// `P` frames of row `t`, each of the position dimension): its
    /// [`Self::observations`] are then seen from each frame, stacked
    /// ([`crate::task_parameters::project`]).
    ///
    /// # Errors
    /// [`HsmmError::Data`]: not one entry per row, no frame, rows with
    /// different numbers of frames, a frame of another dimension.
    pub fn with_frames(mut self, frames: Vec<Vec<Frame>>) -> Result<Self, HsmmError> {
        if frames.len() != self.len() {
            return Err(HsmmError::Data(format!(
                "frames for {} rows, the recording has {}",
                frames.len(),
                self.len()
            )));
        }
        let (p, d) = (frames[0].len(), self.position_dim());
        for (t, row) in frames.iter().enumerate() {
            if row.len() != p || p == 0 {
                return Err(HsmmError::Data(format!(
                    "row {t}: {} frames, expected {} as in row 0",
                    row.len(),
                    p.max(1)
                )));
            }
            if let Some(j) = row.iter().position(|f| f.dim() != d) {
                return Err(HsmmError::Data(format!(
                    "row {t}: frame {j} has dimension {}, the positions {d}",
                    row[j].dim()
                )));
            }
        }
        self.frames = frames;
        Ok(self)
    }

    /// A recording from a CSV table with `frames` task frames in the columns
    /// `f{j}_b{k}` and `f{j}_a{r}{c}` (conventions section 9; neither
    /// positions nor inputs); `frames = 0` is [`Self::from_table`].
    ///
    /// # Errors
    /// Those of [`Self::from_table`] and [`read_frames`].
    pub fn from_table_with_frames<S: AsRef<str>>(
        table: &Table,
        input_cols: &[S],
        frames: usize,
    ) -> Result<Self, HsmmError> {
        if frames == 0 {
            return Self::from_table(table, input_cols);
        }
        let (rows, columns) = read_frames(table, frames)?;
        let kept: Vec<usize> = (0..table.width())
            .filter(|j| !columns.contains(j))
            .collect();
        let rest = Table {
            header: kept.iter().map(|&j| table.header[j].clone()).collect(),
            rows: table
                .rows
                .iter()
                .map(|r| kept.iter().map(|&j| r[j]).collect())
                .collect(),
        };
        Self::from_table(&rest, input_cols)?.with_frames(rows)
    }

    /// Task frames per row: 0 without.
    pub fn num_frames(&self) -> usize {
        self.frames.first().map_or(0, Vec::len)
    }

    /// The task frames of row `t` (empty without frames or beyond the rows).
    pub fn frames_at(&self, t: usize) -> &[Frame] {
        self.frames.get(t).map_or(&[], Vec::as_slice)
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
    /// every difference: `len - (nb_deriv - 1)` of them; with task frames,
    /// `zeta_t` seen from each of row `t`'s frames, stacked.
    pub fn observations(&self, nb_deriv: NbDeriv, dt: f64) -> Vec<Vec<f64>> {
        let nb_deriv = nb_deriv.get();
        let n = self.len().saturating_sub(nb_deriv - 1);
        let base = (0..n).map(|t| {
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
        });
        if self.frames.is_empty() {
            return base.collect();
        }
        base.enumerate()
            .map(|(t, z)| {
                let mut out = vec![0.0; z.len() * self.frames[t].len()];
                for (f, o) in self.frames[t].iter().zip(out.chunks_mut(z.len())) {
                    // The frames' dimensions were checked by `with_frames`.
                    if f.to_local(&z, o).is_err() {
                        o.fill(f64::NAN);
                    }
                }
                out
            })
            .collect()
    }
}

/// Largest position dimension whose frames the columns `f{j}_a{r}{c}`
/// name unambiguously (one digit each for `r` and `c`).
pub const MAX_FRAME_DIM: usize = 10;

/// The `frames` task frames of every row of `table` from its columns
/// `f{j}_b{k}` (`b_j`, `k < D`) and `f{j}_a{r}{c}` (`A_j`, row `r`, column
/// `c`), `j < frames` (conventions section 9), and the indices of those
/// columns. `D` is the number of `f0_b{k}` columns.
///
/// # Errors
/// [`HsmmError::Data`] naming the column and the row: `frames = 0`, a
/// frame column missing, one of a frame beyond `frames`, `D` beyond
/// [`MAX_FRAME_DIM`], a value not finite, a singular `A`.
pub fn read_frames(
    table: &Table,
    frames: usize,
) -> Result<(Vec<Vec<Frame>>, Vec<usize>), HsmmError> {
    if frames == 0 {
        return Err(HsmmError::Data("0 task frames asked".into()));
    }
    let is_frame_column = |name: &str| -> Option<usize> {
        let rest = name.strip_prefix('f')?;
        let (j, rest) = rest.split_once('_')?;
        let digits = rest.strip_prefix('a').or_else(|| rest.strip_prefix('b'))?;
        let all_digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
        (all_digits(j) && all_digits(digits)).then(|| j.parse().ok())?
    };
    if let Some(name) = table
        .header
        .iter()
        .find(|h| is_frame_column(h).is_some_and(|j| j >= frames))
    {
        return Err(HsmmError::Data(format!(
            "column {name} names a frame beyond the {frames} asked (frames 0-{})",
            frames - 1
        )));
    }
    let d = (0..)
        .take_while(|k| table.column_index(&format!("f0_b{k}")).is_some())
        .count();
    if d == 0 {
        return Err(HsmmError::Data(format!(
            "no column f0_b0: {frames} task frames need the columns f{{j}}_b{{k}} and f{{j}}_a{{r}}{{c}}"
        )));
    }
    if d > MAX_FRAME_DIM {
        return Err(HsmmError::Data(format!(
            "frames of dimension {d}: the columns f{{j}}_a{{r}}{{c}} name at most {MAX_FRAME_DIM}"
        )));
    }
    let mut columns = Vec::with_capacity(frames * (d + d * d));
    for j in 0..frames {
        let names = (0..d)
            .map(|k| format!("f{j}_b{k}"))
            .chain((0..d * d).map(|i| format!("f{j}_a{}{}", i / d, i % d)));
        for name in names {
            columns.push(table.column_index(&name).ok_or_else(|| {
                HsmmError::Data(format!(
                    "column {name} is missing (frame {j} of {frames}, D = {d})"
                ))
            })?);
        }
    }
    if let Some(name) = table
        .header
        .iter()
        .enumerate()
        .find_map(|(i, h)| (is_frame_column(h).is_some() && !columns.contains(&i)).then_some(h))
    {
        return Err(HsmmError::Data(format!(
            "column {name} is not a frame column of D = {d} (f{{j}}_b{{k}}, f{{j}}_a{{r}}{{c}}, k, r, c < {d})"
        )));
    }
    let per = d + d * d;
    let rows = table
        .rows
        .iter()
        .enumerate()
        .map(|(t, row)| {
            (0..frames)
                .map(|j| {
                    let at = |i: usize| row[columns[j * per + i]];
                    if let Some(i) = (0..per).find(|&i| !at(i).is_finite()) {
                        return Err(HsmmError::Data(format!(
                            "row {t} (line {}), column {}: {} is not finite",
                            t + 2,
                            table.header[columns[j * per + i]],
                            at(i)
                        )));
                    }
                    let b: Vec<f64> = (0..d).map(at).collect();
                    let a: Vec<f64> = (d..per).map(at).collect();
                    Frame::from_slices(&a, &b).map_err(|e| {
                        HsmmError::Data(format!(
                            "row {t} (line {}), columns f{j}_a00-f{j}_a{}{}: frame {j}'s A is {e}",
                            t + 2,
                            d - 1,
                            d - 1
                        ))
                    })
                })
                .collect()
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok((rows, columns))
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
