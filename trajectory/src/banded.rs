//! Banded least squares without normal equations (footnote 5): the upper
//! band factor `R` of a tall block-banded matrix `M` (so `M'M = R'R`) and
//! `Q'b` by a sliding-window Householder QR, then back substitution and
//! Takahashi selected inversion of `M'M`; `O(n w^2)` time, `O(n w)` memory
//! (`w`: half-bandwidth of `R`).

/// The symmetric positive definite band matrix `A = M'M = R'R`, held by `R`
/// in upper band storage: row `i` holds columns `i ..= i + w` (entries right
/// of column `n - 1` are padding). After [`Self::invert_backward`] the same
/// storage holds the band of `A^-1`.
///
/// `R` is built by [`Self::add_rows`] from the rows of `M` in order of their
/// first column, over a window of the `w + 1` rows of `R` not yet final.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct BandSpd {
    n: usize,
    w: usize,
    data: Vec<f64>,
    /// The window's rows of `R` (columns `base ..= base + w`), then the
    /// right-hand side: `w + 1` rows of `w + 2`, row-major.
    top: Vec<f64>,
    /// The incoming rows of `M` and `b`: `w + 2` columns of `w + 1` (at most
    /// that many rows), column-major.
    new: Vec<f64>,
    /// First column of the window: rows of `R` above it are final.
    base: usize,
    /// One past the last column any row so far reaches.
    end: usize,
}

/// A zero (or non-finite) diagonal entry of `R` at `row`: `M` is not of
/// numerically full column rank, i.e. `M'M` is not positive definite.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct NotPositiveDefinite {
    /// The row of `R` whose diagonal failed.
    pub row: usize,
}

impl BandSpd {
    /// Starts the QR of an `? x n` matrix whose `R` has half-bandwidth `w`,
    /// reusing the storage (no allocation once it is large enough).
    pub(crate) fn reset(&mut self, n: usize, w: usize) {
        (self.n, self.w, self.base, self.end) = (n, w, 0, 0);
        for (v, len) in [
            (&mut self.data, n * (w + 1)),
            (&mut self.top, (w + 1) * (w + 2)),
            (&mut self.new, (w + 1) * (w + 2)),
        ] {
            v.clear();
            v.resize(len, 0.0);
        }
    }

    /// Reserves storage for size `n`, half-bandwidth `w`.
    ///
    /// # Errors
    /// `None` when the size overflows or the memory is not available.
    pub(crate) fn try_reserve(&mut self, n: usize, w: usize) -> Option<()> {
        let window = w.checked_add(1)?.checked_mul(w.checked_add(2)?)?;
        for (v, need) in [
            (&mut self.data, n.checked_mul(w + 1)?),
            (&mut self.top, window),
            (&mut self.new, window),
        ] {
            v.try_reserve_exact(need.saturating_sub(v.len())).ok()?;
        }
        Some(())
    }

    /// Entry `(i, j)` of the symmetric matrix held (0 outside the band).
    pub(crate) fn get(&self, i: usize, j: usize) -> f64 {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        if j >= self.n || j - i > self.w {
            0.0
        } else {
            self.data[i * (self.w + 1) + j - i]
        }
    }

