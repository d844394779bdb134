//! One place where code is compiled twice on x86-64: for the baseline
//! (SSE2) and, chosen at run time, for AVX2.

/// `f()`, run as compiled for AVX2 where the CPU has it (x86-64), else as
/// compiled for the baseline. Rust never fuses a multiply and an add, so
/// both builds do the same IEEE operations in the same order and give the
/// same bits; AVX2 does four at a time.
///
/// What `f` calls is compiled for AVX2 only where it inlines into `f`:
/// pass a closure marked `#[inline(always)]` whose loops are in it or in
/// functions marked `#[inline(always)]`.
///
/// ```
/// let x = vec![0.5; 1000];
/// let sum = gauss::with_avx2(
///     #[inline(always)]
///     || x.iter().map(|v| v * v).sum::<f64>(),
/// );
/// assert_eq!(sum, 250.0);
/// ```
#[inline(always)]
pub fn with_avx2<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU has AVX2.
        return unsafe { avx2(f) };
    }
    f()
}

/// # Safety
/// The CPU must have AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}

#[cfg(test)]
mod tests {
    use super::with_avx2;
    use proptest::prelude::*;

    #[inline(always)]
    fn body(x: &[f64]) -> f64 {
        let mut acc = [0.0; 8];
        for c in x.chunks_exact(8) {
            for (a, v) in acc.iter_mut().zip(c) {
                *a += crate::exp_nonpositive(-v * v) * v;
            }
        }
        acc.iter().sum()
    }

    proptest! {
        /// Both builds give the same bits (vectorised loops of products,
        /// sums and the polynomial exp).
        #[test]
        fn the_avx2_build_gives_the_baseline_bits(x in proptest::collection::vec(-30.0f64..30.0, 0..200)) {
            let wide = with_avx2(
                #[inline(always)]
                || body(&x),
            );
            prop_assert_eq!(wide.to_bits(), body(&x).to_bits());
        }
    }
}
