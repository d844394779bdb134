//! The M-step of a state's duration model in the semi-Markov EM: what the
//! E-step saw of the state's visits ([`ExpectedVisits`]), and the refit of
//! each of the crate's models to them ([`crate::FitDuration::refit`]).
//!
//! Lognormal: the maximum of the expected log-weight of the visits under
//! the weights of conventions section 2 (normalised over `1..=dmax`);
//! GMM-conditioned: weighted EM over `[u at the visit's last step, ln d]`;
//! geometric: the maximum-likelihood stay probability.
use crate::{
    DurationDistribution, DurationError, DurationModel, GmmDuration, LogDuration, Lognormal,
};
use gauss::{Gaussian, Gmm, SuffStats};
use nalgebra::DMatrix;
use std::collections::hash_map::{Entry, HashMap};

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
    /// density of `[u, ln d]` rather than the conditional) takes it only as
    /// far as it raises the expected log-weight of the visits.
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

/// The part of the objective a GMM duration's M-step maximises: the
/// expected log-weight of the visits, each under the model conditioned on
/// its input (conventions section 2), plus the prior
/// ([`FitDuration::log_prior`](crate::FitDuration::log_prior)); `-inf`
/// when a visit is longer than the dmax at its input. Visits of one input
/// share one conditioning; visits of weight 0 are left out.
pub(crate) fn gmm_objective(
    model: &GmmDuration,
    visits: &ExpectedVisits,
    scatter: &DMatrix<f64>,
) -> Result<f64, DurationError> {
    let m = model.input_dim();
    let mut conditioned: HashMap<Vec<u64>, LogDuration> = HashMap::new();
    let mut last: Option<(&[f64], LogDuration)> = None;
    let mut q = 0.0;
    let weighed = visits.samples.chunks_exact(m + 1).zip(&visits.weights);
    for (x, &w) in weighed.filter(|(_, &w)| w > 0.0) {
        let (u, ln_d) = x.split_at(m);
        let l = match last {
            Some((at, l)) if at == u => l,
            _ => {
                let key: Vec<u64> = u.iter().map(|v| v.to_bits()).collect();
                let l = match conditioned.entry(key) {
                    Entry::Occupied(e) => *e.get(),
                    Entry::Vacant(e) => *e.insert(model.condition(u)?),
                };
                last = Some((u, l));
                l
            }
        };
        // `ln d` of a whole number of steps: exp gives it back within
        // round-off.
        let d = ln_d[0].exp().round() as usize;
        q += w * l.log_weight(d);
    }
    let prior: f64 = model
        .gmm()
        .components()
        .iter()
        .map(|c| log_prior_term(scatter, c))
        .sum();
    Ok(q + prior)
}

