//! Small dense linear algebra on row-major slices, in place: what an
//! online step needs of a Cholesky factor, an inverse and a QR without
//! allocating (sizes of a few tens at most; nalgebra's own types allocate
//! for dynamic sizes).
use crate::GaussError;

/// `a` (`n x n`, symmetric positive definite, its lower triangle read)
/// becomes its lower Cholesky factor `L` (`a = L L'`), the upper triangle
/// zeroed.
///
/// # Errors
/// [`GaussError::NotPositiveDefinite`] for a pivot that is not positive
/// and finite (`a` is then unspecified).
pub fn cholesky_in_place(a: &mut [f64], n: usize) -> Result<(), GaussError> {
    check(a.len(), n * n)?;
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if !(d > 0.0 && d.is_finite()) {
            return Err(GaussError::NotPositiveDefinite);
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
        for c in j + 1..n {
            a[j * n + c] = 0.0;
        }
    }
    Ok(())
}

/// `b` (`n x cols`, row-major) becomes `L^-1 b` for the lower triangular
/// `l` (`n x n`) by forward substitution.
///
/// # Errors
/// [`GaussError::Dimension`] for sizes that do not agree.
pub fn solve_lower_in_place(
    l: &[f64],
    n: usize,
    b: &mut [f64],
    cols: usize,
) -> Result<(), GaussError> {
    check(l.len(), n * n)?;
    check(b.len(), n * cols)?;
    for c in 0..cols {
        for i in 0..n {
            let mut s = b[i * cols + c];
            for k in 0..i {
                s -= l[i * n + k] * b[k * cols + c];
            }
            b[i * cols + c] = s / l[i * n + i];
        }
    }
    Ok(())
}

/// `a` (`n x n`, symmetric positive definite) becomes its inverse, by its
/// Cholesky factor; `work` holds `n * n` values.
///
/// # Errors
/// As [`cholesky_in_place`]; [`GaussError::Dimension`] for sizes that do
/// not agree.
pub fn spd_inverse_in_place(a: &mut [f64], n: usize, work: &mut [f64]) -> Result<(), GaussError> {
    check(work.len(), n * n)?;
    cholesky_in_place(a, n)?;
    // work = L^-1.
    work.fill(0.0);
    for i in 0..n {
        work[i * n + i] = 1.0;
    }
    solve_lower_in_place(a, n, work, n)?;
    // a = L^-T L^-1, symmetric by construction.
    for i in 0..n {
        for j in 0..=i {
            let s: f64 = (i..n).map(|k| work[k * n + i] * work[k * n + j]).sum();
            a[i * n + j] = s;
            a[j * n + i] = s;
        }
    }
    Ok(())
}

/// `a` (`n x n`, row-major) becomes its inverse, by Gauss-Jordan
/// elimination with partial pivoting; `work` holds `n * n` values.
///
/// # Errors
/// [`GaussError::Singular`] for a pivot that is 0 or not finite (`a` is
/// then unspecified); [`GaussError::Dimension`] for sizes that do not agree.
pub fn invert_in_place(a: &mut [f64], n: usize, work: &mut [f64]) -> Result<(), GaussError> {
    check(a.len(), n * n)?;
    check(work.len(), n * n)?;
    work.fill(0.0);
    for i in 0..n {
        work[i * n + i] = 1.0;
    }
    for c in 0..n {
        let p = (c..n)
            .max_by(|&x, &y| a[x * n + c].abs().total_cmp(&a[y * n + c].abs()))
            .unwrap_or(c);
        let pivot = a[p * n + c];
        if pivot == 0.0 || !pivot.is_finite() {
            return Err(GaussError::Singular);
        }
        for k in 0..n {
            a.swap(c * n + k, p * n + k);
            work.swap(c * n + k, p * n + k);
        }
        for k in 0..n {
            a[c * n + k] /= pivot;
            work[c * n + k] /= pivot;
        }
        for r in (0..n).filter(|&r| r != c) {
            let f = a[r * n + c];
            if f != 0.0 {
                for k in 0..n {
                    a[r * n + k] -= f * a[c * n + k];
                    work[r * n + k] -= f * work[c * n + k];
                }
            }
        }
    }
    a.copy_from_slice(work);
    Ok(())
}

