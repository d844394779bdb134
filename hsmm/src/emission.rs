//! State emissions `N_{s,i}` of eq. (2): evaluation ([`Emission`]) and,
//! separately, estimation from weighted samples ([`FitEmission`], after the
//! observe / merge / solve pattern of sufficient statistics), with their
//! Gaussian full-covariance form (conventions section 1).
use crate::HsmmError;
use gauss::gmm::variance_scale;
use gauss::{GaussError, Gaussian, SuffStats};
use nalgebra::{DMatrix, DVector};

/// An emission distribution of one state: all the forward variable needs.
pub trait Emission: Clone + std::fmt::Debug {
    /// Dimension `E` of an observation.
    fn emission_dim(&self) -> usize;

    /// `ln p(x | state)` for an `x` of [`Self::emission_dim`] values (callers
    /// check the length once per step).
    fn log_likelihood(&self, x: &[f64]) -> f64;
}

/// Sufficient statistics of weighted samples: accumulated one sample at a
/// time, mergeable across sequences.
pub trait SuffStat: Clone {
    /// Adds sample `x` with weight `w >= 0`.
    fn observe(&mut self, x: &[f64], w: f64);
    /// Adds the samples another accumulator has seen.
    fn merge(&mut self, other: &Self);
}

impl SuffStat for SuffStats {
    fn observe(&mut self, x: &[f64], w: f64) {
        SuffStats::observe(self, x, w);
    }

    fn merge(&mut self, other: &Self) {
        SuffStats::merge(self, other);
    }
}

/// An emission that can be estimated from weighted samples (the M-step of
/// EM, the initial segmentation of `fit`).
pub trait FitEmission: Emission + Sized {
    /// What [`Self::solve`] needs of the samples.
    type Stats: SuffStat;
    /// What keeps a state seen in few samples valid (for the Gaussian: a
    /// prior scatter matrix).
    type Prior: Clone + std::fmt::Debug;

    /// Empty statistics for observations of `dim` values.
    fn stats(dim: usize) -> Self::Stats;

    /// The prior of every state of a `states`-state model trained on
    /// `samples` (all the observations, `dim` values each), of strength
    /// `regularization` relative to the data (a state holding its share of
    /// the samples gets that fraction of the data's spread).
    fn data_prior(
        samples: &[&[f64]],
        dim: usize,
        regularization: f64,
        states: usize,
    ) -> Self::Prior;

    /// The emission of the statistics under the prior.
    ///
    /// # Errors
    /// Statistics that determine no valid emission (no weight, singular).
    fn solve(stats: &Self::Stats, prior: &Self::Prior) -> Result<Self, HsmmError>;

    /// The emission fitted to `samples` with `weights`: checks the samples
    /// (lengths, finite), then observe and solve.
    ///
    /// # Errors
    /// Ragged samples, weights not matching the samples, non-finite values;
    /// those of [`Self::solve`].
    fn fit_weighted<S: AsRef<[f64]>>(
        samples: &[S],
        weights: &[f64],
        dim: usize,
        prior: &Self::Prior,
    ) -> Result<Self, HsmmError> {
        if samples.len() != weights.len() {
            return Err(GaussError::Dimension {
                expected: samples.len(),
                found: weights.len(),
            }
            .into());
        }
        let mut stats = Self::stats(dim);
        for (x, &w) in samples.iter().zip(weights) {
            let x = x.as_ref();
            if x.len() != dim {
                return Err(GaussError::Dimension {
                    expected: dim,
                    found: x.len(),
                }
                .into());
            }
            if x.iter().any(|v| !v.is_finite()) {
                return Err(GaussError::NonFinite.into());
            }
            stats.observe(x, w);
        }
        Self::solve(&stats, prior)
    }
}

impl Emission for Gaussian {
    fn emission_dim(&self) -> usize {
        self.dim()
    }

    fn log_likelihood(&self, x: &[f64]) -> f64 {
        self.log_pdf_unchecked(x)
    }
}

impl FitEmission for Gaussian {
    type Stats = SuffStats;
    /// `psi`, `dim x dim`.
    type Prior = DMatrix<f64>;

    fn stats(dim: usize) -> SuffStats {
        SuffStats::new(dim)
    }

    /// `psi = regularization * diag(variance of the data) * N / K` for `N`
    /// samples.
    fn data_prior(
        samples: &[&[f64]],
        dim: usize,
        regularization: f64,
        states: usize,
    ) -> DMatrix<f64> {
        let scale = variance_scale(samples, dim);
        let (n, k) = (samples.len() as f64, states as f64);
        DMatrix::from_diagonal(&DVector::from_iterator(
            dim,
            scale.iter().map(|v| regularization * v * n / k),
        ))
    }

    /// Covariance `(scatter + psi) / weight` (MAP, [`SuffStats::to_gaussian`]).
    fn solve(stats: &SuffStats, psi: &DMatrix<f64>) -> Result<Self, HsmmError> {
        Ok(stats.to_gaussian(psi)?)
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
        let g = Gaussian::fit_weighted(&xs, &w, 2, &psi).unwrap();
        // Weighted mean (0 + 2 + 8) / 4 = 2.5, (1 + 1 + 8) / 4 = 2.5.
        assert!((g.mean()[0] - 2.5).abs() < 1e-12 && (g.mean()[1] - 2.5).abs() < 1e-12);
        let var0 = (2.5f64.powi(2) + 0.5f64.powi(2) + 2.0 * 1.5f64.powi(2)) / 4.0;
        assert!((g.cov()[(0, 0)] - var0).abs() < 1e-12);
        assert_eq!(
            Emission::log_likelihood(&g, &[1.0, 2.0]),
            g.log_pdf(&[1.0, 2.0]).unwrap()
        );
        assert!(Gaussian::fit_weighted(&xs, &w[..2], 2, &psi).is_err());
        assert!(Gaussian::fit_weighted(&xs, &[0.0; 3], 2, &psi).is_err());
        // One sample: only the regulariser makes it valid.
        let psi = DMatrix::identity(2, 2) * 0.1;
        let one = Gaussian::fit_weighted(&xs[..1], &[1.0], 2, &psi).unwrap();
        assert!((one.cov()[(1, 1)] - 0.1).abs() < 1e-12);
        // Merged statistics solve to the same Gaussian as one pass.
        let mut a = Gaussian::stats(2);
        let mut b = Gaussian::stats(2);
        SuffStat::observe(&mut a, &xs[0], 1.0);
        SuffStat::observe(&mut b, &xs[1], 1.0);
        SuffStat::merge(&mut a, &b);
        let ab = Gaussian::solve(&a, &psi).unwrap();
        let both = Gaussian::fit_weighted(&xs[..2], &[1.0, 1.0], 2, &psi).unwrap();
        assert!((ab.cov() - both.cov()).amax() < 1e-12);
    }
}
