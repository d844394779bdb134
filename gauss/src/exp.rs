//! Log-sum-exp, the one copy the workspace uses.

/// `log(sum_i exp(x_i))` without overflow or underflow: `-inf` for an empty
/// slice or when every term is `-inf`, `+inf` if a term is `+inf`, otherwise
/// NaN if a term is NaN; exact to a few ulp.
///
/// ```
/// let v = gauss::log_sum_exp(&[-1000.0, -1000.0]);
/// assert!((v - (-1000.0 + 2f64.ln())).abs() < 1e-12);
/// ```
pub fn log_sum_exp(xs: &[f64]) -> f64 {
    // `LANES` independent accumulators, so that both passes vectorise.
    const LANES: usize = 4;
    let chunks = xs.chunks_exact(LANES);
    let tail = chunks.remainder();
    let mut m = [f64::NEG_INFINITY; LANES];
    for c in chunks.clone() {
        for (m, &x) in m.iter_mut().zip(c) {
            // NaN never wins, as with `f64::max`.
            *m = if x > *m { x } else { *m };
        }
    }
    let max = tail
        .iter()
        .chain(&m)
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    if max == f64::NEG_INFINITY {
        return if xs.iter().any(|x| x.is_nan()) {
            f64::NAN
        } else {
            f64::NEG_INFINITY
        };
    }
    if max == f64::INFINITY {
        return f64::INFINITY;
    }
    // Second pass with the known max: every term is in [0, 1] (or NaN).
    let mut s = [0.0; LANES];
    for c in chunks {
        for (s, &x) in s.iter_mut().zip(c) {
            *s += exp_nonpositive(x - max);
        }
    }
    let sum = tail.iter().map(|&x| exp_nonpositive(x - max)).sum::<f64>() + s.iter().sum::<f64>();
    max + sum.ln()
}

/// `exp(x)` for `x <= 0` (or NaN), branch-free so that loops over it
/// vectorise: within 2 ulp of `f64::exp` where the result is normal (1 ulp
/// measured), correctly rounded into the subnormals, 0 below ln(2^-1075).
///
/// The kernel of [`exp_branchless`] with the scale `2^k` applied in one
/// multiply (which is all `k <= 0` needs); same bits for every `x <= 0`.
///
/// Public for the linear-space forward recursion, which tabulates
/// `exp(ln w - max ln w)` in bulk.
#[inline(always)]
pub fn exp_nonpositive(x: f64) -> f64 {
    let (p, k_bits) = exp_kernel(x);
    // k in [-1077, 0]: 2^(k + 54) is normal, or exactly +0 at k = -1077 (no
    // slow underflowing multiply).
    p * f64::from_bits(k_bits.wrapping_add(54 + 1023) << 52)
}

/// `exp(x)` over the whole range, branch-free so that loops over it
/// vectorise: the same bits as [`exp_nonpositive`] for `x <= 0`, within
/// 2 ulp of `f64::exp` where the result is normal, `+inf` past
/// ln(f64::MAX), NaN for NaN.
///
/// The scale `2^k` is applied as two normal powers of two, `2^a 2^b` with
/// `a + b = k + 54`: the first multiply is exact, so the result is rounded
/// once, as with one scale, and `k` up to 1024 does not overflow the
/// exponent bits.
#[inline(always)]
pub fn exp_branchless(x: f64) -> f64 {
    let x = if x > 709.79 { 709.79 } else { x };
    let (p, k_bits) = exp_kernel(x);
    let e = i64::from(k_bits as u32 as i32) + 54; // in [-1023, 1078]
    let a = e >> 1; // in [-512, 539]
    let pow2 = |n: i64| f64::from_bits(((n + 1023) as u64) << 52);
    p * pow2(a) * pow2(e - a)
}

