//! Trajectory retrieval, eq. (19)-(20), by a banded QR of the whitened
//! system (footnote 5) and selected inversion.

use crate::banded::{filled, overwritten, zeros, BandSpd, NotPositiveDefinite};
use crate::lanes::LaneBand;
use crate::phi::Phi;
use crate::TrajectoryError;
use gauss::{GaussError, Gaussian, GaussianView, NbDeriv};
use nalgebra::DMatrix;

mod anchors;
pub use anchors::{Anchors, PositionPrior, PIN};

/// The whitened rows of every state and border case, precomputed and
/// validated once from the emissions (footnote 5).
///
/// For state `i` and `m` kept derivative blocks, with `C_m` the local
/// operator of eq. (12) and `L L'` the Cholesky factorisation of the leading
/// `mD x mD` sub-block of `Sigma_i` (conventions section 4's border rule), it stores
/// `R_{i,m}` and `Q' L^-1 mu_{i,m}` for the QR factorisation
/// `L^-1 C_m = Q R_{i,m}` (`Q' L^-1` whitens as well as `L^-1`, and makes the
/// rows upper triangular). Step `t` contributes these rows, acting on
/// `x_t .. x_{t+m-1}`, to the least-squares problem whose normal equations
/// are eq. (19), never formed.
#[derive(Debug, Clone, PartialEq)]
pub struct Retriever {
    phi: Phi,
    num_states: usize,
    /// `[(i * nb_deriv + m - 1)]`: `mD x mD` row-major.
    rows: Vec<Vec<f64>>,
    /// `[(i * nb_deriv + m - 1)]`: `mD` values.
    rhs: Vec<Vec<f64>>,
    /// The same rows split per axis, when no row couples two axes.
    axes: Option<AxisRows>,
}

/// The whitened rows of [`Retriever`] one axis at a time, for emissions
/// whose rows couple no two axes (every covariance block-diagonal per axis,
/// e.g. diagonal): the `TD`-column problem is then `D` independent
/// `T`-column problems of half-bandwidth `nb_deriv - 1` instead of
/// `nb_deriv D - 1`, and the entries between axes are zero.
///
/// Solving them apart does the same arithmetic on the nonzero entries in the
/// same order as the coupled elimination (whose other terms are exact zeros),
/// so the results are the same bits.
#[derive(Debug, Clone, PartialEq)]
struct AxisRows {
    /// `[(i * nb_deriv + m - 1) * D + p]`: the `m x m` rows of axis `p`,
    /// row-major (the entries `(k D + p, l D + p)` of the coupled rows).
    rows: Vec<Vec<f64>>,
    /// The matching `m` values of the right-hand side.
    rhs: Vec<Vec<f64>>,
}

/// Buffers for [`Retriever::set_state`] of a retriever with operator `Phi`:
/// the local operators `C_m` of eq. (12) and room for one state's rows.
#[derive(Debug, Clone, PartialEq)]
pub struct StateScratch {
    phi: Phi,
    /// `C_m`, `mD x mD` row-major, at `[m - 1]`.
    locals: Vec<Vec<f64>>,
    chol: Vec<f64>,
    rows: Vec<f64>,
    rhs: Vec<f64>,
}

impl StateScratch {
    /// Buffers for retrievers of operator `phi`.
    pub fn new(phi: &Phi) -> Self {
        let e = phi.position_dim() * phi.nb_deriv();
        StateScratch {
            phi: *phi,
            locals: (1..=phi.nb_deriv())
                .map(|m| phi.local(m).transpose().as_slice().to_vec())
                .collect(),
            chol: vec![0.0; e * e],
            rows: vec![0.0; e * e],
            rhs: vec![0.0; e],
        }
    }
}

