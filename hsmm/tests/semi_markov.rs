//! The semi-Markov EM of `fit` on demonstrations sampled from known HSMMs:
//! its objective never decreases, and the learned durations recover the
//! generating ones (lognormal, input-conditioned, and from noisy demos with
//! very unequal durations, where the seeded starts matter).

use duration::{DurationKind, DurationModel};
use gauss::{Gaussian, Rng};
use hsmm::{FitOptions, Fitted, Recording};
use proptest::prelude::*;

/// A left-right demo: state i held for a duration drawn from
/// `exp(mu_i(u) + sd N(0,1))` steps, at level `levels[i]` plus noise; the
/// input `u` on every row (none when `None`). Returns the demo and its
/// durations.
fn sample(
    r: &mut Rng,
    levels: &[f64],
    mu: impl Fn(usize) -> f64,
    sd: f64,
    noise: f64,
    u: Option<f64>,
) -> (Recording, Vec<usize>) {
    let mut x = Vec::new();
    let mut ds = Vec::new();
    for (i, &level) in levels.iter().enumerate() {
        let d = (mu(i) + sd * r.normal()).exp().round().max(1.0) as usize;
        ds.push(d);
        for _ in 0..d {
            x.push(vec![level + noise * r.normal()]);
        }
    }
    let n = x.len();
    let inputs = u.map_or(Vec::new(), |u| vec![vec![u]; n]);
    (Recording::new(x, inputs).unwrap(), ds)
}

/// `fit` with the model file's types.
fn fit(demos: &[Recording], options: &FitOptions) -> Fitted<Gaussian, DurationKind> {
    hsmm::fit::<Gaussian, DurationKind>(demos, options).unwrap()
}

/// `mu` of each state's duration at input `u`.
fn learned_mu(fitted: &Fitted<Gaussian, DurationKind>, u: &[f64]) -> Vec<f64> {
    fitted
        .model
        .durations()
        .iter()
        .map(|d| d.condition(u).unwrap().mu())
        .collect()
}

fn assert_never_decreases(history: &[f64]) {
    for w in history.windows(2) {
        assert!(
            w[1] >= w[0] - 1e-9 * w[0].abs().max(1.0),
            "objective fell from {} to {}",
            w[0],
            w[1]
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4))]
    /// Lognormal durations: the objective never decreases over the
    /// iterations and the learned mean log-durations are within 0.12 (13 %
    /// on the median) of the generating ones.
    #[test]
    fn objective_never_decreases_and_lognormal_durations_come_back(
        seed in 0u64..1000,
        mus in proptest::collection::vec(2.0f64..3.2, 4),
    ) {
        let mut r = Rng::new(seed);
        let levels = [0.0, 1.0, 2.0, 3.0];
        let demos: Vec<Recording> = (0..20)
            .map(|_| sample(&mut r, &levels, |i| mus[i], 0.15, 0.3, None).0)
            .collect();
        let options = FitOptions::new(4, 1, 1.0).unwrap().with_seed(seed);
        let fitted = fit(&demos, &options);
        assert_never_decreases(&fitted.history);
        prop_assert!(fitted.history.len() >= 2);
        for (i, (got, want)) in learned_mu(&fitted, &[]).iter().zip(&mus).enumerate() {
            prop_assert!((got - want).abs() < 0.12, "state {i}: mu {got} for {want}");
        }
    }
}

/// A draw whose demonstration 8 is long (96 steps for medians of 16-19):
/// each start's durations, fitted to its segmentation's visits, reach the
/// longest of them, so no start finds that demonstration impossible
/// (every start did, and `fit` failed, when a start's `dmax` was that of
/// the visits' moments alone), and the durations still come back.
#[test]
fn a_long_demonstration_leaves_the_starts_feasible() {
    let (seed, mus) = (781, [2.80, 2.95, 2.81, 2.92]);
    let mut r = Rng::new(seed);
    let levels = [0.0, 1.0, 2.0, 3.0];
    let demos: Vec<Recording> = (0..20)
        .map(|_| sample(&mut r, &levels, |i| mus[i], 0.15, 0.3, None).0)
        .collect();
    assert_eq!(demos[8].len(), 96);
    let fitted = fit(&demos, &FitOptions::new(4, 1, 1.0).unwrap().with_seed(seed));
    assert_never_decreases(&fitted.history);
    for (i, (got, want)) in learned_mu(&fitted, &[]).iter().zip(&mus).enumerate() {
        assert!((got - want).abs() < 0.12, "state {i}: mu {got} for {want}");
    }
}

