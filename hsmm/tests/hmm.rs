//! The HMM: Viterbi against brute force, Baum-Welch monotone, and the HMM as
//! the HSMM with geometric durations.
mod common;

use common::{emissions, rows};
use duration::{DurationDistribution, DurationModel};
use gauss::proptest::{left_right_with_stay, normals, probability_vector, stochastic_matrix};
use gauss::Gaussian;
use hsmm::hmm::BaumWelchOptions;
use hsmm::{Filter, Hmm};
use nalgebra::DMatrix;
use proptest::prelude::*;

/// A random HMM: K states, emission dimension `e`; left-right (stay
/// probabilities in [0.5, 0.95], the last state absorbing) or full.
fn hmm(k: usize, e: usize, left_right: bool) -> impl Strategy<Value = Hmm<Gaussian>> {
    let (prior, a) = if left_right {
        let mut prior = vec![0.0; k];
        prior[0] = 1.0;
        (
            Just(prior).boxed(),
            left_right_with_stay(k, 0.5..0.95).boxed(),
        )
    } else {
        (
            probability_vector(k).boxed(),
            stochastic_matrix(k, true).boxed(),
        )
    };
    (prior, a, emissions(k, e, 4.0))
        .prop_filter_map("HMM refused", |(p, a, em)| Hmm::new(p, a, em).ok())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    #[test]
    fn viterbi_is_the_best_path(
        (hmm, obs) in (1usize..=3, 1usize..=6, any::<bool>())
            .prop_flat_map(|(k, t, lr)| (hmm(k, 1, lr), rows(t, 1, 2.0))),
    ) {
        let (k, t) = (hmm.prior().len(), obs.len());
        let (path, score) = hmm.viterbi(&obs).unwrap();
        let lb = hmm.log_emissions(&obs).unwrap();
        let mut best = f64::NEG_INFINITY;
        let mut total = Vec::new();
        for code in 0..k.pow(t as u32) {
            let p: Vec<usize> = (0..t).map(|s| code / k.pow(s as u32) % k).collect();
            let mut l = hmm.prior()[p[0]].ln() + lb[p[0]];
            for s in 1..t {
                l += hmm.transition()[p[s - 1]][p[s]].ln() + lb[s * k + p[s]];
            }
            best = best.max(l);
            total.push(l);
        }
        prop_assert!((score - best).abs() < 1e-9);
        let mut l = hmm.prior()[path[0]].ln() + lb[path[0]];
        for s in 1..t {
            l += hmm.transition()[path[s - 1]][path[s]].ln() + lb[s * k + path[s]];
        }
        prop_assert!((l - best).abs() < 1e-9);
        let post = hmm.posterior(&obs).unwrap();
        prop_assert!((post.log_likelihood - gauss::log_sum_exp(&total)).abs() < 1e-9);
        for row in post.gamma.chunks(k) {
            prop_assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn baum_welch_never_decreases_the_likelihood(
        (lr, truth, mut hmm, states, z) in (1usize..=3, any::<bool>()).prop_flat_map(|(k, lr)| (
            Just(lr),
            hmm(k, 2, lr),
            hmm(k, 2, lr),
            proptest::collection::vec(proptest::collection::vec(0..k, 30), 3),
            proptest::collection::vec(proptest::collection::vec(normals(2), 30), 3),
        )),
    ) {
        let k = hmm.prior().len();
        // Observations around the true states' means, in a random order:
        // mean + L z with L L' the state's covariance.
        let seqs: Vec<Vec<Vec<f64>>> = states.iter().zip(&z).map(|(ss, zs)| {
            ss.iter().zip(zs).map(|(&s, z)| {
                let g = &truth.emissions()[s];
                let l = g.cov().clone().cholesky().unwrap().l();
                (g.mean() + l * nalgebra::DVector::from_column_slice(z)).iter().copied().collect()
            }).collect()
        }).collect();
        let opts = BaumWelchOptions { max_iterations: 15, tolerance: 0.0, emission_prior: DMatrix::identity(2, 2) * 1e-9 };
        let report = hmm.baum_welch(&seqs, &opts).unwrap();
        for w in report.history.windows(2) {
            prop_assert!(w[1] >= w[0] - 1e-7 * w[0].abs().max(1.0), "{:?}", report.history);
        }
        // Zero transitions stay zero (the topology is fixed).
        if lr && k > 2 {
            prop_assert_eq!(hmm.transition()[0][2], 0.0);
            prop_assert_eq!(hmm.prior()[1], 0.0);
        }
    }

    /// The scaled forward-backward agrees with the log-space one to 1e-10
    /// (relative for ln P; for the probabilities, absolute beyond the
    /// reference's own round-off), also with an outlier observation far
    /// from every state.
    #[test]
    fn scaled_posterior_is_the_log_space_one(
        (hmm, mut obs) in (1usize..=4, 1usize..=40, any::<bool>())
            .prop_flat_map(|(k, t, lr)| (hmm(k, 2, lr), rows(t, 2, 3.0))),
        outlier in proptest::option::of(0usize..40),
    ) {
        if let Some(t) = outlier {
            let t = t % obs.len();
            obs[t] = vec![400.0, -300.0];
        }
        let (Ok(scaled), Ok(reference)) = (hmm.posterior(&obs), hmm.log_posterior(&obs)) else {
            prop_assert_eq!(hmm.posterior(&obs).is_ok(), hmm.log_posterior(&obs).is_ok());
            return Ok(());
        };
        let l = reference.log_likelihood;
        prop_assert!((scaled.log_likelihood - l).abs() <= 1e-10 * l.abs().max(1.0), "{} vs {}", scaled.log_likelihood, l);
        // The log-space terms carry round-off of eps |ln P| (an outlier's
        // are ~1e5): the reference's own error.
        let tol = 1e-10 + 1e-14 * l.abs();
        for (a, b) in scaled.gamma.iter().zip(&reference.gamma).chain(scaled.xi.iter().zip(&reference.xi)) {
            prop_assert!((a - b).abs() <= tol * b.abs().max(1.0), "{} vs {} (ln P {})", a, b, l);
        }
    }

    /// The HMM as an HSMM with geometric durations: its forward variable is
    /// the probability that a visit ends at t, (1 - a_ii) times the HMM's,
    /// for as long as no visit can outlast the geometric durations'
    /// truncation (their dmax, where the tail falls below f64::EPSILON: past
    /// it, observations can favour the cut-off tail).
    #[test]
    fn hmm_is_the_hsmm_with_geometric_durations(
        hmm in (2usize..=3).prop_flat_map(|k| hmm(k, 1, false)),
        obs in rows(25, 1, 2.0),
    ) {
        let k = hmm.prior().len();
        let absorbing = Hmm::new(vec![1.0], vec![vec![1.0]], hmm.emissions()[..1].to_vec()).unwrap();
        prop_assert!(absorbing.to_hsmm().is_err());
        let hsmm = hmm.to_hsmm().unwrap();
        let dmin = hsmm.durations().iter().map(|d| d.condition(&[]).unwrap().dmax()).min().unwrap();
        let mut filter = Filter::new(&hsmm);
        for t in 0..obs.len().min(dmin) {
            let h = filter.step(Some(&obs[t]), &[]).unwrap().h.to_vec();
            let post = hmm.posterior(&obs[..=t]).unwrap();
            let filtered = &post.gamma[t * k..];
            let w: Vec<f64> = (0..k).map(|i| filtered[i] * (1.0 - hmm.transition()[i][i])).collect();
            let s: f64 = w.iter().sum();
            for i in 0..k {
                prop_assert!((h[i] - w[i] / s).abs() < 1e-9, "step {}: {:?} vs {:?}", t, h, w);
            }
        }
    }
}

/// A sequence whose scaled forward variable vanishes (the only state that
/// can follow is 1e-300 times as likely as the one it cannot reach) is
/// still given its posterior, by the log-space recursion.
#[test]
fn a_vanishing_scaled_forward_variable_falls_back_to_log_space() {
    let far = |m: f64| Gaussian::new(nalgebra::dvector![m], DMatrix::identity(1, 1)).unwrap();
    // Left-right 0 -> 1; at t = 1 the observation is at state 0's mean and
    // 60 sd from state 1's (weight e^-1800 relative: 0 in f64 after scaling).
    let hmm = Hmm::new(
        vec![1.0, 0.0],
        vec![vec![0.0, 1.0], vec![0.0, 1.0]],
        vec![far(0.0), far(60.0)],
    )
    .unwrap();
    let obs = vec![vec![0.0], vec![0.0]];
    let scaled = hmm.posterior(&obs).unwrap();
    let reference = hmm.log_posterior(&obs).unwrap();
    assert_eq!(scaled, reference);
    assert!(
        (scaled.log_likelihood - (-1800.0 - 2.0 * 0.5 * (2.0 * std::f64::consts::PI).ln())).abs()
            < 1e-9
    );
}

/// A state the forward pass never reaches, whose emission fits the data
/// far better than the state that holds it: its scaled beta grows by
/// `e^12.5` a step and passes f64 after ~57 steps (a 10 000-row
/// demonstration once failed to fit: gamma = 0 x inf gave a NaN prior).
/// The log-space recursion gives it gamma 0.
#[test]
fn a_scaled_beta_past_f64_falls_back_to_log_space() {
    let unit = |m: f64| Gaussian::new(nalgebra::dvector![m], DMatrix::identity(1, 1)).unwrap();
    let hmm = Hmm::new(
        vec![1.0, 0.0],
        vec![vec![1.0, 0.0], vec![0.0, 1.0]],
        vec![unit(0.0), unit(5.0)],
    )
    .unwrap();
    let obs = vec![vec![5.0]; 100];
    let scaled = hmm.posterior(&obs).unwrap();
    assert!(
        scaled.gamma.iter().all(|g| g.is_finite()),
        "{:?}",
        &scaled.gamma[..4]
    );
    assert_eq!(scaled, hmm.log_posterior(&obs).unwrap());
    assert!(scaled.gamma.iter().skip(1).step_by(2).all(|&g| g == 0.0));
}