impl Retriever {
    /// Validates the emissions (dimension `E = D * nb_deriv`, position block
    /// first, conventions section 1) and precomputes the whitened rows of every
    /// border case.
    ///
    /// # Errors
    /// [`TrajectoryError::NoEmissions`], [`TrajectoryError::NbDeriv`],
    /// [`TrajectoryError::Dt`], [`TrajectoryError::EmissionDim`],
    /// [`TrajectoryError::Emission`] when a marginal covariance is not
    /// numerically positive definite.
    pub fn new<G: GaussianView>(
        emissions: &[G],
        nb_deriv: usize,
        dt: f64,
    ) -> Result<Self, TrajectoryError> {
        let nb_deriv = NbDeriv::new(nb_deriv)?.get();
        if emissions.is_empty() {
            return Err(TrajectoryError::NoEmissions);
        }
        let fail = |index| move |source| TrajectoryError::Emission { index, source };
        let emissions = emissions
            .iter()
            .enumerate()
            .map(|(i, g)| Gaussian::new(g.view_mean(), g.view_cov()).map_err(fail(i)))
            .collect::<Result<Vec<_>, _>>()?;
        let e = emissions[0].dim();
        if e % nb_deriv != 0 {
            return Err(TrajectoryError::EmissionDim {
                index: 0,
                expected: nb_deriv * (e / nb_deriv).max(1),
                found: e,
            });
        }
        let d = e / nb_deriv;
        let phi = Phi::new(d, nb_deriv, dt)?;
        if let Some(index) = emissions.iter().position(|g| g.dim() != e) {
            return Err(TrajectoryError::EmissionDim {
                index,
                expected: e,
                found: emissions[index].dim(),
            });
        }
        let sizes = (0..emissions.len()).flat_map(|_| 1..=nb_deriv);
        let rows: Vec<Vec<f64>> = sizes.clone().map(|m| vec![0.0; m * d * m * d]).collect();
        let rhs: Vec<Vec<f64>> = sizes.map(|m| vec![0.0; m * d]).collect();
        // The per-axis rows, kept while no state's rows couple two axes.
        let axes = (d > 1).then(|| AxisRows {
            rows: rows
                .iter()
                .flat_map(|r| (0..d).map(move |_| vec![0.0; r.len() / (d * d)]))
                .collect(),
            rhs: rhs
                .iter()
                .flat_map(|b| (0..d).map(move |_| vec![0.0; b.len() / d]))
                .collect(),
        });
        let mut retriever = Retriever {
            phi,
            num_states: emissions.len(),
            rows,
            rhs,
            axes,
        };
        let mut scratch = StateScratch::new(&phi);
        for (index, g) in emissions.iter().enumerate() {
            let cov = g.cov().transpose();
            retriever.set_state(index, g.mean().as_slice(), cov.as_slice(), &mut scratch)?;
        }
        Ok(retriever)
    }

    /// Replaces state `index`'s Gaussian by `N(mean, cov)` (`E` values and
    /// `E x E` row-major, its lower triangle read), recomputing its whitened
    /// rows in place: no allocation (the online re-plan for new task
    /// frames). Rows that couple two axes end the per-axis solve for every
    /// state (the coupled one gives the same numbers).
    ///
    /// # Errors
    /// [`TrajectoryError::StateOutOfRange`], [`TrajectoryError::Emission`]
    /// (sizes, a leading block not positive definite, rows not finite),
    /// [`TrajectoryError::MeanOverflow`]; the state's rows are then
    /// unspecified (rebuild or replace the retriever).
    pub fn set_state(
        &mut self,
        index: usize,
        mean: &[f64],
        cov: &[f64],
        scratch: &mut StateScratch,
    ) -> Result<(), TrajectoryError> {
        let (d, nb) = (self.phi.position_dim(), self.phi.nb_deriv());
        let e = d * nb;
        if index >= self.num_states {
            return Err(TrajectoryError::StateOutOfRange {
                step: 0,
                state: index,
                k: self.num_states,
            });
        }
        let fail = |source| TrajectoryError::Emission { index, source };
        if mean.len() != e || cov.len() != e * e || scratch.phi != self.phi {
            return Err(fail(GaussError::Dimension {
                expected: e,
                found: mean.len(),
            }));
        }
        if mean.iter().chain(cov).any(|v| !v.is_finite()) {
            return Err(fail(GaussError::NonFinite));
        }
        for m in 1..=nb {
            let md = m * d;
            let (l, a, b) = (
                &mut scratch.chol[..md * md],
                &mut scratch.rows[..md * md],
                &mut scratch.rhs[..md],
            );
            for r in 0..md {
                l[r * md..(r + 1) * md].copy_from_slice(&cov[r * e..r * e + md]);
            }
            gauss::dense::cholesky_in_place(l, md).map_err(fail)?;
            a.copy_from_slice(&scratch.locals[m - 1]);
            b.copy_from_slice(&mean[..md]);
            gauss::dense::solve_lower_in_place(l, md, a, md).map_err(fail)?;
            gauss::dense::solve_lower_in_place(l, md, b, 1).map_err(fail)?;
            gauss::dense::qr_in_place(a, md, b).map_err(fail)?;
            if a.iter().any(|v| !v.is_finite()) {
                return Err(fail(GaussError::NonFinite));
            }
            if b.iter().any(|v| !v.is_finite()) {
                return Err(TrajectoryError::MeanOverflow { index });
            }
            self.store_rows(index * nb + m - 1, a, b);
        }
        Ok(())
    }

