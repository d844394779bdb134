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
}
