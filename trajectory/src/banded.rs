//! Banded least squares without normal equations (footnote 5): the upper
//! band factor `R` of a tall block-banded matrix `M` (so `M'M = R'R`) and
//! `Q'b` by a sliding-window Householder QR, then back substitution and
//! Takahashi selected inversion of `M'M`; `O(n w^2)` time, `O(n w)` memory
//! (`w`: half-bandwidth of `R`).

/// The symmetric positive definite band matrix `A = M'M = R'R`, held by `R`
/// in upper band storage: row `i` holds columns `i ..= i + w` (entries right
/// of column `n - 1` are padding). After [`Self::invert_backward`] the same
/// storage holds the band of `A^-1`.
///
/// `R` is built by [`Self::add_rows`] from the rows of `M` in order of their
/// first column; the `w + 1` rows of `R` not yet final (the window) are
/// reduced in place, and so are their entries of `Q'b`.
#[derive(Debug, Clone, Default)]
pub(crate) struct BandSpd {
    n: usize,
    w: usize,
    data: Vec<f64>,
    /// The incoming rows of `M`, then their entry of `b`: up to `w + 1` rows
    /// of `w + 2`, row-major, over the window's columns.
    new: Vec<f64>,
    /// `2 (w + 1)` values of workspace.
    scratch: Vec<f64>,
    /// First column of the window: rows of `R` above it are final.
    base: usize,
    /// One past the last column any row so far reaches.
    end: usize,
    /// Rows of `R` zeroed since [`Self::reset`] (those below may hold an
    /// earlier problem's numbers).
    zeroed: usize,
    /// Full interior blocks still being reduced ([`Pipeline`]).
    pipe: Pipeline,
    /// Every block through the code for any shape (tests compare the
    /// fixed-size code with it, bit for bit; read only in tests).
    generic_only: bool,
    /// No AVX2 code even where the CPU has it (tests, likewise).
    portable_only: bool,
}

/// The full interior blocks of [`BandSpd::add_rows`] whose reduction is
/// not finished: software pipelining of consecutive blocks.
///
/// A block at column `c` reflects its column `j` against row `c + j` of `R`
/// (and entry `c + j` of `Q'b`), and touches no other row of `R`. With
/// blocks `stride` columns apart, row `c + j` is the previous block's row
/// `j + stride`: column `j` of a block needs only column `j + stride` of the
/// block before it (and its own column `j - 1`). So each new block runs its
/// next `stride` columns while the pending blocks run theirs, interleaved
/// column by column, oldest first: independent reflections that the CPU
/// overlaps, where one block alone is a chain of dependent divisions and
/// square roots. Every entry sees the same operations in the same order as
/// block after block (the same bits).
#[derive(Debug, Clone, Default)]
struct Pipeline {
    /// Columns between consecutive blocks (0: no pipelining).
    stride: usize,
    /// Blocks in flight at most, `ceil((w + 1) / stride)`.
    depth: usize,
    /// Per slot: a block's `(w + 1)^2` entries, row-major, then its `w + 1`
    /// entries of the right-hand side.
    slots: Vec<f64>,
    /// The newest block's slot (`0 .. depth`; the one before it is the
    /// slot before, cyclically).
    newest: usize,
    /// Blocks pending (the newest and those before it).
    pending: usize,
    /// First column of the newest block.
    col: usize,
}

impl Pipeline {
    /// The slot of the block `age` blocks older than the newest
    /// (`age < depth`).
    fn slot(&self, age: usize) -> usize {
        if age <= self.newest {
            self.newest - age
        } else {
            self.newest + self.depth - age
        }
    }

    /// Slot values for half-bandwidth `w` and `stride`: `depth` slots.
    fn len(w: usize, stride: usize) -> Option<usize> {
        let st = w.checked_add(1)?;
        st.div_ceil(stride.max(1))
            .checked_mul(st.checked_mul(st + 1)?)
    }
}

/// Equal when the matrices held are (the workspace is not compared).
impl PartialEq for BandSpd {
    fn eq(&self, other: &Self) -> bool {
        (self.n, self.w) == (other.n, other.w) && self.data == other.data
    }
}

/// A zero (or non-finite) diagonal entry of `R` at `row`: `M` is not of
/// numerically full column rank, i.e. `M'M` is not positive definite.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct NotPositiveDefinite {
    /// The row of `R` whose diagonal failed.
    pub row: usize,
}

impl BandSpd {
    /// Whether the AVX2 builds of [`Self::add_rows`] and
    /// [`Self::invert_backward`] ([`gauss::with_avx2`]) are bypassed: only
    /// ever in tests.
    fn portable_only(&self) -> bool {
        cfg!(test) && self.portable_only
    }

