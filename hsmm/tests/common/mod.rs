//! Shared test helpers: random models and an independent, straightforward
//! O(T^2 K^2) implementation of SPEC section 3, eq. (3).
#![allow(dead_code, clippy::int_plus_one, clippy::needless_range_loop)]
use duration::{DurationDistribution, DurationKind, DurationModel, GmmDuration, Lognormal};
use gauss::{log_sum_exp, Gaussian, Gmm, Rng};
use hsmm::Adhsmm;

pub fn random_spd(r: &mut Rng, n: usize, scale: f64) -> Vec<f64> {
    let a: Vec<f64> = (0..n * n).map(|_| r.normal()).collect();
    let mut c = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            let s: f64 = (0..n).map(|k| a[i * n + k] * a[j * n + k]).sum();
            c[i * n + j] = scale * (s / n as f64 + if i == j { 0.5 } else { 0.0 });
        }
    }
    c
}

fn simplex(r: &mut Rng, n: usize) -> Vec<f64> {
    let w: Vec<f64> = (0..n).map(|_| 0.1 + r.uniform()).collect();
    let s: f64 = w.iter().sum();
    w.iter().map(|x| x / s).collect()
}

/// A random model: K states, emission dimension `e`, `input_dim` 0
/// (lognormal durations) or more (GMM durations), left-right or full.
pub fn random_model(r: &mut Rng, k: usize, e: usize, input_dim: usize, left_right: bool) -> Adhsmm {
    let mut prior = vec![0.0; k];
    let mut transition = vec![vec![0.0; k]; k];
    if left_right {
        prior[0] = 1.0;
        for (i, row) in transition.iter_mut().enumerate().take(k - 1) {
            row[i + 1] = 1.0;
        }
    } else {
        prior = simplex(r, k);
        for (i, row) in transition.iter_mut().enumerate() {
            // Full topology, with a self-transition in some rows (kept as given).
            let w = simplex(r, k);
            let keep_self = r.uniform() < 0.3;
            let s: f64 = (0..k).filter(|&j| j != i || keep_self).map(|j| w[j]).sum();
            for j in 0..k {
                row[j] = if j != i || keep_self { w[j] / s } else { 0.0 };
            }
            if k == 1 {
                row[0] = 1.0;
            }
        }
    }
    let emissions = (0..k)
        .map(|_| {
            let m: Vec<f64> = (0..e).map(|_| r.normal()).collect();
            Gaussian::from_slices(&m, &random_spd(r, e, 0.5)).unwrap()
        })
        .collect();
    let durations = (0..k)
        .map(|_| -> DurationKind {
            let mu = r.uniform_in(0.3, 2.0);
            if input_dim == 0 {
                Lognormal::new(mu, r.uniform_in(0.02, 0.4)).unwrap().into()
            } else {
                let kd = 1 + r.below(2);
                let comps = (0..kd)
                    .map(|_| {
                        let n = input_dim + 1;
                        let mut mean: Vec<f64> = (0..input_dim).map(|_| r.normal()).collect();
                        mean.push(mu + 0.3 * r.normal());
                        let mut cov = random_spd(r, n, 0.3);
                        // Keep the log-duration variance moderate.
                        for j in 0..n {
                            cov[j * n + n - 1] *= 0.3;
                            cov[(n - 1) * n + j] *= 0.3;
                        }
                        Gaussian::from_slices(&mean, &cov).unwrap()
                    })
                    .collect();
                let w = simplex(r, kd);
                GmmDuration::new(Gmm::new(w, comps).unwrap())
                    .unwrap()
                    .into()
            }
        })
        .collect();
    Adhsmm::new(prior, transition, emissions, durations).unwrap()
}

/// `ln alpha_{t,i}` for `t < T` by SPEC eq. (3) as written, every product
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

pub fn random_rows(r: &mut Rng, t: usize, dim: usize, scale: f64) -> Vec<Vec<f64>> {
    (0..t)
        .map(|_| (0..dim).map(|_| scale * r.normal()).collect())
        .collect()
}
