//! Learning from demonstrations and the reproduction state sequence.
mod common;

use duration::{DurationDistribution, DurationKind, DurationModel, Geometric, GmmDuration};
use gauss::{Gaussian, Gmm, Rng};
use hsmm::{fit, reproduction_states, End, FitOptions, HsmmError, Recording, Topology};

/// A demo of a left-right process: state i held `durations[i]` steps at
/// level `levels[i]` (reached by a linear ramp of `ramp` steps), with noise;
/// input `u` for every row.
fn piecewise_demo(
    r: &mut Rng,
    levels: &[f64],
    durations: &[usize],
    u: f64,
    noise: f64,
    ramp: usize,
) -> Recording {
    let mut x: Vec<f64> = Vec::new();
    for (&level, &d) in levels.iter().zip(durations) {
        let from = x.last().copied().unwrap_or(level);
        for s in 0..d {
            let a = ((s + 1) as f64 / ramp as f64).min(1.0);
            x.push(from + a * (level - from) + noise * r.normal());
        }
    }
    let n = x.len();
    Recording::new(x.into_iter().map(|v| vec![v]).collect(), vec![vec![u]; n]).unwrap()
}

/// Demonstrations sampled from a known ADHSMM: 3 left-right states whose
/// log-durations are `c_i + s_i u + noise`; `fit` recovers the slopes.
#[test]
fn fit_recovers_the_duration_dependence_on_the_input() {
    let mut r = Rng::new(11);
    let intercept = [2.3, 2.0, 2.5];
    let slope = [0.0, 0.3, -0.1];
    // The known model's durations: one joint Gaussian per state over [u, log d].
    let truth: Vec<GmmDuration> = (0..3)
        .map(|i| {
            let (vu, s) = (2.0, slope[i]);
            let cov = [vu, s * vu, s * vu, s * s * vu + 0.003];
            let g = Gaussian::from_slices(&[3.0, intercept[i] + s * 3.0], &cov).unwrap();
            GmmDuration::new(Gmm::new(vec![1.0], vec![g]).unwrap()).unwrap()
        })
        .collect();
    let mut demos = Vec::new();
    let mut truth_d = Vec::new();
    for n in 0..15 {
        let u = 1.0 + (n % 5) as f64;
        let d: Vec<usize> = truth
            .iter()
            .map(|t| {
                let c = t.condition(&[u]).unwrap();
                (c.mu() + c.var().sqrt() * r.normal())
                    .exp()
                    .round()
                    .max(1.0) as usize
            })
            .collect();
        truth_d.push(d.clone());
        demos.push(piecewise_demo(&mut r, &[0.0, 1.0, 2.0], &d, u, 0.01, 1));
    }
    let opts = FitOptions::new(3, 1, 0.04).unwrap().with_seed(1);
    let fitted = fit::<Gaussian, DurationKind>(&demos, &opts).unwrap();
    for (p, d) in fitted.segmentations.iter().zip(&truth_d) {
        let lens: Vec<usize> = hsmm::learn::visits(p).iter().map(|v| v.len).collect();
        assert_eq!(&lens, d, "the segmentation recovers the sampled durations");
    }
    assert_eq!(fitted.report.visits, vec![15, 15, 15]);
    let model = fitted.model.hsmm().clone();
    for i in 0..3 {
        let lo = model.durations()[i].condition(&[1.0]).unwrap().mu();
        let hi = model.durations()[i].condition(&[5.0]).unwrap().mu();
        let est = (hi - lo) / 4.0;
        assert!(
            (est - slope[i]).abs() < 0.05,
            "state {i}: slope {est} vs {}",
            slope[i]
        );
        let mid = model.durations()[i].condition(&[3.0]).unwrap().mu();
        assert!(
            (mid - (intercept[i] + 3.0 * slope[i])).abs() < 0.1,
            "state {i}: {mid}"
        );
    }
    assert_eq!(model.transition()[0], vec![0.0, 1.0, 0.0]);
    assert!(model.is_final(2) && model.prior() == [1.0, 0.0, 0.0]);
    let training = &fitted.report;
    assert_eq!(training.states, 3);
    assert_eq!(training.topology, Topology::LeftRight);
    assert!(training.log_likelihood.is_finite());
    // Scoring the demonstrations gives the likelihood the EM reports.
    let mut total = 0.0;
    for (demo, path) in demos.iter().zip(&fitted.segmentations) {
        let rows = hsmm::score::recording_rows(&fitted.model, demo).unwrap();
        let (obs, u) = (&rows.observations, hsmm::Inputs::Rows(&rows.inputs));
        let s = hsmm::score(&model, obs, u, hsmm::Ending::Complete, u64::MAX).unwrap();
        let d = hsmm::decode(&model, obs, u, hsmm::Ending::Complete, u64::MAX).unwrap();
        assert!((d.log_likelihood - s.log_likelihood).abs() < 1e-9 * s.log_likelihood.abs());
        assert_eq!(&d.states, path, "decoding is the fit's segmentation");
        total += s.log_likelihood;
    }
    let ll = training.log_likelihood;
    assert!((total - ll).abs() < 1e-9 * ll.abs(), "{total} vs {ll}");
}

