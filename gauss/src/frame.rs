//! Task frames and the product of Gaussians (Calinon 2016, "A tutorial on
//! task-parameterized movement learning and retrieval", eq. 2-5): what a
//! task-parameterised model needs to see a demonstration from each frame
//! and to bring its frame-local Gaussians back into the base frame.
//!
//! An observation `zeta = [x, dx, ddx]` has `nb_deriv` blocks of `D`
//! values. A frame `(A, b)` maps frame coordinates to the base frame:
//! positions by `x = A x' + b`, each derivative block by `A` alone.
//!
//! ```
//! use gauss::{product, Frame, Gaussian};
//! // A frame 1 m along x, turned by 90 degrees.
//! let f = Frame::from_slices(&[0.0, -1.0, 1.0, 0.0], &[1.0, 0.0])?;
//! let local = Gaussian::from_slices(&[0.5, 0.0], &[0.01, 0.0, 0.0, 0.04])?;
//! let g = f.to_base(&local)?;
//! assert!((g.mean()[0] - 1.0).abs() < 1e-12 && (g.mean()[1] - 0.5).abs() < 1e-12);
//! assert!((g.cov()[(0, 0)] - 0.04).abs() < 1e-12);
//! // The product of two equal Gaussians halves the covariance.
//! let p = product(&[g.clone(), g])?;
//! assert!((p.cov()[(1, 1)] - 0.005).abs() < 1e-12);
//! # Ok::<(), gauss::GaussError>(())
//! ```
use crate::{GaussError, Gaussian};
use nalgebra::{DMatrix, DVector};

/// Largest condition number `|A| |A^-1|` (max-row-sum norms) of a frame's
/// matrix: beyond it the frame is refused as singular.
pub const MAX_CONDITION: f64 = 1e12;

/// A task frame: the affine map `x = A x' + b` from its coordinates to the
/// base frame (`A` invertible, `D x D`; `b`, `D` values).
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    a: DMatrix<f64>,
    b: DVector<f64>,
    a_inv: DMatrix<f64>,
}

impl Frame {
    /// The frame `(a, b)`.
    ///
    /// # Errors
    /// [`GaussError::NotSquare`], [`GaussError::Dimension`] (`b` not of
    /// `a`'s size), [`GaussError::Empty`], [`GaussError::NonFinite`],
    /// [`GaussError::Singular`] (no inverse, or a condition number beyond
    /// [`MAX_CONDITION`]).
    pub fn new(a: DMatrix<f64>, b: DVector<f64>) -> Result<Self, GaussError> {
        if a.nrows() != a.ncols() {
            return Err(GaussError::NotSquare {
                rows: a.nrows(),
                cols: a.ncols(),
            });
        }
        if a.is_empty() {
            return Err(GaussError::Empty("frame"));
        }
        if b.len() != a.nrows() {
            return Err(GaussError::Dimension {
                expected: a.nrows(),
                found: b.len(),
            });
        }
        let mut frame = Frame::identity(a.nrows());
        frame.set(a.transpose().as_slice(), b.as_slice())?;
        Ok(frame)
    }

    /// The frame from `a` (row-major, `D x D`) and `b` (`D` values).
    ///
    /// # Errors
    /// As [`Frame::new`]; [`GaussError::Dimension`] when `a` is not `D x D`.
    pub fn from_slices(a: &[f64], b: &[f64]) -> Result<Self, GaussError> {
        let d = b.len();
        if a.len() != d * d {
            return Err(GaussError::Dimension {
                expected: d * d,
                found: a.len(),
            });
        }
        Frame::new(
            DMatrix::from_row_slice(d, d, a),
            DVector::from_column_slice(b),
        )
    }

