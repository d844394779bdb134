//! The loops of the linear-space forward recursion (`forward.rs`), each run
//! through [`gauss::with_avx2`]: compiled for the baseline and for AVX2,
//! with the same bits.
use crate::emission::{LANES, MAX_PACKED_DIM};
use duration::DurationDistribution;

/// `2^-511`: linear entries and weights below it are stored as 0, so that
/// every product of the sum over d is 0 or a normal number (a subnormal
/// operand or result costs about a hundred cycles on x86).
pub(crate) const CUT: f64 = f64::from_bits((1023 - 511) << 52);
/// `ln CUT`.
pub(crate) const LN_CUT: f64 = -511.0 * std::f64::consts::LN_2;

/// `exp(z)` for `z <= 0`, or 0 where that is below [`CUT`] (no subnormal
/// is computed).
#[inline(always)]
pub(crate) fn exp_above_cut(z: f64) -> f64 {
    let v = gauss::exp_nonpositive(z.max(LN_CUT));
    if z >= LN_CUT {
        v
    } else {
        0.0
    }
}

/// `gauss::exp_nonpositive(z)` is `+0` for every `z` below this (it clamps
/// them to it, where its power of two is 0).
#[cfg(test)]
const EXP_ZERO_BELOW: f64 = -746.2;

/// Terms of [`log_sum_exp_of_sums`] this far below its largest are left
/// out, a block at a time: `e^-46` ~ 1e-20, so the 4096 terms of the longest
/// history change the sum by 4e-17 of it at most, below its round-off.
const NEGLIGIBLE_BELOW: f64 = -46.0;

/// The independent sums of [`dot`].
const DOT_LANES: usize = 8;

#[inline(always)]
fn dot_body(a: &[f64], b: &[f64]) -> f64 {
    const LANES: usize = DOT_LANES;
    let (ca, cb) = (a.chunks_exact(LANES), b.chunks_exact(LANES));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    let mut acc = [0.0; LANES];
    for (x, y) in ca.zip(cb) {
        for l in 0..LANES {
            acc[l] += x[l] * y[l];
        }
    }
    acc.iter().sum::<f64>() + tail
}

#[inline(always)]
fn exp_shifted_body(out: &mut [f64], x: &[f64], shift: f64) {
    for (o, &v) in out.iter_mut().zip(x) {
        *o = exp_above_cut(v - shift);
    }
}

#[inline(always)]
fn scaled_exp_body(out: &mut [f64], x: &[f64], mant: &[f64], shift: f64) {
    for ((o, &v), &m) in out.iter_mut().zip(x).zip(mant) {
        *o = m * gauss::exp_nonpositive(v - shift);
    }
}

#[inline(always)]
fn linear_entries_body(x: &mut [f64], off: &[f64], m: &[f64]) {
    for ((x, &off), &m) in x.iter_mut().zip(off).zip(m) {
        let z = off - *x;
        // exp_above_cut(z) m for LN_CUT <= z <= 0, in selects so that it vectorises.
        let v = gauss::exp_nonpositive(z.max(LN_CUT)) * m;
        let v = if v >= CUT { v } else { 0.0 };
        *x = match z <= 0.0 {
            true if z >= LN_CUT => v,
            true => 0.0,
            false => f64::INFINITY,
        };
    }
}

#[inline(always)]
fn rescale_body(live: &mut [f64], least: f64, factor: f64) -> usize {
    for r in live.iter_mut() {
        *r = if *r >= least { *r } else { 0.0 } * factor;
    }
    live.iter().rposition(|&r| r != 0.0).map_or(0, |p| p + 1)
}

#[inline(always)]
fn fill_log_body<T: DurationDistribution>(dur: &T, first: usize, out: &mut [f64]) {
    dur.fill_log_weights_from(first, out);
}

/// The arrays of [`crate::emission::PackedGaussians`]: per block of
/// `LANES` states, `mean` (`dim x LANES`), `tri` (`dim (dim + 1) / 2 x
/// LANES`) and `log_norm` (`LANES`).
pub(crate) struct Packed<'a> {
    pub(crate) dim: usize,
    pub(crate) mean: &'a [f64],
    pub(crate) tri: &'a [f64],
    pub(crate) log_norm: &'a [f64],
}

