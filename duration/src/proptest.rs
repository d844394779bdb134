//! Proptest strategies for duration models (feature `proptest-support`),
//! built on `gauss::proptest`: values shrink like the numbers they are made of.
//!
//! ```
//! use duration::proptest::{gmm_duration, lognormal};
//! use duration::{DurationDistribution, DurationModel};
//! use gauss::proptest::draw;
//! let d = draw(gmm_duration(2, 1..=2, 0.3..2.0), 5);
//! assert!(d.condition(&[0.1, -0.2])?.dmax() >= 1);
//! assert!(draw(lognormal(0.3..2.0, 0.02..0.4), 5).var() >= 0.02);
//! # Ok::<(), duration::DurationError>(())
//! ```

use std::ops::{Range, RangeInclusive};

use ::proptest::collection::vec;
use ::proptest::prelude::*;
use gauss::proptest::{gmm, spd};
use nalgebra::DVector;

use crate::{GmmDuration, Lognormal};

/// A lognormal duration with `mu` and `var` uniform in the given ranges
/// (`var` positive).
pub fn lognormal(mu: Range<f64>, var: Range<f64>) -> impl Strategy<Value = Lognormal> + Clone {
    (mu, var).prop_filter_map("lognormal refused", |(m, v)| Lognormal::new(m, v).ok())
}

/// A GMM duration over `[u, log d]` (`input_dim >= 1`) with a number of
/// components in `components`: input means uniform in [-2, 2], log-duration
/// means uniform in `log_d_mean`, covariances `0.3 (A A' / n + 0.5 I)` with
/// the log-duration's row and column scaled by 0.3 (a moderate variance of
/// `log d`, hence a moderate `dmax`).
pub fn gmm_duration(
    input_dim: usize,
    components: RangeInclusive<usize>,
    log_d_mean: Range<f64>,
) -> impl Strategy<Value = GmmDuration> + Clone {
    let n = input_dim + 1;
    let mean = (vec(-2.0f64..2.0, input_dim), log_d_mean).prop_map(|(mut u, l)| {
        u.push(l);
        DVector::from_vec(u)
    });
    let cov = spd(n, 0.5 * n as f64).prop_map(move |c| {
        let mut c = c * (0.3 / n as f64);
        c.row_mut(n - 1).scale_mut(0.3);
        c.column_mut(n - 1).scale_mut(0.3);
        c
    });
    components
        .prop_flat_map(move |k| gmm(k, mean.clone(), cov.clone()))
        .prop_filter_map("duration GMM refused", |g| GmmDuration::new(g).ok())
}
