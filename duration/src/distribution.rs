//! A duration distribution conditioned on one input: `N(log d | mu, var)`.

use crate::DurationError;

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

/// `ln d` of a whole `d >= 1`, from [`ln_table`] where it reaches.
#[inline(always)]
fn ln_whole(d: f64) -> f64 {
    if d < LN_TABLE as f64 {
        ln_table()[d as usize]
    } else {
        d.ln()
    }
}

/// The exponent of the weights, `-(ln d - mu)^2 / (2 var)`, at `ln d`.
#[inline(always)]
fn exponent(ln_d: f64, mu: f64, var: f64) -> f64 {
    let z = ln_d - mu;
    -0.5 * z * z / var
}

/// The largest [`exponent`] over whole `d` in `1..=upto`: every operation
/// in it is monotone in `|ln d - mu|`, so it is at the last `d` below
/// `exp(mu)` or the first above (or at `upto`, or 1), and four durations
/// around `floor(exp(mu))` (one either side for the rounding of `exp`)
/// give it exactly.
fn largest_exponent(mu: f64, var: f64, upto: f64) -> f64 {
    let mode = floor_exp(mu);
    [mode - 1.0, mode, mode + 1.0, mode + 2.0]
        .map(|d| exponent(ln_whole(d.clamp(1.0, upto)), mu, var))
        .into_iter()
        .fold(f64::NEG_INFINITY, f64::max)
}

/// The normal distribution of `log d` for one state at one step:
/// `mu_hat`, `var_hat` of eq. (5)-(6), `dmax` and the weights of conventions
/// section 2, normalised to sum to one over `1..=dmax`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogDuration {
    mu: f64,
    var: f64,
    dmax: usize,
    dmax_exact: f64,
    /// `-ln sum_{d=1..dmax} exp(-(ln d - mu)^2 / (2 var))`.
    log_norm: f64,
    clamped: bool,
}

impl LogDuration {
    /// From the mean and variance of `log d` (`var > 0`, both finite).
    ///
    /// `dmax = max(1, floor(exp(mu + 2 sqrt(var))))` and the weights'
    /// normaliser, one sum over `1..=dmax` (conventions section 2).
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

    /// The constant of the weights: `log_weight(d) = log_norm() - (ln d -
    /// mu)^2 / (2 var)` for `1 <= d <= dmax`, so that they sum to one.
    pub fn log_norm(&self) -> f64 {
        self.log_norm
    }

    /// Mean and variance of `ln d` under the weights (`O(dmax)`): what a
    /// maximum-likelihood fit matches to the data's. `None` for `dmax`
    /// beyond 2^20 steps, too many to sum at once.
    pub fn log_moments(&self) -> Option<(f64, f64)> {
        if self.dmax_exact > DIRECT_TERMS {
            return None;
        }
        let (mut m1, mut m2) = (0.0, 0.0);
        for d in 1..=self.dmax {
            let l = ln_whole(d as f64);
            let p = self.log_weight_at_ln(l).exp();
            m1 += p * l;
            m2 += p * l * l;
        }
        Some((m1, (m2 - m1 * m1).max(0.0)))
    }

    /// The log-weight of a duration whose logarithm is `ln_d`, ignoring `dmax`.
    #[inline(always)]
    fn log_weight_at_ln(&self, ln_d: f64) -> f64 {
        self.log_norm + exponent(ln_d, self.mu, self.var)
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
/// each conditioning takes no square root: the same bits as
/// [`LogDuration::new`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct VarTerms {
    /// `var`.
    pub(crate) var: f64,
    /// `2 sqrt(var)`.
    two_sd: f64,
}

impl VarTerms {
    /// # Errors
    /// [`DurationError::InvalidParameter`] unless `var` is finite and positive.
    /// (A `var` so small that every weight underflows is refused with a
    /// `mu`, by [`VarTerms::with_mu`].)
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
        let log_norm = -log_normaliser(mu, self.var, raw, DIRECT_TERMS, TAIL_TOLERANCE);
        if !log_norm.is_finite() {
            // Every term of the normaliser underflows (a var so small that
            // even the largest weight's exponent is beyond f64).
            return Err(DurationError::InvalidParameter {
                name: "var",
                reason: format!(
                    "{:e} is too small for mu = {mu}: every weight underflows",
                    self.var
                ),
            });
        }
        Ok(LogDuration {
            mu,
            var: self.var,
            // Saturating: a dmax beyond usize is refused by whoever allocates for it.
            dmax: raw as usize,
            dmax_exact: raw,
            log_norm,
            clamped: false,
        })
    }
}

/// Terms of the normaliser summed one by one at the most; beyond them, the
/// rest of the sum is its integral (see [`log_normaliser`]).
const DIRECT_TERMS: f64 = (1u64 << 20) as f64;

