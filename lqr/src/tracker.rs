//! One gain-schedule tracker over a linear system (eq. 21-22, conventions section
//! 5): infinite-horizon gains per step or the finite-horizon batch LQR.

use crate::batch::finite_horizon;
use crate::dare::{solve_axis, solve_dare};
use crate::error::resize;
use crate::system::{check_len, LinearSystem};
use crate::{Controller, LqrError, Reference};
use nalgebra::DMatrix;

/// A schedule of affine feedback laws `nu_t = K_t (target_t - xi_t) + f_t`
/// over the steps of a [`Reference`], on any [`LinearSystem`] whose state is
/// `k` blocks of the reference's `D` (`[x, dx]` for the double integrator),
/// with `Q_t = diag((Sigma^x_t)^-1, 0)` (eq. 22) and `R = r I`.
///
/// - [`LqrTracker::infinite_horizon`]: `K_t` from the stabilising DARE
///   solution of each step (conventions section 5), `f_t = ddx_hat_t` or 0. On
///   the double integrator `A`, `B` and `R` are invariant under
///   `xi -> (I_2 (x) U') xi` for an orthogonal `U`, so with
///   `Sigma^x_t = U diag(s) U'` the DARE splits into `D` two-state DAREs
///   with `q_i = 1 / s_i`, solved in fixed size:
///   `K_t = [U diag(k_x) U', U diag(k_v) U']`. Another system goes through
///   [`solve_dare`].
/// - [`LqrTracker::finite_horizon`]: the backward Riccati recursion over the
///   whole reference (see `batch.rs`).
///
/// The tracker keeps a current step: [`Controller::command`] uses it and
/// moves on. [`LqrTracker::set_reference`] re-plans in place, reusing the
/// buffers, so an online loop never rebuilds the tracker; on the double
/// integrator with `D <= 3` an infinite-horizon re-plan allocates nothing.
#[derive(Debug, Clone, PartialEq)]
pub struct LqrTracker {
    system: LinearSystem,
    r: f64,
    finite: bool,
    with_feedforward: bool,
    len: usize,
    /// `T x m x n`, row-major per step.
    gains: Vec<f64>,
    /// `T x n`.
    targets: Vec<f64>,
    /// `T x m`.
    feedforward: Vec<f64>,
    next: usize,
    /// Per-axis gains `k_x`, `k_v` of the double-integrator fast path.
    axis_gains: Vec<[f64; 2]>,
}

impl LqrTracker {
    /// Infinite-horizon gains `K_t` for every step of `reference` on
    /// `system`, with `R = r I`; `feedforward` adds `ddx_hat_t` to the
    /// command (double integrator only).
    ///
    /// # Errors
    /// [`LqrError::Dimension`] when `system` and `reference` disagree,
    /// [`LqrError::Parameter`] for `r` not positive and finite or a
    /// feed-forward asked of another system, [`LqrError::AtStep`] wrapping
    /// a DARE failure.
    pub fn infinite_horizon(
        system: impl Into<LinearSystem>,
        reference: &Reference,
        r: f64,
        feedforward: bool,
    ) -> Result<Self, LqrError> {
        Self::build(system.into(), reference, r, false, feedforward)
    }

    /// The finite-horizon (batch) LQR over the whole `reference`, `R = r I`.
    ///
    /// # Errors
    /// [`LqrError::Dimension`] when `system` and `reference` disagree,
    /// [`LqrError::Parameter`] for `r` not positive and finite,
    /// [`LqrError::AtStep`] when the recursion breaks down numerically.
    pub fn finite_horizon(
        system: impl Into<LinearSystem>,
        reference: &Reference,
        r: f64,
    ) -> Result<Self, LqrError> {
        Self::build(system.into(), reference, r, true, false)
    }