/// `out[s] = ln N(x | mu_s, Sigma_s) = log_norm_s - z'z / 2` with `L z =
/// x - mu_s` by forward substitution, each operation of gauss's whitening
/// in its order, for the `LANES` states of each block at once; `n =
/// x.len()` (a constant where inlined from [`packed_log_pdf_body`]), `z`
/// a buffer of `n` rows.
#[inline(always)]
fn whiten_blocks(p: &Packed<'_>, x: &[f64], z: &mut [[f64; LANES]], out: &mut [f64]) {
    let n = x.len();
    let z = &mut z[..n];
    let blocks = p
        .mean
        .chunks_exact(n * LANES)
        .zip(p.tri.chunks_exact(n * (n + 1) / 2 * LANES))
        .zip(p.log_norm.chunks_exact(LANES))
        .zip(out.chunks_mut(LANES));
    for (((mean, tri), log_norm), out) in blocks {
        let mut acc = [0.0; LANES];
        let mut at = 0;
        for i in 0..n {
            let mut s = [0.0; LANES];
            for l in 0..LANES {
                s[l] = x[i] - mean[i * LANES + l];
            }
            let row = &tri[at * LANES..(at + i + 1) * LANES];
            at += i + 1;
            for k in 0..i {
                for l in 0..LANES {
                    s[l] -= row[k * LANES + l] * z[k][l];
                }
            }
            for l in 0..LANES {
                let zi = s[l] / row[i * LANES + l];
                z[i][l] = zi;
                acc[l] += zi * zi;
            }
        }
        let mut v = [0.0; LANES];
        for l in 0..LANES {
            v[l] = log_norm[l] - 0.5 * acc[l];
        }
        out.copy_from_slice(&v[..out.len()]);
    }
}

/// [`whiten_blocks`] unrolled for the dimensions up to 8 (as gauss's
/// whitening is), with a stack buffer of [`MAX_PACKED_DIM`] rows beyond.
#[inline(always)]
fn packed_log_pdf_body(p: &Packed<'_>, x: &[f64], out: &mut [f64]) {
    #[inline(always)]
    fn fixed<const N: usize>(p: &Packed<'_>, x: &[f64], out: &mut [f64]) {
        whiten_blocks(p, &x[..N], &mut [[0.0; LANES]; N], out)
    }
    match p.dim {
        1 => fixed::<1>(p, x, out),
        2 => fixed::<2>(p, x, out),
        3 => fixed::<3>(p, x, out),
        4 => fixed::<4>(p, x, out),
        5 => fixed::<5>(p, x, out),
        6 => fixed::<6>(p, x, out),
        7 => fixed::<7>(p, x, out),
        8 => fixed::<8>(p, x, out),
        n => whiten_blocks(p, &x[..n], &mut [[0.0; LANES]; MAX_PACKED_DIM], out),
    }
}

/// `ln sum_j exp(a_j + b_j)` over the common length, in one pass over
/// blocks of [`DOT_LANES`] terms (the last one padded with `-inf`): the
/// exponentials are taken relative to the largest sum met so far, the sum
/// rescaled when a block brings a larger one, and a block whose sums are all
/// [`NEGLIGIBLE_BELOW`] that largest is left out without an exponential
/// (most of them: the old end of a history, or durations of tiny weight).
/// `-inf` when every sum is, `+inf` if one is, else NaN if one is NaN;
/// with the largest `a_j` (`-inf` if none).
#[inline(always)]
fn log_sum_exp_of_sums_body(a: &[f64], b: &[f64]) -> (f64, f64) {
    const LANES: usize = DOT_LANES;
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let full = n / LANES * LANES;
    let mut sum = LogSum {
        top: f64::NEG_INFINITY,
        acc: [0.0; LANES],
        check: [0.0; LANES],
        a_top: [f64::NEG_INFINITY; LANES],
    };
    for (x, y) in a[..full]
        .chunks_exact(LANES)
        .zip(b[..full].chunks_exact(LANES))
    {
        let (x, y): (&[f64; LANES], &[f64; LANES]) = (x.try_into().unwrap(), y.try_into().unwrap());
        if sum.add(x, y) {
            return (f64::INFINITY, sum.a_top());
        }
    }
    if full < n {
        // Element by element: a copy of a variable length calls memcpy.
        let (mut x, mut y) = ([f64::NEG_INFINITY; LANES], [0.0; LANES]);
        for (l, (&p, &q)) in a[full..].iter().zip(&b[full..]).enumerate() {
            (x[l], y[l]) = (p, q);
        }
        if sum.add(&x, &y) {
            return (f64::INFINITY, sum.a_top());
        }
    }
    (sum.finish(), sum.a_top())
}