/// Terms more than `e^-(NEGLIGIBLE + max(0, -ln sd))` below the largest
/// are left out of the normaliser. They are the smallest `d`, fewer than
/// `exp(mu - reach)` of them (`reach >= sd sqrt(2 NEGLIGIBLE)`), and the
/// sum is at least the largest term and at least about `sd exp(mu)` times
/// it: together they weigh less than `e^-40 ~ 4e-18` of the sum.
const NEGLIGIBLE: f64 = 40.0;

/// The direct sum of the normaliser hands over to the integral where the
/// integral's estimated error, relative to the sum, is below this at both
/// ends ([`log_normaliser`]).
const TAIL_TOLERANCE: f64 = 1e-16;

/// States with at most this many terms that matter are summed in full.
const SUMMED_IN_FULL: f64 = 256.0;

/// `ln sum_{d=1..dmax} exp(-(ln d - mu)^2 / (2 var))`, the normaliser of
/// conventions section 2 (the Gaussian's own constant cancels in it).
///
/// The terms that matter (not [`NEGLIGIBLE`] against the largest) are
/// summed one by one, from the first of them, until the rest up to `dmax`
/// can be integrated within `tolerance` of the sum (never for at most
/// [`SUMMED_IN_FULL`] terms), or `direct` terms are summed. The rest is the
/// midpoint integral with its first two Euler-Maclaurin corrections,
/// `sum_{d=a..b} f(d) = int f - [f'] / 24 + 7 [f'''] / 5760 - 31 [f^(5)] /
/// 967680 ..` over `[a - 1/2, b + 1/2]`, where `f(x) = exp(-(ln x - mu)^2 /
/// (2 var))` makes the integral a Gaussian one in `ln x`. The first term
/// left out estimates the error at the ends, and the integral starts only
/// where `f` is smooth over many steps. So a state of a few hundred steps
/// is summed term by term, and a state whose `dmax` reaches far (an input
/// far from the demonstrations) costs a few hundred terms, not `dmax`.
/// `tolerance = 0` sums up to `direct` terms whatever the error. Run
/// through [`gauss::with_avx2`]: the terms four at a time, the same bits.
fn log_normaliser(mu: f64, var: f64, dmax: f64, direct: f64, tolerance: f64) -> f64 {
    gauss::with_avx2(
        #[inline(always)]
        || log_normaliser_body(mu, var, dmax, direct, tolerance),
    )
}

