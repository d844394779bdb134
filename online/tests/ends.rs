//! `OnlineController::with_ends` (beyond the paper): the plans of the first
//! steps start where asked, and the goal held from the natural end is the
//! end asked, on the LASA Sshape model (K = 12) whose plain plan starts
//! 3 mm from its demonstration's start.

#[path = "common/lasa.rs"]
mod lasa;
use online::{OnlineController, OnlineOptions};

/// The reference of every step and the goal held, stepping the plant along
/// the demonstration (its state is the observation), then on at its end.
fn run(ends: Option<([f64; 2], [f64; 2])>) -> (Vec<Vec<f64>>, Vec<f64>) {
    let (model, obs) = lasa::model_and_observations();
    let mut ctrl =
        OnlineController::from_model(&model, OnlineOptions::new(lasa::R).unwrap()).unwrap();
    if let Some((start, end)) = ends {
        ctrl = ctrl.with_ends(Some(&start), Some(&end)).unwrap();
    }
    let mut refs = Vec::new();
    let tail = std::iter::repeat_n(&obs[obs.len() - 1], 400);
    for z in obs.iter().chain(tail) {
        refs.push(ctrl.step(Some(z), &[], z).unwrap().reference.to_vec());
    }
    (
        refs,
        ctrl.goal().expect("the natural end is reached").to_vec(),
    )
}

#[test]
fn plans_start_and_end_where_asked() {
    let (_, obs) = lasa::model_and_observations();
    let (start, end) = ([obs[0][0], obs[0][1]], [0.0, 0.0]);
    let (plain, plain_goal) = run(None);
    let (pinned, goal) = run(Some((start, end)));
    let off = |x: &[f64], at: [f64; 2]| (x[0] - at[0]).hypot(x[1] - at[1]);
    assert!(off(&plain[0], start) > 1.0, "{:?}", &plain[0]);
    assert!(off(&pinned[0], start) < 1e-3, "{:?}", &pinned[0]);
    assert!(off(&plain_goal, end) > 0.05, "{plain_goal:?}");
    assert!(off(&goal, end) < 1e-3, "{goal:?}");
    // In between, the references agree within a millimetre once the first
    // step has left every plan.
    let mid = obs.len() / 2;
    assert!(off(&plain[mid], [pinned[mid][0], pinned[mid][1]]) < 1.0);
}

#[test]
fn ends_of_another_dimension_are_refused() {
    let (model, _) = lasa::model_and_observations();
    let ctrl = OnlineController::from_model(&model, OnlineOptions::new(lasa::R).unwrap()).unwrap();
    let e = ctrl.with_ends(Some(&[0.0]), None).err().unwrap();
    assert!(e.to_string().contains("expected 2 values, found 1"), "{e}");
}

/// A run whose natural end is its first step plans one step that is both
/// the run's first and the goal's: the goal takes both ends at once, as a
/// batch retrieval of one step does (their product, at the midpoint).
#[test]
fn a_one_step_plan_takes_both_ends() {
    use duration::{DurationKind, Lognormal};
    use gauss::Gaussian;
    use trajectory::{Anchors, PositionPrior, Retriever};
    // One final state over [x, dx] in 2-D, of median 1 step: ended at once.
    let mut cov = vec![0.0; 16];
    for (i, v) in [1e-2, 1e-2, 1.0, 1.0].into_iter().enumerate() {
        cov[i * 5] = v;
    }
    let g = Gaussian::from_slices(&[0.0; 4], &cov).unwrap();
    let d = DurationKind::from(Lognormal::new(0.0, 0.01).unwrap());
    let model = hsmm::Adhsmm::new(vec![1.0], vec![vec![0.0]], vec![g], vec![d]).unwrap();
    let retriever = Retriever::new(model.emissions(), 2, 0.05).unwrap();
    let (start, end) = ([1.0, 0.0], [0.0, 1.0]);
    let mut ctrl =
        OnlineController::new(&model, retriever.clone(), OnlineOptions::new(1e-3).unwrap())
            .unwrap()
            .with_ends(Some(&start), Some(&end))
            .unwrap();
    assert!(ctrl.step(None, &[], &[0.0; 4]).unwrap().ended);
    let goal = ctrl.goal().unwrap().to_vec();
    let pin = |x: &[f64]| PositionPrior::new(x, &[1e-8, 0.0, 0.0, 1e-8]).unwrap();
    let anchors = Anchors {
        start: Some(pin(&start)),
        end: Some(pin(&end)),
    };
    let batch = retriever.retrieve_anchored(&[0], 1.0, &anchors).unwrap();
    for (i, (g, b)) in goal.iter().zip(batch.positions()).enumerate() {
        assert!((g - b).abs() < 1e-9, "axis {i}: online {g}, batch {b}");
        assert!((g - 0.5).abs() < 1e-5, "axis {i}: {g}");
    }
}