/// The running state of [`log_sum_exp_of_sums_body`].
struct LogSum {
    /// The largest sum of the blocks added (`-inf` before the first).
    top: f64,
    /// `sum exp(z - top)` over the blocks added, per lane.
    acc: [f64; DOT_LANES],
    /// The sum of every `z`: NaN exactly when one is (no `z` is `+inf`).
    check: [f64; DOT_LANES],
    /// The largest `a_j` per lane.
    a_top: [f64; DOT_LANES],
}

impl LogSum {
    /// Adds the block of sums `z = x + y`; true if one is `+inf`.
    #[inline(always)]
    fn add(&mut self, x: &[f64; DOT_LANES], y: &[f64; DOT_LANES]) -> bool {
        let mut z = [0.0; DOT_LANES];
        for l in 0..DOT_LANES {
            z[l] = x[l] + y[l];
            self.a_top[l] = if x[l] > self.a_top[l] {
                x[l]
            } else {
                self.a_top[l]
            };
        }
        // The largest, as a tree (so that it vectorises; a NaN may win,
        // which `check` reports).
        let max = |x: f64, y: f64| if x > y { x } else { y };
        let mut half = [0.0; DOT_LANES / 2];
        for l in 0..DOT_LANES / 2 {
            self.check[l] += z[l];
            self.check[l + DOT_LANES / 2] += z[l + DOT_LANES / 2];
            half[l] = max(z[l], z[l + DOT_LANES / 2]);
        }
        let hi = max(max(half[0], half[2]), max(half[1], half[3]));
        if hi < self.top + NEGLIGIBLE_BELOW || hi == f64::NEG_INFINITY {
            // Every exponential is below e^-46 of the largest term: at most
            // 4096 of them change the sum by less than its round-off.
            return false;
        }
        if hi > self.top {
            if hi == f64::INFINITY {
                return true;
            }
            // The blocks before relative to the new largest; none if they
            // fall below it as the skipped ones do (the first block's, from
            // `-inf`, is an exponential saved a sum).
            let drop = self.top - hi;
            if drop >= NEGLIGIBLE_BELOW {
                let factor = gauss::exp_nonpositive(drop);
                for acc in &mut self.acc {
                    *acc *= factor;
                }
            } else {
                self.acc = [0.0; DOT_LANES];
            }
            self.top = hi;
        }
        for (acc, &z) in self.acc.iter_mut().zip(&z) {
            *acc += gauss::exp_nonpositive(z - self.top);
        }
        false
    }

    /// The largest `a_j` added.
    #[inline(always)]
    fn a_top(&self) -> f64 {
        self.a_top.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    }

    /// `top + ln sum acc`, or what the special values make it.
    #[inline(always)]
    fn finish(&self) -> f64 {
        if self.check.iter().any(|c| c.is_nan()) {
            return f64::NAN;
        }
        if self.top == f64::NEG_INFINITY {
            return f64::NEG_INFINITY;
        }
        self.top + self.acc.iter().sum::<f64>().ln()
    }
}

/// `sum_j a_j b_j` over the common length, in eight independent lanes
/// (summed in a fixed order) so that it vectorises.
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    gauss::with_avx2(
        #[inline(always)]
        || dot_body(a, b),
    )
}

