//! A model shared by the benches: K = 6 states over `[x, dx, ddx]` in D = 3
//! (nb_deriv = 3), dt = 0.01, and a left-right state sequence.

use gauss::Gaussian;
use nalgebra::{DMatrix, DVector};
use trajectory::Retriever;

pub fn retriever() -> Retriever {
    let (d, nb, dt) = (3usize, 3usize, 0.01f64);
    let e = d * nb;
    let emissions: Vec<Gaussian> = (0..6)
        .map(|i| {
            let mean = DVector::from_fn(e, |j, _| {
                if j < d {
                    (i + j) as f64
                } else {
                    0.1 * j as f64
                }
            });
            let cov = DMatrix::from_fn(e, e, |r, c| {
                let s = 0.01 / dt.powi((r / d) as i32) * 0.01 / dt.powi((c / d) as i32);
                if r == c {
                    s
                } else if r % d == c % d {
                    0.3 * s
                } else {
                    0.0
                }
            });
            Gaussian::new(mean, cov).expect("bench model")
        })
        .collect();
    Retriever::new(&emissions, nb, dt).expect("bench model")
}

/// `len` steps visiting the 6 states left to right, `len / 6` steps each.
pub fn states(len: usize) -> Vec<usize> {
    (0..len).map(|t| (t * 6 / len).min(5)).collect()
}