    /// Whether the fixed-size code for the interior blocks is bypassed:
    /// only ever in tests (`cfg!(test)` folds the check away elsewhere, where
    /// a run-time check costs the coupled retrieval 40 %).
    fn generic_only(&self) -> bool {
        cfg!(test) && self.generic_only
    }

    /// Starts the QR of an `? x n` matrix whose `R` has half-bandwidth `w`,
    /// reusing the storage (no allocation once it is large enough), where
    /// the full blocks mostly come `stride` columns apart (retrieval: `D`;
    /// any value gives the same result).
    pub(crate) fn reset(&mut self, n: usize, w: usize, stride: usize) {
        (self.n, self.w, self.base, self.end, self.zeroed) = (n, w, 0, 0, 0);
        let stride = stride.clamp(1, w + 1);
        let st = w + 1;
        self.pipe.stride = stride;
        self.pipe.depth = st.div_ceil(stride);
        (self.pipe.pending, self.pipe.newest) = (0, 0);
        // Workspace: every value is written before it is read.
        self.pipe.slots.resize(self.pipe.depth * st * (st + 1), 0.0);
        // The rows of R are zeroed as the window reaches them (`zero_rows`).
        let len = n * (w + 1);
        if self.data.len() >= len {
            self.data.truncate(len);
        } else {
            zeros(&mut self.data, len);
            self.zeroed = n;
        }
        for (v, len) in [
            (&mut self.new, (w + 1) * (w + 2)),
            (&mut self.scratch, 2 * (w + 1)),
        ] {
            v.resize(len, 0.0);
        }
    }

    /// Reserves storage for size `n`, half-bandwidth `w`.
    ///
    /// # Errors
    /// `None` when the size overflows or the memory is not available.
    pub(crate) fn try_reserve(&mut self, n: usize, w: usize) -> Option<()> {
        let st = w.checked_add(1)?;
        for (v, need) in [
            (&mut self.data, n.checked_mul(st)?),
            // Any stride.
            (&mut self.pipe.slots, Pipeline::len(w, 1)?),
            (&mut self.new, st.checked_mul(st + 1)?),
            (&mut self.scratch, st.checked_mul(2)?),
        ] {
            v.try_reserve_exact(need.saturating_sub(v.len())).ok()?;
        }
        Some(())
    }

    /// Entry `(i, j)` of the symmetric matrix held (0 outside the band).
    pub(crate) fn get(&self, i: usize, j: usize) -> f64 {
        let (i, j) = if i <= j { (i, j) } else { (j, i) };
        if j >= self.n || j - i > self.w {
            0.0
        } else {
            self.data[i * (self.w + 1) + j - i]
        }
    }

    /// `scale` times the diagonal block of rows and columns `i .. i + d` of
    /// the matrix held, `d x d` row-major into `out` (the entries of
    /// [`Self::get`]; the block must lie within the matrix and the band).
    #[inline(always)]
    pub(crate) fn scaled_block(&self, i: usize, d: usize, scale: f64, out: &mut [f64]) {
        match d {
            2 => self.scaled_block_sized(i, 2, scale, out),
            3 => self.scaled_block_sized(i, 3, scale, out),
            _ => self.scaled_block_sized(i, d, scale, out),
        }
    }

    /// [`Self::scaled_block`], with `d` known to the compiler when inlined.
    #[inline(always)]
    fn scaled_block_sized(&self, i: usize, d: usize, scale: f64, out: &mut [f64]) {
        debug_assert!(i + d <= self.n && d <= self.w + 1 && out.len() == d * d);
        let st = self.w + 1;
        let rows = &self.data[i * st..(i + d) * st];
        for p in 0..d {
            for q in p..d {
                let v = scale * rows[p * st + q - p];
                (out[p * d + q], out[q * d + p]) = (v, v);
            }
        }
    }

    /// Adds the rows `a` (`b.len()` rows, row-major, over columns
    /// `col .. col + a.len() / b.len()`) of `M` and their entries `b` of the
    /// right-hand side: first the rows `base .. col` of `R` become final
    /// (their entries of `Q'b` in `y`), then the window `col ..= col + w` is
    /// reduced by one Householder reflection per column.
    ///
    /// Caller's duty (checked in debug builds): `y.len() = n`, all 0 at
    /// [`Self::reset`]; `col` does not decrease; the rows are upper
    /// trapezoidal (row `r` is 0 before column `r`, so the reflection of
    /// column `j` only involves rows `0 ..= j`); at most `w + 1` rows of at
    /// most `w + 1` columns, ending by `n`.
    ///
    /// # Errors
    /// A row of `R` made final with a zero or non-finite diagonal.
    pub(crate) fn add_rows(
        &mut self,
        col: usize,
        a: &[f64],
        b: &[f64],
        y: &mut [f64],
    ) -> Result<(), NotPositiveDefinite> {
        if self.portable_only() {
            return self.add_rows_body(col, a, b, y);
        }
        gauss::with_avx2(
            #[inline(always)]
            || self.add_rows_body(col, a, b, y),
        )
    }

