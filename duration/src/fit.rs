//! Estimating a state's duration model from its visits (Rozo et al. 2016,
//! section 4): the visits of the Viterbi segmentation, each as
//! `[u at the visit's last step, ln(visit length)]`.
use crate::distribution::DurationDistribution;
use crate::geometric::Geometric;
use crate::refit::{bounded_gmm, joint_em_step, log_prior_term, refit_gmm, refit_lognormal};
use crate::{
    DurationError, DurationKind, DurationModel, ExpectedVisits, GmmDuration, LearnedRange,
    Lognormal, RefitOptions,
};
use gauss::EmOptions;
use nalgebra::DMatrix;

/// Options of every state's duration fit.
#[derive(Debug, Clone, PartialEq)]
pub struct DurationFitOptions {
    /// EM of a mixture over `[u, log d]`: `K^D` components, regulariser
    /// relative to `variance_scale` (the variance of `[u, log d]` pooled over
    /// the visits of all states), seed.
    pub em: EmOptions,
    /// Least (conditional) variance of `log d`.
    pub var_floor: f64,
}

/// A duration model that can be estimated from the visits of its state:
/// from the visits of a segmentation (`fit`'s initialisation) and, in the
/// semi-Markov EM, from the expected visits of its E-step. (The fit shares
/// states among threads, hence `Send + Sync`; the recursion compares the
/// distributions of consecutive steps to reuse their weights.)
pub trait FitDuration:
    DurationModel<Distribution: PartialEq + Clone + Send + Sync> + Clone + Send + Sync + Sized
{
    /// The model of one state from its visits, each `input_dim` input values
    /// (at the visit's last step) then `ln(visit length)`.
    ///
    /// # Errors
    /// Too few visits for the model, or a degenerate fit.
    fn fit_visits(
        visits: &[Vec<f64>],
        input_dim: usize,
        options: &DurationFitOptions,
    ) -> Result<Self, DurationError>;

    /// The M-step of the semi-Markov EM: the model from `self` and the
    /// expected visits of the E-step. It should not lower the expected
    /// log-weight of the visits plus [`Self::log_prior`] (with
    /// `options.exact_only`, it must not; returning `self` unchanged
    /// qualifies).
    ///
    /// # Errors
    /// Visits that determine no model (no weight), or a degenerate fit.
    fn refit(&self, visits: &ExpectedVisits, options: &RefitOptions)
        -> Result<Self, DurationError>;

    /// Free parameters (for the BIC of `fit --states auto`).
    fn parameters(&self) -> usize;

    /// `ln` of the regulariser's prior density at this model, up to a
    /// constant, given the state's prior scatter over `[u, ln d]` (the MAP
    /// part of the EM's objective). The default, 0, is no prior.
    fn log_prior(&self, _scatter: &DMatrix<f64>) -> f64 {
        0.0
    }

    /// The model with its (conditional) variance of `ln d` moved into
    /// `[var_floor, var_max]`, for a model that has one (the default
    /// returns it as it is): how each start of the semi-Markov EM begins.
    ///
    /// # Errors
    /// A bounded model that is invalid.
    fn bounded(self, _var_floor: f64, _var_max: f64) -> Result<Self, DurationError> {
        Ok(self)
    }
}

impl FitDuration for Lognormal {
    /// Mean and variance of `ln d` ([`Lognormal::fit`]), the variance raised
    /// to the floor, and further until `dmax` (conventions section 2)
    /// reaches the longest visit, so that the visits fitted have a positive
    /// weight each (a start of the semi-Markov EM then admits the
    /// segmentation it came from, however long one demonstration is); and
    /// the visits' range of `ln d`. Any input is ignored.
    fn fit_visits(
        visits: &[Vec<f64>],
        input_dim: usize,
        options: &DurationFitOptions,
    ) -> Result<Self, DurationError> {
        let logs: Vec<f64> = visits.iter().map(|s| s[input_dim]).collect();
        let ln = Lognormal::fit(&logs, &options.em)?;
        let longest = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let ln = covering(ln.mu(), ln.var().max(options.var_floor), longest)?;
        let logs: Vec<Vec<f64>> = logs.into_iter().map(|x| vec![x]).collect();
        with_range(ln, &logs, 0, Lognormal::with_learned_range)
    }

