//! The discrete algebraic Riccati equation (DARE) by the structured doubling
//! algorithm.

use crate::system::DoubleIntegrator;
use crate::LqrError;
use nalgebra::{
    allocator::Allocator, DMatrix, DefaultAllocator, DimMin, Matrix1x2, Matrix2, OMatrix, Schur,
};

/// Most doubling steps: step `k` accounts for `2^k` Riccati steps.
pub const MAX_DOUBLINGS: usize = 80;

/// Relative change of the iterate at which the doubling stops.
const CHANGE_TOLERANCE: f64 = 1e-14;

/// Largest accepted relative residual `||res||_F / (||P||_F + ||Q||_F)`.
pub const RESIDUAL_TOLERANCE: f64 = 1e-9;

/// The stabilising solution of `P = A'PA - A'PB (R + B'PB)^-1 B'PA + Q` and
/// its gain.
#[derive(Debug, Clone, PartialEq)]
pub struct DareSolution {
    /// The stabilising solution `P` (`n x n`, symmetric).
    pub p: DMatrix<f64>,
    /// `K = (R + B'PB)^-1 B'PA` (`m x n`), so that `nu = -K xi`.
    pub k: DMatrix<f64>,
    /// Doubling steps used.
    pub iterations: usize,
    /// Relative residual `||res||_F / (||P||_F + ||Q||_F)`.
    pub residual: f64,
    /// Spectral radius of the closed loop `A - BK` (< 1).
    pub spectral_radius: f64,
}

/// Solves the DARE for `(A, B, Q, R)`: `A` `n x n`, `B` `n x m`, `Q`
/// symmetric positive semi-definite, `R` symmetric positive definite
/// (SPEC section 5 gain `K = (R + B'PB)^-1 B'PA`), by structured doubling.
///
/// # Errors
/// [`LqrError::Dimension`], [`LqrError::NonFinite`], [`LqrError::NotDefinite`]
/// for inputs; [`LqrError::NotConverged`], [`LqrError::Residual`],
/// [`LqrError::NotStabilising`] when no stabilising solution is found
/// (e.g. `(A, B)` not stabilisable or `(A, Q)` not detectable).
pub fn solve_dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DareSolution, LqrError> {
    let n = a.nrows();
    let m = b.ncols();
    if n == 0 || m == 0 {
        return Err(LqrError::Empty("A or B"));
    }
    check_shape("A", a, n, n)?;
    check_shape("B", b, n, m)?;
    check_shape("Q", q, n, n)?;
    check_shape("R", r, m, m)?;
    for (what, mat) in [("A", a), ("B", b)] {
        if mat.iter().any(|v| !v.is_finite()) {
            return Err(LqrError::NonFinite { what: what.into() });
        }
    }
    check_psd("Q", q)?;
    let chol_r = symmetric("R", r)?
        .clone()
        .cholesky()
        .ok_or_else(|| not_definite("R", "positive definite"))?;
    // G = B R^-1 B'.
    let g = b * chol_r.solve(&b.transpose());
    let g = (&g + g.transpose()) * 0.5;
    let sol = solve_g(a, &g, q)?;
    let k = gain(a, b, r, &sol.x)?;
    Ok(DareSolution {
        p: sol.x,
        k,
        iterations: sol.iterations,
        residual: sol.residual,
        spectral_radius: sol.radius,
    })
}