    /// The body of [`Self::add_rows`].
    #[inline(always)]
    fn add_rows_body(
        &mut self,
        col: usize,
        a: &[f64],
        b: &[f64],
        y: &mut [f64],
    ) -> Result<(), NotPositiveDefinite> {
        let (w, k) = (self.w, b.len());
        let width = a.len() / k.max(1);
        debug_assert!(col >= self.base && k <= w + 1 && width <= w + 1);
        debug_assert!(a.len() == k * width && col + width <= self.n && y.len() == self.n);
        debug_assert!((0..k).all(|r| a[r * width..][..r.min(width)].iter().all(|&v| v == 0.0)));
        // The interior of a retrieval: a full square block reaching exactly
        // the window's end. The same arithmetic, in the same order, with the
        // sizes known to the compiler for the small bandwidths of D <= 3.
        let full = k == w + 1 && width == w + 1 && self.end <= col + width;
        if !(full && col == self.pipe.col + self.pipe.stride) {
            self.flush(y);
        }
        // The row length known to the compiler for D = 3, nb_deriv = 3.
        let st = if w == 8 { 9 } else { w + 1 };
        self.emit_rows(col, y, st)?;
        self.end = self.end.max(col + width);
        self.zero_rows(self.end, st);
        match (w, full && !self.generic_only()) {
            (2, true) => self.pipelined::<3>(col, a, b, y),
            (3, true) => self.pipelined::<4>(col, a, b, y),
            (5, true) => self.pipelined::<6>(col, a, b, y),
            (8, true) => self.pipelined::<9>(col, a, b, y),
            _ => self.reduce(col, a, b, y),
        }
        Ok(())
    }

    /// [`Self::reduce`] for a full block at `col`, `k = width = ext = ST =
    /// w + 1`, with sizes known to the compiler, pipelined ([`Pipeline`]):
    /// the block enters a slot and runs its first `stride` columns, each
    /// pending block its next `stride`. The caller has flushed the pipeline
    /// unless the block is `stride` columns after the newest.
    #[inline(always)]
    fn pipelined<const ST: usize>(&mut self, col: usize, a: &[f64], b: &[f64], y: &mut [f64]) {
        debug_assert!(self.w + 1 == ST && ST <= 9 && a.len() == ST * ST && b.len() == ST);
        let pipe = &mut self.pipe;
        let (stride, depth) = (pipe.stride, pipe.depth);
        pipe.newest = if pipe.newest + 1 < depth {
            pipe.newest + 1
        } else {
            0
        };
        pipe.pending += 1;
        pipe.col = col;
        let h = ST * (ST + 1);
        let slot = &mut pipe.slots[pipe.newest * h..][..h];
        // Row by row: copies of a length known to the compiler.
        for (to, from) in slot.chunks_exact_mut(ST).zip(a.chunks_exact(ST).chain([b])) {
            to.copy_from_slice(from);
        }
        if ST == 9 && stride == 3 && pipe.pending == 3 {
            // D = 3, nb_deriv = 3, the pipeline full: every column known.
            self.steady_9_3(col, y);
            self.pipe.pending = 2;
            return;
        }
        for k in 0..stride {
            // Oldest first: age `g` runs its column `g * stride + k`.
            for g in (0..pipe.pending).rev() {
                let at = pipe.slot(g) * h;
                let slot = &mut pipe.slots[at..at + h];
                let c = col - g * stride;
                let (window, y) = (&mut self.data[c * ST..(c + ST) * ST], &mut y[c..c + ST]);
                reduce_column_at::<ST>(g * stride + k, slot, window, y);
            }
        }
        // The oldest is done once its last column has run.
        if pipe.pending * stride >= ST {
            pipe.pending -= 1;
        }
    }