    /// The maximum of the visits' expected log-weight plus the prior
    /// (see the crate's `refit` module); the learned range is dropped.
    fn refit(
        &self,
        visits: &ExpectedVisits,
        options: &RefitOptions,
    ) -> Result<Self, DurationError> {
        refit_lognormal(self, visits, options)
    }

    /// `mu` and `var`.
    fn parameters(&self) -> usize {
        2
    }

    /// `-psi / (2 var)`, `psi` the scatter's `ln d` entry.
    fn log_prior(&self, scatter: &DMatrix<f64>) -> f64 {
        let n = scatter.nrows();
        if n == 0 {
            return 0.0;
        }
        -0.5 * scatter[(n - 1, n - 1)] / self.var()
    }

    fn bounded(self, var_floor: f64, var_max: f64) -> Result<Self, DurationError> {
        Lognormal::new(
            self.mu(),
            self.var().clamp(var_floor, var_max.max(var_floor)),
        )
    }
}

/// `Lognormal(mu, var)` with `var` raised, if need be, until `dmax =
/// floor(exp(mu + 2 sd))` reaches `exp(longest)` (rounded: the visits'
/// `ln d` are logarithms of whole steps).
fn covering(mu: f64, var: f64, longest: f64) -> Result<Lognormal, DurationError> {
    let reach = |ln: &Lognormal| -> Result<bool, DurationError> {
        Ok(ln.condition(&[])?.dmax() as f64 >= longest.exp().round())
    };
    let ln = Lognormal::new(mu, var)?;
    if !longest.is_finite() || reach(&ln)? {
        return Ok(ln);
    }
    // 2 sd = longest - mu, then up by round-off until floor() agrees.
    let mut sd = 0.5 * (longest - mu);
    for _ in 0..8 {
        let wider = Lognormal::new(mu, (sd * sd).max(var))?;
        if reach(&wider)? {
            return Ok(wider);
        }
        sd *= 1.0 + 1e-12;
    }
    Lognormal::new(mu, (sd * sd).max(var))
}

impl FitDuration for GmmDuration {
    /// A GMM over `[u, log d]` by EM ([`GmmDuration::fit`]); where a
    /// component's conditional variance of `log d` given `u` is below the
    /// floor, its `log d` variance is raised by the difference. The model
    /// records the visits' [`LearnedRange`].
    fn fit_visits(
        visits: &[Vec<f64>],
        input_dim: usize,
        options: &DurationFitOptions,
    ) -> Result<Self, DurationError> {
        let g = GmmDuration::fit(visits, &options.em)?;
        let g = bounded_gmm(g.gmm(), options.var_floor, f64::INFINITY)?;
        with_range(g, visits, input_dim, GmmDuration::with_learned_range)
    }

    /// Weighted EM over the visits' `[u, ln d]`, each component's
    /// conditional variance of `ln d` within the bounds; under
    /// `exact_only` taken only as far as it raises the expected log-weight
    /// of the visits under the conditioned weights.
    fn refit(
        &self,
        visits: &ExpectedVisits,
        options: &RefitOptions,
    ) -> Result<Self, DurationError> {
        if options.exact_only {
            refit_gmm(self, visits, options)
        } else {
            joint_em_step(self.gmm(), visits, options)
        }
    }

    /// Per component a weight, a mean and a covariance over `[u, ln d]`,
    /// less one for the weights summing to 1.
    fn parameters(&self) -> usize {
        let n = self.gmm().dim();
        self.gmm().len() * (1 + n + n * (n + 1) / 2) - 1
    }

    /// `-1/2 sum_c tr(psi Sigma_c^-1)`.
    fn log_prior(&self, scatter: &DMatrix<f64>) -> f64 {
        self.gmm()
            .components()
            .iter()
            .map(|c| log_prior_term(scatter, c))
            .sum()
    }

    fn bounded(self, var_floor: f64, var_max: f64) -> Result<Self, DurationError> {
        bounded_gmm(self.gmm(), var_floor, var_max)
    }
}

/// `model` with the [`LearnedRange`] of `visits` when they have one.
fn with_range<M>(
    model: M,
    visits: &[Vec<f64>],
    input_dim: usize,
    set: impl FnOnce(M, LearnedRange) -> Result<M, DurationError>,
) -> Result<M, DurationError> {
    match LearnedRange::of_visits(visits, input_dim) {
        Some(range) => set(model, range),
        None => Ok(model),
    }
}