/// Input-conditioned durations `ln d = a_i + b_i u`: the learned GMMs,
/// conditioned at two inputs, give the generating means within 0.1.
#[test]
fn input_conditioned_durations_come_back() {
    let mut r = Rng::new(5);
    let (a, b) = ([2.2, 2.8, 2.4], [0.0, -0.4, 0.5]);
    let mu = |i: usize, u: f64| a[i] + b[i] * u;
    let levels = [0.0, 1.0, 2.0];
    let demos: Vec<Recording> = (0..24)
        .map(|n| {
            let u = (n % 6) as f64 / 5.0 * 2.0;
            sample(&mut r, &levels, |i| mu(i, u), 0.08, 0.25, Some(u)).0
        })
        .collect();
    let options = FitOptions::new(3, 1, 1.0).unwrap();
    let fitted = fit(&demos, &options);
    assert_never_decreases(&fitted.history);
    for u in [0.4, 1.6] {
        for (i, got) in learned_mu(&fitted, &[u]).iter().enumerate() {
            let want = mu(i, u);
            assert!(
                (got - want).abs() < 0.1,
                "u = {u}, state {i}: mu {got} for {want}"
            );
        }
    }
}

/// Ten noisy demos (emission noise 0.8, as large as the gap between
/// neighbouring levels) of very unequal durations, and their medians.
fn noisy_unequal_demos() -> ([f64; 5], Vec<Recording>) {
    let mut r = Rng::new(9);
    let medians = [8.0f64, 60.0, 15.0, 90.0, 25.0];
    let levels = [0.0, 1.0, 0.0, 1.0, 2.0];
    let demos = (0..10)
        .map(|_| sample(&mut r, &levels, |i| medians[i].ln(), 0.1, 0.8, None).0)
        .collect();
    (medians, demos)
}

/// Noisy demos (emission noise as large as the gap between neighbouring
/// levels, the levels 0, 1, 0, 1, 2) of very unequal durations: every
/// state's median duration comes back within 25 %. Each recording alone
/// hides the short segments in its noise, and no start from single
/// recordings or random splits finds them (they end 25 nats or more below
/// the generating model, one median 55 % off); the start from the
/// recordings' mean does (`mean_binary_segmentation`). The cap on the
/// variance of `ln d` is lifted here: the default one (about 0.0125 for
/// these demos) holds the third state's median at 21 steps for 15.
#[test]
fn seeded_starts_recover_unequal_durations_from_noisy_demos() {
    let (medians, demos) = noisy_unequal_demos();
    let options = FitOptions::new(5, 1, 1.0).unwrap().with_seed(3);
    let fitted = fit(&demos, &options.with_duration_var_max(1.0).unwrap());
    assert_never_decreases(&fitted.history);
    for (i, (mu, want)) in learned_mu(&fitted, &[]).iter().zip(medians).enumerate() {
        let got = mu.exp();
        assert!(
            (got / want - 1.0).abs() <= 0.25,
            "state {i}: median {got:.1} steps for {want} ({fitted})"
        );
    }
    eprintln!("{fitted}");
}

/// Where the cap on the variance of `ln d` leaves every start without a
/// segmentation of some demonstration (here one demonstration ten times
/// as slow as the other: under the default cap of 0.05, two states'
/// `dmax` cannot add up to its 200 steps), the error names the cap and
/// what to change; with a larger cap the same demonstrations fit.
#[test]
fn a_cap_too_tight_for_every_start_is_named_and_a_larger_one_fits() {
    let mut r = Rng::new(5);
    let demos: Vec<Recording> = [10.0f64, 100.0]
        .iter()
        .map(|&m| sample(&mut r, &[0.0, 1.0], |_| m.ln(), 0.0, 0.05, None).0)
        .collect();
    let options = FitOptions::new(2, 1, 1.0).unwrap().with_seed(3);
    let err = hsmm::fit::<Gaussian, DurationKind>(&demos, &options).unwrap_err();
    let text = err.to_string();
    assert!(
        matches!(err, hsmm::HsmmError::Infeasible(_))
            && text.starts_with("demo 1: ")
            && text.contains("under the cap 0.05 on the variance of ln d")
            && text.contains("a larger cap or fewer states"),
        "{text}"
    );
    let wider = options.with_duration_var_max(1.0).unwrap();
    let fitted = fit(&demos, &wider);
    assert_never_decreases(&fitted.history);
    assert_eq!(fitted.report.duration_var_max, 1.0);
}

/// A state far shorter than the others (4 steps, the 7th of 8 states of 40,
/// well separated levels): under weights that sum to one over d
/// (conventions section 2) a short state is not outweighed by its long
/// neighbours, so the reproduction without observations decodes it, in
/// order, with no repair of the model.
#[test]
fn a_short_state_between_long_ones_is_reproduced() {
    let mut r = Rng::new(4);
    let medians = [40.0f64, 40.0, 40.0, 40.0, 40.0, 40.0, 4.0, 40.0];
    let levels = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];
    let demos: Vec<Recording> = (0..8)
        .map(|_| sample(&mut r, &levels, |i| medians[i].ln(), 0.15, 0.1, None).0)
        .collect();
    let fitted = fit(&demos, &FitOptions::new(8, 1, 1.0).unwrap().with_seed(1));
    let rep = hsmm::reproduction_states(fitted.model.hsmm(), None, None).unwrap();
    let order: Vec<usize> = hsmm::learn::visits(&rep.states)
        .iter()
        .map(|v| v.state)
        .collect();
    assert_eq!(order, (0..8).collect::<Vec<_>>(), "{fitted}");
    assert_never_decreases(&fitted.history);
}
