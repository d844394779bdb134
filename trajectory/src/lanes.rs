//! The banded QR, back substitution and selected inversion of
//! [`crate::banded::BandSpd`] for `D` independent axes at once (emissions
//! that couple no two axes, see `AxisRows` in `retrieve`): one `T`-column
//! problem of half-bandwidth `nb_deriv - 1` per axis, stored interleaved so
//! that every scalar step of `BandSpd` becomes one step over the axes (the
//! lanes), with the same arithmetic in the same order per lane (the same
//! bits).

use crate::banded::NotPositiveDefinite;

/// Largest `nb_deriv` (size of a step's block of rows).
const NB_MAX: usize = 3;

/// The bands `R` of the `D` axes, then of their `(Phi' W Phi)^-1`, in
/// upper band storage with the axes innermost: entry `(t, t + k)` of axis
/// `p` at `(t * nb + k) * D + p`; and `y` (`Q'b`, then `x_hat`) at `t D + p`,
/// which is the layout of `x_hat`.
#[derive(Debug, Clone, Default)]
pub(crate) struct LaneBand {
    len: usize,
    nb: usize,
    d: usize,
    data: Vec<f64>,
    /// First row of the window: the rows above it are final.
    base: usize,
    /// Rows zeroed since [`Self::reset`].
    zeroed: usize,
}

/// Equal when the matrices held are (the progress markers are not compared).
impl PartialEq for LaneBand {
    fn eq(&self, other: &Self) -> bool {
        (self.len, self.nb, self.d) == (other.len, other.nb, other.d) && self.data == other.data
    }
}

/// One step's `M` rows for a group of `L` axes: `blk[r][c][l]`, and their
/// right-hand sides `bn[r][l]`.
struct Block<const L: usize, const M: usize> {
    blk: [[[f64; L]; M]; M],
    bn: [[f64; L]; M],
}

/// `dst[l] = src[l]` where `ALL` or `act[l]`.
#[inline(always)]
fn set<const L: usize, const ALL: bool>(dst: &mut [f64], src: [f64; L], act: [bool; L]) {
    if ALL {
        dst[..L].copy_from_slice(&src);
        return;
    }
    for ((x, s), a) in dst.iter_mut().zip(src).zip(act) {
        if a {
            *x = s;
        }
    }
}

/// The `L` values at `v[at..at + L]`.
#[inline(always)]
fn load<const L: usize>(v: &[f64], at: usize) -> [f64; L] {
    let mut out = [0.0; L];
    out.copy_from_slice(&v[at..at + L]);
    out
}

impl LaneBand {
    /// Starts the problems of `d` axes over `len` steps with blocks of up to
    /// `nb` rows (`1 <= nb <= 3`), reusing the storage.
    pub(crate) fn reset(&mut self, len: usize, nb: usize, d: usize) {
        debug_assert!((1..=NB_MAX).contains(&nb) && d >= 1);
        (self.len, self.nb, self.d, self.base, self.zeroed) = (len, nb, d, 0, 0);
        let need = len * nb * d;
        if self.data.len() >= need {
            self.data.truncate(need);
        } else {
            crate::banded::zeros(&mut self.data, need);
            self.zeroed = len;
        }
    }

    /// Reserves storage for [`Self::reset`]`(len, nb, d)`.
    ///
    /// # Errors
    /// `None` when the size overflows or the memory is not available.
    pub(crate) fn try_reserve(&mut self, len: usize, nb: usize, d: usize) -> Option<()> {
        let need = len.checked_mul(nb)?.checked_mul(d)?;
        self.data
            .try_reserve_exact(need.saturating_sub(self.data.len()))
            .ok()
    }

    /// Entry `(s, t)` of axis `p`'s `(Phi' W Phi)^-1` (unscaled; 0 outside
    /// the band), after [`Self::invert_backward`].
    pub(crate) fn get(&self, s: usize, t: usize, p: usize) -> f64 {
        let (s, t) = if s <= t { (s, t) } else { (t, s) };
        if t >= self.len || t - s >= self.nb {
            0.0
        } else {
            self.data[(s * self.nb + t - s) * self.d + p]
        }
    }