impl FitDuration for DurationKind {
    /// Lognormal without input, else GMM-conditioned (the ADHSMM).
    fn fit_visits(
        visits: &[Vec<f64>],
        input_dim: usize,
        options: &DurationFitOptions,
    ) -> Result<Self, DurationError> {
        if input_dim == 0 {
            Lognormal::fit_visits(visits, 0, options).map(DurationKind::from)
        } else {
            GmmDuration::fit_visits(visits, input_dim, options).map(DurationKind::from)
        }
    }

    fn refit(
        &self,
        visits: &ExpectedVisits,
        options: &RefitOptions,
    ) -> Result<Self, DurationError> {
        match self {
            DurationKind::Lognormal(m) => m.refit(visits, options).map(Self::from),
            DurationKind::Gmm(m) => m.refit(visits, options).map(Self::from),
        }
    }

    fn parameters(&self) -> usize {
        match self {
            DurationKind::Lognormal(m) => m.parameters(),
            DurationKind::Gmm(m) => m.parameters(),
        }
    }

    fn log_prior(&self, scatter: &DMatrix<f64>) -> f64 {
        match self {
            DurationKind::Lognormal(m) => m.log_prior(scatter),
            DurationKind::Gmm(m) => m.log_prior(scatter),
        }
    }

    fn bounded(self, var_floor: f64, var_max: f64) -> Result<Self, DurationError> {
        match self {
            DurationKind::Lognormal(m) => m.bounded(var_floor, var_max).map(Self::from),
            DurationKind::Gmm(m) => m.bounded(var_floor, var_max).map(Self::from),
        }
    }
}

impl FitDuration for Geometric {
    /// Maximum likelihood: `stay = 1 - 1 / mean visit length`. Any input is
    /// ignored.
    fn fit_visits(
        visits: &[Vec<f64>],
        input_dim: usize,
        _options: &DurationFitOptions,
    ) -> Result<Self, DurationError> {
        if visits.is_empty() {
            return Err(DurationError::InvalidParameter {
                name: "visits",
                reason: "no visit to fit a geometric duration to".into(),
            });
        }
        let mean = visits
            .iter()
            .map(|s| s[input_dim].exp().round().max(1.0))
            .sum::<f64>()
            / visits.len() as f64;
        Geometric::new(1.0 - 1.0 / mean)
    }

    /// Maximum likelihood from the expected visits: `stay = 1 - W / sum_d
    /// d c_d`, `c_d` the expected visits of `d` steps and `W` their total
    /// (exact up to the truncation at `stay^dmax < epsilon`).
    fn refit(
        &self,
        visits: &ExpectedVisits,
        _options: &RefitOptions,
    ) -> Result<Self, DurationError> {
        let total: f64 = visits.counts.iter().sum();
        let steps: f64 = (1..).zip(&visits.counts).map(|(d, c)| d as f64 * c).sum();
        if !(total > 0.0 && steps.is_finite()) {
            return Err(DurationError::TooFewSamples {
                found: 0,
                needed: 1,
            });
        }
        Geometric::new((1.0 - total / steps).max(0.0))
    }

