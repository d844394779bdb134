//! Gaussian mixture regression: a GMM over `[u, y]` conditioned on `u`
//! (Rozo et al. 2016, eq. 5-9).

use crate::gmm::Gmm;
use crate::scratch::{packed_lower_rows, whitened_norm_sq, Scratch};
use crate::GaussError;
use crate::LogSumExp;

/// One component, precomputed for conditioning.
#[derive(Debug, Clone, PartialEq)]
struct Component {
    log_weight: f64,
    mu_u: Vec<f64>,
    /// Lower Cholesky factor of `Sigma^U`, its rows packed (`packed_lower_rows`).
    chol_u: Vec<f64>,
    /// `ln N` normaliser of the input marginal.
    log_norm_u: f64,
    mu_y: Vec<f64>,
    /// `Sigma^{YU} (Sigma^U)^-1`, row-major `p x m` (eq. 7).
    gain: Vec<f64>,
    /// `Sigma^Y - Sigma^{YU} (Sigma^U)^-1 Sigma^{UY}`, row-major `p x p` (eq. 8).
    cond_cov: Vec<f64>,
}

/// A GMM over `[u, y]` (input first) ready to be conditioned on `u`.
///
/// ```
/// use gauss::{gmm::Gmm, gmr::Gmr, Gaussian};
/// let joint = Gaussian::from_slices(&[0.0, 2.0], &[1.0, 0.5, 0.5, 1.0])?;
/// let gmr = Gmr::new(&Gmm::new(vec![1.0], vec![joint])?, 1)?;
/// let (mu, var) = gmr.condition_scalar(&[1.0])?;
/// assert!((mu - 2.5).abs() < 1e-12 && (var - 0.75).abs() < 1e-12);
/// # Ok::<(), gauss::GaussError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Gmr {
    input_dim: usize,
    output_dim: usize,
    components: Vec<Component>,
}

impl Gmr {
    /// Precomputes the conditioning of `gmm` on its first `input_dim`
    /// components.
    ///
    /// # Errors
    /// [`GaussError::Dimension`] unless `1 <= input_dim < gmm.dim()`.
    pub fn new(gmm: &Gmm, input_dim: usize) -> Result<Self, GaussError> {
        let n = gmm.dim();
        if input_dim == 0 || input_dim >= n {
            return Err(GaussError::Dimension {
                expected: n - 1,
                found: input_dim,
            });
        }
        let m = input_dim;
        let p = n - m;
        let mut components = Vec::with_capacity(gmm.len());
        for (g, &lw) in gmm.components().iter().zip(gmm.log_weights()) {
            let marginal_u = g.marginal(&(0..m).collect::<Vec<_>>())?;
            let cov = g.cov();
            let s_uu = cov.view((0, 0), (m, m)).into_owned();
            let s_yu = cov.view((m, 0), (p, m)).into_owned();
            let s_yy = cov.view((m, m), (p, p)).into_owned();
            let chol = nalgebra::Cholesky::new(s_uu).ok_or(GaussError::NotPositiveDefinite)?;
            let gain = chol.solve(&s_yu.transpose()).transpose(); // p x m
            let cond = &s_yy - &gain * s_yu.transpose();
            let cond = (&cond + cond.transpose()) * 0.5;
            if nalgebra::Cholesky::new(cond.clone()).is_none() {
                return Err(GaussError::NotPositiveDefinite);
            }
            let l = marginal_u.cholesky_factor();
            components.push(Component {
                log_weight: lw,
                mu_u: marginal_u.mean().iter().copied().collect(),
                chol_u: packed_lower_rows(m, |i, k| l[(i, k)]),
                log_norm_u: marginal_u.log_normalizer(),
                mu_y: g.mean().iter().skip(m).copied().collect(),
                gain: (0..p * m).map(|i| gain[(i / m, i % m)]).collect(),
                cond_cov: (0..p * p).map(|i| cond[(i / p, i % p)]).collect(),
            });
        }
        Ok(Gmr {
            input_dim: m,
            output_dim: p,
            components,
        })
    }

    /// Dimension of the input `u`.
    pub fn input_dim(&self) -> usize {
        self.input_dim
    }

    /// Dimension of the output `y`.
    pub fn output_dim(&self) -> usize {
        self.output_dim
    }

    /// `ln(pi_j N(u | mu^U_j, Sigma^U_j))`, the unnormalised log of eq. (9).
    fn log_gate(&self, c: &Component, u: &[f64]) -> f64 {
        let m = self.input_dim;
        let quad = whitened_norm_sq(u, &c.mu_u, m, &c.chol_u);
        c.log_weight + c.log_norm_u - 0.5 * quad
    }

