//! The Gaussian view of a state: what trajectory retrieval (eq. 19-20)
//! needs of an emission, whatever its family.
use crate::Gaussian;
use nalgebra::{DMatrix, DVector};

/// A state's mean `mu_i` and covariance `Sigma_i` over `zeta = [x, dx, ddx]`
/// (for a non-Gaussian emission: its first two moments, or any Gaussian the
/// retrieval should track).
pub trait GaussianView {
    /// `mu_i`.
    fn view_mean(&self) -> DVector<f64>;
    /// `Sigma_i`, symmetric positive definite.
    fn view_cov(&self) -> DMatrix<f64>;
}

impl GaussianView for Gaussian {
    fn view_mean(&self) -> DVector<f64> {
        self.mean().clone()
    }

    fn view_cov(&self) -> DMatrix<f64> {
        self.cov().clone()
    }
}
