//! The M-step of a state's duration model in the semi-Markov EM: what the
//! E-step saw of the state's visits ([`ExpectedVisits`]), and the refit of
//! each of the crate's models to them ([`crate::FitDuration::refit`]).
//!
//! Lognormal: the maximum of the expected log-weight of the visits under
//! the weights of conventions section 2 (normalised over `1..=dmax`);
//! GMM-conditioned: weighted EM over `[u at the visit's last step, ln d]`;
//! geometric: the maximum-likelihood stay probability.
use crate::{DurationDistribution, DurationError, GmmDuration, LogDuration, Lognormal};
use gauss::{Gaussian, Gmm, SuffStats};
use nalgebra::DMatrix;

/// What the E-step of the semi-Markov EM saw of one state's visits.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ExpectedVisits {
    /// `counts[d - 1]`: the expected number of visits lasting `d` steps.
    pub counts: Vec<f64>,
    /// The longest visit heavier than the EM's sample floor: a refit whose
    /// dmax falls below it would give that visit weight 0.
    pub longest: usize,
    /// The visits heavier than that floor, one after the other: each the
    /// input at its last step (the model's input dimension of values) then
    /// `ln d`. Filled only for a model that reads an input.
    pub samples: Vec<f64>,
    /// The weight (posterior probability) of each of [`Self::samples`].
    pub weights: Vec<f64>,
}

impl ExpectedVisits {
    /// Adds `w` expected visits of `d >= 1` steps to [`Self::counts`].
    pub fn count(&mut self, d: usize, w: f64) {
        if self.counts.len() < d {
            self.counts.resize(d, 0.0);
        }
        self.counts[d - 1] += w;
    }

    /// Adds the visits another E-step saw (after this one's).
    pub fn merge(&mut self, other: ExpectedVisits) {
        if self.counts.len() < other.counts.len() {
            self.counts.resize(other.counts.len(), 0.0);
        }
        self.counts
            .iter_mut()
            .zip(&other.counts)
            .for_each(|(a, b)| *a += b);
        self.longest = self.longest.max(other.longest);
        self.samples.extend_from_slice(&other.samples);
        self.weights.extend_from_slice(&other.weights);
    }

    /// `[W, S1, S2]`: the total weight of the visits and the weighted sums
    /// of `ln d` and of its square.
    pub fn log_moments(&self) -> [f64; 3] {
        let mut mo = [0.0; 3];
        for (d, &w) in (1..).zip(&self.counts) {
            let l = (d as f64).ln();
            mo[0] += w;
            mo[1] += w * l;
            mo[2] += w * l * l;
        }
        mo
    }
}

/// What bounds a refit, shared by the states.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefitOptions<'a> {
    /// Prior scatter of the state's model over `[u, ln d]` (`(m + 1) x (m +
    /// 1)`; a model without input reads the last entry).
    pub scatter: &'a DMatrix<f64>,
    /// Least (conditional) variance of `ln d`.
    pub var_floor: f64,
    /// Largest (conditional) variance of `ln d` (`f64::INFINITY`: none);
    /// the floor wins where it is larger.
    pub var_max: f64,
    /// Only a step that cannot lower the EM's objective: a model whose
    /// step is an approximation (the GMM's, which maximises the joint
    /// density of `[u, ln d]` rather than the conditional) stays as it is.
    pub exact_only: bool,
}

/// Weighted EM iterations of a duration GMM per M-step.
const GMM_STEPS: usize = 5;

/// Fixed-point iterations of [`refit_lognormal`] at most.
const LOGNORMAL_REFINEMENTS: usize = 12;

/// The part of the objective a lognormal duration's M-step maximises: the
/// expected log-weight of its visits plus its prior,
/// `Q(mu, var) = W ln Z^-1 - (S2 - 2 mu S1 + mu^2 W + psi) / (2 var)`
/// (`[W, S1, S2]` the [`ExpectedVisits::log_moments`], `Z` the normaliser
/// of conventions section 2); `-inf` when the visits' longest exceeds the
/// duration's dmax.
fn lognormal_objective(l: &LogDuration, [w, s, ss]: [f64; 3], longest: usize, psi: f64) -> f64 {
    if l.dmax() < longest {
        return f64::NEG_INFINITY;
    }
    let mu = l.mu();
    w * l.log_norm() - (ss - 2.0 * mu * s + mu * mu * w + psi) / (2.0 * l.var())
}

