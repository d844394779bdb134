//! The linear systems a tracker controls: any `(A, B)`, and the discrete
//! double integrator of conventions section 5.

use crate::LqrError;
use nalgebra::{DMatrix, DVector, Matrix2, Vector2};

/// Per-axis discrete double integrator with zero-order hold (conventions section 5):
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
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(LqrError::Parameter {
                name: "dt",
                reason: "must be finite and > 0",
                value: dt,
            });
        }
        if !(0.5 * dt * dt).is_normal() {
            let how = if dt > 1.0 { "overflow" } else { "underflow" };
            return Err(LqrError::OutOfRange(format!(
                "dt = {dt:e} makes B = [dt^2/2, dt] {how}"
            )));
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

    /// Number of axes `D` (of a position; the state has `2 D`).
    pub fn position_dim(&self) -> usize {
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

/// A discrete linear system `xi_{t+1} = A xi_t + B nu_t` (`A` `n x n`, `B`
/// `n x m`). Built from any `(A, B)` by [`LinearSystem::new`], or from a
/// [`DoubleIntegrator`], whose structure the trackers use for their exact
/// per-axis fast path (conventions section 5).
#[derive(Debug, Clone, PartialEq)]
pub struct LinearSystem {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    double_integrator: Option<DoubleIntegrator>,
}

impl LinearSystem {
    /// The system `(A, B)`.
    ///
    /// # Errors
    /// [`LqrError::Empty`] for `n = 0` or `m = 0`, [`LqrError::Dimension`]
    /// when `A` is not square or `B` has not `n` rows,
    /// [`LqrError::NonFinite`].
    pub fn new(a: DMatrix<f64>, b: DMatrix<f64>) -> Result<Self, LqrError> {
        if a.nrows() == 0 || b.ncols() == 0 {
            return Err(LqrError::Empty("A or B"));
        }
        check_len("A columns", a.nrows(), a.ncols())?;
        check_len("B rows", a.nrows(), b.nrows())?;
        for (what, m) in [("A", &a), ("B", &b)] {
            if m.iter().any(|v| !v.is_finite()) {
                return Err(LqrError::NonFinite { what: what.into() });
            }
        }
        Ok(LinearSystem {
            a,
            b,
            double_integrator: None,
        })
    }

    /// The double integrator of `d` axes and time step `dt` (conventions section 5).
    ///
    /// # Errors
    /// Those of [`DoubleIntegrator::new`].
    pub fn double_integrator(d: usize, dt: f64) -> Result<Self, LqrError> {
        Ok(DoubleIntegrator::new(d, dt)?.into())
    }

    /// `A`.
    pub fn a(&self) -> &DMatrix<f64> {
        &self.a
    }

    /// `B`.
    pub fn b(&self) -> &DMatrix<f64> {
        &self.b
    }

    /// `n`: entries of the state.
    pub fn state_dim(&self) -> usize {
        self.a.nrows()
    }

    /// `m`: entries of the command.
    pub fn command_dim(&self) -> usize {
        self.b.ncols()
    }

    /// The double integrator this system was built from, if it was.
    pub fn as_double_integrator(&self) -> Option<&DoubleIntegrator> {
        self.double_integrator.as_ref()
    }

    /// `xi_{t+1} = A xi_t + B nu_t`, in place (allocates for a general
    /// system, not for the double integrator).
    ///
    /// # Errors
    /// [`LqrError::Dimension`] when `state` is not `n` or `command` not `m` long.
    pub fn step(&self, state: &mut [f64], command: &[f64]) -> Result<(), LqrError> {
        if let Some(di) = &self.double_integrator {
            return di.step(state, command);
        }
        check_len("state", self.state_dim(), state.len())?;
        check_len("command", self.command_dim(), command.len())?;
        let next = &self.a * DVector::from_column_slice(state)
            + &self.b * DVector::from_column_slice(command);
        state.copy_from_slice(next.as_slice());
        Ok(())
    }
}

impl From<DoubleIntegrator> for LinearSystem {
    fn from(di: DoubleIntegrator) -> Self {
        LinearSystem {
            a: di.a(),
            b: di.b(),
            double_integrator: Some(di),
        }
    }
}

impl From<&DoubleIntegrator> for LinearSystem {
    fn from(di: &DoubleIntegrator) -> Self {
        (*di).into()
    }
}

impl From<&LinearSystem> for LinearSystem {
    fn from(s: &LinearSystem) -> Self {
        s.clone()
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
        let zero = DMatrix::zeros(0, 0);
        assert!(LinearSystem::new(zero.clone(), zero).is_err());
        assert!(LinearSystem::new(DMatrix::identity(2, 3), DMatrix::zeros(2, 1)).is_err());
        assert!(LinearSystem::new(DMatrix::identity(2, 2), DMatrix::zeros(3, 1)).is_err());
        assert!(
            LinearSystem::new(DMatrix::identity(1, 1) * f64::NAN, DMatrix::zeros(1, 1)).is_err()
        );
    }

    #[test]
    fn a_general_system_steps_like_its_matrices() {
        let di = DoubleIntegrator::new(2, 0.1).unwrap();
        let general = LinearSystem::new(di.a(), di.b()).unwrap();
        let fast = LinearSystem::from(di);
        assert!(general.as_double_integrator().is_none());
        assert_eq!(fast.as_double_integrator(), Some(&di));
        assert_eq!((general.state_dim(), general.command_dim()), (4, 2));
        let (mut x, mut y) = ([1.0, 2.0, 3.0, 4.0], [1.0, 2.0, 3.0, 4.0]);
        general.step(&mut x, &[0.5, -1.0]).unwrap();
        fast.step(&mut y, &[0.5, -1.0]).unwrap();
        for i in 0..4 {
            assert!((x[i] - y[i]).abs() < 1e-14);
        }
        assert!(general.step(&mut x, &[0.5]).is_err());
    }
}