    /// Adds step `t`'s `m x m` upper triangular rows of every axis,
    /// `rows(p) = (rows, rhs)` (row-major, over columns `t .. t + m`), with
    /// `y` (`len D`, all 0 at [`Self::reset`]) receiving `Q'b`: the window
    /// `t .. t + m` is reduced as `BandSpd::add_rows` does (rows above `t`
    /// are final). Steps come in order, `t + m <= len`, and `m` never grows
    /// once below `nb` (the border rule's shape).
    pub(crate) fn add_rows<'a>(
        &mut self,
        t: usize,
        m: usize,
        y: &mut [f64],
        rows: impl Fn(usize) -> (&'a [f64], &'a [f64]),
    ) {
        debug_assert!(t >= self.base && m <= self.nb && t + m <= self.len);
        self.base = t;
        self.zero_rows(t + m);
        match m {
            1 => self.reduce_groups::<1>(t, y, &rows),
            2 => self.reduce_groups::<2>(t, y, &rows),
            _ => self.reduce_groups::<3>(t, y, &rows),
        }
    }

    /// [`Self::reduce`] for every group of up to 4 axes, `M` rows.
    #[inline(always)]
    fn reduce_groups<'a, const M: usize>(
        &mut self,
        t: usize,
        y: &mut [f64],
        rows: &impl Fn(usize) -> (&'a [f64], &'a [f64]),
    ) {
        let mut p0 = 0;
        while p0 < self.d {
            match self.d - p0 {
                1 => self.reduce::<1, M>(p0, t, y, rows),
                2 => self.reduce::<2, M>(p0, t, y, rows),
                3 => self.reduce::<3, M>(p0, t, y, rows),
                _ => self.reduce::<4, M>(p0, t, y, rows),
            }
            p0 += 4;
        }
    }

    /// Checks `R` once every row is final: a zero or non-finite diagonal
    /// (`M'M` not numerically positive definite) is reported at its row
    /// `t D + p` of the coupled problem, the first such, which is the one
    /// `BandSpd` reports as its rows become final (a final row is never
    /// changed again, so checking at the end finds the same one).
    ///
    /// # Errors
    /// That row.
    pub(crate) fn finish(&mut self) -> Result<(), NotPositiveDefinite> {
        self.zero_rows(self.len);
        self.base = self.len;
        let (nb, d) = (self.nb, self.d);
        let diagonal = self.data.chunks_exact(nb * d).flat_map(|row| &row[..d]);
        match diagonal
            .into_iter()
            .position(|v| !(v.abs() > 0.0 && v.is_finite()))
        {
            Some(row) => Err(NotPositiveDefinite { row }),
            None => Ok(()),
        }
    }

    fn zero_rows(&mut self, upto: usize) {
        if upto > self.zeroed {
            let row = self.nb * self.d;
            self.data[self.zeroed * row..upto * row].fill(0.0);
            self.zeroed = upto;
        }
    }

    /// The reduction of `BandSpd::reduce` (block `k = width = ext = M` at
    /// column `t`) for axes `p0 .. p0 + L`.
    #[inline(always)]
    fn reduce<'a, const L: usize, const M: usize>(
        &mut self,
        p0: usize,
        t: usize,
        y: &mut [f64],
        rows: &impl Fn(usize) -> (&'a [f64], &'a [f64]),
    ) {
        let mut b = Block::<L, M> {
            blk: [[[0.0; L]; M]; M],
            bn: [[0.0; L]; M],
        };
        for l in 0..L {
            let (a, rhs) = rows(p0 + l);
            let (a, rhs) = (&a[..M * M], &rhs[..M]);
            for r in 0..M {
                for c in 0..M {
                    b.blk[r][c][l] = a[r * M + c];
                }
                b.bn[r][l] = rhs[r];
            }
        }
        // Column by column, each with its sizes known (J >= M: no-op).
        self.reduce_column::<L, M, 0>(p0, t, &mut b, y);
        self.reduce_column::<L, M, 1>(p0, t, &mut b, y);
        self.reduce_column::<L, M, 2>(p0, t, &mut b, y);
    }

    /// Column `j` of [`Self::reduce`]: per lane, the reflection mapping
    /// `[R(t + j, t + j); column j of the block]` to `[beta; 0]`, applied to
    /// the columns right of it, the window's row `t + j` and the right-hand
    /// sides (a lane whose column is 0 is left alone).
    #[inline(always)]
    fn reduce_column<const L: usize, const M: usize, const J: usize>(
        &mut self,
        p0: usize,
        t: usize,
        b: &mut Block<L, M>,
        y: &mut [f64],
    ) {
        if J >= M {
            return;
        }
        let j = J;
        let mut v = [[0.0; L]; M];
        v[..=j]
            .iter_mut()
            .zip(&b.blk)
            .for_each(|(v, row)| *v = row[j]);
        let mut amax = [0.0f64; L];
        for vr in &v[..=j] {
            for (a, x) in amax.iter_mut().zip(vr) {
                *a = a.max(x.abs());
            }
        }
        let act = amax.map(|a| a != 0.0);
        if act == [true; L] {
            self.reflect::<L, M, J, true>(p0, t, b, y, v, amax, act);
        } else if act.contains(&true) {
            self.reflect::<L, M, J, false>(p0, t, b, y, v, amax, act);
        }
    }

    /// The reflection of [`Self::reduce_column`] for the lanes `act` (all
    /// of them when `ALL`), `v` the column, `amax` its largest magnitude.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn reflect<const L: usize, const M: usize, const J: usize, const ALL: bool>(
        &mut self,
        p0: usize,
        t: usize,
        b: &mut Block<L, M>,
        y: &mut [f64],
        mut v: [[f64; L]; M],
        amax: [f64; L],
        act: [bool; L],
    ) {
        let (nb, d, m, j) = (self.nb, self.d, M, J);
        let i = t + j;
        let at = |c: usize| (i * nb + c) * d + p0;
        let x0: [f64; L] = load(&self.data, at(0));
        let (mut beta, mut tau, mut f) = ([0.0; L], [0.0; L], [0.0; L]);
        for l in 0..L {
            let amax = amax[l].max(x0[l].abs());
            let inv = 1.0 / amax;
            let mut sq = -0.0;
            for vr in &v[..=j] {
                sq += (vr[l] * inv) * (vr[l] * inv);
            }
            let norm = amax * ((x0[l] * inv) * (x0[l] * inv) + sq).sqrt();
            beta[l] = if x0[l] >= 0.0 { -norm } else { norm };
            tau[l] = (beta[l] - x0[l]) / beta[l];
            f[l] = 1.0 / (x0[l] - beta[l]);
        }
        for vr in &mut v[..=j] {
            for (x, f) in vr.iter_mut().zip(f) {
                *x *= f;
            }
        }
        set::<L, ALL>(&mut self.data[at(0)..], beta, act);
        // g = tau (R(i, .) + v' block), over the columns right of j.
        let mut g = [[0.0; L]; M];
        let g = &mut g[..m - j - 1];
        for (c, gc) in g.iter_mut().enumerate() {
            *gc = load(&self.data, at(c + 1));
        }
        for (vr, row) in v[..=j].iter().zip(&b.blk) {
            for (gc, x) in g.iter_mut().zip(&row[j + 1..m]) {
                for l in 0..L {
                    gc[l] += vr[l] * x[l];
                }
            }
        }
        for gc in g.iter_mut() {
            for (x, tau) in gc.iter_mut().zip(tau) {
                *x *= tau;
            }
        }
        for (c, gc) in g.iter().enumerate() {
            let top: [f64; L] = load(&self.data, at(c + 1));
            let new = std::array::from_fn(|l| top[l] - gc[l]);
            set::<L, ALL>(&mut self.data[at(c + 1)..], new, act);
        }
        let mut gb: [f64; L] = load(y, i * d + p0);
        for ((vr, row), br) in v[..=j].iter().zip(&mut b.blk).zip(&b.bn) {
            for (x, gc) in row[j + 1..m].iter_mut().zip(g.iter()) {
                let new = std::array::from_fn(|l| x[l] - vr[l] * gc[l]);
                set::<L, ALL>(x, new, act);
            }
            for l in 0..L {
                gb[l] += vr[l] * br[l];
            }
        }
        for (x, tau) in gb.iter_mut().zip(tau) {
            *x *= tau;
        }
        let yi: [f64; L] = load(y, i * d + p0);
        set::<L, ALL>(
            &mut y[i * d + p0..],
            std::array::from_fn(|l| yi[l] - gb[l]),
            act,
        );
        for (br, vr) in b.bn.iter_mut().zip(&v[..=j]) {
            let new = std::array::from_fn(|l| br[l] - vr[l] * gb[l]);
            set::<L, ALL>(br, new, act);
        }
    }

    /// `BandSpd::invert_backward` for every axis: back substitution of
    /// `R x = y` (in place) fused with the Takahashi recurrence replacing `R`
    /// by the band of `(Phi' W Phi)^-1`, rows from the last up.
    pub(crate) fn invert_backward(&mut self, y: &mut [f64]) {
        for i in (0..self.len).rev() {
            match (self.nb - 1).min(self.len - 1 - i) {
                0 => self.invert_groups::<0>(i, y),
                1 => self.invert_groups::<1>(i, y),
                _ => self.invert_groups::<2>(i, y),
            }
        }
    }

    /// Row `i` of [`Self::invert_backward`] for every group of up to 4
    /// axes, `LEN` entries right of the diagonal.
    #[inline(always)]
    fn invert_groups<const LEN: usize>(&mut self, i: usize, y: &mut [f64]) {
        let mut p0 = 0;
        while p0 < self.d {
            match self.d - p0 {
                1 => self.invert_row::<1, LEN>(p0, i, y),
                2 => self.invert_row::<2, LEN>(p0, i, y),
                3 => self.invert_row::<3, LEN>(p0, i, y),
                _ => self.invert_row::<4, LEN>(p0, i, y),
            }
            p0 += 4;
        }
    }

    /// Row `i` of [`Self::invert_backward`] for axes `p0 .. p0 + L`, as
    /// `BandSpd::invert_row` does it per axis.
    #[inline(always)]
    fn invert_row<const L: usize, const LEN: usize>(&mut self, p0: usize, i: usize, y: &mut [f64]) {
        let (nb, d, len) = (self.nb, self.d, LEN);
        let at = |row: usize, c: usize| (row * nb + c) * d + p0;
        // `BandSpd::emit`'s sign flip, here: a row whose diagonal is
        // negative is negated with its entry of `y` (exact), so that `R'` is
        // the Cholesky factor; the row was final and untouched since.
        let neg = load::<L>(&self.data, at(i, 0)).map(|v| v < 0.0);
        let flip = |v: [f64; L]| -> [f64; L] {
            std::array::from_fn(|l| if neg[l] { -v[l] } else { v[l] })
        };
        let rii = flip(load(&self.data, at(i, 0)));
        let mut r = [[0.0; L]; LEN];
        for (a, ra) in r.iter_mut().enumerate() {
            *ra = flip(load(&self.data, at(i, a + 1)));
        }
        let yi = flip(load(y, i * d + p0));
        let mut dot = [-0.0; L];
        for (a, ra) in r[..len].iter().enumerate() {
            let ya: [f64; L] = load(y, (i + 1 + a) * d + p0);
            for l in 0..L {
                dot[l] += ra[l] * ya[l];
            }
        }
        y[i * d + p0..][..L].copy_from_slice(&std::array::from_fn::<f64, L, _>(|l| {
            (yi[l] - dot[l]) / rii[l]
        }));
        // s = Z r over rows/columns i+1 ..= i+len, from the rows below.
        let mut s = [[0.0; L]; LEN];
        for a in 0..len {
            let z0: [f64; L] = load(&self.data, at(i + 1 + a, 0));
            let mut acc: [f64; L] = std::array::from_fn(|l| r[a][l] * z0[l]);
            for bb in a + 1..len {
                let zb: [f64; L] = load(&self.data, at(i + 1 + a, bb - a));
                for l in 0..L {
                    s[bb][l] += r[a][l] * zb[l];
                    acc[l] += r[bb][l] * zb[l];
                }
            }
            for l in 0..L {
                s[a][l] += acc[l];
            }
        }
        let mut tsum = [-0.0; L];
        for (bb, sb) in s[..len].iter().enumerate() {
            let z: [f64; L] = std::array::from_fn(|l| -sb[l] / rii[l]);
            self.data[at(i, bb + 1)..][..L].copy_from_slice(&z);
            for l in 0..L {
                tsum[l] += r[bb][l] * z[l];
            }
        }
        let z: [f64; L] = std::array::from_fn(|l| (1.0 / rii[l] - tsum[l]) / rii[l]);
        self.data[at(i, 0)..][..L].copy_from_slice(&z);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::banded::BandSpd;
    use proptest::collection::vec;
    use proptest::prelude::*;

    /// Step `t`'s `m x m` upper triangular block of axis `p` from `vals`
    /// (diagonal near 2, or an all-zero column `zero` for some steps).
    fn block(vals: &[f64], t: usize, p: usize, m: usize, zero: Option<usize>) -> Vec<f64> {
        let at = |i: usize| vals[(t * 31 + p * 7 + i) % vals.len()];
        (0..m * m)
            .map(|i| {
                let (r, c) = (i / m, i % m);
                if r > c || zero == Some(c) {
                    0.0
                } else if r == c {
                    2.0 + at(i)
                } else {
                    at(i)
                }
            })
            .collect()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn lanes_give_the_bits_of_one_band_per_axis(
            d in 1usize..=6,
            nb in 1usize..=3,
            len in 1usize..25,
            vals in vec(-1.0f64..1.0, 40),
            zero_at in vec((0usize..25, 0usize..6, 0usize..3), 0..4),
        ) {
            // Some (step, axis) blocks have a zero column: that lane's
            // reflection is skipped (BandSpd's `amax == 0`).
            let zero = |t: usize, p: usize, m: usize| {
                zero_at.iter().find(|z| z.0 == t && z.1 == p).map(|z| z.2 % m)
            };
            let kept = |t: usize| nb.min(len - t);
            let rows: Vec<Vec<(Vec<f64>, Vec<f64>)>> = (0..len)
                .map(|t| {
                    (0..d)
                        .map(|p| {
                            let m = kept(t);
                            let rhs = (0..m).map(|r| vals[(t + p + r) % vals.len()]).collect();
                            (block(&vals, t, p, m, zero(t, p, m)), rhs)
                        })
                        .collect()
                })
                .collect();
            let mut lanes = LaneBand::default();
            lanes.reset(len, nb, d);
            let mut y = vec![0.0; len * d];
            for (t, step) in rows.iter().enumerate() {
                lanes.add_rows(t, kept(t), &mut y, |p| (&step[p].0[..], &step[p].1[..]));
            }
            let got = lanes.finish();
            let mut first: Option<usize> = None;
            let mut per_axis = Vec::new();
            for p in 0..d {
                let mut band = BandSpd::default();
                band.reset(len, nb - 1, 1);
                let mut yp = vec![0.0; len];
                let mut res = rows
                    .iter()
                    .enumerate()
                    .try_for_each(|(t, step)| band.add_rows(t, &step[p].0, &step[p].1, &mut yp));
                if res.is_ok() {
                    res = band.finish(&mut yp);
                }
                if let Err(e) = res {
                    first = Some(first.map_or(e.row * d + p, |r| r.min(e.row * d + p)));
                }
                per_axis.push((band, yp));
            }
            prop_assert_eq!(got, first.map_or(Ok(()), |row| Err(NotPositiveDefinite { row })));
            if got.is_ok() {
                lanes.invert_backward(&mut y);
                let bits = |v: f64| v.to_bits();
                for (p, (band, yp)) in per_axis.iter_mut().enumerate() {
                    band.invert_backward(yp, |_, _, _| {});
                    for t in 0..len {
                        prop_assert_eq!(bits(y[t * d + p]), bits(yp[t]));
                        for s in t..(t + nb).min(len) {
                            prop_assert_eq!(bits(lanes.get(t, s, p)), bits(band.get(t, s)));
                        }
                    }
                }
            }
        }
    }
}
