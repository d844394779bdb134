//! `fit` gives the same model, to the last bit, whatever the number of
//! threads it shares the demonstrations among (`FitOptions::with_threads`).
use duration::{DurationKind, FitDuration, Geometric};
use gauss::{Gaussian, Rng};
use hsmm::{fit, FitOptions, Fitted, HsmmError, Recording, Topology};

/// A demo's positions and inputs, one row a step.
type Demo = (Vec<Vec<f64>>, Vec<Vec<f64>>);

/// Demos of a 3-level left-right process, of different lengths: positions
/// and an input that changes at every step (so that the durations are
/// conditioned anew at each step).
fn demos() -> Vec<Demo> {
    let mut r = Rng::new(21);
    (0..7)
        .map(|n| {
            let hold = [12 + 3 * n, 20 + n, 9 + 2 * (n % 3)];
            let mut x = Vec::new();
            for (level, d) in [0.0, 1.0, -0.5].into_iter().zip(hold) {
                x.extend((0..d).map(|_| vec![level + 0.02 * r.normal()]));
            }
            let u = (0..x.len())
                .map(|t| vec![0.3 * n as f64 + (t as f64 / 7.0).sin()])
                .collect();
            (x, u)
        })
        .collect()
}

/// The recordings of `demos`, with their inputs or without.
fn recordings(demos: &[Demo], inputs: bool) -> Vec<Recording> {
    demos
        .iter()
        .map(|(x, u)| {
            Recording::new(x.clone(), if inputs { u.clone() } else { Vec::new() }).unwrap()
        })
        .collect()
}

/// The fit with `threads` threads.
fn fit_with<D: FitDuration>(
    demos: &[Recording],
    options: &FitOptions,
    threads: usize,
) -> Fitted<Gaussian, D> {
    fit::<Gaussian, D>(demos, &options.clone().with_threads(threads).unwrap()).unwrap()
}

/// Equal as values and in every printed digit (`{:?}` of an `f64` is the
/// shortest string that reads back to its bits, `-0.0` included).
fn assert_same_bits<T: PartialEq + std::fmt::Debug>(a: &T, b: &T, what: &str) {
    assert!(a == b, "{what}: the models differ");
    assert_eq!(format!("{a:?}"), format!("{b:?}"), "{what}");
}

#[test]
fn the_model_has_the_same_bits_with_1_2_and_3_threads() {
    let demos = demos();
    let with_input = recordings(&demos, true);
    let gmm = FitOptions::new(3, 2, 0.04)
        .unwrap()
        .with_duration_components(2)
        .unwrap()
        .with_seed(4);
    let cases = [
        ("GMM durations, left-right", with_input.clone(), gmm.clone()),
        (
            "GMM durations, full",
            with_input.clone(),
            gmm.clone().with_topology(Topology::Full),
        ),
        ("lognormal durations", recordings(&demos, false), gmm),
    ];
    for (what, demos, options) in cases {
        let one = fit_with::<DurationKind>(&demos, &options, 1);
        assert!(one.history.len() > 1, "{what}: semi-Markov stage");
        assert!(!format!("{one:?}").contains("NaN"));
        for threads in [2, 3] {
            let many = fit_with::<DurationKind>(&demos, &options, threads);
            assert_same_bits(&one, &many, &format!("{what}, {threads} threads"));
        }
    }
    // The HMM (geometric durations).
    let options = FitOptions::new(3, 2, 0.04).unwrap();
    let one = fit_with::<Geometric>(&with_input, &options, 1);
    for threads in [2, 3] {
        let many = fit_with::<Geometric>(&with_input, &options, threads);
        assert_same_bits(&one, &many, &format!("HMM, {threads} threads"));
    }
}

#[test]
fn zero_threads_are_refused() {
    let options = FitOptions::new(3, 2, 0.04).unwrap();
    assert!(matches!(
        options.clone().with_threads(0),
        Err(HsmmError::InvalidOption {
            name: "threads",
            ..
        })
    ));
    assert_eq!(options.with_threads(3).unwrap().threads().get(), 3);
}
