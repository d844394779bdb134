//! Gaussian iso-contours, the paper's "ellipses of 1 SD" (Fig. 2A, 5A).

use crate::FigureError;

/// `n` points (closed: the first is repeated at the end) of the ellipse
/// `{ c + L v : |v| = n_sd }` with `L L' = cov`, the `n_sd`-SD contour of a
/// 2-D Gaussian.
///
/// # Errors
/// A non-finite input, a covariance that is not symmetric positive
/// semi-definite, or fewer than 3 points.
pub fn ellipse_points(
    center: [f64; 2],
    cov: [[f64; 2]; 2],
    n_sd: f64,
    n: usize,
) -> Result<Vec<(f64, f64)>, FigureError> {
    let all = center.iter().chain(cov.iter().flatten()).chain([&n_sd]);
    if all.into_iter().any(|v| !v.is_finite()) {
        return Err(FigureError::NotFinite("ellipse".into()));
    }
    if !(3..=100_000).contains(&n) {
        return Err(FigureError::OutOfRange {
            what: "ellipse points".into(),
            value: n as f64,
            range: "[3, 100000]",
        });
    }
    let (a, b, d) = (cov[0][0], cov[0][1], cov[1][1]);
    let tol = 1e-12 * (a.abs() + d.abs()).max(f64::MIN_POSITIVE);
    if (b - cov[1][0]).abs() > tol.max(1e-9 * b.abs()) || a < 0.0 || d < 0.0 || a * d - b * b < -tol
    {
        return Err(FigureError::BadCovariance("ellipse".into()));
    }
    // Cholesky of [[a, b], [b, d]] (semi-definite: zero pivots allowed).
    let l11 = a.sqrt();
    let l21 = if l11 > 0.0 { b / l11 } else { 0.0 };
    let l22 = (d - l21 * l21).max(0.0).sqrt();
    Ok((0..=n)
        .map(|k| {
            let th = std::f64::consts::TAU * k as f64 / n as f64;
            let (v1, v2) = (n_sd * th.cos(), n_sd * th.sin());
            (center[0] + l11 * v1, center[1] + l21 * v1 + l22 * v2)
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// Every point lies on the Mahalanobis contour n_sd.
        #[test]
        fn points_lie_on_the_contour(a in 0.01..4.0f64, d in 0.01..4.0f64, r in -0.95..0.95f64, s in 0.5..3.0f64) {
            let b = r * (a * d).sqrt();
            let pts = ellipse_points([1.0, -2.0], [[a, b], [b, d]], s, 40).unwrap();
            let det = a * d - b * b;
            for (x, y) in pts {
                let (u, v) = (x - 1.0, y + 2.0);
                let m = (d * u * u - 2.0 * b * u * v + a * v * v) / det;
                prop_assert!((m.sqrt() - s).abs() < 1e-9 * s.max(1.0));
            }
        }
    }

    #[test]
    fn bad_covariances_are_refused() {
        assert!(ellipse_points([0.0; 2], [[1.0, 2.0], [2.0, 1.0]], 1.0, 10).is_err());
        assert!(ellipse_points([0.0; 2], [[1.0, 0.1], [0.0, 1.0]], 1.0, 10).is_err());
        assert!(ellipse_points([f64::NAN, 0.0], [[1.0, 0.0], [0.0, 1.0]], 1.0, 10).is_err());
        assert!(ellipse_points([0.0; 2], [[1.0, 0.0], [0.0, 1.0]], 1.0, 2).is_err());
    }
}
