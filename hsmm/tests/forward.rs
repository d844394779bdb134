//! The forward variable against an independent implementation of the conventions'
//! eq. (3), a brute-force sum over segmentations, and its invariants.
mod common;

use common::{model, normalise, reference_log_alpha, rows};
use duration::{DurationDistribution, DurationKind, DurationModel, GmmDuration, Lognormal};
use gauss::proptest::draw;
use gauss::{Gaussian, Gmm};
use hsmm::{
    forward, forward_rows, most_likely_state, Adhsmm, Filter, ForwardRows, HsmmError, Inputs,
    StateProbabilities,
};
use proptest::prelude::*;

/// [`forward_rows`] on tables, with an `each` that keeps nothing.
fn table_rows<E: hsmm::Emission, D: DurationModel>(
    model: &hsmm::Hsmm<E, D>,
    observations: Option<&[Vec<f64>]>,
    inputs: Option<&[Vec<f64>]>,
    steps: Option<usize>,
) -> Result<StateProbabilities, HsmmError> {
    let rows = ForwardRows {
        observations,
        inputs,
        steps,
        ..ForwardRows::default()
    };
    forward_rows(model, rows, &mut |_, _| {})
}

fn lognormal_chain(medians: &[f64], var: f64, cyclic: bool) -> Adhsmm {
    let k = medians.len();
    let mut prior = vec![0.0; k];
    prior[0] = 1.0;
    let mut a = vec![vec![0.0; k]; k];
    for (i, row) in a.iter_mut().enumerate() {
        if i + 1 < k {
            row[i + 1] = 1.0;
        } else if cyclic {
            row[0] = 1.0;
        }
    }
    let em = (0..k)
        .map(|i| Gaussian::from_slices(&[i as f64], &[0.2]).unwrap())
        .collect();
    let du = medians
        .iter()
        .map(|m| DurationKind::from(Lognormal::new(m.ln(), var).unwrap()))
        .collect();
    Adhsmm::new(prior, a, em, du).unwrap()
}

