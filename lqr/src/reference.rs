//! The reference a tracker follows: a retrieved trajectory's rows (the conventions
//! section 4) and position covariances, replaceable in place.

use crate::dare::is_symmetric;
use crate::error::resize;
use crate::system::check_len;
use crate::LqrError;
use nalgebra::{
    allocator::Allocator, DefaultAllocator, Dim, DimDiff, DimSub, Dyn, OMatrix, U1, U2, U3,
};

/// A reference to track: per step `zeta_hat_t = [x_hat_t, dx_hat_t, ..]`
/// (`nb_deriv` blocks of `D`) and the position covariance `Sigma^x_t`, from
/// plain slices (the rows of a retrieved trajectory).
///
/// A system whose state is `k` blocks of `D` (`[x]`, `[x, dx]`, ...) tracks
/// the first `k` blocks of `zeta_hat_t` (a missing block counts as 0) with
/// `Q_t = diag((Sigma^x_t)^-1, 0)` (eq. 22, conventions section 5).
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    d: usize,
    nb_deriv: usize,
    len: usize,
    /// `T x D nb_deriv`: `zeta_hat`.
    zeta: Vec<f64>,
    /// `T x D x D`: eigenvectors of `Sigma^x_t`, column-major per step.
    basis: Vec<f64>,
    /// `T x D`: eigenvalues of `Sigma^x_t` (all > 0).
    variances: Vec<f64>,
}

impl Reference {
    /// From `zeta_hat` (`T` rows of `D * nb_deriv` values `[x, dx, ddx]`,
    /// row-major, conventions section 4) and the position covariances (`T` blocks
    /// of `D x D`, row-major).
    ///
    /// # Errors
    /// [`LqrError::Parameter`] for `nb_deriv` not in 1..=3,
    /// [`LqrError::Dimension`], [`LqrError::Empty`] for `D = 0` or `T = 0`,
    /// [`LqrError::NonFinite`], [`LqrError::NotDefinite`] naming the step.
    pub fn new(
        d: usize,
        nb_deriv: usize,
        zeta_hat: &[f64],
        position_covs: &[f64],
    ) -> Result<Self, LqrError> {
        let mut reference = Reference {
            d,
            nb_deriv,
            len: 0,
            zeta: Vec::new(),
            basis: Vec::new(),
            variances: Vec::new(),
        };
        reference.assign(d, nb_deriv, zeta_hat, position_covs)?;
        Ok(reference)
    }

    /// Replaces the reference in place, as [`Reference::new`] builds it;
    /// allocates nothing when the new reference is no longer than any
    /// earlier one and `D <= 3`. On error the reference is left empty
    /// (a tracker refuses it) until assigned again.
    ///
    /// # Errors
    /// Those of [`Reference::new`].
    pub fn assign(
        &mut self,
        d: usize,
        nb_deriv: usize,
        zeta_hat: &[f64],
        position_covs: &[f64],
    ) -> Result<(), LqrError> {
        self.len = 0;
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
        (self.d, self.nb_deriv) = (d, nb_deriv);
        self.zeta.clear();
        resize(&mut self.zeta, zeta_hat.len(), "zeta_hat")?;
        self.zeta.copy_from_slice(zeta_hat);
        resize(&mut self.basis, len * d * d, "position_covs")?;
        resize(&mut self.variances, len * d, "position_covs")?;
        for t in 0..len {
            let cov = &position_covs[t * d * d..(t + 1) * d * d];
            let not = |kind| LqrError::NotDefinite {
                what: format!("position_covs[{t}]"),
                kind,
            };
            if cov.iter().any(|v| !v.is_finite()) {
                return Err(LqrError::NonFinite {
                    what: format!("position_covs[{t}]"),
                });
            }
            if !is_symmetric(d, cov) {
                return Err(not("symmetric"));
            }
            let values = &mut self.variances[t * d..(t + 1) * d];
            let basis = &mut self.basis[t * d * d..(t + 1) * d * d];
            eigen_into(d, cov, basis, values);
            if values.iter().any(|&s| !(s > 0.0 && (1.0 / s).is_finite())) {
                return Err(not("positive definite"));
            }
        }
        self.len = len;
        Ok(())
    }

    /// Number of axes `D` (of a position; the state has `2 D`).
    pub fn position_dim(&self) -> usize {
        self.d
    }

