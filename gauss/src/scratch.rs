//! Small scratch buffers for the hot loops: on the stack up to
//! [`STACK`] values, on the heap beyond, so the common sizes allocate nothing.

/// Largest buffer held on the stack.
pub(crate) const STACK: usize = 16;

/// A zeroed buffer of any length, on the stack when it is short.
pub(crate) struct Scratch {
    stack: [f64; STACK],
    heap: Vec<f64>,
}

impl Scratch {
    pub(crate) fn new() -> Self {
        Scratch {
            stack: [0.0; STACK],
            heap: Vec::new(),
        }
    }

    /// `n` values (zero on first use).
    pub(crate) fn get(&mut self, n: usize) -> &mut [f64] {
        if n <= STACK {
            &mut self.stack[..n]
        } else {
            self.heap.resize(n, 0.0);
            &mut self.heap[..n]
        }
    }
}

/// `z' z` for `L z = x - mean` (the squared Mahalanobis distance when `L`
/// is the Cholesky factor of the covariance), by forward substitution over
/// the first `n` values; `tri` holds `L`'s lower triangle row after row
/// ([`packed_lower_rows`]), so that each inner sum runs over contiguous
/// values. Dimensions up to 8 run a fully unrolled copy of the loop (the
/// same operations in the same order). No allocation for `n <= STACK`.
#[inline]
pub(crate) fn whitened_norm_sq(x: &[f64], mean: &[f64], n: usize, tri: &[f64]) -> f64 {
    fn fixed<const N: usize>(x: &[f64], mean: &[f64], tri: &[f64]) -> f64 {
        whiten(x, mean, N, tri, &mut [0.0; N])
    }
    match n {
        1 => fixed::<1>(x, mean, tri),
        2 => fixed::<2>(x, mean, tri),
        3 => fixed::<3>(x, mean, tri),
        4 => fixed::<4>(x, mean, tri),
        5 => fixed::<5>(x, mean, tri),
        6 => fixed::<6>(x, mean, tri),
        7 => fixed::<7>(x, mean, tri),
        8 => fixed::<8>(x, mean, tri),
        _ if n <= STACK => whiten(x, mean, n, tri, &mut [0.0; STACK][..n]),
        _ => whiten(x, mean, n, tri, &mut vec![0.0; n]),
    }
}

/// [`whitened_norm_sq`] with `z` (`n` values) as the solution's buffer.
#[inline(always)]
fn whiten(x: &[f64], mean: &[f64], n: usize, tri: &[f64], z: &mut [f64]) -> f64 {
    let (x, mean, tri) = (&x[..n], &mean[..n], &tri[..n * (n + 1) / 2]);
    let mut acc = 0.0;
    let mut at = 0;
    for i in 0..n {
        let row = &tri[at..at + i + 1];
        at += i + 1;
        let mut s = x[i] - mean[i];
        for k in 0..i {
            s -= row[k] * z[k];
        }
        let zi = s / row[i];
        z[i] = zi;
        acc += zi * zi;
    }
    acc
}

/// The lower triangle of an `n x n` matrix, `at(i, k)` its entry, packed
/// row after row (row i at `i (i + 1) / 2`), as [`whitened_norm_sq`]
/// reads it.
pub(crate) fn packed_lower_rows(n: usize, at: impl Fn(usize, usize) -> f64) -> Vec<f64> {
    (0..n)
        .flat_map(|i| (0..=i).map(move |k| (i, k)))
        .map(|(i, k)| at(i, k))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_and_long_buffers_have_the_asked_length() {
        let mut s = Scratch::new();
        assert_eq!(s.get(3).len(), 3);
        assert!(s.get(3).iter().all(|&x| x == 0.0));
        assert_eq!(s.get(40).len(), 40);
    }

    #[test]
    fn whitening_by_a_triangular_factor() {
        // L = [[2, 0], [1, 1]]: z = [1, 2] for x - mean = [2, 3].
        let l = [[2.0, 0.0], [1.0, 1.0]];
        let tri = packed_lower_rows(2, |i, k| l[i][k]);
        assert_eq!(tri, [2.0, 1.0, 1.0]);
        let q = whitened_norm_sq(&[3.0, 4.0], &[1.0, 1.0], 2, &tri);
        assert_eq!(q, 5.0);
        // Beyond the stack buffer: L = 2 I, x - mean = 2 (1, .., 1).
        let n = STACK + 3;
        let tri = packed_lower_rows(n, |i, k| if i == k { 2.0 } else { 0.0 });
        let q = whitened_norm_sq(&vec![3.0; n], &vec![1.0; n], n, &tri);
        assert_eq!(q, n as f64);
    }
}
