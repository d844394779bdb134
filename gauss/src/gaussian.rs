//! The multivariate normal with a Cholesky factor.

use crate::rng::Rng;
use crate::scratch::{packed_lower_rows, whitened_norm_sq, Scratch};
use crate::GaussError;
use nalgebra::{DMatrix, DVector};

/// Relative tolerance of the symmetry check on covariances.
pub const SYMMETRY_TOLERANCE: f64 = 1e-9;

/// ln(2 pi).
pub const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// A full-covariance multivariate normal `N(mean, cov)`.
///
/// The covariance is kept as given (so a file round trip is exact) beside its
/// lower Cholesky factor, which every density evaluation uses.
#[derive(Debug, Clone, PartialEq)]
pub struct Gaussian {
    mean: DVector<f64>,
    cov: DMatrix<f64>,
    chol: DMatrix<f64>,
    /// The rows of `chol`'s lower triangle, packed (the density reads them).
    rows: Vec<f64>,
    log_norm: f64,
}

/// Lower Cholesky factor of a symmetric positive definite matrix (its lower
/// triangle is read), or the reason it has none.
pub fn cholesky(m: &DMatrix<f64>) -> Result<DMatrix<f64>, GaussError> {
    check_symmetric(m)?;
    nalgebra::Cholesky::new(m.clone())
        .map(|c| c.unpack())
        .ok_or(GaussError::NotPositiveDefinite)
}

/// Checks that `m` is square, finite and symmetric to [`SYMMETRY_TOLERANCE`]
/// relative to its largest entry.
pub fn check_symmetric(m: &DMatrix<f64>) -> Result<(), GaussError> {
    if m.nrows() != m.ncols() {
        return Err(GaussError::NotSquare {
            rows: m.nrows(),
            cols: m.ncols(),
        });
    }
    if m.iter().any(|x| !x.is_finite()) {
        return Err(GaussError::NonFinite);
    }
    let scale = m.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let n = m.nrows();
    for i in 0..n {
        for j in 0..i {
            if (m[(i, j)] - m[(j, i)]).abs() > SYMMETRY_TOLERANCE * scale {
                return Err(GaussError::NotSymmetric);
            }
        }
    }
    Ok(())
}

impl Gaussian {
    /// `N(mean, cov)`; the covariance must be symmetric positive definite.
    ///
    /// # Errors
    /// [`GaussError::Dimension`], [`GaussError::NotSymmetric`],
    /// [`GaussError::NotPositiveDefinite`], [`GaussError::NonFinite`].
    pub fn new(mean: DVector<f64>, cov: DMatrix<f64>) -> Result<Self, GaussError> {
        if mean.is_empty() {
            return Err(GaussError::Empty("mean"));
        }
        if cov.nrows() != mean.len() || cov.ncols() != mean.len() {
            return Err(GaussError::Dimension {
                expected: mean.len(),
                found: cov.nrows().max(cov.ncols()),
            });
        }
        if mean.iter().any(|x| !x.is_finite()) {
            return Err(GaussError::NonFinite);
        }
        let chol = cholesky(&cov)?;
        let log_det: f64 = 2.0 * chol.diagonal().iter().map(|d| d.ln()).sum::<f64>();
        let log_norm = -0.5 * (mean.len() as f64 * LN_2PI + log_det);
        if !log_norm.is_finite() {
            return Err(GaussError::NotPositiveDefinite);
        }
        let rows = packed_lower_rows(mean.len(), |i, k| chol[(i, k)]);
        Ok(Gaussian {
            mean,
            cov,
            chol,
            rows,
            log_norm,
        })
    }

    /// `N(mean, cov)` from slices: `cov` row-major, `n x n`.
    pub fn from_slices(mean: &[f64], cov: &[f64]) -> Result<Self, GaussError> {
        let n = mean.len();
        if cov.len() != n * n {
            return Err(GaussError::Dimension {
                expected: n * n,
                found: cov.len(),
            });
        }
        Self::new(
            DVector::from_column_slice(mean),
            DMatrix::from_row_slice(n, n, cov),
        )
    }

    /// Dimension of the space.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// The mean.
    pub fn mean(&self) -> &DVector<f64> {
        &self.mean
    }

    /// The covariance, exactly as given.
    pub fn cov(&self) -> &DMatrix<f64> {
        &self.cov
    }