    /// Derivative blocks per row of `zeta_hat`.
    pub fn nb_deriv(&self) -> usize {
        self.nb_deriv
    }

    /// Number of steps `T`.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True only after a failed [`Reference::assign`].
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Derivative block `k` of `zeta_hat_t` into `out` (`D` values, 0 for
    /// `k >= nb_deriv`).
    pub(crate) fn block(&self, t: usize, k: usize, out: &mut [f64]) {
        let (d, e) = (self.d, self.d * self.nb_deriv);
        if k < self.nb_deriv {
            out.copy_from_slice(&self.zeta[t * e + k * d..t * e + (k + 1) * d]);
        } else {
            out.fill(0.0);
        }
    }

    /// Eigenvectors (`D x D` column-major) and eigenvalues of `Sigma^x_t`.
    pub(crate) fn eigen(&self, t: usize) -> (&[f64], &[f64]) {
        let d = self.d;
        (
            &self.basis[t * d * d..(t + 1) * d * d],
            &self.variances[t * d..(t + 1) * d],
        )
    }

    /// `(Sigma^x_t)^-1` entry `(row, col)` from the eigen-decomposition.
    pub(crate) fn precision(&self, t: usize, row: usize, col: usize) -> f64 {
        let d = self.d;
        let (u, s) = self.eigen(t);
        (0..d).fold(0.0, |acc, i| {
            acc + u[i * d + row] * (1.0 / s[i]) * u[i * d + col]
        })
    }
}

/// [`eigen`] at the size of `cov` (`d x d`, row-major): fixed size for
/// `d <= 3`.
pub(crate) fn eigen_into(d: usize, cov: &[f64], basis: &mut [f64], values: &mut [f64]) {
    match d {
        1 => eigen(U1, cov, basis, values),
        2 => eigen(U2, cov, basis, values),
        3 => eigen(U3, cov, basis, values),
        _ => eigen(Dyn(d), cov, basis, values),
    }
}

/// The symmetric eigen-decomposition of a row-major `n x n` matrix, in fixed
/// size (no allocation) for `n <= 3`: eigenvectors column-major.
fn eigen<N>(n: N, cov: &[f64], basis: &mut [f64], values: &mut [f64])
where
    N: Dim + DimSub<U1>,
    DefaultAllocator: Allocator<N, N> + Allocator<N> + Allocator<DimDiff<N, U1>>,
{
    let m = OMatrix::<f64, N, N>::from_row_slice_generic(n, n, cov);
    let eig = m.symmetric_eigen();
    basis.copy_from_slice(eig.eigenvectors.as_slice());
    values.copy_from_slice(eig.eigenvalues.as_slice());
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    #[test]
    fn fixed_size_eigen_is_the_dynamic_one_bit_for_bit() {
        let covs: [&[f64]; 3] = [
            &[2.5e-3],
            &[1e-3, 3e-4, 3e-4, 2e-3],
            &[1e-2, 2e-3, -1e-3, 2e-3, 5e-3, 4e-4, -1e-3, 4e-4, 3e-3],
        ];
        for cov in covs {
            let d = (cov.len() as f64).sqrt() as usize;
            let r = Reference::new(d, 1, &vec![0.0; d], cov).unwrap();
            let eig = DMatrix::from_row_slice(d, d, cov).symmetric_eigen();
            let (u, s) = r.eigen(0);
            assert_eq!(u, eig.eigenvectors.as_slice());
            assert_eq!(s, eig.eigenvalues.as_slice());
        }
    }

    #[test]
    fn assign_replaces_and_failure_empties() {
        let mut r = Reference::new(1, 2, &[1.0, 2.0, 3.0, 4.0], &[1.0, 2.0]).unwrap();
        r.assign(1, 1, &[5.0], &[0.5]).unwrap();
        assert_eq!((r.len(), r.nb_deriv()), (1, 1));
        let mut out = [0.0];
        r.block(0, 0, &mut out);
        assert_eq!(out, [5.0]);
        r.block(0, 1, &mut out);
        assert_eq!(out, [0.0]);
        assert!((r.precision(0, 0, 0) - 2.0).abs() < 1e-15);
        assert!(r.assign(1, 1, &[5.0], &[-0.5]).is_err());
        assert!(r.is_empty());
    }
}