    /// Stores the whitened rows `a` (`md x md`, row-major) and their
    /// right-hand side `b` (`md`) at `idx` (state `i`, `m` blocks: `i *
    /// nb_deriv + m - 1`), and each axis's part while no rows couple two
    /// axes.
    fn store_rows(&mut self, idx: usize, a: &[f64], b: &[f64]) {
        let (d, md) = (self.phi.position_dim(), b.len());
        self.rows[idx].copy_from_slice(a);
        self.rhs[idx].copy_from_slice(b);
        let coupled = (0..md * md).any(|i| (i / md) % d != (i % md) % d && a[i] != 0.0);
        if coupled {
            self.axes = None;
        }
        if let Some(axes) = &mut self.axes {
            for p in 0..d {
                let (rows, rhs) = (&mut axes.rows[idx * d + p], &mut axes.rhs[idx * d + p]);
                for (k, i) in (0..md * md)
                    .filter(|&i| (i / md) % d == p && (i % md) % d == p)
                    .enumerate()
                {
                    rows[k] = a[i];
                }
                for (k, i) in (0..md).filter(|&i| i % d == p).enumerate() {
                    rhs[k] = b[i];
                }
            }
        }
    }

    /// The operator `Phi` (dimension, `nb_deriv`, `dt`).
    pub fn phi(&self) -> &Phi {
        &self.phi
    }

    /// Number of states `K`.
    pub fn num_states(&self) -> usize {
        self.num_states
    }

    /// Position dimension `D`.
    pub fn position_dim(&self) -> usize {
        self.phi.position_dim()
    }

    /// Most likely trajectory for the state sequence `states` (eq. 19) and
    /// its covariance `scale * (Phi' W Phi)^-1` (eq. 20), conventions section 4.
    ///
    /// # Errors
    /// [`TrajectoryError::EmptyStates`], [`TrajectoryError::StateOutOfRange`],
    /// [`TrajectoryError::Scale`], [`TrajectoryError::NotPositiveDefinite`],
    /// [`TrajectoryError::NonFinite`].
    pub fn retrieve(&self, states: &[usize], scale: f64) -> Result<Trajectory, TrajectoryError> {
        let mut out = Trajectory::default();
        self.retrieve_into(states, scale, &mut out)?;
        Ok(out)
    }

    /// [`Self::retrieve`] into `out`, reusing its storage: no allocation
    /// once `out` has held a trajectory at least as long.
    ///
    /// # Errors
    /// As [`Self::retrieve`]; `out` is then unspecified (but safe to reuse).
    pub fn retrieve_into(
        &self,
        states: &[usize],
        scale: f64,
        out: &mut Trajectory,
    ) -> Result<(), TrajectoryError> {
        self.check_request(states, scale)?;
        out.prepare(self.phi, states.len(), scale);
        match &self.axes {
            Some(axes) => self.solve_axes(axes, states, out)?,
            None => self.solve_coupled(states, out)?,
        }
        let d = self.phi.position_dim();
        if all_finite(&out.x) && all_finite(&out.sigma_x) {
            return Ok(());
        }
        if let Some(i) = out.x.iter().position(|v| !v.is_finite()) {
            return Err(TrajectoryError::NonFinite {
                what: "x_hat",
                step: i / d,
            });
        }
        if let Some(i) = out.sigma_x.iter().position(|v| !v.is_finite()) {
            return Err(TrajectoryError::NonFinite {
                what: "Sigma^x",
                step: i / (d * d),
            });
        }
        Ok(())
    }