    /// The stay probability.
    fn parameters(&self) -> usize {
        1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::DurationDistribution;

    fn options() -> DurationFitOptions {
        DurationFitOptions {
            em: EmOptions::default(),
            var_floor: 1e-2,
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        /// A lognormal fitted to visits gives each of them a weight: its
        /// `dmax` reaches the longest; where the moments already reach it,
        /// they are the model.
        #[test]
        fn fitted_lognormal_durations_reach_the_longest_visit(
            lengths in proptest::collection::vec(1u32..400, 2..40),
            floor in 1e-4f64..0.05,
        ) {
            let visits: Vec<Vec<f64>> = lengths.iter().map(|&d| vec![f64::from(d).ln()]).collect();
            let options = DurationFitOptions { em: EmOptions::default(), var_floor: floor };
            let fitted = Lognormal::fit_visits(&visits, 0, &options).unwrap();
            let longest = *lengths.iter().max().unwrap() as usize;
            proptest::prop_assert!(fitted.condition(&[]).unwrap().dmax() >= longest);
            let logs: Vec<f64> = visits.iter().map(|v| v[0]).collect();
            let moments = Lognormal::fit(&logs, &options.em).unwrap();
            proptest::prop_assert_eq!(fitted.mu(), moments.mu());
            let plain = Lognormal::new(moments.mu(), moments.var().max(floor)).unwrap();
            if plain.condition(&[]).unwrap().dmax() >= longest {
                proptest::prop_assert_eq!(fitted.var(), plain.var());
            } else {
                proptest::prop_assert!(fitted.var() > plain.var());
                // Raised no further than needed (to round-off).
                let sd = 0.5 * ((longest as f64).ln() - fitted.mu());
                proptest::prop_assert!(fitted.var() <= sd * sd * (1.0 + 1e-9));
            }
        }
    }

    #[test]
    fn geometric_fit_matches_the_mean_length() {
        let visits: Vec<Vec<f64>> = [2.0f64, 4.0, 6.0].iter().map(|l| vec![l.ln()]).collect();
        let g = Geometric::fit_visits(&visits, 0, &options()).unwrap();
        assert!((g.stay() - 0.75).abs() < 1e-12);
        // Median of P(d) = 0.75^(d-1) 0.25: 1 - 0.75^d >= 1/2 from d = 3.
        assert_eq!(g.condition(&[]).unwrap().median_steps(), 3);
        assert!(Geometric::fit_visits(&[], 0, &options()).is_err());
    }

    #[test]
    fn gmm_fit_records_its_range_and_clamps_far_inputs() {
        // Visits of 10 + 2u steps for u in 5..=16.
        let visits: Vec<Vec<f64>> = (0..12)
            .map(|i| {
                let u = 5.0 + i as f64;
                vec![u, (10.0 + 2.0 * u).ln() + 0.01 * (i % 3) as f64]
            })
            .collect();
        let g = GmmDuration::fit_visits(&visits, 1, &options()).unwrap();
        let r = g.learned_range().unwrap();
        assert_eq!(r.input(), &[[5.0, 16.0]]);
        assert_eq!(r.log_d(), [20f64.ln(), 42f64.ln() + 0.02]);
        let inside = g.condition(&[16.0]).unwrap();
        let edge = g.condition(&[16.0 + 5.5]).unwrap();
        assert!(!inside.clamped() && !edge.clamped());
        // Beyond the margin the input is clamped: the same distribution
        // as at the bound, and it says so.
        for far in [22.0, 1e6, 1e300] {
            let d = g.condition(&[far]).unwrap();
            assert!(d.clamped());
            assert_eq!(
                (d.mu(), d.var(), d.dmax()),
                (edge.mu(), edge.var(), edge.dmax())
            );
        }
        assert!(g.condition(&[-1e300]).unwrap().clamped());
        // Without the range, GMR extrapolates (and overflows far away).
        let bare = GmmDuration::new(g.gmm().clone()).unwrap();
        assert!(bare
            .condition(&[100.0])
            .is_ok_and(|d| !d.clamped() && d.mu() > edge.mu()));
        assert!(bare.condition(&[1e300]).is_err());
    }

    #[test]
    fn lognormal_fit_floors_the_variance() {
        let visits = vec![vec![2.0], vec![2.0]];
        let l = Lognormal::fit_visits(&visits, 0, &options()).unwrap();
        assert!((l.mu() - 2.0).abs() < 1e-12 && l.var() >= 1e-2);
        assert_eq!(l.learned_range().map(|r| r.log_d()), Some([2.0, 2.0]));
        let k = DurationKind::fit_visits(&visits, 0, &options()).unwrap();
        assert_eq!(k, DurationKind::Lognormal(l));
    }

    #[test]
    fn default_median_is_the_half_point_of_the_weights() {
        struct Uniform(usize);
        impl DurationDistribution for Uniform {
            fn dmax(&self) -> usize {
                self.0
            }
            fn log_weight(&self, d: usize) -> f64 {
                if (1..=self.0).contains(&d) {
                    0.0
                } else {
                    f64::NEG_INFINITY
                }
            }
        }
        assert_eq!(Uniform(10).median_steps(), 5);
        assert_eq!(Uniform(1).median_steps(), 1);
    }
}
