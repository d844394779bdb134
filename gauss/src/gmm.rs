//! Gaussian mixture models trained by EM, initialised by seeded k-means++.

use crate::exp::log_sum_exp;
use crate::gaussian::SuffStats;
use crate::rng::Rng;
use crate::{GaussError, Gaussian};
use nalgebra::DMatrix;

/// A mixture `sum_k w_k N(mu_k, Sigma_k)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Gmm {
    weights: Vec<f64>,
    log_weights: Vec<f64>,
    components: Vec<Gaussian>,
}

/// Relative tolerance on the sum of mixture weights.
pub const WEIGHT_SUM_TOLERANCE: f64 = 1e-6;

impl Gmm {
    /// A mixture from weights (non-negative, summing to 1 within
    /// [`WEIGHT_SUM_TOLERANCE`]) and components of one dimension.
    ///
    /// # Errors
    /// [`GaussError::Empty`], [`GaussError::InvalidWeights`],
    /// [`GaussError::Dimension`].
    pub fn new(weights: Vec<f64>, components: Vec<Gaussian>) -> Result<Self, GaussError> {
        if components.is_empty() {
            return Err(GaussError::Empty("mixture"));
        }
        if weights.len() != components.len() {
            return Err(GaussError::Dimension {
                expected: components.len(),
                found: weights.len(),
            });
        }
        if let Some(w) = weights.iter().find(|w| !(w.is_finite() && **w >= 0.0)) {
            return Err(GaussError::InvalidWeights(format!(
                "{w} is not a finite non-negative number"
            )));
        }
        let sum: f64 = weights.iter().sum();
        if (sum - 1.0).abs() > WEIGHT_SUM_TOLERANCE {
            return Err(GaussError::InvalidWeights(format!(
                "they sum to {sum}, not 1"
            )));
        }
        let dim = components[0].dim();
        if let Some(c) = components.iter().find(|c| c.dim() != dim) {
            return Err(GaussError::Dimension {
                expected: dim,
                found: c.dim(),
            });
        }
        let log_weights = weights.iter().map(|w| w.ln()).collect();
        Ok(Gmm {
            weights,
            log_weights,
            components,
        })
    }

    /// Number of components.
    pub fn len(&self) -> usize {
        self.components.len()
    }

    /// Always false: a mixture has at least one component.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Dimension of the space.
    pub fn dim(&self) -> usize {
        self.components[0].dim()
    }

    /// The mixture weights, as given.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// `ln w_k` (`-inf` for a zero weight).
    pub fn log_weights(&self) -> &[f64] {
        &self.log_weights
    }

    /// The components.
    pub fn components(&self) -> &[Gaussian] {
        &self.components
    }

    /// `ln sum_k w_k N(x | mu_k, Sigma_k)`.
    ///
    /// # Errors
    /// [`GaussError::Dimension`] when `x` has the wrong length.
    pub fn log_pdf(&self, x: &[f64]) -> Result<f64, GaussError> {
        if x.len() != self.dim() {
            return Err(GaussError::Dimension {
                expected: self.dim(),
                found: x.len(),
            });
        }
        let terms: Vec<f64> = self
            .components
            .iter()
            .zip(&self.log_weights)
            .map(|(c, lw)| lw + c.log_pdf_unchecked(x))
            .collect();
        Ok(log_sum_exp(&terms))
    }