    /// [`Self::pipelined`] for `ST = 9`, stride 3 (D = 3, nb_deriv = 3)
    /// once three blocks are in flight: the blocks at `col - 6`, `col - 3`
    /// and `col` (just entered) run their columns `(6, 3, 0)`, then
    /// `(7, 4, 1)`, then `(8, 5, 2)`, each a call with the column, the
    /// slot and the offset known to the compiler (the same operations in
    /// the same order as the loop of [`Self::pipelined`]).
    #[inline(always)]
    fn steady_9_3(&mut self, col: usize, y: &mut [f64]) {
        const ST: usize = 9;
        const H: usize = ST * (ST + 1);
        let pipe = &mut self.pipe;
        let (s0, rest) = pipe.slots[..3 * H].split_at_mut(H);
        let (s1, s2) = rest.split_at_mut(H);
        // Ages 0 (newest), 1 and 2 (oldest).
        let (new, mid, old) = match pipe.newest {
            0 => (s0, s2, s1),
            1 => (s1, s0, s2),
            _ => (s2, s1, s0),
        };
        let lo = col - 6;
        let data = &mut self.data[lo * ST..(col + ST) * ST];
        let y = &mut y[lo..col + ST];
        macro_rules! run {
            ($slot:ident, $at:literal, $j:literal) => {
                reduce_column::<ST, $j>(
                    $slot,
                    &mut data[$at * ST..($at + ST) * ST],
                    &mut y[$at..$at + ST],
                )
            };
        }
        run!(old, 0, 6);
        run!(mid, 3, 3);
        run!(new, 6, 0);
        run!(old, 0, 7);
        run!(mid, 3, 4);
        run!(new, 6, 1);
        run!(old, 0, 8);
        run!(mid, 3, 5);
        run!(new, 6, 2);
    }

    /// Finishes the reduction of the pending blocks ([`Pipeline`]), oldest
    /// first.
    fn flush(&mut self, y: &mut [f64]) {
        match self.w {
            2 => self.flush_sized::<3>(y),
            3 => self.flush_sized::<4>(y),
            5 => self.flush_sized::<6>(y),
            8 => self.flush_sized::<9>(y),
            _ => debug_assert_eq!(self.pipe.pending, 0),
        }
    }

    /// [`Self::flush`], `ST = w + 1`.
    #[inline(always)]
    fn flush_sized<const ST: usize>(&mut self, y: &mut [f64]) {
        let pipe = &mut self.pipe;
        let (stride, h) = (pipe.stride, ST * (ST + 1));
        for g in (0..pipe.pending).rev() {
            let at = pipe.slot(g) * h;
            let slot = &mut pipe.slots[at..at + h];
            let c = pipe.col - g * stride;
            let (window, y) = (&mut self.data[c * ST..(c + ST) * ST], &mut y[c..c + ST]);
            for j in (g + 1) * stride..ST {
                reduce_column_at::<ST>(j, slot, window, y);
            }
        }
        pipe.pending = 0;
    }

    /// The Householder reduction of [`Self::add_rows`], any block shape.
    fn reduce(&mut self, col: usize, a: &[f64], b: &[f64], y: &mut [f64]) {
        let (w, k) = (self.w, b.len());
        let (width, ext) = (a.len() / k.max(1), self.end - col);
        let (st, h) = (w + 1, w + 2);
        for (r, row) in self.new.chunks_exact_mut(h).take(k).enumerate() {
            row[..width].copy_from_slice(&a[r * width..(r + 1) * width]);
            row[width..ext].fill(0.0);
            row[w + 1] = b[r];
        }
        let (v, g) = self.scratch.split_at_mut(w + 1);
        for j in 0..ext {
            let new = &mut self.new[..k.min(j + 1) * h];
            let v = &mut v[..new.len() / h];
            for (vr, row) in v.iter_mut().zip(new.chunks_exact(h)) {
                *vr = row[j];
            }
            let amax = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            if amax == 0.0 {
                continue;
            }
            // H = I - tau [1; v][1; v]' maps [R(i,i); column j] to [beta; 0].
            let i = col + j;
            let top = &mut self.data[i * st..i * st + ext - j];
            let (beta, tau) = householder(top[0], v, amax);
            top[0] = beta;
            // Rank-one update of columns j+1 .. ext: g = tau (R(i,.) + v' new).
            let g = &mut g[..ext - j - 1];
            g.copy_from_slice(&top[1..]);
            for (vr, row) in v.iter().zip(new.chunks_exact(h)) {
                for (gc, x) in g.iter_mut().zip(&row[j + 1..ext]) {
                    *gc += vr * x;
                }
            }
            g.iter_mut().for_each(|x| *x *= tau);
            top[1..]
                .iter_mut()
                .zip(g.iter())
                .for_each(|(x, gc)| *x -= gc);
            let mut gb = y[i];
            for (vr, row) in v.iter().zip(new.chunks_exact_mut(h)) {
                for (x, gc) in row[j + 1..ext].iter_mut().zip(g.iter()) {
                    *x -= vr * gc;
                }
                gb += vr * row[w + 1];
            }
            gb *= tau;
            y[i] -= gb;
            for (vr, row) in v.iter().zip(new.chunks_exact_mut(h)) {
                row[w + 1] -= vr * gb;
            }
        }
    }

