//! The two trackers: agreement with the DARE, closed-loop tracking, and
//! input checks.

use lqr::{
    solve_dare, BatchTracker, Controller, DoubleIntegrator, InfiniteHorizonTracker, LqrError,
    Reference,
};
use nalgebra::DMatrix;

/// A D = 2 reference `[x0, x1, dx0, dx1, ddx0, ddx1]`: a ramp in x0 (unit
/// velocity), x1 = 0.5, the given accelerations; correlated covariances
/// that vary with t.
fn reference(len: usize, dt: f64, ddx: [f64; 2]) -> (Vec<f64>, Vec<f64>) {
    let mut zeta = Vec::new();
    let mut covs = Vec::new();
    for t in 0..len {
        let x = t as f64 * dt;
        zeta.extend_from_slice(&[x, 0.5, 1.0, 0.0, ddx[0], ddx[1]]);
        let s = 1e-3 * (1.0 + 0.5 * (t as f64 * 0.1).sin());
        covs.extend_from_slice(&[s, 0.3 * s, 0.3 * s, 2.0 * s]);
    }
    (zeta, covs)
}

#[test]
fn infinite_horizon_gains_are_the_dare_gains_of_each_step() {
    let dt = 0.01;
    let sys = DoubleIntegrator::new(2, dt).unwrap();
    let (zeta, covs) = reference(50, dt, [0.25, -0.5]);
    let reference = Reference::new(2, 3, &zeta, &covs).unwrap();
    let tracker = InfiniteHorizonTracker::new(&sys, &reference, 0.1, true).unwrap();
    assert_eq!(tracker.gains().len(), 50 * 2 * 4);
    for t in [0, 17, 49] {
        let cov = DMatrix::from_row_slice(2, 2, &covs[t * 4..(t + 1) * 4]);
        let mut q = DMatrix::zeros(4, 4);
        q.view_mut((0, 0), (2, 2))
            .copy_from(&cov.try_inverse().unwrap());
        let sol = solve_dare(&sys.a(), &sys.b(), &q, &(DMatrix::identity(2, 2) * 0.1)).unwrap();
        let k = tracker.gain(t).unwrap();
        assert!((&k - &sol.k).norm() <= 1e-9 * sol.k.norm(), "step {t}");
        assert_eq!(
            k.transpose().as_slice(),
            &tracker.gains()[t * 8..(t + 1) * 8]
        );
    }
    assert_eq!(&tracker.feedforward()[..2], &[0.25, -0.5][..]);
}

#[test]
fn batch_gains_approach_the_dare_gain_far_from_the_end() {
    let dt = 0.02;
    let sys = DoubleIntegrator::new(1, dt).unwrap();
    let len = 3000;
    let zeta = vec![0.3; len];
    let covs = vec![1e-2; len];
    let reference = Reference::new(1, 1, &zeta, &covs).unwrap();
    let batch = BatchTracker::new(&sys, &reference, 1e-2).unwrap();
    let inf = InfiniteHorizonTracker::new(&sys, &reference, 1e-2, false).unwrap();
    let (kb, ki) = (batch.gain(0).unwrap(), inf.gain(0).unwrap());
    assert!((&kb - &ki).norm() <= 1e-8 * ki.norm());
    // Near the end the horizon is short and the gain differs.
    let k_end = batch.gain(len - 1).unwrap();
    assert!((&k_end - &ki).norm() > 1e-3 * ki.norm());
    // A reachable constant reference needs no feed-forward: f_t = 0.
    assert!(batch.feedforward()[0].abs() < 1e-9);
}

fn run(
    ctrl: &mut impl Controller<Error = LqrError>,
    sys: &DoubleIntegrator,
    len: usize,
) -> Vec<f64> {
    let mut xi = vec![0.0; ctrl.state_dim()];
    let mut nu = vec![0.0; ctrl.command_dim()];
    let mut path = Vec::new();
    for t in 0..len {
        ctrl.command(t, &xi, &mut nu).unwrap();
        sys.step(&mut xi, &nu).unwrap();
        path.extend_from_slice(&xi);
    }
    path
}

#[test]
fn both_trackers_follow_a_ramp() {
    let dt = 0.01;
    let len = 400;
    let sys = DoubleIntegrator::new(2, dt).unwrap();
    let (zeta, covs) = reference(len, dt, [0.0, 0.0]);
    let reference = Reference::new(2, 3, &zeta, &covs).unwrap();
    let mut inf = InfiniteHorizonTracker::new(&sys, &reference, 1e-3, true).unwrap();
    let mut batch = BatchTracker::new(&sys, &reference, 1e-3).unwrap();
    for path in [run(&mut inf, &sys, len), run(&mut batch, &sys, len)] {
        let t = len - 50;
        // xi_{t+1} after the command of step t, against x_hat_{t+1}.
        let (x0, x1) = (path[t * 4], path[t * 4 + 1]);
        assert!((x0 - (t + 1) as f64 * dt).abs() < 0.02, "{x0}");
        assert!((x1 - 0.5).abs() < 1e-3, "{x1}");
    }
}

#[test]
fn bad_input_is_refused() {
    let sys = DoubleIntegrator::new(1, 0.01).unwrap();
    assert!(matches!(
        Reference::new(1, 2, &[], &[]),
        Err(LqrError::Empty(_))
    ));
    assert!(matches!(
        Reference::new(1, 2, &[0.0, 0.0, 1.0], &[1.0]),
        Err(LqrError::Dimension { .. })
    ));
    assert!(matches!(
        Reference::new(1, 4, &[0.0; 4], &[1.0]),
        Err(LqrError::Parameter { .. })
    ));
    let err = Reference::new(1, 1, &[0.0, 0.0], &[1.0, -1.0]).unwrap_err();
    assert_eq!(err.to_string(), "position_covs[1]: not positive definite");
    let err = Reference::new(2, 1, &[0.0, 0.0], &[1.0, 0.5, 0.0, 1.0]).unwrap_err();
    assert_eq!(err.to_string(), "position_covs[0]: not symmetric");
    assert!(Reference::new(1, 1, &[f64::NAN], &[1.0]).is_err());
    let reference = Reference::new(1, 1, &[0.0, 0.0], &[1.0, 1.0]).unwrap();
    for r in [0.0, -1.0, f64::NAN] {
        assert!(InfiniteHorizonTracker::new(&sys, &reference, r, false).is_err());
        assert!(BatchTracker::new(&sys, &reference, r).is_err());
    }
    let sys2 = DoubleIntegrator::new(2, 0.01).unwrap();
    assert!(InfiniteHorizonTracker::new(&sys2, &reference, 1.0, false).is_err());
    let mut ctrl = InfiniteHorizonTracker::new(&sys, &reference, 1.0, false).unwrap();
    let mut nu = [0.0];
    assert_eq!(
        ctrl.command(2, &[0.0, 0.0], &mut nu),
        Err(LqrError::Step {
            step: 2,
            horizon: 2
        })
    );
    assert!(ctrl.command(0, &[0.0], &mut nu).is_err());
    assert!(ctrl.command(0, &[0.0, 0.0], &mut []).is_err());
    assert!(ctrl.command(0, &[f64::NAN, 0.0], &mut nu).is_err());
    assert!(ctrl.gain(2).is_err());
}