    /// A positive finite `scale` and a state sequence of at least one
    /// step, every state one of this retriever's.
    fn check_request(&self, states: &[usize], scale: f64) -> Result<(), TrajectoryError> {
        if !(scale > 0.0 && scale.is_finite()) {
            return Err(TrajectoryError::Scale(scale));
        }
        if states.is_empty() {
            return Err(TrajectoryError::EmptyStates);
        }
        if let Some((step, &state)) = states
            .iter()
            .enumerate()
            .find(|(_, &s)| s >= self.num_states)
        {
            return Err(TrajectoryError::StateOutOfRange {
                step,
                state,
                k: self.num_states,
            });
        }
        Ok(())
    }

    /// Eq. (19)-(20) on the whole `TD`-column system: `out.x`, `out.zeta`,
    /// `out.sigma_x` and the band of the covariance in `out.band`.
    fn solve_coupled(&self, states: &[usize], out: &mut Trajectory) -> Result<(), TrajectoryError> {
        out.separable = false;
        let scale = out.scale;
        let (d, nb) = (self.phi.position_dim(), self.phi.nb_deriv());
        let len = states.len();
        let n = len * d;
        let w = nb * d - 1;

        // R of the whitened T*Phi (R'R = Phi' W Phi) and Q' T*mu_s, step by
        // step over a sliding window (footnote 5).
        let band = &mut out.band;
        band.reset(n, w, d);
        zeros(&mut out.x, n);
        let rank = |e: NotPositiveDefinite| not_positive_definite(e.row, d);
        for (t, &s) in states.iter().enumerate() {
            let i = s * nb + self.phi.kept(t, len) - 1;
            band.add_rows(t * d, &self.rows[i], &self.rhs[i], &mut out.x)
                .map_err(rank)?;
        }
        band.finish(&mut out.x).map_err(rank)?;
        // Back substitution, selected inversion and the position
        // covariances in one backward pass: step t is final once row t*D is
        // done.
        // Every block is written below, and every row of zeta_hat.
        overwritten(&mut out.sigma_x, len * d * d);
        let sigma_x = &mut out.sigma_x;
        band.invert_backward(
            &mut out.x,
            #[inline(always)]
            |i, z, _| {
                if i % d == 0 {
                    let t = i / d;
                    z.scaled_block(i, d, scale, &mut sigma_x[t * d * d..(t + 1) * d * d]);
                }
            },
        );
        let e = self.phi.emission_dim();
        overwritten(&mut out.zeta, len * e);
        self.phi.apply_rows(&out.x, len, &mut out.zeta);
        Ok(())
    }

    /// Eq. (19)-(20) for every axis at once ([`AxisRows`], [`LaneBand`]):
    /// the axes' bands in `out.lanes`, `out.x` and `out.sigma_x` (the
    /// entries between axes are zero), then `zeta_hat`.
    fn solve_axes(
        &self,
        axes: &AxisRows,
        states: &[usize],
        out: &mut Trajectory,
    ) -> Result<(), TrajectoryError> {
        let (d, nb) = (self.phi.position_dim(), self.phi.nb_deriv());
        let len = states.len();
        out.separable = true;
        out.lanes.reset(len, nb, d);
        zeros(&mut out.x, len * d);
        let rank = |e: NotPositiveDefinite| not_positive_definite(e.row, d);
        for (t, &s) in states.iter().enumerate() {
            let m = self.phi.kept(t, len);
            let i = (s * nb + m - 1) * d;
            out.lanes.add_rows(t, m, &mut out.x, |p| {
                (&axes.rows[i + p][..], &axes.rhs[i + p][..])
            });
        }
        out.lanes.finish().map_err(rank)?;
        out.lanes.invert_backward(&mut out.x);
        let (e, scale) = (self.phi.emission_dim(), out.scale);
        // The coupled elimination leaves -0.0 between axes.
        filled(&mut out.sigma_x, len * d * d, -0.0);
        for (t, block) in out.sigma_x.chunks_exact_mut(d * d).enumerate() {
            for p in 0..d {
                block[p * d + p] = scale * out.lanes.get(t, t, p);
            }
        }
        overwritten(&mut out.zeta, len * e);
        self.phi.apply_rows(&out.x, len, &mut out.zeta);
        Ok(())
    }
}

/// Whether every value is finite: the exponent bits of none all ones, a
/// test without early exit that the compiler vectorises.
fn all_finite(v: &[f64]) -> bool {
    const EXP: u64 = 0x7ff0_0000_0000_0000;
    v.iter()
        .fold(0u64, |acc, x| acc | u64::from(x.to_bits() & EXP == EXP))
        == 0
}