/// `K = (R + B'PB)^-1 B'PA` (SPEC section 5).
///
/// # Errors
/// [`LqrError::NotDefinite`] when `R + B'PB` is not positive definite,
/// [`LqrError::Dimension`] for mismatched sizes.
pub fn gain(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Result<DMatrix<f64>, LqrError> {
    let n = a.nrows();
    check_shape("A", a, n, n)?;
    check_shape("B", b, n, b.ncols())?;
    check_shape("P", p, n, n)?;
    check_shape("R", r, b.ncols(), b.ncols())?;
    let bt_p = b.transpose() * p;
    let s = r + &bt_p * b;
    let s = (&s + s.transpose()) * 0.5;
    let chol = s
        .cholesky()
        .ok_or_else(|| not_definite("R + B'PB", "positive definite"))?;
    Ok(chol.solve(&(bt_p * a)))
}

/// The DARE of one axis of the double integrator with `Q = diag(q, 0)`,
/// `R = r` (SPEC section 5 after diagonalising `Q`): `P` and `K = [k_x, k_v]`.
///
/// # Errors
/// [`LqrError::Parameter`] for `q` or `r` not positive and finite, and the
/// solver errors of [`solve_dare`].
pub fn solve_axis(
    sys: &DoubleIntegrator,
    q: f64,
    r: f64,
) -> Result<(Matrix2<f64>, Matrix1x2<f64>), LqrError> {
    for (name, value) in [("q", q), ("r", r)] {
        if !(value > 0.0 && value.is_finite()) {
            return Err(LqrError::Parameter {
                name,
                reason: "must be finite and > 0",
                value,
            });
        }
    }
    let (a, b) = (sys.axis_a(), sys.axis_b());
    let g = b * b.transpose() / r;
    let h = Matrix2::new(q, 0.0, 0.0, 0.0);
    let p = solve_g(&a, &g, &h)?.x;
    let bt_p = b.transpose() * p;
    let s = r + (bt_p * b)[0];
    Ok((p, bt_p * a / s))
}

/// A stabilising solution of the DARE in `G`-form with its diagnostics.
pub(crate) struct GSolution<X> {
    pub x: X,
    pub iterations: usize,
    pub residual: f64,
    pub radius: f64,
}

/// Structured doubling for `X = H + A' X (I + G X)^-1 A` (`G = B R^-1 B'`,
/// `H = Q`): `A_{k+1} = A_k (I + G_k H_k)^-1 A_k`,
/// `G_{k+1} = G_k + A_k (I + G_k H_k)^-1 G_k A_k'`,
/// `H_{k+1} = H_k + A_k' H_k (I + G_k H_k)^-1 A_k`; `H_k -> X`
/// quadratically. Then checks the residual and the closed loop
/// `(I + G X)^-1 A = A - BK`.
pub(crate) fn solve_g<N>(
    a: &OMatrix<f64, N, N>,
    g: &OMatrix<f64, N, N>,
    h: &OMatrix<f64, N, N>,
) -> Result<GSolution<OMatrix<f64, N, N>>, LqrError>
where
    N: DimMin<N, Output = N>,
    DefaultAllocator: Allocator<N, N> + Allocator<N>,
{
    let (nr, nc) = a.shape_generic();
    let id = OMatrix::<f64, N, N>::identity_generic(nr, nc);
    let (mut ak, mut gk, mut hk) = (a.clone(), g.clone(), h.clone());
    let mut change = f64::INFINITY;
    let singular = || LqrError::NonFinite {
        what: "DARE: I + G H".into(),
    };
    for it in 1..=MAX_DOUBLINGS {
        let lu = (&id + &gk * &hk).lu();
        let x1 = lu.solve(&ak).ok_or_else(singular)?;
        let x2 = lu.solve(&gk).ok_or_else(singular)?;
        let a_next = &ak * &x1;
        let g_next = &gk + &ak * x2 * ak.transpose();
        let h_next = &hk + ak.transpose() * &hk * x1;
        let g_next = (&g_next + g_next.transpose()) * 0.5;
        let h_next = (&h_next + h_next.transpose()) * 0.5;
        if h_next.iter().chain(g_next.iter()).any(|v| !v.is_finite()) {
            return Err(LqrError::NonFinite {
                what: format!("DARE iterate after {it} doubling steps"),
            });
        }
        change = (&h_next - &hk).norm() / h_next.norm().max(f64::MIN_POSITIVE);
        (ak, gk, hk) = (a_next, g_next, h_next);
        if change <= CHANGE_TOLERANCE {
            let lu = (&id + g * &hk).lu();
            let closed = lu.solve(a).ok_or_else(singular)?;
            let res = h + a.transpose() * &hk * &closed - &hk;
            let residual = res.norm() / (hk.norm() + h.norm()).max(f64::MIN_POSITIVE);
            if residual.is_nan() || residual > RESIDUAL_TOLERANCE {
                return Err(LqrError::Residual {
                    residual,
                    tolerance: RESIDUAL_TOLERANCE,
                });
            }
            let radius = if closed.nrows() == 2 {
                radius_2x2(
                    closed[(0, 0)],
                    closed[(0, 1)],
                    closed[(1, 0)],
                    closed[(1, 1)],
                )
            } else {
                spectral_radius(&to_dynamic(&closed))?
            };
            if radius.is_nan() || radius >= 1.0 {
                return Err(LqrError::NotStabilising { radius });
            }
            return Ok(GSolution {
                x: hk,
                iterations: it,
                residual,
                radius,
            });
        }
    }
    Err(LqrError::NotConverged {
        iterations: MAX_DOUBLINGS,
        change,
    })
}

/// Largest modulus of the eigenvalues of a square matrix (real Schur form).
///
/// # Errors
/// [`LqrError::Dimension`] for a non-square matrix, [`LqrError::NonFinite`]
/// when the Schur iteration fails.
pub fn spectral_radius(m: &DMatrix<f64>) -> Result<f64, LqrError> {
    check_shape("matrix", m, m.nrows(), m.nrows())?;
    // Repeated eigenvalues (identical axes give them) can keep the Francis
    // iteration from reaching machine precision: relax the tolerance step by
    // step rather than fail; 1e-10 still decides stability far from 1.
    let schur = [f64::EPSILON, 1e-13, 1e-10]
        .iter()
        .find_map(|&eps| Schur::try_new(m.clone(), eps, 10_000))
        .ok_or_else(|| LqrError::NonFinite {
            what: "spectral radius: Schur iteration".into(),
        })?;
    Ok(schur
        .complex_eigenvalues()
        .iter()
        .fold(0.0f64, |acc, z| acc.max(z.norm())))
}

/// Spectral radius of `[[a, b], [c, d]]` from its characteristic polynomial.
fn radius_2x2(a: f64, b: f64, c: f64, d: f64) -> f64 {
    let half_tr = 0.5 * (a + d);
    let det = a * d - b * c;
    let disc = half_tr * half_tr - det;
    if disc >= 0.0 {
        half_tr.abs() + disc.sqrt()
    } else {
        det.sqrt()
    }
}

fn to_dynamic<N>(m: &OMatrix<f64, N, N>) -> DMatrix<f64>
where
    N: DimMin<N, Output = N>,
    DefaultAllocator: Allocator<N, N>,
{
    DMatrix::from_iterator(m.nrows(), m.ncols(), m.iter().copied())
}

fn check_shape(
    what: &'static str,
    m: &DMatrix<f64>,
    rows: usize,
    cols: usize,
) -> Result<(), LqrError> {
    if m.nrows() == rows && m.ncols() == cols {
        Ok(())
    } else {
        Err(LqrError::Dimension {
            what,
            expected: rows * cols,
            found: m.nrows() * m.ncols(),
        })
    }
}

fn not_definite(what: &str, kind: &'static str) -> LqrError {
    LqrError::NotDefinite {
        what: what.into(),
        kind,
    }
}

/// `m` if finite and symmetric to 1e-9 relative to its largest entry.
pub(crate) fn symmetric<'m>(what: &str, m: &'m DMatrix<f64>) -> Result<&'m DMatrix<f64>, LqrError> {
    if m.iter().any(|v| !v.is_finite()) {
        return Err(LqrError::NonFinite { what: what.into() });
    }
    if !is_symmetric(m.nrows(), m.as_slice()) {
        return Err(not_definite(what, "symmetric"));
    }
    Ok(m)
}

/// A square `n x n` matrix (row- or column-major) symmetric to 1e-9
/// relative to its largest entry.
pub(crate) fn is_symmetric(n: usize, m: &[f64]) -> bool {
    let scale = m.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    (0..n).all(|i| (0..i).all(|j| (m[i * n + j] - m[j * n + i]).abs() <= 1e-9 * scale))
}

fn check_psd(what: &str, m: &DMatrix<f64>) -> Result<(), LqrError> {
    let m = symmetric(what, m)?;
    let eig = m.clone().symmetric_eigenvalues();
    if eig.iter().any(|&l| l < -1e-12 * m.amax()) {
        return Err(not_definite(what, "positive semi-definite"));
    }
    Ok(())
}
