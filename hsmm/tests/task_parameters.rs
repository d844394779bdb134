//! Learning task-parameterised emissions ([`TpGaussian`]): the frame-local
//! Gaussians of known demonstrations are recovered, the semi-Markov EM's
//! objective never falls, and one identity frame is the plain model.
use duration::DurationKind;
use gauss::{Frame, Gaussian, Rng};
use hsmm::{fit, forward, FitOptions, Inputs, Recording, TpGaussian};
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

/// The goal frame of a reaching demonstration: at `goal`, turned by its
/// bearing from the origin.
fn goal_frame(goal: [f64; 2]) -> Frame {
    let (s, c) = goal[1].atan2(goal[0]).sin_cos();
    Frame::new(
        DMatrix::from_row_slice(2, 2, &[c, -s, s, c]),
        DVector::from_column_slice(&goal),
    )
    .unwrap()
}

/// A 2-D demonstration of three held states, each reached in one step: at the start `(0, 0)` of the base frame, at `via` and at the origin
/// of the goal frame (`via` in the goal frame's coordinates), noise `sd`;
/// its frames the base and the goal's, fixed (one pair a row).
fn reach(
    r: &mut Rng,
    goal: [f64; 2],
    via: [f64; 2],
    lengths: [usize; 3],
    sd: f64,
) -> (Recording, Vec<Vec<Frame>>) {
    let frame = goal_frame(goal);
    let local = |p: [f64; 2]| {
        let x = frame.a() * DVector::from_column_slice(&p) + frame.b();
        [x[0], x[1]]
    };
    let targets = [[0.0, 0.0], local(via), local([0.0, 0.0])];
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for (target, &n) in targets.iter().zip(&lengths) {
        for _ in 0..n {
            rows.push((0..2).map(|k| target[k] + sd * r.normal()).collect());
        }
    }
    let frames = vec![vec![Frame::identity(2), frame]; rows.len()];
    (Recording::new(rows, Vec::new()).unwrap(), frames)
}

/// `count` demonstrations without their frames, and the frames.
fn plain_demos(seed: u64, count: usize, sd: f64) -> Vec<(Recording, Vec<Vec<Frame>>)> {
    let mut r = Rng::new(seed);
    (0..count)
        .map(|n| {
            let bearing = -0.6 + 1.2 * n as f64 / (count - 1).max(1) as f64;
            let reach_len = 0.5 + 0.5 * r.uniform();
            let goal = [reach_len * bearing.cos(), reach_len * bearing.sin()];
            let lengths = [20 + n % 3, 25 - n % 4, 22 + n % 2];
            reach(&mut r, goal, [-0.2, 0.1], lengths, sd)
        })
        .collect()
}

fn demos(seed: u64, count: usize, sd: f64) -> Vec<Recording> {
    plain_demos(seed, count, sd)
        .into_iter()
        .map(|(d, f)| d.with_frames(f).unwrap())
        .collect()
}