/// The error of a zero or non-finite diagonal at row `row` of `R`.
fn not_positive_definite(row: usize, d: usize) -> TrajectoryError {
    TrajectoryError::NotPositiveDefinite { step: row / d, row }
}

/// A retrieved trajectory distribution `N(x_hat, scale (Phi' W Phi)^-1)`
/// (eq. 19-20): per step `zeta_hat_t` and the position covariance
/// `Sigma^x_t`, plus the band of the covariance.
#[derive(Debug, Clone, Default)]
pub struct Trajectory {
    d: usize,
    nb_deriv: usize,
    len: usize,
    scale: f64,
    /// `x_hat`, `len x D` row-major.
    x: Vec<f64>,
    /// `zeta_hat`, `len x E` row-major.
    zeta: Vec<f64>,
    /// `Sigma^x_t`, `len x (D x D)` row-major.
    sigma_x: Vec<f64>,
    /// The band of `(Phi' W Phi)^-1` (unscaled), after a coupled retrieval.
    band: BandSpd,
    /// Whether the last retrieval went axis by axis ([`AxisRows`]).
    separable: bool,
    /// Then the bands of the axes' `(Phi' W Phi)^-1` (unscaled).
    lanes: LaneBand,
}

/// Equal when the distributions held are (the workspace is not compared).
impl PartialEq for Trajectory {
    fn eq(&self, other: &Self) -> bool {
        let same_band = match (self.separable, other.separable) {
            (false, false) => self.band == other.band,
            (true, true) => self.lanes == other.lanes,
            _ => false,
        };
        same_band
            && (self.d, self.nb_deriv, self.len) == (other.d, other.nb_deriv, other.len)
            && self.scale == other.scale
            && (&self.x, &self.zeta, &self.sigma_x) == (&other.x, &other.zeta, &other.sigma_x)
    }
}

impl Trajectory {
    /// Storage for trajectories of up to `len` steps of `phi`, so that
    /// [`Retriever::retrieve_into`] then allocates nothing.
    ///
    /// # Errors
    /// [`TrajectoryError::Allocation`] when that much memory is not available.
    pub fn with_capacity(phi: &Phi, len: usize) -> Result<Self, TrajectoryError> {
        let (d, e) = (phi.position_dim(), phi.emission_dim());
        let fail = TrajectoryError::Allocation { steps: len };
        let mut out = Trajectory {
            d,
            nb_deriv: phi.nb_deriv(),
            scale: 1.0,
            ..Trajectory::default()
        };
        let n = len.checked_mul(d).ok_or(fail.clone())?;
        out.band.try_reserve(n, e - 1).ok_or(fail.clone())?;
        // Axis by axis ([`AxisRows`]): D bands of half-bandwidth nb_deriv - 1.
        if d > 1 {
            out.lanes
                .try_reserve(len, phi.nb_deriv(), d)
                .ok_or(fail.clone())?;
        }
        for (v, per_step) in [
            (&mut out.x, d),
            (&mut out.zeta, e),
            (&mut out.sigma_x, d * d),
        ] {
            let need = len.checked_mul(per_step).ok_or(fail.clone())?;
            v.try_reserve_exact(need).map_err(|_| fail.clone())?;
        }
        Ok(out)
    }

    fn prepare(&mut self, phi: Phi, len: usize, scale: f64) {
        self.d = phi.position_dim();
        self.nb_deriv = phi.nb_deriv();
        self.len = len;
        self.scale = scale;
    }

    /// Number of steps `T`.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the trajectory has no step (only before a first retrieval).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Position dimension `D`.
    pub fn position_dim(&self) -> usize {
        self.d
    }

    /// Derivative blocks per observation.
    pub fn nb_deriv(&self) -> usize {
        self.nb_deriv
    }

    /// Observation dimension `E = D * nb_deriv`.
    pub fn emission_dim(&self) -> usize {
        self.d * self.nb_deriv
    }

    /// The covariance scale `sigma` of eq. (20).
    pub fn scale(&self) -> f64 {
        self.scale
    }

    /// `x_hat` of eq. (19): `T` rows of `D` positions, row-major.
    pub fn positions(&self) -> &[f64] {
        &self.x
    }

