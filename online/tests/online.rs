//! The online controller: the same commands as the pipeline written out by
//! hand, conventions section 3's followed state, the natural end, a vanished
//! forward variable, and refused arguments.

mod common;
use duration::{DurationKind, Lognormal};
use gauss::Gaussian;
use hsmm::reproduce::NaturalEnd;
use hsmm::{most_likely_state, Adhsmm, Filter};
use lqr::{Controller, DoubleIntegrator, LqrTracker, Reference};
use online::{OnlineController, OnlineError, OnlineOptions};
use trajectory::RecedingHorizon;

/// Two states over `[x, dx]` (D = 1) at 0 and 1, each held about `steps`.
fn two_states(transition: [[f64; 2]; 2], steps: f64) -> Adhsmm {
    let g = |m: f64| Gaussian::from_slices(&[m, 0.0], &[1e-3, 0.0, 0.0, 1.0]).unwrap();
    let d = || DurationKind::from(Lognormal::new(steps.ln(), 0.01).unwrap());
    let transition = transition.iter().map(|r| r.to_vec()).collect();
    Adhsmm::new(
        vec![1.0, 0.0],
        transition,
        vec![g(0.0), g(1.0)],
        vec![d(), d()],
    )
    .unwrap()
}

fn input(t: usize) -> [f64; 2] {
    [1.0 - t as f64 / 100.0, 0.2 * (t as f64 * 0.3).cos()]
}

#[test]
fn steps_are_the_pipeline_written_out_and_the_state_never_goes_back() {
    let model = common::model();
    let (past, ahead) = (4, 12);
    let options = OnlineOptions::new(1e-3)
        .unwrap()
        .with_window(past, ahead)
        .unwrap();
    let mut ctrl = OnlineController::new(&model, common::retriever(&model), options).unwrap();
    assert!(ctrl.is_left_right());
    let plant = DoubleIntegrator::new(3, common::DT).unwrap();

    // By hand: filter, predictor, window, retrieval, one-step LQR.
    let mut filter = Filter::new(&model);
    let mut planner = RecedingHorizon::new(common::retriever(&model), past + ahead).unwrap();
    let mut end = NaturalEnd::new();
    let mut states: Vec<usize> = Vec::new();
    let mut xi = [0.0; 6];
    let mut finished = None;
    for t in 0..200 {
        let u = input(t);
        let got = ctrl.step(None, &u, &xi).unwrap();
        let h = filter.step(None, &u).unwrap().h.to_vec();
        let s = most_likely_state(&h).max(states.last().copied().unwrap_or(0));
        let mut ahead_filter = filter.clone();
        let mut window: Vec<usize> = states[states.len().saturating_sub(past)..].to_vec();
        let at = window.len();
        window.push(s);
        for _ in 1..ahead {
            let next = most_likely_state(ahead_filter.step(None, &u).unwrap().h);
            window.push(next.max(*window.last().unwrap()));
        }
        let ended = end.reached(&filter, s);
        // At the natural end, the goal: the last row of a plan over the
        // last past + ahead states followed, at rest.
        let mut followed: Vec<usize> = states.clone();
        followed.push(s);
        let followed = &followed[followed.len().saturating_sub(past + ahead)..];
        let (plan, row) = match ended {
            false => (planner.plan(&window, 1.0).unwrap().clone(), at),
            true => (
                planner.plan(followed, 1.0).unwrap().clone(),
                followed.len() - 1,
            ),
        };
        let mut target = plan.zeta_row(row).unwrap().to_vec();
        if ended {
            target[3..].fill(0.0);
        }
        let reference = Reference::new(3, 2, &target, plan.position_cov(row).unwrap()).unwrap();
        let mut tracker = LqrTracker::infinite_horizon(plant, &reference, 1e-3, false).unwrap();
        let mut nu = [0.0; 3];
        tracker.command(&xi, &mut nu).unwrap();
        assert_eq!((got.step, got.state), (t, s));
        assert_eq!(got.h, &h[..]);
        assert_eq!(got.reference, &target[..]);
        assert_eq!(got.command, &nu[..], "step {t}");
        assert!(!got.vanished);
        assert_eq!(got.ended, ended);
        assert_eq!(ctrl.window(), &window[..]);
        plant.step(&mut xi, &nu).unwrap();
        states.push(s);
        if ended {
            assert_eq!(ctrl.goal(), Some(&target[..]));
            finished = Some(t);
            break;
        }
        assert_eq!(ctrl.plan(), &plan);
    }
    assert!(states.windows(2).all(|w| w[0] <= w[1]));
    assert_eq!(states.last(), Some(&2));
    assert!(finished.is_some(), "the natural end is reached");
    // Stepped on, the controller holds the goal until the plant settles
    // there: within one sd of it, its velocity within one sd a second.
    let goal = ctrl.goal().unwrap().to_vec();
    let sd = ctrl.covariance().unwrap()[0].sqrt();
    let mut settled = None;
    for t in 0..2000 {
        let got = ctrl.step(None, &input(t), &xi).unwrap();
        assert!(got.ended && got.reference == &goal[..]);
        let nu = got.command.to_vec();
        if got.finished {
            settled = Some(t);
            break;
        }
        plant.step(&mut xi, &nu).unwrap();
    }
    assert!(settled.is_some(), "the plant settles at the goal");
    assert!((xi[0] - goal[0]).abs() <= sd, "{xi:?} vs {goal:?}");
    // The goal is the last state's position, as a batch reproduction ends.
    assert!((goal[0] - 0.4).abs() < 0.02, "{goal:?}");
}

