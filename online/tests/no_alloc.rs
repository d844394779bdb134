//! An online step allocates nothing once the controller has run one step,
//! with an input that changes every step (durations re-conditioned).

mod common;
#[path = "common/handover.rs"]
#[allow(dead_code)]
mod handover;
#[path = "common/lasa.rs"]
mod lasa;
use gauss::alloc_count::{allocations, CountingAllocator};
use online::{OnlineController, OnlineOptions};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn online_steps_do_not_allocate() {
    let model = common::model();
    let options = OnlineOptions::new(1e-3)
        .unwrap()
        .with_window(10, 50)
        .unwrap();
    let mut ctrl = OnlineController::new(&model, common::retriever(&model), options).unwrap();
    let plant = lqr::DoubleIntegrator::new(3, common::DT).unwrap();
    let mut xi = [0.0; 6];
    let mut nu = [0.0; 3];
    let mut u = [1.0, 0.0];
    let ((), first) = allocations(|| nu.copy_from_slice(ctrl.step(None, &u, &xi).unwrap().command));
    assert!(first > 0, "the counter sees the first step's buffers");
    let (states, n) = allocations(|| {
        let mut states = 0;
        for t in 1..300 {
            u = [1.0 - t as f64 / 300.0, 0.3 * (t as f64 * 0.1).sin()];
            plant.step(&mut xi, &nu).unwrap();
            let step = ctrl.step(None, &u, &xi).unwrap();
            nu.copy_from_slice(step.command);
            states += step.state;
        }
        states
    });
    assert!(states > 0 && nu.iter().all(|v| v.is_finite()));
    assert_eq!(n, 0, "allocations during 299 online steps");
}

#[test]
fn handover_ticks_do_not_allocate() {
    // The demo's K = 9 model, the partner's hand as the input: filter step,
    // prediction, receding-horizon retrieval and gains, every tick.
    let model = handover::model();
    let hand = handover::hand_path();
    let mut ctrl = OnlineController::from_model(&model, handover::options()).unwrap();
    let plant = lqr::DoubleIntegrator::new(3, handover::DT).unwrap();
    let mut xi = [0.0; 6];
    let mut nu = [0.0; 3];
    nu.copy_from_slice(ctrl.step(None, &hand[0], &xi).unwrap().command);
    let (states, n) = allocations(|| {
        let mut last = 0;
        for u in &hand[1..] {
            plant.step(&mut xi, &nu).unwrap();
            let step = ctrl.step(None, u, &xi).unwrap();
            nu.copy_from_slice(step.command);
            last = step.state;
        }
        last
    });
    assert!(
        states > 0 && nu.iter().all(|v| v.is_finite()),
        "state {states}"
    );
    assert_eq!(n, 0, "allocations during {} handover ticks", hand.len() - 1);
}

#[test]
fn ticks_with_pinned_ends_do_not_allocate() {
    // LASA Sshape (K = 12) with observations, planned from its start and
    // held at its goal: past the natural end.
    let (model, obs) = lasa::model_and_observations();
    let options = OnlineOptions::new(lasa::R).unwrap();
    let start = [obs[0][0], obs[0][1]];
    let mut ctrl = OnlineController::from_model(&model, options)
        .unwrap()
        .with_ends(Some(&start), Some(&[0.0, 0.0]))
        .unwrap();
    let mut xi = [obs[0][0], obs[0][1], 0.0, 0.0];
    ctrl.step(Some(&obs[0]), &[], &xi).unwrap();
    let (ended, n) = allocations(|| {
        let mut ended = false;
        for z in obs[1..]
            .iter()
            .chain(std::iter::repeat_n(&obs[obs.len() - 1], 400))
        {
            xi = [z[0], z[1], z[2], z[3]];
            ended |= ctrl.step(Some(z), &[], &xi).unwrap().ended;
        }
        ended
    });
    assert!(ended, "the natural end is reached");
    assert_eq!(n, 0, "allocations during {} pinned ticks", obs.len() + 399);
}

#[test]
fn faulty_steps_do_not_allocate() {
    use online::Sample;
    let model = common::model();
    let options = OnlineOptions::new(1e-3)
        .unwrap()
        .with_window(10, 50)
        .unwrap()
        .with_input_hold(3)
        .with_max_command(1.0)
        .unwrap();
    let mut ctrl = OnlineController::new(&model, common::retriever(&model), options).unwrap();
    ctrl.set_fallback_input(&[0.5, 0.0]).unwrap();
    ctrl.set_input_range(&[-1.0, -1.0], &[2.0, 1.0]).unwrap();
    let plant = lqr::DoubleIntegrator::new(3, common::DT).unwrap();
    let mut xi = [0.0; 6];
    let mut nu = [0.0; 3];
    nu.copy_from_slice(ctrl.step(None, &[1.0, 0.0], &xi).unwrap().command);
    let nan = [f64::NAN; 6];
    let ((), n) = allocations(|| {
        for t in 1..300 {
            let u = [1.0 - t as f64 / 300.0, 0.3 * (t as f64 * 0.1).sin()];
            let spike = [u[0], 9.0];
            plant.step(&mut xi, &nu).unwrap();
            let (input, observation, plant_state) = match t % 7 {
                0 => (Sample::Missing, Sample::Fresh(&xi), &xi),
                1 => (Sample::Fresh(&spike), Sample::Missing, &xi),
                2 => (Sample::Stale(&u), Sample::Fresh(&nan), &nan),
                _ => (Sample::Fresh(&u), Sample::Stale(&xi), &xi),
            };
            let step = ctrl
                .step_sensed(Some(observation), input, plant_state)
                .unwrap();
            nu.copy_from_slice(step.command);
        }
    });
    assert!(nu.iter().all(|v| v.is_finite()));
    assert_eq!(n, 0, "allocations during 299 faulty steps");
}