/// [`dot`]`(a, b)` bit for bit where `b` is 0 outside `at` (increasing
/// indices): the same products in the same lanes and order, the zero ones
/// left out (adding `+0` to a sum of non-negative terms changes nothing;
/// `a` and `b` non-negative and finite). O(`at.len()`): the incoming mass
/// of a sparse transition matrix.
pub(crate) fn dot_at(a: &[f64], b: &[f64], at: &[usize]) -> f64 {
    if let &[j] = at {
        // The one product, plus zeros.
        return a[j] * b[j];
    }
    let full = a.len().min(b.len()) / DOT_LANES * DOT_LANES;
    let mut acc = [0.0; DOT_LANES];
    let mut tail = 0.0;
    for &j in at {
        let p = a[j] * b[j];
        if j < full {
            acc[j % DOT_LANES] += p;
        } else {
            tail += p;
        }
    }
    acc.iter().sum::<f64>() + tail
}

/// Part of the log weight table of eq. (3)'s sum over d: `out[j] = ln
/// N^D_{first+j+1}` ([`DurationDistribution::fill_log_weights_from`]),
/// computed in the AVX2 build too where the distribution's table inlines.
pub(crate) fn fill_log<T: DurationDistribution>(dur: &T, first: usize, out: &mut [f64]) {
    gauss::with_avx2(
        #[inline(always)]
        || fill_log_body(dur, first, out),
    )
}

/// The log-likelihoods of packed Gaussians at `x` (`dim` values, at most
/// `MAX_PACKED_DIM`), one per state into `out`.
pub(crate) fn packed_log_pdf(p: &Packed<'_>, x: &[f64], out: &mut [f64]) {
    gauss::with_avx2(
        #[inline(always)]
        || packed_log_pdf_body(p, x, out),
    )
}

/// `ln sum_j exp(a_j + b_j)`: the log-space sum over d of eq. (3)
/// (entries `a`, log weights `b`), and the largest entry.
pub(crate) fn log_sum_exp_of_sums(a: &[f64], b: &[f64]) -> (f64, f64) {
    gauss::with_avx2(
        #[inline(always)]
        || log_sum_exp_of_sums_body(a, b),
    )
}

/// The linear weights from the log ones: `out[j] = exp_above_cut(x[j] -
/// shift)` over the common length.
pub(crate) fn exp_shifted(out: &mut [f64], x: &[f64], shift: f64) {
    gauss::with_avx2(
        #[inline(always)]
        || exp_shifted_body(out, x, shift),
    )
}

/// A history rescaled by `factor`: `r = (r if r >= least, else 0) *
/// factor` for each entry (so that none underflows when `least = CUT /
/// factor`); returns the number of entries up to the last non-zero one.
pub(crate) fn rescale(live: &mut [f64], least: f64, factor: f64) -> usize {
    gauss::with_avx2(
        #[inline(always)]
        || rescale_body(live, least, factor),
    )
}

/// The linear forms of new entries `e = off + ln m` of the histories whose
/// scales are `x` (replaced by the forms): `exp(off - scale) m` if the
/// scale holds the entry (`off <= scale`), 0 where that is below [`CUT`]
/// (or `off - scale` below [`LN_CUT`]), else infinity; over the common
/// length.
pub(crate) fn linear_entries(x: &mut [f64], off: &[f64], m: &[f64]) {
    gauss::with_avx2(
        #[inline(always)]
        || linear_entries_body(x, off, m),
    )
}