    fn build(
        system: LinearSystem,
        reference: &Reference,
        r: f64,
        finite: bool,
        with_feedforward: bool,
    ) -> Result<Self, LqrError> {
        if !(r > 0.0 && r.is_finite()) {
            return Err(LqrError::Parameter {
                name: "r",
                reason: "must be finite and > 0",
                value: r,
            });
        }
        if with_feedforward && system.as_double_integrator().is_none() {
            return Err(LqrError::Parameter {
                name: "feedforward",
                reason: "needs the double integrator (the command is ddx)",
                value: 1.0,
            });
        }
        let d = system
            .as_double_integrator()
            .map_or(0, |di| di.position_dim());
        let mut tracker = LqrTracker {
            system,
            r,
            finite,
            with_feedforward,
            len: 0,
            gains: Vec::new(),
            targets: Vec::new(),
            feedforward: Vec::new(),
            next: 0,
            axis_gains: vec![[0.0; 2]; d],
        };
        tracker.set_reference(reference)?;
        Ok(tracker)
    }

    /// Re-plans for a new `reference` in place and goes back to its step 0
    /// (the receding-horizon loop of `online::OnlineController`). On error the
    /// tracker has no steps until a reference is set again.
    ///
    /// # Errors
    /// [`LqrError::Empty`] for an empty reference, [`LqrError::Dimension`]
    /// when the system's state is not a whole number of blocks of `D` (the
    /// double integrator: not `2D`), [`LqrError::AtStep`] as the
    /// constructors.
    pub fn set_reference(&mut self, reference: &Reference) -> Result<(), LqrError> {
        self.len = 0;
        self.next = 0;
        if reference.is_empty() {
            return Err(LqrError::Empty("reference"));
        }
        let (n, m, d) = (
            self.system.state_dim(),
            self.system.command_dim(),
            reference.position_dim(),
        );
        match self.system.as_double_integrator() {
            Some(di) => check_len("reference D", di.position_dim(), d)?,
            None if n % d != 0 => {
                return Err(LqrError::Dimension {
                    what: "system state (a whole number of blocks of the reference's D)",
                    expected: d * (n / d).max(1),
                    found: n,
                })
            }
            None => {}
        }
        let len = reference.len();
        let size = |a: usize, b: usize| a.saturating_mul(b);
        resize(&mut self.gains, size(len, m * n), "gains")?;
        resize(&mut self.targets, size(len, n), "targets")?;
        resize(&mut self.feedforward, size(len, m), "feedforward")?;
        for t in 0..len {
            for k in 0..n / d {
                reference.block(t, k, &mut self.targets[t * n + k * d..t * n + (k + 1) * d]);
            }
            let f = &mut self.feedforward[t * m..(t + 1) * m];
            if self.with_feedforward {
                reference.block(t, 2, f);
            } else {
                f.fill(0.0);
            }
        }
        if self.finite {
            finite_horizon(
                &self.system,
                reference,
                self.r,
                &self.targets,
                &mut self.gains,
                &mut self.feedforward,
            )?;
        } else {
            for t in 0..len {
                self.infinite_gain(reference, t)
                    .map_err(|e| LqrError::AtStep {
                        step: t,
                        source: Box::new(e),
                    })?;
            }
        }
        self.len = len;
        Ok(())
    }

    /// `K_t` of conventions section 5 into `self.gains`.
    fn infinite_gain(&mut self, reference: &Reference, t: usize) -> Result<(), LqrError> {
        let (n, m, d) = (
            self.system.state_dim(),
            self.system.command_dim(),
            reference.position_dim(),
        );
        let g = &mut self.gains[t * m * n..(t + 1) * m * n];
        let Some(di) = self.system.as_double_integrator() else {
            let mut q = DMatrix::zeros(n, n);
            for row in 0..d {
                for col in 0..d {
                    q[(row, col)] = reference.precision(t, row, col);
                }
            }
            let q = (&q + q.transpose()) * 0.5;
            let rm = DMatrix::identity(m, m) * self.r;
            let sol = solve_dare(self.system.a(), self.system.b(), &q, &rm)?;
            g.copy_from_slice(sol.k.transpose().as_slice());
            return Ok(());
        };
        let (u, s) = reference.eigen(t);
        for (i, k) in self.axis_gains.iter_mut().enumerate() {
            let (_, gain) = solve_axis(di, 1.0 / s[i], self.r)?;
            *k = [gain[0], gain[1]];
        }
        for row in 0..d {
            for col in 0..d {
                let (mut px, mut pv) = (0.0, 0.0);
                for (i, k) in self.axis_gains.iter().enumerate() {
                    let uu = u[i * d + row] * u[i * d + col];
                    px += uu * k[0];
                    pv += uu * k[1];
                }
                g[row * 2 * d + col] = px;
                g[row * 2 * d + d + col] = pv;
            }
        }
        Ok(())
    }