/// The body of [`log_normaliser`].
#[inline(always)]
fn log_normaliser_body(mu: f64, var: f64, dmax: f64, direct: f64, tolerance: f64) -> f64 {
    let top = largest_exponent(mu, var, dmax);
    // f relative to its largest term; with h = ln f and u = ln x - mu,
    // h' = -u / (var x), h'' = (u - 1) / (var x^2), h''' = (3 - 2 u) / (var
    // x^3), so f' = f h' and f''' = f (h'^3 + 3 h' h'' + h''').
    let rel = |x: f64| (exponent(x.ln(), mu, var) - top).exp();
    let d1 = |x: f64| rel(x) * -(x.ln() - mu) / (var * x);
    let d3 = |x: f64| {
        let u = x.ln() - mu;
        let h1 = -u / (var * x);
        let h2 = (u - 1.0) / (var * x * x);
        let h3 = (3.0 - 2.0 * u) / (var * x * x * x);
        rel(x) * (h1 * h1 * h1 + 3.0 * h1 * h2 + h3)
    };
    // The first term left out, 31 |f^(5)| / 967680, with |f^(5)| <= 52 f
    // K^5 for K = (|u| + 3) / (min(var, 1) x): every derivative of h up to
    // the fifth is at most its power of K, and the fifth complete Bell
    // polynomial has 52 terms.
    let error = |x: f64| {
        let k = ((x.ln() - mu).abs() + 3.0) / (var.min(1.0) * x);
        31.0 * 52.0 / 967_680.0 * rel(x) * k.powi(5)
    };
    // Inside [a, b] the midpoint rule errs by about exp(-2 pi^2 (x sd)^2)
    // or exp(-2 pi x + 1 / (2 var)), whichever is less (f is analytic in a
    // strip around the axis, `f(x + i y)` growing as `exp(y^2 / (2 var
    // x^2))`): below e^-100 from any `a >= 32` with `a sd >= 4`. Only the
    // ends remain, estimated by `error`.
    let sd = var.sqrt();
    let smooth_from = |a: f64| a >= 32.0 && a * sd >= 4.0;
    let reach = (2.0 * var * (NEGLIGIBLE + (-sd.ln()).max(0.0) - top)).sqrt();
    let first = floor_exp(mu - reach).max(1.0);
    // Past 2^40 a step of one is below the integral's resolution anyway.
    let count = if first < (1u64 << 40) as f64 {
        direct.min(dmax - first + 1.0)
    } else {
        0.0
    };
    // A state of fewer terms is summed in full; for a longer one the
    // tolerance is relative to the whole sum, whose lower bound is half
    // its integral (or the largest term).
    let z = |x: f64| (x.ln() - mu - var) / sd;
    // int f(x) dx over [lo, hi], with y = ln x: f(x) dx =
    // exp(-(y - mu - var)^2 / (2 var) + mu + var / 2) dy.
    let log_integral = |lo: f64, hi: f64, panel: f64| {
        mu + 0.5 * var + sd.ln() + log_gaussian_integral(z(lo), z(hi), panel)
    };
    let tolerance = if tolerance > 0.0 && count > SUMMED_IN_FULL {
        // Panels of 1 are within a few percent: enough for a bound.
        let whole = (log_integral(0.5, dmax + 0.5, 1.0) - top).exp();
        tolerance * (0.5 * whole).max(1.0)
    } else {
        0.0
    };
    // (With no tolerance nothing is integrated: no estimate needed.)
    let upper_ok = tolerance > 0.0 && error(dmax + 0.5) < tolerance;
    // In blocks of CHUNK terms (the hand-over checked before each: a check
    // costs about two terms), each block's exponentials in one loop that
    // vectorises.
    const CHUNK: u64 = 32;
    let mut sum = 0.0;
    let mut k: u64 = 0;
    let mut block = [0.0; CHUNK as usize];
    while (k as f64) < count {
        let d = first + k as f64;
        if upper_ok && smooth_from(d) && error(d - 0.5) < tolerance {
            break;
        }
        let n = ((count - k as f64) as u64).min(CHUNK) as usize;
        let block = &mut block[..n];
        if d + (n as f64) <= LN_TABLE as f64 {
            let ln = &ln_table()[d as usize..d as usize + n];
            for (b, &l) in block.iter_mut().zip(ln) {
                *b = gauss::exp_nonpositive(exponent(l, mu, var) - top);
            }
        } else {
            for (j, b) in block.iter_mut().enumerate() {
                *b = gauss::exp_nonpositive(exponent((d + j as f64).ln(), mu, var) - top);
            }
        }
        sum += block.iter().sum::<f64>();
        k += n as u64;
    }
    let rest = first + k as f64;
    if rest <= dmax {
        let (lo, hi) = (rest - 0.5, dmax + 0.5);
        let correction = (d1(hi) - d1(lo)) / 24.0 - 7.0 * (d3(hi) - d3(lo)) / 5760.0;
        sum += (log_integral(lo, hi, 0.25) - top).exp() - correction;
    }
    top + sum.ln()
}

