//! A user's duration model: a table of probabilities, one per duration in
//! steps, fitted as a smoothed histogram of a state's visit lengths. It
//! ignores the input (like the lognormal); three impls plug it in:
//! [`duration::DurationModel`] and [`duration::DurationDistribution`] (the
//! forward variable and the reproduction's natural end) and
//! [`duration::FitDuration`] (`fit`: the histogram of the initial
//! segmentation, then the semi-Markov EM's refit). The bulk read of the log-weights
//! that the forward variable makes, `fill_log_weights`, is overridden by a
//! copy of the table.
use duration::{
    DurationDistribution, DurationError, DurationFitOptions, DurationModel, ExpectedVisits,
    FitDuration, RefitOptions,
};

/// `P(d)` for `d = 1..=dmax`, `dmax` the table's length, 0 beyond.
#[derive(Debug, Clone, PartialEq)]
pub struct DurationTable {
    /// `ln P(d)` at index `d - 1`.
    log_p: Vec<f64>,
}

/// Half-width of the smoothing kernel, relative to a visit's length.
pub const KERNEL_WIDTH: f64 = 0.2;

/// Weight every duration in `1..=dmax` gets besides the kernels (a visit's
/// kernel peaks at 1): a run without observations starts with
/// `pi_i P_i(1)` (eq. 3), so a state that can never last a single step
/// would make the forward variable vanish at once.
pub const FLOOR: f64 = 1e-3;

impl DurationTable {
    /// The table of the weights of `d = 1, 2, ...` (finite, non-negative,
    /// not all 0), normalised to sum to 1.
    ///
    /// # Errors
    /// [`DurationError::InvalidParameter`] for an empty table, a negative or
    /// non-finite weight, or weights summing to 0.
    pub fn new(weights: &[f64]) -> Result<Self, DurationError> {
        let invalid = |reason: String| DurationError::InvalidParameter {
            name: "weights",
            reason,
        };
        if let Some(w) = weights.iter().find(|w| !(w.is_finite() && **w >= 0.0)) {
            return Err(invalid(format!("{w} is not a finite non-negative weight")));
        }
        let total: f64 = weights.iter().sum();
        if !(total > 0.0 && total.is_finite()) {
            return Err(invalid(format!(
                "{} weights summing to {total}",
                weights.len()
            )));
        }
        Ok(DurationTable {
            log_p: weights.iter().map(|w| (w / total).ln()).collect(),
        })
    }

    /// The table of visits `(length n, weight)`: each adds a triangle of
    /// half-width `max(1, KERNEL_WIDTH n)` centred on `n` (its weight at
    /// `n`); `dmax` is the last duration a triangle reaches; every duration
    /// up to it also gets [`FLOOR`].
    ///
    /// # Errors
    /// No visit of positive weight.
    fn smoothed(visits: impl Iterator<Item = (f64, f64)> + Clone) -> Result<Self, DurationError> {
        if !visits.clone().any(|(_, c)| c > 0.0) {
            return Err(DurationError::TooFewSamples {
                found: 0,
                needed: 1,
            });
        }
        let half = |n: f64| (KERNEL_WIDTH * n).max(1.0);
        let dmax = visits
            .clone()
            .map(|(n, _)| n + half(n).floor())
            .fold(1.0, f64::max) as usize;
        let mut weights = vec![FLOOR; dmax];
        for (n, c) in visits {
            for (i, w) in weights.iter_mut().enumerate() {
                *w += c * (1.0 - ((i + 1) as f64 - n).abs() / (half(n) + 1.0)).max(0.0);
            }
        }
        DurationTable::new(&weights)
    }

    /// `P(d)` for `d = 1..=dmax`.
    pub fn probabilities(&self) -> impl Iterator<Item = f64> + '_ {
        self.log_p.iter().map(|l| l.exp())
    }
}

impl DurationDistribution for DurationTable {
    fn dmax(&self) -> usize {
        self.log_p.len()
    }

    fn log_weight(&self, d: usize) -> f64 {
        d.checked_sub(1)
            .and_then(|i| self.log_p.get(i))
            .copied()
            .unwrap_or(f64::NEG_INFINITY)
    }

    /// A copy of the table, `-inf` past `dmax`.
    fn fill_log_weights(&self, out: &mut [f64]) {
        let n = out.len().min(self.log_p.len());
        out[..n].copy_from_slice(&self.log_p[..n]);
        out[n..].fill(f64::NEG_INFINITY);
    }
}