    /// The system controlled.
    pub fn system(&self) -> &LinearSystem {
        &self.system
    }

    /// All gains: `T` blocks `K_t` of `m x n`, each row-major (conventions section
    /// 8), for `nu_t = K_t (target_t - xi_t) + f_t`.
    pub fn gains(&self) -> &[f64] {
        &self.gains[..self.len * self.block()]
    }

    /// `K_t` (`m x n`).
    ///
    /// # Errors
    /// [`LqrError::Step`] for `t >= T`.
    pub fn gain(&self, t: usize) -> Result<DMatrix<f64>, LqrError> {
        self.check_step(t)?;
        let (n, m) = (self.system.state_dim(), self.system.command_dim());
        Ok(DMatrix::from_row_slice(
            m,
            n,
            &self.gains[t * m * n..(t + 1) * m * n],
        ))
    }

    /// The feed-forward terms `f_t`: `T` rows of `m` values.
    pub fn feedforward(&self) -> &[f64] {
        &self.feedforward[..self.len * self.system.command_dim()]
    }

    /// Number of steps `T` of the current reference.
    pub fn horizon(&self) -> usize {
        self.len
    }

    /// The step the next [`Controller::command`] uses.
    pub fn current_step(&self) -> usize {
        self.next
    }

    /// Makes `step` the current step.
    ///
    /// # Errors
    /// [`LqrError::Step`] for `step >= T`.
    pub fn seek(&mut self, step: usize) -> Result<(), LqrError> {
        self.check_step(step)?;
        self.next = step;
        Ok(())
    }

    /// Writes `nu_t = K_t (target_t - xi) + f_t` for the measured `state`
    /// `xi` at step `step`, leaving the current step alone.
    ///
    /// # Errors
    /// [`LqrError::Step`] for `step >= T`, [`LqrError::Dimension`],
    /// [`LqrError::NonFinite`] for a non-finite state.
    pub fn command_at(
        &self,
        step: usize,
        state: &[f64],
        command: &mut [f64],
    ) -> Result<(), LqrError> {
        let (n, m) = (self.system.state_dim(), self.system.command_dim());
        self.check_step(step)?;
        check_len("state", n, state.len())?;
        check_len("command", m, command.len())?;
        if state.iter().any(|v| !v.is_finite()) {
            return Err(LqrError::NonFinite {
                what: format!("state at step {step}"),
            });
        }
        let k = &self.gains[step * m * n..(step + 1) * m * n];
        let target = &self.targets[step * n..(step + 1) * n];
        for (i, nu) in command.iter_mut().enumerate() {
            let row = &k[i * n..(i + 1) * n];
            *nu = self.feedforward[step * m + i]
                + row
                    .iter()
                    .zip(target.iter().zip(state))
                    .map(|(kij, (r, x))| kij * (r - x))
                    .sum::<f64>();
        }
        Ok(())
    }

    fn block(&self) -> usize {
        self.system.state_dim() * self.system.command_dim()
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
}

impl Controller for LqrTracker {
    type Error = LqrError;

    fn state_dim(&self) -> usize {
        self.system.state_dim()
    }

    fn command_dim(&self) -> usize {
        self.system.command_dim()
    }

    /// The command of the current step, then the next step becomes current.
    fn command(&mut self, state: &[f64], command: &mut [f64]) -> Result<(), LqrError> {
        self.command_at(self.next, state, command)?;
        self.next += 1;
        Ok(())
    }
}
