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

    /// The emissions of all the states of a model packed so that one pass
    /// evaluates them together ([`PackedGaussians::log_likelihoods`], the
    /// same bits as [`Self::log_likelihood`] state by state), or `None`
    /// (the default): then each state is evaluated on its own.
    fn pack(states: &[Self]) -> Option<PackedGaussians> {
        let _ = states;
        None
    }
}

/// Gaussian emissions of several states, laid out for evaluating them
/// together: states in blocks of four, and within a block each
/// number of the whitening by the Cholesky factor `L` (conventions
/// section 1) stored for the block's states side by side, so that the
/// forward substitution `L z = x - mu` runs on all of them at once. The
/// operations are those of [`Gaussian::log_pdf_unchecked`] in the same
/// order (no fused multiply-add): the same bits.
#[derive(Debug, Clone, PartialEq)]
pub struct PackedGaussians {
    dim: usize,
    states: usize,
    /// Per block: `mu_i` at `[i][lane]` (`dim x LANES`).
    mean: Vec<f64>,
    /// Per block: the rows of `L`'s lower triangle, entry `(i, k)` at
    /// `[i (i + 1) / 2 + k][lane]`.
    tri: Vec<f64>,
    /// Per block: `ln` of the normalising constant at `[lane]`.
    log_norm: Vec<f64>,
}

/// States evaluated side by side (one AVX2 register of `f64`).
pub(crate) const LANES: usize = 4;
/// Largest observation dimension packed (its scratch is on the stack).
pub const MAX_PACKED_DIM: usize = 32;

impl PackedGaussians {
    /// The states' Gaussians packed, or `None` when there are none, their
    /// dimensions differ or exceed [`MAX_PACKED_DIM`].
    pub fn new(states: &[Gaussian]) -> Option<Self> {
        let dim = states.first()?.dim();
        if dim > MAX_PACKED_DIM || states.iter().any(|g| g.dim() != dim) {
            return None;
        }
        let tri_len = dim * (dim + 1) / 2;
        let blocks = states.len().div_ceil(LANES);
        let mut p = PackedGaussians {
            dim,
            states: states.len(),
            mean: vec![0.0; blocks * dim * LANES],
            // Padding lanes whiten by the identity: finite, never read.
            tri: vec![1.0; blocks * tri_len * LANES],
            log_norm: vec![0.0; blocks * LANES],
        };
        for (s, g) in states.iter().enumerate() {
            let (b, lane) = (s / LANES, s % LANES);
            let (l, mu) = (g.cholesky_factor(), g.mean());
            let mut at = 0;
            for i in 0..dim {
                p.mean[(b * dim + i) * LANES + lane] = mu[i];
                for k in 0..=i {
                    p.tri[(b * tri_len + at) * LANES + lane] = l[(i, k)];
                    at += 1;
                }
            }
            p.log_norm[b * LANES + lane] = g.log_normalizer();
        }
        Some(p)
    }

    /// Number of states.
    pub fn num_states(&self) -> usize {
        self.states
    }

    /// `out[i] = ln N(x | mu_i, Sigma_i)` for every state (`x`: `dim`
    /// values, `out`: one per state; callers check the lengths).
    pub fn log_likelihoods(&self, x: &[f64], out: &mut [f64]) {
        let packed = crate::simd::Packed {
            dim: self.dim,
            mean: &self.mean,
            tri: &self.tri,
            log_norm: &self.log_norm,
        };
        crate::simd::packed_log_pdf(&packed, x, &mut out[..self.states]);
    }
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
/// EM, the initial segmentation of `fit`; the fit shares states among
/// threads, hence `Send + Sync`).
pub trait FitEmission: Emission + Send + Sync + Sized {
    /// What [`Self::solve`] needs of the samples.
    type Stats: SuffStat;
    /// What keeps a state seen in few samples valid (for the Gaussian: a
    /// prior scatter matrix).
    type Prior: Clone + std::fmt::Debug + Sync;

