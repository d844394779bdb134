//! Proptest strategies shared by the property tests of every crate (feature
//! `proptest-support`, as nalgebra's): standard normals, SPD matrices,
//! probability vectors, stochastic and left-right transition matrices,
//! Gaussians and GMMs.
//!
//! Every value is built from plain numbers that proptest draws, so a failing
//! case shrinks: an SPD matrix towards its floor `c I`, a probability vector
//! towards the uniform one, a normal towards 0.
//!
//! ```
//! use gauss::proptest::{draw, probability_vector, spd};
//! let cov = draw(spd(3, 0.1), 7);
//! assert!(cov.clone().cholesky().is_some());
//! let p = draw(probability_vector(4), 7);
//! assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
//! ```

use std::ops::Range;

use ::proptest::collection::vec;
use ::proptest::prelude::*;
use ::proptest::strategy::ValueTree;
use ::proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};
use nalgebra::{DMatrix, DVector};

use crate::{Gaussian, Gmm};

/// One value of `strategy`, fixed by `seed`: for the example-based tests
/// that want one random instance of what the property tests draw.
///
/// # Panics
/// If the strategy rejects every value it tries (a broken strategy).
pub fn draw<S: Strategy>(strategy: S, seed: u64) -> S::Value {
    let mut bytes = [0u8; 32];
    bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &bytes);
    let mut runner = TestRunner::new_with_rng(Config::default(), rng);
    match strategy.new_tree(&mut runner) {
        Ok(tree) => tree.current(),
        Err(e) => panic!("gauss::proptest::draw: {e}"),
    }
}