/// The QR factorisation of `a` (`n x n`, row-major) by Householder
/// reflections: `a` becomes `R` (upper triangular, non-negative diagonal,
/// zeros below) and `b` (`n` values) becomes `Q' b`.
///
/// # Errors
/// [`GaussError::Dimension`] for sizes that do not agree.
pub fn qr_in_place(a: &mut [f64], n: usize, b: &mut [f64]) -> Result<(), GaussError> {
    check(a.len(), n * n)?;
    check(b.len(), n)?;
    for c in 0..n {
        let norm = (c..n)
            .map(|r| a[r * n + c] * a[r * n + c])
            .sum::<f64>()
            .sqrt();
        if norm == 0.0 {
            continue;
        }
        // v = x + sign(x_0) |x| e_0, H = I - 2 v v' / v'v, H x = -sign(x_0) |x| e_0.
        let alpha = if a[c * n + c] >= 0.0 { -norm } else { norm };
        let v0 = a[c * n + c] - alpha;
        let vv = v0 * v0 + (c + 1..n).map(|r| a[r * n + c] * a[r * n + c]).sum::<f64>();
        let v = |a: &[f64], r: usize| if r == c { v0 } else { a[r * n + c] };
        for k in c + 1..n {
            let s = (c..n).map(|r| v(a, r) * a[r * n + k]).sum::<f64>() * 2.0 / vv;
            for r in c..n {
                a[r * n + k] -= s * v(a, r);
            }
        }
        let s = (c..n).map(|r| v(a, r) * b[r]).sum::<f64>() * 2.0 / vv;
        for (r, x) in b.iter_mut().enumerate().skip(c) {
            *x -= s * v(a, r);
        }
        a[c * n + c] = alpha;
        for r in c + 1..n {
            a[r * n + c] = 0.0;
        }
    }
    // Rows of R with a negative diagonal, and their right-hand sides,
    // turned (Q's columns turned with them).
    for r in 0..n {
        if a[r * n + r] < 0.0 {
            for k in r..n {
                a[r * n + k] = -a[r * n + k];
            }
            b[r] = -b[r];
        }
    }
    Ok(())
}

fn check(found: usize, expected: usize) -> Result<(), GaussError> {
    if found == expected {
        Ok(())
    } else {
        Err(GaussError::Dimension { expected, found })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::proptest::spd;
    use nalgebra::DMatrix;
    use proptest::prelude::*;

    fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
        m.transpose().as_slice().to_vec()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn in_place_routines_match_nalgebra(s in spd(5, 0.2), g in proptest::collection::vec(-2.0f64..2.0, 25), b in proptest::collection::vec(-1.0f64..1.0, 5)) {
            let n = 5;
            let close = |a: &[f64], b: &[f64], tol: f64| a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol * (1.0 + x.abs().max(y.abs())));
            let mut l = row_major(&s);
            cholesky_in_place(&mut l, n).unwrap();
            let want = row_major(&nalgebra::Cholesky::new(s.clone()).unwrap().l());
            prop_assert!(close(&l, &want, 1e-12));
            let mut inv = row_major(&s);
            let mut work = vec![0.0; n * n];
            spd_inverse_in_place(&mut inv, n, &mut work).unwrap();
            prop_assert!(close(&inv, &row_major(&s.clone().try_inverse().unwrap()), 1e-9));
            // A general matrix, made well conditioned.
            let m = DMatrix::from_row_slice(n, n, &g) + DMatrix::identity(n, n) * 6.0;
            let mut gi = row_major(&m);
            invert_in_place(&mut gi, n, &mut work).unwrap();
            prop_assert!(close(&gi, &row_major(&m.clone().try_inverse().unwrap()), 1e-10));
            // QR: R'R = A'A and R' (Q'b) = A'b.
            let (mut r, mut qb) = (row_major(&m), b.clone());
            qr_in_place(&mut r, n, &mut qb).unwrap();
            let rm = DMatrix::from_row_slice(n, n, &r);
            prop_assert!((0..n).all(|i| rm[(i, i)] >= 0.0 && (0..i).all(|j| rm[(i, j)] == 0.0)));
            prop_assert!(close(&row_major(&(rm.transpose() * &rm)), &row_major(&(m.transpose() * &m)), 1e-10));
            let bv = nalgebra::DVector::from_column_slice(&b);
            let lhs = rm.transpose() * nalgebra::DVector::from_column_slice(&qb);
            prop_assert!(close(lhs.as_slice(), (m.transpose() * bv).as_slice(), 1e-10));
        }
    }

    #[test]
    fn failures_are_named() {
        let mut a = vec![1.0, 2.0, 2.0, 1.0];
        assert_eq!(
            cholesky_in_place(&mut a, 2),
            Err(GaussError::NotPositiveDefinite)
        );
        let mut s = vec![1.0, 2.0, 2.0, 4.0];
        let mut work = vec![0.0; 4];
        assert_eq!(
            invert_in_place(&mut s, 2, &mut work),
            Err(GaussError::Singular)
        );
        assert!(matches!(
            qr_in_place(&mut [0.0; 3], 2, &mut [0.0; 2]),
            Err(GaussError::Dimension { .. })
        ));
    }
}
