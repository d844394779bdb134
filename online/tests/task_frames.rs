//! The online controller of a task-parameterised model: one identity frame
//! is the plain controller; new frames move the plan and the goal.

mod common;
use gauss::{Frame, Gaussian, NbDeriv};
use hsmm::{Hsmm, Model, TpGaussian};
use lqr::DoubleIntegrator;
use nalgebra::{DMatrix, DVector};
use online::{OnlineController, OnlineError, OnlineOptions, TpController};

fn options() -> OnlineOptions {
    OnlineOptions::new(1e-3)
        .unwrap()
        .with_window(10, 50)
        .unwrap()
}

/// `common::model()` with each emission as the one frame of a TP model.
fn one_frame_model() -> Model<TpGaussian, duration::DurationKind> {
    let plain = common::model();
    let tp: Vec<TpGaussian> = plain
        .emissions()
        .iter()
        .map(|g| TpGaussian::new(vec![g.clone()]).unwrap())
        .collect();
    Model::new(
        plain.with_emissions(tp).unwrap(),
        NbDeriv::new(2).unwrap(),
        common::DT,
    )
    .unwrap()
}

#[test]
fn one_identity_frame_is_the_plain_controller() {
    let plain_model = common::model();
    let tp_model = one_frame_model();
    let retriever = common::retriever(&plain_model);
    let bound = online::command_bound(plain_model.emissions(), 2, common::DT);
    let plain_options = options().with_max_command(bound).unwrap();
    let mut plain = OnlineController::new(&plain_model, retriever, plain_options).unwrap();
    let mut tp = TpController::from_model(&tp_model, &[Frame::identity(3)], options()).unwrap();
    let plant = DoubleIntegrator::new(3, common::DT).unwrap();
    let (mut xa, mut xb) = ([0.0; 6], [0.0; 6]);
    let close = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= 1e-9 * (1.0 + x.abs().max(y.abs())))
    };
    let mut states = Vec::new();
    for t in 0..120 {
        let u = [t as f64 / 120.0, 0.3];
        // An observation near the robot, so that the emissions matter.
        let obs = [xa[0], xa[1], 0.2, xa[3], xa[4], xa[5]];
        let a = plain.step(Some(&obs), &u, &xa).unwrap();
        let (ha, ra, ca, sa) = (
            a.h.to_vec(),
            a.reference.to_vec(),
            a.command.to_vec(),
            a.state,
        );
        let ga = plain.gain().to_vec();
        let b = tp.step(Some(&obs), &u, &xb).unwrap();
        assert_eq!(sa, b.state, "step {t}");
        assert!(close(&ha, b.h), "step {t}: h {ha:?} vs {:?}", b.h);
        assert!(close(&ra, b.reference), "step {t}: reference");
        assert!(close(&ca, b.command), "step {t}: command");
        let command = b.command.to_vec();
        assert!(close(&ga, tp.controller().gain()), "step {t}: gain");
        plant.step(&mut xa, &ca).unwrap();
        plant.step(&mut xb, &command).unwrap();
        states.push(sa);
    }
    assert!(states.contains(&2), "{states:?}");
}

/// Two states over `[x, dx]` in 2-D, both frames of each: the base sees the
/// first at the origin, the second frame sees the second at its origin.
fn reaching_model() -> Model<TpGaussian, duration::DurationKind> {
    let g = |m: [f64; 2], var: f64| {
        let mut cov = vec![0.0; 16];
        for i in 0..4 {
            cov[i * 5] = if i < 2 { var } else { 1.0 };
        }
        Gaussian::from_slices(&[m[0], m[1], 0.0, 0.0], &cov).unwrap()
    };
    let tight = 1e-4;
    let wide = 1.0;
    let emissions = vec![
        TpGaussian::new(vec![g([0.0, 0.0], tight), g([-0.5, 0.0], wide)]).unwrap(),
        TpGaussian::new(vec![g([0.5, 0.0], wide), g([0.0, 0.0], tight)]).unwrap(),
    ];
    let d = || duration::DurationKind::from(duration::Lognormal::new(15f64.ln(), 0.01).unwrap());
    let hsmm = Hsmm::new(
        vec![1.0, 0.0],
        vec![vec![0.0, 1.0], vec![0.0, 0.0]],
        emissions,
        vec![d(), d()],
    )
    .unwrap();
    Model::new(hsmm, NbDeriv::new(2).unwrap(), 0.05).unwrap()
}

fn goal(at: [f64; 2]) -> [Frame; 2] {
    let (s, c) = at[1].atan2(at[0]).sin_cos();
    let a = DMatrix::from_row_slice(2, 2, &[c, -s, s, c]);
    [
        Frame::identity(2),
        Frame::new(a, DVector::from_column_slice(&at)).unwrap(),
    ]
}

/// Runs to the finish (at most 400 steps), the goal frame moved to `moved`
/// at step 10 if given; the final position.
fn run(ctrl: &mut TpController<'_, duration::DurationKind>, moved: Option<[f64; 2]>) -> [f64; 2] {
    let plant = DoubleIntegrator::new(2, 0.05).unwrap();
    let mut xi = [0.0; 4];
    for t in 0..400 {
        if let (Some(m), 10) = (moved, t) {
            ctrl.set_frames(&goal(m)).unwrap();
        }
        let step = ctrl.step(None, &[], &xi).unwrap();
        let nu = step.command.to_vec();
        if step.finished {
            break;
        }
        plant.step(&mut xi, &nu).unwrap();
    }
    [xi[0], xi[1]]
}

#[test]
fn the_robot_goes_where_the_frames_say() {
    let model = reaching_model();
    for target in [[0.5, 0.0], [0.2, 0.6], [-0.4, -0.3]] {
        let mut ctrl = TpController::from_model(&model, &goal(target), options()).unwrap();
        let end = run(&mut ctrl, None);
        let miss = (end[0] - target[0]).hypot(end[1] - target[1]);
        assert!(miss < 0.02, "ended at {end:?}, goal {target:?}");
    }
    // The partner moves: the plan follows the new frames.
    let mut ctrl = TpController::from_model(&model, &goal([0.5, 0.0]), options()).unwrap();
    let end = run(&mut ctrl, Some([0.1, 0.7]));
    assert!(
        (end[0] - 0.1).hypot(end[1] - 0.7) < 0.02,
        "ended at {end:?}"
    );
    assert_eq!(ctrl.frames()[1].b().as_slice(), &[0.1, 0.7]);
}

#[test]
fn frames_and_observations_are_checked() {
    let model = reaching_model();
    let one = [Frame::identity(2)];
    assert!(matches!(
        TpController::from_model(&model, &one, options()),
        Err(OnlineError::Hsmm(_))
    ));
    let mut ctrl = TpController::from_model(&model, &goal([0.5, 0.0]), options()).unwrap();
    let e = ctrl.set_frames(&one).unwrap_err().to_string();
    assert!(e.contains("1 frames given, the model has P = 2"), "{e}");
    // Unchanged after the refusal.
    assert_eq!(ctrl.frames()[1].b().as_slice(), &[0.5, 0.0]);
    assert!(matches!(
        ctrl.step(Some(&[0.0; 3]), &[], &[0.0; 4]),
        Err(OnlineError::Dimension {
            what: "observation",
            expected: 4,
            found: 3,
            ..
        })
    ));
    assert!(ctrl.step(Some(&[0.0; 4]), &[], &[0.0; 4]).is_ok());
}