    /// Makes the remaining rows of `R` final (see [`Self::add_rows`]).
    ///
    /// # Errors
    /// As [`Self::add_rows`].
    pub(crate) fn finish(&mut self, y: &mut [f64]) -> Result<(), NotPositiveDefinite> {
        self.flush(y);
        self.emit(self.n, y)
    }

    /// Zeroes the rows of `R` from `zeroed` up to `upto` (a row is zero
    /// until the window reaches it), `st = w + 1`.
    #[inline(always)]
    fn zero_rows(&mut self, upto: usize, st: usize) {
        debug_assert_eq!(st, self.w + 1);
        if upto > self.zeroed {
            self.data[self.zeroed * st..upto * st].fill(0.0);
            self.zeroed = upto;
        }
    }

    /// Makes rows `base .. upto` of `R` final: diagonal made positive (a row
    /// sign flip, with its entry of `Q'b`, is orthogonal; `R'` is then the
    /// Cholesky factor of `A`), and checked.
    #[inline(always)]
    fn emit(&mut self, upto: usize, y: &mut [f64]) -> Result<(), NotPositiveDefinite> {
        self.emit_rows(upto, y, self.w + 1)
    }

    /// [`Self::emit`], `st = w + 1`.
    #[inline(always)]
    fn emit_rows(
        &mut self,
        upto: usize,
        y: &mut [f64],
        st: usize,
    ) -> Result<(), NotPositiveDefinite> {
        debug_assert_eq!(st, self.w + 1);
        self.zero_rows(upto, st);
        let base = self.base;
        let rows = self.data[base * st..upto * st].chunks_exact_mut(st);
        for ((i, row), yi) in (base..).zip(rows).zip(&mut y[base..upto]) {
            if row[0] < 0.0 {
                row.iter_mut().for_each(|v| *v = -*v);
                *yi = -*yi;
            }
            if !(row[0] > 0.0 && row[0].is_finite()) {
                return Err(NotPositiveDefinite { row: i });
            }
        }
        self.base = upto;
        Ok(())
    }

    /// Back substitution `R x = y` (in place, `y.len() = n`) fused with the
    /// Takahashi recurrence replacing `R` by the band of `A^-1 = R^-1 R^-T`:
    /// `Z(i,j) = (delta_ij / R_ii - sum_{k=i+1}^{i+w} R(i,k) Z(k,j)) / R_ii`,
    /// `j >= i`, rows from the last up; only band entries are ever needed.
    /// After row `i` is done, `done(i, self, y)` may read `Z(r, c)` for
    /// `r, c >= i` within the band and `x_k = y[k]`, `k >= i`.
    pub(crate) fn invert_backward(
        &mut self,
        y: &mut [f64],
        done: impl FnMut(usize, &Self, &[f64]),
    ) {
        if self.portable_only() {
            return self.invert_backward_body(y, done);
        }
        gauss::with_avx2(
            #[inline(always)]
            || self.invert_backward_body(y, done),
        )
    }

    /// The body of [`Self::invert_backward`].
    #[inline(always)]
    fn invert_backward_body(&mut self, y: &mut [f64], mut done: impl FnMut(usize, &Self, &[f64])) {
        let (n, w) = (self.n, self.w);
        let st = w + 1;
        debug_assert_eq!(y.len(), n);
        for i in (0..n).rev() {
            let len = (i + w).min(n - 1) - i;
            // Rows of the interior with the sizes known to the compiler.
            match (w, len == w && !self.generic_only()) {
                (2, true) => self.invert_row_full::<3>(y, i),
                (3, true) => self.invert_row_full::<4>(y, i),
                (5, true) => self.invert_row_full::<6>(y, i),
                (8, true) => self.invert_row_full::<9>(y, i),
                _ => self.invert_row(y, i, st, len),
            }
            done(i, self, y);
        }
    }

