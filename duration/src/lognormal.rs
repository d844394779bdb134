//! The lognormal duration model: `log d ~ N(mu, var)` whatever the input.

use crate::distribution::LogDuration;
use crate::model::DurationModel;
use crate::{DurationError, LearnedRange};
use gauss::{EmOptions, Gmm};

/// `log d ~ N(mu, var)` (the HSMM of eq. 2; conventions section 2 `lognormal`).
#[derive(Debug, Clone, PartialEq)]
pub struct Lognormal {
    distribution: LogDuration,
    range: Option<LearnedRange>,
}

impl Lognormal {
    /// From the mean and variance of `log d`.
    ///
    /// # Errors
    /// As [`LogDuration::new`].
    pub fn new(mu: f64, var: f64) -> Result<Self, DurationError> {
        Ok(Lognormal {
            distribution: LogDuration::new(mu, var)?,
            range: None,
        })
    }

    /// This model with the range of its training visits' `log d` (a record
    /// only: the model reads no input, so nothing is clamped).
    ///
    /// # Errors
    /// [`DurationError::InputDimension`] when the range has input entries.
    pub fn with_learned_range(mut self, range: LearnedRange) -> Result<Self, DurationError> {
        if !range.input().is_empty() {
            return Err(DurationError::InputDimension {
                expected: 0,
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

    /// Mean of `log d`.
    pub fn mu(&self) -> f64 {
        self.distribution.mu()
    }

    /// Variance of `log d`.
    pub fn var(&self) -> f64 {
        self.distribution.var()
    }

    /// Fits `mu`, `var` to samples of `log d`, with the regularised
    /// estimate of [`Gmm::fit`] (one component; `options.components` is
    /// ignored), so that a state visited once, or always for the same
    /// number of steps, still gets a positive variance.
    ///
    /// # Errors
    /// [`DurationError::TooFewSamples`] for no sample; a non-finite sample.
    pub fn fit(log_durations: &[f64], options: &EmOptions) -> Result<Self, DurationError> {
        if log_durations.is_empty() {
            return Err(DurationError::TooFewSamples {
                found: 0,
                needed: 1,
            });
        }
        let rows: Vec<[f64; 1]> = log_durations.iter().map(|&x| [x]).collect();
        let opts = EmOptions {
            components: 1,
            ..options.clone()
        };
        let fit = Gmm::fit(&rows, &opts)?;
        let g = &fit.gmm.components()[0];
        Lognormal::new(g.mean()[0], g.cov()[(0, 0)])
    }
}

impl DurationModel for Lognormal {
    type Distribution = LogDuration;

    fn input_dim(&self) -> usize {
        0
    }

    fn condition(&self, _u: &[f64]) -> Result<LogDuration, DurationError> {
        Ok(self.distribution)
    }
}