/// The M-step of a lognormal duration: the maximum of
/// [`lognormal_objective`] (with `var` within the bounds) as far as the
/// iterations reach it, and never below the current model's (a generalised
/// EM step). Its stationary point is where the weights' mean and variance
/// of `ln d` ([`LogDuration::log_moments`]) are the visits' (the variance
/// with `psi / W` added): from the visits' moments, the mean is moved by
/// the difference and the variance scaled by the ratio until they agree.
/// Of the current model, the moments and those iterates, the best
/// objective is kept (the current model on ties).
pub(crate) fn refit_lognormal(
    current: &Lognormal,
    visits: &ExpectedVisits,
    options: &RefitOptions,
) -> Result<Lognormal, DurationError> {
    let (floor, cap) = (options.var_floor, options.var_max.max(options.var_floor));
    let n = options.scatter.nrows();
    let psi = if n == 0 {
        0.0
    } else {
        options.scatter[(n - 1, n - 1)]
    };
    let mo = visits.log_moments();
    let [w, s, ss] = mo;
    if w.is_nan() || w <= 0.0 {
        return Err(DurationError::TooFewSamples {
            found: 0,
            needed: 1,
        });
    }
    let target_mean = s / w;
    let target_var = ((ss - s * target_mean).max(0.0) + psi) / w;
    let score = |l: &LogDuration| lognormal_objective(l, mo, visits.longest, psi);
    let mut best = LogDuration::new(current.mu(), current.var())?;
    let mut best_score = score(&best);
    let (mut mu, mut var) = (target_mean, target_var.clamp(floor, cap));
    for _ in 0..=LOGNORMAL_REFINEMENTS {
        let l = LogDuration::new(mu, var)?;
        let q = score(&l);
        if q > best_score {
            (best, best_score) = (l, q);
        }
        let Some((m, v)) = l.log_moments() else { break };
        let next_var = if v > 0.0 {
            (var * target_var / v).clamp(floor, cap)
        } else {
            var
        };
        let next_mu = mu + (target_mean - m);
        if (next_mu - mu).abs() < 1e-12 && (next_var - var).abs() < 1e-12 * var {
            break;
        }
        (mu, var) = (next_mu, next_var);
    }
    Lognormal::new(best.mu(), best.var())
}

/// Weighted EM on `[u, ln d]` from `gmm`, each component's conditional
/// variance of `ln d` kept within the bounds.
pub(crate) fn refit_gmm(
    gmm: &Gmm,
    visits: &ExpectedVisits,
    options: &RefitOptions,
) -> Result<GmmDuration, DurationError> {
    let mut current = gmm.clone();
    let mut resp = vec![0.0; current.len()];
    for _ in 0..GMM_STEPS {
        let dim = current.dim();
        let mut stats = vec![SuffStats::new(dim); current.len()];
        for (x, w) in visits.samples.chunks_exact(dim).zip(&visits.weights) {
            for (r, (c, lw)) in resp
                .iter_mut()
                .zip(current.components().iter().zip(current.log_weights()))
            {
                *r = lw + c.log_pdf_unchecked(x);
            }
            let norm = gauss::log_sum_exp(&resp);
            for (st, r) in stats.iter_mut().zip(&resp) {
                st.observe(x, w * (r - norm).exp());
            }
        }
        let total: f64 = stats.iter().map(SuffStats::weight).sum();
        let mut weights = Vec::new();
        let mut comps = Vec::new();
        for st in stats.iter().filter(|s| s.weight() > 1e-12 * total) {
            weights.push(st.weight() / total);
            comps.push(st.to_gaussian(options.scatter)?);
        }
        current = Gmm::new(weights, comps)?;
        resp.truncate(current.len());
    }
    bounded_gmm(&current, options.var_floor, options.var_max)
}

/// `gmm` with every component's conditional variance of `ln d` (its last
/// coordinate) given `u` moved into `[floor, cap]` ([`bound_conditional`]).
pub(crate) fn bounded_gmm(gmm: &Gmm, floor: f64, cap: f64) -> Result<GmmDuration, DurationError> {
    let m = gmm.dim() - 1;
    let comps = gmm
        .components()
        .iter()
        .map(|c| bound_conditional(c, m, floor, cap))
        .collect::<Result<Vec<_>, _>>()?;
    GmmDuration::new(Gmm::new(gmm.weights().to_vec(), comps)?)
}

/// `c` with the conditional variance of its last coordinate given the
/// first `m` moved into `[floor, cap]` (the floor wins) by changing that
/// coordinate's variance alone.
fn bound_conditional(
    c: &Gaussian,
    m: usize,
    floor: f64,
    cap: f64,
) -> Result<Gaussian, gauss::GaussError> {
    let cov = c.cov();
    let suu = cov.view((0, 0), (m, m)).into_owned();
    let sud = cov.view((0, m), (m, 1)).into_owned();
    let cond = match suu.cholesky() {
        Some(ch) => cov[(m, m)] - (sud.transpose() * ch.solve(&sud))[(0, 0)],
        None => 0.0,
    };
    let mut cov = cov.clone();
    let target = cond.clamp(floor, cap.max(floor));
    cov[(m, m)] += target - cond;
    Gaussian::new(c.mean().clone(), cov)
}

