//! The banded retrieval against a dense weighted least squares of eq. (19)-(20)
//! with SPEC's border rule, written independently of the crate's internals.

use gauss::Gaussian;
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;
use trajectory::Retriever;

struct Dense {
    x: DVector<f64>,
    cov: DMatrix<f64>,
    zeta: Vec<f64>,
}

/// Dense `Phi` (kept rows only), `W` = inverse of the kept sub-block of each
/// covariance, then the normal equations solved densely.
fn dense(emissions: &[Gaussian], nb: usize, dt: f64, states: &[usize], scale: f64) -> Dense {
    let e = emissions[0].dim();
    let d = e / nb;
    let len = states.len();
    let coef = [
        vec![1.0],
        vec![-1.0 / dt, 1.0 / dt],
        vec![1.0 / (dt * dt), -2.0 / (dt * dt), 1.0 / (dt * dt)],
    ];
    let kept: Vec<usize> = (0..len).map(|t| nb.min(len - t)).collect();
    let rows: usize = kept.iter().map(|m| m * d).sum();
    let mut phi = DMatrix::zeros(rows, len * d);
    let mut w = DMatrix::zeros(rows, rows);
    let mut mu = DVector::zeros(rows);
    let mut r0 = 0;
    for t in 0..len {
        let m = kept[t];
        for k in 0..m {
            for (j, c) in coef[k].iter().enumerate() {
                for p in 0..d {
                    phi[(r0 + k * d + p, (t + j) * d + p)] = *c;
                }
            }
        }
        let g = &emissions[states[t]];
        let sub = g.cov().view((0, 0), (m * d, m * d)).into_owned();
        let inv = sub.try_inverse().unwrap();
        w.view_mut((r0, r0), (m * d, m * d)).copy_from(&inv);
        mu.rows_mut(r0, m * d).copy_from(&g.mean().rows(0, m * d));
        r0 += m * d;
    }
    let a = phi.transpose() * &w * &phi;
    let inv = a.cholesky().unwrap().inverse();
    let x = &inv * phi.transpose() * &w * &mu;
    let mut zeta = vec![0.0; len * e];
    let zk = &phi * &x;
    let mut r0 = 0;
    for t in 0..len {
        for i in 0..kept[t] * d {
            zeta[t * e + i] = zk[r0 + i];
        }
        r0 += kept[t] * d;
    }
    Dense {
        x,
        cov: inv * scale,
        zeta,
    }
}

fn spd(d: usize, nb: usize, dt: f64, vals: &[f64]) -> DMatrix<f64> {
    let e = d * nb;
    let mut it = vals.iter().cycle();
    let m = DMatrix::from_fn(e, e, |_, _| *it.next().unwrap());
    let s = DMatrix::from_diagonal(&DVector::from_fn(e, |i, _| 0.1 / dt.powi((i / d) as i32)));
    &s * (&m * m.transpose() + DMatrix::identity(e, e) * 0.05) * &s
}

fn rel_close(a: &[f64], b: &[f64], tol: f64) -> Result<(), String> {
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
    let err = a
        .iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    if a.len() == b.len() && err <= tol * scale {
        Ok(())
    } else {
        Err(format!("max error {err:e} vs scale {scale:e}"))
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]
    #[test]
    fn banded_matches_dense(
        d in 1usize..=3,
        nb in 1usize..=3,
        len in 1usize..=240,
        k in 1usize..=4,
        dt in 0.01f64..0.2,
        scale in 0.1f64..10.0,
        vals in proptest::collection::vec(-1.0f64..1.0, 200),
        seed in any::<u64>(),
    ) {
        let e = d * nb;
        let emissions: Vec<Gaussian> = (0..k)
            .map(|i| {
                let cov = spd(d, nb, dt, &vals[i * 7..]);
                let mean = DVector::from_fn(e, |j, _| vals[(i * 13 + j * 3) % 200] / dt.powi((j / d) as i32));
                Gaussian::new(mean, cov).unwrap()
            })
            .collect();
        let states: Vec<usize> = (0..len)
            .map(|t| ((seed >> (t % 60)) as usize + t / 7) % k)
            .collect();
        let r = Retriever::new(&emissions, nb, dt).unwrap();
        let got = r.retrieve(&states, scale).unwrap();
        let want = dense(&emissions, nb, dt, &states, scale);
        prop_assert!(rel_close(got.positions(), want.x.as_slice(), 1e-8).is_ok(), "x_hat");
        rel_close(got.zeta_hat(), &want.zeta, 1e-8).map_err(TestCaseError::fail)?;
        let mut sig = Vec::new();
        for t in 0..len {
            for p in 0..d {
                for q in 0..d {
                    sig.push(want.cov[(t * d + p, t * d + q)]);
                }
            }
        }
        rel_close(got.position_covariances(), &sig, 1e-8).map_err(TestCaseError::fail)?;
        let (mut band_got, mut band_want) = (Vec::new(), Vec::new());
        for t in 0..len {
            for j in 0..nb.min(len - t) {
                let blk = got.cov_block(t, j).unwrap();
                for p in 0..d {
                    for q in 0..d {
                        band_got.push(blk[(p, q)]);
                        band_want.push(want.cov[(t * d + p, (t + j) * d + q)]);
                    }
                }
            }
        }
        rel_close(&band_got, &band_want, 1e-8).map_err(TestCaseError::fail)?;
    }
}