/// Weighted EM on `[u, ln d]` from `gmm`, each component's conditional
/// variance of `ln d` kept within the bounds. This maximises the joint
/// density of `[u, ln d]`, not the conditional weights the model uses, so
/// it is only a candidate of [`refit_gmm`].
pub(crate) fn joint_em_step(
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

/// Steps from the current model towards the joint EM's, tried after the
/// whole step: `1/2, 1/4, ...` of the way.
const GMM_HALVINGS: usize = 4;

/// The M-step of a GMM duration, a generalised EM step: of the joint EM's
/// model ([`joint_em_step`]) and the models part of the way to it from
/// `current` (weights, means and covariances interpolated, the variance
/// bounds applied again), the first whose [`gmm_objective`] exceeds the
/// current model's; the current model when none does. So the step never
/// lowers the EM's objective.
pub(crate) fn refit_gmm(
    current: &GmmDuration,
    visits: &ExpectedVisits,
    options: &RefitOptions,
) -> Result<GmmDuration, DurationError> {
    let full = joint_em_step(current.gmm(), visits, options)?;
    let base = gmm_objective(current, visits, options.scatter)?;
    if gmm_objective(&full, visits, options.scatter)? > base {
        return Ok(full);
    }
    if full.gmm().len() != current.gmm().len() {
        return Ok(current.clone());
    }
    let mut a = 1.0;
    for _ in 0..GMM_HALVINGS {
        a *= 0.5;
        let between = interpolated(current.gmm(), full.gmm(), a)?;
        let between = bounded_gmm(&between, options.var_floor, options.var_max)?;
        if gmm_objective(&between, visits, options.scatter)? > base {
            return Ok(between);
        }
    }
    Ok(current.clone())
}

/// `(1 - a) from + a to`, weight by weight and component by component (a
/// convex combination of covariances is one).
fn interpolated(from: &Gmm, to: &Gmm, a: f64) -> Result<Gmm, DurationError> {
    let weights = from
        .weights()
        .iter()
        .zip(to.weights())
        .map(|(p, q)| (1.0 - a) * p + a * q)
        .collect();
    let comps = from
        .components()
        .iter()
        .zip(to.components())
        .map(|(p, q)| {
            Gaussian::new(
                p.mean() * (1.0 - a) + q.mean() * a,
                p.cov() * (1.0 - a) + q.cov() * a,
            )
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Gmm::new(weights, comps)?)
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

    /// Visits `(u, d, weight)` recorded as the E-step records them for a
    /// GMM duration: `[u, ln d]` samples, their weights and the counts.
    fn gmm_visits(points: &[(f64, usize, f64)]) -> ExpectedVisits {
        let mut visits = ExpectedVisits::default();
        for &(u, d, w) in points {
            visits.samples.extend_from_slice(&[u, (d as f64).ln()]);
            visits.weights.push(w);
            visits.count(d, w);
            visits.longest = visits.longest.max(d);
        }
        visits
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(32))]
        /// The exact GMM refit never lowers the expected log-weight of the visits
        /// under the conditioned model (plus its prior), whatever model it
        /// starts from, and keeps each component's conditional variance
        /// within the bounds where it moves.
        #[test]
        fn gmm_refit_never_lowers_its_objective(
            points in proptest::collection::vec((-1.0f64..1.0, 2usize..60, 0.05f64..2.0), 6..30),
            mu in 1.0f64..4.0,
            slope in -1.0f64..1.0,
            var in 0.01f64..0.4,
            components in 1usize..3,
        ) {
            let visits = gmm_visits(&points);
            let comps: Vec<Gaussian> = (0..components)
                .map(|c| {
                    let u0 = c as f64 - 0.5;
                    let cov = DMatrix::from_row_slice(2, 2, &[0.3, 0.3 * slope, 0.3 * slope, 0.3 * slope * slope + var]);
                    Gaussian::new(nalgebra::DVector::from_vec(vec![u0, mu + slope * u0]), cov).unwrap()
                })
                .collect();
            let w = vec![1.0 / components as f64; components];
            let current = GmmDuration::new(Gmm::new(w, comps).unwrap()).unwrap();
            let psi = DMatrix::identity(2, 2) * 1e-3;
            let options = RefitOptions { scatter: &psi, var_floor: 0.005, var_max: 1.0, exact_only: true };
            let next = current.refit(&visits, &options).unwrap();
            let q = |g: &GmmDuration| gmm_objective(g, &visits, &psi).unwrap();
            prop_assert!(q(&next) >= q(&current), "{} < {}", q(&next), q(&current));
            if next != current {
                for c in next.gmm().components() {
                    let s = c.cov();
                    let v = s[(1, 1)] - s[(0, 1)] * s[(0, 1)] / s[(0, 0)];
                    prop_assert!((0.005 * (1.0 - 1e-9)..=1.0 + 1e-9).contains(&v), "{v}");
                }
            }
        }
    }

    #[test]
    fn a_gmm_refit_moves_to_the_visits_and_raises_the_variance_to_the_floor() {
        // Visits lasting 10 + 2u steps, the model started 20 % short.
        let points: Vec<(f64, usize, f64)> = (0..12).map(|i| (i as f64, 10 + 2 * i, 1.0)).collect();
        let visits = gmm_visits(&points);
        let start: Vec<[f64; 2]> = points
            .iter()
            .map(|&(u, d, _)| [u, (0.8 * d as f64).ln()])
            .collect();
        let g = GmmDuration::fit(&start, &gauss::EmOptions::with_components(1)).unwrap();
        let psi = DMatrix::identity(2, 2) * 1e-4;
        let options = RefitOptions {
            scatter: &psi,
            var_floor: 0.02,
            var_max: 0.05,
            exact_only: true,
        };
        let q = |g: &GmmDuration| gmm_objective(g, &visits, &psi).unwrap();
        let next = g.refit(&visits, &options).unwrap();
        assert!(q(&next) > q(&g), "{} <= {}", q(&next), q(&g));
        // The conditional variance is raised to the floor, the median moved
        // to the visits'.
        let at = next.condition(&[5.0]).unwrap();
        assert!((at.var() - 0.02).abs() < 1e-9, "{}", at.var());
        assert!(
            (at.median_steps() as f64 - 20.0).abs() <= 1.0,
            "{}",
            at.median_steps()
        );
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