    /// The lower Cholesky factor `L` of the covariance, `cov = L L'`.
    pub fn cholesky_factor(&self) -> &DMatrix<f64> {
        &self.chol
    }

    /// `-(n ln 2pi + ln det cov) / 2`, the log of the density's normaliser.
    pub fn log_normalizer(&self) -> f64 {
        self.log_norm
    }

    /// `(x - mean)' cov^-1 (x - mean)`, by forward substitution on `L`; no
    /// allocation for dimensions up to 16. `x` must have [`Self::dim`] entries
    /// (checked in debug builds; [`Self::log_pdf`] checks always).
    pub fn mahalanobis_sq_unchecked(&self, x: &[f64]) -> f64 {
        debug_assert_eq!(x.len(), self.dim());
        whitened_norm_sq(x, self.mean.as_slice(), self.dim(), &self.rows)
    }

    /// `ln N(x | mean, cov)`.
    ///
    /// # Errors
    /// [`GaussError::Dimension`] when `x` has the wrong length.
    pub fn log_pdf(&self, x: &[f64]) -> Result<f64, GaussError> {
        if x.len() != self.dim() {
            return Err(GaussError::Dimension {
                expected: self.dim(),
                found: x.len(),
            });
        }
        Ok(self.log_pdf_unchecked(x))
    }

    /// `ln N(x | mean, cov)` for an `x` of the right length (checked in debug
    /// builds only): the hot-loop form of [`Self::log_pdf`].
    pub fn log_pdf_unchecked(&self, x: &[f64]) -> f64 {
        self.log_norm - 0.5 * self.mahalanobis_sq_unchecked(x)
    }

    /// The precision matrix `cov^-1`, from the Cholesky factor.
    pub fn precision(&self) -> DMatrix<f64> {
        let n = self.dim();
        let l = &self.chol;
        let mut inv = DMatrix::identity(n, n);
        // L^-1 by forward substitution, column by column.
        for c in 0..n {
            for i in 0..n {
                let mut s = if i == c { 1.0 } else { 0.0 };
                for k in 0..i {
                    s -= l[(i, k)] * inv[(k, c)];
                }
                inv[(i, c)] = s / l[(i, i)];
            }
        }
        inv.transpose() * inv
    }

    /// The marginal over the components `idx` (in that order).
    ///
    /// # Errors
    /// [`GaussError::Dimension`] for an index out of range, [`GaussError::Empty`]
    /// for no index.
    pub fn marginal(&self, idx: &[usize]) -> Result<Gaussian, GaussError> {
        if let Some(&bad) = idx.iter().find(|&&i| i >= self.dim()) {
            return Err(GaussError::Dimension {
                expected: self.dim(),
                found: bad + 1,
            });
        }
        let mean = DVector::from_iterator(idx.len(), idx.iter().map(|&i| self.mean[i]));
        let cov = DMatrix::from_fn(idx.len(), idx.len(), |r, c| self.cov[(idx[r], idx[c])]);
        Gaussian::new(mean, cov)
    }

    /// The conditional of the last `dim - u.len()` components given that the
    /// first `u.len()` equal `u`:
    /// `mu_y + S_yu S_uu^-1 (u - mu_u)`, `S_yy - S_yu S_uu^-1 S_uy` (eq. 7-8).
    ///
    /// # Errors
    /// [`GaussError::Dimension`] when `u` leaves no output component.
    pub fn condition_on_leading(&self, u: &[f64]) -> Result<Gaussian, GaussError> {
        let m = u.len();
        let n = self.dim();
        if m == 0 || m >= n {
            return Err(GaussError::Dimension {
                expected: n - 1,
                found: m,
            });
        }
        let s_uu = self.cov.view((0, 0), (m, m)).into_owned();
        let s_yu = self.cov.view((m, 0), (n - m, m)).into_owned();
        let s_yy = self.cov.view((m, m), (n - m, n - m)).into_owned();
        let chol = nalgebra::Cholesky::new(s_uu).ok_or(GaussError::NotPositiveDefinite)?;
        let diff = DVector::from_iterator(m, (0..m).map(|i| u[i] - self.mean[i]));
        let gain_t = chol.solve(&s_yu.transpose()); // S_uu^-1 S_uy
        let mean = self.mean.rows(m, n - m).into_owned() + gain_t.transpose() * diff;
        let cov = s_yy - s_yu * &gain_t;
        let cov = (&cov + cov.transpose()) * 0.5;
        Gaussian::new(mean, cov)
    }

