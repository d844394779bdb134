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

/// Dense `Phi` (kept rows only), whitened per step by `L^-1` with `L L'` the
/// kept sub-block of each covariance (footnote 5), then a dense QR: the
/// reference does not square the condition number of `Phi' W Phi`.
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
    let mut white = DMatrix::zeros(rows, rows);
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
        let linv = sub.cholesky().unwrap().l().try_inverse().unwrap();
        white.view_mut((r0, r0), (m * d, m * d)).copy_from(&linv);
        mu.rows_mut(r0, m * d).copy_from(&g.mean().rows(0, m * d));
        r0 += m * d;
    }
    let qr = (&white * &phi).qr();
    let r = qr.r();
    let x = r
        .solve_upper_triangular(&(qr.q().transpose() * &white * &mu))
        .unwrap();
    let rinv = r
        .solve_upper_triangular(&DMatrix::identity(len * d, len * d))
        .unwrap();
    let inv = &rinv * rinv.transpose();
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

/// A covariance over `[x, dx, ddx]`; with `scaled`, block `k` is scaled by
/// `dt^-k` (well-conditioned whitened rows), else not (ill-conditioned
/// `Phi' W Phi` for small `dt`).
fn spd(d: usize, nb: usize, dt: f64, scaled: bool, vals: &[f64]) -> DMatrix<f64> {
    let e = d * nb;
    let mut it = vals.iter().cycle();
    let m = DMatrix::from_fn(e, e, |_, _| *it.next().unwrap());
    let s = DMatrix::from_diagonal(&DVector::from_fn(e, |i, _| block_scale(dt, scaled, i / d)));
    &s * (&m * m.transpose() + DMatrix::identity(e, e) * 0.05) * &s
}

fn block_scale(dt: f64, scaled: bool, k: usize) -> f64 {
    if scaled {
        0.1 / dt.powi(k as i32)
    } else {
        0.3
    }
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
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn banded_matches_dense(
        d in 1usize..=3,
        nb in 1usize..=3,
        len in 1usize..=240,
        k in 1usize..=4,
        dt in prop_oneof![Just(0.002f64), (0.002f64.ln()..0.2f64.ln()).prop_map(f64::exp)],
        scaled in any::<bool>(),
        scale in 0.1f64..10.0,
        vals in proptest::collection::vec(-1.0f64..1.0, 200),
        seed in any::<u64>(),
    ) {
        let e = d * nb;
        let emissions: Vec<Gaussian> = (0..k)
            .map(|i| {
                let cov = spd(d, nb, dt, scaled, &vals[i * 7..]);
                let mean = DVector::from_fn(e, |j, _| {
                    vals[(i * 13 + j * 3) % 200] * block_scale(dt, scaled, j / d) * 10.0
                });
                Gaussian::new(mean, cov).unwrap()
            })
            .collect();
        let states: Vec<usize> = (0..len)
            .map(|t| ((seed >> (t % 60)) as usize + t / 7) % k)
            .collect();
        let r = Retriever::new(&emissions, nb, dt).unwrap();
        let got = r.retrieve(&states, scale).unwrap();
        let want = dense(&emissions, nb, dt, &states, scale);
        rel_close(got.positions(), want.x.as_slice(), 1e-8)
            .map_err(|m| TestCaseError::fail(format!("x_hat: {m}")))?;
        // zeta_hat relative to the size of each derivative block.
        for kb in 0..nb {
            let block = |z: &[f64]| -> Vec<f64> {
                z.chunks(e).flat_map(|row| row[kb * d..(kb + 1) * d].to_vec()).collect()
            };
            rel_close(&block(got.zeta_hat()), &block(&want.zeta), 1e-8)
                .map_err(|m| TestCaseError::fail(format!("zeta block {kb}: {m}")))?;
        }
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
