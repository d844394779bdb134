//! DARE: residual, closed-loop stability, agreement with Newton-Kleinman
//! (Hewer) iteration, and the axis-split tracker gains.

use gauss::proptest::spd_with_eigenvalues;
use lqr::dare::{gain, solve_axis, spectral_radius};
use lqr::{solve_dare, DoubleIntegrator, LqrError, LqrTracker, Reference};
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

/// A dimension D in 1..=3 and a random SPD `D x D` covariance with
/// eigenvalues in [1e-4, 1e-1].
fn covariance() -> impl Strategy<Value = DMatrix<f64>> {
    (1usize..=3).prop_flat_map(|d| spd_with_eigenvalues(d, 1e-4, 1e-1))
}

fn weight(cov: &DMatrix<f64>) -> DMatrix<f64> {
    let d = cov.nrows();
    let mut q = DMatrix::zeros(2 * d, 2 * d);
    q.view_mut((0, 0), (d, d))
        .copy_from(&cov.clone().try_inverse().unwrap());
    (&q + q.transpose()) * 0.5
}

/// The textbook residual `A'PA - P - A'PB (R + B'PB)^-1 B'PA + Q`, relative.
fn residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> f64 {
    let s = r + b.transpose() * p * b;
    let bpa = b.transpose() * p * a;
    let res = a.transpose() * p * a - p - bpa.transpose() * s.try_inverse().unwrap() * &bpa + q;
    res.norm() / (p.norm() + q.norm())
}

/// The stabilising solution by Newton-Kleinman (Hewer) iteration, independent
/// of doubling: from a stabilising `K`, solve the Lyapunov equation
/// `P = Ac' P Ac + Q + K'RK` (`Ac = A - BK`) densely by Kronecker products,
/// then `K = (R + B'PB)^-1 B'PA`, until `P` stops changing.
fn hewer(sys: &DoubleIntegrator, q: &DMatrix<f64>, r: &DMatrix<f64>) -> DMatrix<f64> {
    let (a, b) = (sys.a(), sys.b());
    let (n, d) = (a.nrows(), b.ncols());
    // A stabilising start: per axis the PD law nu = -w^2 x - 2 w dx, w dt = 0.1.
    let w = 0.1 / sys.dt();
    let mut k = DMatrix::zeros(d, n);
    for i in 0..d {
        k[(i, i)] = w * w;
        k[(i, d + i)] = 2.0 * w;
    }
    assert!(spectral_radius(&(&a - &b * &k)).unwrap() < 1.0);
    let mut p = DMatrix::<f64>::zeros(n, n);
    for _ in 0..100 {
        let ac = &a - &b * &k;
        let act = ac.transpose();
        let kron = act.kronecker(&act);
        let lhs = DMatrix::identity(n * n, n * n) - kron;
        let m = q + k.transpose() * r * &k;
        let vec_m = DVector::from_column_slice(m.as_slice());
        let vec_p = lhs.lu().solve(&vec_m).unwrap();
        let next = DMatrix::from_column_slice(n, n, vec_p.as_slice());
        let next = (&next + next.transpose()) * 0.5;
        let change = (&next - &p).norm() / next.norm();
        p = next;
        k = gain(&a, &b, r, &p).unwrap();
        if change < 1e-13 {
            return p;
        }
    }
    panic!("Hewer iteration did not converge");
}

fn rel(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    (a - b).norm() / b.norm()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    #[test]
    fn residual_is_zero_and_closed_loop_stable(
        cov in covariance(),
        dt in 0.002f64..0.04,
        log_r in -6.0f64..3.0,
    ) {
        let d = cov.nrows();
        let sys = DoubleIntegrator::new(d, dt).unwrap();
        let (a, b) = (sys.a(), sys.b());
        let q = weight(&cov);
        let r = DMatrix::identity(d, d) * 10f64.powf(log_r);
        let sol = solve_dare(&a, &b, &q, &r).unwrap();
        prop_assert!(residual(&a, &b, &q, &r, &sol.p) < 1e-10);
        let radius = spectral_radius(&(&a - &b * &sol.k)).unwrap();
        prop_assert!(radius < 1.0, "radius {}", radius);
        prop_assert!((radius - sol.spectral_radius).abs() < 1e-9);
        prop_assert!(sol.p.clone().symmetric_eigenvalues().min() > -1e-12 * sol.p.amax());
    }

    #[test]
    fn gains_match_newton_kleinman(
        cov in covariance(),
        dt in 0.002f64..0.04,
        log_r in -3.0f64..0.0,
    ) {
        let d = cov.nrows();
        let sys = DoubleIntegrator::new(d, dt).unwrap();
        let (a, b) = (sys.a(), sys.b());
        let q = weight(&cov);
        let r = DMatrix::identity(d, d) * 10f64.powf(log_r);
        let p_ref = hewer(&sys, &q, &r);
        let k_ref = gain(&a, &b, &r, &p_ref).unwrap();
        let sol = solve_dare(&a, &b, &q, &r).unwrap();
        prop_assert!(rel(&sol.p, &p_ref) < 1e-6, "P: {}", rel(&sol.p, &p_ref));
        prop_assert!(rel(&sol.k, &k_ref) < 1e-6, "K: {}", rel(&sol.k, &k_ref));
        // The axis-split tracker gives the same gain.
        let zeta = vec![0.0; 2 * d];
        let reference = Reference::new(d, 2, &zeta, cov.transpose().as_slice()).unwrap();
        let tracker = LqrTracker::infinite_horizon(sys, &reference, r[(0, 0)], false).unwrap();
        let k = tracker.gain(0).unwrap();
        prop_assert!(rel(&k, &k_ref) < 1e-6, "tracker K: {}", rel(&k, &k_ref));
    }
}