/// [`common::model`] whose durations learned u0 in [0, 1] and u1 in [-0.3, 0.3].
fn model_with_ranges() -> hsmm::Adhsmm {
    use duration::{DurationKind, LearnedRange};
    let m = common::model();
    let range = LearnedRange::new([2.0, 3.3], vec![[0.0, 1.0], [-0.3, 0.3]]).unwrap();
    let durations = m
        .durations()
        .iter()
        .map(|d| match d {
            DurationKind::Gmm(g) => g.clone().with_learned_range(range.clone()).unwrap().into(),
            d => d.clone(),
        })
        .collect();
    let (prior, transition) = (m.prior().to_vec(), m.transition().to_vec());
    hsmm::Adhsmm::new(prior, transition, m.emissions().to_vec(), durations).unwrap()
}

#[test]
fn steps_clamped_to_the_learned_range_are_reported_and_do_not_allocate() {
    let model = model_with_ranges();
    let options = OnlineOptions::new(1e-3).unwrap();
    let mut ctrl = OnlineController::new(&model, common::retriever(&model), options).unwrap();
    let plant = lqr::DoubleIntegrator::new(3, common::DT).unwrap();
    let mut xi = [0.0; 6];
    let mut nu = [0.0; 3];
    let first = ctrl.step(None, &[0.5, 0.0], &xi).unwrap();
    assert!(!first.clamped);
    nu.copy_from_slice(first.command);
    let (clamped, n) = allocations(|| {
        let mut clamped = 0;
        for t in 1..200 {
            // Every third input far outside u0 in [-0.5, 1.5] (the range +- 50 %).
            let u = if t % 3 == 0 {
                [1e6 + t as f64, 0.0]
            } else {
                [0.5, 0.1 * (t as f64).sin()]
            };
            plant.step(&mut xi, &nu).unwrap();
            let step = ctrl.step(None, &u, &xi).unwrap();
            assert_eq!(step.clamped, t % 3 == 0, "step {t}");
            clamped += usize::from(step.clamped);
            nu.copy_from_slice(step.command);
        }
        clamped
    });
    assert!(clamped == 66 && nu.iter().all(|v| v.is_finite()));
    assert_eq!(n, 0, "allocations during 199 steps, 66 of them clamped");
}

#[test]
fn task_parameterised_steps_do_not_allocate() {
    // common::model()'s emissions as the two frames of each state, seen
    // from the base and from a frame turned by 90 degrees about z.
    let plain = common::model();
    let tp: Vec<hsmm::TpGaussian> = plain
        .emissions()
        .iter()
        .map(|g| hsmm::TpGaussian::new(vec![g.clone(), g.clone()]).unwrap())
        .collect();
    let nb = gauss::NbDeriv::new(2).unwrap();
    let model = hsmm::Model::new(plain.with_emissions(tp).unwrap(), nb, common::DT).unwrap();
    let turn = gauss::Frame::from_slices(
        &[0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        &[0.1, 0.0, 0.0],
    )
    .unwrap();
    let mut frames = [gauss::Frame::identity(3), turn];
    let options = OnlineOptions::new(1e-3).unwrap();
    let mut ctrl = online::TpController::from_model(&model, &frames, options).unwrap();
    let plant = lqr::DoubleIntegrator::new(3, common::DT).unwrap();
    let mut xi = [0.0; 6];
    let mut nu = [0.0; 3];
    let u = [0.5, 0.0];
    nu.copy_from_slice(ctrl.step(Some(&xi), &u, &xi).unwrap().command);
    let (states, n) = allocations(|| {
        let mut states = 0;
        for t in 1..200 {
            // The second frame seen moving every period: turned and moved.
            let (s, c) = (0.01 * t as f64).sin_cos();
            let a = [c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0];
            frames[1]
                .set(&a, &[0.1 + 0.001 * t as f64, 0.0, 0.0])
                .unwrap();
            ctrl.set_frames(&frames).unwrap();
            plant.step(&mut xi, &nu).unwrap();
            let step = ctrl.step(Some(&xi), &u, &xi).unwrap();
            nu.copy_from_slice(step.command);
            states += step.state;
        }
        states
    });
    assert!(states > 0 && nu.iter().all(|v| v.is_finite()));
    assert_eq!(
        n, 0,
        "allocations during 199 task-parameterised steps with new frames"
    );
}