impl DurationModel for DurationTable {
    type Distribution = DurationTable;

    fn input_dim(&self) -> usize {
        0
    }

    fn condition(&self, _u: &[f64]) -> Result<DurationTable, DurationError> {
        Ok(self.clone())
    }
}

impl FitDuration for DurationTable {
    /// Each visit of `n` steps adds a triangle of half-width
    /// `max(1, KERNEL_WIDTH n)` centred on `n` (weight 1 at `n`), so that
    /// durations between the demonstrated ones stay likely; `dmax` is the
    /// last duration a triangle reaches; every duration up to it also gets
    /// [`FLOOR`]. Any input is ignored.
    fn fit_visits(
        visits: &[Vec<f64>],
        input_dim: usize,
        _options: &DurationFitOptions,
    ) -> Result<Self, DurationError> {
        if visits.is_empty() {
            return Err(DurationError::TooFewSamples {
                found: 0,
                needed: 1,
            });
        }
        let mut lengths = Vec::with_capacity(visits.len());
        for v in visits {
            let ln_n = v
                .get(input_dim)
                .copied()
                .ok_or(DurationError::InputDimension {
                    expected: input_dim + 1,
                    found: v.len(),
                })?;
            let n = ln_n.exp().round();
            if !(n >= 1.0 && n <= duration::MAX_DMAX as f64) {
                return Err(DurationError::InvalidParameter {
                    name: "visit length",
                    reason: format!("exp({ln_n}) steps"),
                });
            }
            lengths.push(n);
        }
        DurationTable::smoothed(lengths.iter().map(|&n| (n, 1.0)))
    }

    /// The smoothed histogram of the expected visits of each length (the
    /// kernels of [`FitDuration::fit_visits`], each weighted by its
    /// expected count), up to the longest visit the E-step gives weight:
    /// near the maximum-likelihood table, without its spikes. Not an exact
    /// M-step, so under `exact_only` the table stays as it is.
    fn refit(
        &self,
        visits: &ExpectedVisits,
        options: &RefitOptions,
    ) -> Result<Self, DurationError> {
        if options.exact_only {
            return Ok(self.clone());
        }
        let longest = visits.longest.min(visits.counts.len());
        DurationTable::smoothed(
            (1..=longest)
                .zip(&visits.counts)
                .filter(|(_, &c)| c > 0.0)
                .map(|(d, &c)| (d as f64, c)),
        )
    }

    /// One probability per duration, less one for their sum.
    fn parameters(&self) -> usize {
        self.log_p.len() - 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options() -> DurationFitOptions {
        DurationFitOptions {
            em: gauss::EmOptions::default(),
            var_floor: 1e-2,
        }
    }

    #[test]
    fn a_table_is_normalised_and_zero_beyond_dmax() {
        let t = DurationTable::new(&[1.0, 3.0]).unwrap();
        assert_eq!(t.dmax(), 2);
        assert!((t.log_weight(2) - 0.75f64.ln()).abs() < 1e-15);
        assert_eq!(t.log_weight(0), f64::NEG_INFINITY);
        assert_eq!(t.log_weight(3), f64::NEG_INFINITY);
        assert_eq!(t.median_steps(), 2);
        let mut out = [0.0; 3];
        t.fill_log_weights(&mut out);
        assert_eq!(out, [t.log_weight(1), t.log_weight(2), f64::NEG_INFINITY]);
        for bad in [&[][..], &[0.0, 0.0], &[1.0, -1.0], &[f64::NAN]] {
            assert!(DurationTable::new(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn the_fit_is_centred_on_the_visits() {
        let visits: Vec<Vec<f64>> = [10.0, 10.0, 20.0f64].iter().map(|n| vec![n.ln()]).collect();
        let t = DurationTable::fit_visits(&visits, 0, &options()).unwrap();
        // Half-width 4 around 20: dmax 24; the mode is at 10 (two visits).
        assert_eq!(t.dmax(), 24);
        let p: Vec<f64> = t.probabilities().collect();
        let mode = p
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap()
            .0
            + 1;
        assert_eq!(mode, 10);
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // Between the kernels only the floor is left.
        assert!(p[14] < 1e-3 * p[9] && p[16] > 0.1 * p[9], "{p:?}");
        assert!(DurationTable::fit_visits(&[], 0, &options()).is_err());
        assert!(DurationTable::fit_visits(&[vec![]], 0, &options()).is_err());
        assert!(DurationTable::fit_visits(&[vec![f64::NAN]], 0, &options()).is_err());
    }
}