    /// Fits a mixture to `data` (one sample a row) by EM; see [`EmOptions`].
    ///
    /// Initialisation: seeded k-means++ on the standardised data, refined by
    /// Lloyd iterations, then one M-step on the hard assignment. Each M-step
    /// is the maximum a posteriori estimate under the covariance prior
    /// `exp(-tr(Psi Sigma_k^-1) / 2)`, `Psi = lambda (N / K) diag(v)` with `v`
    /// the data's per-dimension variance: a component holding its share
    /// `N / K` of the data gets about `lambda v` added to its diagonal, and a
    /// component with few samples stays positive definite. EM never decreases
    /// the objective it climbs, the log-likelihood plus that log-prior
    /// ([`EmFit::objective_history`]); with `lambda = 0` that is the
    /// log-likelihood itself.
    ///
    /// # Errors
    /// [`GaussError::InvalidOption`], [`GaussError::TooFewSamples`] (fewer
    /// distinct samples than components), [`GaussError::Dimension`] (rows of
    /// different lengths), [`GaussError::NonFinite`],
    /// [`GaussError::NotPositiveDefinite`] (only with `lambda = 0`).
    pub fn fit<S: AsRef<[f64]>>(data: &[S], options: &EmOptions) -> Result<EmFit, GaussError> {
        options.validate()?;
        let k = options.components;
        let n = data.len();
        if n < k || n == 0 {
            return Err(GaussError::TooFewSamples {
                found: n,
                needed: k.max(1),
            });
        }
        let dim = check_samples(data)?;
        let scale = variance_scale(data, dim);
        let reference = match &options.variance_scale {
            None => &scale,
            Some(v) if v.len() == dim => v,
            Some(v) => {
                return Err(GaussError::InvalidOption {
                    name: "variance_scale",
                    reason: format!("{} values for data of dimension {dim}", v.len()),
                })
            }
        };
        let psi = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
            dim,
            reference
                .iter()
                .map(|v| options.regularization * v * n as f64 / k as f64),
        ));

        let assignment = kmeans_plus_plus(data, k, &scale, options.seed)?;
        let mut resp = DMatrix::zeros(n, k);
        for (i, &a) in assignment.iter().enumerate() {
            resp[(i, a)] = 1.0;
        }
        let mut gmm = m_step(data, &resp, &psi, None)?;
        let mut history = Vec::new();
        let mut objective = e_step(data, &gmm, &mut resp) + gmm.log_prior(&psi);
        history.push(objective);
        let mut converged = false;
        let mut iterations = 0;
        while iterations < options.max_iterations {
            iterations += 1;
            gmm = m_step(data, &resp, &psi, Some(&gmm))?;
            let next = e_step(data, &gmm, &mut resp) + gmm.log_prior(&psi);
            history.push(next);
            let gain = next - objective;
            objective = next;
            if gain <= options.tolerance * objective.abs().max(1.0) {
                converged = true;
                break;
            }
        }
        let log_likelihood = objective - gmm.log_prior(&psi);
        let gmm = gmm.without_dead_components()?;
        Ok(EmFit {
            gmm,
            log_likelihood,
            objective_history: history,
            iterations,
            converged,
        })
    }

    /// The mixture without its zero-weight components.
    fn without_dead_components(self) -> Result<Gmm, GaussError> {
        if self.weights.iter().all(|&w| w > 0.0) {
            return Ok(self);
        }
        let (weights, comps): (Vec<f64>, Vec<Gaussian>) = self
            .weights
            .into_iter()
            .zip(self.components)
            .filter(|(w, _)| *w > 0.0)
            .unzip();
        Gmm::new(weights, comps)
    }

    /// `-tr(Psi Sigma_k^-1) / 2` summed over the components with weight > 0.
    fn log_prior(&self, psi: &DMatrix<f64>) -> f64 {
        if psi.iter().all(|&x| x == 0.0) {
            return 0.0;
        }
        self.components
            .iter()
            .zip(&self.weights)
            .filter(|(_, &w)| w > 0.0)
            .map(|(c, _)| -0.5 * (psi * c.precision()).trace())
            .sum()
    }
}

/// Options of [`Gmm::fit`].
#[derive(Debug, Clone, PartialEq)]
pub struct EmOptions {
    /// Number of components K (>= 1).
    pub components: usize,
    /// Most EM iterations after initialisation.
    pub max_iterations: usize,
    /// Stop when one iteration raises the objective by at most
    /// `tolerance * max(1, |objective|)`.
    pub tolerance: f64,
    /// `lambda`: the diagonal regulariser relative to the data's variance.
    pub regularization: f64,
    /// The per-dimension variance `v` that `lambda` is relative to; `None`:
    /// the data's own ([`variance_scale`]). A caller fitting one mixture per
    /// state passes the variance pooled over all states, so that a state
    /// whose samples barely vary along a dimension is not conditioned on
    /// that dimension with absurd slopes.
    pub variance_scale: Option<Vec<f64>>,
    /// Seed of the k-means++ initialisation.
    pub seed: u64,
}

impl Default for EmOptions {
    fn default() -> Self {
        EmOptions {
            components: 1,
            max_iterations: 200,
            tolerance: 1e-10,
            regularization: 1e-6,
            variance_scale: None,
            seed: 0,
        }
    }
}

