//! Symmetric positive definite band matrices: Cholesky factorisation, solve
//! and selected inversion, all in `O(n w^2)` time and `O(n w)` memory.
//!
//! This is how eq. (19)-(20) are solved (the paper's footnote 5): `Phi' W Phi`
//! has half-bandwidth `w = nb_deriv * D - 1`.

/// A symmetric `n x n` band matrix of half-bandwidth `w`, its lower band
/// stored row by row: row `i` holds columns `i - w ..= i` (entries left of
/// column 0 are padding). The same storage holds, in turn, the matrix, its
/// Cholesky factor `L` and the band of its inverse.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BandSpd {
    n: usize,
    w: usize,
    data: Vec<f64>,
}

/// A non-positive (or non-finite) pivot met by [`BandSpd::factor`], at `row`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NotPositiveDefinite {
    /// The row whose pivot failed.
    pub row: usize,
}

impl BandSpd {
    /// The zero matrix of size `n` and half-bandwidth `w`.
    pub fn zeros(n: usize, w: usize) -> Self {
        let mut m = BandSpd::default();
        m.reset(n, w);
        m
    }

    /// Makes `self` the zero matrix of size `n` and half-bandwidth `w`,
    /// reusing the storage (no allocation when it is large enough).
    pub fn reset(&mut self, n: usize, w: usize) {
        self.n = n;
        self.w = w;
        self.data.clear();
        self.data.resize(n * (w + 1), 0.0);
    }

    /// Reserves storage for size `n`, half-bandwidth `w`.
    ///
    /// # Errors
    /// `None` when the size overflows or the memory is not available.
    pub fn try_reserve(&mut self, n: usize, w: usize) -> Option<()> {
        let need = n.checked_mul(w.checked_add(1)?)?;
        self.data
            .try_reserve_exact(need.saturating_sub(self.data.len()))
            .ok()
    }

    /// Size.
    pub fn size(&self) -> usize {
        self.n
    }

    /// Half-bandwidth.
    pub fn bandwidth(&self) -> usize {
        self.w
    }

    #[inline]
    fn idx(&self, i: usize, j: usize) -> usize {
        debug_assert!(j <= i && i - j <= self.w && i < self.n);
        i * (self.w + 1) + j + self.w - i
    }

    /// Entry `(i, j)` of the symmetric matrix (0 outside the band).
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (i, j) = if i >= j { (i, j) } else { (j, i) };
        if i >= self.n || i - j > self.w {
            0.0
        } else {
            self.data[self.idx(i, j)]
        }
    }

    /// Adds `v` to entry `(i, j)`, `j <= i <= j + w`, `i < n` (the caller's
    /// duty; checked in debug builds).
    #[inline]
    pub(crate) fn add_lower(&mut self, i: usize, j: usize, v: f64) {
        let k = self.idx(i, j);
        self.data[k] += v;
    }

    /// Cholesky factorisation `A = L L'` in place (`L` lower, in the band).
    ///
    /// # Errors
    /// The first row whose pivot is not positive and finite.
    pub fn factor(&mut self) -> Result<(), NotPositiveDefinite> {
        self.factor_forward(&mut [])
    }

    /// [`Self::factor`] fused with the forward substitution `L y = b` (in
    /// place) when `b` has `n` entries (an empty `b` skips it): one pass
    /// over the band.
    ///
    /// # Errors
    /// As [`Self::factor`].
    pub fn factor_forward(&mut self, b: &mut [f64]) -> Result<(), NotPositiveDefinite> {
        let (n, w) = (self.n, self.w);
        let with_rhs = b.len() == n;
        let stride = w + 1;
        for i in 0..n {
            let lo = i.saturating_sub(w);
            let (before, rest) = self.data.split_at_mut(i * stride);
            let row_i = &mut rest[..stride];
            for j in lo..=i {
                // sum_{k = lo..j} L(i,k) L(j,k); row j of L is in `before`
                // (or row i itself when j = i).
                let a = &row_i[lo + w - i..j + w - i];
                let dot: f64 = if j == i {
                    a.iter().map(|v| v * v).sum()
                } else {
                    let row_j = &before[j * stride..(j + 1) * stride];
                    let b = &row_j[lo + w - j..w];
                    a.iter().zip(b).map(|(x, y)| x * y).sum()
                };
                let s = row_i[j + w - i] - dot;
                if j == i {
                    if !(s > 0.0 && s.is_finite()) {
                        return Err(NotPositiveDefinite { row: i });
                    }
                    row_i[w] = s.sqrt();
                } else {
                    row_i[j + w - i] = s / before[j * stride + w];
                }
            }
            if with_rhs {
                forward_row(row_i, w, i, b);
            }
        }
        Ok(())
    }

    /// Solves `L L' x = b` in place, `self` holding the factor from
    /// [`Self::factor`]. `b` must have `n` entries (the caller's duty).
    pub fn solve_in_place(&self, b: &mut [f64]) {
        let (n, w) = (self.n, self.w);
        let stride = w + 1;
        debug_assert_eq!(b.len(), n);
        for i in 0..n {
            forward_row(&self.data[i * stride..(i + 1) * stride], w, i, b);
        }
        for i in (0..n).rev() {
            backward_row(&self.data[i * stride..(i + 1) * stride], w, i, b);
        }
    }

    /// Replaces the factor `L` (from [`Self::factor`]) by the band of
    /// `A^-1 = L^-T L^-1`, by the Takahashi recurrence
    /// `Z(j,i) = (delta_ij / L_ii - sum_{k=i+1}^{i+w} L(k,i) Z(k,j)) / L_ii`,
    /// rows from the last up; only band entries are ever needed.
    pub fn invert_band_in_place(&mut self) {
        self.invert_backward(&mut [], |_, _, _| {});
    }

    /// [`Self::invert_band_in_place`] fused with the back substitution
    /// `L' x = y` (in place, when `y` has `n` entries; an empty `y` skips
    /// it). After row `i` is done, `done(i, self, y)` may read the inverse
    /// `Z(r, c)` for `r, c >= i` within the band and `x_k = y[k]`, `k >= i`.
    pub fn invert_backward(&mut self, y: &mut [f64], mut done: impl FnMut(usize, &Self, &[f64])) {
        let (n, w) = (self.n, self.w);
        let with_rhs = y.len() == n;
        let stride = w + 1;
        // Column i of L below the diagonal, saved before it is overwritten.
        let mut col = [0.0f64; 64];
        let mut col_heap = Vec::new();
        let col: &mut [f64] = if w <= 64 {
            &mut col[..w]
        } else {
            col_heap.resize(w, 0.0);
            &mut col_heap
        };
        for i in (0..n).rev() {
            let hi = (i + w).min(n - 1);
            let lii = self.data[i * stride + w];
            if with_rhs {
                backward_row(&self.data[i * stride..(i + 1) * stride], w, i, y);
            }
            for k in i + 1..=hi {
                col[k - i - 1] = self.data[k * stride + i + w - k];
            }
            // Off-diagonal entries Z(j, i), j > i: need Z(k, j) with k, j > i.
            for j in (i + 1..=hi).rev() {
                let mut s = 0.0;
                for k in i + 1..=hi {
                    let (r, c) = if k >= j { (k, j) } else { (j, k) };
                    s += col[k - i - 1] * self.data[r * stride + c + w - r];
                }
                self.data[j * stride + i + w - j] = -s / lii;
            }
            let mut s = 0.0;
            for k in i + 1..=hi {
                s += col[k - i - 1] * self.data[k * stride + i + w - k];
            }
            self.data[i * stride + w] = (1.0 / lii - s) / lii;
            done(i, self, y);
        }
    }
}

