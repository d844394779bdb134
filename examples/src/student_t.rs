//! A user's emission: the multivariate Student-t, heavier-tailed than the
//! Gaussian, so one far-off sample lowers a state's likelihood by a
//! logarithm rather than a square. Three impls plug it in:
//! [`hsmm::Emission`] (the forward variable, eq. 2-3),
//! [`hsmm::FitEmission`] (Baum-Welch and the semi-Markov EM of `fit`) and
//! [`gauss::GaussianView`]
//! (trajectory retrieval, eq. 19-20).
use gauss::{Gaussian, GaussianView, SuffStats};
use hsmm::{Emission, FitEmission, HsmmError};
use nalgebra::{DMatrix, DVector};

/// `t_nu(x | mu, S)`: location `mu`, scale matrix `S`, `nu >= 3` degrees of
/// freedom (so that its covariance `nu / (nu - 2) S` exists).
#[derive(Debug, Clone, PartialEq)]
pub struct StudentT {
    /// Location `mu` and scale `S`, kept as a Gaussian for its Cholesky factor.
    scale: Gaussian,
    nu: u32,
    /// `ln Gamma((nu + p)/2) - ln Gamma(nu/2) - p/2 ln(nu pi) - ln det(S)/2`.
    log_norm: f64,
}

/// The degrees of freedom that [`FitEmission::solve`] gives every state.
pub const FITTED_NU: u32 = 5;

/// `ln Gamma(n / 2)` for `n >= 1`, exact up to rounding: `Gamma(1/2) = sqrt(pi)`,
/// `Gamma(1) = 1`, `Gamma(z + 1) = z Gamma(z)`.
fn ln_gamma_half(n: u32) -> f64 {
    let (mut z, mut acc) = if n % 2 == 0 {
        (1.0, 0.0)
    } else {
        (0.5, 0.5 * std::f64::consts::PI.ln())
    };
    while z < f64::from(n) / 2.0 {
        acc += z.ln();
        z += 1.0;
    }
    acc
}

impl StudentT {
    /// The Student-t of location `mean`, scale matrix `scale` (symmetric
    /// positive definite) and `nu` degrees of freedom.
    ///
    /// # Errors
    /// [`HsmmError::Gauss`] for a scale that is not symmetric positive
    /// definite or does not match `mean`; [`HsmmError::InvalidModel`] for
    /// `nu < 3`.
    pub fn new(mean: DVector<f64>, scale: DMatrix<f64>, nu: u32) -> Result<Self, HsmmError> {
        if nu < 3 {
            return Err(HsmmError::InvalidModel {
                field: "nu".into(),
                reason: format!("{nu} degrees of freedom: at least 3 give a covariance"),
            });
        }
        let scale = Gaussian::new(mean, scale)?;
        let p = scale.dim() as f64;
        let nu_f = f64::from(nu);
        // The Gaussian's log normaliser is -(p ln 2pi + ln det S) / 2.
        let half_log_det = -scale.log_normalizer() - 0.5 * p * gauss::gaussian::LN_2PI;
        let log_norm = ln_gamma_half(nu + scale.dim() as u32)
            - ln_gamma_half(nu)
            - 0.5 * p * (nu_f * std::f64::consts::PI).ln()
            - half_log_det;
        Ok(StudentT {
            scale,
            nu,
            log_norm,
        })
    }

    /// Degrees of freedom `nu`.
    pub fn nu(&self) -> u32 {
        self.nu
    }

    /// Location `mu`.
    pub fn location(&self) -> &DVector<f64> {
        self.scale.mean()
    }
}

impl Emission for StudentT {
    fn emission_dim(&self) -> usize {
        self.scale.dim()
    }

    /// `log_norm - (nu + p)/2 ln(1 + (x - mu)' S^-1 (x - mu) / nu)`.
    fn log_likelihood(&self, x: &[f64]) -> f64 {
        let nu = f64::from(self.nu);
        let p = self.scale.dim() as f64;
        let m2 = self.scale.mahalanobis_sq_unchecked(x);
        self.log_norm - 0.5 * (nu + p) * (m2 / nu).ln_1p()
    }
}