#[test]
fn a_vanished_forward_variable_is_reported_and_the_state_held() {
    // Two states of about 3 steps each: after both dmax, every alpha is 0.
    let model = two_states([[0.0, 1.0], [0.0, 0.0]], 3.0);
    let retriever = trajectory::Retriever::new(model.emissions(), 2, 0.1).unwrap();
    let options = OnlineOptions::new(1e-2).unwrap().with_window(2, 5).unwrap();
    let mut ctrl = OnlineController::new(&model, retriever, options).unwrap();
    let mut vanished = 0;
    for _ in 0..20 {
        let step = ctrl.step(None, &[], &[0.0, 0.0]).unwrap();
        assert!(step.h.iter().all(|v| v.is_finite()) && step.command[0].is_finite());
        if step.vanished {
            vanished += 1;
            assert_eq!(step.state, 1);
        }
    }
    assert!(vanished > 10, "{vanished}");
}

#[test]
fn bad_arguments_are_errors_and_change_nothing() {
    let model = common::model();
    let options = OnlineOptions::new(1e-3).unwrap();
    let mut ctrl = OnlineController::new(&model, common::retriever(&model), options).unwrap();
    let xi = [0.0; 6];
    type Args<'a> = (Option<&'a [f64]>, &'a [f64], &'a [f64]);
    let bad: [Args; 6] = [
        (None, &[1.0], &xi),
        (None, &[1.0, 0.0, 0.0], &xi),
        (None, &[f64::NAN, 0.0], &xi),
        (None, &[1.0, 0.0], &xi[..5]),
        (None, &[1.0, 0.0], &[0.0, 0.0, f64::INFINITY, 0.0, 0.0, 0.0]),
        (Some(&[0.0; 5]), &[1.0, 0.0], &xi),
    ];
    for (obs, u, x) in bad {
        assert!(ctrl.step(obs, u, x).is_err(), "{obs:?} {u:?} {x:?}");
        assert_eq!((ctrl.steps(), ctrl.state()), (0, None));
    }
    assert!(matches!(
        ctrl.step(None, &[1.0], &xi),
        Err(OnlineError::Dimension { step: 0, .. })
    ));
    let nan_obs = [f64::NAN; 6];
    assert!(matches!(
        ctrl.step(Some(&nan_obs), &[1.0, 0.0], &xi),
        Err(OnlineError::Hsmm(_))
    ));
    // With an observation the filter weighs the emissions.
    let obs = [0.0, 0.0, 0.2, 0.0, 0.0, 0.0];
    assert_eq!(ctrl.step(Some(&obs), &[1.0, 0.0], &xi).unwrap().state, 0);
    // A retriever of another model is refused.
    let other = trajectory::Retriever::new(&model.emissions()[..2], 2, 0.04).unwrap();
    assert!(matches!(
        OnlineController::new(&model, other, options),
        Err(OnlineError::Mismatch { .. })
    ));
}

#[test]
fn a_model_with_backward_transitions_follows_the_argmax() {
    let model = two_states([[0.0, 1.0], [1.0, 0.0]], 5.0);
    let retriever = trajectory::Retriever::new(model.emissions(), 2, 0.1).unwrap();
    let options = OnlineOptions::new(1e-2).unwrap().with_window(0, 8).unwrap();
    let mut ctrl = OnlineController::new(&model, retriever, options).unwrap();
    assert!(!ctrl.is_left_right());
    let states: Vec<usize> = (0..30)
        .map(|_| ctrl.step(None, &[], &[0.0, 0.0]).unwrap().state)
        .collect();
    assert!(states.windows(2).any(|w| w[0] > w[1]), "{states:?}");
}
