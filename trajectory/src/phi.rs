//! The dynamic-feature operator `Phi` of eq. (12)-(14) with the conventions' border rule.

use crate::TrajectoryError;
use gauss::NbDeriv;
use nalgebra::DMatrix;

/// The operator `zeta = Phi x` (eq. 12-14) for `D` dimensions and
/// `nb_deriv` blocks `[x_t, dx_t, ddx_t]` of forward differences (eq. 10-11,
/// conventions section 1). At step `t` of `T` the derivative of order `k` exists
/// only if `t + k <= T - 1` (conventions section 4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phi {
    d: usize,
    nb_deriv: NbDeriv,
    dt: f64,
    /// `coef[k][j]`: weight of `x_{t+j}` in the derivative of order `k`.
    coef: [[f64; 3]; 3],
}

impl Phi {
    /// The operator for `d >= 1` dimensions, `nb_deriv` in 1..=3 and `dt > 0`.
    ///
    /// # Errors
    /// [`TrajectoryError::NbDeriv`], [`TrajectoryError::Dt`],
    /// [`TrajectoryError::Length`] for `d = 0`.
    pub fn new(d: usize, nb_deriv: usize, dt: f64) -> Result<Self, TrajectoryError> {
        let nb_deriv = NbDeriv::new(nb_deriv)?;
        let inv_dt2 = 1.0 / (dt * dt);
        if !(dt > 0.0 && dt.is_finite() && inv_dt2.is_finite()) {
            return Err(TrajectoryError::Dt(dt));
        }
        if d == 0 {
            return Err(TrajectoryError::Length {
                what: "D",
                expected: 1,
                found: 0,
            });
        }
        let inv_dt = 1.0 / dt;
        let coef = [
            [1.0, 0.0, 0.0],
            [-inv_dt, inv_dt, 0.0],
            [inv_dt2, -2.0 * inv_dt2, inv_dt2],
        ];
        Ok(Phi {
            d,
            nb_deriv,
            dt,
            coef,
        })
    }

    /// Position dimension `D`.
    pub fn position_dim(&self) -> usize {
        self.d
    }

    /// Number of blocks per observation (1, 2 or 3).
    pub fn nb_deriv(&self) -> usize {
        self.nb_deriv.get()
    }

    /// Time step.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Observation dimension `E = D * nb_deriv`.
    pub fn emission_dim(&self) -> usize {
        self.d * self.nb_deriv.get()
    }

    /// Number of derivative blocks kept at step `t` of `len` (border rule,
    /// conventions section 4): `min(nb_deriv, len - t)`, at least 1 for `t < len`.
    pub fn kept(&self, t: usize, len: usize) -> usize {
        self.nb_deriv.get().min(len.saturating_sub(t))
    }

    /// The local operator of eq. (12) restricted to the first `m` blocks:
    /// the `mD x mD` matrix mapping `[x_t, .., x_{t+m-1}]` to the first `m`
    /// blocks of `zeta_t`. `m` must be in 1..=nb_deriv.
    pub(crate) fn local(&self, m: usize) -> DMatrix<f64> {
        let d = self.d;
        DMatrix::from_fn(m * d, m * d, |r, c| {
            if r % d == c % d {
                self.coef[r / d][c / d]
            } else {
                0.0
            }
        })
    }

    /// `zeta_t = (Phi x)_t` for every `t < len`, where `x` holds `len`
    /// positions of `D` values; the derivatives not defined at the end are
    /// set to 0. `out` gets `len` rows of `E` values. Sizes are the caller's
    /// duty (crate-internal).
    pub(crate) fn apply_rows(&self, x: &[f64], len: usize, out: &mut [f64]) {
        // The common sizes with their loops known to the compiler.
        match (self.d, self.nb_deriv.get()) {
            (3, 3) => self.apply_rows_sized(x, len, out, 3, 3),
            (3, 2) => self.apply_rows_sized(x, len, out, 3, 2),
            (2, 3) => self.apply_rows_sized(x, len, out, 2, 3),
            (2, 2) => self.apply_rows_sized(x, len, out, 2, 2),
            (d, nb) => self.apply_rows_sized(x, len, out, d, nb),
        }
    }

