//! Finite-horizon (batch) LQR tracking by the backward Riccati recursion.

use crate::dare::gain;
use crate::system::LinearSystem;
use crate::{LqrError, Reference};
use nalgebra::{DMatrix, DVector};

/// Finite-horizon LQR over the whole reference: minimises
/// `sum_{t=0}^{T} (xi_t - target_t)' Q_t (xi_t - target_t) + sum_{t<T} nu_t' R nu_t`
/// with `Q_t = diag((Sigma^x_t)^-1, 0)` (eq. 22), `R = r I`, and the
/// terminal step `T` weighted like step `T-1` (its target held). The
/// backward recursion `P_t = Q_t + A'P_{t+1}(A - B K_t)`,
/// `K_t = (R + B'P_{t+1}B)^-1 B'P_{t+1}A`, `p_t = Q_t target_t + (A - BK_t)' p_{t+1}`
/// gives `nu_t = K_t (target_t - xi_t) + f_t`,
/// `f_t = (R + B'P_{t+1}B)^-1 B'p_{t+1} - K_t target_t`, written into
/// `gains` (`T x m x n`, row-major per step) and `feedforward` (`T x m`)
/// for the `targets` (`T x n`).
pub(crate) fn finite_horizon(
    system: &LinearSystem,
    reference: &Reference,
    r: f64,
    targets: &[f64],
    gains: &mut [f64],
    feedforward: &mut [f64],
) -> Result<(), LqrError> {
    let (a, b) = (system.a(), system.b());
    let (n, m, d) = (a.nrows(), b.ncols(), reference.position_dim());
    let len = reference.len();
    let rm = DMatrix::identity(m, m) * r;
    let weight = |t: usize| {
        let mut q = DMatrix::zeros(n, n);
        for row in 0..d {
            for col in 0..d {
                q[(row, col)] = reference.precision(t, row, col);
            }
        }
        q
    };
    let target = |t: usize| DVector::from_column_slice(&targets[t * n..(t + 1) * n]);
    let q_last = weight(len - 1);
    let mut p_vec = &q_last * target(len - 1);
    let mut p = q_last;
    for t in (0..len).rev() {
        let at_step = |e: LqrError| LqrError::AtStep {
            step: t,
            source: Box::new(e),
        };
        let k = gain(a, b, &rm, &p).map_err(at_step)?;
        let s = &rm + b.transpose() * &p * b;
        let f = s
            .cholesky()
            .ok_or_else(|| {
                at_step(LqrError::NotDefinite {
                    what: "R + B'PB".into(),
                    kind: "positive definite",
                })
            })?
            .solve(&(b.transpose() * &p_vec));
        let q = weight(t);
        let x_ref = target(t);
        let f = f - &k * &x_ref;
        let closed = a - b * &k;
        let p_next = &q + a.transpose() * &p * &closed;
        p = (&p_next + p_next.transpose()) * 0.5;
        p_vec = &q * &x_ref + closed.transpose() * &p_vec;
        if p.iter().chain(p_vec.iter()).any(|v| !v.is_finite()) {
            return Err(at_step(LqrError::NonFinite {
                what: "Riccati recursion".into(),
            }));
        }
        gains[t * m * n..(t + 1) * m * n].copy_from_slice(k.transpose().as_slice());
        feedforward[t * m..(t + 1) * m].copy_from_slice(f.as_slice());
    }
    Ok(())
}