    /// Row `r` of `mu~_j(u) = mu^Y_j + Sigma^{YU}_j (Sigma^U_j)^-1 (u - mu^U_j)` (eq. 7).
    fn cond_mean(&self, c: &Component, u: &[f64], r: usize) -> f64 {
        let m = self.input_dim;
        let gain = &c.gain[r * m..(r + 1) * m];
        c.mu_y[r]
            + gain
                .iter()
                .zip(u.iter().zip(&c.mu_u))
                .map(|(g, (x, mu))| g * (x - mu))
                .sum::<f64>()
    }

    fn check_input(&self, u: &[f64]) -> Result<(), GaussError> {
        if u.len() != self.input_dim {
            return Err(GaussError::Dimension {
                expected: self.input_dim,
                found: u.len(),
            });
        }
        if u.iter().any(|x| !x.is_finite()) {
            return Err(GaussError::NonFinite);
        }
        Ok(())
    }

    /// The responsibilities `gamma_j(u)` of eq. (9), written into `out`
    /// (one per component), through log-sum-exp: finite and summing to 1 for
    /// any finite `u`, however far from every component.
    ///
    /// # Errors
    /// [`GaussError::Dimension`], [`GaussError::NonFinite`].
    pub fn responsibilities(&self, u: &[f64], out: &mut [f64]) -> Result<(), GaussError> {
        self.check_input(u)?;
        if out.len() != self.components.len() {
            return Err(GaussError::Dimension {
                expected: self.components.len(),
                found: out.len(),
            });
        }
        if let ([o], [c]) = (&mut *out, self.components.as_slice()) {
            // exp(x - LSE(x)) = exp(0) = 1 exactly for one finite term
            // (NaN otherwise, as the sum gives it): no exp or log taken.
            let x = self.log_gate(c, u);
            *o = if x > f64::NEG_INFINITY { 1.0 } else { f64::NAN };
            return Ok(());
        }
        let mut lse = LogSumExp::new();
        for (o, c) in out.iter_mut().zip(&self.components) {
            *o = self.log_gate(c, u);
            lse.push(*o);
        }
        let total = lse.value();
        for o in out.iter_mut() {
            *o = (*o - total).exp();
        }
        Ok(())
    }

    /// Conditional mean and covariance of `y` given `u` (eq. 5-9):
    /// `mu_hat = sum_j gamma_j mu~_j`, `Sigma_hat = sum_j gamma_j (Sigma~_j +
    /// mu~_j mu~_j') - mu_hat mu_hat'`, computed in the equivalent form
    /// `sum_j gamma_j (Sigma~_j + (mu~_j - mu_hat)(mu~_j - mu_hat)')`, which
    /// cannot lose positive definiteness to cancellation. `mean` has
    /// `output_dim` entries, `cov` `output_dim^2` (row-major). Allocates
    /// nothing for up to 16 components and dimensions.
    ///
    /// # Errors
    /// [`GaussError::Dimension`], [`GaussError::NonFinite`].
    pub fn condition_into(
        &self,
        u: &[f64],
        mean: &mut [f64],
        cov: &mut [f64],
    ) -> Result<(), GaussError> {
        self.condition_with(u, mean, cov, true)
    }

    /// [`Self::condition_into`], one component through
    /// [`Self::condition_one`] when `shortcut` (tests compare the two).
    fn condition_with(
        &self,
        u: &[f64],
        mean: &mut [f64],
        cov: &mut [f64],
        shortcut: bool,
    ) -> Result<(), GaussError> {
        let p = self.output_dim;
        if mean.len() != p || cov.len() != p * p {
            return Err(GaussError::Dimension {
                expected: p,
                found: mean.len(),
            });
        }
        if let ([c], true) = (self.components.as_slice(), shortcut) {
            return self.condition_one(c, u, mean, cov);
        }
        let kc = self.components.len();
        let mut scratch = Scratch::new();
        let (gamma, means) = scratch.get(kc + kc * p).split_at_mut(kc);
        self.responsibilities(u, gamma)?;
        // Each component's mu~_j(u), once (row-major kc x p).
        for (c, row) in self.components.iter().zip(means.chunks_exact_mut(p)) {
            for (r, m) in row.iter_mut().enumerate() {
                *m = self.cond_mean(c, u, r);
            }
        }
        mean.fill(0.0);
        for (&g, row) in gamma.iter().zip(means.chunks_exact(p)) {
            for (m, &mj) in mean.iter_mut().zip(row) {
                *m += g * mj;
            }
        }
        cov.fill(0.0);
        if p == 1 {
            for ((c, &g), &mj) in self.components.iter().zip(gamma.iter()).zip(&*means) {
                let d = mj - mean[0];
                cov[0] += g * (c.cond_cov[0] + d * d);
            }
            return Ok(());
        }
        let mut deviations = Scratch::new();
        let dev = deviations.get(p);
        for ((c, &g), row) in self
            .components
            .iter()
            .zip(gamma.iter())
            .zip(means.chunks_exact(p))
        {
            for ((d, &mj), &m) in dev.iter_mut().zip(row).zip(&*mean) {
                *d = mj - m;
            }
            for r in 0..p {
                for s in 0..p {
                    cov[r * p + s] += g * (c.cond_cov[r * p + s] + dev[r] * dev[s]);
                }
            }
        }
        Ok(())
    }