    #[inline(always)]
    fn apply_rows_sized(&self, x: &[f64], len: usize, out: &mut [f64], d: usize, nb: usize) {
        for (t, row) in out.chunks_exact_mut(d * nb).take(len).enumerate() {
            self.apply_step_sized(x, len, t, row, d, nb);
        }
    }

    #[inline(always)]
    fn apply_step_sized(
        &self,
        x: &[f64],
        len: usize,
        t: usize,
        out: &mut [f64],
        d: usize,
        nb: usize,
    ) {
        let m = self.kept(t, len);
        for k in 0..nb {
            for p in 0..d {
                out[k * d + p] = if k < m {
                    (0..k + 1)
                        .map(|j| self.coef[k][j] * x[(t + j) * d + p])
                        .sum()
                } else {
                    0.0
                };
            }
        }
    }

    /// `zeta = Phi x` for a trajectory of `x.len() / D` positions (row-major,
    /// `D` values per step): `T` rows of `E` values, the derivatives that need
    /// samples past the end set to 0 (conventions section 4). Also the forward
    /// differences of a demonstration (conventions section 1).
    ///
    /// # Errors
    /// [`TrajectoryError::Length`] when `x.len()` is not a positive multiple of `D`.
    pub fn apply(&self, x: &[f64]) -> Result<Vec<f64>, TrajectoryError> {
        if x.is_empty() || x.len() % self.d != 0 {
            return Err(TrajectoryError::Length {
                what: "x (T rows of D positions)",
                expected: self.d * (x.len() / self.d).max(1),
                found: x.len(),
            });
        }
        let len = x.len() / self.d;
        let e = self.emission_dim();
        let mut out = vec![0.0; len * e];
        self.apply_rows(x, len, &mut out);
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forward_differences_and_border() {
        let phi = Phi::new(1, 3, 0.5).unwrap();
        let x = [0.0, 1.0, 4.0, 9.0];
        let z = phi.apply(&x).unwrap();
        // t = 0: x, (1-0)/0.5, (4 - 2 + 0)/0.25
        assert_eq!(&z[0..3], &[0.0, 2.0, 8.0]);
        assert_eq!(&z[3..6], &[1.0, 6.0, 8.0]);
        // t = 2 has no acceleration, t = 3 neither velocity nor acceleration.
        assert_eq!(&z[6..9], &[4.0, 10.0, 0.0]);
        assert_eq!(&z[9..12], &[9.0, 0.0, 0.0]);
    }

    #[test]
    fn local_operator_is_kronecker() {
        let phi = Phi::new(2, 2, 0.1).unwrap();
        let c = phi.local(2);
        assert_eq!(c[(0, 0)], 1.0);
        assert_eq!(c[(0, 1)], 0.0);
        assert!((c[(3, 1)] + 10.0).abs() < 1e-12);
        assert!((c[(3, 3)] - 10.0).abs() < 1e-12);
        assert_eq!(c[(2, 1)], 0.0);
    }

    #[test]
    fn bad_parameters() {
        assert_eq!(
            Phi::new(1, 4, 0.1),
            Err(TrajectoryError::NbDeriv(gauss::NbDerivError(4)))
        );
        assert!(matches!(Phi::new(1, 2, 0.0), Err(TrajectoryError::Dt(_))));
        assert!(matches!(
            Phi::new(1, 2, f64::NAN),
            Err(TrajectoryError::Dt(_))
        ));
        assert!(matches!(
            Phi::new(1, 2, 1e-200),
            Err(TrajectoryError::Dt(_))
        ));
        assert!(Phi::new(0, 2, 0.1).is_err());
        assert!(Phi::new(2, 2, 0.1)
            .unwrap()
            .apply(&[1.0, 2.0, 3.0])
            .is_err());
    }
}
