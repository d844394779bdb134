//! The banded retrieval against a dense weighted least squares of eq. (19)-(20)
//! with the conventions' border rule, written independently of the crate's internals.

use gauss::proptest::{dvector, gaussian, spd};
use gauss::Gaussian;
use nalgebra::{DMatrix, DVector};
use proptest::collection::vec;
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

/// `d`, `nb`, `dt`, `k` emissions over `[x, dx, ddx]` and a state sequence
/// of length 1..=240. With `scaled`, the covariance's block `k` is scaled by
/// `dt^-k` (well-conditioned whitened rows), else not (ill-conditioned
/// `Phi' W Phi` for small `dt`); the means are scaled alike.
fn problem() -> impl Strategy<Value = (usize, usize, f64, Vec<Gaussian>, Vec<usize>)> {
    let dt = prop_oneof![
        Just(0.002f64),
        (0.002f64.ln()..0.2f64.ln()).prop_map(f64::exp)
    ];
    (
        1usize..=3,
        1usize..=3,
        1usize..=240,
        1usize..=4,
        dt,
        any::<bool>(),
    )
        .prop_flat_map(|(d, nb, len, k, dt, scaled)| {
            let e = d * nb;
            let s = DVector::from_fn(e, |i, _| block_scale(dt, scaled, i / d));
            let s10 = &s * 10.0;
            let s = DMatrix::from_diagonal(&s);
            let mean = dvector(e, -1.0..1.0).prop_map(move |m| m.component_mul(&s10));
            let cov = spd(e, 0.05).prop_map(move |c| &s * c * &s);
            (
                Just(d),
                Just(nb),
                Just(dt),
                vec(gaussian(mean, cov), k),
                vec(0..k, len),
            )
        })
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
    fn banded_matches_dense((d, nb, dt, emissions, states) in problem(), scale in 0.1f64..10.0) {
        let (e, len) = (d * nb, states.len());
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