/// `-1/2 tr(psi Sigma^-1)`: the log-density (up to a constant) of the
/// inverse-Wishart-like prior that a scatter `psi` adds to a covariance.
pub(crate) fn log_prior_term(psi: &DMatrix<f64>, g: &Gaussian) -> f64 {
    -0.5 * (psi * g.precision()).trace()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{DurationModel, FitDuration, Geometric};
    use proptest::prelude::*;

    fn visits_of(lengths: &[(usize, f64)]) -> ExpectedVisits {
        let mut v = ExpectedVisits::default();
        for &(d, w) in lengths {
            v.count(d, w);
            v.longest = v.longest.max(d);
        }
        v
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// The lognormal refit never lowers the expected log-weight it
        /// maximises (so it keeps every visit within its dmax where the
        /// current model does) and keeps its variance within the bounds.
        #[test]
        fn lognormal_refit_never_lowers_its_objective(
            lengths in proptest::collection::vec((1usize..80, 0.01f64..3.0), 1..12),
            mu in 0.0f64..4.0,
            var in 0.01f64..0.5,
        ) {
            let visits = visits_of(&lengths);
            let psi = DMatrix::from_element(1, 1, 0.01);
            let options = RefitOptions { scatter: &psi, var_floor: 0.005, var_max: 1.0, exact_only: false };
            let current = Lognormal::new(mu, var).unwrap();
            let next = current.refit(&visits, &options).unwrap();
            let q = |l: &Lognormal| {
                lognormal_objective(&l.condition(&[]).unwrap(), visits.log_moments(), visits.longest, 0.01)
            };
            prop_assert!(q(&next) >= q(&current));
            prop_assert!((0.005..=1.0).contains(&next.var()));
        }
    }

    #[test]
    fn geometric_refit_is_the_mean_visit_length() {
        // Visits of 2 and 6 steps, the second twice as likely: mean 14 / 3.
        let visits = visits_of(&[(2, 1.0), (6, 2.0)]);
        let psi = DMatrix::zeros(1, 1);
        let options = RefitOptions {
            scatter: &psi,
            var_floor: 0.0,
            var_max: f64::INFINITY,
            exact_only: true,
        };
        let g = Geometric::new(0.5)
            .unwrap()
            .refit(&visits, &options)
            .unwrap();
        assert!((g.stay() - (1.0 - 3.0 / 14.0)).abs() < 1e-15);
        assert!(Geometric::new(0.5)
            .unwrap()
            .refit(&ExpectedVisits::default(), &options)
            .is_err());
    }

    #[test]
    fn a_gmm_stays_as_it_is_under_exact_only_and_is_bounded_otherwise() {
        let samples: Vec<[f64; 2]> = (0..12)
            .map(|i| {
                let u = i as f64;
                [u, (10.0 + 2.0 * u).ln() + 0.01 * (i % 3) as f64]
            })
            .collect();
        let g = GmmDuration::fit(&samples, &gauss::EmOptions::with_components(1)).unwrap();
        let mut visits = ExpectedVisits::default();
        for s in &samples {
            visits.samples.extend_from_slice(s);
            visits.weights.push(1.0);
            visits.count(s[1].exp().round() as usize, 1.0);
        }
        let psi = DMatrix::identity(2, 2) * 1e-4;
        let mut options = RefitOptions {
            scatter: &psi,
            var_floor: 0.02,
            var_max: 0.05,
            exact_only: true,
        };
        assert_eq!(g.refit(&visits, &options).unwrap(), g);
        options.exact_only = false;
        let next = g.refit(&visits, &options).unwrap();
        // The conditional variance is raised to the floor.
        let var = next.condition(&[5.0]).unwrap().var();
        assert!((var - 0.02).abs() < 1e-9, "{var}");
    }

    #[test]
    fn merged_visits_count_both() {
        let mut a = visits_of(&[(2, 1.0)]);
        a.merge(visits_of(&[(5, 0.5), (2, 0.25)]));
        assert_eq!(a.counts, vec![0.0, 1.25, 0.0, 0.0, 0.5]);
        assert_eq!(a.longest, 5);
        let [w, s, _] = a.log_moments();
        assert!(
            (w - 1.75).abs() < 1e-15 && (s - (1.25 * 2f64.ln() + 0.5 * 5f64.ln())).abs() < 1e-15
        );
    }
}