    /// Adds the rows `a` (`b.len()` rows, row-major, over columns
    /// `col .. col + a.len() / b.len()`) of `M` and their entries `b` of the
    /// right-hand side: first the rows `base .. col` of `R` become final
    /// (written, with their entries of `Q'b` into `y`), then the window is
    /// reduced by one Householder reflection per column.
    ///
    /// Caller's duty (checked in debug builds): `col` does not decrease,
    /// the rows are upper trapezoidal (row `r` is 0 before column `r`, so
    /// the reflection of column `j` only involves rows `0 ..= j`), at most
    /// `w + 1` rows of at most `w + 1` columns, ending by `n`, `y.len() = n`.
    ///
    /// # Errors
    /// A row of `R` made final with a zero or non-finite diagonal.
    pub(crate) fn add_rows(
        &mut self,
        col: usize,
        a: &[f64],
        b: &[f64],
        y: &mut [f64],
    ) -> Result<(), NotPositiveDefinite> {
        let (w, k) = (self.w, b.len());
        let width = a.len() / k.max(1);
        debug_assert!(col >= self.base && k <= w + 1 && width <= w + 1);
        debug_assert!(a.len() == k * width && col + width <= self.n);
        debug_assert!((0..k).all(|r| a[r * width..][..r.min(width)].iter().all(|&v| v == 0.0)));
        self.emit(col, y)?;
        self.end = self.end.max(col + width);
        let ext = self.end - self.base;
        let (s, h) = (w + 2, w + 1);
        let (top, new) = (&mut self.top, &mut self.new);
        for c in (0..ext).chain([w + 1]) {
            let dst = &mut new[c * h..c * h + k];
            if c < width {
                for (r, v) in dst.iter_mut().enumerate() {
                    *v = a[r * width + c];
                }
            } else if c == w + 1 {
                dst.copy_from_slice(b);
            } else {
                dst.fill(0.0);
            }
        }
        for j in 0..ext {
            let rows = k.min(j + 1);
            let (vcol, rest) = new.split_at_mut((j + 1) * h);
            let v = &mut vcol[j * h..j * h + rows];
            let x0 = top[j * s + j];
            let amax = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            if amax == 0.0 {
                continue;
            }
            // H = I - tau [1; v][1; v]' maps [x0; v] to [beta; 0].
            let amax = amax.max(x0.abs());
            let inv = 1.0 / amax;
            let sq: f64 = v.iter().map(|x| (x * inv) * (x * inv)).sum();
            let norm = amax * ((x0 * inv) * (x0 * inv) + sq).sqrt();
            let beta = if x0 >= 0.0 { -norm } else { norm };
            let tau = (beta - x0) / beta;
            let f = 1.0 / (x0 - beta);
            v.iter_mut().for_each(|x| *x *= f);
            top[j * s + j] = beta;
            for c in (j + 1..ext).chain([w + 1]) {
                let u = &mut rest[(c - j - 1) * h..(c - j - 1) * h + rows];
                let dot: f64 =
                    top[j * s + c] + v.iter().zip(u.iter()).map(|(p, q)| p * q).sum::<f64>();
                let g = tau * dot;
                top[j * s + c] -= g;
                u.iter_mut().zip(v.iter()).for_each(|(q, p)| *q -= g * p);
            }
        }
        Ok(())
    }

    /// Makes the remaining rows of `R` final (see [`Self::add_rows`]) and
    /// clears the window.
    ///
    /// # Errors
    /// As [`Self::add_rows`].
    pub(crate) fn finish(&mut self, y: &mut [f64]) -> Result<(), NotPositiveDefinite> {
        self.emit(self.n, y)?;
        self.top.fill(0.0);
        self.new.fill(0.0);
        Ok(())
    }

    /// Writes rows `base .. upto` of `R` (diagonal made positive, with their
    /// entries of `Q'b`) and moves the window to start at column `upto`.
    fn emit(&mut self, upto: usize, y: &mut [f64]) -> Result<(), NotPositiveDefinite> {
        let (w, s) = (self.w, self.w + 2);
        let shift = upto - self.base;
        for r in 0..shift {
            let i = self.base + r;
            let row = &mut self.data[i * (w + 1)..(i + 1) * (w + 1)];
            if r <= w {
                let t = &self.top[r * s..(r + 1) * s];
                // A row sign flip is orthogonal: R' becomes the Cholesky factor.
                let sign = if t[r] < 0.0 { -1.0 } else { 1.0 };
                for (c, v) in row.iter_mut().enumerate() {
                    *v = if r + c <= w { sign * t[r + c] } else { 0.0 };
                }
                y[i] = sign * t[w + 1];
            } else {
                row.fill(0.0);
            }
            if !(row[0] > 0.0 && row[0].is_finite()) {
                return Err(NotPositiveDefinite { row: i });
            }
        }
        if shift > 0 {
            let top = &mut self.top;
            for r in 0..=w {
                if r + shift <= w {
                    let from = (r + shift) * s;
                    top.copy_within(from + shift..from + w + 1, r * s);
                    top[r * s + w + 1 - shift..r * s + w + 1].fill(0.0);
                    top[r * s + w + 1] = top[from + w + 1];
                } else {
                    top[r * s..(r + 1) * s].fill(0.0);
                }
            }
            self.base = upto;
        }
        Ok(())
    }

