//! Log-sum-exp, the one copy the workspace uses.

/// `log(sum_i exp(x_i))` without overflow or underflow; `-inf` for an empty
/// slice or when every term is `-inf`.
///
/// ```
/// let v = gauss::log_sum_exp(&[-1000.0, -1000.0]);
/// assert!((v - (-1000.0 + 2f64.ln())).abs() < 1e-12);
/// ```
pub fn log_sum_exp(xs: &[f64]) -> f64 {
    let mut acc = LogSumExp::new();
    let max = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if max == f64::NEG_INFINITY || max.is_nan() {
        return if xs.iter().any(|x| x.is_nan()) {
            f64::NAN
        } else {
            f64::NEG_INFINITY
        };
    }
    if max == f64::INFINITY {
        return f64::INFINITY;
    }
    // Two passes with the known max: the sum is exact to rounding.
    acc.max = max;
    acc.sum = xs.iter().map(|&x| (x - max).exp()).sum();
    acc.value()
}

/// Streaming log-sum-exp: push terms one at a time, no storage.
///
/// The running sum is kept relative to the largest term seen so far, and
/// rescaled when a larger one arrives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogSumExp {
    max: f64,
    sum: f64,
}

impl Default for LogSumExp {
    fn default() -> Self {
        Self::new()
    }
}

impl LogSumExp {
    /// The empty sum (value `-inf`).
    pub fn new() -> Self {
        LogSumExp {
            max: f64::NEG_INFINITY,
            sum: 0.0,
        }
    }

    /// Adds `exp(x)` to the sum; returns the factor `exp(old_max - new_max)`
    /// by which earlier terms were rescaled (1 when the max did not change),
    /// so that weighted sums kept beside it can be rescaled alike.
    pub fn push(&mut self, x: f64) -> f64 {
        if x == f64::NEG_INFINITY {
            return 1.0;
        }
        if x > self.max {
            let factor = if self.max == f64::NEG_INFINITY {
                0.0
            } else {
                (self.max - x).exp()
            };
            self.sum = self.sum * factor + 1.0;
            self.max = x;
            factor
        } else {
            self.sum += (x - self.max).exp();
            1.0
        }
    }

    /// The weight `exp(x - max)` of a term `x` relative to the current max.
    pub fn relative(&self, x: f64) -> f64 {
        (x - self.max).exp()
    }

    /// The largest term pushed so far (`-inf` when none).
    pub fn max(&self) -> f64 {
        self.max
    }

    /// `sum exp(x_i - max)`.
    pub fn scaled_sum(&self) -> f64 {
        self.sum
    }

    /// `log(sum_i exp(x_i))`.
    pub fn value(&self) -> f64 {
        if self.max == f64::NEG_INFINITY {
            f64::NEG_INFINITY
        } else {
            self.max + self.sum.ln()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn edge_cases() {
        assert_eq!(log_sum_exp(&[]), f64::NEG_INFINITY);
        assert_eq!(log_sum_exp(&[f64::NEG_INFINITY; 3]), f64::NEG_INFINITY);
        assert_eq!(log_sum_exp(&[1.0, f64::INFINITY]), f64::INFINITY);
        assert!(log_sum_exp(&[1.0, f64::NAN]).is_nan());
        assert!((log_sum_exp(&[800.0, 800.0]) - (800.0 + 2f64.ln())).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn streaming_equals_batch(xs in proptest::collection::vec(-800.0f64..800.0, 1..30)) {
            let mut s = LogSumExp::new();
            for &x in &xs { s.push(x); }
            let b = log_sum_exp(&xs);
            prop_assert!((s.value() - b).abs() <= 1e-12 * b.abs().max(1.0));
            let naive: f64 = xs.iter().map(|&x| (x / 100.0).exp()).sum::<f64>().ln();
            let scaled: Vec<f64> = xs.iter().map(|x| x / 100.0).collect();
            prop_assert!((log_sum_exp(&scaled) - naive).abs() <= 1e-12 * naive.abs().max(1.0));
        }
    }
}
