//! The adaptive duration model: a GMM over `[u, log d]` conditioned on `u`
//! by Gaussian mixture regression (eq. 4-9).

use crate::distribution::{LogDuration, VarTerms};
use crate::model::DurationModel;
use crate::{DurationError, LearnedRange};
use gauss::{EmOptions, Gmm, Gmr};

/// `P(log d | u)` from a GMM over `[u, log d]` (input first, log-duration
/// last; conventions section 2 `gmm`).
#[derive(Debug, Clone, PartialEq)]
pub struct GmmDuration {
    gmm: Gmm,
    gmr: Gmr,
    range: Option<LearnedRange>,
    /// With one component, `var_hat` is the same at every input (eq. 8):
    /// its terms, computed once.
    var_terms: Option<VarTerms>,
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
        let var_terms = match gmm.components() {
            [one] => {
                // var_hat at any input: at the component's own.
                let at: Vec<f64> = one.mean().iter().take(input_dim).copied().collect();
                let var = gmr.condition_scalar(&at).ok().map(|(_, var)| var);
                var.and_then(|v| VarTerms::new(v).ok())
            }
            _ => None,
        };
        Ok(GmmDuration {
            gmm,
            gmr,
            range: None,
            var_terms,
        })
    }

    /// This model with the range of its training visits: conditioning then
    /// clamps the input to [`LearnedRange::input_bounds`] first.
    ///
    /// # Errors
    /// [`DurationError::InputDimension`] when the range has not `input_dim`
    /// input entries.
    pub fn with_learned_range(mut self, range: LearnedRange) -> Result<Self, DurationError> {
        if range.input().len() != self.input_dim() {
            return Err(DurationError::InputDimension {
                expected: self.input_dim(),
                found: range.input().len(),
            });
        }
        self.range = Some(range);
        Ok(self)
    }

    /// The range of the training visits, if known.
    pub fn learned_range(&self) -> Option<&LearnedRange> {
        self.range.as_ref()
    }

    /// The joint mixture over `[u, log d]`, exactly as given.
    pub fn gmm(&self) -> &Gmm {
        &self.gmm
    }

    /// Fits the joint GMM by EM to samples `[u..., log d]` (conventions section 8:
    /// one per visit of the state, `u` at the visit's last step).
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

    /// `N(mu_hat, var_hat)` of eq. (5)-(6), responsibilities of eq. (9) in
    /// log space; with a [`LearnedRange`], at the input clamped to its
    /// bounds (the distribution then says `LogDuration::clamped`).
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
        // The clamped input, on the stack for up to 8 values (an online
        // step allocates nothing).
        let (mut small, mut large) = ([0.0; 8], Vec::new());
        let clamped = match &self.range {
            Some(r) if r.outside(u).is_some() => {
                let buf = if m <= small.len() {
                    &mut small[..m]
                } else {
                    large.resize(m, 0.0);
                    &mut large[..]
                };
                r.clamp_into(u, buf);
                Some(&*buf)
            }
            _ => None,
        };
        let (mu, var) = self.gmr.condition_scalar(clamped.unwrap_or(u))?;
        if !(mu.is_finite() && var.is_finite()) {
            return Err(DurationError::InputTooFar {
                input: format!("{u:?}"),
            });
        }
        let d = match &self.var_terms {
            // The same variance as always (one component): the same bits
            // as `LogDuration::new`, without its square root and log.
            Some(terms) if terms.var == var => terms.with_mu(mu)?,
            _ => LogDuration::new(mu, var)?,
        };
        Ok(if clamped.is_some() {
            d.with_clamped()
        } else {
            d
        })
    }
}