/// The scaled alphas from their logarithms: `out[j] = mant[j]
/// exp_nonpositive(x[j] - shift)` over the common length (`x[j] <= shift`).
pub(crate) fn scaled_exp(out: &mut [f64], x: &[f64], mant: &[f64], shift: f64) {
    gauss::with_avx2(
        #[inline(always)]
        || scaled_exp_body(out, x, mant, shift),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// Both builds give the same bits as the plain loops.
        #[test]
        fn dispatch_gives_the_baseline_bits(
            a in proptest::collection::vec(-1e3f64..1e3, 0..40),
            mu in -2.0f64..12.0,
            var in 1e-3f64..4.0,
            m in 1usize..600,
        ) {
            let b: Vec<f64> = a.iter().map(|x| x.sin()).collect();
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(dot(&a, &b).to_bits(), dot_body(&a, &b).to_bits());
            let mant: Vec<f64> = b.iter().map(|x| 1.0 + x.abs()).collect();
            let (mut sp, mut sq) = (vec![0.0; a.len()], vec![0.0; a.len()]);
            scaled_exp(&mut sp, &a, &mant, 1e3);
            scaled_exp_body(&mut sq, &a, &mant, 1e3);
            prop_assert_eq!(bits(&sp), bits(&sq));
            let dur = duration::LogDuration::new(mu, var).unwrap();
            let (mut lp, mut wp, mut lq, mut wq) = (vec![0.0; m], vec![0.0; m], vec![0.0; m], vec![0.0; m]);
            let top = dur.max_log_weight(m);
            fill_log(&dur, 0, &mut lp);
            exp_shifted(&mut wp, &lp, top);
            fill_log_body(&dur, 0, &mut lq);
            exp_shifted_body(&mut wq, &lq, top);
            prop_assert_eq!(bits(&lp), bits(&lq));
            prop_assert_eq!(bits(&wp), bits(&wq));
            prop_assert!(wp.iter().all(|&w| w == 0.0 || (CUT..=1.0).contains(&w)));
        }

        /// A rescaled history: the entries the cut keeps multiplied, the
        /// others 0, the count up to the last non-zero one, as the
        /// entry-by-entry loop gives it; both builds the same bits.
        #[test]
        fn rescale_keeps_what_the_cut_keeps(
            exps in proptest::collection::vec(-600.0f64..0.0, 0..40),
            zeros in proptest::collection::vec(any::<bool>(), 40),
            shift in 0.0f64..400.0,
        ) {
            let live: Vec<f64> = exps
                .iter()
                .zip(&zeros)
                .map(|(&z, &zero)| if zero { 0.0 } else { exp_above_cut(z) })
                .collect();
            let factor = exp_above_cut(-shift);
            prop_assume!(factor > 0.0);
            let least = CUT / factor;
            let mut expected = live.clone();
            let mut last = 0;
            for (p, r) in expected.iter_mut().enumerate() {
                *r = if *r >= least { *r } else { 0.0 } * factor;
                if *r != 0.0 {
                    last = p + 1;
                }
            }
            let (mut a, mut b) = (live.clone(), live);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(rescale(&mut a, least, factor), last);
            prop_assert_eq!(rescale_body(&mut b, least, factor), last);
            prop_assert_eq!(bits(&a), bits(&expected));
            prop_assert_eq!(bits(&b), bits(&expected));
            prop_assert!(a.iter().all(|&r| r == 0.0 || r >= CUT * (1.0 - 1e-15)));
        }
    }

    #[test]
    fn exp_above_cut_is_exp_or_zero_never_subnormal() {
        for i in 0..=20_000 {
            let z = -(i as f64) * 0.05;
            let v = exp_above_cut(z);
            if z >= LN_CUT {
                assert_eq!(v, gauss::exp_nonpositive(z), "{z}");
                assert!(v.to_bits().abs_diff(z.exp().to_bits()) <= 2, "{z}");
                assert!(v >= CUT, "{z}");
            } else {
                assert_eq!(v, 0.0, "{z}");
            }
        }
        assert_eq!(exp_above_cut(f64::NEG_INFINITY), 0.0);
        assert_eq!(CUT, 2f64.powi(-511));
        assert!((LN_CUT - CUT.ln()).abs() < 1e-12);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// Over the non-zero entries only: the bits of the dense product.
        #[test]
        fn sparse_dot_is_the_dense_one(
            ab in proptest::collection::vec((0.0f64..1e3, 0.0f64..1.0, any::<bool>()), 0..40),
        ) {
            let a: Vec<f64> = ab.iter().map(|x| x.0).collect();
            let b: Vec<f64> = ab.iter().map(|x| if x.2 { x.1 } else { 0.0 }).collect();
            let at: Vec<usize> = (0..b.len()).filter(|&j| b[j] != 0.0).collect();
            prop_assert_eq!(dot_at(&a, &b, &at).to_bits(), dot(&a, &b).to_bits());
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// The log-sum-exp of the sums, to rounding, and the largest entry;
        /// the same bits in both builds.
        #[test]
        fn log_sum_exp_of_sums_is_gauss_of_the_sums(
            ab in proptest::collection::vec((-800.0f64..10.0, -50.0f64..0.0, 0u8..8), 0..70),
        ) {
            let minf = |v: f64, k: u8| if k == 0 { f64::NEG_INFINITY } else { v };
            let a: Vec<f64> = ab.iter().map(|x| minf(x.0, x.2)).collect();
            let b: Vec<f64> = ab.iter().map(|x| x.1).collect();
            let sums: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x + y).collect();
            let want = gauss::log_sum_exp(&sums);
            let (got, top) = log_sum_exp_of_sums(&a, &b);
            let (base, base_top) = log_sum_exp_of_sums_body(&a, &b);
            prop_assert_eq!(got.to_bits(), base.to_bits());
            prop_assert_eq!(top.to_bits(), base_top.to_bits());
            prop_assert_eq!(top, a.iter().copied().fold(f64::NEG_INFINITY, f64::max));
            if want.is_finite() {
                prop_assert!((got - want).abs() <= 1e-13 * want.abs().max(1.0), "{} vs {}", got, want);
            } else {
                prop_assert_eq!(got, want);
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// The selects give what the branches of the definition give, in
        /// both builds.
        #[test]
        fn linear_entries_are_the_branches(
            zm in proptest::collection::vec((-800.0f64..5.0, 1.0f64..2.0, 0u8..8), 0..40),
        ) {
            let off: Vec<f64> = zm.iter().map(|x| if x.2 == 0 { f64::NEG_INFINITY } else { x.0 }).collect();
            let m: Vec<f64> = zm.iter().map(|x| x.1).collect();
            let scale = vec![0.0; off.len()];
            let (mut x, mut y) = (scale.clone(), scale.clone());
            linear_entries(&mut x, &off, &m);
            linear_entries_body(&mut y, &off, &m);
            for j in 0..off.len() {
                let z = off[j];
                let want = if z < LN_CUT {
                    0.0
                } else if z <= 0.0 {
                    let v = exp_above_cut(z) * m[j];
                    if v >= CUT { v } else { 0.0 }
                } else {
                    f64::INFINITY
                };
                prop_assert_eq!(x[j].to_bits(), want.to_bits());
                prop_assert_eq!(y[j].to_bits(), want.to_bits());
            }
        }
    }

    #[test]
    fn exp_is_zero_below_the_skipped_terms() {
        for i in 0..1000 {
            let z = EXP_ZERO_BELOW - f64::from(i) * 0.01;
            assert_eq!(gauss::exp_nonpositive(z).to_bits(), 0, "{z}");
        }
        assert_eq!(gauss::exp_nonpositive(f64::NEG_INFINITY).to_bits(), 0);
        assert!(gauss::exp_nonpositive(EXP_ZERO_BELOW + 10.0) > 0.0);
    }

    #[test]
    fn log_sum_exp_of_sums_edge_cases() {
        let inf = f64::INFINITY;
        let lse = |a: &[f64], b: &[f64]| log_sum_exp_of_sums(a, b).0;
        assert_eq!(lse(&[], &[]), -inf);
        assert_eq!(lse(&[-inf; 9], &[0.0; 9]), -inf);
        assert!(lse(&[f64::NAN, -inf], &[0.0, 0.0]).is_nan());
        assert!(lse(&[0.0; 9], &[f64::NAN; 9]).is_nan());
        assert_eq!(lse(&[inf, 0.0], &[0.0, 0.0]), inf);
        let v = lse(&[-1000.0; 10], &[-1.0; 10]);
        assert!((v - (-1001.0 + 10f64.ln())).abs() < 1e-12);
        // Rising sums: each block rescales the ones before.
        let a: Vec<f64> = (0..40).map(|j| 30.0 * f64::from(j)).collect();
        let want = 1170.0 + (1.0 + (-30f64).exp() + (-60f64).exp()).ln();
        assert!((lse(&a, &[0.0; 40]) - want).abs() < 1e-12);
    }

    #[test]
    fn dot_sums_products() {
        let a: Vec<f64> = (0..21).map(f64::from).collect();
        let b = vec![2.0; 21];
        assert_eq!(dot(&a, &b), 420.0);
        assert_eq!(dot(&[], &[]), 0.0);
    }
}
