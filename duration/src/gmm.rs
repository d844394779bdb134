//! The adaptive duration model: a GMM over `[u, log d]` conditioned on `u`
//! by Gaussian mixture regression (eq. 4-9).

use crate::distribution::LogDuration;
use crate::model::DurationModel;
use crate::DurationError;
use gauss::{EmOptions, Gmm, Gmr};

/// `P(log d | u)` from a GMM over `[u, log d]` (input first, log-duration
/// last; conventions section 2 `gmm`).
#[derive(Debug, Clone, PartialEq)]
pub struct GmmDuration {
    gmm: Gmm,
    gmr: Gmr,
}

impl GmmDuration {
    /// From a joint GMM over `[u, log d]`: its dimension is `input_dim + 1`.
    ///
    /// # Errors
    /// [`DurationError::Gauss`] when the mixture has dimension below 2 or a
    /// component's input block is singular.
    pub fn new(gmm: Gmm) -> Result<Self, DurationError> {
        let input_dim = gmm.dim().saturating_sub(1);
        let gmr = Gmr::new(&gmm, input_dim)?;
        Ok(GmmDuration { gmm, gmr })
    }

    /// The joint mixture over `[u, log d]`, exactly as given.
    pub fn gmm(&self) -> &Gmm {
        &self.gmm
    }

    /// Fits the joint GMM by EM to samples `[u..., log d]` (conventions section 8:
    /// one per visit of the state, `u` averaged over the visit).
    ///
    /// # Errors
    /// [`DurationError::TooFewSamples`] (fewer samples than components);
    /// [`DurationError::Gauss`] for ragged or non-finite samples.
    pub fn fit<S: AsRef<[f64]>>(samples: &[S], options: &EmOptions) -> Result<Self, DurationError> {
        if samples.len() < options.components.max(1) {
            return Err(DurationError::TooFewSamples {
                found: samples.len(),
                needed: options.components.max(1),
            });
        }
        if samples.first().map_or(0, |s| s.as_ref().len()) < 2 {
            return Err(DurationError::InvalidParameter {
                name: "samples",
                reason: "each sample needs at least one input value and the log-duration".into(),
            });
        }
        let fit = Gmm::fit(samples, options)?;
        Self::new(fit.gmm)
    }
}

impl DurationModel for GmmDuration {
    type Distribution = LogDuration;

    fn input_dim(&self) -> usize {
        self.gmr.input_dim()
    }

    /// `N(mu_hat, var_hat)` of eq. (5)-(6), responsibilities of eq. (9) in log space.
    fn condition(&self, u: &[f64]) -> Result<LogDuration, DurationError> {
        let m = self.gmr.input_dim();
        if u.len() < m {
            return Err(DurationError::InputDimension {
                expected: m,
                found: u.len(),
            });
        }
        let u = &u[..m];
        if u.iter().any(|x| !x.is_finite()) {
            return Err(DurationError::NonFiniteInput);
        }
        let (mu, var) = self.gmr.condition_scalar(u)?;
        if !(mu.is_finite() && var.is_finite()) {
            return Err(DurationError::InputTooFar {
                input: format!("{u:?}"),
            });
        }
        LogDuration::new(mu, var)
    }
}
