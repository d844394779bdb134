//! Finite-horizon (batch) LQR tracking by the backward Riccati recursion.

use crate::dare::gain;
use crate::system::{check_len, DoubleIntegrator};
use crate::tracker::{check_r, schedule_tracker, Reference, Schedule};
use crate::LqrError;
use nalgebra::{DMatrix, DVector};

/// Finite-horizon LQR over the whole reference: minimises
/// `sum_{t=0}^{T} (xi_t - target_t)' Q_t (xi_t - target_t) + sum_{t<T} nu_t' R nu_t`
/// with `Q_t = diag((Sigma^x_t)^-1, 0)` (eq. 22), `R = r I`, and the
/// terminal step `T` weighted like step `T-1` (its target held). The
/// backward recursion `P_t = Q_t + A'P_{t+1}(A - B K_t)`,
/// `K_t = (R + B'P_{t+1}B)^-1 B'P_{t+1}A`, `p_t = Q_t target_t + (A - BK_t)' p_{t+1}`
/// gives `nu_t = K_t (target_t - xi_t) + f_t`,
/// `f_t = (R + B'P_{t+1}B)^-1 B'p_{t+1} - K_t target_t`.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchTracker {
    schedule: Schedule,
}

impl BatchTracker {
    /// The time-varying gains and feed-forward terms for `reference`.
    ///
    /// # Errors
    /// [`LqrError::Dimension`] when `system` and `reference` disagree on `D`,
    /// [`LqrError::Parameter`] for `r` not positive and finite,
    /// [`LqrError::AtStep`] when the recursion breaks down numerically.
    pub fn new(system: &DoubleIntegrator, reference: &Reference, r: f64) -> Result<Self, LqrError> {
        let d = reference.dim();
        check_len("reference D", system.dim(), d)?;
        check_r(r)?;
        let len = reference.len();
        let (a, b) = (system.a(), system.b());
        let rm = DMatrix::identity(d, d) * r;
        let mut gains = vec![0.0; len * 2 * d * d];
        let mut feedforward = vec![0.0; len * d];
        let q_last = reference.weight(len - 1);
        let target = |t: usize| DVector::from_column_slice(reference.target(t));
        let mut p_vec = &q_last * target(len - 1);
        let mut p = q_last;
        for t in (0..len).rev() {
            let at_step = |e: LqrError| LqrError::AtStep {
                step: t,
                source: Box::new(e),
            };
            let k = gain(&a, &b, &rm, &p).map_err(at_step)?;
            let s = &rm + b.transpose() * &p * &b;
            let f = s
                .cholesky()
                .ok_or_else(|| {
                    at_step(LqrError::NotDefinite {
                        what: "R + B'PB".into(),
                        kind: "positive definite",
                    })
                })?
                .solve(&(b.transpose() * &p_vec));
            let q = reference.weight(t);
            let x_ref = target(t);
            let f = f - &k * &x_ref;
            let closed = &a - &b * &k;
            let p_next = &q + a.transpose() * &p * &closed;
            p = (&p_next + p_next.transpose()) * 0.5;
            p_vec = &q * &x_ref + closed.transpose() * &p_vec;
            if p.iter().chain(p_vec.iter()).any(|v| !v.is_finite()) {
                return Err(at_step(LqrError::NonFinite {
                    what: "Riccati recursion".into(),
                }));
            }
            gains[t * 2 * d * d..(t + 1) * 2 * d * d].copy_from_slice(k.transpose().as_slice());
            feedforward[t * d..(t + 1) * d].copy_from_slice(f.as_slice());
        }
        Ok(BatchTracker {
            schedule: Schedule {
                d,
                len,
                gains,
                targets: reference.targets_all().to_vec(),
                feedforward,
            },
        })
    }
}

schedule_tracker!(BatchTracker);
