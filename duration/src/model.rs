//! The duration-model trait and the closed set of models a model file holds.

use crate::distribution::{DurationDistribution, LogDuration};
use crate::gmm::GmmDuration;
use crate::lognormal::Lognormal;
use crate::{DurationError, LearnedRange};

/// A state's duration model: conditioned on the input `u_t`, a distribution
/// over the number of steps spent in the state.
pub trait DurationModel {
    /// The conditioned distribution.
    type Distribution: DurationDistribution;

    /// Number of input values the model reads (0: it ignores the input).
    fn input_dim(&self) -> usize;

    /// The duration distribution given the input `u` (its first
    /// [`Self::input_dim`] values are read; a model with input dimension 0
    /// accepts any `u`).
    ///
    /// # Errors
    /// When `u` is shorter than [`Self::input_dim`] or not finite, or the
    /// conditioned distribution is out of range (e.g. `dmax` too large).
    fn condition(&self, u: &[f64]) -> Result<Self::Distribution, DurationError>;
}

/// The duration models of conventions section 2: `lognormal` or `gmm`.
#[derive(Debug, Clone, PartialEq)]
pub enum DurationKind {
    /// Fixed `N(log d | mu, var)`.
    Lognormal(Lognormal),
    /// A GMM over `[u, log d]` conditioned on `u` (eq. 5-9).
    Gmm(GmmDuration),
}

impl DurationKind {
    /// The range of the training visits, if the model records it.
    pub fn learned_range(&self) -> Option<&LearnedRange> {
        match self {
            DurationKind::Lognormal(m) => m.learned_range(),
            DurationKind::Gmm(m) => m.learned_range(),
        }
    }
}

impl From<Lognormal> for DurationKind {
    fn from(m: Lognormal) -> Self {
        DurationKind::Lognormal(m)
    }
}

impl From<GmmDuration> for DurationKind {
    fn from(m: GmmDuration) -> Self {
        DurationKind::Gmm(m)
    }
}

impl DurationModel for DurationKind {
    type Distribution = LogDuration;

    fn input_dim(&self) -> usize {
        match self {
            DurationKind::Lognormal(m) => m.input_dim(),
            DurationKind::Gmm(m) => m.input_dim(),
        }
    }

    fn condition(&self, u: &[f64]) -> Result<LogDuration, DurationError> {
        match self {
            DurationKind::Lognormal(m) => m.condition(u),
            DurationKind::Gmm(m) => m.condition(u),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gauss::proptest::{normal, normals};
    use gauss::{EmOptions, Gaussian, Gmm};
    use proptest::collection::vec;
    use proptest::prelude::*;

    #[test]
    fn lognormal_ignores_input_and_gmm_checks_it() {
        let ln: DurationKind = Lognormal::new(2.0, 0.1).unwrap().into();
        assert_eq!(ln.input_dim(), 0);
        assert_eq!(
            ln.condition(&[]).unwrap(),
            ln.condition(&[1.0, 2.0]).unwrap()
        );
        let joint = Gaussian::from_slices(
            &[1.0, 2.0, 3.0],
            &[1.0, 0.2, 0.1, 0.2, 1.0, 0.3, 0.1, 0.3, 0.5],
        )
        .unwrap();
        let g: DurationKind = GmmDuration::new(Gmm::new(vec![1.0], vec![joint]).unwrap())
            .unwrap()
            .into();
        assert_eq!(g.input_dim(), 2);
        assert_eq!(
            g.condition(&[1.0]),
            Err(DurationError::InputDimension {
                expected: 2,
                found: 1
            })
        );
        assert_eq!(
            g.condition(&[1.0, f64::NAN]),
            Err(DurationError::NonFiniteInput)
        );
        assert!(g.condition(&[1.0, 2.0]).is_ok());
    }

    #[test]
    fn one_dimensional_gmm_is_refused() {
        let g = Gaussian::from_slices(&[1.0], &[1.0]).unwrap();
        assert!(GmmDuration::new(Gmm::new(vec![1.0], vec![g]).unwrap()).is_err());
    }

    #[test]
    fn fits_refuse_too_little_data() {
        assert!(Lognormal::fit(&[], &EmOptions::default()).is_err());
        let one = [[1.0, 2.0]];
        assert!(GmmDuration::fit(&one, &EmOptions::with_components(2)).is_err());
        let no_input = [[2.0], [2.1]];
        assert!(GmmDuration::fit(&no_input, &EmOptions::default()).is_err());
        // A single visit still gives a valid lognormal.
        let single = Lognormal::fit(&[2.3], &EmOptions::default()).unwrap();
        assert!((single.mu() - 2.3).abs() < 1e-12 && single.var() > 0.0);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(32))]
        #[test]
        fn lognormal_fit_recovers_parameters(z in normals(4000), mu in 0.5f64..5.0, sd in 0.05f64..0.5) {
            let xs: Vec<f64> = z.iter().map(|z| mu + sd * z).collect();
            let m = Lognormal::fit(&xs, &EmOptions::default()).unwrap();
            prop_assert!((m.mu() - mu).abs() < 5.0 * sd / 4000f64.sqrt());
            prop_assert!((m.var().sqrt() / sd - 1.0).abs() < 0.06);
        }

        /// With the variance's terms kept (one component), conditioning
        /// gives the bits of `LogDuration::new` on the regression's moments.
        #[test]
        fn kept_variance_terms_give_the_same_distribution(
            g in crate::proptest::gmm_duration(2, 1..=2, 0.5..4.0),
            u in vec(-3.0f64..3.0, 2),
        ) {
            let d = g.condition(&u).unwrap();
            let gmr = gauss::Gmr::new(g.gmm(), 2).unwrap();
            let (mu, var) = gmr.condition_scalar(&u).unwrap();
            let expected = LogDuration::new(mu, var).unwrap();
            prop_assert_eq!(d, expected);
            prop_assert_eq!(d.mu().to_bits(), expected.mu().to_bits());
            prop_assert_eq!(d.var().to_bits(), expected.var().to_bits());
            for k in 1..=d.dmax().min(50) {
                prop_assert_eq!(d.log_weight(k).to_bits(), expected.log_weight(k).to_bits());
            }
        }

        #[test]
        fn gmm_fit_recovers_a_linear_dependence(
            draws in vec((0.0f64..10.0, normal()), 300),
            slope in 0.02f64..0.2,
        ) {
            let samples: Vec<[f64; 2]> = draws.iter().map(|&(u, z)| [u, 2.0 + slope * u + 0.02 * z]).collect();
            let m = GmmDuration::fit(&samples, &EmOptions::with_components(1)).unwrap();
            let lo = m.condition(&[2.0]).unwrap().mu();
            let hi = m.condition(&[8.0]).unwrap().mu();
            prop_assert!(((hi - lo) / 6.0 - slope).abs() < 0.01, "{} vs {}", (hi - lo) / 6.0, slope);
        }
    }
}