    /// Empty statistics for observations of `dim` values.
    fn stats(dim: usize) -> Self::Stats;

    /// The prior of every state of a `states`-state model trained on
    /// `samples` (all the observations, `dim` values each), of strength
    /// `regularization` relative to the data (a state holding its share of
    /// the samples gets that fraction of the data's spread). An observation
    /// is `frames` blocks of `dim / frames` values, one observation seen
    /// from each task frame (1 without frames; [`crate::TpGaussian`]).
    fn data_prior(
        samples: &[&[f64]],
        dim: usize,
        frames: usize,
        regularization: f64,
        states: usize,
    ) -> Self::Prior;

    /// The emission of the statistics under the prior.
    ///
    /// # Errors
    /// Statistics that determine no valid emission (no weight, singular).
    fn solve(stats: &Self::Stats, prior: &Self::Prior) -> Result<Self, HsmmError>;

    /// Free parameters of one state's emission (for the BIC of `fit
    /// --states auto`).
    fn parameters(&self) -> usize;

    /// `ln` of the prior's density at this emission, up to a constant (the
    /// MAP part of the semi-Markov EM's objective, for a [`Self::solve`]
    /// that maximises the likelihood plus it). The default, 0, is no prior.
    fn log_prior(&self, _prior: &Self::Prior) -> f64 {
        0.0
    }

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

    fn pack(states: &[Self]) -> Option<PackedGaussians> {
        PackedGaussians::new(states)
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
    /// samples (over the whole observation, whatever its frames).
    fn data_prior(
        samples: &[&[f64]],
        dim: usize,
        _frames: usize,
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

    /// The mean and the covariance's upper triangle.
    fn parameters(&self) -> usize {
        let e = self.dim();
        e + e * (e + 1) / 2
    }

    /// `-1/2 tr(psi Sigma^-1)`: the prior under which [`Self::solve`] is
    /// the MAP estimate.
    fn log_prior(&self, psi: &DMatrix<f64>) -> f64 {
        -0.5 * (psi * self.precision()).trace()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Packed, all states at once: the bits of each state's own density.
        #[test]
        fn packed_states_give_each_states_bits(
            k in 1usize..11,
            dim in 1usize..9,
            seed in proptest::collection::vec(-3.0f64..3.0, 200),
        ) {
            let at = |i: usize| seed[i % seed.len()];
            let states: Vec<Gaussian> = (0..k)
                .map(|s| {
                    let mean: Vec<f64> = (0..dim).map(|i| at(s * 7 + i)).collect();
                    // A A' + 0.1 I, A from the seed.
                    let a = DMatrix::from_fn(dim, dim, |r, c| at(s * 13 + r * dim + c));
                    let cov = &a * a.transpose() + DMatrix::identity(dim, dim) * 0.1;
                    Gaussian::new(DVector::from_vec(mean), cov).unwrap()
                })
                .collect();
            let packed = Gaussian::pack(&states).unwrap();
            prop_assert_eq!(packed.num_states(), k);
            let x: Vec<f64> = (0..dim).map(|i| 2.0 * at(i + 101)).collect();
            let mut out = vec![0.0; k];
            packed.log_likelihoods(&x, &mut out);
            for (o, g) in out.iter().zip(&states) {
                prop_assert_eq!(o.to_bits(), g.log_likelihood(&x).to_bits());
            }
        }
    }

    #[test]
    fn mixed_or_large_dimensions_are_not_packed() {
        let g = |n: usize| Gaussian::new(DVector::zeros(n), DMatrix::identity(n, n)).unwrap();
        assert!(Gaussian::pack(&[g(2), g(3)]).is_none());
        assert!(Gaussian::pack(&[g(MAX_PACKED_DIM + 1)]).is_none());
        assert!(Gaussian::pack(&[]).is_none());
        assert!(Gaussian::pack(&[g(MAX_PACKED_DIM)]).is_some());
    }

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