    /// One sample, `mean + L z` with `z` standard normal.
    pub fn sample(&self, rng: &mut Rng) -> DVector<f64> {
        let z = DVector::from_fn(self.dim(), |_, _| rng.normal());
        &self.mean + &self.chol * z
    }
}

/// Weighted sufficient statistics of a Gaussian (West's weighted Welford
/// update): observe, merge, then solve for the regularised maximum a
/// posteriori Gaussian. The M-step of every EM in the workspace.
#[derive(Debug, Clone, PartialEq)]
pub struct SuffStats {
    weight: f64,
    mean: DVector<f64>,
    /// Sum of `w (x - mean)(x - mean)'` about the running mean.
    scatter: DMatrix<f64>,
}

/// [`SuffStats::observe`]'s update in any dimension: `delta = x - mean`,
/// `mean += ratio delta`, `scatter += (c delta) delta'` column by column.
fn observe_any(mean: &mut [f64], scatter: &mut [f64], x: &[f64], ratio: f64, c: f64) {
    let n = mean.len();
    let mut scratch = Scratch::new();
    let (delta, c_delta) = scratch.get(2 * n).split_at_mut(n);
    for ((d, cd), (m, xi)) in delta
        .iter_mut()
        .zip(c_delta.iter_mut())
        .zip(mean.iter_mut().zip(x))
    {
        *d = xi - *m;
        *m += ratio * *d;
        *cd = c * *d;
    }
    // Column j of the (column-major) scatter gains (c delta) delta_j.
    for (col, dj) in scatter.chunks_exact_mut(n).zip(&*delta) {
        col.iter_mut()
            .zip(&*c_delta)
            .for_each(|(s, cd)| *s += cd * dj);
    }
}

/// [`SuffStats::observe`]'s update in dimension `N` (fixed, so that the
/// loops unroll): the same operations in the same order as the general
/// loop, hence the same bits.
#[inline(always)]
fn observe_fixed<const N: usize>(
    mean: &mut [f64],
    scatter: &mut [f64],
    x: &[f64],
    ratio: f64,
    c: f64,
) {
    let (mean, x): (&mut [f64; N], &[f64; N]) = match (mean.try_into(), x.try_into()) {
        (Ok(m), Ok(x)) => (m, x),
        _ => return observe_any(mean, scatter, x, ratio, c),
    };
    let mut delta = [0.0; N];
    let mut c_delta = [0.0; N];
    for i in 0..N {
        delta[i] = x[i] - mean[i];
        mean[i] += ratio * delta[i];
        c_delta[i] = c * delta[i];
    }
    for (col, dj) in scatter.chunks_exact_mut(N).zip(&delta) {
        for (s, cd) in col.iter_mut().zip(&c_delta) {
            *s += cd * dj;
        }
    }
}

impl SuffStats {
    /// Empty statistics in dimension `dim`.
    pub fn new(dim: usize) -> Self {
        SuffStats {
            weight: 0.0,
            mean: DVector::zeros(dim),
            scatter: DMatrix::zeros(dim, dim),
        }
    }

    /// Dimension.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Total weight observed.
    pub fn weight(&self) -> f64 {
        self.weight
    }

    /// The weighted mean (zeros while nothing was observed).
    pub fn mean(&self) -> &DVector<f64> {
        &self.mean
    }

    /// The weighted scatter about the mean, `sum w (x - m)(x - m)'`.
    pub fn scatter(&self) -> &DMatrix<f64> {
        &self.scatter
    }