    /// [`Self::invert_row`] for a row of the interior, `ST = w + 1` and
    /// `len = w`, in registers: `r` and `s` local arrays, and the two
    /// recurrences of `s` (the rows above, vectorisable across columns; the
    /// row's own dot product) in separate loops, each entry's sum in the
    /// same order.
    #[inline(always)]
    fn invert_row_full<const ST: usize>(&mut self, y: &mut [f64], i: usize) {
        let data = &mut self.data[i * ST..(i + ST) * ST];
        let (row, below) = data.split_at_mut(ST);
        let y = &mut y[i..i + ST];
        let rii = row[0];
        let mut r = [0.0f64; ST];
        let r = &mut r[..ST - 1];
        r.copy_from_slice(&row[1..]);
        let dot: f64 = r.iter().zip(&y[1..]).map(|(a, b)| a * b).sum();
        y[0] = (y[0] - dot) / rii;
        let mut s = [0.0f64; ST];
        let s = &mut s[..ST - 1];
        // Every row `a` with `a` known to the compiler.
        macro_rules! rows {
            ($($a:literal)*) => {$(
                if $a + 1 < ST {
                    s_row::<ST>($a, r, below, s);
                }
            )*};
        }
        rows!(0 1 2 3 4 5 6 7);
        for (zij, sj) in row[1..].iter_mut().zip(s.iter()) {
            *zij = -sj / rii;
        }
        let t: f64 = r.iter().zip(&row[1..]).map(|(a, b)| a * b).sum();
        row[0] = (1.0 / rii - t) / rii;
    }

    /// Row `i` of [`Self::invert_backward`] (`st = w + 1`, `len` entries off
    /// the diagonal).
    #[inline(always)]
    fn invert_row(&mut self, y: &mut [f64], i: usize, st: usize, len: usize) {
        {
            let (head, below) = self.data.split_at_mut((i + 1) * st);
            let row = &mut head[i * st..(i + 1) * st];
            let below = &below[..len * st];
            let rii = row[0];
            // Row i of R off the diagonal, saved before it is overwritten.
            let (r, s) = self.scratch.split_at_mut(st);
            let (r, s) = (&mut r[..len], &mut s[..len]);
            r.copy_from_slice(&row[1..=len]);
            let dot: f64 = r.iter().zip(&y[i + 1..=i + len]).map(|(a, b)| a * b).sum();
            y[i] = (y[i] - dot) / rii;
            // s = Z r over rows/columns i+1 ..= i+len, Z symmetric, from the
            // upper band rows below.
            s.fill(0.0);
            for a in 0..len {
                let z = &below[a * st..a * st + len - a];
                let ra = r[a];
                let mut acc = ra * z[0];
                for ((sb, zb), rb) in s[a + 1..].iter_mut().zip(&z[1..]).zip(&r[a + 1..]) {
                    *sb += ra * zb;
                    acc += rb * zb;
                }
                s[a] += acc;
            }
            for (zij, sj) in row[1..=len].iter_mut().zip(s.iter()) {
                *zij = -sj / rii;
            }
            let t: f64 = r.iter().zip(&row[1..=len]).map(|(a, b)| a * b).sum();
            row[0] = (1.0 / rii - t) / rii;
        }
    }
}

/// Row `a` of `s = Z r` in [`BandSpd::invert_row_full`]: `Z(a, b)`, `b >=
/// a`, from `below` (row `a` of `ST` values), adds `r_a Z(a, b)` to `s_b`
/// for `b > a`, then the dot product `r_a Z(a, a) + sum_b r_b Z(a, b)` to
/// `s_a`.
#[inline(always)]
fn s_row<const ST: usize>(a: usize, r: &[f64], below: &[f64], s: &mut [f64]) {
    let z = &below[a * ST..a * ST + ST - 1 - a];
    let ra = r[a];
    for (sb, zb) in s[a + 1..].iter_mut().zip(&z[1..]) {
        *sb += ra * zb;
    }
    let mut acc = ra * z[0];
    for (rb, zb) in r[a + 1..].iter().zip(&z[1..]) {
        acc += rb * zb;
    }
    s[a] += acc;
}

/// Makes `v` hold `len` zeros in one pass (storage grown to exactly `len`
/// when short).
pub(crate) fn zeros(v: &mut Vec<f64>, len: usize) {
    filled(v, len, 0.0);
}

/// [`zeros`] with `value` in every place.
pub(crate) fn filled(v: &mut Vec<f64>, len: usize, value: f64) {
    v.clear();
    if v.capacity() < len {
        // The old storage freed first: peak memory `len`, not more.
        drop(std::mem::take(v));
        *v = Vec::with_capacity(len);
    }
    v.resize(len, value);
}

/// Makes `v` hold `len` values that the caller overwrites (values before
/// kept): when its capacity is short, fresh storage from the allocator's
/// zeroed allocation (large blocks come as zero pages, without a pass over
/// them; written before read, each page faults once).
pub(crate) fn overwritten(v: &mut Vec<f64>, len: usize) {
    if v.capacity() < len {
        drop(std::mem::take(v));
        *v = vec![0.0; len];
    } else {
        v.resize(len, 0.0);
    }
}