#[test]
fn extreme_control_weights_and_time_steps() {
    for dt in [0.002, 0.04] {
        for r in [1e-6, 1e-3, 1.0, 1e3] {
            for q in [1.0, 1e2, 1e4] {
                let sys = DoubleIntegrator::new(1, dt).unwrap();
                let (p, k) = solve_axis(&sys, q, r).unwrap();
                let (a, b) = (sys.a(), sys.b());
                let qm = DMatrix::from_row_slice(2, 2, &[q, 0.0, 0.0, 0.0]);
                let rm = DMatrix::from_element(1, 1, r);
                let pd = DMatrix::from_column_slice(2, 2, p.as_slice());
                assert!(
                    residual(&a, &b, &qm, &rm, &pd) < 1e-10,
                    "dt {dt} r {r} q {q}"
                );
                let kd = DMatrix::from_row_slice(1, 2, &[k[0], k[1]]);
                assert!(spectral_radius(&(&a - &b * &kd)).unwrap() < 1.0);
                let full = solve_dare(&a, &b, &qm, &rm).unwrap();
                assert!(rel(&kd, &full.k) < 1e-8, "dt {dt} r {r} q {q}");
            }
        }
    }
}

#[test]
fn scalar_closed_form() {
    // A = a, B = 1, Q = q, R = r: r p^2 ... p = (q + a^2 r - r + sqrt((q + a^2 r - r)^2 + 4 q r)) / 2.
    let (aa, q, r): (f64, f64, f64) = (1.3, 2.0, 0.5);
    let c = q + aa * aa * r - r;
    let p = 0.5 * (c + (c * c + 4.0 * q * r).sqrt());
    let one = |v: f64| DMatrix::from_element(1, 1, v);
    let sol = solve_dare(&one(aa), &one(1.0), &one(q), &one(r)).unwrap();
    assert!((sol.p[(0, 0)] - p).abs() < 1e-12 * p);
}

#[test]
fn undetectable_or_invalid_problems_are_errors() {
    let sys = DoubleIntegrator::new(1, 0.01).unwrap();
    let (a, b) = (sys.a(), sys.b());
    let r = DMatrix::identity(1, 1);
    // Q = 0 sees no mode of the marginally stable double integrator.
    let err = solve_dare(&a, &b, &DMatrix::zeros(2, 2), &r).unwrap_err();
    assert!(
        matches!(
            err,
            LqrError::NotStabilising { .. } | LqrError::NotConverged { .. }
        ),
        "{err}"
    );
    let q = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
    assert!(matches!(
        solve_dare(&a, &b, &q, &r),
        Err(LqrError::NotDefinite { .. })
    ));
    assert!(matches!(
        solve_dare(&a, &b, &DMatrix::zeros(2, 2), &(r.clone() * 0.0)),
        Err(LqrError::NotDefinite { .. })
    ));
    assert!(matches!(
        solve_dare(&a, &b, &DMatrix::zeros(3, 3), &r),
        Err(LqrError::Dimension { .. })
    ));
    let mut q_nan = DMatrix::identity(2, 2);
    q_nan[(1, 1)] = f64::NAN;
    assert!(matches!(
        solve_dare(&a, &b, &q_nan, &r),
        Err(LqrError::NonFinite { .. })
    ));
    assert!(solve_axis(&sys, 0.0, 1.0).is_err());
    assert!(solve_axis(&sys, 1.0, f64::INFINITY).is_err());
}
