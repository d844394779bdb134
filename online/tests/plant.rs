//! `OnlineController::with_plant`: any linear system whose state is whole
//! blocks of the reference. The double integrator given as a bare `(A, B)`
//! gives the per-axis path's commands; a velocity-commanded plant (state
//! `[x]`) follows the reference to the last state.

mod common;
use lqr::{DoubleIntegrator, LinearSystem};
use nalgebra::DMatrix;
use online::{OnlineController, OnlineOptions};

fn options() -> OnlineOptions {
    OnlineOptions::new(1e-3)
        .unwrap()
        .with_window(4, 12)
        .unwrap()
}

#[test]
fn the_double_integrator_as_a_bare_system_gives_the_same_commands() {
    let model = common::model();
    let mut fast = OnlineController::new(&model, common::retriever(&model), options()).unwrap();
    let di = DoubleIntegrator::new(3, common::DT).unwrap();
    let bare = LinearSystem::new(di.a(), di.b()).unwrap();
    assert!(bare.as_double_integrator().is_none());
    let mut general = OnlineController::new(&model, common::retriever(&model), options())
        .unwrap()
        .with_plant(bare)
        .unwrap();
    let (mut xa, mut xb) = ([0.01; 6], [0.01; 6]);
    for t in 0..60 {
        let u = [0.5, 0.3];
        let a = fast.step(None, &u, &xa).unwrap().command.to_vec();
        let b = general.step(None, &u, &xb).unwrap().command.to_vec();
        for (p, q) in a.iter().zip(&b) {
            assert!(
                (p - q).abs() <= 1e-9 * p.abs().max(1.0),
                "step {t}: {a:?} vs {b:?}"
            );
        }
        let ga = fast.gain().to_vec();
        let gb = general.gain().to_vec();
        assert_eq!((ga.len(), gb.len()), (18, 18));
        assert!(ga
            .iter()
            .zip(&gb)
            .all(|(p, q)| (p - q).abs() <= 1e-8 * p.abs().max(1.0)));
        di.step(&mut xa, &a).unwrap();
        di.step(&mut xb, &b).unwrap();
    }
}

#[test]
fn a_velocity_commanded_plant_follows_the_reference() {
    // x_{t+1} = x_t + dt nu_t per axis: the state is [x] (one block), the
    // command a velocity.
    let model = common::model();
    let dt = common::DT;
    let a = DMatrix::identity(3, 3);
    let b = DMatrix::identity(3, 3) * dt;
    let plant = LinearSystem::new(a, b).unwrap();
    let mut ctrl = OnlineController::new(&model, common::retriever(&model), options())
        .unwrap()
        .with_plant(plant.clone())
        .unwrap();
    assert_eq!(ctrl.command_dim(), 3);
    assert_eq!(ctrl.covariance(), None);
    let mut x = [0.0; 3];
    let mut last_ref = vec![];
    for t in 0..120 {
        let step = ctrl.step(None, &[0.5, 0.3], &x).unwrap();
        last_ref = step.reference[..3].to_vec();
        let (nu, ended) = (step.command.to_vec(), step.ended);
        // Before the natural end, the reference's covariance is the plan's
        // at the current step (the state's own emission, 1e-4 on the
        // diagonal, narrowed by the retrieval).
        if !ended && t % 10 == 0 {
            let cov = ctrl.covariance().unwrap();
            let at = ctrl.window().len() - 12;
            assert_eq!(
                cov,
                &ctrl.plan().position_covariances()[at * 9..(at + 1) * 9]
            );
            assert!(cov[0] > 0.0 && cov[0] < 1e-4 && cov[1] == cov[3], "{cov:?}");
        }
        plant.step(&mut x, &nu).unwrap();
    }
    // After it, the goal's: the last row of its plan.
    let cov = ctrl.covariance().unwrap();
    let plan = ctrl.plan().position_covariances();
    assert!(ctrl.goal().is_some());
    assert_eq!(cov, &plan[plan.len() - 9..]);
    assert_eq!(ctrl.gain().len(), 9);
    // The last state's mean is (0.4, 0.2, 0.2); the plant is within 1 cm.
    assert_eq!(ctrl.state(), Some(2));
    for (xi, r) in x.iter().zip(&last_ref) {
        assert!((xi - r).abs() < 0.01, "{x:?} vs {last_ref:?}");
    }
    assert!(
        (x[0] - 0.4).abs() < 0.01 && (x[1] - 0.2).abs() < 0.01,
        "{x:?}"
    );
    // A plant state of the double integrator's size is refused, naming it.
    let e = ctrl
        .step(None, &[0.5, 0.3], &[0.0; 6])
        .unwrap_err()
        .to_string();
    assert!(e.contains("plant state: expected 3 values, found 6"), "{e}");
}

#[test]
fn plants_the_reference_cannot_drive_are_refused() {
    let model = common::model();
    let ctrl = || OnlineController::new(&model, common::retriever(&model), options()).unwrap();
    // Four states are not whole blocks of D = 3.
    let four = LinearSystem::new(DMatrix::identity(4, 4), DMatrix::identity(4, 3)).unwrap();
    assert!(ctrl().with_plant(four).is_err());
    // A feed-forward is the double integrator's alone.
    let feed = OnlineController::new(
        &model,
        common::retriever(&model),
        options().with_feedforward(true),
    )
    .unwrap();
    let plant = LinearSystem::new(DMatrix::identity(3, 3), DMatrix::identity(3, 3)).unwrap();
    assert!(feed.with_plant(plant).is_err());
}
