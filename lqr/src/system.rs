//! The discrete double integrator of SPEC section 5.

use crate::LqrError;
use nalgebra::{DMatrix, Matrix2, Vector2};

/// Per-axis discrete double integrator with zero-order hold (SPEC section 5):
/// state `xi = [x, dx]` in `R^{2D}`, input `nu` (acceleration) in `R^D`,
/// `A = [[I, dt I], [0, I]]`, `B = [[dt^2/2 I], [dt I]]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DoubleIntegrator {
    d: usize,
    dt: f64,
}

impl DoubleIntegrator {
    /// The system for `d >= 1` axes and time step `dt > 0`.
    ///
    /// # Errors
    /// [`LqrError::Parameter`] for a non-positive or non-finite `dt`,
    /// [`LqrError::Dimension`] for `d = 0`.
    pub fn new(d: usize, dt: f64) -> Result<Self, LqrError> {
        if !(dt > 0.0 && dt.is_finite() && (dt * dt).is_normal()) {
            return Err(LqrError::Parameter {
                name: "dt",
                reason: "must be finite and > 0",
                value: dt,
            });
        }
        if d == 0 {
            return Err(LqrError::Dimension {
                what: "D",
                expected: 1,
                found: 0,
            });
        }
        Ok(DoubleIntegrator { d, dt })
    }

    /// Number of axes `D`.
    pub fn dim(&self) -> usize {
        self.d
    }

    /// Time step.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// One axis: `A = [[1, dt], [0, 1]]`.
    pub fn axis_a(&self) -> Matrix2<f64> {
        Matrix2::new(1.0, self.dt, 0.0, 1.0)
    }

    /// One axis: `B = [dt^2/2, dt]`.
    pub fn axis_b(&self) -> Vector2<f64> {
        Vector2::new(0.5 * self.dt * self.dt, self.dt)
    }

    /// `A` (`2D x 2D`).
    pub fn a(&self) -> DMatrix<f64> {
        let (d, a1) = (self.d, self.axis_a());
        DMatrix::from_fn(2 * d, 2 * d, |r, c| {
            if r % d == c % d {
                a1[(r / d, c / d)]
            } else {
                0.0
            }
        })
    }

    /// `B` (`2D x D`).
    pub fn b(&self) -> DMatrix<f64> {
        let (d, b1) = (self.d, self.axis_b());
        DMatrix::from_fn(2 * d, d, |r, c| if r % d == c { b1[r / d] } else { 0.0 })
    }

    /// `xi_{t+1} = A xi_t + B nu_t`, in place.
    ///
    /// # Errors
    /// [`LqrError::Dimension`] when `state` is not `2D` or `command` not `D` long.
    pub fn step(&self, state: &mut [f64], command: &[f64]) -> Result<(), LqrError> {
        let d = self.d;
        check_len("state", 2 * d, state.len())?;
        check_len("command", d, command.len())?;
        let b = self.axis_b();
        for i in 0..d {
            let (x, v) = (state[i], state[d + i]);
            state[i] = x + self.dt * v + b[0] * command[i];
            state[d + i] = v + b[1] * command[i];
        }
        Ok(())
    }
}

/// [`LqrError::Dimension`] unless `found == expected`.
pub(crate) fn check_len(what: &'static str, expected: usize, found: usize) -> Result<(), LqrError> {
    if expected == found {
        Ok(())
    } else {
        Err(LqrError::Dimension {
            what,
            expected,
            found,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    #[test]
    fn matrices_and_step_agree() {
        let sys = DoubleIntegrator::new(2, 0.1).unwrap();
        let (a, b) = (sys.a(), sys.b());
        assert_eq!(a[(0, 2)], 0.1);
        assert_eq!(a[(0, 3)], 0.0);
        assert_eq!(a[(3, 3)], 1.0);
        assert!((b[(1, 1)] - 0.005).abs() < 1e-15);
        assert_eq!(b[(3, 1)], 0.1);
        assert_eq!(b[(2, 1)], 0.0);
        let mut xi = [1.0, 2.0, 3.0, 4.0];
        let nu = [0.5, -1.0];
        let want = &a * DVector::from_column_slice(&xi) + &b * DVector::from_column_slice(&nu);
        sys.step(&mut xi, &nu).unwrap();
        for i in 0..4 {
            assert!((xi[i] - want[i]).abs() < 1e-14);
        }
        assert!(sys.step(&mut xi[..3], &nu).is_err());
    }

    #[test]
    fn bad_parameters() {
        assert!(DoubleIntegrator::new(1, 0.0).is_err());
        assert!(DoubleIntegrator::new(1, f64::NAN).is_err());
        assert!(DoubleIntegrator::new(0, 0.1).is_err());
    }
}