/// `ln int_a^b exp(-z^2 / 2) dz` by 5-point Gauss-Legendre on panels of
/// width at most `panel` (1/4: relative error near round-off). Only
/// `[c - 13, c + 13]` of `[a, b]` is integrated, `c` its point nearest 0
/// (beyond, the integrand is below `e^-84` of its largest value), and the
/// integrand is scaled by that largest value, so nothing underflows.
fn log_gaussian_integral(a: f64, b: f64, panel: f64) -> f64 {
    const REACH: f64 = 13.0;
    // NaN bounds compare false: nothing to integrate.
    if a.partial_cmp(&b) != Some(std::cmp::Ordering::Less) {
        return f64::NEG_INFINITY;
    }
    let c = 0.0f64.clamp(a, b);
    let (a, b) = (a.max(c - REACH), b.min(c + REACH));
    let r = (10.0f64 / 7.0).sqrt();
    let s70 = 70.0f64.sqrt();
    let nodes = [
        (0.0, 128.0 / 225.0),
        ((5.0 - 2.0 * r).sqrt() / 3.0, (322.0 + 13.0 * s70) / 900.0),
        ((5.0 + 2.0 * r).sqrt() / 3.0, (322.0 - 13.0 * s70) / 900.0),
    ];
    let panels = ((b - a) / panel).ceil().max(1.0);
    let h = (b - a) / panels;
    let f = |z: f64| (-0.5 * (z * z - c * c)).exp();
    let mut total = 0.0;
    for p in 0..panels as usize {
        let mid = a + (p as f64 + 0.5) * h;
        let half = 0.5 * h;
        for (x, w) in nodes {
            let pair = if x == 0.0 {
                f(mid)
            } else {
                f(mid - half * x) + f(mid + half * x)
            };
            total += w * half * pair;
        }
    }
    total.ln() - 0.5 * c * c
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

    /// `N(log d | mu, var)` normalised over `1 <= d <= dmax`, in log (eq.
    /// 2, conventions section 2).
    fn log_weight(&self, d: usize) -> f64 {
        if d == 0 || d > self.dmax {
            f64::NEG_INFINITY
        } else {
            self.log_weight_at_ln((d as f64).ln())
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
        let weight = |ln_d: f64| self.log_weight_at_ln(ln_d);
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

    /// The weight is `log_norm` plus its `exponent`, so its largest
    /// value is at `largest_exponent`.
    fn max_log_weight(&self, upto: usize) -> f64 {
        let upto = upto.min(self.dmax);
        if upto == 0 {
            return f64::NEG_INFINITY;
        }
        self.log_norm + largest_exponent(self.mu, self.var, upto as f64)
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
        // exp(2 + 2 sqrt(0.1)) = 13.93: the weights of 1..=13, normalised.
        assert_eq!(d.dmax(), 13);
        let density = |k: f64| (-(k.ln() - 2.0).powi(2) / 0.2).exp();
        let total: f64 = (1..=13).map(|k| density(f64::from(k))).sum();
        let expected = (density(5.0) / total).ln();
        assert!((d.log_weight(5) - expected).abs() < 1e-13);
    }

    /// `sum_{d=1..dmax} exp(log_weight(d))` by plain summation.
    fn total_weight(d: &LogDuration) -> f64 {
        (1..=d.dmax()).map(|k| d.log_weight(k).exp()).sum()
    }

    #[test]
    fn a_var_under_which_every_weight_underflows_is_refused() {
        // ln 10 - 2.3 = 0.0026: its square over 5e-324 overflows.
        let err = LogDuration::new(2.3, 5e-324).unwrap_err();
        assert!(err.to_string().contains("underflows"), "{err}");
        // At a whole duration the largest exponent is 0: one weight of 1.
        let exact = LogDuration::new(10f64.ln(), 5e-324).unwrap();
        assert!((exact.log_weight(10).exp() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn weights_sum_to_one_at_the_extremes() {
        // One step; a tiny variance; a long, wide state; mu below 0.
        for (mu, var) in [
            (-5.0, 0.01),
            (2.3, 1e-6),
            (9.0, 1.5),
            (-0.4, 2.0),
            (0.7, 1e-4),
        ] {
            let d = LogDuration::new(mu, var).unwrap();
            assert!((total_weight(&d) - 1.0).abs() < 1e-12, "mu {mu} var {var}");
        }
    }

    #[test]
    fn log_moments_are_those_of_the_weights() {
        // Whole durations are spread evenly in d, not in ln d: in ln d the
        // weights are N(ln d | mu, var) e^{ln d}, a Gaussian of mean mu +
        // var, here truncated 1.9 sd above it (by about sd phi(1.9) / Phi(1.9)).
        let wide = LogDuration::new(6.0, 0.01).unwrap();
        let (m, v) = wide.log_moments().unwrap();
        assert!((m - (6.01 - 0.1 * 0.0678)).abs() < 5e-4, "{m}");
        assert!(v < 0.01 && v > 0.0085, "{v}");
        // One step: ln 1 = 0, no spread.
        assert_eq!(
            LogDuration::new(-5.0, 0.01).unwrap().log_moments(),
            Some((0.0, 0.0))
        );
        assert_eq!(LogDuration::new(40.0, 1.0).unwrap().log_moments(), None);
    }

    #[test]
    fn the_integral_tail_is_the_sum() {
        // The normalisers as computed (the tail integrated where its error
        // estimate allows) and summed term by term in full: within 1e-13
        // (relative, of the sum), from states of a few steps to states
        // reaching past 2^20 steps, at the floor of var and far above it.
        for mu in [2.0, 4.5, 6.9, 8.0, 9.9, 11.0] {
            for var in [0.005, 0.02, 0.23, 1.0, 4.0] {
                let Ok(d) = LogDuration::new(mu, var) else {
                    continue;
                };
                if d.dmax_exact() > 4e6 {
                    continue;
                }
                let full = log_normaliser(mu, var, d.dmax_exact(), f64::INFINITY, 0.0);
                let fast = log_normaliser(mu, var, d.dmax_exact(), DIRECT_TERMS, TAIL_TOLERANCE);
                assert!(
                    (full - fast).abs() < 1e-13,
                    "mu {mu} var {var} dmax {}: {full} vs {fast}",
                    d.dmax()
                );
            }
        }
        // Far beyond any table a filter builds: finite, and above the
        // largest term.
        let huge = LogDuration::new(60.0, 1.0).unwrap();
        assert!(huge.log_norm().is_finite() && huge.log_norm() < 0.0);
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

        /// Conventions section 2: every state's weights sum to one.
        #[test]
        fn weights_sum_to_one(mu in -3.0f64..7.0, var in 1e-5f64..2.0) {
            let d = LogDuration::new(mu, var).unwrap();
            prop_assert!((total_weight(&d) - 1.0).abs() < 1e-12, "{}", total_weight(&d));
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