/// Pouring-like demos: rotate, hold the tilt longer for a heavier bottle,
/// rotate back, rest. Input = the bottle's weight, constant per demo.
fn pouring_demos(r: &mut Rng) -> (Vec<Recording>, Vec<(f64, usize)>) {
    let mut demos = Vec::new();
    let mut lengths = Vec::new();
    for &w in &[0.2, 1.0] {
        for rep in 0..3 {
            let jitter = rep as i64 - 1;
            let rise = (15 + jitter) as usize;
            let hold = (25.0 + 60.0 * w) as i64 + 2 * jitter;
            let back = (15 - jitter) as usize;
            let rest = 12;
            let mut x = Vec::new();
            for s in 0..rise {
                x.push(1.5 * (s + 1) as f64 / rise as f64);
            }
            x.extend(std::iter::repeat_n(1.5, hold as usize));
            for s in 0..back {
                x.push(1.5 * (1.0 - (s + 1) as f64 / back as f64));
            }
            x.extend(std::iter::repeat_n(0.0, rest));
            let rows: Vec<Vec<f64>> = x.iter().map(|v| vec![v + 0.003 * r.normal()]).collect();
            lengths.push((w, rows.len()));
            let n = rows.len();
            demos.push(Recording::new(rows, vec![vec![w]; n]).unwrap());
        }
    }
    (demos, lengths)
}

#[test]
fn pouring_reproduction_lasts_between_the_demonstrations() {
    let mut r = Rng::new(5);
    let (demos, lengths) = pouring_demos(&mut r);
    let opts = FitOptions::new(4, 2, 0.04).unwrap();
    let fitted = fit::<Gaussian, DurationKind>(&demos, &opts).unwrap();
    let model = fitted.model.hsmm().clone();
    let run = |w: f64| reproduction_states(&model, Some(&[vec![w]]), None).unwrap();
    let (light, mid, heavy) = (run(0.2), run(0.6), run(1.0));
    let light_max = lengths
        .iter()
        .filter(|l| l.0 < 0.5)
        .map(|l| l.1)
        .max()
        .unwrap();
    let heavy_min = lengths
        .iter()
        .filter(|l| l.0 > 0.5)
        .map(|l| l.1)
        .min()
        .unwrap();
    let n = mid.states.len();
    assert!(
        light_max < n && n < heavy_min,
        "{light_max} < {n} < {heavy_min}?"
    );
    assert!(light.states.len() < n && n < heavy.states.len());
    assert_eq!(mid.end, End::Final { state: 3 });
    assert!(mid.states.windows(2).all(|w| w[0] <= w[1]));
    // With a step count: exactly that many, the last state held.
    let fixed = reproduction_states(&model, Some(&[vec![0.6]]), Some(400)).unwrap();
    assert_eq!(fixed.states.len(), 400);
    assert!(matches!(fixed.end, End::Length { vanished: Some(_) }));
    assert_eq!(fixed.states[..n], mid.states[..]);
    assert_eq!(*fixed.states.last().unwrap(), 3);
    // Several input rows set the length.
    let rows = vec![vec![0.6]; 50];
    assert_eq!(
        reproduction_states(&model, Some(&rows), None)
            .unwrap()
            .states
            .len(),
        50
    );
    assert!(reproduction_states(&model, None, None).is_err());
    assert!(reproduction_states(&model, Some(&[vec![0.6]]), Some(0)).is_err());
}

#[test]
fn fit_is_deterministic() {
    let mut r = Rng::new(9);
    let (demos, _) = pouring_demos(&mut r);
    for topology in [Topology::LeftRight, Topology::Full] {
        let opts = FitOptions::new(4, 2, 0.04)
            .unwrap()
            .with_topology(topology)
            .with_seed(3);
        let a = fit::<Gaussian, DurationKind>(&demos, &opts).unwrap();
        let b = fit::<Gaussian, DurationKind>(&demos, &opts).unwrap();
        assert_eq!(a, b);
        assert!(!format!("{a:?}").contains("NaN"));
    }
}

