//! The two trackers: agreement with the DARE, closed-loop tracking, and
//! input checks.

use lqr::{
    solve_dare, Controller, DoubleIntegrator, LinearSystem, LqrError, LqrTracker, Reference,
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
    let tracker = LqrTracker::infinite_horizon(sys, &reference, 0.1, true).unwrap();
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
    let batch = LqrTracker::finite_horizon(sys, &reference, 1e-2).unwrap();
    let inf = LqrTracker::infinite_horizon(sys, &reference, 1e-2, false).unwrap();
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
    for _ in 0..len {
        ctrl.command(&xi, &mut nu).unwrap();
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
    let mut inf = LqrTracker::infinite_horizon(sys, &reference, 1e-3, true).unwrap();
    let mut batch = LqrTracker::finite_horizon(sys, &reference, 1e-3).unwrap();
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
        assert!(LqrTracker::infinite_horizon(sys, &reference, r, false).is_err());
        assert!(LqrTracker::finite_horizon(sys, &reference, r).is_err());
    }
    let sys2 = DoubleIntegrator::new(2, 0.01).unwrap();
    assert!(LqrTracker::infinite_horizon(sys2, &reference, 1.0, false).is_err());
    let mut ctrl = LqrTracker::infinite_horizon(sys, &reference, 1.0, false).unwrap();
    let mut nu = [0.0];
    assert!(ctrl.command(&[0.0], &mut nu).is_err());
    assert!(ctrl.command(&[0.0, 0.0], &mut []).is_err());
    assert!(ctrl.command(&[f64::NAN, 0.0], &mut nu).is_err());
    assert_eq!(ctrl.current_step(), 0, "a refused command does not advance");
    ctrl.command(&[0.0, 0.0], &mut nu).unwrap();
    ctrl.command(&[0.0, 0.0], &mut nu).unwrap();
    assert_eq!(
        ctrl.command(&[0.0, 0.0], &mut nu),
        Err(LqrError::Step {
            step: 2,
            horizon: 2
        })
    );
    assert_eq!(
        ctrl.command_at(2, &[0.0, 0.0], &mut nu),
        Err(LqrError::Step {
            step: 2,
            horizon: 2
        })
    );
    assert!(ctrl.seek(2).is_err());
    ctrl.seek(1).unwrap();
    assert!(ctrl.command(&[0.0, 0.0], &mut nu).is_ok());
    assert!(ctrl.gain(2).is_err());
    // Feed-forward is the double integrator's ddx: refused for another system.
    let general = LinearSystem::new(sys.a(), sys.b()).unwrap();
    assert!(LqrTracker::infinite_horizon(&general, &reference, 1.0, true).is_err());
    // A state that is not whole blocks of D.
    let odd = LinearSystem::new(DMatrix::identity(3, 3), DMatrix::identity(3, 1)).unwrap();
    let ref2 = Reference::new(2, 1, &[0.0, 0.0], &[1.0, 0.0, 0.0, 1.0]).unwrap();
    assert!(matches!(
        LqrTracker::infinite_horizon(&odd, &ref2, 1.0, false),
        Err(LqrError::Dimension { .. })
    ));
}

#[test]
fn a_general_system_gets_the_dare_gains_and_the_double_integrator_its_fast_path() {
    let dt = 0.02;
    let sys = DoubleIntegrator::new(2, dt).unwrap();
    let (zeta, covs) = reference(20, dt, [0.0, 0.0]);
    let reference = Reference::new(2, 3, &zeta, &covs).unwrap();
    let general = LinearSystem::new(sys.a(), sys.b()).unwrap();
    for finite in [false, true] {
        let build = |s: LinearSystem| {
            if finite {
                LqrTracker::finite_horizon(s, &reference, 0.05).unwrap()
            } else {
                LqrTracker::infinite_horizon(s, &reference, 0.05, false).unwrap()
            }
        };
        let (fast, slow) = (build(sys.into()), build(general.clone()));
        assert!(fast.system().as_double_integrator().is_some());
        for (a, b) in fast.gains().iter().zip(slow.gains()) {
            assert!((a - b).abs() <= 1e-8 * a.abs().max(1.0), "{a} vs {b}");
        }
        for (a, b) in fast.feedforward().iter().zip(slow.feedforward()) {
            assert!((a - b).abs() <= 1e-8 * a.abs().max(1.0), "{a} vs {b}");
        }
    }
}

#[test]
fn a_single_integrator_tracks_positions_only() {
    // xi = x, nu = dx: a system whose state is one block of D.
    let dt = 0.05;
    let a = DMatrix::identity(1, 1);
    let b = DMatrix::from_element(1, 1, dt);
    let sys = LinearSystem::new(a, b).unwrap();
    let reference = Reference::new(1, 2, &[2.0, 0.0], &[1e-2]).unwrap();
    let mut ctrl = LqrTracker::infinite_horizon(&sys, &reference, 1e-3, false).unwrap();
    let (mut xi, mut nu) = ([0.0], [0.0]);
    for _ in 0..200 {
        ctrl.set_reference(&reference).unwrap();
        ctrl.command(&xi, &mut nu).unwrap();
        sys.step(&mut xi, &nu).unwrap();
    }
    assert!((xi[0] - 2.0).abs() < 1e-6, "{}", xi[0]);
}

#[test]
fn set_reference_replans_in_place_like_a_new_tracker() {
    let dt = 0.01;
    let sys = DoubleIntegrator::new(2, dt).unwrap();
    let (zeta, covs) = reference(30, dt, [0.25, -0.5]);
    let full = Reference::new(2, 3, &zeta, &covs).unwrap();
    let mut one = Reference::new(2, 3, &zeta[..6], &covs[..4]).unwrap();
    let mut online = LqrTracker::infinite_horizon(sys, &one, 0.1, true).unwrap();
    let batch = LqrTracker::infinite_horizon(sys, &full, 0.1, true).unwrap();
    let xi = [0.1, 0.2, 0.3, 0.4];
    let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
    for t in 0..30 {
        one.assign(2, 3, &zeta[t * 6..(t + 1) * 6], &covs[t * 4..(t + 1) * 4])
            .unwrap();
        online.set_reference(&one).unwrap();
        online.command(&xi, &mut a).unwrap();
        batch.command_at(t, &xi, &mut b).unwrap();
        assert_eq!(a, b, "step {t}");
    }
    // A failed re-plan leaves no step to command.
    assert!(one
        .assign(2, 3, &zeta[..6], &[1.0, 0.0, 0.0, -1.0])
        .is_err());
    assert!(online.set_reference(&one).is_err());
    assert!(online.command(&xi, &mut a).is_err());
}
