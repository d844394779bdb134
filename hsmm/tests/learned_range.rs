//! The learned range of each duration ([`hsmm::with_learned_ranges`]) and
//! the online filter's report of a clamped input.

use duration::{DurationDistribution, DurationKind, DurationModel};
use gauss::{Gaussian, Rng};
use hsmm::learn::visits;
use hsmm::{fit, with_learned_ranges, Filter, FitOptions, Fitted, Recording};

/// The input of step `t` of a demonstration of `n` steps for `u`: it
/// drifts by +-0.1 over the demonstration.
fn input(u: f64, t: usize, n: usize) -> f64 {
    u - 0.1 + 0.2 * t as f64 / n as f64
}

const INPUTS: [f64; 6] = [0.5, 1.0, 1.5, 2.0, 2.5, 0.8];

/// Three left-right levels, the middle one held `10 + 10 u` steps.
fn demos() -> Vec<Recording> {
    let mut r = Rng::new(3);
    INPUTS
        .iter()
        .map(|&u| {
            let hold = (10.0 + 10.0 * u) as usize;
            let x: Vec<f64> = std::iter::repeat_n(0.0, 12)
                .chain(std::iter::repeat_n(1.0, hold))
                .chain(std::iter::repeat_n(2.0, 12))
                .collect();
            let n = x.len();
            let positions = x.iter().map(|x| vec![x + 0.01 * r.normal()]).collect();
            let inputs = (0..n).map(|t| vec![input(u, t, n)]).collect();
            Recording::new(positions, inputs).unwrap()
        })
        .collect()
}

fn fitted(demos: &[Recording]) -> Fitted<Gaussian, DurationKind> {
    let options = FitOptions::new(3, 1, 0.04).unwrap().with_seed(1);
    with_learned_ranges(
        fit::<Gaussian, DurationKind>(demos, &options).unwrap(),
        demos,
    )
    .unwrap()
}

#[test]
fn each_state_records_the_inputs_and_lengths_of_its_visits() {
    let demos = demos();
    let f = fitted(&demos);
    for (i, d) in f.model.durations().iter().enumerate() {
        let (mut u, mut log_d) = (
            [f64::INFINITY, f64::NEG_INFINITY],
            [f64::INFINITY, f64::NEG_INFINITY],
        );
        for ((path, rec), &u0) in f.segmentations.iter().zip(&demos).zip(&INPUTS) {
            for v in visits(path).into_iter().filter(|v| v.state == i) {
                let l = (v.len as f64).ln();
                log_d = [log_d[0].min(l), log_d[1].max(l)];
                for t in v.start..v.start + v.len {
                    let x = input(u0, t, rec.len());
                    u = [u[0].min(x), u[1].max(x)];
                }
            }
        }
        let r = d.learned_range().expect("fit records the range");
        assert_eq!((r.log_d(), r.input()), (log_d, &[u][..]), "state {i}");
    }
    // The segmentations must be those of the recordings.
    let options = FitOptions::new(3, 1, 0.04).unwrap().with_seed(1);
    let raw = fit::<Gaussian, DurationKind>(&demos, &options).unwrap();
    assert!(with_learned_ranges(raw, &demos[..2]).is_err());
}

#[test]
fn the_filter_says_when_it_clamped_an_input() {
    let f = fitted(&demos());
    let model = f.model.hsmm();
    let mut filter = Filter::new(model);
    assert!(!filter.step(None, &[1.2]).unwrap().clamped);
    let far = filter.step(None, &[1e300]).unwrap();
    assert!(far.clamped);
    assert!(filter.durations().iter().any(DurationDistribution::clamped));
    // Clamped to the bound: the distribution of the bound itself.
    for (d, got) in model.durations().iter().zip(filter.durations()) {
        let [_, hi] = d.learned_range().unwrap().input_bounds(0).unwrap();
        let at = d.condition(&[hi]).unwrap();
        assert_eq!((got.mu(), got.var()), (at.mu(), at.var()));
    }
    assert!(!filter.step(None, &[1.2]).unwrap().clamped);
}