    /// Adds `x` with weight `w >= 0` (non-positive or non-finite weights are
    /// ignored). `x` must have [`Self::dim`] entries (checked in debug builds).
    pub fn observe(&mut self, x: &[f64], w: f64) {
        debug_assert_eq!(x.len(), self.dim());
        if !(w > 0.0 && w.is_finite()) {
            return;
        }
        let new_weight = self.weight + w;
        let n = self.dim();
        let ratio = w / new_weight;
        // delta = x - old mean; mean += ratio delta; scatter += w (1 - ratio) delta delta'.
        let c = w * (1.0 - ratio);
        let (mean, scatter) = (self.mean.as_mut_slice(), self.scatter.as_mut_slice());
        self.weight = new_weight;
        match n {
            1 => observe_fixed::<1>(mean, scatter, x, ratio, c),
            2 => observe_fixed::<2>(mean, scatter, x, ratio, c),
            3 => observe_fixed::<3>(mean, scatter, x, ratio, c),
            4 => observe_fixed::<4>(mean, scatter, x, ratio, c),
            5 => observe_fixed::<5>(mean, scatter, x, ratio, c),
            6 => observe_fixed::<6>(mean, scatter, x, ratio, c),
            7 => observe_fixed::<7>(mean, scatter, x, ratio, c),
            8 => observe_fixed::<8>(mean, scatter, x, ratio, c),
            _ => observe_any(mean, scatter, x, ratio, c),
        }
    }

    /// Merges another accumulator of the same dimension (Chan et al.).
    pub fn merge(&mut self, other: &SuffStats) {
        if other.weight <= 0.0 {
            return;
        }
        if self.weight <= 0.0 {
            *self = other.clone();
            return;
        }
        let total = self.weight + other.weight;
        let delta = &other.mean - &self.mean;
        let c = self.weight * other.weight / total;
        self.scatter += &other.scatter + &delta * delta.transpose() * c;
        self.mean += &delta * (other.weight / total);
        self.weight = total;
    }

