//! The retrieved reference and the infinite-horizon tracker of SPEC section 5
//! (eq. 21-22).

use crate::dare::{solve_axis, symmetric};
use crate::system::{check_len, DoubleIntegrator};
use crate::LqrError;
use nalgebra::{DMatrix, DVector};

/// A reference to track: per step the target `[x_hat_t, dx_hat_t]`, the
/// feed-forward `ddx_hat_t` and the position covariance `Sigma^x_t`, from
/// plain slices (the rows of a retrieved trajectory).
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    d: usize,
    len: usize,
    /// `T x 2D`: `[x, dx]`.
    targets: Vec<f64>,
    /// `T x D`: `ddx`.
    accel: Vec<f64>,
    /// `T x D x D`: eigenvectors of `Sigma^x_t`, column-major per step.
    basis: Vec<f64>,
    /// `T x D`: eigenvalues of `Sigma^x_t` (all > 0).
    variances: Vec<f64>,
}

impl Reference {
    /// From `zeta_hat` (`T` rows of `D * nb_deriv` values `[x, dx, ddx]`,
    /// row-major, SPEC section 4; a missing derivative block counts as 0)
    /// and the position covariances (`T` blocks of `D x D`, row-major).
    ///
    /// # Errors
    /// [`LqrError::Parameter`] for `nb_deriv` not in 1..=3,
    /// [`LqrError::Dimension`], [`LqrError::Empty`] for `T = 0`,
    /// [`LqrError::NonFinite`], [`LqrError::NotDefinite`] naming the step.
    pub fn new(
        d: usize,
        nb_deriv: usize,
        zeta_hat: &[f64],
        position_covs: &[f64],
    ) -> Result<Self, LqrError> {
        if !(1..=3).contains(&nb_deriv) {
            return Err(LqrError::Parameter {
                name: "nb_deriv",
                reason: "must be 1, 2 or 3",
                value: nb_deriv as f64,
            });
        }
        if d == 0 {
            return Err(LqrError::Empty("D"));
        }
        let e = d * nb_deriv;
        let len = zeta_hat.len() / e;
        if len == 0 {
            return Err(LqrError::Empty("zeta_hat"));
        }
        check_len("zeta_hat", len * e, zeta_hat.len())?;
        check_len("position_covs", len * d * d, position_covs.len())?;
        if let Some(i) = zeta_hat.iter().position(|v| !v.is_finite()) {
            return Err(LqrError::NonFinite {
                what: format!("zeta_hat[{}]", i / e),
            });
        }
        let mut targets = vec![0.0; len * 2 * d];
        let mut accel = vec![0.0; len * d];
        let mut basis = Vec::with_capacity(len * d * d);
        let mut variances = Vec::with_capacity(len * d);
        for t in 0..len {
            let row = &zeta_hat[t * e..(t + 1) * e];
            let blocks = nb_deriv.min(2) * d;
            targets[t * 2 * d..t * 2 * d + blocks].copy_from_slice(&row[..blocks]);
            if nb_deriv == 3 {
                accel[t * d..(t + 1) * d].copy_from_slice(&row[2 * d..]);
            }
            let what = || format!("position_covs[{t}]");
            let cov = DMatrix::from_row_slice(d, d, &position_covs[t * d * d..(t + 1) * d * d]);
            symmetric(&what(), &cov)?;
            let eig = cov.symmetric_eigen();
            if eig
                .eigenvalues
                .iter()
                .any(|&s| !(s > 0.0 && (1.0 / s).is_finite()))
            {
                return Err(LqrError::NotDefinite {
                    what: what(),
                    kind: "positive definite",
                });
            }
            basis.extend_from_slice(eig.eigenvectors.as_slice());
            variances.extend_from_slice(eig.eigenvalues.as_slice());
        }
        Ok(Reference {
            d,
            len,
            targets,
            accel,
            basis,
            variances,
        })
    }

    /// Number of axes `D`.
    pub fn dim(&self) -> usize {
        self.d
    }