    /// Moves this frame to `(a, b)` (`a` row-major, `D x D`, `b` `D`
    /// values, of this frame's `D`) in place: no allocation for `D <= 8`
    /// (a frame seen by motion capture, every control period).
    ///
    /// # Errors
    /// As [`Frame::new`]; the frame is then unchanged.
    pub fn set(&mut self, a: &[f64], b: &[f64]) -> Result<(), GaussError> {
        let d = self.dim();
        if a.len() != d * d || b.len() != d {
            return Err(GaussError::Dimension {
                expected: d * d,
                found: if b.len() != d { b.len() } else { a.len() },
            });
        }
        if a.iter().chain(b).any(|v| !v.is_finite()) {
            return Err(GaussError::NonFinite);
        }
        let (mut inv_stack, mut work_stack) = ([0.0; 64], [0.0; 64]);
        let mut heap = Vec::new();
        let (inv, work) = if d * d <= 64 {
            (&mut inv_stack[..d * d], &mut work_stack[..d * d])
        } else {
            heap.resize(2 * d * d, 0.0);
            heap.split_at_mut(d * d)
        };
        inv.copy_from_slice(a);
        crate::dense::invert_in_place(inv, d, work)?;
        let norm = |m: &[f64]| {
            m.chunks(d)
                .map(|r| r.iter().map(|v| v.abs()).sum::<f64>())
                .fold(0.0, f64::max)
        };
        let condition = norm(a) * norm(inv);
        if condition.is_nan() || condition > MAX_CONDITION {
            return Err(GaussError::Singular);
        }
        for r in 0..d {
            for c in 0..d {
                self.a[(r, c)] = a[r * d + c];
                self.a_inv[(r, c)] = inv[r * d + c];
            }
            self.b[r] = b[r];
        }
        Ok(())
    }

    /// Makes this frame a copy of `other` (of the same dimension) without
    /// allocating.
    ///
    /// # Errors
    /// [`GaussError::Dimension`] for frames of different dimensions.
    pub fn copy_from(&mut self, other: &Frame) -> Result<(), GaussError> {
        if other.dim() != self.dim() {
            return Err(GaussError::Dimension {
                expected: self.dim(),
                found: other.dim(),
            });
        }
        self.a.copy_from(&other.a);
        self.a_inv.copy_from(&other.a_inv);
        self.b.copy_from(&other.b);
        Ok(())
    }

    /// `A^-1`.
    pub fn a_inv(&self) -> &DMatrix<f64> {
        &self.a_inv
    }

    /// The base frame itself, `A = I`, `b = 0`.
    pub fn identity(d: usize) -> Self {
        Frame {
            a: DMatrix::identity(d, d),
            b: DVector::zeros(d),
            a_inv: DMatrix::identity(d, d),
        }
    }

    /// Position dimension `D`.
    pub fn dim(&self) -> usize {
        self.b.len()
    }

    /// `A`.
    pub fn a(&self) -> &DMatrix<f64> {
        &self.a
    }

    /// `b`.
    pub fn b(&self) -> &DVector<f64> {
        &self.b
    }

    /// An observation of the base frame seen from this one:
    /// `x' = A^-1 (x - b)` and `dx' = A^-1 dx` for each derivative block,
    /// into `out` (as long as `zeta`, a multiple of `D`).
    ///
    /// # Errors
    /// [`GaussError::Dimension`] when `zeta` is not whole blocks of `D` or
    /// `out` is not as long.
    pub fn to_local(&self, zeta: &[f64], out: &mut [f64]) -> Result<(), GaussError> {
        let d = self.dim();
        if zeta.len() % d != 0 || zeta.is_empty() || out.len() != zeta.len() {
            return Err(GaussError::Dimension {
                expected: d * (zeta.len() / d).max(1),
                found: zeta.len().max(out.len()),
            });
        }
        for (block, (z, o)) in zeta.chunks(d).zip(out.chunks_mut(d)).enumerate() {
            for (r, o) in o.iter_mut().enumerate() {
                *o = (0..d)
                    .map(|c| {
                        let v = if block == 0 { z[c] - self.b[c] } else { z[c] };
                        self.a_inv[(r, c)] * v
                    })
                    .sum();
            }
        }
        Ok(())
    }