    /// `zeta_hat_t = (Phi x_hat)_t` for every step: `T` rows of `E` values
    /// `[x, dx, ddx]`, row-major, with the derivatives not defined at the
    /// end set to 0 (conventions section 4).
    pub fn zeta_hat(&self) -> &[f64] {
        &self.zeta
    }

    /// The position covariances `Sigma^x_t`: `T` blocks of `D x D`,
    /// each row-major.
    pub fn position_covariances(&self) -> &[f64] {
        &self.sigma_x
    }

    /// `zeta_hat_t` (`E` values).
    ///
    /// # Errors
    /// [`TrajectoryError::Index`] for `t >= T`.
    pub fn zeta_row(&self, t: usize) -> Result<&[f64], TrajectoryError> {
        self.check_step(t)?;
        let e = self.emission_dim();
        Ok(&self.zeta[t * e..(t + 1) * e])
    }

    /// `Sigma^x_t`, `D x D` row-major.
    ///
    /// # Errors
    /// [`TrajectoryError::Index`] for `t >= T`.
    pub fn position_cov(&self, t: usize) -> Result<&[f64], TrajectoryError> {
        self.check_step(t)?;
        let dd = self.d * self.d;
        Ok(&self.sigma_x[t * dd..(t + 1) * dd])
    }

    /// The covariance block `Cov(x_t, x_{t+j})` (`D x D`) of eq. (20), for
    /// `j < nb_deriv` (the band of the inverse, from selected inversion).
    ///
    /// # Errors
    /// [`TrajectoryError::Index`] when `t + j >= T` or `j >= nb_deriv`.
    pub fn cov_block(&self, t: usize, j: usize) -> Result<DMatrix<f64>, TrajectoryError> {
        if j >= self.nb_deriv {
            return Err(TrajectoryError::Index {
                what: "lag j (band of the covariance)",
                index: j,
                len: self.nb_deriv,
            });
        }
        self.check_step(t.saturating_add(j))?;
        let d = self.d;
        Ok(DMatrix::from_fn(d, d, |p, q| {
            self.scale * self.band_get(t * d + p, (t + j) * d + q)
        }))
    }

    /// Entry `(i, j)` of the band of `(Phi' W Phi)^-1` (unscaled); entries
    /// between axes of an axis-by-axis retrieval are zero (-0.0, as the
    /// coupled elimination leaves them).
    fn band_get(&self, i: usize, j: usize) -> f64 {
        let d = self.d;
        if !self.separable {
            self.band.get(i, j)
        } else if i % d != j % d {
            -0.0
        } else {
            self.lanes.get(i / d, j / d, i % d)
        }
    }