/// Runs the online filter and checks every step against the reference.
fn check_against_reference(
    model: &Adhsmm,
    obs: Option<&[Vec<f64>]>,
    inputs: &[Vec<f64>],
    steps: usize,
) -> Result<(), TestCaseError> {
    let reference = reference_log_alpha(model, obs, inputs, steps);
    let u = Inputs::from_table(Some(inputs), model.input_dim()).unwrap();
    let mut filter = Filter::new(model);
    let mut first_vanished = None;
    for (t, la) in reference.iter().enumerate() {
        let step = filter.step(obs.map(|o| o[t].as_slice()), u.at(t)).unwrap();
        match normalise(la) {
            Some(h) => {
                prop_assert!(
                    !step.vanished,
                    "step {t}: filter vanished, reference did not"
                );
                let sum: f64 = step.h.iter().sum();
                prop_assert!((sum - 1.0).abs() < 1e-12 && step.h.iter().all(|x| x.is_finite()));
                for (a, b) in step.h.iter().zip(&h) {
                    prop_assert!((a - b).abs() < 1e-8, "step {t}: {:?} vs {:?}", step.h, h);
                }
            }
            None => {
                prop_assert!(
                    step.vanished,
                    "step {t}: reference vanished, filter did not"
                );
                first_vanished.get_or_insert(t);
            }
        }
    }
    let batch = forward(model, obs, u, steps);
    match first_vanished {
        Some(s) => prop_assert_eq!(batch, Err(HsmmError::Vanished { step: s })),
        None => prop_assert_eq!(batch.unwrap().len(), steps),
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    /// conventions eq. (3) by an independent O(T^2 K^2) implementation, to 1e-8:
    /// lognormal and GMM durations, constant and time-varying inputs, with
    /// and without observations, left-right and full topologies.
    #[test]
    fn agrees_with_independent_eq3(
        (model, obs, inputs) in (1usize..=4, 1usize..=2, 0usize..=2, any::<bool>(), any::<bool>(), 5usize..=28)
            .prop_flat_map(|(k, e, input_dim, left_right, varying, steps)| (
                model(k, e, input_dim, left_right),
                rows(steps, e, 1.0),
                rows(if varying { steps } else { 1 }, input_dim.max(1), 1.0),
            )),
        with_obs in any::<bool>(),
    ) {
        let steps = obs.len();
        check_against_reference(&model, with_obs.then_some(obs.as_slice()), &inputs, steps)?;
    }

    /// Online filter = batch forward, bit for bit.
    #[test]
    fn online_equals_batch_bitwise(
        model in (1usize..=4, 0usize..=1).prop_flat_map(|(k, input_dim)| model(k, 2, input_dim, false)),
        obs in rows(60, 2, 1.0),
        inputs in rows(60, 1, 1.0),
        with_obs in any::<bool>(),
    ) {
        let steps = 60;
        let obs = with_obs.then_some(obs.as_slice());
        let u = Inputs::from_table(Some(&inputs), model.input_dim()).unwrap();
        let batch = forward(&model, obs, u, steps).unwrap();
        let mut filter = Filter::new(&model);
        for t in 0..steps {
            let step = filter.step(obs.map(|o| o[t].as_slice()), u.at(t)).unwrap();
            let bits: Vec<u64> = step.h.iter().map(|x| x.to_bits()).collect();
            let expected: Vec<u64> = batch.row(t).iter().map(|x| x.to_bits()).collect();
            prop_assert_eq!(bits, expected, "step {}", t);
        }
    }

    /// A single-state HSMM (self-transition kept as given) gives h = 1.
    #[test]
    fn single_state_gives_one(base in model(1, 2, 0, true), obs in rows(300, 2, 3.0), with_obs in any::<bool>()) {
        let model = Adhsmm::new(vec![1.0], vec![vec![1.0]], base.emissions().to_vec(), base.durations().to_vec()).unwrap();
        let h = forward(&model, with_obs.then_some(obs.as_slice()), Inputs::None, 300).unwrap();
        prop_assert!(h.rows().all(|row| row == [1.0]));
    }

    /// Left-right models with peaked durations visit the states in order.
    #[test]
    fn left_right_visits_states_in_order(
        medians in proptest::collection::vec(5.0f64..15.0, 2..=5),
        var in 0.001f64..0.02,
    ) {
        let k = medians.len();
        let model = lognormal_chain(&medians, var, false);
        let mut filter = Filter::new(&model);
        let mut last = 0;
        let mut seen = vec![false; k];
        loop {
            let step = filter.step(None, &[]).unwrap();
            if step.vanished { break; }
            let s = most_likely_state(step.h);
            prop_assert!(s >= last, "state {} after {}", s, last);
            seen[s] = true;
            last = s;
        }
        prop_assert!(seen.iter().all(|&v| v));
    }
}

/// `alpha_{t,i}` as the sum, over every segmentation of steps `0..=t` whose
/// last segment is in state i and ends at t, of `Pi prod a prod N^D prod N`
/// (each segment's duration conditioned on the input of its last step).
fn brute_force_alpha(
    model: &Adhsmm,
    obs: Option<&[Vec<f64>]>,
    inputs: &[Vec<f64>],
    steps: usize,
) -> Vec<Vec<f64>> {
    fn go(
        m: &Adhsmm,
        obs: Option<&[Vec<f64>]>,
        u: &dyn Fn(usize) -> Vec<f64>,
        start: usize,
        prev: Option<usize>,
        w: f64,
        alpha: &mut Vec<Vec<f64>>,
    ) {
        let k = m.num_states();
        for i in 0..k {
            let enter = prev.map_or(m.prior()[i], |j| m.transition()[j][i]);
            let mut emit = 1.0;
            for end in start..alpha.len() {
                emit *= obs.map_or(1.0, |o| m.emissions()[i].log_pdf(&o[end]).unwrap().exp());
                let dist = m.durations()[i].condition(&u(end)).unwrap();
                let d = end - start + 1;
                if d > dist.dmax() {
                    continue;
                }
                let w2 = w * enter * dist.log_weight(d).exp() * emit;
                alpha[end][i] += w2;
                go(m, obs, u, end + 1, Some(i), w2, alpha);
            }
        }
    }
    let u = |t: usize| inputs[t.min(inputs.len() - 1)].clone();
    let mut alpha = vec![vec![0.0; model.num_states()]; steps];
    go(model, obs, &u, 0, None, 1.0, &mut alpha);
    alpha
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// The forward variable is the sum over all segmentations (T <= 7, K <= 3).
    #[test]
    fn agrees_with_brute_force(
        (model, obs, inputs) in (1usize..=3, 0usize..=1, any::<bool>(), 1usize..=7)
            .prop_flat_map(|(k, input_dim, left_right, steps)| (
                model(k, 1, input_dim, left_right),
                rows(steps, 1, 1.0),
                rows(steps, 1, 1.0),
            )),
        with_obs in any::<bool>(),
    ) {
        let steps = obs.len();
        let obs = with_obs.then_some(obs.as_slice());
        let alpha = brute_force_alpha(&model, obs, &inputs, steps);
        let u = Inputs::from_table(Some(&inputs), model.input_dim()).unwrap();
        let mut filter = Filter::new(&model);
        for (t, a) in alpha.iter().enumerate() {
            let step = filter.step(obs.map(|o| o[t].as_slice()), u.at(t)).unwrap();
            let total: f64 = a.iter().sum();
            prop_assert_eq!(step.vanished, total == 0.0);
            if total > 0.0 {
                for (x, y) in step.h.iter().zip(a) {
                    prop_assert!((x - y / total).abs() < 1e-9, "step {}: {:?} vs {:?}", t, step.h, a);
                }
            }
        }
    }
}

/// With lognormal durations of tiny variance and no observations, the most
/// likely state switches at the medians exp(mu), then the mass vanishes.
#[test]
fn tiny_variance_switches_at_the_medians() {
    let medians = [7.0, 12.0, 5.0];
    let model = lognormal_chain(&medians, 1e-4, false);
    let mut filter = Filter::new(&model);
    for t in 0..24 {
        let step = filter.step(None, &[]).unwrap();
        let expected = if t < 7 {
            0
        } else if t < 19 {
            1
        } else {
            2
        };
        assert!(!step.vanished);
        assert_eq!(
            most_likely_state(step.h),
            expected,
            "step {t}: {:?}",
            step.h
        );
        assert!(step.h[expected] > 0.999);
    }
    let kept = filter.h().to_vec();
    let step = filter.step(None, &[]).unwrap();
    assert!(step.vanished && step.h == kept.as_slice());
    let err = forward(&model, None, Inputs::None, 30).unwrap_err();
    assert_eq!(err, HsmmError::Vanished { step: 24 });
    assert_eq!(
        err.to_string(),
        "step 24: forward variable vanished (every state outlasted its dmax)"
    );
}

/// The work budget stops a run once `sum_t sum_i min(dmax_i, t + 1)`
/// passes it, at the step that does, and a run within it is the run
/// without one.
#[test]
fn the_work_budget_stops_the_run_where_its_terms_pass_it() {
    // dmax = floor(exp(ln 1000 + 2 sqrt(0.01))) = 1221 for both states.
    let model = lognormal_chain(&[1000.0, 1000.0], 0.01, true);
    let terms = |t: usize| 2 * (t * (t + 1) / 2) as u64; // steps 0..t, min(dmax, s + 1) = s + 1
    let run = |max_terms, steps| {
        let rows = ForwardRows {
            steps: Some(steps),
            max_terms,
            ..ForwardRows::default()
        };
        forward_rows(&model, rows, &mut |_, _| {})
    };
    // The durations at step 0 (before any input) are those of every step.
    match run(terms(300), 1000) {
        Err(HsmmError::WorkBudget {
            step,
            max_terms,
            dmax,
        }) => {
            assert_eq!((step, max_terms), (300, terms(300)));
            assert_eq!(dmax, 1221.0);
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(
        run(terms(300), 300).unwrap(),
        table_rows(&model, None, None, Some(300)).unwrap()
    );
}

/// 200 000 steps without observations: finite rows summing to 1.
#[test]
fn long_run_stays_normalised() {
    let model = lognormal_chain(&[9.0, 14.0, 6.0], 0.05, true);
    let h = forward(&model, None, Inputs::None, 200_000).unwrap();
    for row in h.rows() {
        let s: f64 = row.iter().sum();
        assert!(row.iter().all(|x| x.is_finite()) && (s - 1.0).abs() < 1e-12);
    }
    // alpha_{t,i} is the probability that a visit of i ends at t; in a
    // cycle whose weights each sum to one, every state ends once a lap, so
    // after many laps (the phase spread out) h is uniform.
    for &x in h.row(199_999) {
        assert!((x - 1.0 / 3.0).abs() < 1e-3, "{:?}", h.row(199_999));
    }
}

/// Observations far from every state drive the running sums far from 0
/// (they are folded back into the history): still exact.
#[test]
fn unlikely_observations_keep_precision() {
    let steps = 40;
    let (model, obs, inputs) = draw(
        (
            model(3, 2, 1, false),
            rows(steps, 2, 12.0),
            rows(steps, 1, 1.0),
        ),
        7,
    );
    check_against_reference(&model, Some(&obs), &inputs, steps).unwrap();
}

/// A dmax that grows with the input beyond the online history is an error
/// naming the state and step; the batch API enlarges its history and stays
/// exact (the same bits as a filter given the full history).
#[test]
fn growing_dmax_beyond_the_history() {
    // log d = 0.01 u + 1.5: u from 0 to 700 takes dmax from ~5 to ~5000.
    let joint = Gaussian::from_slices(&[0.0, 1.5], &[1e4, 100.0, 100.0, 1.01]).unwrap();
    let d =
        DurationKind::from(GmmDuration::new(Gmm::new(vec![1.0], vec![joint]).unwrap()).unwrap());
    let g = Gaussian::from_slices(&[0.0], &[1.0]).unwrap();
    let model = Adhsmm::new(vec![1.0], vec![vec![1.0]], vec![g], vec![d]).unwrap();
    let steps = 700;
    let inputs: Vec<Vec<f64>> = (0..steps).map(|t| vec![t as f64]).collect();
    let mut small = Filter::with_history(&model, 20).unwrap();
    let mut failed = None;
    for (t, u) in inputs.iter().enumerate() {
        if let Err(e) = small.step(None, u) {
            failed = Some((t, e));
            break;
        }
    }
    let (t, e) = failed.expect("the small history must overflow");
    let HsmmError::HistoryExceeded {
        step,
        state,
        dmax,
        history,
    } = e
    else {
        panic!("unexpected {e}")
    };
    assert_eq!((step, state, history), (t, 0, 20));
    assert!(dmax > 20 && t >= 20);
    assert!(model.durations()[0].condition(&inputs[t]).unwrap().dmax() == dmax);
    let batch = table_rows(&model, None, Some(&inputs), None).unwrap();
    let mut full = Filter::with_history(&model, steps).unwrap();
    for (t, u) in inputs.iter().enumerate() {
        assert_eq!(full.step(None, u).unwrap().h, batch.row(t));
    }
    assert_rows_handed_over(&model, None, &inputs);
}

/// `forward_rows` hands over every row as computed, in order (from
/// step 0 again after a restart), and the last run's rows are the result.
fn assert_rows_handed_over<E: hsmm::Emission, D: DurationModel>(
    model: &hsmm::Hsmm<E, D>,
    obs: Option<&[Vec<f64>]>,
    inputs: &[Vec<f64>],
) {
    let mut seen: Vec<Vec<f64>> = Vec::new();
    let mut each = |t: usize, h: &[f64]| {
        if t == 0 {
            seen.clear();
        }
        assert_eq!(t, seen.len(), "rows handed over in order");
        seen.push(h.to_vec());
    };
    let rows = ForwardRows {
        observations: obs,
        inputs: Some(inputs),
        ..ForwardRows::default()
    };
    let batch = forward_rows(model, rows, &mut each).unwrap();
    assert_eq!(seen.len(), batch.len());
    for (t, row) in seen.iter().enumerate() {
        assert_eq!(row.as_slice(), batch.row(t));
    }
}

#[test]
fn rows_are_handed_over_as_computed() {
    let steps = 60;
    let (model, obs, inputs) = draw(
        (
            model(3, 2, 1, false),
            rows(steps, 2, 1.0),
            rows(steps, 1, 1.0),
        ),
        11,
    );
    assert_rows_handed_over(&model, Some(&obs), &inputs);
}

#[test]
fn bad_arguments_are_errors_and_leave_the_filter_usable() {
    let (model, ln, obs, u3) = draw(
        (
            model(2, 2, 1, false),
            model(2, 1, 0, true),
            rows(5, 2, 1.0),
            rows(3, 1, 1.0),
        ),
        3,
    );
    let mut f = Filter::new(&model);
    assert!(matches!(
        f.step(Some(&[1.0]), &[0.0]),
        Err(HsmmError::Dimension { .. })
    ));
    assert!(matches!(
        f.step(None, &[]),
        Err(HsmmError::Dimension { .. })
    ));
    assert!(matches!(
        f.step(None, &[f64::NAN]),
        Err(HsmmError::NonFinite { .. })
    ));
    let e = f.step(Some(&[f64::INFINITY, 0.0]), &[0.0]).unwrap_err();
    assert_eq!(e.to_string(), "step 0: observation: not finite");
    assert_eq!(f.steps(), 0);
    f.step(Some(&[0.1, 0.2]), &[0.5]).unwrap();
    let e = f.step(Some(&[0.1, 0.2, 0.3]), &[0.5]).unwrap_err();
    assert_eq!(e.to_string(), "step 1: observation: 3 values, expected 2");
    assert!(Filter::with_history(&model, 0).is_err());
    // forward_rows: the length and the tables must agree.
    assert!(table_rows(&model, Some(&obs), Some(&u3), None).is_err());
    assert!(table_rows(&model, Some(&obs), Some(&u3[..1]), Some(4)).is_err());
    assert!(table_rows(&model, None, None, Some(4)).is_err());
    assert_eq!(
        table_rows(&model, Some(&obs), Some(&u3[..1]), None)
            .unwrap()
            .len(),
        5
    );
    // Without observations, several input rows set the length; a step
    // count must agree with them.
    assert!(table_rows(&model, None, Some(&u3), Some(8)).is_err());
    assert_eq!(
        table_rows(&model, None, Some(&u3), Some(3)),
        table_rows(&model, None, Some(&u3), None)
    );
    assert_eq!(
        table_rows(&model, None, Some(&u3[..1]), Some(8))
            .unwrap()
            .len(),
        8
    );
    // A lognormal model reads no input.
    assert_eq!(table_rows(&ln, None, None, Some(3)).unwrap().len(), 3);
    assert_eq!(table_rows(&ln, None, Some(&u3), None).unwrap().len(), 3);
}

#[test]
fn a_predictor_copied_with_clone_from_runs_ahead_like_the_filter() {
    let (model, inputs) = draw((model(3, 2, 1, true), rows(40, 1, 1.0)), 77);
    let mut filter = Filter::new(&model);
    let mut predictor = Filter::new(&model);
    for t in 0..30 {
        filter.step(None, &inputs[t]).unwrap();
        predictor.clone_from(&filter);
        // Run both ahead on the same inputs: the copy behaves as the original.
        let mut original = filter.clone();
        for u in &inputs[t + 1..t + 6] {
            let a = original.step(None, u).unwrap().h.to_vec();
            let b = predictor.step(None, u).unwrap().h.to_vec();
            assert_eq!(a, b, "step {t}");
        }
    }
}