#[test]
fn lognormal_durations_without_input() {
    let mut r = Rng::new(2);
    let demos: Vec<Recording> = (0..4)
        .map(|n| {
            let d = [10 + n, 20 - n, 8];
            let demo = piecewise_demo(&mut r, &[0.0, 1.0, -1.0], &d, 0.0, 0.01, 3);
            let pos: Vec<Vec<f64>> = demo.observations(gauss::NbDeriv::ONE, 0.1);
            Recording::new(pos, Vec::new()).unwrap()
        })
        .collect();
    let fitted =
        fit::<Gaussian, DurationKind>(&demos, &FitOptions::new(3, 3, 0.1).unwrap()).unwrap();
    assert_eq!(fitted.model.input_dim(), 0);
    let model = fitted.model.hsmm().clone();
    // The last state is always visited for 8 - 2 steps (nb_deriv = 3 drops two rows):
    // the variance floor keeps dmax at or above it.
    let last = model.durations()[2].condition(&[]).unwrap();
    assert!(duration::DurationDistribution::dmax(&last) >= 6);
    let rep = reproduction_states(&model, None, None).unwrap();
    assert!(matches!(rep.end, End::Final { state: 2 }));
}

#[test]
fn the_geometric_hmm_is_fitted_and_reproduced_like_the_others() {
    let mut r = Rng::new(2);
    let demos: Vec<Recording> = (0..4)
        .map(|n| {
            piecewise_demo(
                &mut r,
                &[0.0, 1.0, -1.0],
                &[10 + n, 20 - n, 8],
                0.0,
                0.01,
                3,
            )
        })
        .collect();
    let opts = FitOptions::new(3, 2, 0.1).unwrap();
    let fitted = fit::<Gaussian, Geometric>(&demos, &opts).unwrap();
    let model = fitted.model.hsmm();
    // The semi-Markov EM refits the geometric durations too: its objective
    // never falls, and state 0's mean duration 1 / (1 - stay) is that of its
    // visits, 10..=13 steps (minus the ramp).
    let h = &fitted.history;
    assert!(h.len() > 1, "{h:?}");
    assert!(
        h.windows(2).all(|w| w[1] >= w[0] - 1e-9 * w[0].abs()),
        "{h:?}"
    );
    let mean0 = 1.0 / (1.0 - model.durations()[0].stay());
    assert!((9.0..14.0).contains(&mean0), "{mean0}");
    // The natural end holds the final state for its geometric median.
    let rep = reproduction_states(model, None, None).unwrap();
    assert!(matches!(rep.end, End::Final { state: 2 }), "{:?}", rep.end);
    let median = model.durations()[2].condition(&[]).unwrap().median_steps();
    let held = rep.states.iter().rev().take_while(|&&s| s == 2).count();
    assert_eq!(held, median);
    // The same HMM initialisation as the lognormal fit: Baum-Welch does not
    // depend on D.
    let ln = fit::<Gaussian, DurationKind>(&demos, &opts).unwrap();
    assert_eq!(ln.report.hmm_iterations, fitted.report.hmm_iterations);
    assert_eq!(
        ln.report.hmm_log_likelihood,
        fitted.report.hmm_log_likelihood
    );
}