#[test]
fn learning_recovers_the_frame_local_gaussians() {
    // Noise well above the emission prior's share of the data's spread.
    let sd = 0.03;
    let options = FitOptions::new(3, 1, 0.05).unwrap();
    let fitted = fit::<TpGaussian, DurationKind>(&demos(7, 8, sd), &options).unwrap();
    let states = fitted.model.emissions();
    // The state each frame sees still: the start in the base frame, the via
    // point and the goal in the goal's.
    let truth = [(0, [0.0, 0.0]), (1, [-0.2, 0.1]), (1, [0.0, 0.0])];
    for (i, (frame, mean)) in truth.iter().enumerate() {
        let g = &states[i].frames()[*frame];
        for k in 0..2 {
            assert!(
                (g.mean()[k] - mean[k]).abs() < 0.01,
                "state {i} frame {frame}: mean {} vs {mean:?}",
                g.mean()
            );
            let ratio = g.cov()[(k, k)] / (sd * sd);
            assert!(
                (0.6..1.6).contains(&ratio),
                "state {i} frame {frame}: variance {} sd^2",
                ratio
            );
        }
        // The other frame sees the state move with the goal: a wider spread.
        let other = &states[i].frames()[1 - frame];
        assert!(
            other.cov()[(0, 0)] + other.cov()[(1, 1)] > 4.0 * (g.cov()[(0, 0)] + g.cov()[(1, 1)]),
            "state {i}: frame {} is not the wider",
            1 - frame
        );
    }
    // Given a new goal, the last state's product Gaussian sits at it: within
    // 1 cm between the demonstrated goals, 5 cm beyond them (the base
    // frame's wide Gaussian pulls the product a little toward its mean).
    for (goal, within) in [
        ([0.7 * 0.3f64.cos(), 0.7 * 0.3f64.sin()], 0.01),
        ([0.3, 0.9], 0.05),
    ] {
        let product = fitted
            .model
            .given(&[Frame::identity(2), goal_frame(goal)])
            .unwrap();
        let last = &product.emissions()[2];
        let miss = (last.mean()[0] - goal[0]).hypot(last.mean()[1] - goal[1]);
        assert!(miss < within, "{miss} from {goal:?}");
    }
}

#[test]
fn one_identity_frame_learns_the_plain_model() {
    let plain_demos: Vec<Recording> = plain_demos(3, 5, 0.02)
        .into_iter()
        .map(|(d, _)| d)
        .collect();
    let framed: Vec<Recording> = plain_demos
        .iter()
        .map(|d| {
            d.clone()
                .with_frames(vec![vec![Frame::identity(2)]; d.len()])
                .unwrap()
        })
        .collect();
    let options = FitOptions::new(3, 2, 0.05).unwrap();
    let plain = fit::<Gaussian, DurationKind>(&plain_demos, &options).unwrap();
    let tp = fit::<TpGaussian, DurationKind>(&framed, &options).unwrap();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()));
    for (g, t) in plain.model.emissions().iter().zip(tp.model.emissions()) {
        let t = &t.frames()[0];
        assert!(g
            .mean()
            .iter()
            .zip(t.mean().iter())
            .all(|(a, b)| close(*a, *b)));
        assert!(g
            .cov()
            .iter()
            .zip(t.cov().iter())
            .all(|(a, b)| close(*a, *b)));
    }
    assert_eq!(plain.history.len(), tp.history.len());
    assert!(plain
        .history
        .iter()
        .zip(&tp.history)
        .all(|(a, b)| close(*a, *b)));
    assert_eq!(plain.report.parameters, tp.report.parameters);
    // The forward variable of the TP model on the projected observations
    // is the plain one's.
    let nb = options.nb_deriv();
    let (obs, framed_obs) = (
        plain_demos[0].observations(nb, 0.05),
        framed[0].observations(nb, 0.05),
    );
    let h = forward(plain.model.hsmm(), Some(&obs), Inputs::None, obs.len()).unwrap();
    let h_tp = forward(tp.model.hsmm(), Some(&framed_obs), Inputs::None, obs.len()).unwrap();
    for t in 0..obs.len() {
        assert!(
            h.row(t).iter().zip(h_tp.row(t)).all(|(a, b)| close(*a, *b)),
            "step {t}"
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(6))]

    /// The semi-Markov EM with TP emissions never lowers its objective.
    #[test]
    fn the_objective_never_falls_with_task_frames(seed in 0u64..1000, count in 3usize..6) {
        let options = FitOptions::new(3, 2, 0.05).unwrap().with_seed(seed);
        let fitted = fit::<TpGaussian, DurationKind>(&demos(seed, count, 0.02), &options).unwrap();
        let h = &fitted.history;
        prop_assert!(h.len() > 1, "{:?}", h);
        prop_assert!(h.windows(2).all(|w| w[1] >= w[0] - 1e-9 * w[0].abs()), "{:?}", h);
    }
}
