//! What a state's duration model saw in training: the range of its visits'
//! `log d` and of their inputs (the samples of eq. 4), and the rule that
//! keeps a GMM duration conditioned on an input far outside it (eq. 5-9)
//! from extrapolating without bound.

use crate::DurationError;

/// Margin of the learned input range, as a fraction of its width: an input
/// entry `u_j` is clamped to `[lo_j - m_j, hi_j + m_j]`, `m_j =
/// RANGE_MARGIN (hi_j - lo_j)`, before eq. (5)-(9) are evaluated.
pub const RANGE_MARGIN: f64 = 0.5;

/// Per state, the least and greatest `log d` and input values of the
/// training visits (each visit: its input at the visit's last step, then
/// `ln` of its length).
#[derive(Debug, Clone, PartialEq)]
pub struct LearnedRange {
    log_d: [f64; 2],
    input: Vec<[f64; 2]>,
}

impl LearnedRange {
    /// From `[min, max]` of `log d` and of every input value.
    ///
    /// # Errors
    /// [`DurationError::InvalidParameter`] for a bound that is not finite or
    /// a minimum above its maximum.
    pub fn new(log_d: [f64; 2], input: Vec<[f64; 2]>) -> Result<Self, DurationError> {
        let bad = |[lo, hi]: [f64; 2]| !(lo.is_finite() && hi.is_finite() && lo <= hi);
        if bad(log_d) {
            return Err(DurationError::InvalidParameter {
                name: "learned_range.log_d",
                reason: "needs finite [min, max] with min <= max".into(),
            });
        }
        if let Some(j) = input.iter().position(|&r| bad(r)) {
            return Err(DurationError::InvalidParameter {
                name: "learned_range.input",
                reason: format!("entry {j} needs finite [min, max] with min <= max"),
            });
        }
        Ok(LearnedRange { log_d, input })
    }

    /// The range of `visits`, each `input_dim` input values then `log d`;
    /// `None` when there is no visit or a value is not finite.
    pub fn of_visits(visits: &[Vec<f64>], input_dim: usize) -> Option<Self> {
        let first = visits.first()?;
        let mut bounds: Vec<[f64; 2]> = first.iter().map(|&x| [x, x]).collect();
        for v in visits {
            for (b, &x) in bounds.iter_mut().zip(v) {
                *b = [b[0].min(x), b[1].max(x)];
            }
        }
        if first.len() != input_dim + 1 || visits.iter().any(|v| v.len() != first.len()) {
            return None;
        }
        let log_d = bounds.pop()?;
        LearnedRange::new(log_d, bounds).ok()
    }

    /// `[min, max]` of the visits' `log d`.
    pub fn log_d(&self) -> [f64; 2] {
        self.log_d
    }

    /// `[min, max]` of each input value over the visits.
    pub fn input(&self) -> &[[f64; 2]] {
        &self.input
    }

    /// The bounds an input entry is clamped to: the learned range widened by
    /// [`RANGE_MARGIN`] of its width on each side.
    pub fn input_bounds(&self, j: usize) -> Option<[f64; 2]> {
        self.input.get(j).map(|&[lo, hi]| {
            let m = RANGE_MARGIN * (hi - lo);
            [lo - m, hi + m]
        })
    }

    /// The first input entry outside its [`Self::input_bounds`] (entries
    /// past the learned ones are not looked at).
    pub fn outside(&self, u: &[f64]) -> Option<usize> {
        (0..self.input.len().min(u.len())).find(|&j| {
            self.input_bounds(j)
                .is_some_and(|[lo, hi]| !(lo..=hi).contains(&u[j]))
        })
    }

    /// Writes `u` into `out` (as long as `u`), every entry clamped to its
    /// [`Self::input_bounds`] (entries past the learned ones as they are).
    pub fn clamp_into(&self, u: &[f64], out: &mut [f64]) {
        for (j, (o, &x)) in out.iter_mut().zip(u).enumerate() {
            *o = self.input_bounds(j).map_or(x, |[lo, hi]| x.clamp(lo, hi));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn range_of_visits_and_its_bounds() {
        let visits = vec![vec![1.0, 2.0], vec![3.0, 2.5], vec![2.0, 1.5]];
        let r = LearnedRange::of_visits(&visits, 1).unwrap();
        assert_eq!(r.log_d(), [1.5, 2.5]);
        assert_eq!(r.input(), &[[1.0, 3.0]]);
        assert_eq!(r.input_bounds(0), Some([0.0, 4.0]));
        assert_eq!(r.outside(&[4.0]), None);
        assert_eq!(r.outside(&[4.5]), Some(0));
        let clamp = |u: f64| {
            let mut out = [f64::NAN; 2];
            r.clamp_into(&[u, 9.0], &mut out);
            out
        };
        assert_eq!(clamp(1e300), [4.0, 9.0]);
        assert_eq!(clamp(-7.0), [0.0, 9.0]);
        assert!(LearnedRange::of_visits(&[], 1).is_none());
        assert!(LearnedRange::of_visits(&[vec![f64::NAN, 1.0]], 1).is_none());
        assert!(LearnedRange::of_visits(&visits, 2).is_none());
        assert!(LearnedRange::new([2.0, 1.0], vec![]).is_err());
        assert!(LearnedRange::new([1.0, 2.0], vec![[0.0, f64::INFINITY]]).is_err());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn clamped_inputs_are_inside(lo in -1e3f64..1e3, w in 0.0f64..1e3, u in -1e300f64..1e300) {
            let r = LearnedRange::new([0.0, 1.0], vec![[lo, lo + w]]).unwrap();
            let mut c = [0.0];
            r.clamp_into(&[u], &mut c);
            prop_assert_eq!(r.outside(&c), None);
            prop_assert_eq!(c[0] == u, r.outside(&[u]).is_none());
        }
    }
}