/// [`reduce_column`] for a column `j` known at run time (`j < ST`).
#[inline(always)]
fn reduce_column_at<const ST: usize>(
    j: usize,
    slot: &mut [f64],
    window: &mut [f64],
    y: &mut [f64],
) {
    match j {
        0 => reduce_column::<ST, 0>(slot, window, y),
        1 => reduce_column::<ST, 1>(slot, window, y),
        2 => reduce_column::<ST, 2>(slot, window, y),
        3 => reduce_column::<ST, 3>(slot, window, y),
        4 => reduce_column::<ST, 4>(slot, window, y),
        5 => reduce_column::<ST, 5>(slot, window, y),
        6 => reduce_column::<ST, 6>(slot, window, y),
        7 => reduce_column::<ST, 7>(slot, window, y),
        8 => reduce_column::<ST, 8>(slot, window, y),
        // Past the block (ST <= 9).
        _ => {}
    }
}

/// Column `J` of a full block ([`BandSpd::pipelined`]): the reflection
/// mapping `[R(J, J); column J of the block]` to `[beta; 0]` (see
/// [`BandSpd::reduce`]), applied to the columns right of it, to the
/// window's rows of `R` and to the right-hand sides. Rows `0 ..= J` of the
/// block are the only nonzero ones in column `J` and beyond. `slot`: the
/// block's `ST x ST` entries, row-major, then its `ST` right-hand sides.
#[inline(always)]
fn reduce_column<const ST: usize, const J: usize>(
    slot: &mut [f64],
    window: &mut [f64],
    y: &mut [f64],
) {
    if J >= ST {
        return;
    }
    let (rows, bn) = slot.split_at_mut(ST * ST);
    let rows = &mut rows[..(J + 1) * ST];
    let mut v = [0.0f64; ST];
    let v = &mut v[..=J];
    for (vr, row) in v.iter_mut().zip(rows.chunks_exact(ST)) {
        *vr = row[J];
    }
    let amax = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if amax == 0.0 {
        return;
    }
    let top = &mut window[J * ST..J * ST + ST - J];
    let (beta, tau) = householder(top[0], v, amax);
    top[0] = beta;
    // g = tau (R(J, .) + v' block), over the columns right of J.
    let mut g = [0.0f64; ST];
    let g = &mut g[J + 1..];
    g.copy_from_slice(&top[1..]);
    for (vr, row) in v.iter().zip(rows.chunks_exact(ST)) {
        for (gc, x) in g.iter_mut().zip(&row[J + 1..]) {
            *gc += vr * x;
        }
    }
    g.iter_mut().for_each(|x| *x *= tau);
    for (x, gc) in top[1..].iter_mut().zip(g.iter()) {
        *x -= gc;
    }
    let mut gb = y[J];
    for ((vr, row), br) in v.iter().zip(rows.chunks_exact_mut(ST)).zip(bn.iter()) {
        for (x, gc) in row[J + 1..].iter_mut().zip(g.iter()) {
            *x -= vr * gc;
        }
        gb += vr * br;
    }
    gb *= tau;
    y[J] -= gb;
    for (br, vr) in bn.iter_mut().zip(v.iter()) {
        *br -= vr * gb;
    }
}

