//! A duration distribution conditioned on one input: `N(log d | mu, var)`.

use crate::DurationError;
use gauss::gaussian::LN_2PI;

/// What every conditioned duration distribution offers the forward variable.
pub trait DurationDistribution {
    /// Longest duration with a non-zero weight, in time steps (>= 1).
    fn dmax(&self) -> usize;
    /// `ln` of the weight of duration `d` (time steps); `-inf` for `d = 0`
    /// and `d > dmax`.
    fn log_weight(&self, d: usize) -> f64;

    /// The median duration in whole steps (>= 1): the natural end of a
    /// reproduction holds a final state this long (conventions section 8).
    ///
    /// The default is the least `d` whose normalised cumulative weight over
    /// `1..=dmax` reaches 1/2 (`O(dmax)`); a closed form may override it.
    fn median_steps(&self) -> usize {
        let n = self.dmax();
        let w: Vec<f64> = (1..=n).map(|d| self.log_weight(d).exp()).collect();
        let total: f64 = w.iter().sum();
        let mut acc = 0.0;
        for (i, x) in w.iter().enumerate() {
            acc += x;
            if acc >= 0.5 * total {
                return i + 1;
            }
        }
        n.max(1)
    }

    /// `dmax` as an integer-valued `f64`, exact where it exceeds `usize`
    /// (the default: [`DurationDistribution::dmax`], for implementors
    /// whose `dmax` always fits). Messages print it.
    fn dmax_exact(&self) -> f64 {
        self.dmax() as f64
    }

    /// Whether the model was conditioned on an input clamped to its learned
    /// range ([`crate::LearnedRange`]) rather than on the input given.
    fn clamped(&self) -> bool {
        false
    }

    /// The table of eq. (3)'s sum over d: `out[j] = self.log_weight(j + 1)`,
    /// bit for bit. Implementors may override it for speed.
    fn fill_log_weights(&self, out: &mut [f64]) {
        for (j, o) in out.iter_mut().enumerate() {
            *o = self.log_weight(j + 1);
        }
    }

    /// A later part of that table: `out[j] = self.log_weight(first + j + 1)`,
    /// bit for bit, so that a table can be extended as a run reads more of
    /// it. The default is [`Self::fill_log_weights`] from `first = 0`, else
    /// [`Self::log_weight`] per entry.
    fn fill_log_weights_from(&self, first: usize, out: &mut [f64]) {
        if first == 0 {
            return self.fill_log_weights(out);
        }
        for (j, o) in out.iter_mut().enumerate() {
            *o = self.log_weight(first + j + 1);
        }
    }

    /// `max_{d=1..=upto} self.log_weight(d)`, bit for bit (`-inf` for
    /// `upto = 0`): the scale of the linear weight table of eq. (3), known
    /// before the table is filled. The default scans; a unimodal
    /// distribution may look only near its mode.
    fn max_log_weight(&self, upto: usize) -> f64 {
        (1..=upto)
            .map(|d| self.log_weight(d))
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

/// `x.exp().floor()`, the same bits, the floor as a truncation to an
/// integer where `exp(x) < 2^52` (one instruction; `f64::floor` is a call
/// on the baseline x86-64 target).
#[inline]
fn floor_exp(x: f64) -> f64 {
    const EXACT: f64 = (1u64 << 52) as f64;
    let y = x.exp();
    if y < EXACT {
        // y >= 0: truncation is the floor, +0 below 1 as floor gives it.
        (y as u64) as f64
    } else {
        y.floor()
    }
}

/// `ln d` for `d < LN_TABLE`, computed once: the lognormal weight table
/// reads it instead of calling `ln` per entry.
const LN_TABLE: usize = 4096;

fn ln_table() -> &'static [f64] {
    static TABLE: std::sync::OnceLock<Vec<f64>> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| (0..LN_TABLE).map(|d| (d as f64).ln()).collect())
}

