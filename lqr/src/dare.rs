//! The discrete algebraic Riccati equation (DARE) by the structured doubling
//! algorithm.

use crate::system::DoubleIntegrator;
use crate::LqrError;
use nalgebra::{
    allocator::Allocator, Complex, DMatrix, DefaultAllocator, DimMin, Matrix1x2, Matrix2, OMatrix,
    Schur,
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
    /// Doubling steps used (0 when the double integrator was solved axis
    /// by axis).
    pub iterations: usize,
    /// Relative residual `||res||_F / (||P||_F + ||Q||_F)`.
    pub residual: f64,
    /// Spectral radius of the closed loop `A - BK` (< 1).
    pub spectral_radius: f64,
}

/// Solves the DARE for `(A, B, Q, R)`: `A` `n x n`, `B` `n x m`, `Q`
/// symmetric positive semi-definite, `R` symmetric positive definite
/// (conventions section 5 gain `K = (R + B'PB)^-1 B'PA`), by structured doubling;
/// the tracker's problem (double integrator, `Q` on the positions only,
/// `R = r I`) axis by axis in the eigenbasis of `Q`.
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
    if let Some(sol) = double_integrator(a, b, q, r) {
        return Ok(sol);
    }
    solve_doubling(a, b, q, r)
}

/// [`solve_dare`] by structured doubling on the whole system (inputs'
/// shapes and finiteness checked by the caller).
fn solve_doubling(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DareSolution, LqrError> {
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

/// [`solve_dare`] for the double integrator of conventions section 5 with
/// `Q = [[W, 0], [0, 0]]`, `W` symmetric positive definite, and `R = r I`
/// (the tracker's problem, eq. 21-22): in the eigenbasis `W = U diag(w) U'`
/// the DARE splits into `D` axis DAREs ([`solve_axis`]), and
/// `P = (I_2 (x) U) diag(P_i) (I_2 (x) U)'`, `K` likewise. The residual is
/// the axes' (an orthogonal change of basis keeps Frobenius norms) and the
/// closed loop's spectrum is the union of theirs. `None` when the problem
/// does not have this form, or an axis fails: the general doubling decides.
fn double_integrator(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Option<DareSolution> {
    let (n, d) = (a.nrows(), b.ncols());
    if n != 2 * d || d > 3 {
        return None;
    }
    let rr = r[(0, 0)];
    let r_is_scalar = (0..d).all(|i| (0..d).all(|j| r[(i, j)] == if i == j { rr } else { 0.0 }));
    let sys = DoubleIntegrator::new(d, b[(d, 0)]).ok()?;
    if !r_is_scalar || &sys.a() != a || &sys.b() != b {
        return None;
    }
    let w_only = (0..n).all(|i| (0..n).all(|j| (i < d && j < d) || q[(i, j)] == 0.0));
    let w = q.view((0, 0), (d, d)).transpose();
    if !w_only || w.iter().any(|v| !v.is_finite()) || !is_symmetric(d, w.as_slice()) {
        return None;
    }
    let (mut u, mut values) = ([0.0; 9], [0.0; 3]);
    crate::reference::eigen_into(d, w.as_slice(), &mut u[..d * d], &mut values[..d]);
    let mut axes = [(Matrix2::zeros(), Matrix1x2::zeros()); 3];
    let (mut res2, mut p2, mut q2, mut radius) = (0.0, 0.0, 0.0, 0.0f64);
    let (a1, b1) = (sys.axis_a(), sys.axis_b());
    for (axis, &wi) in axes.iter_mut().zip(&values[..d]) {
        // Positive definite W only (else: the general path's checks).
        *axis = solve_axis(&sys, wi, rr).ok()?;
        let (pa, ka) = *axis;
        let s = rr + (b1.transpose() * pa * b1)[0];
        let bpa = b1.transpose() * pa * a1;
        let res = a1.transpose() * pa * a1 - pa - bpa.transpose() * bpa / s
            + Matrix2::new(wi, 0.0, 0.0, 0.0);
        res2 += res.norm_squared();
        p2 += pa.norm_squared();
        q2 += wi * wi;
        let c = a1 - b1 * ka;
        radius = radius.max(radius_2x2(c[(0, 0)], c[(0, 1)], c[(1, 0)], c[(1, 1)]));
    }
    let residual = res2.sqrt() / (p2.sqrt() + q2.sqrt()).max(f64::MIN_POSITIVE);
    if !(residual <= RESIDUAL_TOLERANCE && radius < 1.0) {
        return None;
    }
    // U diag(x_i) U' entry (row, col); U column-major (axis i = column i).
    let rotate = |row: usize, col: usize, x: &dyn Fn(usize) -> f64| {
        (0..d).fold(0.0, |acc, i| acc + u[i * d + row] * x(i) * u[i * d + col])
    };
    let p = DMatrix::from_fn(n, n, |row, col| {
        let (bi, bj) = (row / d, col / d);
        rotate(row % d, col % d, &|i| axes[i].0[(bi, bj)])
    });
    let k = DMatrix::from_fn(d, n, |row, col| {
        rotate(row, col % d, &|i| axes[i].1[col / d])
    });
    Some(DareSolution {
        p,
        k,
        iterations: 0,
        residual,
        spectral_radius: radius,
    })
}

/// `K = (R + B'PB)^-1 B'PA` (conventions section 5).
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
/// `R = r` (conventions section 5 after diagonalising `Q`): `P` and `K = [k_x, k_v]`.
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
    let p = match solve_g(&a, &g, &h) {
        Ok(sol) => sol.x,
        // Doubling fails only when the closed loop is within rounding of the
        // unit circle (r tiny or huge against q dt^4): the closed form holds.
        Err(_) => return axis_closed_form(sys.dt(), q, r),
    };
    let bt_p = b.transpose() * p;
    let s = r + (bt_p * b)[0];
    Ok((p, bt_p * a / s))
}

/// The axis DARE in closed form, for every `rho = q dt^4 / r` in the
/// floating-point range. With `y = [x, dt v]`, `w = dt^2 nu` the axis is
/// `A = [[1, 1], [0, 1]]`, `b = [1/2, 1]`, `Q = diag(rho, 0)`, `R = 1`; the
/// closed-loop poles `z = 1 - e` are the stable roots of the return
/// difference `(z-1)^2 (1/z-1)^2 + rho (z+1)(1/z+1)/4 = 0`, i.e. of
/// `e^2 - delta e + delta = 0` with `delta^2 - (rho/4) delta + rho = 0`,
/// written so that nothing cancels or overflows. Then `k1 = e1 e2`,
/// `k2 = e1 + e2 - k1/2`, and `P` follows from the DARE's entries.
///
/// # Errors
/// [`LqrError::OutOfRange`] when `rho` or `P` is not a normal `f64`.
fn axis_closed_form(dt: f64, q: f64, r: f64) -> Result<(Matrix2<f64>, Matrix1x2<f64>), LqrError> {
    let dt2 = dt * dt;
    let mut rho = q / r * dt2 * dt2;
    let ln_rho = q.ln() - r.ln() + 4.0 * dt.ln();
    if !rho.is_normal() {
        rho = ln_rho.exp();
    }
    if !rho.is_normal() || !(-460.0..690.0).contains(&ln_rho) {
        return axis_asymptotic(dt, q, r, ln_rho);
    }
    let c = |re: f64, im: f64| Complex::new(re, im);
    // delta_a, delta_b and gamma = delta/4 - 1 for each, without cancellation.
    let (roots, gammas) = if rho <= 64.0 {
        let im = rho.sqrt() * (1.0 - rho / 64.0).sqrt();
        let (da, db) = (c(rho / 8.0, im), c(rho / 8.0, -im));
        ([da, db], [da / 4.0 - 1.0, db / 4.0 - 1.0])
    } else {
        let da = rho / 8.0 + rho.sqrt() * (rho / 64.0 - 1.0).sqrt();
        let gb = 4.0 / ((0.5 + (0.25 - 16.0 / rho).sqrt()) * da);
        (
            [c(da, 0.0), c(rho / da, 0.0)],
            [c(da / 4.0 - 1.0, 0.0), c(gb, 0.0)],
        )
    };
    let mut e = [c(0.0, 0.0); 2];
    for (k, (delta, gamma)) in roots.iter().zip(gammas.iter()).enumerate() {
        let (half, root) = (delta / 2.0, delta.sqrt() * gamma.sqrt());
        let big = if (half + root).norm() >= (half - root).norm() {
            half + root
        } else {
            half - root
        };
        // delta / big without |big|^2, which overflows for a huge rho.
        let n = big.norm();
        let small = (delta / n) * (big / n).conj();
        // |1 - e| < 1 iff 2 Re(e) > |e|^2: compare that margin, not |z| ~ 1.
        let margin = |x: Complex<f64>| 2.0 * x.re - x.norm_sqr();
        e[k] = if margin(big) > margin(small) {
            big
        } else {
            small
        };
    }
    let k1 = (e[0] * e[1]).re;
    let k2 = (e[0] + e[1]).re - 0.5 * k1;
    // 1 + b'Pb = rho / k1^2 from the (1,1) entry; p, s, t from the others.
    let cc = rho / (k1 * k1);
    let p = cc * k1 * k2;
    let s = 0.5 * cc * k2 * (k2 - k1);
    let t = cc * k2 - 0.5 * p - 1.5 * s;
    let scale = r / dt2 / dt2;
    let pm = Matrix2::new(scale * p, scale * s * dt, scale * s * dt, scale * t * dt2);
    let km = Matrix1x2::new(k1 / dt2, k2 / dt);
    finite_or_range(pm, km, dt, q, r)
}

/// The axis DARE for `rho = q dt^4 / r` below `1e-200` or beyond the `f64`
/// range, to leading order (exact in `f64`: the next terms are `rho^(1/4)`
/// or `rho^(-1/2)` smaller). Small `rho`: `k1 = rho^(1/2)`,
/// `k2 = sqrt(2) rho^(1/4)`, `1 + b'Pb = 1`, so `p = k1 k2`, `s = k1`,
/// `t = k2`; huge `rho`: poles at 0 and -1, `k1 = k2 = 2`, `P = diag(q, 0)`.
/// Computed through logarithms so that only a result out of range fails.
fn axis_asymptotic(
    dt: f64,
    q: f64,
    r: f64,
    ln_rho: f64,
) -> Result<(Matrix2<f64>, Matrix1x2<f64>), LqrError> {
    let (ln_r, ln_dt) = (r.ln(), dt.ln());
    let (pm, km) = if ln_rho < 0.0 {
        let (l1, l2) = (0.5 * ln_rho, 0.25 * ln_rho + std::f64::consts::LN_2 / 2.0);
        let p12 = (ln_r - 3.0 * ln_dt + l1).exp();
        let pm = Matrix2::new(
            (ln_r - 4.0 * ln_dt + l1 + l2).exp(),
            p12,
            p12,
            (ln_r - 2.0 * ln_dt + l2).exp(),
        );
        let km = Matrix1x2::new((l1 - 2.0 * ln_dt).exp(), (l2 - ln_dt).exp());
        (pm, km)
    } else {
        let km = Matrix1x2::new(2.0 / (dt * dt), 2.0 / dt);
        (Matrix2::new(q, 0.0, 0.0, 0.0), km)
    };
    finite_or_range(pm, km, dt, q, r)
}

/// `(P, K)` if every entry is finite and the gains positive, else the
/// numbers that made them leave the floating-point range.
fn finite_or_range(
    pm: Matrix2<f64>,
    km: Matrix1x2<f64>,
    dt: f64,
    q: f64,
    r: f64,
) -> Result<(Matrix2<f64>, Matrix1x2<f64>), LqrError> {
    if pm.iter().chain(km.iter()).all(|v| v.is_finite()) && km.iter().all(|&v| v > 0.0) {
        return Ok((pm, km));
    }
    Err(LqrError::OutOfRange(format!(
        "DARE: q = {q:e}, r = {r:e}, dt = {dt:e} make P or K leave the floating-point range"
    )))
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Relative residual of the axis DARE `P = A'PA - A'Pb (r + b'Pb)^-1 b'PA + Q`.
    fn axis_residual(sys: &DoubleIntegrator, q: f64, r: f64, p: &Matrix2<f64>) -> f64 {
        let (a, b) = (sys.axis_a(), sys.axis_b());
        let s = r + (b.transpose() * p * b)[0];
        let bpa = b.transpose() * p * a / s.sqrt();
        let qm = Matrix2::new(q, 0.0, 0.0, 0.0);
        let res = a.transpose() * p * a - p - bpa.transpose() * bpa + qm;
        res.norm() / (p.norm() + q)
    }

    #[test]
    fn axis_by_axis_matches_doubling_on_the_whole_system() {
        let covs: [&[f64]; 3] = [
            &[2e-4, 5e-5, 0.0, 5e-5, 3e-4, 2e-5, 0.0, 2e-5, 1e-4],
            &[1e-2, 2e-3, 2e-3, 5e-3],
            &[3e-3],
        ];
        for cov in covs {
            let d = (cov.len() as f64).sqrt() as usize;
            let w = DMatrix::from_row_slice(d, d, cov).try_inverse().unwrap();
            let mut q = DMatrix::zeros(2 * d, 2 * d);
            q.view_mut((0, 0), (d, d))
                .copy_from(&((&w + w.transpose()) * 0.5));
            for dt in [0.002, 0.01, 0.04] {
                for r in [1e-6, 1e-2, 1.0] {
                    let sys = DoubleIntegrator::new(d, dt).unwrap();
                    let (a, b) = (sys.a(), sys.b());
                    let rm = DMatrix::identity(d, d) * r;
                    let fast = solve_dare(&a, &b, &q, &rm).unwrap();
                    let full = solve_doubling(&a, &b, &q, &rm).unwrap();
                    assert_eq!(fast.iterations, 0);
                    assert!((&fast.p - &full.p).norm() < 1e-8 * full.p.norm());
                    assert!((&fast.k - &full.k).norm() < 1e-8 * full.k.norm());
                    assert!((fast.spectral_radius - full.spectral_radius).abs() < 1e-9);
                    assert!(fast.residual <= RESIDUAL_TOLERANCE);
                }
            }
        }
    }

    #[test]
    fn closed_form_matches_doubling_in_the_normal_range() {
        for dt in [0.002, 0.04, 1.0] {
            for r in [1e-6, 1e-2, 1.0, 1e3] {
                for q in [1.0, 1e2, 1e4] {
                    let sys = DoubleIntegrator::new(1, dt).unwrap();
                    let (a, b) = (sys.axis_a(), sys.axis_b());
                    let g = b * b.transpose() / r;
                    let p = solve_g(&a, &g, &Matrix2::new(q, 0.0, 0.0, 0.0)).unwrap().x;
                    let (pc, kc) = axis_closed_form(dt, q, r).unwrap();
                    assert!((pc - p).norm() < 1e-8 * p.norm(), "dt {dt} r {r} q {q}");
                    let (_, k) = solve_axis(&sys, q, r).unwrap();
                    assert!((kc - k).norm() < 1e-8 * k.norm(), "dt {dt} r {r} q {q}");
                }
            }
        }
    }

    #[test]
    fn every_positive_r_has_a_stabilising_gain() {
        let sys = DoubleIntegrator::new(1, 0.04).unwrap();
        for r in [1e-300f64, 1e-100, 1e-16, 1e-12, 1e20, 1e100, 1e250] {
            // q = 1e301 as well: a covariance scaled by 1e-300.
            let (p, k) = solve_axis(&sys, 1e301, r.max(1.0)).unwrap();
            assert!(
                p.iter().chain(k.iter()).all(|v| v.is_finite()),
                "r {r:e}: {k}"
            );
            let (p, k) = solve_axis(&sys, 100.0, r).unwrap();
            assert!(k.iter().all(|v| v.is_finite() && *v > 0.0), "r {r:e}: {k}");
            let res = axis_residual(&sys, 100.0, r, &p);
            assert!(res < 1e-9, "r {r:e}: residual {res:e}, P {p}");
            // Closed loop A - bK: trace and determinant of a stable 2x2.
            let (kx, kv, dt) = (k[0], k[1], 0.04);
            let tr = 2.0 - 0.5 * dt * dt * kx - dt * kv;
            let det = 1.0 - dt * kv + 0.5 * dt * dt * kx;
            assert!(
                det <= 1.0 && tr.abs() <= 1.0 + det,
                "r {r:e}: tr {tr} det {det}"
            );
        }
        // Small r: the cheap-control limit, one pole tending to -1.
        let (_, k) = solve_axis(&sys, 1.0, 1e-16).unwrap();
        assert!((k[0] * 0.04 * 0.04 - 2.0).abs() < 1e-3, "{k}");
        // Huge r: k1 = sqrt(q / r) asymptotically.
        let (_, k) = solve_axis(&sys, 1.0, 1e100).unwrap();
        assert!((k[0] / 1e-50 - 1.0).abs() < 1e-6, "{k}");
    }

    #[test]
    fn out_of_range_is_said() {
        let sys = DoubleIntegrator::new(1, 1e-3).unwrap();
        // rho = 1e-612: the asymptotic gain k1 = sqrt(q / r), still finite.
        let (_, k) = solve_axis(&sys, 1e-300, 1e300).unwrap();
        assert!((k[0] / 1e-300 - 1.0).abs() < 1e-12, "{k}");
        // P22 = sqrt(2) r^(3/4) q^(1/4) / dt overflows.
        let tiny = DoubleIntegrator::new(1, 1e-100).unwrap();
        let e = solve_axis(&tiny, 1.0, 1e308).unwrap_err();
        assert!(
            e.to_string().contains("leave the floating-point range"),
            "{e}"
        );
        let e = DoubleIntegrator::new(1, 1e300).unwrap_err();
        assert_eq!(e.to_string(), "dt = 1e300 makes B = [dt^2/2, dt] overflow");
    }
}