/// The Householder reflection `H = I - tau [1; v][1; v]'` that maps `[x0;
/// v]` to `[beta; 0]`, `amax > 0` the largest `|v|`: `v` becomes the
/// reflector's tail in place and `(beta, tau)` is returned. The squares are
/// taken relative to the largest magnitude, so none overflows.
#[inline(always)]
fn householder(x0: f64, v: &mut [f64], amax: f64) -> (f64, f64) {
    let amax = amax.max(x0.abs());
    let inv = 1.0 / amax;
    let sq: f64 = v.iter().map(|x| (x * inv) * (x * inv)).sum();
    let norm = amax * ((x0 * inv) * (x0 * inv) + sq).sqrt();
    let beta = if x0 >= 0.0 { -norm } else { norm };
    let tau = (beta - x0) / beta;
    let f = 1.0 / (x0 - beta);
    v.iter_mut().for_each(|x| *x *= f);
    (beta, tau)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};
    use proptest::prelude::*;
    use std::cmp::Ordering;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        #[test]
        fn qr_solve_and_inverse_match_dense(
            n in 1usize..40,
            w in 0usize..9,
            step in 1usize..4,
            vals in proptest::collection::vec(-1.0f64..1.0, 1..97),
        ) {
            // Upper triangular blocks of w + 1 columns (fewer at the end)
            // starting every `step` columns (each column starts a row, so
            // that M has full column rank).
            let step = step.min(w + 1);
            let mut it = vals.iter().cycle();
            let (mut m, mut rhs) = (DMatrix::zeros(0, n), DVector::zeros(0));
            let mut band = BandSpd::default();
            band.reset(n, w, step);
            let mut y = vec![0.0; n];
            for col in (0..n).step_by(step) {
                let width = (w + 1).min(n - col);
                let a: Vec<f64> = (0..width * width)
                    .map(|i| {
                        let v = *it.next().unwrap();
                        match (i / width).cmp(&(i % width)) {
                            Ordering::Less => v,
                            Ordering::Equal => 2.0 + v,
                            Ordering::Greater => 0.0,
                        }
                    })
                    .collect();
                let b: Vec<f64> = (0..width).map(|_| *it.next().unwrap()).collect();
                band.add_rows(col, &a, &b, &mut y).unwrap();
                let r0 = m.nrows();
                m = m.insert_rows(r0, width, 0.0);
                rhs = rhs.insert_rows(r0, width, 0.0);
                for r in 0..width {
                    for c in 0..width {
                        m[(r0 + r, col + c)] = a[r * width + c];
                    }
                    rhs[r0 + r] = b[r];
                }
            }
            band.finish(&mut y).unwrap();
            let a = m.transpose() * &m;
            let scale = a.amax();
            let r = DMatrix::from_fn(n, n, |i, j| if j >= i { band.get(i, j) } else { 0.0 });
            for i in 0..n {
                prop_assert!(r[(i, i)] > 0.0);
                for j in i + w + 1..n {
                    prop_assert_eq!(a[(i, j)], 0.0);
                }
            }
            prop_assert!((r.transpose() * &r - &a).amax() <= 1e-12 * scale);
            let inv = a.clone().try_inverse().unwrap();
            let x_ref = &inv * m.transpose() * &rhs;
            band.invert_backward(&mut y, |_, _, _| {});
            let xscale = x_ref.amax().max(1e-300);
            for i in 0..n {
                prop_assert!((y[i] - x_ref[i]).abs() <= 1e-9 * xscale);
            }
            let iscale = inv.amax();
            for i in 0..n {
                for j in i.saturating_sub(w)..=i {
                    prop_assert!((band.get(i, j) - inv[(i, j)]).abs() <= 1e-9 * iscale,
                        "({}, {}): {} vs {}", i, j, band.get(i, j), inv[(i, j)]);
                }
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        #[test]
        fn fixed_size_blocks_give_the_same_bits(
            w in prop::sample::select(vec![2usize, 3, 5, 8]),
            steps in 1usize..12,
            vals in proptest::collection::vec(-1.0f64..1.0, 90),
            declared in 1usize..10,
        ) {
            // Retrieval's shape: a full (w+1)-square block every `d` columns.
            let d = if w == 8 || w == 5 { 3 } else { w.min(2) };
            let n = (steps - 1) * d + w + 1;
            let mut it = vals.iter().cycle();
            let blocks: Vec<(Vec<f64>, Vec<f64>)> = (0..steps)
                .map(|_| {
                    let st = w + 1;
                    let a = (0..st * st)
                        .map(|i| match (i / st).cmp(&(i % st)) {
                            Ordering::Less => *it.next().unwrap(),
                            Ordering::Equal => 2.0 + it.next().unwrap(),
                            Ordering::Greater => 0.0,
                        })
                        .collect();
                    (a, (0..st).map(|_| *it.next().unwrap()).collect())
                })
                .collect();
            let run = |generic_only: bool, portable_only: bool, stride: usize| {
                let mut band = BandSpd::default();
                band.reset(n, w, stride);
                band.generic_only = generic_only;
                band.portable_only = portable_only;
                let mut y = vec![0.0; n];
                for (t, (a, b)) in blocks.iter().enumerate() {
                    band.add_rows(t * d, a, b, &mut y).unwrap();
                }
                band.finish(&mut y).unwrap();
                let r = band.data.clone();
                band.invert_backward(&mut y, |_, _, _| {});
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                (bits(&r), bits(&band.data), bits(&y))
            };
            let fixed = run(false, false, d);
            prop_assert_eq!(&fixed, &run(true, false, d));
            prop_assert_eq!(&fixed, &run(false, true, d));
            prop_assert_eq!(&fixed, &run(true, true, d));
            // Pipelined for another stride than the blocks': flushed at
            // every block, the same bits.
            prop_assert_eq!(&fixed, &run(false, false, declared));
        }
    }

    #[test]
    fn rank_deficiency_is_reported() {
        // Column 1 is never reached by a row.
        let mut band = BandSpd::default();
        band.reset(3, 1, 1);
        let mut y = [0.0; 3];
        band.add_rows(0, &[1.0], &[1.0], &mut y).unwrap();
        assert_eq!(
            band.add_rows(2, &[1.0], &[1.0], &mut y),
            Err(NotPositiveDefinite { row: 1 })
        );
    }
}