impl EmOptions {
    /// Default options with `components` components.
    pub fn with_components(components: usize) -> Self {
        EmOptions {
            components,
            ..Self::default()
        }
    }

    fn validate(&self) -> Result<(), GaussError> {
        if self.components == 0 {
            return Err(GaussError::InvalidOption {
                name: "components",
                reason: "must be at least 1".into(),
            });
        }
        if !(self.tolerance.is_finite() && self.tolerance >= 0.0) {
            return Err(GaussError::InvalidOption {
                name: "tolerance",
                reason: format!("{} is not a finite non-negative number", self.tolerance),
            });
        }
        if let Some(v) = self
            .variance_scale
            .as_ref()
            .and_then(|v| v.iter().find(|x| !(x.is_finite() && **x > 0.0)))
        {
            return Err(GaussError::InvalidOption {
                name: "variance_scale",
                reason: format!("{v} is not a finite positive variance"),
            });
        }
        if !(self.regularization.is_finite() && self.regularization >= 0.0) {
            return Err(GaussError::InvalidOption {
                name: "regularization",
                reason: format!(
                    "{} is not a finite non-negative number",
                    self.regularization
                ),
            });
        }
        Ok(())
    }
}

/// What [`Gmm::fit`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct EmFit {
    /// The fitted mixture, without components that died during EM (fewer
    /// than `components` then).
    pub gmm: Gmm,
    /// Log-likelihood of the data under `gmm`.
    pub log_likelihood: f64,
    /// The objective (log-likelihood + log-prior of the regulariser) after
    /// the initialisation and after every iteration: never decreasing.
    pub objective_history: Vec<f64>,
    /// EM iterations run.
    pub iterations: usize,
    /// Whether the tolerance was reached before the iteration cap.
    pub converged: bool,
}

/// Per-dimension variance of the data, with a fallback for constant
/// dimensions (the squared mean, else 1) so that the regulariser never
/// vanishes where it is needed most.
pub fn variance_scale<S: AsRef<[f64]>>(data: &[S], dim: usize) -> Vec<f64> {
    let mut stats = SuffStats::new(dim);
    for row in data {
        stats.observe(row.as_ref(), 1.0);
    }
    (0..dim)
        .map(|d| {
            let var = stats.scatter()[(d, d)] / stats.weight().max(1.0);
            let mean = stats.mean()[d];
            if var > 0.0 {
                var
            } else if mean != 0.0 {
                mean * mean
            } else {
                1.0
            }
        })
        .collect()
}

/// E-step: fills `resp` with responsibilities, returns the log-likelihood.
fn e_step<S: AsRef<[f64]>>(data: &[S], gmm: &Gmm, resp: &mut DMatrix<f64>) -> f64 {
    let k = gmm.len();
    let mut terms = vec![0.0; k];
    let mut total = 0.0;
    for (i, row) in data.iter().enumerate() {
        let x = row.as_ref();
        for (j, (c, lw)) in gmm.components.iter().zip(&gmm.log_weights).enumerate() {
            terms[j] = lw + c.log_pdf_unchecked(x);
        }
        let lse = log_sum_exp(&terms);
        total += lse;
        for j in 0..k {
            resp[(i, j)] = (terms[j] - lse).exp();
        }
    }
    total
}

/// Share of the samples below which a component is dead: its MAP covariance
/// `(S + Psi) / N_k` would blow up as `N_k -> 0`, and a broad ghost of
/// negligible weight would dominate a regression far from the data.
pub const DEAD_COMPONENT: f64 = 1e-6;

/// M-step: weights, means and regularised covariances from responsibilities.
/// A component holding less than [`DEAD_COMPONENT`] of the samples keeps
/// its previous parameters with weight 0 (and so stays dead).
fn m_step<S: AsRef<[f64]>>(
    data: &[S],
    resp: &DMatrix<f64>,
    psi: &DMatrix<f64>,
    previous: Option<&Gmm>,
) -> Result<Gmm, GaussError> {
    let n = data.len();
    let k = resp.ncols();
    let dim = psi.nrows();
    let mut weights = Vec::with_capacity(k);
    let mut comps = Vec::with_capacity(k);
    for j in 0..k {
        let mut stats = SuffStats::new(dim);
        for (i, row) in data.iter().enumerate() {
            stats.observe(row.as_ref(), resp[(i, j)]);
        }
        let w = stats.weight();
        if w.is_nan() || w < DEAD_COMPONENT * n as f64 {
            match previous {
                Some(p) => {
                    weights.push(0.0);
                    comps.push(p.components[j].clone());
                    continue;
                }
                None => {
                    return Err(GaussError::TooFewSamples {
                        found: 0,
                        needed: 1,
                    })
                }
            }
        }
        comps.push(stats.to_gaussian(psi)?);
        weights.push(w / n as f64);
    }
    let sum: f64 = weights.iter().sum();
    for w in &mut weights {
        *w /= sum;
    }
    Gmm::new(weights, comps)
}