    fn check_step(&self, t: usize) -> Result<(), TrajectoryError> {
        if t >= self.len {
            return Err(TrajectoryError::Index {
                what: "step t",
                index: t,
                len: self.len,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gauss::proptest::spd;
    use proptest::collection::vec;
    use proptest::prelude::*;

    /// Emissions over `D` axes whose covariances are block-diagonal per axis
    /// (`axis[i][p]`: the `nb x nb` covariance of axis `p` in state `i`),
    /// with derivative block `k` scaled by `dt^-k`, or not (ill-conditioned).
    fn per_axis_model(
        d: usize,
        nb: usize,
        dt: f64,
        scaled: bool,
        axis: &[Vec<DMatrix<f64>>],
        means: &[f64],
    ) -> Vec<Gaussian> {
        let e = d * nb;
        let s = |k: usize| if scaled { 0.1 / dt.powi(k as i32) } else { 0.3 };
        axis.iter()
            .enumerate()
            .map(|(i, covs)| {
                let cov = DMatrix::from_fn(e, e, |r, c| {
                    let (p, q) = (r % d, c % d);
                    if p == q {
                        covs[p][(r / d, c / d)] * s(r / d) * s(c / d)
                    } else {
                        0.0
                    }
                });
                let mean = nalgebra::DVector::from_fn(e, |r, _| {
                    means[(i * e + r) % means.len()] * s(r / d)
                });
                Gaussian::new(mean, cov).unwrap()
            })
            .collect()
    }

    fn bits(t: &Trajectory) -> Vec<u64> {
        let mut v: Vec<f64> = [t.positions(), t.zeta_hat(), t.position_covariances()].concat();
        for s in 0..t.len() {
            for j in 0..t.nb_deriv().min(t.len() - s) {
                v.extend(t.cov_block(s, j).unwrap().iter());
            }
        }
        v.iter().map(|x| x.to_bits()).collect()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn axis_by_axis_gives_the_bits_of_the_coupled_qr(
            (d, nb, covs) in (2usize..=6, 1usize..=3, 1usize..=3).prop_flat_map(|(d, nb, k)| {
                (Just(d), Just(nb), vec(vec(spd(nb, 0.05), d), k))
            }),
            means in vec(-10.0f64..10.0, 1..30),
            dt in prop_oneof![Just(0.002f64), 0.002f64..0.2],
            scaled in any::<bool>(),
            states in vec(0usize..3, 1..60),
            scale in 0.1f64..10.0,
        ) {
            let emissions = per_axis_model(d, nb, dt, scaled, &covs, &means);
            let states: Vec<usize> = states.iter().map(|s| s % covs.len()).collect();
            let r = Retriever::new(&emissions, nb, dt).unwrap();
            prop_assert!(r.axes.is_some());
            let coupled = Retriever { axes: None, ..r.clone() };
            let (a, b) = (r.retrieve(&states, scale), coupled.retrieve(&states, scale));
            prop_assert_eq!(a.is_ok(), b.is_ok());
            if let (Ok(a), Ok(b)) = (a, b) {
                prop_assert!(a.separable && !b.separable);
                prop_assert_eq!(bits(&a), bits(&b));
                // Reused storage, across both paths.
                let mut out = Trajectory::with_capacity(r.phi(), 3).unwrap();
                for rr in [&r, &coupled, &r] {
                    rr.retrieve_into(&states, scale, &mut out).unwrap();
                    prop_assert_eq!(bits(&out), bits(&a));
                }
                prop_assert_eq!(&out, &a);
                prop_assert_ne!(&out, &b);
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// A state set in place gives the bits of a retriever built anew
        /// (which sets every state the same way), whether the new
        /// Gaussians couple the axes or not.
        #[test]
        fn a_state_set_in_place_is_a_state_built_anew(
            (d, nb, covs, new) in (2usize..=3, 1usize..=3).prop_flat_map(|(d, nb)| {
                (Just(d), Just(nb), vec(vec(spd(nb, 0.05), d), 2), vec(spd(d * nb, 0.05), 2))
            }),
            means in vec(-1.0f64..1.0, 12),
            couple in any::<bool>(),
            states in vec(0usize..2, 1..40),
        ) {
            let dt = 0.05;
            let old = per_axis_model(d, nb, dt, true, &covs, &means);
            let e = d * nb;
            let replaced: Vec<Gaussian> = if couple {
                new.iter()
                    .enumerate()
                    .map(|(i, c)| {
                        let mean = nalgebra::DVector::from_fn(e, |r, _| means[(i + r) % 12]);
                        Gaussian::new(mean, c.clone()).unwrap()
                    })
                    .collect()
            } else {
                per_axis_model(d, nb, dt, true, &covs, &means[3..])
            };
            let mut r = Retriever::new(&old, nb, dt).unwrap();
            let mut scratch = StateScratch::new(r.phi());
            for (i, g) in replaced.iter().enumerate() {
                let cov: Vec<f64> = g.cov().transpose().as_slice().to_vec();
                r.set_state(i, g.mean().as_slice(), &cov, &mut scratch).unwrap();
            }
            let fresh = Retriever::new(&replaced, nb, dt).unwrap();
            prop_assert_eq!(r.axes.is_some(), fresh.axes.is_some());
            let (a, b) = (r.retrieve(&states, 1.0), fresh.retrieve(&states, 1.0));
            prop_assert_eq!(a.is_ok(), b.is_ok());
            if let (Ok(a), Ok(b)) = (a, b) {
                prop_assert_eq!(a.zeta_hat(), b.zeta_hat());
                prop_assert_eq!(a.position_covariances(), b.position_covariances());
            }
        }
    }

    #[test]
    fn set_state_refuses_what_it_cannot_use() {
        let mut r = model();
        let mut scratch = StateScratch::new(r.phi());
        let cov = [0.01, 0.0, 0.0, 1.0];
        assert!(matches!(
            r.set_state(2, &[0.0, 0.0], &cov, &mut scratch),
            Err(TrajectoryError::StateOutOfRange { state: 2, .. })
        ));
        assert!(r.set_state(0, &[0.0], &cov, &mut scratch).is_err());
        let e = r
            .set_state(1, &[0.0, 0.0], &[-1.0, 0.0, 0.0, 1.0], &mut scratch)
            .unwrap_err();
        assert!(
            matches!(e, TrajectoryError::Emission { index: 1, .. }),
            "{e}"
        );
        let other = StateScratch::new(&Phi::new(1, 2, 0.2).unwrap());
        assert!(r
            .set_state(0, &[0.0, 0.0], &cov, &mut other.clone())
            .is_err());
    }

    #[test]
    fn coupled_axes_are_not_split() {
        let cov = [1.0, 0.1, 0.0, 0.1, 1.0, 0.0, 0.0, 0.0, 1.0];
        let g = Gaussian::from_slices(&[0.0; 3], &cov).unwrap();
        let diag = Gaussian::from_slices(&[0.0; 3], &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0])
            .unwrap();
        // D = 3, nb_deriv = 1: axes 0 and 1 correlated in the first state.
        assert!(Retriever::new(&[diag.clone(), g], 1, 0.1)
            .unwrap()
            .axes
            .is_none());
        assert!(Retriever::new(std::slice::from_ref(&diag), 1, 0.1)
            .unwrap()
            .axes
            .is_some());
        // D = 1: nothing to split.
        assert!(Retriever::new(&[diag], 3, 0.1).unwrap().axes.is_none());
    }

    fn model() -> Retriever {
        let g0 = Gaussian::from_slices(&[0.0, 0.0], &[0.01, 0.0, 0.0, 1.0]).unwrap();
        let g1 = Gaussian::from_slices(&[1.0, 0.0], &[0.01, 0.002, 0.002, 1.0]).unwrap();
        Retriever::new(&[g0, g1], 2, 0.1).unwrap()
    }

    #[test]
    fn bad_input_is_refused() {
        let r = model();
        assert_eq!(r.retrieve(&[], 1.0), Err(TrajectoryError::EmptyStates));
        assert_eq!(
            r.retrieve(&[0, 1, 2], 1.0).unwrap_err().to_string(),
            "states[2]: state 2 out of range (K = 2)"
        );
        for s in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(matches!(
                r.retrieve(&[0], s),
                Err(TrajectoryError::Scale(_))
            ));
        }
        let g = Gaussian::from_slices(&[0.0; 3], &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0])
            .unwrap();
        assert!(matches!(
            Retriever::new(std::slice::from_ref(&g), 2, 0.1),
            Err(TrajectoryError::EmissionDim { index: 0, .. })
        ));
        assert!(matches!(
            Retriever::new(&[g], 3, -0.1),
            Err(TrajectoryError::Dt(_))
        ));
        assert_eq!(
            Retriever::new::<Gaussian>(&[], 1, 0.1),
            Err(TrajectoryError::NoEmissions)
        );
        let t = r.retrieve(&[0, 1], 1.0).unwrap();
        assert!(t.zeta_row(2).is_err());
        assert!(t.cov_block(1, 1).is_err());
        assert!(t.cov_block(0, 2).is_err());
        assert!(t.cov_block(usize::MAX, 1).is_err());
    }

    #[test]
    fn tracks_the_state_means_and_scales_the_covariance() {
        let r = model();
        let states: Vec<usize> = (0..40).map(|t| usize::from(t >= 20)).collect();
        let a = r.retrieve(&states, 1.0).unwrap();
        let b = r.retrieve(&states, 2.5).unwrap();
        assert_eq!(a.zeta_hat(), b.zeta_hat());
        assert!(a.positions()[0].abs() < 0.05);
        assert!((a.positions()[39] - 1.0).abs() < 0.05);
        for t in 0..40 {
            let (ca, cb) = (a.position_cov(t).unwrap()[0], b.position_cov(t).unwrap()[0]);
            assert!(ca > 0.0 && ca < 0.01);
            assert!((cb - 2.5 * ca).abs() <= 1e-14 * cb);
            assert_eq!(ca, a.cov_block(t, 0).unwrap()[(0, 0)]);
        }
        // Border rule: no velocity at the last step.
        assert_eq!(a.zeta_row(39).unwrap()[1], 0.0);
        assert_ne!(a.zeta_row(38).unwrap()[1], 0.0);
    }
}