/// Forward substitution at row `i` of `L` (`row`: its band storage).
#[inline]
fn forward_row(row: &[f64], w: usize, i: usize, b: &mut [f64]) {
    let lo = i.saturating_sub(w);
    let dot: f64 = row[lo + w - i..w]
        .iter()
        .zip(&b[lo..i])
        .map(|(l, y)| l * y)
        .sum();
    b[i] = (b[i] - dot) / row[w];
}

/// Column-oriented back substitution at row `i` of `L` (`L'` column `i`).
#[inline]
fn backward_row(row: &[f64], w: usize, i: usize, b: &mut [f64]) {
    let lo = i.saturating_sub(w);
    let xi = b[i] / row[w];
    b[i] = xi;
    for (bk, l) in b[lo..i].iter_mut().zip(&row[lo + w - i..w]) {
        *bk -= l * xi;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};
    use proptest::prelude::*;

    fn random_band(n: usize, w: usize, vals: &[f64]) -> (BandSpd, DMatrix<f64>) {
        // B lower band with positive diagonal, A = B B' has half-bandwidth 2w';
        // use w' = w / 2 rounded up so that A fits in band w.
        let wb = w / 2;
        let mut b = DMatrix::zeros(n, n);
        let mut it = vals.iter().cycle();
        for i in 0..n {
            for j in i.saturating_sub(wb)..=i {
                let v = *it.next().unwrap();
                b[(i, j)] = if i == j { 0.5 + v.abs() } else { v };
            }
        }
        let a = &b * b.transpose();
        let mut band = BandSpd::zeros(n, w);
        for i in 0..n {
            for j in i.saturating_sub(w)..=i {
                band.add_lower(i, j, a[(i, j)]);
            }
        }
        (band, a)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(32))]
        #[test]
        fn factor_solve_and_inverse_match_dense(
            n in 1usize..40,
            w in 0usize..9,
            vals in proptest::collection::vec(-1.0f64..1.0, 1..64),
        ) {
            let (mut band, a) = random_band(n, w, &vals);
            for i in 0..n {
                for j in 0..n {
                    let expect = if i.abs_diff(j) <= w { a[(i, j)] } else { 0.0 };
                    prop_assert_eq!(band.get(i, j), expect);
                }
            }
            band.factor().unwrap();
            let rhs = DVector::from_fn(n, |i, _| (i as f64).sin() + 0.3);
            let mut x = rhs.as_slice().to_vec();
            band.solve_in_place(&mut x);
            let inv = a.clone().try_inverse().unwrap();
            let x_ref = &inv * &rhs;
            let scale = x_ref.amax().max(1e-300);
            for i in 0..n {
                prop_assert!((x[i] - x_ref[i]).abs() <= 1e-9 * scale);
            }
            band.invert_band_in_place();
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
    fn indefinite_pivot_is_reported() {
        let mut band = BandSpd::zeros(3, 1);
        band.add_lower(0, 0, 1.0);
        band.add_lower(1, 0, 2.0);
        band.add_lower(1, 1, 1.0);
        band.add_lower(2, 2, 1.0);
        assert_eq!(band.factor(), Err(NotPositiveDefinite { row: 1 }));
    }
}
