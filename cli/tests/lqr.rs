//! `adhsmm lqr` against a reference DARE solution: the plain Riccati
//! recursion on the full 2D-state system, iterated to convergence.

mod common;
use common::*;
use gauss::proptest::spd_from_factor;
use gauss::Rng;
use nalgebra::DMatrix;
use serde_json::json;

/// `K = (R + B'PB)^-1 B'PA` with `P` the fixed point of the Riccati recursion.
fn reference_gain(cov: &DMatrix<f64>, dt: f64, r: f64) -> DMatrix<f64> {
    let d = cov.nrows();
    let n = 2 * d;
    let mut a = DMatrix::identity(n, n);
    let mut b = DMatrix::zeros(n, d);
    for i in 0..d {
        a[(i, d + i)] = dt;
        b[(i, i)] = dt * dt / 2.0;
        b[(d + i, i)] = dt;
    }
    let mut q = DMatrix::zeros(n, n);
    q.view_mut((0, 0), (d, d))
        .copy_from(&cov.clone().try_inverse().unwrap());
    let rr = DMatrix::identity(d, d) * r;
    let mut p = q.clone();
    for _ in 0..2_000_000 {
        let s = &rr + b.transpose() * &p * &b;
        let k = s.try_inverse().unwrap() * b.transpose() * &p * &a;
        let next = &q + a.transpose() * &p * &a - a.transpose() * &p * &b * &k;
        let next = (&next + next.transpose()) * 0.5;
        let change = (&next - &p).abs().max();
        p = next;
        if change <= 1e-15 * p.abs().max() {
            break;
        }
    }
    let s = &rr + b.transpose() * &p * &b;
    s.try_inverse().unwrap() * b.transpose() * &p * &a
}

#[test]
fn gains_agree_with_the_riccati_fixed_point() {
    let dir = scratch("lqr_reference");
    let mut checked = 0;
    for (case, (dt, r)) in [
        (0.002, 1e-3),
        (0.002, 1.0),
        (0.01, 0.1),
        (0.04, 1e-3),
        (0.04, 1.0),
        (0.02, 0.03),
    ]
    .into_iter()
    .enumerate()
    {
        let mut rng = Rng::new(case as u64);
        let d = 1 + case % 3;
        let nb = 2;
        let e = d * nb;
        let k = 3;
        let emissions: Vec<_> = (0..k)
            .map(|_| {
                let a = DMatrix::from_fn(e, e, |_, _| rng.normal());
                let cov = spd_from_factor(&(a * 0.05f64.sqrt()), 0.01);
                let rows: Vec<Vec<f64>> = (0..e)
                    .map(|i| (0..e).map(|j| cov[(i, j)]).collect())
                    .collect();
                json!({"mean": (0..e).map(|_| rng.normal()).collect::<Vec<_>>(), "cov": rows})
            })
            .collect();
        let model = json!({
            "format": "adhsmm/1", "nb_deriv": nb, "dt": dt,
            "prior": [1.0, 0.0, 0.0], "transition": [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]],
            "emissions": emissions,
            "durations": (0..k).map(|_| json!({"type": "lognormal", "mu": 2.0, "var": 0.1})).collect::<Vec<_>>(),
        });
        let m = write(&dir, &format!("m{case}.json"), &model.to_string());
        let states: Vec<Vec<f64>> = (0..12).map(|t| vec![(t / 4) as f64]).collect();
        let s = write(&dir, &format!("s{case}.csv"), &csv(&["state"], &states));
        let (m, s) = (m.to_str().unwrap(), s.to_str().unwrap());
        let retrieved = adhsmm(["retrieve", "--model", m, "--states", s]);
        assert_eq!(retrieved.code, 0, "{}", retrieved.stderr);
        let gains = adhsmm(["lqr", "--model", m, "--states", s, "--r", &r.to_string()]);
        assert_eq!(gains.code, 0, "{}", gains.stderr);
        let (_, traj) = parse_csv(&retrieved.stdout);
        let (header, ks) = parse_csv(&gains.stdout);
        assert_eq!(header.len(), 2 * d * d);
        assert_eq!(header[1], "k0_1");
        assert_eq!(ks.len(), traj.len());
        for t in [0, 5, 11] {
            let c = DMatrix::from_row_slice(d, d, &traj[t][e..e + d * d]);
            let want = reference_gain(&c, dt, r);
            let got = DMatrix::from_row_slice(d, 2 * d, &ks[t]);
            let err = (&got - &want).abs().max() / want.abs().max();
            assert!(
                err <= 1e-6,
                "case {case} (dt {dt}, r {r}, D {d}) t {t}: relative error {err}\n{got}\n{want}"
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 18);
}

#[test]
fn bad_r_is_refused() {
    let dir = scratch("lqr_bad");
    let model = json!({
        "format": "adhsmm/1", "nb_deriv": 2, "dt": 0.04, "prior": [1.0], "transition": [[0.0]],
        "emissions": [{"mean": [0.0, 0.0], "cov": [[1.0, 0.0], [0.0, 1.0]]}],
        "durations": [{"type": "lognormal", "mu": 2.0, "var": 0.1}],
    });
    let m = write(&dir, "m.json", &model.to_string());
    let s = write(&dir, "s.csv", "s\n0\n0\n");
    let (m, s) = (m.to_str().unwrap(), s.to_str().unwrap());
    assert_eq!(
        adhsmm(["lqr", "--model", m, "--states", s, "--r", "0.1"]).code,
        0
    );
    assert_refused(
        &adhsmm(["lqr", "--model", m, "--states", s, "--r", "0"]),
        "r",
    );
    assert_refused(
        &adhsmm(["lqr", "--model", m, "--states", s, "--r", "-2"]),
        "r",
    );
    assert_refused(&adhsmm(["lqr", "--model", m, "--states", s]), "--r");
}
