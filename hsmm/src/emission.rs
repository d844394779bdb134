//! State emissions `N_{s,i}` of eq. (2): the one trait every emission
//! implements, and its Gaussian full-covariance form (SPEC section 1).
use gauss::{GaussError, Gaussian, SuffStats};
use nalgebra::DMatrix;

/// An emission distribution of one state.
pub trait Emission: Clone + std::fmt::Debug {
    /// Dimension `E` of an observation.
    fn dim(&self) -> usize;

    /// `ln p(x | state)` for an `x` of [`Self::dim`] values (callers check
    /// the length once per step).
    fn log_likelihood(&self, x: &[f64]) -> f64;

    /// The emission fitted to weighted samples (the M-step of EM): `psi` is a
    /// `dim x dim` prior scatter that keeps a state seen in few samples
    /// valid (the MAP estimate of [`SuffStats::to_gaussian`]).
    ///
    /// # Errors
    /// Ragged samples, weights not matching the samples, no positive weight,
    /// or a singular result.
    fn fit_weighted<S: AsRef<[f64]>>(
        samples: &[S],
        weights: &[f64],
        psi: &DMatrix<f64>,
    ) -> Result<Self, GaussError>;
}

impl Emission for Gaussian {
    fn dim(&self) -> usize {
        Gaussian::dim(self)
    }

    fn log_likelihood(&self, x: &[f64]) -> f64 {
        self.log_pdf_unchecked(x)
    }

    /// Covariance `(scatter + psi) / weight` (MAP, [`SuffStats::to_gaussian`]).
    fn fit_weighted<S: AsRef<[f64]>>(
        samples: &[S],
        weights: &[f64],
        psi: &DMatrix<f64>,
    ) -> Result<Self, GaussError> {
        if samples.len() != weights.len() {
            return Err(GaussError::Dimension {
                expected: samples.len(),
                found: weights.len(),
            });
        }
        let dim = psi.nrows();
        let mut stats = SuffStats::new(dim);
        for (x, &w) in samples.iter().zip(weights) {
            let x = x.as_ref();
            if x.len() != dim {
                return Err(GaussError::Dimension {
                    expected: dim,
                    found: x.len(),
                });
            }
            if x.iter().any(|v| !v.is_finite()) {
                return Err(GaussError::NonFinite);
            }
            stats.observe(x, w);
        }
        stats.to_gaussian(psi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weighted_fit_matches_the_weighted_moments() {
        let xs = [[0.0, 1.0], [2.0, 1.0], [4.0, 4.0]];
        let w = [1.0, 1.0, 2.0];
        let psi = DMatrix::zeros(2, 2);
        let g = Gaussian::fit_weighted(&xs, &w, &psi).unwrap();
        // Weighted mean (0 + 2 + 8) / 4 = 2.5, (1 + 1 + 8) / 4 = 2.5.
        assert!((g.mean()[0] - 2.5).abs() < 1e-12 && (g.mean()[1] - 2.5).abs() < 1e-12);
        let var0 = (2.5f64.powi(2) + 0.5f64.powi(2) + 2.0 * 1.5f64.powi(2)) / 4.0;
        assert!((g.cov()[(0, 0)] - var0).abs() < 1e-12);
        assert_eq!(
            Emission::log_likelihood(&g, &[1.0, 2.0]),
            g.log_pdf(&[1.0, 2.0]).unwrap()
        );
        assert!(Gaussian::fit_weighted(&xs, &w[..2], &psi).is_err());
        assert!(Gaussian::fit_weighted(&xs, &[0.0; 3], &psi).is_err());
        // One sample: only the regulariser makes it valid.
        let psi = DMatrix::identity(2, 2) * 0.1;
        let one = Gaussian::fit_weighted(&xs[..1], &[1.0], &psi).unwrap();
        assert!((one.cov()[(1, 1)] - 0.1).abs() < 1e-12);
    }
}
