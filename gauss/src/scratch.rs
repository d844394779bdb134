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
/// the first `n` values; `l(i, k)` reads the lower triangle of `L`. No
/// allocation for `n <= STACK`.
pub(crate) fn whitened_norm_sq(
    x: &[f64],
    mean: &[f64],
    n: usize,
    l: impl Fn(usize, usize) -> f64,
) -> f64 {
    let mut scratch = Scratch::new();
    let z = scratch.get(n);
    let mut acc = 0.0;
    for i in 0..n {
        let mut s = x[i] - mean[i];
        for (k, zk) in z.iter().enumerate().take(i) {
            s -= l(i, k) * zk;
        }
        let zi = s / l(i, i);
        z[i] = zi;
        acc += zi * zi;
    }
    acc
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
        let q = whitened_norm_sq(&[3.0, 4.0], &[1.0, 1.0], 2, |i, k| l[i][k]);
        assert_eq!(q, 5.0);
    }
}