/// A standard normal number, by the Box-Muller transform of two uniforms
/// (shrinks towards 0).
pub fn normal() -> impl Strategy<Value = f64> + Clone {
    (0.0f64..1.0, 0.0f64..1.0).prop_map(|(u1, u2)| {
        // 1 - u1 is in (0, 1]: the logarithm is finite.
        (-2.0 * (1.0 - u1).ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    })
}

/// `n` independent standard normals.
pub fn normals(n: usize) -> impl Strategy<Value = Vec<f64>> + Clone {
    vec(normal(), n)
}

/// A vector of `n` numbers uniform in `range`.
pub fn dvector(n: usize, range: Range<f64>) -> impl Strategy<Value = DVector<f64>> + Clone {
    vec(range, n).prop_map(DVector::from_vec)
}

/// `A A' + floor I`: the one construction of a random SPD matrix from a
/// square factor (its eigenvalues are at least `floor`).
pub fn spd_from_factor(a: &DMatrix<f64>, floor: f64) -> DMatrix<f64> {
    let n = a.nrows();
    a * a.transpose() + DMatrix::identity(n, n) * floor
}

/// An `n x n` SPD matrix `A A' + floor I`, the entries of `A` uniform in
/// [-1, 1]: eigenvalues in `[floor, n + floor]`, exactly symmetric.
pub fn spd(n: usize, floor: f64) -> impl Strategy<Value = DMatrix<f64>> + Clone {
    vec(-1.0f64..=1.0, n * n).prop_map(move |a| spd_from_factor(&DMatrix::from_vec(n, n, a), floor))
}

/// An `n x n` SPD matrix `Q diag(l) Q'` whose eigenvalues `l` are
/// log-uniform in `[lo, hi]` (`0 < lo <= hi`), `Q` the orthogonal factor of a
/// random matrix: for conditioning chosen by the test.
pub fn spd_with_eigenvalues(
    n: usize,
    lo: f64,
    hi: f64,
) -> impl Strategy<Value = DMatrix<f64>> + Clone {
    let (a, b) = (lo.ln(), hi.ln());
    (vec(-1.0f64..=1.0, n * n), vec(0.0f64..=1.0, n)).prop_map(move |(m, s)| {
        // The identity added keeps the QR away from a singular factor.
        let m = DMatrix::from_vec(n, n, m) + DMatrix::identity(n, n) * 1e-3;
        let q = m.qr().q();
        let l = DVector::from_iterator(n, s.iter().map(|s| (a + (b - a) * s).exp()));
        let c = &q * DMatrix::from_diagonal(&l) * q.transpose();
        (&c + c.transpose()) * 0.5
    })
}

/// A probability vector of length `n >= 1`: raw weights uniform in
/// [0.1, 1.1], normalised (every entry at least `0.1 / (1.1 n)`).
pub fn probability_vector(n: usize) -> impl Strategy<Value = Vec<f64>> + Clone {
    vec(0.1f64..=1.1, n).prop_map(|w| {
        let s: f64 = w.iter().sum();
        w.iter().map(|x| x / s).collect()
    })
}

/// A `k x k` row-stochastic matrix, every row a [`probability_vector`]; with
/// `self_transitions` false the diagonal is 0 and each row is renormalised
/// over the others (for `k = 1` the single entry stays 1).
pub fn stochastic_matrix(
    k: usize,
    self_transitions: bool,
) -> impl Strategy<Value = Vec<Vec<f64>>> + Clone {
    vec(probability_vector(k), k).prop_map(move |mut rows| {
        if !self_transitions && k > 1 {
            for (i, row) in rows.iter_mut().enumerate() {
                row[i] = 0.0;
                let s: f64 = row.iter().sum();
                row.iter_mut().for_each(|x| *x /= s);
            }
        }
        rows
    })
}

/// The left-right chain of an HSMM (`k >= 1`): `a_{i,i+1} = 1`, the last row
/// all 0 (a final state).
pub fn left_right(k: usize) -> Vec<Vec<f64>> {
    let mut a = vec![vec![0.0; k]; k];
    for (i, row) in a.iter_mut().enumerate().take(k.saturating_sub(1)) {
        row[i + 1] = 1.0;
    }
    a
}

/// The left-right transitions of an HMM (`k >= 1`): `a_{i,i} = s_i` with
/// `s_i` uniform in `stay`, `a_{i,i+1} = 1 - s_i`, the last state absorbing.
pub fn left_right_with_stay(
    k: usize,
    stay: Range<f64>,
) -> impl Strategy<Value = Vec<Vec<f64>>> + Clone {
    vec(stay, k).prop_map(move |s| {
        let mut a = vec![vec![0.0; k]; k];
        for (i, row) in a.iter_mut().enumerate() {
            if i + 1 < k {
                row[i] = s[i];
                row[i + 1] = 1.0 - s[i];
            } else {
                row[i] = 1.0;
            }
        }
        a
    })
}

/// A Gaussian with its mean drawn from `mean` and its covariance from `cov`
/// (an SPD strategy of the same dimension, e.g. `(dvector(n, -1.0..1.0),
/// spd(n, 0.1))`); values that [`Gaussian::new`] refuses are rejected, never
/// unwrapped.
pub fn gaussian<M, C>(mean: M, cov: C) -> impl Strategy<Value = Gaussian> + Clone
where
    M: Strategy<Value = DVector<f64>> + Clone,
    C: Strategy<Value = DMatrix<f64>> + Clone,
{
    (mean, cov).prop_filter_map("covariance refused", |(m, c)| Gaussian::new(m, c).ok())
}

/// A GMM of `k` components: weights a [`probability_vector`], components
/// drawn from [`gaussian`]`(mean, cov)`.
pub fn gmm<M, C>(k: usize, mean: M, cov: C) -> impl Strategy<Value = Gmm> + Clone
where
    M: Strategy<Value = DVector<f64>> + Clone,
    C: Strategy<Value = DMatrix<f64>> + Clone,
{
    (probability_vector(k), vec(gaussian(mean, cov), k))
        .prop_filter_map("mixture refused", |(w, c)| Gmm::new(w, c).ok())
}

#[cfg(test)]
mod tests {
    use super::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(32))]
        #[test]
        fn values_have_the_promised_shape(n in 1usize..5, seed in 0u64..1000) {
            let c = draw(spd(n, 0.1), seed);
            prop_assert_eq!(&c, &c.transpose());
            prop_assert!(c.clone().symmetric_eigenvalues().min() >= 0.1 - 1e-12);
            let e = draw(spd_with_eigenvalues(n, 1e-4, 1e-1), seed);
            let l = e.symmetric_eigenvalues();
            prop_assert!(l.min() > 1e-4 * (1.0 - 1e-9) && l.max() < 1e-1 * (1.0 + 1e-9), "{}", l);
            let p = draw(probability_vector(n), seed);
            prop_assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12 && p.iter().all(|&x| x > 0.0));
            for (self_t, a) in [(true, draw(stochastic_matrix(n, true), seed)),
                                (false, draw(stochastic_matrix(n, false), seed))] {
                for (i, row) in a.iter().enumerate() {
                    prop_assert!((row.iter().sum::<f64>() - 1.0).abs() < 1e-12);
                    prop_assert!(self_t || n == 1 || row[i] == 0.0);
                }
            }
            let hmm = draw(left_right_with_stay(n, 0.5..0.95), seed);
            prop_assert!(hmm.iter().all(|r| (r.iter().sum::<f64>() - 1.0).abs() < 1e-15));
            let g = draw(gmm(n, dvector(2, -1.0..1.0), spd(2, 0.2)), seed);
            prop_assert_eq!((g.len(), g.dim()), (n, 2));
        }
    }

    #[test]
    fn left_right_is_a_chain_with_a_final_state() {
        assert_eq!(left_right(1), vec![vec![0.0]]);
        assert_eq!(
            left_right(3),
            vec![vec![0.0, 1.0, 0.0], vec![0.0, 0.0, 1.0], vec![0.0; 3]]
        );
        assert_eq!(draw(normal(), 3), draw(normal(), 3));
    }
}