    /// [`Self::condition_into`] for one component `c`: the same operations
    /// with `gamma = 1` (or NaN, [`Self::responsibilities`]), without the
    /// scratch and the loops over components.
    fn condition_one(
        &self,
        c: &Component,
        u: &[f64],
        mean: &mut [f64],
        cov: &mut [f64],
    ) -> Result<(), GaussError> {
        let mut g = [0.0];
        self.responsibilities(u, &mut g)?;
        let [g] = g;
        let p = self.output_dim;
        if p == 1 {
            let mj = self.cond_mean(c, u, 0);
            mean[0] = 0.0 + g * mj;
            // mu~ - mu_hat, as the general loop takes it.
            let d = mj - mean[0];
            cov[0] = 0.0 + g * (c.cond_cov[0] + d * d);
            return Ok(());
        }
        // mu~ (each row once), then mu_hat, then the deviations in place.
        let mut deviations = Scratch::new();
        let dev = deviations.get(p);
        for (r, d) in dev.iter_mut().enumerate() {
            *d = self.cond_mean(c, u, r);
        }
        for (m, d) in mean.iter_mut().zip(dev.iter_mut()) {
            *m = 0.0 + g * *d;
            *d -= *m;
        }
        for r in 0..p {
            for s in 0..p {
                cov[r * p + s] = 0.0 + g * (c.cond_cov[r * p + s] + dev[r] * dev[s]);
            }
        }
        Ok(())
    }