    /// Back substitution `R x = y` (in place, `y.len() = n`) fused with the
    /// Takahashi recurrence replacing `R` by the band of `A^-1 = R^-1 R^-T`:
    /// `Z(i,j) = (delta_ij / R_ii - sum_{k=i+1}^{i+w} R(i,k) Z(k,j)) / R_ii`,
    /// `j >= i`, rows from the last up; only band entries are ever needed.
    /// After row `i` is done, `done(i, self, y)` may read `Z(r, c)` for
    /// `r, c >= i` within the band and `x_k = y[k]`, `k >= i`.
    pub(crate) fn invert_backward(
        &mut self,
        y: &mut [f64],
        mut done: impl FnMut(usize, &Self, &[f64]),
    ) {
        let (n, w) = (self.n, self.w);
        let st = w + 1;
        debug_assert_eq!(y.len(), n);
        for i in (0..n).rev() {
            let len = (i + w).min(n - 1) - i;
            let (head, below) = self.data.split_at_mut((i + 1) * st);
            let row = &mut head[i * st..];
            let rii = row[0];
            // Row i of R off the diagonal, saved before it is overwritten.
            let r = &mut self.top[..len];
            r.copy_from_slice(&row[1..=len]);
            let dot: f64 = r.iter().zip(&y[i + 1..=i + len]).map(|(a, b)| a * b).sum();
            y[i] = (y[i] - dot) / rii;
            // Z(k, j) for i < k, j <= i + len, from the rows below.
            let z = |k: usize, j: usize| {
                let (a, b) = if k <= j { (k, j) } else { (j, k) };
                below[(a - i - 1) * st + b - a]
            };
            for (j, zij) in (i + 1..).zip(&mut row[1..=len]) {
                let s: f64 = (i + 1..).zip(r.iter()).map(|(k, v)| v * z(k, j)).sum();
                *zij = -s / rii;
            }
            let s: f64 = r.iter().zip(&row[1..=len]).map(|(a, b)| a * b).sum();
            row[0] = (1.0 / rii - s) / rii;
            done(i, self, y);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};
    use proptest::prelude::*;
    use std::cmp::Ordering;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        #[test]
        fn qr_solve_and_inverse_match_dense(
            n in 1usize..40,
            w in 0usize..9,
            step in 1usize..4,
            vals in proptest::collection::vec(-1.0f64..1.0, 1..97),
        ) {
            // Upper triangular blocks of w + 1 columns (fewer at the end)
            // starting every `step` columns (each column starts a row, so
            // that M has full column rank).
            let step = step.min(w + 1);
            let mut it = vals.iter().cycle();
            let (mut m, mut rhs) = (DMatrix::zeros(0, n), DVector::zeros(0));
            let mut band = BandSpd::default();
            band.reset(n, w);
            let mut y = vec![0.0; n];
            for col in (0..n).step_by(step) {
                let width = (w + 1).min(n - col);
                let a: Vec<f64> = (0..width * width)
                    .map(|i| {
                        let v = *it.next().unwrap();
                        match (i / width).cmp(&(i % width)) {
                            Ordering::Less => v,
                            Ordering::Equal => 2.0 + v,
                            Ordering::Greater => 0.0,
                        }
                    })
                    .collect();
                let b: Vec<f64> = (0..width).map(|_| *it.next().unwrap()).collect();
                band.add_rows(col, &a, &b, &mut y).unwrap();
                let r0 = m.nrows();
                m = m.insert_rows(r0, width, 0.0);
                rhs = rhs.insert_rows(r0, width, 0.0);
                for r in 0..width {
                    for c in 0..width {
                        m[(r0 + r, col + c)] = a[r * width + c];
                    }
                    rhs[r0 + r] = b[r];
                }
            }
            band.finish(&mut y).unwrap();
            let a = m.transpose() * &m;
            let scale = a.amax();
            let r = DMatrix::from_fn(n, n, |i, j| if j >= i { band.get(i, j) } else { 0.0 });
            for i in 0..n {
                prop_assert!(r[(i, i)] > 0.0);
                for j in i + w + 1..n {
                    prop_assert_eq!(a[(i, j)], 0.0);
                }
            }
            prop_assert!((r.transpose() * &r - &a).amax() <= 1e-12 * scale);
            let inv = a.clone().try_inverse().unwrap();
            let x_ref = &inv * m.transpose() * &rhs;
            band.invert_backward(&mut y, |_, _, _| {});
            let xscale = x_ref.amax().max(1e-300);
            for i in 0..n {
                prop_assert!((y[i] - x_ref[i]).abs() <= 1e-9 * xscale);
            }
            let iscale = inv.amax();
            for i in 0..n {
                for j in i.saturating_sub(w)..=i {
                    prop_assert!((band.get(i, j) - inv[(i, j)]).abs() <= 1e-9 * iscale,
                        "({}, {}): {} vs {}", i, j, band.get(i, j), inv[(i, j)]);
                }
            }
        }
    }

    #[test]
    fn rank_deficiency_is_reported() {
        // Column 1 is never reached by a row.
        let mut band = BandSpd::default();
        band.reset(3, 1);
        let mut y = [0.0; 3];
        band.add_rows(0, &[1.0], &[1.0], &mut y).unwrap();
        assert_eq!(
            band.add_rows(2, &[1.0], &[1.0], &mut y),
            Err(NotPositiveDefinite { row: 1 })
        );
    }
}