/// k-means clustering of `data` (one sample a row) into `k` clusters:
/// seeded k-means++ seeding and Lloyd refinement on the data standardised
/// per dimension ([`variance_scale`]). Returns the cluster of every sample;
/// every cluster is non-empty.
///
/// # Errors
/// [`GaussError::TooFewSamples`] when there are fewer distinct samples than
/// `k`; [`GaussError::Dimension`] for ragged rows; [`GaussError::NonFinite`].
pub fn kmeans<S: AsRef<[f64]>>(data: &[S], k: usize, seed: u64) -> Result<Vec<usize>, GaussError> {
    let n = data.len();
    if k == 0 || n < k {
        return Err(GaussError::TooFewSamples {
            found: n,
            needed: k.max(1),
        });
    }
    let dim = check_samples(data)?;
    kmeans_plus_plus(data, k, &variance_scale(data, dim), seed)
}

/// The dimension of non-empty samples of one length with finite values.
fn check_samples<S: AsRef<[f64]>>(data: &[S]) -> Result<usize, GaussError> {
    let dim = data.first().map_or(0, |r| r.as_ref().len());
    if dim == 0 {
        return Err(GaussError::Empty("sample"));
    }
    for row in data {
        let row = row.as_ref();
        if row.len() != dim {
            return Err(GaussError::Dimension {
                expected: dim,
                found: row.len(),
            });
        }
        if row.iter().any(|x| !x.is_finite()) {
            return Err(GaussError::NonFinite);
        }
    }
    Ok(dim)
}