/// The shared part of [`exp_nonpositive`] and [`exp_branchless`]: for `x`
/// clamped to `>= -746.2` (NaN goes through), `2^-54 e^r` and the bits
/// whose low 32 hold `k` in two's complement, with `x = k ln2 + r`,
/// `|r| <= ln2 / 2`.
///
/// Cody-Waite reduction with `k` rounded by the `1.5 * 2^52` trick;
/// `e^r = 1 + r + r^2 q(r)` with `q` of degree 9 fitted by Chebyshev
/// interpolation (0.15 ulp); the `2^-54` is folded into the coefficients
/// (exactly) so that the caller's scale `2^(k + 54)` stays normal down to
/// `k = -1076`.
#[inline(always)]
fn exp_kernel(x: f64) -> (f64, u64) {
    const SHIFT: f64 = 6_755_399_441_055_744.0; // 1.5 * 2^52
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000); // 21 trailing zero bits
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    const S: f64 = f64::from_bits((1023 - 54) << 52); // 2^-54

    // Coefficients of r^0 ..= r^11, times 2^-54 (exactly).
    const C: [f64; 12] = [
        S,
        S,
        0.500_000_000_000_000_1 * S,
        0.166_666_666_666_666_69 * S,
        0.041_666_666_666_624_164 * S,
        0.008_333_333_333_330_065 * S,
        0.001_388_888_891_719_720_9 * S,
        0.000_198_412_698_630_409_22 * S,
        2.480_152_132_160_664_7e-5 * S,
        2.755_726_847_972_400_4e-6 * S,
        2.762_007_624_252_725_4e-7 * S,
        2.510_037_611_136_142e-8 * S,
    ];
    // Clamped (-inf too; NaN goes through) to where k = -1077.
    let x = if x < -746.2 { -746.2 } else { x };
    let kd = x * std::f64::consts::LOG2_E + SHIFT;
    // The low bits of `kd` hold k in two's complement.
    let k_bits = kd.to_bits();
    let kd = kd - SHIFT;
    let r = (x - kd * LN2_HI) - kd * LN2_LO;
    let mut p = C[11];
    for &c in C[..11].iter().rev() {
        p = p * r + c;
    }
    (p, k_bits)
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

    /// The former two-pass formula with `f64::exp`.
    fn reference(xs: &[f64]) -> f64 {
        let max = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if max.is_infinite() {
            return log_sum_exp(xs);
        }
        max + xs.iter().map(|&x| (x - max).exp()).sum::<f64>().ln()
    }

    /// Distance in ulp for normal results; for subnormal (or 0) ones, in
    /// units of the smallest subnormal.
    fn ulps(x: f64) -> u64 {
        let (a, b) = (exp_nonpositive(x), x.exp());
        assert!(a >= 0.0 && a.is_finite(), "exp({x}) = {a}");
        a.to_bits().abs_diff(b.to_bits())
    }

    #[test]
    fn kernel_within_2_ulp_of_exp() {
        let special = [
            0.0,
            -0.0,
            -5e-324,
            -1e-300,
            -1e-17,
            -1e-10,
            -std::f64::consts::LN_2 / 2.0,
            -std::f64::consts::LN_2,
            -1.0,
            -700.0,
            -708.0,
            -708.396_418_532_264_1, // ln(2^-1022): the smallest normal
            -708.396_418_532_264_2,
            -708.4,
            -709.0,
            -744.440_071_921_381, // ln(2^-1074): the smallest subnormal
            -745.0,
            -745.133_219_101_941_1,
            -745.133_219_101_941_2, // ln(2^-1075): rounds to 0
            -745.14,
            -745.2,
            -746.0,
            -1000.0,
            f64::MIN,
        ];
        for &x in &special {
            assert!(ulps(x) <= 2, "exp({x}): {} ulp", ulps(x));
        }
        assert_eq!(exp_nonpositive(0.0), 1.0);
        assert_eq!(exp_nonpositive(-745.2), 0.0);
        assert_eq!(exp_nonpositive(f64::NEG_INFINITY), 0.0);
        assert!(exp_nonpositive(f64::NAN).is_nan());
        // A dense sweep of [-746, 0] and of [-1, 0].
        let n = 1_000_000;
        let mut worst = 0;
        for j in 0..=n {
            let t = f64::from(j) / f64::from(n);
            worst = worst.max(ulps(-746.0 * t)).max(ulps(-t));
        }
        assert!(worst <= 2, "{worst} ulp");
    }

    #[test]
    fn whole_range_kernel_within_2_ulp_of_exp() {
        let ulps = |x: f64| {
            let (a, b) = (exp_branchless(x), x.exp());
            assert!(a >= 0.0, "exp({x}) = {a}");
            a.to_bits().abs_diff(b.to_bits())
        };
        // The same bits as the one-scale kernel wherever that one applies.
        let n = 1_000_000;
        for j in 0..=n {
            let x = -750.0 * f64::from(j) / f64::from(n);
            assert_eq!(
                exp_branchless(x).to_bits(),
                exp_nonpositive(x).to_bits(),
                "{x}"
            );
        }
        let mut worst = 0;
        for j in 0..=n {
            worst = worst.max(ulps(709.78 * f64::from(j) / f64::from(n)));
        }
        assert!(worst <= 2, "{worst} ulp");
        for x in [1e-300, 1.0, 2.0, 355.0, 671.6, 700.0, 709.782_712_893_383_9] {
            assert!(ulps(x) <= 2, "exp({x}): {} ulp", ulps(x));
        }
        assert_eq!(exp_branchless(709.783), f64::INFINITY);
        assert_eq!(exp_branchless(709.8), f64::INFINITY);
        assert_eq!(exp_branchless(1e300), f64::INFINITY);
        assert_eq!(exp_branchless(f64::INFINITY), f64::INFINITY);
        assert_eq!(exp_branchless(f64::NEG_INFINITY), 0.0);
        assert_eq!(exp_branchless(-745.2), 0.0);
        assert!(exp_branchless(f64::NAN).is_nan());
    }

    #[test]
    fn edge_cases() {
        assert_eq!(log_sum_exp(&[]), f64::NEG_INFINITY);
        assert_eq!(log_sum_exp(&[f64::NEG_INFINITY; 3]), f64::NEG_INFINITY);
        assert_eq!(log_sum_exp(&[f64::NEG_INFINITY; 9]), f64::NEG_INFINITY);
        assert_eq!(log_sum_exp(&[1.0, f64::INFINITY]), f64::INFINITY);
        assert_eq!(log_sum_exp(&[1.0; 7].map(|x| x / 0.0)), f64::INFINITY);
        assert!(log_sum_exp(&[1.0, f64::NAN]).is_nan());
        assert!(log_sum_exp(&[f64::NAN]).is_nan());
        assert!(log_sum_exp(&[f64::NEG_INFINITY, f64::NAN]).is_nan());
        let mut v = vec![0.5; 11];
        for j in 0..11 {
            v[j] = f64::NAN;
            assert!(log_sum_exp(&v).is_nan());
            v[j] = f64::NEG_INFINITY;
            assert!((log_sum_exp(&v) - (0.5 + 10f64.ln())).abs() < 1e-15);
            v[j] = 0.5;
        }
        for x in [0.0, -1.0, 3.5, -800.0, 1e300, -1e300] {
            assert_eq!(log_sum_exp(&[x]), x);
            assert_eq!(log_sum_exp(&[x, f64::NEG_INFINITY]), x);
        }
        assert!((log_sum_exp(&[800.0, 800.0]) - (800.0 + 2f64.ln())).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn kernel_matches_exp(x in -746.0f64..=0.0) {
            prop_assert!(ulps(x) <= 2);
        }

        #[test]
        fn whole_range_kernel_is_exp(x in -746.0f64..709.78) {
            let (a, b) = (exp_branchless(x), x.exp());
            prop_assert!(a.to_bits().abs_diff(b.to_bits()) <= 2, "exp({}) = {} vs {}", x, a, b);
        }

        #[test]
        fn matches_the_two_pass_formula(
            xs in proptest::collection::vec(
                prop_oneof![
                    8 => -800.0f64..800.0,
                    1 => -1.0f64..1.0,
                    1 => Just(f64::NEG_INFINITY),
                ],
                0..300,
            ),
        ) {
            let (a, b) = (log_sum_exp(&xs), reference(&xs));
            if b.is_finite() {
                prop_assert!((a - b).abs() <= 1e-14 * b.abs().max(1.0), "{a} vs {b}");
            } else {
                prop_assert_eq!(a, b);
            }
        }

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