/// The normal distribution of `log d` for one state at one step:
/// `mu_hat`, `var_hat` of eq. (5)-(6) and `dmax` of conventions section 2.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogDuration {
    mu: f64,
    var: f64,
    dmax: usize,
    dmax_exact: f64,
    log_norm: f64,
    clamped: bool,
}

impl LogDuration {
    /// From the mean and variance of `log d` (`var > 0`, both finite).
    ///
    /// `dmax = max(1, floor(exp(mu + 2 sqrt(var))))` (conventions section 2).
    ///
    /// # Errors
    /// [`DurationError::InvalidParameter`] for a non-finite `mu` or a
    /// non-positive `var`; [`DurationError::DmaxTooLarge`] when
    /// `exp(mu + 2 sqrt(var))` overflows an `f64`.
    pub fn new(mu: f64, var: f64) -> Result<Self, DurationError> {
        check_mu(mu)?;
        VarTerms::new(var)?.with_mu(mu)
    }

    /// The same distribution, marked as conditioned on a clamped input.
    pub(crate) fn with_clamped(self) -> Self {
        LogDuration {
            clamped: true,
            ..self
        }
    }

    /// Mean of `log d`.
    pub fn mu(&self) -> f64 {
        self.mu
    }

    /// Variance of `log d`.
    pub fn var(&self) -> f64 {
        self.var
    }

    /// `dmax` exactly as conventions section 2 defines it, as an integer-valued
    /// `f64` (exact even where it exceeds `usize`; print it with `{:.0}`).
    pub fn dmax_exact(&self) -> f64 {
        self.dmax_exact
    }

    /// `ln N(log d | mu, var)` for any positive real `d` (no 1/d factor,
    /// conventions section 2), ignoring `dmax`.
    pub fn log_density_at(&self, d: f64) -> f64 {
        self.log_density_at_ln(d.ln())
    }

    /// [`Self::log_density_at`] given `ln d`.
    #[inline(always)]
    fn log_density_at_ln(&self, ln_d: f64) -> f64 {
        let z = ln_d - self.mu;
        self.log_norm - 0.5 * z * z / self.var
    }
}

fn check_mu(mu: f64) -> Result<(), DurationError> {
    if mu.is_finite() {
        return Ok(());
    }
    Err(DurationError::InvalidParameter {
        name: "mu",
        reason: format!("{mu} is not finite"),
    })
}

/// What a [`LogDuration`] computes from its variance alone, kept by a model
/// whose variance does not change with the input (one component) so that
/// each conditioning takes no square root or logarithm: the same bits as
/// [`LogDuration::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct VarTerms {
    /// `var`.
    pub(crate) var: f64,
    /// `2 sqrt(var)`.
    two_sd: f64,
    /// `-ln(2 pi var) / 2`.
    log_norm: f64,
}

impl VarTerms {
    /// # Errors
    /// [`DurationError::InvalidParameter`] unless `var` is finite and positive.
    pub(crate) fn new(var: f64) -> Result<Self, DurationError> {
        if !(var.is_finite() && var > 0.0) {
            return Err(DurationError::InvalidParameter {
                name: "var",
                reason: format!("{var} is not a finite positive number"),
            });
        }
        Ok(VarTerms {
            var,
            two_sd: 2.0 * var.sqrt(),
            log_norm: -0.5 * (LN_2PI + var.ln()),
        })
    }

    /// `LogDuration::new(mu, self.var)`.
    ///
    /// # Errors
    /// As [`LogDuration::new`].
    pub(crate) fn with_mu(&self, mu: f64) -> Result<LogDuration, DurationError> {
        check_mu(mu)?;
        let exponent = mu + self.two_sd;
        let raw = floor_exp(exponent).max(1.0);
        if !raw.is_finite() {
            return Err(DurationError::DmaxTooLarge { exponent });
        }
        Ok(LogDuration {
            mu,
            var: self.var,
            // Saturating: a dmax beyond usize is refused by whoever allocates for it.
            dmax: raw as usize,
            dmax_exact: raw,
            log_norm: self.log_norm,
            clamped: false,
        })
    }
}

