//! Shared test helpers: random models and an independent, straightforward
//! O(T^2 K^2) implementation of conventions section 3, eq. (3).
#![allow(dead_code, clippy::int_plus_one, clippy::needless_range_loop)]
use duration::proptest::{gmm_duration, lognormal};
use duration::{DurationDistribution, DurationKind, DurationModel};
use gauss::proptest::{
    dvector, gaussian, left_right, normal, probability_vector, spd, stochastic_matrix,
};
use gauss::{log_sum_exp, Gaussian};
use hsmm::Adhsmm;
use proptest::collection::vec;
use proptest::prelude::*;

/// `k` Gaussian emissions of dimension `e`: means uniform in
/// `[-mean, mean]`, covariances `0.5 (A A' / e + 0.5 I)`.
pub fn emissions(k: usize, e: usize, mean: f64) -> impl Strategy<Value = Vec<Gaussian>> {
    let cov = spd(e, 0.5 * e as f64).prop_map(move |c| c * (0.5 / e as f64));
    vec(gaussian(dvector(e, -mean..mean), cov), k)
}

/// A random model: K states, emission dimension `e`, `input_dim` 0
/// (lognormal durations) or more (GMM durations of 1 or 2 components),
/// left-right (a chain ending in a final state) or full (a self-transition
/// kept, as given, in about 30 % of the rows).
pub fn model(
    k: usize,
    e: usize,
    input_dim: usize,
    left_right_topology: bool,
) -> impl Strategy<Value = Adhsmm> {
    let (prior, transition) = if left_right_topology {
        let mut prior = vec![0.0; k];
        prior[0] = 1.0;
        (Just(prior).boxed(), Just(left_right(k)).boxed())
    } else {
        let rows = (
            stochastic_matrix(k, true),
            vec(prop::bool::weighted(0.3), k),
        )
            .prop_map(move |(mut rows, keep_self)| {
                for (i, row) in rows.iter_mut().enumerate() {
                    if !keep_self[i] && k > 1 {
                        row[i] = 0.0;
                        let s: f64 = row.iter().sum();
                        row.iter_mut().for_each(|x| *x /= s);
                    }
                }
                rows
            });
        (probability_vector(k).boxed(), rows.boxed())
    };
    let durations = if input_dim == 0 {
        vec(
            lognormal(0.3..2.0, 0.02..0.4).prop_map(DurationKind::from),
            k,
        )
        .boxed()
    } else {
        vec(
            gmm_duration(input_dim, 1..=2, 0.0..2.3).prop_map(DurationKind::from),
            k,
        )
        .boxed()
    };
    (prior, transition, emissions(k, e, 2.0), durations)
        .prop_filter_map("model refused", |(p, a, em, du)| {
            Adhsmm::new(p, a, em, du).ok()
        })
}

/// `t` rows of `dim` normals times `scale`.
pub fn rows(t: usize, dim: usize, scale: f64) -> impl Strategy<Value = Vec<Vec<f64>>> {
    vec(vec(normal().prop_map(move |z| scale * z), dim), t)
}

/// `ln alpha_{t,i}` for `t < T` by conventions eq. (3) as written, every product
/// recomputed; `None` rows where every alpha is 0.
pub fn reference_log_alpha(
    model: &Adhsmm,
    obs: Option<&[Vec<f64>]>,
    inputs: &[Vec<f64>],
    steps: usize,
) -> Vec<Vec<f64>> {
    let k = model.num_states();
    let ln_n = |s: usize, i: usize| -> f64 {
        obs.map_or(0.0, |o| model.emissions()[i].log_pdf(&o[s]).unwrap())
    };
    let u = |t: usize| inputs[t.min(inputs.len() - 1)].as_slice();
    let mut la: Vec<Vec<f64>> = Vec::new();
    for t in 0..steps {
        let mut row = vec![f64::NEG_INFINITY; k];
        for (i, slot) in row.iter_mut().enumerate() {
            let dist = model.durations()[i].condition(u(t)).unwrap();
            let mut terms = Vec::new();
            if t + 1 <= dist.dmax() {
                let prod: f64 = (0..=t).map(|s| ln_n(s, i)).sum();
                terms.push(model.prior()[i].ln() + dist.log_weight(t + 1) + prod);
            }
            for d in 1..=t.min(dist.dmax()) {
                let prod: f64 = (t + 1 - d..=t).map(|s| ln_n(s, i)).sum();
                for j in 0..k {
                    terms.push(
                        la[t - d][j] + model.transition()[j][i].ln() + dist.log_weight(d) + prod,
                    );
                }
            }
            *slot = log_sum_exp(&terms);
        }
        la.push(row);
    }
    la
}

/// `h_t` from `ln alpha_t`; `None` for a vanished step.
pub fn normalise(log_alpha: &[f64]) -> Option<Vec<f64>> {
    let l = log_sum_exp(log_alpha);
    (l > f64::NEG_INFINITY).then(|| log_alpha.iter().map(|a| (a - l).exp()).collect())
}