    /// [`Self::condition_into`] for a scalar output: `(mu_hat, var_hat)`.
    ///
    /// # Errors
    /// [`GaussError::Dimension`] when the output is not scalar or `u` has the
    /// wrong length; [`GaussError::NonFinite`].
    pub fn condition_scalar(&self, u: &[f64]) -> Result<(f64, f64), GaussError> {
        if self.output_dim != 1 {
            return Err(GaussError::Dimension {
                expected: 1,
                found: self.output_dim,
            });
        }
        let mut mean = [0.0];
        let mut var = [0.0];
        self.condition_into(u, &mut mean, &mut var)?;
        Ok((mean[0], var[0]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::proptest::{draw, dvector, gmm, spd};
    use nalgebra::{DMatrix, DVector};
    use proptest::collection::vec;
    use proptest::prelude::*;

    /// A GMM of `k` components over `n` dimensions: covariances `A A' + 0.2 I`,
    /// means in [-4, 4].
    fn random_gmm(k: usize, n: usize) -> impl Strategy<Value = Gmm> {
        gmm(k, dvector(n, -4.0..4.0), spd(n, 0.2))
    }

    /// Eq. (5)-(9) term by term with dense inverses.
    fn textbook(gmm: &Gmm, m: usize, u: &[f64]) -> (DVector<f64>, DMatrix<f64>) {
        let n = gmm.dim();
        let p = n - m;
        let uu = DVector::from_column_slice(u);
        let mut h = Vec::new();
        let mut mus = Vec::new();
        let mut sig = Vec::new();
        for (g, w) in gmm.components().iter().zip(gmm.weights()) {
            let c = g.cov();
            let suu = c.view((0, 0), (m, m)).into_owned();
            let inv = suu.clone().try_inverse().unwrap();
            let du = &uu - g.mean().rows(0, m);
            let dens = (-0.5 * (du.transpose() * &inv * &du)[(0, 0)]).exp()
                / ((2.0 * std::f64::consts::PI).powi(m as i32) * suu.determinant()).sqrt();
            h.push(w * dens);
            let syu = c.view((m, 0), (p, m)).into_owned();
            mus.push(g.mean().rows(m, p).into_owned() + &syu * &inv * du);
            sig.push(c.view((m, m), (p, p)).into_owned() - &syu * &inv * syu.transpose());
        }
        let hs: f64 = h.iter().sum();
        let mut mu = DVector::zeros(p);
        let mut second = DMatrix::zeros(p, p);
        for j in 0..h.len() {
            let g = h[j] / hs;
            mu += &mus[j] * g;
            second += (&sig[j] + &mus[j] * mus[j].transpose()) * g;
        }
        let cov = second - &mu * mu.transpose();
        (mu, cov)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn agrees_with_textbook_eq_5_to_9(
            (gmm, m, u) in (1usize..4, 1usize..4, 1usize..3).prop_flat_map(|(k, m, p)| {
                (random_gmm(k, m + p), Just(m), vec(-3.0f64..3.0, m))
            }),
        ) {
            let p = gmm.dim() - m;
            let gmr = Gmr::new(&gmm, m).unwrap();
            let (mu, cov) = textbook(&gmm, m, &u);
            let mut gm = vec![0.0; p];
            let mut gc = vec![0.0; p * p];
            gmr.condition_into(&u, &mut gm, &mut gc).unwrap();
            for i in 0..p {
                prop_assert!((gm[i] - mu[i]).abs() <= 1e-9 * mu[i].abs().max(1e-3));
                for j in 0..p {
                    prop_assert!((gc[i * p + j] - cov[(i, j)]).abs() <= 1e-9 * cov[(i, i)].abs().max(1e-3));
                }
            }
        }

        /// One component: the shortcut gives the bits of the mixture's
        /// loops.
        #[test]
        fn one_component_conditions_as_a_mixture(
            (gmm, m, u) in (1usize..4, 1usize..4).prop_flat_map(|(m, p)| {
                (random_gmm(1, m + p), Just(m), vec(-1e3f64..1e3, m))
            }),
        ) {
            let p = gmm.dim() - m;
            let gmr = Gmr::new(&gmm, m).unwrap();
            let (mut a, mut b) = ((vec![0.0; p], vec![0.0; p * p]), (vec![0.0; p], vec![0.0; p * p]));
            gmr.condition_into(&u, &mut a.0, &mut a.1).unwrap();
            gmr.condition_with(&u, &mut b.0, &mut b.1, false).unwrap();
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            prop_assert_eq!(bits(&a.0), bits(&b.0));
            prop_assert_eq!(bits(&a.1), bits(&b.1));
        }

        /// One component: the responsibility is 1 exactly, the bits that
        /// the log-sum-exp of one term gives (`exp(x - x)`), whatever `u`;
        /// NaN past where the gate overflows, as the sum gives it.
        #[test]
        fn one_component_is_responsible_for_everything(
            gmm in random_gmm(1, 3),
            u in vec(-1e6f64..1e6, 2),
        ) {
            let gmr = Gmr::new(&gmm, 2).unwrap();
            let mut g = [0.0];
            gmr.responsibilities(&u, &mut g).unwrap();
            let x = gmr.log_gate(&gmr.components[0], &u);
            let mut lse = LogSumExp::new();
            lse.push(x);
            prop_assert_eq!(g[0].to_bits(), (x - lse.value()).exp().to_bits());
            prop_assert_eq!(g[0], 1.0);
            gmr.responsibilities(&[1e300, -1e300], &mut g).unwrap();
            prop_assert!(g[0].is_nan());
        }

        #[test]
        fn far_inputs_stay_finite(gmm in random_gmm(3, 2), far in prop::sample::select(vec![1e3, -1e5, 1e8])) {
            let gmr = Gmr::new(&gmm, 1).unwrap();
            let (mu, var) = gmr.condition_scalar(&[far]).unwrap();
            prop_assert!(mu.is_finite() && var.is_finite() && var > 0.0);
            let mut g = [0.0; 3];
            gmr.responsibilities(&[far], &mut g).unwrap();
            prop_assert!((g.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        let gmm = draw(random_gmm(2, 3), 1);
        assert!(Gmr::new(&gmm, 0).is_err());
        assert!(Gmr::new(&gmm, 3).is_err());
        let gmr = Gmr::new(&gmm, 2).unwrap();
        assert!(gmr.condition_scalar(&[1.0]).is_err());
        assert_eq!(
            gmr.condition_scalar(&[1.0, f64::NAN]),
            Err(GaussError::NonFinite)
        );
        assert_eq!(
            gmr.condition_scalar(&[1.0, f64::INFINITY]),
            Err(GaussError::NonFinite)
        );
        assert!(gmr.condition_scalar(&[1.0, 2.0]).is_ok());
    }
}