    /// A Gaussian of this frame's coordinates in the base frame: mean
    /// `A mu + b` (positions; `A mu` for each derivative block), covariance
    /// `A Sigma A'` (`A` block-diagonal over the blocks).
    ///
    /// # Errors
    /// [`GaussError::Dimension`] when the Gaussian is not whole blocks of
    /// `D`; [`GaussError::NotPositiveDefinite`] when the map leaves it
    /// numerically singular.
    pub fn to_base(&self, local: &Gaussian) -> Result<Gaussian, GaussError> {
        let (d, e) = (self.dim(), local.dim());
        if e % d != 0 {
            return Err(GaussError::Dimension {
                expected: d * (e / d).max(1),
                found: e,
            });
        }
        let mut blocks = DMatrix::zeros(e, e);
        for k in 0..e / d {
            blocks.view_mut((k * d, k * d), (d, d)).copy_from(&self.a);
        }
        let mut mean = &blocks * local.mean();
        for (m, b) in mean.iter_mut().zip(self.b.iter()) {
            *m += b;
        }
        let cov = &blocks * local.cov() * blocks.transpose();
        Gaussian::new(mean, (&cov + cov.transpose()) * 0.5)
    }
}

/// The product of Gaussians over one space (eq. 5 of the tutorial):
/// `Sigma^-1 = sum_j Sigma_j^-1`, `mu = Sigma sum_j Sigma_j^-1 mu_j`,
/// normalised (a Gaussian, not the unnormalised product of densities).
///
/// # Errors
/// [`GaussError::Empty`] for none, [`GaussError::Dimension`] for
/// Gaussians of different dimensions, [`GaussError::NotPositiveDefinite`]
/// when the summed precision has no numerically valid inverse.
pub fn product(gaussians: &[Gaussian]) -> Result<Gaussian, GaussError> {
    let first = gaussians.first().ok_or(GaussError::Empty("product"))?;
    let n = first.dim();
    let mut precision = DMatrix::zeros(n, n);
    let mut info = DVector::zeros(n);
    for g in gaussians {
        if g.dim() != n {
            return Err(GaussError::Dimension {
                expected: n,
                found: g.dim(),
            });
        }
        let p = g.precision();
        info += &p * g.mean();
        precision += p;
    }
    let precision = (&precision + precision.transpose()) * 0.5;
    let chol = nalgebra::Cholesky::new(precision).ok_or(GaussError::NotPositiveDefinite)?;
    let mean = chol.solve(&info);
    let cov = chol.inverse();
    Gaussian::new(mean, (&cov + cov.transpose()) * 0.5)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::proptest::{dvector, spd};
    use proptest::prelude::*;

    fn rotation(theta: f64) -> DMatrix<f64> {
        let (s, c) = theta.sin_cos();
        DMatrix::from_row_slice(2, 2, &[c, -s, s, c])
    }

    #[test]
    fn bad_frames_are_refused() {
        let b = DVector::zeros(2);
        assert_eq!(
            Frame::new(DMatrix::zeros(2, 3), b.clone()),
            Err(GaussError::NotSquare { rows: 2, cols: 3 })
        );
        assert_eq!(
            Frame::new(DMatrix::zeros(2, 2), b.clone()),
            Err(GaussError::Singular)
        );
        let nearly = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0 + 1e-14]);
        assert_eq!(Frame::new(nearly, b.clone()), Err(GaussError::Singular));
        let mut nan = DMatrix::identity(2, 2);
        nan[(1, 0)] = f64::NAN;
        assert_eq!(Frame::new(nan, b), Err(GaussError::NonFinite));
        assert!(matches!(
            Frame::from_slices(&[1.0, 0.0, 0.0], &[0.0, 0.0]),
            Err(GaussError::Dimension { .. })
        ));
        assert!(matches!(
            Frame::new(DMatrix::identity(2, 2), DVector::zeros(3)),
            Err(GaussError::Dimension { .. })
        ));
    }

    #[test]
    fn a_frame_moved_in_place_is_the_frame_built_anew() {
        let mut f = Frame::identity(2);
        let a = rotation(0.7) * 1.5;
        let row_major: Vec<f64> = a.transpose().as_slice().to_vec();
        f.set(&row_major, &[0.3, -0.2]).unwrap();
        let g = Frame::new(a, DVector::from_column_slice(&[0.3, -0.2])).unwrap();
        assert!((f.a() - g.a()).amax() < 1e-15 && (f.a_inv() - g.a_inv()).amax() < 1e-12);
        assert_eq!(f.b(), g.b());
        // Refused moves leave it where it was.
        assert_eq!(
            f.set(&[1.0, 1.0, 1.0, 1.0], &[0.0, 0.0]),
            Err(GaussError::Singular)
        );
        assert_eq!(
            f.set(&[f64::NAN, 0.0, 0.0, 1.0], &[0.0, 0.0]),
            Err(GaussError::NonFinite)
        );
        assert!(f.set(&[1.0], &[0.0, 0.0]).is_err());
        assert_eq!(f.b(), g.b());
        let mut h = Frame::identity(2);
        h.copy_from(&g).unwrap();
        assert_eq!(h, g);
        assert!(h.copy_from(&Frame::identity(3)).is_err());
    }

    #[test]
    fn derivatives_turn_with_the_frame_but_do_not_move() {
        let f = Frame::new(rotation(0.5), DVector::from_column_slice(&[1.0, 2.0])).unwrap();
        let zeta = [3.0, -1.0, 0.5, 0.25];
        let mut local = [0.0; 4];
        f.to_local(&zeta, &mut local).unwrap();
        let back_x = f.a() * DVector::from_column_slice(&local[..2]) + f.b();
        let back_dx = f.a() * DVector::from_column_slice(&local[2..]);
        for (got, want) in back_x.iter().chain(back_dx.iter()).zip(zeta) {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
        assert!(f.to_local(&zeta[..3], &mut local[..3]).is_err());
        assert!(f.to_local(&zeta, &mut local[..2]).is_err());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        /// The product against a dense computation: the mean maximises the
        /// sum of the log-densities (its gradient vanishes), and the
        /// precision is the sum of the precisions.
        #[test]
        fn product_is_the_precision_weighted_mean(
            s1 in spd(3, 0.1), s2 in spd(3, 0.1), s3 in spd(3, 0.1),
            m1 in dvector(3, -2.0..2.0), m2 in dvector(3, -2.0..2.0), m3 in dvector(3, -2.0..2.0),
        ) {
            let gs = [
                Gaussian::new(m1.clone(), s1.clone()).unwrap(),
                Gaussian::new(m2.clone(), s2.clone()).unwrap(),
                Gaussian::new(m3.clone(), s3.clone()).unwrap(),
            ];
            let p = product(&gs).unwrap();
            let inv = |s: &DMatrix<f64>| s.clone().try_inverse().unwrap();
            let lambda = inv(&s1) + inv(&s2) + inv(&s3);
            let dense_cov = inv(&lambda);
            let dense_mean = &dense_cov * (inv(&s1) * &m1 + inv(&s2) * &m2 + inv(&s3) * &m3);
            let scale = 1.0 + dense_cov.amax();
            prop_assert!((p.cov() - &dense_cov).amax() < 1e-9 * scale);
            prop_assert!((p.mean() - &dense_mean).amax() < 1e-9 * (1.0 + dense_mean.amax()));
            let gradient: DVector<f64> = gs
                .iter()
                .map(|g| g.precision() * (g.mean() - p.mean()))
                .fold(DVector::zeros(3), |a, v| a + v);
            prop_assert!(gradient.amax() < 1e-7 * (1.0 + lambda.amax()));
        }

        /// Seen from a frame and mapped back, a Gaussian is unchanged; its
        /// density in the base frame is the local one's over `|det A|`.
        #[test]
        fn to_base_inverts_to_local(
            theta in -3.0f64..3.0, scale in 0.2f64..3.0,
            b in dvector(2, -1.0..1.0), s in spd(4, 0.1), m in dvector(4, -1.0..1.0),
            x in dvector(4, -1.0..1.0),
        ) {
            let f = Frame::new(rotation(theta) * scale, b).unwrap();
            let local = Gaussian::new(m, s).unwrap();
            let base = f.to_base(&local).unwrap();
            let mut back = [0.0; 4];
            f.to_local(base.mean().as_slice(), &mut back).unwrap();
            for (a, b) in back.iter().zip(local.mean().iter()) {
                prop_assert!((a - b).abs() < 1e-9);
            }
            let mut xl = [0.0; 4];
            f.to_local(x.as_slice(), &mut xl).unwrap();
            // Two blocks, each scaled by |det A| = scale^2.
            let jacobian = 2.0 * (scale * scale).ln();
            let lhs = base.log_pdf(x.as_slice()).unwrap();
            let rhs = local.log_pdf(&xl).unwrap() - jacobian;
            prop_assert!((lhs - rhs).abs() < 1e-8 * (1.0 + lhs.abs()));
        }
    }
}
