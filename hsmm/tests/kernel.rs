//! The linear-space kernel of eq. (3) against the log-space reference and
//! The conventions' eq. (3) written out, to 1e-10 relative: long runs, outlier
//! observations, dmax = 1, K = 1; underflow never reads as a vanished
//! forward variable, and a vanished one is still detected.
mod common;

use common::{model as random_model, normalise, reference_log_alpha, rows};
use duration::{DurationKind, Lognormal};
use gauss::Gaussian;
use hsmm::filter::Kernel;
use hsmm::{forward, Adhsmm, Filter, HsmmError, Inputs};
use proptest::prelude::*;

/// `a` and `b` agree to 1e-10 relative (entries both below 1e-290, where no
/// double keeps its relative precision, agree by being tiny).
fn close(a: &[f64], b: &[f64]) -> bool {
    a.iter()
        .zip(b)
        .all(|(&x, &y)| (x - y).abs() <= 1e-10 * x.abs().max(y.abs()) || x.max(y) < 1e-290)
}

/// Steps both kernels over `steps` and checks every row, and the reference
/// of eq. (3) where given; returns the step at which both vanished, if any.
fn both_kernels(
    model: &Adhsmm,
    obs: Option<&[Vec<f64>]>,
    inputs: &[Vec<f64>],
    steps: usize,
    reference: Option<&[Vec<f64>]>,
) -> Result<Option<usize>, TestCaseError> {
    let u = Inputs::from_table(Some(inputs), model.input_dim()).unwrap();
    let mut lin = Filter::new(model);
    let mut log = Filter::new(model).with_kernel(Kernel::Log);
    let mut vanished = None;
    for t in 0..steps {
        let o = obs.map(|o| o[t].as_slice());
        let a = lin.step(o, u.at(t)).unwrap();
        let b = log.step(o, u.at(t)).unwrap();
        prop_assert_eq!(a.vanished, b.vanished, "step {}", t);
        prop_assert!(close(a.h, b.h), "step {}: {:?} vs {:?}", t, a.h, b.h);
        if let Some(r) = reference {
            match normalise(&r[t]) {
                Some(h) => prop_assert!(close(a.h, &h), "step {}: {:?} vs {:?}", t, a.h, h),
                None => prop_assert!(a.vanished, "step {}", t),
            }
        }
        if a.vanished {
            vanished.get_or_insert(t);
        }
    }
    Ok(vanished)
}

/// Lognormal durations `(mu, var)`, one-dimensional emissions at `means`.
fn model(prior: Vec<f64>, a: Vec<Vec<f64>>, means: &[f64], durations: &[(f64, f64)]) -> Adhsmm {
    let em = means
        .iter()
        .map(|&m| Gaussian::from_slices(&[m], &[0.2]).unwrap())
        .collect();
    let du = durations
        .iter()
        .map(|&(mu, var)| DurationKind::from(Lognormal::new(mu, var).unwrap()))
        .collect();
    Adhsmm::new(prior, a, em, du).unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// Random models (K = 1..4, lognormal and GMM durations, inputs varying
    /// or not): linear = log = eq. (3) written out, to 1e-10 relative, with
    /// ordinary and outlier observations.
    #[test]
    fn linear_agrees_with_log_and_eq3(
        (model, obs, inputs, obs_scale) in (
            1usize..=4,
            0usize..=1,
            any::<bool>(),
            prop_oneof![Just(0.0), Just(1.0), Just(30.0)],
            any::<bool>(),
            5usize..=24,
        )
            .prop_flat_map(|(k, input_dim, left_right, scale, varying, steps)| (
                random_model(k, 2, input_dim, left_right),
                rows(steps, 2, scale),
                rows(if varying { steps } else { 1 }, 1, 1.0),
                Just(scale),
            )),
    ) {
        let steps = obs.len();
        let obs = (obs_scale > 0.0).then_some(obs.as_slice());
        let reference = reference_log_alpha(&model, obs, &inputs, steps);
        both_kernels(&model, obs, &inputs, steps, Some(&reference))?;
    }

    /// dmax = 1 everywhere (an HMM-like chain of one-step visits) and K = 1.
    #[test]
    fn dmax_one_and_a_single_state(obs in rows(30, 1, 3.0), with_obs in any::<bool>(), mu in -1.0f64..3.0) {
        let obs = with_obs.then_some(obs.as_slice());
        let third = 1.0 / 3.0;
        let full = vec![vec![0.0, 0.5, 0.5], vec![0.5, 0.0, 0.5], vec![0.5, 0.5, 0.0]];
        let short = model(vec![third; 3], full, &[0.0, 1.0, 2.0], &[(-1.0, 0.01); 3]);
        let reference = reference_log_alpha(&short, obs, &[vec![]], 30);
        prop_assert_eq!(both_kernels(&short, obs, &[vec![]], 30, Some(&reference))?, None);
        let single = model(vec![1.0], vec![vec![1.0]], &[0.5], &[(mu, 0.05)]);
        let reference = reference_log_alpha(&single, obs, &[vec![]], 30);
        both_kernels(&single, obs, &[vec![]], 30, Some(&reference))?;
    }
}