impl DurationDistribution for LogDuration {
    fn dmax_exact(&self) -> f64 {
        self.dmax_exact
    }

    fn dmax(&self) -> usize {
        self.dmax
    }

    fn clamped(&self) -> bool {
        self.clamped
    }

    /// The median duration in whole steps, `max(1, round(exp(mu)))`
    /// (conventions section 8, the natural end of `reproduce`). It can exceed `dmax`
    /// by one when `var` is tiny; the conventions keep it as is.
    fn median_steps(&self) -> usize {
        // exp(mu) <= exp(mu + 2 sqrt(var)), finite; the cast saturates.
        (self.mu.exp().round() as usize).max(1)
    }

    /// `ln N(log d | mu, var)` for `1 <= d <= dmax` (eq. 2, conventions section 2).
    fn log_weight(&self, d: usize) -> f64 {
        if d == 0 || d > self.dmax {
            f64::NEG_INFINITY
        } else {
            self.log_density_at(d as f64)
        }
    }

    /// As the default, with `ln d` read from a table (vectorises; inlined
    /// where the forward recursion builds it for AVX2).
    #[inline]
    fn fill_log_weights(&self, out: &mut [f64]) {
        self.fill_log_weights_from(0, out);
    }

    /// As [`Self::fill_log_weights`], from duration `first + 1`.
    #[inline]
    fn fill_log_weights_from(&self, first: usize, out: &mut [f64]) {
        let weight = |ln_d: f64| self.log_density_at_ln(ln_d);
        let table = ln_table().get(first + 1..).unwrap_or(&[]);
        let (head, tail) = out.split_at_mut(out.len().min(table.len()));
        for (o, &l) in head.iter_mut().zip(table) {
            *o = weight(l);
        }
        let after = first + 1 + head.len();
        for (j, o) in tail.iter_mut().enumerate() {
            *o = weight(((after + j) as f64).ln());
        }
        let live = self.dmax.saturating_sub(first);
        for o in out.iter_mut().skip(live) {
            *o = f64::NEG_INFINITY;
        }
    }