impl FitEmission for StudentT {
    /// Weighted mean and scatter: the crate's Gaussian statistics, reused.
    type Stats = SuffStats;
    /// The Gaussian's prior scatter matrix.
    type Prior = DMatrix<f64>;

    fn stats(dim: usize) -> SuffStats {
        <Gaussian as FitEmission>::stats(dim)
    }

    fn data_prior(
        samples: &[&[f64]],
        dim: usize,
        frames: usize,
        regularization: f64,
        states: usize,
    ) -> Self::Prior {
        <Gaussian as FitEmission>::data_prior(samples, dim, frames, regularization, states)
    }

    /// Moment matching with `nu` fixed at [`FITTED_NU`]: the mean, and the
    /// scale whose covariance `nu / (nu - 2) S` is the (regularised) sample
    /// covariance.
    fn solve(stats: &SuffStats, prior: &Self::Prior) -> Result<Self, HsmmError> {
        let g = <Gaussian as FitEmission>::solve(stats, prior)?;
        let nu = FITTED_NU;
        let shrink = f64::from(nu - 2) / f64::from(nu);
        StudentT::new(g.mean().clone(), g.cov() * shrink, nu)
    }

    /// Location and scale (`nu` is fixed).
    fn parameters(&self) -> usize {
        <Gaussian as FitEmission>::parameters(&self.scale)
    }
}

impl GaussianView for StudentT {
    fn view_mean(&self) -> DVector<f64> {
        self.scale.mean().clone()
    }

    /// The covariance `nu / (nu - 2) S`: retrieval tracks the state's spread.
    fn view_cov(&self) -> DMatrix<f64> {
        self.scale.cov() * (f64::from(self.nu) / f64::from(self.nu - 2))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ln_gamma_half_matches_factorials_and_sqrt_pi() {
        let sqrt_pi = std::f64::consts::PI.sqrt();
        assert_eq!(ln_gamma_half(2), 0.0);
        assert!((ln_gamma_half(1) - sqrt_pi.ln()).abs() < 1e-15);
        assert!((ln_gamma_half(8) - 6f64.ln()).abs() < 1e-14); // Gamma(4) = 3!
        assert!((ln_gamma_half(5) - (0.75 * sqrt_pi).ln()).abs() < 1e-14); // Gamma(5/2)
    }

    #[test]
    fn the_density_integrates_to_one_in_one_dimension() {
        let t = StudentT::new(
            DVector::from_element(1, 0.3),
            DMatrix::from_element(1, 1, 0.5),
            3,
        )
        .unwrap();
        // Midpoint rule over [-200, 200]; the tails beyond hold < 1e-5.
        let h = 1e-3;
        let total: f64 = (0..400_000)
            .map(|i| t.log_likelihood(&[-200.0 + (i as f64 + 0.5) * h]).exp() * h)
            .sum();
        assert!((total - 1.0).abs() < 1e-4, "{total}");
    }

    #[test]
    fn heavier_tails_than_the_gaussian_of_the_same_covariance() {
        let t = StudentT::new(DVector::zeros(2), DMatrix::identity(2, 2) * 0.6, 5).unwrap();
        let g = Gaussian::new(t.view_mean(), t.view_cov()).unwrap();
        assert!((t.view_cov()[(0, 0)] - 1.0).abs() < 1e-12);
        assert!(t.log_likelihood(&[6.0, 0.0]) > g.log_pdf(&[6.0, 0.0]).unwrap() + 5.0);
    }

    #[test]
    fn solve_matches_the_sample_covariance() {
        let mut s = StudentT::stats(1);
        for x in [-1.0, 1.0, -1.0, 1.0] {
            s.observe(&[x], 1.0);
        }
        let t = StudentT::solve(&s, &DMatrix::zeros(1, 1)).unwrap();
        assert_eq!(t.nu(), FITTED_NU);
        assert!(t.location()[0].abs() < 1e-12);
        assert!(
            (t.view_cov()[(0, 0)] - 1.0).abs() < 1e-9,
            "{}",
            t.view_cov()
        );
        assert!(StudentT::new(DVector::zeros(1), DMatrix::identity(1, 1), 2).is_err());
    }
}