/// 10^6 steps (a cycle, with and without observations): the kernels agree
/// at every step.
#[test]
fn a_million_steps() {
    let a = vec![
        vec![0.0, 1.0, 0.0],
        vec![0.0, 0.0, 1.0],
        vec![1.0, 0.0, 0.0],
    ];
    let m = model(
        vec![1.0, 0.0, 0.0],
        a,
        &[0.0, 1.0, 2.0],
        &[(9f64.ln(), 0.05), (14f64.ln(), 0.05), (6f64.ln(), 0.05)],
    );
    let steps = 1_000_000;
    let obs: Vec<Vec<f64>> = (0..steps)
        .map(|t| vec![2.0 * (t as f64 * 0.7).sin() + (t as f64 * 0.013).cos()])
        .collect();
    for o in [None, Some(obs.as_slice())] {
        assert_eq!(both_kernels(&m, o, &[vec![]], steps, None).unwrap(), None);
    }
    let h = forward(&m, None, Inputs::None, steps).unwrap();
    assert!(h.row(steps - 1).iter().all(|x| x.is_finite()));
}

/// A state holding e^-1000 of the mass (below any double) is the only one
/// left once the dominant state outlasts its dmax: the kernels agree that
/// h = [0, 1, 0] and [0, 0, 1], not that the forward variable vanished.
#[test]
fn underflow_is_not_vanishing() {
    // State 0: dominant, final, dmax 3. State 1: prior 1e-300, long.
    // State 2: entered from state 1 only (so through an underflowed h_1).
    let a = vec![vec![0.0; 3], vec![0.0, 0.0, 1.0], vec![0.0; 3]];
    let m = model(
        vec![1.0, 1e-300, 0.0],
        a,
        &[0.0, 30.0, 30.0],
        &[(0.5, 0.1), (1.0, 0.01), (3.0, 0.1)],
    );
    // Observations at state 0's mean: the others are e^-2250 less likely per step.
    let obs = vec![vec![0.0]; 3];
    let steps = 8;
    let rows: Vec<Vec<f64>> = (0..steps)
        .map(|t| obs.get(t).cloned().unwrap_or(vec![30.0]))
        .collect();
    let reference = reference_log_alpha(&m, Some(&rows), &[vec![]], steps);
    assert_eq!(
        both_kernels(&m, Some(&rows), &[vec![]], steps, Some(&reference)).unwrap(),
        None
    );
    let h = forward(&m, Some(&rows), Inputs::None, steps).unwrap();
    assert_eq!(h.row(0)[1], 0.0, "h_1 underflows at step 0");
    assert!(h.row(3)[1] + h.row(3)[2] > 0.999_999, "{:?}", h.row(3));
}

/// A forward variable that really vanishes is reported at the same step by
/// both kernels, with or without (outlier) observations.
#[test]
fn vanishing_is_detected() {
    let a = vec![vec![0.0, 1.0], vec![0.0, 0.0]];
    let m = model(
        vec![1.0, 0.0],
        a,
        &[0.0, 1.0],
        &[(5f64.ln(), 1e-4), (3f64.ln(), 1e-4)],
    );
    let obs = vec![vec![400.0]; 12];
    for o in [None, Some(obs.as_slice())] {
        let reference = reference_log_alpha(&m, o, &[vec![]], 12);
        let first = both_kernels(&m, o, &[vec![]], 12, Some(&reference)).unwrap();
        assert_eq!(first, Some(8));
        assert_eq!(
            forward(&m, o, Inputs::None, 12),
            Err(HsmmError::Vanished { step: 8 })
        );
    }
}