    /// The Gaussian these statistics support, regularised by a prior scatter
    /// `psi` (symmetric positive semi-definite): covariance
    /// `(scatter + psi) / weight`, the maximum a posteriori estimate under the
    /// prior `exp(-tr(psi S^-1) / 2)`; with `psi = 0`, the maximum-likelihood
    /// covariance.
    ///
    /// # Errors
    /// [`GaussError::Empty`] when nothing was observed,
    /// [`GaussError::NotPositiveDefinite`] when the result is singular.
    pub fn to_gaussian(&self, psi: &DMatrix<f64>) -> Result<Gaussian, GaussError> {
        if self.weight <= 0.0 {
            return Err(GaussError::Empty("statistics"));
        }
        if psi.nrows() != self.dim() || psi.ncols() != self.dim() {
            return Err(GaussError::Dimension {
                expected: self.dim(),
                found: psi.nrows(),
            });
        }
        let cov = (&self.scatter + psi) / self.weight;
        let cov = (&cov + cov.transpose()) * 0.5;
        Gaussian::new(self.mean.clone(), cov)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::proptest::{dvector, spd};
    use proptest::collection::vec;
    use proptest::prelude::*;

    /// A dimension in `dims`, an SPD covariance (`A A' + 0.1 I`) and two
    /// vectors of that dimension.
    fn cov_and_two_vectors(
        dims: std::ops::Range<usize>,
    ) -> impl Strategy<Value = (DMatrix<f64>, DVector<f64>, DVector<f64>)> {
        dims.prop_flat_map(|n| (spd(n, 0.1), dvector(n, -3.0..3.0), dvector(n, -3.0..3.0)))
    }

    #[test]
    fn log_pdf_matches_closed_form_1d() {
        let g = Gaussian::from_slices(&[1.0], &[4.0]).unwrap();
        let x = 2.5;
        let expected =
            -0.5 * ((2.0 * std::f64::consts::PI * 4.0).ln() + (x - 1.0f64).powi(2) / 4.0);
        assert!((g.log_pdf(&[x]).unwrap() - expected).abs() < 1e-14);
    }

    #[test]
    fn bad_covariances_are_errors() {
        let m = DVector::from_vec(vec![0.0, 0.0]);
        let not_sym = DMatrix::from_row_slice(2, 2, &[1.0, 0.5, 0.4, 1.0]);
        assert_eq!(
            Gaussian::new(m.clone(), not_sym),
            Err(GaussError::NotSymmetric)
        );
        let indef = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert_eq!(
            Gaussian::new(m.clone(), indef),
            Err(GaussError::NotPositiveDefinite)
        );
        let nan = DMatrix::from_row_slice(2, 2, &[f64::NAN, 0.0, 0.0, 1.0]);
        assert_eq!(Gaussian::new(m.clone(), nan), Err(GaussError::NonFinite));
        let wrong = DMatrix::identity(3, 3);
        assert!(matches!(
            Gaussian::new(m, wrong),
            Err(GaussError::Dimension { .. })
        ));
        assert!(Gaussian::from_slices(&[], &[]).is_err());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// The unrolled updates of dimensions 1-8 give the general loop's
        /// bits.
        #[test]
        fn fixed_size_observe_is_the_general_update(
            xs in vec(vec(-1e3f64..1e3, 8), 1..12),
            ws in vec(1e-6f64..10.0, 12),
            n in 1usize..=8,
        ) {
            let mut fixed = SuffStats::new(n);
            let (mut mean, mut scatter, mut weight) = (vec![0.0; n], vec![0.0; n * n], 0.0);
            for (x, &w) in xs.iter().zip(&ws) {
                fixed.observe(&x[..n], w);
                let new_weight = weight + w;
                let ratio = w / new_weight;
                observe_any(&mut mean, &mut scatter, &x[..n], ratio, w * (1.0 - ratio));
                weight = new_weight;
            }
            prop_assert_eq!(fixed.mean.as_slice(), &mean[..]);
            prop_assert_eq!(fixed.scatter.as_slice(), &scatter[..]);
        }

        #[test]
        fn log_pdf_agrees_with_dense_inverse((cov, mean, x) in cov_and_two_vectors(1..6)) {
            let n = cov.nrows();
            let g = Gaussian::new(mean.clone(), cov.clone()).unwrap();
            let inv = cov.clone().try_inverse().unwrap();
            let d = &x - &mean;
            let quad = (d.transpose() * inv * &d)[(0, 0)];
            let expected = -0.5 * (n as f64 * LN_2PI + cov.determinant().ln() + quad);
            let got = g.log_pdf(x.as_slice()).unwrap();
            prop_assert!((got - expected).abs() <= 1e-9 * expected.abs().max(1.0));
            let p = g.precision();
            prop_assert!((p - cov.try_inverse().unwrap()).abs().max() < 1e-7);
        }

        #[test]
        fn conditioning_agrees_with_block_formula(
            ((cov, mean, u), m) in cov_and_two_vectors(2..6).prop_flat_map(|c| {
                let n = c.0.nrows();
                (Just(c), 1..n)
            }),
        ) {
            let n = cov.nrows();
            let g = Gaussian::new(mean.clone(), cov.clone()).unwrap();
            let c = g.condition_on_leading(&u.as_slice()[..m]).unwrap();
            // Conditional precision is the trailing block of the joint precision.
            let p = cov.clone().try_inverse().unwrap();
            let pyy = p.view((m, m), (n - m, n - m)).into_owned();
            let cinv = c.cov().clone().try_inverse().unwrap();
            prop_assert!((cinv - pyy).abs().max() < 1e-6 * p.abs().max());
            prop_assert_eq!(c.dim(), n - m);
        }

        #[test]
        fn welford_merge_equals_one_pass(
            (xs, ws) in (1usize..4, 2usize..40).prop_flat_map(|(n, k)| {
                (vec(vec(1.0f64..19.0, n), k), vec(0.0f64..1.0, k))
            }),
        ) {
            let n = xs[0].len();
            let mut all = SuffStats::new(n);
            let mut a = SuffStats::new(n);
            let mut b = SuffStats::new(n);
            for (i, (x, &w)) in xs.iter().zip(&ws).enumerate() {
                all.observe(x, w);
                if i % 2 == 0 { a.observe(x, w) } else { b.observe(x, w) }
            }
            a.merge(&b);
            prop_assert!((a.mean() - all.mean()).abs().max() < 1e-10);
            prop_assert!((a.scatter() - all.scatter()).abs().max() < 1e-8);
            // Direct two-pass weighted scatter.
            let wsum: f64 = ws.iter().sum();
            let mean: Vec<f64> = (0..n).map(|d| xs.iter().zip(&ws).map(|(x, w)| w * x[d]).sum::<f64>() / wsum).collect();
            for i in 0..n { for j in 0..n {
                let s: f64 = xs.iter().zip(&ws).map(|(x, w)| w * (x[i] - mean[i]) * (x[j] - mean[j])).sum();
                prop_assert!((all.scatter()[(i, j)] - s).abs() < 1e-8 * s.abs().max(1.0));
            }}
        }
    }
}
