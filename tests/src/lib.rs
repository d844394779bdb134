//! Cross-crate integration tests live in `tests/`; this library holds their
//! shared helpers.
//!
//! "Conventions section N" refers to `docs/CONVENTIONS.md` in the repository:
//! The conventions every crate, the CLI and outside tools share.

use std::path::PathBuf;

pub mod fuzz;
pub mod lasa;

/// The repository's data folder (`data/` at the workspace root), where the
/// LASA handwriting demonstrations live.
pub fn repo_data() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../data")
}

/// Resamples a sequence of points to `n` points by linear interpolation
/// over its index (time normalisation, for comparing runs of different
/// lengths).
pub fn resample(points: &[Vec<f64>], n: usize) -> Vec<Vec<f64>> {
    if points.is_empty() || n == 0 {
        return Vec::new();
    }
    let last = (points.len() - 1) as f64;
    (0..n)
        .map(|k| {
            let s = if n == 1 {
                0.0
            } else {
                last * k as f64 / (n - 1) as f64
            };
            let i = (s.floor() as usize).min(points.len() - 1);
            let j = (i + 1).min(points.len() - 1);
            let f = s - i as f64;
            points[i]
                .iter()
                .zip(&points[j])
                .map(|(a, b)| a + f * (b - a))
                .collect()
        })
        .collect()
}

/// Mean Euclidean distance between two equally long point sequences.
pub fn mean_distance(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    let n = a.len().min(b.len()).max(1);
    a.iter()
        .zip(b)
        .map(|(p, q)| {
            p.iter()
                .zip(q)
                .map(|(x, y)| (x - y).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .sum::<f64>()
        / n as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resampling_keeps_the_ends_and_interpolates() {
        let p = vec![vec![0.0], vec![10.0]];
        let r = resample(&p, 3);
        assert_eq!(r, vec![vec![0.0], vec![5.0], vec![10.0]]);
        assert_eq!(mean_distance(&r, &r), 0.0);
        assert_eq!(mean_distance(&[vec![0.0, 0.0]], &[vec![3.0, 4.0]]), 5.0);
    }
}