    /// Number of steps `T`.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Always false: a reference has at least one step.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// `[x_hat_t, dx_hat_t]` (`2D` values) for `t < T`.
    pub(crate) fn target(&self, t: usize) -> &[f64] {
        &self.targets[t * 2 * self.d..(t + 1) * 2 * self.d]
    }

    /// All targets, `T x 2D`.
    pub(crate) fn targets_all(&self) -> &[f64] {
        &self.targets
    }

    /// Eigenvectors (`D x D`) and eigenvalues of `Sigma^x_t`, `t < T`.
    pub(crate) fn eigen(&self, t: usize) -> (DMatrix<f64>, &[f64]) {
        let d = self.d;
        (
            DMatrix::from_column_slice(d, d, &self.basis[t * d * d..(t + 1) * d * d]),
            &self.variances[t * d..(t + 1) * d],
        )
    }

    /// `Q_t = [[(Sigma^x_t)^-1, 0], [0, 0]]` (eq. 22, SPEC section 5), `t < T`.
    pub(crate) fn weight(&self, t: usize) -> DMatrix<f64> {
        let d = self.d;
        let (u, s) = self.eigen(t);
        let w = &u
            * DMatrix::from_diagonal(&DVector::from_iterator(d, s.iter().map(|v| 1.0 / v)))
            * u.transpose();
        let mut q = DMatrix::zeros(2 * d, 2 * d);
        q.view_mut((0, 0), (d, d)).copy_from(&w);
        q
    }
}

/// A schedule of affine feedback laws `nu_t = K_t (target_t - xi) + f_t`:
/// the common form of both trackers.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Schedule {
    pub d: usize,
    pub len: usize,
    /// `T x D x 2D`, row-major per step.
    pub gains: Vec<f64>,
    /// `T x 2D`.
    pub targets: Vec<f64>,
    /// `T x D`.
    pub feedforward: Vec<f64>,
}

impl Schedule {
    pub fn gain(&self, step: usize) -> Result<DMatrix<f64>, LqrError> {
        self.check_step(step)?;
        let n = 2 * self.d * self.d;
        Ok(DMatrix::from_row_slice(
            self.d,
            2 * self.d,
            &self.gains[step * n..(step + 1) * n],
        ))
    }

    fn check_step(&self, step: usize) -> Result<(), LqrError> {
        if step < self.len {
            Ok(())
        } else {
            Err(LqrError::Step {
                step,
                horizon: self.len,
            })
        }
    }

    pub fn command(&self, step: usize, state: &[f64], command: &mut [f64]) -> Result<(), LqrError> {
        let d = self.d;
        self.check_step(step)?;
        check_len("state", 2 * d, state.len())?;
        check_len("command", d, command.len())?;
        if state.iter().any(|v| !v.is_finite()) {
            return Err(LqrError::NonFinite {
                what: format!("state at step {step}"),
            });
        }
        let k = &self.gains[step * 2 * d * d..(step + 1) * 2 * d * d];
        let target = &self.targets[step * 2 * d..(step + 1) * 2 * d];
        for (i, nu) in command.iter_mut().enumerate() {
            let row = &k[i * 2 * d..(i + 1) * 2 * d];
            *nu = self.feedforward[step * d + i]
                + row
                    .iter()
                    .zip(target.iter().zip(state))
                    .map(|(kij, (r, x))| kij * (r - x))
                    .sum::<f64>();
        }
        Ok(())
    }
}

/// Infinite-horizon LQR tracking (eq. 21-22, SPEC section 5): at each step
/// `K_t` from the stabilising DARE solution with `Q_t = diag((Sigma^x_t)^-1, 0)`,
/// `R = r I`, and `nu_t = K_t ([x_hat_t, dx_hat_t] - xi_t)` (+ `ddx_hat_t`).
///
/// `A`, `B` and `R` are invariant under `xi -> (I_2 (x) U') xi` for an
/// orthogonal `U`, so with `Sigma^x_t = U diag(s) U'` the DARE splits into
/// `D` two-state DAREs with `q_i = 1 / s_i`, solved in fixed size:
/// `K_t = [U diag(k_x) U', U diag(k_v) U']`.
#[derive(Debug, Clone, PartialEq)]
pub struct InfiniteHorizonTracker {
    schedule: Schedule,
}

