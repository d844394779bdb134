//! The HMM: Viterbi against brute force, Baum-Welch monotone, and the HMM as
//! the HSMM with geometric durations.
mod common;

use common::{random_rows, random_spd};
use duration::{DurationDistribution, DurationModel};
use gauss::{Gaussian, Rng};
use hsmm::{BaumWelchOptions, Filter, Hmm};
use nalgebra::DMatrix;
use proptest::prelude::*;

fn random_hmm(r: &mut Rng, k: usize, e: usize, left_right: bool) -> Hmm<Gaussian> {
    let mut prior = vec![0.0; k];
    let mut a = vec![vec![0.0; k]; k];
    if left_right {
        prior[0] = 1.0;
        for (i, row) in a.iter_mut().enumerate() {
            let stay = if i + 1 < k {
                r.uniform_in(0.5, 0.95)
            } else {
                1.0
            };
            row[i] = stay;
            if i + 1 < k {
                row[i + 1] = 1.0 - stay;
            }
        }
    } else {
        let p: Vec<f64> = (0..k).map(|_| 0.1 + r.uniform()).collect();
        let s: f64 = p.iter().sum();
        prior = p.iter().map(|x| x / s).collect();
        for row in &mut a {
            let w: Vec<f64> = (0..k).map(|_| 0.1 + r.uniform()).collect();
            let s: f64 = w.iter().sum();
            *row = w.iter().map(|x| x / s).collect();
        }
    }
    let em = (0..k)
        .map(|_| {
            let m: Vec<f64> = (0..e).map(|_| 2.0 * r.normal()).collect();
            Gaussian::from_slices(&m, &random_spd(r, e, 0.5)).unwrap()
        })
        .collect();
    Hmm::new(prior, a, em).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(16))]

    #[test]
    fn viterbi_is_the_best_path(seed in any::<u64>(), k in 1usize..=3, t in 1usize..=6, lr in any::<bool>()) {
        let mut r = Rng::new(seed);
        let hmm = random_hmm(&mut r, k, 1, lr);
        let obs = random_rows(&mut r, t, 1, 2.0);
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
    fn baum_welch_never_decreases_the_likelihood(seed in any::<u64>(), k in 1usize..=3, lr in any::<bool>()) {
        let mut r = Rng::new(seed);
        let truth = random_hmm(&mut r, k, 2, lr);
        let mut hmm = random_hmm(&mut r, k, 2, lr);
        let seqs: Vec<Vec<Vec<f64>>> = (0..3).map(|_| {
            // Observations around the true states' means, in a random order.
            (0..30).map(|_| {
                let s = r.below(k);
                truth.emissions()[s].sample(&mut r).iter().copied().collect()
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

    /// The HMM as an HSMM with geometric durations: its forward variable is
    /// the probability that a visit ends at t, (1 - a_ii) times the HMM's,
    /// for as long as no visit can outlast the geometric durations'
    /// truncation (their dmax, where the tail falls below f64::EPSILON: past
    /// it, observations can favour the cut-off tail).
    #[test]
    fn hmm_is_the_hsmm_with_geometric_durations(seed in any::<u64>(), k in 2usize..=3) {
        let mut r = Rng::new(seed);
        let hmm = random_hmm(&mut r, k, 1, false);
        let absorbing = Hmm::new(vec![1.0], vec![vec![1.0]], hmm.emissions()[..1].to_vec()).unwrap();
        prop_assert!(absorbing.to_hsmm().is_err());
        let hsmm = hmm.to_hsmm().unwrap();
        let obs = random_rows(&mut r, 25, 1, 2.0);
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
