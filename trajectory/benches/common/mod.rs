//! A model shared by the benches: K = 6 states over `[x, dx, ddx]` in D = 3
//! (nb_deriv = 3), dt = 0.01, and a left-right state sequence.

use gauss::Gaussian;
use nalgebra::{DMatrix, DVector};
use trajectory::Retriever;

pub const D: usize = 3;
pub const NB: usize = 3;
pub const DT: f64 = 0.01;

pub fn retriever() -> Retriever {
    Retriever::new(&emissions(), NB, DT).expect("bench model")
}

pub fn emissions() -> Vec<Gaussian> {
    emissions_with(0.0)
}

/// [`emissions`] with the axes coupled (correlation `coupling` times the
/// derivative one between different axes), as in a fitted model: the
/// retrieval cannot split by axis.
#[allow(dead_code)]
pub fn emissions_coupled() -> Vec<Gaussian> {
    emissions_with(0.2)
}

#[allow(dead_code)]
pub fn retriever_coupled() -> Retriever {
    Retriever::new(&emissions_coupled(), NB, DT).expect("bench model")
}

/// Covariances `s_r s_c A[r / d][c / d] B[r % d][c % d]` (`A`: 1 on the
/// diagonal, 0.3 off; `B`: 1 on the diagonal, `coupling` off), positive
/// definite as a Kronecker product of positive definite matrices.
fn emissions_with(coupling: f64) -> Vec<Gaussian> {
    let (d, nb, dt) = (D, NB, DT);
    let e = d * nb;
    let emissions: Vec<Gaussian> = (0..6)
        .map(|i| {
            let mean = DVector::from_fn(e, |j, _| {
                if j < d {
                    (i + j) as f64
                } else {
                    0.1 * j as f64
                }
            });
            let cov = DMatrix::from_fn(e, e, |r, c| {
                let s = 0.01 / dt.powi((r / d) as i32) * 0.01 / dt.powi((c / d) as i32);
                let a = if r / d == c / d { 1.0 } else { 0.3 };
                let b = if r % d == c % d { 1.0 } else { coupling };
                a * b * s
            });
            Gaussian::new(mean, cov).expect("bench model")
        })
        .collect();
    emissions
}

/// `len` steps visiting the 6 states left to right, `len / 6` steps each.
pub fn states(len: usize) -> Vec<usize> {
    (0..len).map(|t| (t * 6 / len).min(5)).collect()
}

/// The baseline of `cargo xtask bench` (what PbD toolboxes do): eq. (19)-(20)
/// with dense matrices. `Phi' W Phi` and `Phi' W mu` are accumulated from
/// the per-step blocks (border rule of conventions section 4), then a dense
/// Cholesky solve and the dense inverse, whose diagonal D x D blocks are the
/// position covariances. Returns x and the blocks.
#[allow(dead_code)]
pub fn dense_retrieve(emissions: &[Gaussian], states: &[usize]) -> (DVector<f64>, Vec<f64>) {
    let (d, nb, dt) = (D, NB, DT);
    let len = states.len();
    let n = len * d;
    let coef = [
        vec![1.0],
        vec![-1.0 / dt, 1.0 / dt],
        vec![1.0 / (dt * dt), -2.0 / (dt * dt), 1.0 / (dt * dt)],
    ];
    let mut a = DMatrix::zeros(n, n);
    let mut b = DVector::zeros(n);
    for (t, &s) in states.iter().enumerate() {
        let m = nb.min(len - t);
        // Local Phi: (m d) x (m d) over x_t..x_{t+m-1}.
        let phi = DMatrix::from_fn(m * d, m * d, |r, c| {
            if r % d == c % d {
                coef[r / d].get(c / d).copied().unwrap_or(0.0)
            } else {
                0.0
            }
        });
        let g = &emissions[s];
        let sub = g.cov().view((0, 0), (m * d, m * d)).into_owned();
        let w = sub.try_inverse().expect("SPD");
        let pw = phi.transpose() * &w;
        let block = &pw * &phi;
        let rhs = &pw * g.mean().rows(0, m * d);
        let mut view = a.view_mut((t * d, t * d), (m * d, m * d));
        view += &block;
        let mut bv = b.rows_mut(t * d, m * d);
        bv += &rhs;
    }
    let chol = a.cholesky().expect("SPD");
    let x = chol.solve(&b);
    let inv = chol.inverse();
    let mut blocks = Vec::with_capacity(len * d * d);
    for t in 0..len {
        for r in 0..d {
            for c in 0..d {
                blocks.push(inv[(t * d + r, t * d + c)]);
            }
        }
    }
    (x, blocks)
}