impl InfiniteHorizonTracker {
    /// The gains `K_t` for every step of `reference` on `system`, with
    /// `R = r I`; `feedforward` adds `ddx_hat_t` to the command.
    ///
    /// # Errors
    /// [`LqrError::Dimension`] when `system` and `reference` disagree on `D`,
    /// [`LqrError::Parameter`] for `r` not positive and finite,
    /// [`LqrError::AtStep`] wrapping a DARE failure.
    pub fn new(
        system: &DoubleIntegrator,
        reference: &Reference,
        r: f64,
        feedforward: bool,
    ) -> Result<Self, LqrError> {
        let d = reference.dim();
        check_len("reference D", system.dim(), d)?;
        check_r(r)?;
        let len = reference.len();
        let mut gains = vec![0.0; len * 2 * d * d];
        let (mut kx, mut kv) = (vec![0.0; d], vec![0.0; d]);
        for t in 0..len {
            let (u, s) = reference.eigen(t);
            for i in 0..d {
                let (_, k) = solve_axis(system, 1.0 / s[i], r).map_err(|e| LqrError::AtStep {
                    step: t,
                    source: Box::new(e),
                })?;
                (kx[i], kv[i]) = (k[0], k[1]);
            }
            let g = &mut gains[t * 2 * d * d..(t + 1) * 2 * d * d];
            for row in 0..d {
                for col in 0..d {
                    let (mut px, mut pv) = (0.0, 0.0);
                    for i in 0..d {
                        let uu = u[(row, i)] * u[(col, i)];
                        px += uu * kx[i];
                        pv += uu * kv[i];
                    }
                    g[row * 2 * d + col] = px;
                    g[row * 2 * d + d + col] = pv;
                }
            }
        }
        let feedforward = if feedforward {
            reference.accel.clone()
        } else {
            vec![0.0; len * d]
        };
        Ok(InfiniteHorizonTracker {
            schedule: Schedule {
                d,
                len,
                gains,
                targets: reference.targets.clone(),
                feedforward,
            },
        })
    }
}

/// The accessors and the [`Controller`] impl of a tracker wrapping a
/// `schedule: Schedule`.
macro_rules! schedule_tracker {
    ($tracker:ty) => {
        impl $tracker {
            /// All gains: `T` blocks `K_t` of `D x 2D`, each row-major (SPEC
            /// section 8), for `nu_t = K_t (target_t - xi_t) + f_t`.
            pub fn gains(&self) -> &[f64] {
                &self.schedule.gains
            }

            /// `K_t` (`D x 2D`).
            ///
            /// # Errors
            /// [`LqrError::Step`] for `t >= T`.
            pub fn gain(&self, t: usize) -> Result<nalgebra::DMatrix<f64>, LqrError> {
                self.schedule.gain(t)
            }

            /// The feed-forward terms `f_t`: `T` rows of `D` values.
            pub fn feedforward(&self) -> &[f64] {
                &self.schedule.feedforward
            }

            /// Number of steps `T`.
            pub fn horizon(&self) -> usize {
                self.schedule.len
            }
        }

        impl $crate::Controller for $tracker {
            type Error = LqrError;

            fn state_dim(&self) -> usize {
                2 * self.schedule.d
            }

            fn command_dim(&self) -> usize {
                self.schedule.d
            }

            fn command(
                &mut self,
                step: usize,
                state: &[f64],
                command: &mut [f64],
            ) -> Result<(), LqrError> {
                self.schedule.command(step, state, command)
            }
        }
    };
}
pub(crate) use schedule_tracker;

schedule_tracker!(InfiniteHorizonTracker);

/// [`LqrError::Parameter`] unless `r` is positive and finite.
pub(crate) fn check_r(r: f64) -> Result<(), LqrError> {
    if r > 0.0 && r.is_finite() {
        Ok(())
    } else {
        Err(LqrError::Parameter {
            name: "r",
            reason: "must be finite and > 0",
            value: r,
        })
    }
}
