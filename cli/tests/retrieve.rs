//! `adhsmm retrieve` against a dense weighted least squares of eq. (19)-(20)
//! with the conventions' border rule, on random models and state sequences.

mod common;
use common::*;
use gauss::proptest::dvector;
use nalgebra::{DMatrix, DVector};
use proptest::collection::vec;
use proptest::prelude::*;
use serde_json::json;

/// Dense eq. (19)-(20): returns zeta_hat (T x E, undefined derivatives 0) and
/// the position covariance blocks.
fn dense(
    means: &[DVector<f64>],
    covs: &[DMatrix<f64>],
    d: usize,
    nb: usize,
    dt: f64,
    states: &[usize],
    scale: f64,
) -> (Vec<Vec<f64>>, Vec<DMatrix<f64>>) {
    let t_len = states.len();
    let n = t_len * d;
    let coef = |k: usize| -> Vec<f64> {
        match k {
            0 => vec![1.0],
            1 => vec![-1.0 / dt, 1.0 / dt],
            _ => vec![1.0 / (dt * dt), -2.0 / (dt * dt), 1.0 / (dt * dt)],
        }
    };
    // Whitened system T Phi x = T mu (footnote 5), solved by dense QR so that
    // the reference does not square the condition number.
    let mut big = DMatrix::zeros(0, n);
    let mut rhs = DVector::zeros(0);
    for (t, &s) in states.iter().enumerate() {
        let m = (0..nb).filter(|k| t + k < t_len).count();
        // Phi rows of step t: m*d rows.
        let mut phi = DMatrix::zeros(m * d, n);
        for k in 0..m {
            for (j, c) in coef(k).iter().enumerate() {
                for i in 0..d {
                    phi[(k * d + i, (t + j) * d + i)] = *c;
                }
            }
        }
        let sub = covs[s].view((0, 0), (m * d, m * d)).into_owned();
        let l = sub.cholesky().unwrap().l();
        let linv = l.try_inverse().unwrap();
        let mu = means[s].rows(0, m * d).into_owned();
        let rows0 = big.nrows();
        big = big.insert_rows(rows0, m * d, 0.0);
        big.view_mut((rows0, 0), (m * d, n))
            .copy_from(&(&linv * &phi));
        rhs = rhs.insert_rows(rows0, m * d, 0.0);
        rhs.rows_mut(rows0, m * d).copy_from(&(&linv * mu));
    }
    let qr = big.qr();
    let r = qr.r();
    let qtb = qr.q().transpose() * rhs;
    let x = r.solve_upper_triangular(&qtb).unwrap();
    let rinv = r.solve_upper_triangular(&DMatrix::identity(n, n)).unwrap();
    let inv = &rinv * rinv.transpose();
    let mut zeta = Vec::new();
    let mut sig = Vec::new();
    for t in 0..t_len {
        let mut z = vec![0.0; nb * d];
        for k in 0..nb {
            if t + k < t_len {
                for i in 0..d {
                    z[k * d + i] = coef(k)
                        .iter()
                        .enumerate()
                        .map(|(j, c)| c * x[(t + j) * d + i])
                        .sum();
                }
            }
        }
        zeta.push(z);
        sig.push(inv.view((t * d, t * d), (d, d)).into_owned() * scale);
    }
    (zeta, sig)
}

/// One random retrieval problem: `(d, nb, dt, scale)`, the emissions
/// (means, covariances `0.1 A A' + 0.05 I`) and the state sequence, which
/// walks through the states in order with random one-state jumps ahead.
#[allow(clippy::type_complexity)]
fn problem() -> impl Strategy<
    Value = (
        (usize, usize, f64, f64),
        Vec<(DVector<f64>, DMatrix<f64>)>,
        Vec<usize>,
    ),