#[test]
fn too_little_data_says_what_is_missing() {
    let mut r = Rng::new(4);
    let demo = |r: &mut Rng, n: usize| piecewise_demo(r, &[0.0, 1.0], &[n, n], 1.0, 0.01, 3);
    let opts = FitOptions::new(2, 3, 0.1).unwrap();
    let short = Recording::new(vec![vec![0.0], vec![1.0]], Vec::new()).unwrap();
    let e = fit::<Gaussian, DurationKind>(std::slice::from_ref(&short), &opts).unwrap_err();
    assert_eq!(e.to_string(), "demo 0: 2 rows, fewer than nb_deriv = 3");
    let e = fit::<Gaussian, DurationKind>(
        &[demo(&mut r, 1), short],
        &FitOptions::new(2, 2, 0.1).unwrap(),
    )
    .unwrap_err();
    assert!(e.to_string().starts_with("demo 1:"), "{e}");
    let tiny = Recording::new(vec![vec![0.0], vec![1.0], vec![2.0]], Vec::new()).unwrap();
    let e =
        fit::<Gaussian, DurationKind>(&[tiny], &FitOptions::new(5, 1, 0.1).unwrap()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "3 observations in all, fewer than the K = 5 states need"
    );
    // Two demos, so every state has two visits: three duration components are too many.
    let two = [demo(&mut r, 10), demo(&mut r, 12)];
    let opts = FitOptions::new(2, 2, 0.1)
        .unwrap()
        .with_duration_components(3)
        .unwrap();
    let e = fit::<Gaussian, DurationKind>(&two, &opts).unwrap_err();
    assert!(matches!(e, HsmmError::DurationFit { state: 0, .. }), "{e}");
    assert!(
        e.to_string()
            .starts_with("state 0: duration model: too few"),
        "{e}"
    );
    // Options are checked once, when built.
    assert!(FitOptions::new(0, 1, 0.1).is_err());
    assert!(FitOptions::new(2, 4, 0.1).is_err());
    assert!(FitOptions::new(2, 1, 0.0).is_err());
    assert!(FitOptions::new(2, 1, 0.1)
        .unwrap()
        .with_duration_components(0)
        .is_err());
    assert!(FitOptions::new(2, 1, 0.1)
        .unwrap()
        .with_regularization(0.0, 0.0, 0.1)
        .is_err());
    assert!("diagonal".parse::<Topology>().is_err());
    assert_eq!("full".parse::<Topology>().unwrap(), Topology::Full);
}

#[test]
fn demo_from_a_table_splits_inputs_and_positions() {
    let t = csv_table::Table::parse("x,w,y\n1,5,2\n3,5,4\n", "d.csv").unwrap();
    let d = Recording::from_table(&t, &["w"]).unwrap();
    assert_eq!((d.position_dim(), d.input_dim(), d.len()), (2, 1, 2));
    assert_eq!(
        d.observations(gauss::NbDeriv::TWO, 0.5),
        vec![vec![1.0, 2.0, 4.0, 4.0]]
    );
    assert!(Recording::from_table(&t, &["z"]).is_err());
}

/// The work bound: a fit counts the duration terms of its E-steps, keeps
/// the best model so far when the next one would pass the bound, and fails
/// when not even the first fits under it.
#[test]
fn the_work_bound_stops_the_semi_markov_em() {
    let mut r = Rng::new(3);
    let demos: Vec<Recording> = (0..3)
        .map(|n| {
            piecewise_demo(
                &mut r,
                &[0.0, 1.0, -1.0],
                &[12 + n, 20 - n, 9],
                0.0,
                0.02,
                3,
            )
        })
        .map(|d| Recording::new(d.observations(gauss::NbDeriv::ONE, 0.1), Vec::new()).unwrap())
        .collect();
    let opts = FitOptions::new(3, 2, 0.1).unwrap().with_threads(1).unwrap();
    let free = fit::<Gaussian, DurationKind>(&demos, &opts).unwrap();
    let used = free.report.duration_terms;
    assert!(used > 0 && !free.report.stopped_on_work_bound);
    // The same fit under exactly its own work: the same model.
    let exact = fit::<Gaussian, DurationKind>(&demos, &opts.clone().with_max_terms(used)).unwrap();
    assert_eq!(exact.model, free.model);
    // Under half: the starts after the first cut short, and said so.
    let half =
        fit::<Gaussian, DurationKind>(&demos, &opts.clone().with_max_terms(used / 2)).unwrap();
    assert!(half.report.stopped_on_work_bound, "{half}");
    assert!(half.report.duration_terms <= used / 2);
    assert!(
        half.to_string()
            .contains("the other starts stopped at the work bound"),
        "{half}"
    );
    // Under one term: no model at all; the error gives the first E-step's work.
    let e = fit::<Gaussian, DurationKind>(&demos, &opts.clone().with_max_terms(1)).unwrap_err();
    let HsmmError::FitWorkBudget {
        max_terms: 1,
        used: 0,
        e_step,
    } = e
    else {
        panic!("{e}");
    };
    // Room for one E-step and a half: the first start's model as it began.
    let one = fit::<Gaussian, DurationKind>(&demos, &opts.with_max_terms(e_step * 3 / 2)).unwrap();
    assert!(one.report.stopped_on_work_bound && !one.report.converged);
    assert_eq!(
        (one.report.iterations, one.report.duration_terms),
        (0, e_step)
    );
    assert!(one
        .to_string()
        .contains("(stopped: the next E-step would pass the work bound"));
}