/// Seeded k-means++ seeding and Lloyd refinement on data standardised by
/// `scale` (per-dimension variance). Returns the cluster of every sample.
fn kmeans_plus_plus<S: AsRef<[f64]>>(
    data: &[S],
    k: usize,
    scale: &[f64],
    seed: u64,
) -> Result<Vec<usize>, GaussError> {
    let n = data.len();
    let dim = scale.len();
    let inv_sd: Vec<f64> = scale.iter().map(|v| 1.0 / v.sqrt()).collect();
    let z: Vec<Vec<f64>> = data
        .iter()
        .map(|r| r.as_ref().iter().zip(&inv_sd).map(|(x, s)| x * s).collect())
        .collect();
    let dist2 =
        |a: &[f64], b: &[f64]| -> f64 { a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum() };
    let mut rng = Rng::new(seed);
    let mut centers: Vec<Vec<f64>> = vec![z[rng.below(n)].clone()];
    let mut best: Vec<f64> = z.iter().map(|p| dist2(p, &centers[0])).collect();
    while centers.len() < k {
        let next = rng.weighted_index(&best).ok_or(GaussError::TooFewSamples {
            found: centers.len(),
            needed: k,
        })?;
        centers.push(z[next].clone());
        let c = centers.last().map(|c| c.as_slice()).unwrap_or(&[]);
        for (b, p) in best.iter_mut().zip(&z) {
            *b = b.min(dist2(p, c));
        }
    }
    let mut assignment = vec![usize::MAX; n];
    for _ in 0..100 {
        let mut changed = false;
        for (i, p) in z.iter().enumerate() {
            let mut arg = 0;
            let mut min = f64::INFINITY;
            for (j, c) in centers.iter().enumerate() {
                let d = dist2(p, c);
                if d < min {
                    min = d;
                    arg = j;
                }
            }
            if assignment[i] != arg {
                assignment[i] = arg;
                changed = true;
            }
        }
        // Recompute centers; an emptied cluster takes the sample farthest
        // from its own center.
        let mut sums = vec![vec![0.0; dim]; k];
        let mut counts = vec![0usize; k];
        for (p, &a) in z.iter().zip(&assignment) {
            counts[a] += 1;
            for (s, x) in sums[a].iter_mut().zip(p) {
                *s += x;
            }
        }
        for j in 0..k {
            if counts[j] == 0 {
                let far = (0..n)
                    .filter(|&i| counts[assignment[i]] > 1)
                    .max_by(|&a, &b| {
                        dist2(&z[a], &centers[assignment[a]])
                            .total_cmp(&dist2(&z[b], &centers[assignment[b]]))
                    })
                    .ok_or(GaussError::TooFewSamples {
                        found: j,
                        needed: k,
                    })?;
                counts[assignment[far]] -= 1;
                for (s, x) in sums[assignment[far]].iter_mut().zip(&z[far]) {
                    *s -= x;
                }
                assignment[far] = j;
                counts[j] = 1;
                sums[j].clone_from(&z[far]);
                changed = true;
            }
        }
        for j in 0..k {
            centers[j] = sums[j].iter().map(|s| s / counts[j] as f64).collect();
        }
        if !changed {
            break;
        }
    }
    Ok(assignment)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::proptest::normals;
    use crate::rng::Rng;
    use proptest::collection::vec;
    use proptest::prelude::*;

    fn two_blobs(seed: u64, n: usize) -> Vec<Vec<f64>> {
        let mut r = Rng::new(seed);
        (0..n)
            .map(|i| {
                let c = if i % 3 == 0 { 5.0 } else { -2.0 };
                vec![c + r.normal() * 0.5, 2.0 * c + r.normal()]
            })
            .collect()
    }

    #[test]
    fn recovers_two_separated_clusters() {
        let data = two_blobs(1, 300);
        let fit = Gmm::fit(&data, &EmOptions::with_components(2)).unwrap();
        let mut means: Vec<f64> = fit.gmm.components().iter().map(|c| c.mean()[0]).collect();
        means.sort_by(f64::total_cmp);
        assert!(
            (means[0] + 2.0).abs() < 0.2 && (means[1] - 5.0).abs() < 0.2,
            "{means:?}"
        );
        let mut w = fit.gmm.weights().to_vec();
        w.sort_by(f64::total_cmp);
        assert!((w[0] - 1.0 / 3.0).abs() < 0.05);
        assert!(fit.converged);
    }

    #[test]
    fn kmeans_separates_blobs_and_checks_input() {
        let data = two_blobs(5, 60);
        let a = kmeans(&data, 2, 1).unwrap();
        for (i, &c) in a.iter().enumerate() {
            assert_eq!(c == a[0], i % 3 == 0, "sample {i}");
        }
        assert!(kmeans(&data, 0, 1).is_err());
        assert!(kmeans(&[vec![1.0], vec![1.0]], 2, 1).is_err());
    }

    #[test]
    fn same_seed_same_fit() {
        let data = two_blobs(2, 100);
        let o = EmOptions {
            components: 3,
            seed: 9,
            ..EmOptions::default()
        };
        assert_eq!(Gmm::fit(&data, &o).unwrap(), Gmm::fit(&data, &o).unwrap());
    }

    #[test]
    fn bad_input_is_an_error() {
        let data = vec![vec![1.0, 2.0], vec![1.0, 2.0], vec![1.0, 2.0]];
        assert!(matches!(
            Gmm::fit(&data, &EmOptions::with_components(2)),
            Err(GaussError::TooFewSamples { .. })
        ));
        let ragged = vec![vec![1.0, 2.0], vec![1.0]];
        assert!(matches!(
            Gmm::fit(&ragged, &EmOptions::default()),
            Err(GaussError::Dimension { .. })
        ));
        let nan = vec![vec![f64::NAN]];
        assert_eq!(
            Gmm::fit(&nan, &EmOptions::default()),
            Err(GaussError::NonFinite)
        );
        let empty: Vec<Vec<f64>> = vec![];
        assert!(Gmm::fit(&empty, &EmOptions::default()).is_err());
        assert!(Gmm::fit(&[vec![1.0]], &EmOptions::with_components(0)).is_err());
        // A constant dimension still gives a valid model thanks to the regulariser.
        let constant = vec![vec![1.0, 3.0], vec![2.0, 3.0], vec![3.0, 3.0]];
        assert!(Gmm::fit(&constant, &EmOptions::default()).is_ok());
    }

    #[test]
    fn a_pooled_variance_scale_tames_degenerate_dimensions() {
        // u barely varies (noise 1e-4) and is uncorrelated with y: its own
        // variance lets the regression slope be anything; a pooled scale of 1
        // shrinks it.
        let mut r = Rng::new(3);
        let data: Vec<Vec<f64>> = (0..12)
            .map(|_| vec![1.0 + 1e-4 * r.normal(), 2.0 + 0.1 * r.normal()])
            .collect();
        let slope = |o: &EmOptions| {
            let g = Gmm::fit(&data, o).unwrap();
            let c = g.gmm.components()[0].cov();
            c[(1, 0)] / c[(0, 0)]
        };
        let own = slope(&EmOptions {
            regularization: 1e-2,
            ..EmOptions::default()
        });
        let pooled = slope(&EmOptions {
            regularization: 1e-2,
            variance_scale: Some(vec![1.0, 1.0]),
            ..EmOptions::default()
        });
        assert!(
            pooled.abs() < 0.1 && own.abs() > 10.0 * pooled.abs(),
            "own {own}, pooled {pooled}"
        );
        let bad = EmOptions {
            variance_scale: Some(vec![1.0]),
            ..EmOptions::default()
        };
        assert!(Gmm::fit(&data, &bad).is_err());
        let bad = EmOptions {
            variance_scale: Some(vec![1.0, 0.0]),
            ..EmOptions::default()
        };
        assert!(Gmm::fit(&data, &bad).is_err());
    }

    #[test]
    fn dead_components_are_dropped() {
        // Three tight clusters of 4 points asked for 5 components: some die.
        let mut r = Rng::new(9);
        let data: Vec<Vec<f64>> = (0..12)
            .map(|i| vec![(i % 3) as f64 * 10.0 + 1e-3 * r.normal()])
            .collect();
        let fit = Gmm::fit(
            &data,
            &EmOptions {
                components: 5,
                seed: 2,
                ..EmOptions::default()
            },
        )
        .unwrap();
        assert!(fit.gmm.len() < 5, "two components should have died");
        assert!(fit.gmm.weights().iter().all(|&w| w >= DEAD_COMPONENT));
        assert!(
            fit.gmm.components().iter().all(|c| c.cov()[(0, 0)] < 100.0),
            "{:?}",
            fit.gmm
        );
    }

    #[test]
    fn weights_are_checked() {
        let g = Gaussian::from_slices(&[0.0], &[1.0]).unwrap();
        assert!(Gmm::new(vec![0.5], vec![g.clone()]).is_err());
        assert!(Gmm::new(vec![-1.0, 2.0], vec![g.clone(), g.clone()]).is_err());
        assert!(Gmm::new(vec![1.0, 0.0], vec![g.clone(), g]).is_ok());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(32))]
        #[test]
        fn objective_never_decreases(
            noise in (1usize..4, 20usize..80).prop_flat_map(|(dim, n)| vec(normals(dim), n)),
            seed in 0u64..10_000,
            k in 1usize..4,
            reg in prop::sample::select(vec![0.0, 1e-6, 1e-2]),
        ) {
            // Three clusters along the diagonal, unit noise; `seed` seeds k-means++.
            let data: Vec<Vec<f64>> = noise.iter().enumerate().map(|(i, z)| {
                z.iter().enumerate().map(|(d, z)| (i % 3) as f64 * (d as f64 + 1.0) + z).collect()
            }).collect();
            let opts = EmOptions { components: k, seed, regularization: reg, max_iterations: 60, ..EmOptions::default() };
            let fit = match Gmm::fit(&data, &opts) {
                // Without a regulariser a component may collapse onto a few
                // samples: the documented failure of plain EM, an error, not a panic.
                Err(GaussError::NotPositiveDefinite) if reg == 0.0 => return Ok(()),
                other => other.unwrap(),
            };
            for w in fit.objective_history.windows(2) {
                prop_assert!(w[1] >= w[0] - 1e-9 * w[0].abs().max(1.0), "{} then {}", w[0], w[1]);
            }
            let direct: f64 = data.iter().map(|x| fit.gmm.log_pdf(x).unwrap()).sum();
            prop_assert!((direct - fit.log_likelihood).abs() <= 1e-8 * direct.abs().max(1.0));
        }
    }
}