> {
    let pick = |v: Vec<f64>| proptest::sample::select(v);
    (
        1usize..=3,
        1usize..=3,
        1usize..=4,
        pick(vec![0.002, 0.04, 0.5]),
        proptest::sample::select(vec![1usize, 2, 3, 17, 120, 300]),
        pick(vec![1.0, 0.3, 7.0]),
    )
        .prop_flat_map(|(d, nb, k, dt, t_len, scale)| {
            let e = d * nb;
            let emission = (
                dvector(e, -2.0..2.0),
                gauss::proptest::spd(e, 0.5).prop_map(|c| c * 0.1),
            );
            let states = vec(0usize..2, t_len).prop_map(move |jump| {
                let t_len = jump.len();
                jump.iter()
                    .enumerate()
                    .map(|(t, j)| (t * k / t_len + j) % k)
                    .collect::<Vec<usize>>()
            });
            (Just((d, nb, dt, scale)), vec(emission, k), states)
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(27))]
    #[test]
    fn agrees_with_dense_weighted_least_squares(((d, nb, dt, scale), emissions, states) in problem()) {
        let dir = scratch("retrieve_dense");
        let (e, k, t_len) = (d * nb, emissions.len(), states.len());
        let (means, covs): (Vec<DVector<f64>>, Vec<DMatrix<f64>>) = emissions.into_iter().unzip();
        let model = json!({
            "format": "adhsmm/1", "nb_deriv": nb, "dt": dt,
            "prior": (0..k).map(|i| if i == 0 { 1.0 } else { 0.0 }).collect::<Vec<_>>(),
            "transition": (0..k).map(|i| (0..k).map(|j| if j == (i + 1) % k && k > 1 { 1.0 } else { 0.0 }).collect::<Vec<_>>()).collect::<Vec<_>>(),
            "emissions": (0..k).map(|i| json!({"mean": means[i].iter().copied().collect::<Vec<_>>(), "cov": rows(&covs[i])})).collect::<Vec<_>>(),
            "durations": (0..k).map(|_| json!({"type": "lognormal", "mu": 2.0, "var": 0.1})).collect::<Vec<_>>(),
        });
        let m = write(&dir, "m.json", &model.to_string());
        let s = write(
            &dir,
            "s.csv",
            &csv(
                &["state"],
                &states.iter().map(|&x| vec![x as f64]).collect::<Vec<_>>(),
            ),
        );
        let run = adhsmm([
            "retrieve",
            "--model",
            m.to_str().unwrap(),
            "--states",
            s.to_str().unwrap(),
            "--scale",
            &scale.to_string(),
        ]);
        assert_eq!(run.code, 0, "{}", run.stderr);
        let (header, out) = parse_csv(&run.stdout);
        assert_eq!(header.len(), e + d * d);
        assert_eq!(header[0], "x0");
        assert_eq!(header.last().unwrap(), &format!("c{}_{}", d - 1, d - 1));
        assert_eq!(out.len(), t_len);
        let (zeta, sig) = dense(&means, &covs, d, nb, dt, &states, scale);
        // Compare relative to the size of each block's values.
        let zscale: Vec<f64> = (0..nb)
            .map(|k| {
                zeta.iter()
                    .flat_map(|z| z[k * d..(k + 1) * d].iter())
                    .fold(1e-12f64, |a, x| a.max(x.abs()))
            })
            .collect();
        for t in 0..t_len {
            for j in 0..e {
                let k = j / d;
                assert!(
                    (out[t][j] - zeta[t][j]).abs() <= 1e-8 * zscale[k],
                    "t {t} col {j}: {} vs {}",
                    out[t][j],
                    zeta[t][j]
                );
                if t + k >= t_len {
                    assert_eq!(out[t][j], 0.0);
                }
            }
            for i in 0..d * d {
                let (a, b) = (out[t][e + i], sig[t][(i / d, i % d)]);
                let norm = sig[t][(i / d, i / d)]
                    .abs()
                    .max(sig[t][(i % d, i % d)].abs());
                assert!(
                    (a - b).abs() <= 1e-8 * norm,
                    "t {t} cov {i}: {a} vs {b}"
                );
            }
        }
    }
}

#[test]
fn bad_states_are_refused() {
    let dir = scratch("retrieve_bad");
    let model = json!({
        "format": "adhsmm/1", "nb_deriv": 1, "dt": 0.04, "prior": [1.0, 0.0], "transition": [[0.0, 1.0], [0.0, 0.0]],
        "emissions": [{"mean": [0.0], "cov": [[1.0]]}, {"mean": [1.0], "cov": [[1.0]]}],
        "durations": [{"type": "lognormal", "mu": 2.0, "var": 0.1}, {"type": "lognormal", "mu": 2.0, "var": 0.1}],
    });
    let m = write(&dir, "m.json", &model.to_string());
    let m = m.to_str().unwrap();
    let s = |name: &str, text: &str| write(&dir, name, text).to_str().unwrap().to_string();
    let run = |states: &str, extra: &[&str]| {
        let mut args = vec!["retrieve", "--model", m, "--states", states];
        args.extend_from_slice(extra);
        adhsmm(args)
    };
    assert_eq!(run(&s("ok.csv", "s\n0\n1\n"), &[]).code, 0);
    assert_refused(
        &run(&s("range.csv", "s\n0\n2\n"), &[]),
        "range.csv line 3: 2 is not a state index in 0..2",
    );
    assert_refused(
        &run(&s("frac.csv", "s\n0.5\n"), &[]),
        "0.5 is not a state index",
    );
    assert_refused(&run(&s("empty.csv", "s\n"), &[]), "no data row");
    assert_refused(
        &run(&s("wide.csv", "a,b\n0,1\n"), &[]),
        "wide.csv: 2 columns and none named state",
    );
    // The output of reproduce and decode: its state column is read.
    let reproduced = adhsmm(["reproduce", "--model", m, "--steps", "30"]);
    assert_eq!(reproduced.code, 0, "{}", reproduced.stderr);
    let from_reproduce = run(&s("reproduced.csv", &reproduced.stdout), &[]);
    assert_eq!(from_reproduce.code, 0, "{}", from_reproduce.stderr);
    let (_, rows) = parse_csv(&reproduced.stdout);
    let states: Vec<Vec<f64>> = rows.iter().map(|r| vec![r[0]]).collect();
    let alone = run(&s("states.csv", &csv(&["s"], &states)), &[]);
    assert_eq!(from_reproduce.stdout, alone.stdout);
    let gains = |states: &str| adhsmm(["lqr", "--model", m, "--states", states, "--r", "0.1"]);
    let (a, b) = (
        gains(&s("r2.csv", &reproduced.stdout)),
        gains(&s("s2.csv", &csv(&["s"], &states))),
    );
    assert_eq!((a.code, &a.stdout), (0, &b.stdout), "{}", a.stderr);
    assert_refused(&run(&s("ok2.csv", "s\n0\n"), &["--scale", "0"]), "scale");
    assert_refused(&run(&s("ok3.csv", "s\n0\n"), &["--scale", "-1"]), "scale");
    assert_refused(&run(&s("ok4.csv", "s\n0\n"), &["--scale", "nan"]), "scale");
}