    /// The weight is `log_norm - (ln d - mu)^2 / (2 var)`, whose every
    /// operation is monotone in `|ln d - mu|`: its largest value over whole
    /// `d` is at the last `d` below `exp(mu)` or the first above (or at
    /// `upto`, or 1), so four durations around `floor(exp(mu))` (one
    /// either side for the rounding of `exp`) give it exactly.
    fn max_log_weight(&self, upto: usize) -> f64 {
        let upto = upto.min(self.dmax);
        if upto == 0 {
            return f64::NEG_INFINITY;
        }
        // Saturating cast: exp(mu) beyond usize clamps to `upto` below.
        let mode = floor_exp(self.mu) as usize;
        let table = ln_table();
        let ln = |d: usize| table.get(d).copied().unwrap_or_else(|| (d as f64).ln());
        [0, 1, 2, 3]
            .map(|k| mode.saturating_add(k).saturating_sub(1).clamp(1, upto))
            .map(|d| self.log_density_at_ln(ln(d)))
            .into_iter()
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn dmax_follows_spec() {
        // exp(2 + 2 * 0.5) = exp(3) = 20.0855 -> 20.
        assert_eq!(LogDuration::new(2.0, 0.25).unwrap().dmax(), 20);
        // Tiny durations still allow one step.
        assert_eq!(LogDuration::new(-5.0, 0.01).unwrap().dmax(), 1);
        // Large but finite: exact; overflowing: refused.
        let big = LogDuration::new(50.0, 1.0).unwrap();
        assert_eq!(big.dmax_exact(), 52.0f64.exp().floor());
        assert_eq!(
            format!("{:.0}", LogDuration::new(2.0, 0.25).unwrap().dmax_exact()),
            "20"
        );
        assert!(LogDuration::new(700.0, 25.0).is_err());
        assert!(LogDuration::new(1.0, 0.0).is_err());
        assert!(LogDuration::new(f64::NAN, 1.0).is_err());
    }

    #[test]
    fn weights_vanish_outside_support() {
        let d = LogDuration::new(2.0, 0.1).unwrap();
        assert_eq!(d.log_weight(0), f64::NEG_INFINITY);
        assert_eq!(d.log_weight(d.dmax() + 1), f64::NEG_INFINITY);
        let expected =
            -0.5 * (2.0 * std::f64::consts::PI * 0.1f64).ln() - (5f64.ln() - 2.0).powi(2) / 0.2;
        assert!((d.log_weight(5) - expected).abs() < 1e-13);
    }

    #[test]
    fn tables_equal_log_weights_bit_for_bit() {
        for d in [
            LogDuration::new(3.1, 0.07).unwrap(),
            LogDuration::new(8.4, 0.01).unwrap(),
            LogDuration::new(-5.0, 0.01).unwrap(),
        ] {
            let mut out = vec![0.0; d.dmax() + 3];
            d.fill_log_weights(&mut out);
            for (j, o) in out.iter().enumerate() {
                assert_eq!(o.to_bits(), d.log_weight(j + 1).to_bits(), "d = {}", j + 1);
            }
        }
    }

    #[test]
    fn floor_exp_is_the_floor_of_exp() {
        // Around every integer (where exp rounds onto or off it), the
        // ends of the range and the values that are not numbers.
        for n in (1..3000u32).chain([65_535, 1 << 20, 1 << 30, u32::MAX]) {
            let ln = f64::from(n).ln();
            for x in [ln.next_down().next_down(), ln.next_down(), ln, ln.next_up()] {
                assert_eq!(floor_exp(x).to_bits(), x.exp().floor().to_bits(), "{x}");
            }
        }
        for x in [
            0.0, -0.0, -1e-300, 36.0, 36.04, 36.05, 700.0, 709.78, 710.0, -745.0, -1e3,
        ] {
            assert_eq!(floor_exp(x).to_bits(), x.exp().floor().to_bits(), "{x}");
        }
        assert_eq!(floor_exp(f64::INFINITY), f64::INFINITY);
        assert_eq!(floor_exp(f64::NEG_INFINITY).to_bits(), 0);
        assert!(floor_exp(f64::NAN).is_nan());
    }

    proptest! {
        #[test]
        fn floor_exp_is_libm_floor_of_exp(x in -750.0f64..720.0) {
            prop_assert_eq!(floor_exp(x).to_bits(), x.exp().floor().to_bits());
        }

        /// The table from any duration on, and its maximum, are those of
        /// `log_weight` bit for bit (the trait's contract).
        #[test]
        fn partial_tables_and_their_maximum_are_exact(
            mu in -3.0f64..9.0,
            var in 1e-4f64..3.0,
            first in 0usize..5000,
            len in 0usize..300,
            upto in 0usize..6000,
        ) {
            let d = LogDuration::new(mu, var).unwrap();
            let mut out = vec![0.0; len];
            d.fill_log_weights_from(first, &mut out);
            for (j, o) in out.iter().enumerate() {
                prop_assert_eq!(o.to_bits(), d.log_weight(first + j + 1).to_bits());
            }
            let scan = (1..=upto).map(|k| d.log_weight(k)).fold(f64::NEG_INFINITY, f64::max);
            prop_assert_eq!(d.max_log_weight(upto).to_bits(), scan.to_bits());
        }

        #[test]
        fn median_lies_in_support(mu in -3.0f64..8.0, var in 1e-6f64..2.0) {
            let d = LogDuration::new(mu, var).unwrap();
            let m = d.median_steps();
            prop_assert!(m >= 1 && m <= d.dmax() + 1);
            prop_assert!((m as f64 - mu.exp()).abs() <= 0.5 || (m == 1 && mu.exp() < 1.5));
        }
    }
}
