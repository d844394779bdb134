//! Learning an ADHSMM from demonstrations (Rozo et al. 2016, section 4;
//! SPEC sections 1 and 8 `fit`).
//!
//! Observations `zeta_t = [x_t, dx_t, ddx_t]` by forward differences; the
//! emissions are initialised like PbD practice (left-right: K equal time
//! segments per demo; full: k-means) and trained by HMM Baum-Welch with the
//! topology fixed; every demo is segmented by its Viterbi path; each visit of
//! state i gives `[u averaged over the visit, log(visit length)]`, to which
//! the state's duration model is fitted (lognormal without input, a GMM with
//! `K^D` components over `[u, log d]` with one); priors and transitions of
//! the HSMM are counted from the segmentations (self-transitions 0; a state
//! never left is final).
use crate::hmm::{BaumWelchOptions, Hmm};
use crate::{Adhsmm, Emission, HsmmError};
use csv_table::Table;
use duration::{Duration, GmmDuration, Lognormal};
use gauss::gmm::variance_scale;
use gauss::{kmeans, EmOptions, Gaussian, Gmm};
use model_file::Model;
use nalgebra::{DMatrix, DVector};
use serde_json::{json, Map, Value};
use std::fmt;
use std::str::FromStr;

/// Transition structure of the HMM that trains the emissions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Topology {
    /// State i goes to i or i + 1; starts in state 0.
    LeftRight,
    /// Any state to any state.
    Full,
}

impl FromStr for Topology {
    type Err = HsmmError;
    /// `left-right` or `full`.
    fn from_str(s: &str) -> Result<Self, HsmmError> {
        match s {
            "left-right" => Ok(Topology::LeftRight),
            "full" => Ok(Topology::Full),
            _ => Err(HsmmError::InvalidOption {
                name: "topology",
                reason: format!("{s:?} is not left-right or full"),
            }),
        }
    }
}

impl fmt::Display for Topology {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Topology::LeftRight => "left-right",
            Topology::Full => "full",
        })
    }
}

/// Options of [`fit`], validated when set.
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    states: usize,
    nb_deriv: usize,
    dt: f64,
    duration_components: usize,
    topology: Topology,
    seed: u64,
    max_iterations: usize,
    tolerance: f64,
    emission_regularization: f64,
    duration_regularization: f64,
    duration_var_floor: f64,
}

fn positive(name: &'static str, x: f64, zero_ok: bool) -> Result<f64, HsmmError> {
    if x.is_finite() && (x > 0.0 || (zero_ok && x == 0.0)) {
        Ok(x)
    } else {
        Err(HsmmError::InvalidOption {
            name,
            reason: format!(
                "{x} is not a finite {} number",
                if zero_ok { "non-negative" } else { "positive" }
            ),
        })
    }
}

impl FitOptions {
    /// K states, `nb_deriv` in 1..=3 blocks per observation, time step `dt`
    /// (s); defaults: 1 duration component, left-right, seed 0, at most 100
    /// Baum-Welch iterations (tolerance 1e-8 relative), emission regulariser
    /// 1e-3 (relative to the data's variance) and duration regulariser 1e-2
    /// (relative to the variance of `[u, log d]` pooled over all states,
    /// as in [`Gmm::fit`]), log-duration variance floor 1e-2.
    ///
    /// # Errors
    /// [`HsmmError::InvalidOption`] for `states = 0`, `nb_deriv` outside
    /// 1..=3, `dt` not finite positive.
    pub fn new(states: usize, nb_deriv: usize, dt: f64) -> Result<Self, HsmmError> {
        if states == 0 {
            return Err(HsmmError::InvalidOption {
                name: "states",
                reason: "must be at least 1".into(),
            });
        }
        if !(1..=3).contains(&nb_deriv) {
            return Err(HsmmError::InvalidOption {
                name: "nb_deriv",
                reason: format!("{nb_deriv} is not 1, 2 or 3"),
            });
        }
        Ok(FitOptions {
            states,
            nb_deriv,
            dt: positive("dt", dt, false)?,
            duration_components: 1,
            topology: Topology::LeftRight,
            seed: 0,
            max_iterations: 100,
            tolerance: 1e-8,
            emission_regularization: 1e-3,
            duration_regularization: 1e-2,
            duration_var_floor: 1e-2,
        })
    }

    /// `K^D`, the components of each state's duration GMM (used when the
    /// demos have an input).
    ///
    /// # Errors
    /// 0 components.
    pub fn with_duration_components(mut self, n: usize) -> Result<Self, HsmmError> {
        if n == 0 {
            return Err(HsmmError::InvalidOption {
                name: "duration_components",
                reason: "must be at least 1".into(),
            });
        }
        self.duration_components = n;
        Ok(self)
    }

    /// Topology of the training HMM.
    pub fn with_topology(mut self, topology: Topology) -> Self {
        self.topology = topology;
        self
    }

    /// Seed of k-means and of the duration GMMs' initialisation.
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Baum-Welch: at most `max_iterations`, stop at a relative gain of
    /// `tolerance`.
    ///
    /// # Errors
    /// A negative or non-finite tolerance.
    pub fn with_iterations(
        mut self,
        max_iterations: usize,
        tolerance: f64,
    ) -> Result<Self, HsmmError> {
        self.tolerance = positive("tolerance", tolerance, true)?;
        self.max_iterations = max_iterations;
        Ok(self)
    }

    /// Regularisers: `emission` and `duration` relative to the data variance
    /// (a state holding its share of the data gets that fraction of the
    /// variance added to its covariance diagonal), `var_floor` the least
    /// conditional variance of `log d`.
    ///
    /// # Errors
    /// Negative or non-finite values; `var_floor` must be positive.
    pub fn with_regularization(
        mut self,
        emission: f64,
        duration: f64,
        var_floor: f64,
    ) -> Result<Self, HsmmError> {
        self.emission_regularization = positive("emission_regularization", emission, false)?;
        self.duration_regularization = positive("duration_regularization", duration, true)?;
        self.duration_var_floor = positive("duration_var_floor", var_floor, false)?;
        Ok(self)
    }

    /// Number of states K.
    pub fn states(&self) -> usize {
        self.states
    }

    /// Derivative blocks per observation.
    pub fn nb_deriv(&self) -> usize {
        self.nb_deriv
    }

    /// Time step (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// `K^D`.
    pub fn duration_components(&self) -> usize {
        self.duration_components
    }

    /// Topology.
    pub fn topology(&self) -> Topology {
        self.topology
    }

    /// Seed.
    pub fn seed(&self) -> u64 {
        self.seed
    }
}

/// One demonstration: positions `x_t` (D values a row) and inputs `u_t`
/// (the same number of rows, 0 or more values each).
#[derive(Debug, Clone, PartialEq)]
pub struct Demo {
    positions: Vec<Vec<f64>>,
    inputs: Vec<Vec<f64>>,
}

impl Demo {
    /// A demo from its rows; `inputs` may be empty (no input).
    ///
    /// # Errors
    /// [`HsmmError::Data`]: no row, no position column, ragged rows,
    /// non-finite values, inputs with another row count.
    pub fn new(positions: Vec<Vec<f64>>, inputs: Vec<Vec<f64>>) -> Result<Self, HsmmError> {
        let d = positions.first().map_or(0, |r| r.len());
        if positions.is_empty() || d == 0 {
            return Err(HsmmError::Data("no position data".into()));
        }
        let inputs = if inputs.is_empty() {
            vec![Vec::new(); positions.len()]
        } else {
            inputs
        };
        if inputs.len() != positions.len() {
            return Err(HsmmError::Data(format!(
                "{} input rows for {} position rows",
                inputs.len(),
                positions.len()
            )));
        }
        let m = inputs[0].len();
        for (t, (x, u)) in positions.iter().zip(&inputs).enumerate() {
            if x.len() != d || u.len() != m {
                return Err(HsmmError::Data(format!(
                    "row {t}: {} positions and {} inputs, expected {d} and {m}",
                    x.len(),
                    u.len()
                )));
            }
            if x.iter().chain(u).any(|v| !v.is_finite()) {
                return Err(HsmmError::Data(format!("row {t}: not finite")));
            }
        }
        Ok(Demo { positions, inputs })
    }

    /// A demo from a CSV table: the columns named in `input_cols` are the
    /// input u (in that order), all others positions (SPEC section 8).
    ///
    /// # Errors
    /// A named column missing from the header; those of [`Demo::new`].
    pub fn from_table<S: AsRef<str>>(table: &Table, input_cols: &[S]) -> Result<Self, HsmmError> {
        let mut idx = Vec::with_capacity(input_cols.len());
        for c in input_cols {
            let c = c.as_ref();
            idx.push(table.column_index(c).ok_or_else(|| {
                HsmmError::Data(format!("input column {c:?} is not in the header"))
            })?);
        }
        let pos: Vec<usize> = (0..table.width()).filter(|j| !idx.contains(j)).collect();
        let positions = table
            .rows
            .iter()
            .map(|r| pos.iter().map(|&j| r[j]).collect())
            .collect();
        let inputs = table
            .rows
            .iter()
            .map(|r| idx.iter().map(|&j| r[j]).collect())
            .collect();
        Demo::new(positions, inputs)
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Never true (a demo has at least one row).
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Position dimension D.
    pub fn position_dim(&self) -> usize {
        self.positions[0].len()
    }

    /// Input dimension.
    pub fn input_dim(&self) -> usize {
        self.inputs[0].len()
    }

    /// `zeta_t = [x_t, dx_t, ddx_t]` (SPEC section 1) for the rows that have
    /// every difference: `len - (nb_deriv - 1)` of them.
    pub fn observations(&self, nb_deriv: usize, dt: f64) -> Vec<Vec<f64>> {
        let n = self.len().saturating_sub(nb_deriv.saturating_sub(1));
        (0..n)
            .map(|t| {
                let x = &self.positions;
                let mut z = x[t].clone();
                if nb_deriv >= 2 {
                    z.extend(x[t].iter().zip(&x[t + 1]).map(|(a, b)| (b - a) / dt));
                }
                if nb_deriv >= 3 {
                    z.extend(
                        (0..x[t].len())
                            .map(|j| (x[t + 2][j] - 2.0 * x[t + 1][j] + x[t][j]) / (dt * dt)),
                    );
                }
                z
            })
            .collect()
    }
}

/// A visit: state, first observation index, length in steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Visit {
    /// The state.
    pub state: usize,
    /// First step of the visit.
    pub start: usize,
    /// Number of steps.
    pub len: usize,
}

/// The visits of a state path, in order.
pub fn visits(path: &[usize]) -> Vec<Visit> {
    let mut out: Vec<Visit> = Vec::new();
    for (t, &s) in path.iter().enumerate() {
        match out.last_mut() {
            Some(v) if v.state == s => v.len += 1,
            _ => out.push(Visit {
                state: s,
                start: t,
                len: 1,
            }),
        }
    }
    out
}

/// The result of [`fit`]: the model file and how it was trained.
#[derive(Debug, Clone, PartialEq)]
pub struct Fitted {
    /// The model, with a `training` object in its metadata.
    pub model: Model,
    /// Baum-Welch iterations run.
    pub iterations: usize,
    /// Whether Baum-Welch converged.
    pub converged: bool,
    /// Total HMM log-likelihood of the demos' observations.
    pub log_likelihood: f64,
    /// The Viterbi segmentation of every demo.
    pub segmentations: Vec<Vec<usize>>,
    /// Visits per state.
    pub visits: Vec<usize>,
}

impl fmt::Display for Fitted {
    /// The short training summary `adhsmm fit` prints to stderr.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} states from {} demos: Baum-Welch {} iterations ({}), log-likelihood {:.6}, visits per state {:?}",
            self.model.num_states(),
            self.segmentations.len(),
            self.iterations,
            if self.converged { "converged" } else { "not converged" },
            self.log_likelihood,
            self.visits
        )
    }
}

/// Fits an ADHSMM to demonstrations (see the module doc; SPEC section 8
/// `fit`). Deterministic: the same demos and options give the same model
/// file, byte for byte.
///
/// # Errors
/// [`HsmmError::Data`] saying what is missing: no demo, a demo shorter than
/// `nb_deriv`, demos of different position or input dimensions, fewer
/// observations than states, a state that no initial segment or no Viterbi
/// visit covers; [`HsmmError::DurationFit`] for a state with fewer visits
/// than duration components; [`HsmmError::EmissionFit`].
pub fn fit(demos: &[Demo], options: &FitOptions) -> Result<Fitted, HsmmError> {
    let k = options.states;
    let first = demos
        .first()
        .ok_or_else(|| HsmmError::Data("no demonstration".into()))?;
    let (d_pos, m) = (first.position_dim(), first.input_dim());
    let mut obs = Vec::with_capacity(demos.len());
    for (n, demo) in demos.iter().enumerate() {
        if demo.position_dim() != d_pos || demo.input_dim() != m {
            return Err(HsmmError::Data(format!(
                "demo {n}: {} positions and {} inputs, but demo 0 has {d_pos} and {m}",
                demo.position_dim(),
                demo.input_dim()
            )));
        }
        if demo.len() < options.nb_deriv {
            return Err(HsmmError::Data(format!(
                "demo {n}: {} rows, fewer than nb_deriv = {}",
                demo.len(),
                options.nb_deriv
            )));
        }
        obs.push(demo.observations(options.nb_deriv, options.dt));
    }
    let total: usize = obs.iter().map(|o| o.len()).sum();
    if total < k {
        return Err(HsmmError::Data(format!(
            "{total} observations in all, fewer than the K = {k} states need"
        )));
    }
    let e = d_pos * options.nb_deriv;
    let all: Vec<&[f64]> = obs.iter().flatten().map(|x| x.as_slice()).collect();
    let scale = variance_scale(&all, e);
    let psi = DMatrix::from_diagonal(&DVector::from_iterator(
        e,
        scale
            .iter()
            .map(|v| options.emission_regularization * v * total as f64 / k as f64),
    ));

    let mut hmm = initial_hmm(&obs, &all, &psi, options)?;
    let bw = BaumWelchOptions {
        max_iterations: options.max_iterations,
        tolerance: options.tolerance,
        psi,
    };
    let report = hmm.baum_welch(&obs, &bw)?;

    let mut segmentations = Vec::with_capacity(demos.len());
    for (n, o) in obs.iter().enumerate() {
        let (path, _) = hmm
            .viterbi(o)
            .map_err(|err| HsmmError::Data(format!("demo {n}: {err}")))?;
        segmentations.push(path);
    }
    let (prior, counts, samples) = segment_statistics(k, &segmentations, demos)?;
    let pooled: Vec<&Vec<f64>> = samples.iter().flatten().collect();
    let pooled_scale = gauss::gmm::variance_scale(&pooled, m + 1);
    let durations = samples
        .iter()
        .enumerate()
        .map(|(i, s)| {
            fit_duration(s, m, &pooled_scale, options)
                .map_err(|source| HsmmError::DurationFit { state: i, source })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let hsmm = Adhsmm::new(prior, counts, hmm.emissions().to_vec(), durations)?;
    let visit_counts: Vec<usize> = samples.iter().map(|s| s.len()).collect();
    let mut training = Map::new();
    let entries: [(&str, Value); 15] = [
        (
            "method",
            json!("HMM Baum-Welch (topology fixed), Viterbi segmentation, duration fit per state"),
        ),
        ("states", json!(k)),
        ("topology", json!(options.topology.to_string())),
        ("seed", json!(options.seed)),
        (
            "duration_components",
            json!(if m == 0 {
                0
            } else {
                options.duration_components
            }),
        ),
        ("input_dim", json!(m)),
        ("demos", json!(demos.len())),
        ("observations", json!(total)),
        ("iterations", json!(report.iterations)),
        ("converged", json!(report.converged)),
        ("log_likelihood", json!(report.log_likelihood)),
        (
            "emission_regularization",
            json!(options.emission_regularization),
        ),
        (
            "duration_regularization",
            json!(options.duration_regularization),
        ),
        ("duration_var_floor", json!(options.duration_var_floor)),
        ("visits", json!(visit_counts)),
    ];
    for (key, v) in entries {
        training.insert(key.into(), v);
    }
    let mut meta = Map::new();
    meta.insert("training".into(), Value::Object(training));
    let model = hsmm.to_model(options.nb_deriv, options.dt, meta)?;
    Ok(Fitted {
        model,
        iterations: report.iterations,
        converged: report.converged,
        log_likelihood: report.log_likelihood,
        segmentations,
        visits: visit_counts,
    })
}

/// `(prior, transition, duration samples per state)`.
type SegmentStatistics = (Vec<f64>, Vec<Vec<f64>>, Vec<Vec<Vec<f64>>>);

/// Prior, transition matrix (self-transitions 0; rows of states never left
/// all 0) and per-state duration samples `[u averaged over the visit,
/// log(visit length)]` of the segmentations `paths[n]` of `demos[n]`.
fn segment_statistics(
    k: usize,
    paths: &[Vec<usize>],
    demos: &[Demo],
) -> Result<SegmentStatistics, HsmmError> {
    let m = demos.first().map_or(0, |d| d.input_dim());
    let mut samples: Vec<Vec<Vec<f64>>> = vec![Vec::new(); k];
    let mut prior = vec![0.0; k];
    let mut counts = vec![vec![0.0; k]; k];
    for (path, demo) in paths.iter().zip(demos) {
        let vs = visits(path);
        let Some(first) = vs.first() else { continue };
        prior[first.state] += 1.0;
        for pair in vs.windows(2) {
            counts[pair[0].state][pair[1].state] += 1.0;
        }
        for v in &vs {
            let mut sample = vec![0.0; m + 1];
            for u in &demo.inputs[v.start..v.start + v.len] {
                for (s, x) in sample.iter_mut().zip(u) {
                    *s += x / v.len as f64;
                }
            }
            sample[m] = (v.len as f64).ln();
            samples[v.state].push(sample);
        }
    }
    if let Some(i) = samples.iter().position(|s| s.is_empty()) {
        return Err(HsmmError::Data(format!(
            "state {i} is never visited by the Viterbi segmentation of any demonstration \
             (too little data for K = {k} states)"
        )));
    }
    let visited: f64 = prior.iter().sum();
    prior.iter_mut().for_each(|p| *p /= visited);
    for row in &mut counts {
        let s: f64 = row.iter().sum();
        if s > 0.0 {
            for a in row.iter_mut() {
                *a /= s;
            }
        }
    }
    Ok((prior, counts, samples))
}

/// The HMM Baum-Welch starts from (left-right: K equal segments per demo;
/// full: k-means labels).
fn initial_hmm(
    obs: &[Vec<Vec<f64>>],
    all: &[&[f64]],
    psi: &DMatrix<f64>,
    options: &FitOptions,
) -> Result<Hmm<Gaussian>, HsmmError> {
    let k = options.states;
    let labels: Vec<Vec<usize>> = match options.topology {
        Topology::LeftRight => obs
            .iter()
            .map(|o| (0..o.len()).map(|t| t * k / o.len()).collect())
            .collect(),
        Topology::Full => {
            let flat = kmeans(all, k, options.seed)?;
            let mut it = flat.into_iter();
            obs.iter()
                .map(|o| it.by_ref().take(o.len()).collect())
                .collect()
        }
    };
    let flat: Vec<usize> = labels.iter().flatten().copied().collect();
    let mut emissions = Vec::with_capacity(k);
    for i in 0..k {
        let w: Vec<f64> = flat.iter().map(|&l| f64::from(u8::from(l == i))).collect();
        if w.iter().all(|&x| x == 0.0) {
            return Err(HsmmError::Data(format!(
                "state {i} gets no observation in the initial segmentation: the demos are too short for K = {k} states"
            )));
        }
        emissions.push(
            Gaussian::fit_weighted(all, &w, psi)
                .map_err(|source| HsmmError::EmissionFit { state: i, source })?,
        );
    }
    let (prior, transition) = match options.topology {
        Topology::LeftRight => {
            let mut prior = vec![0.0; k];
            prior[0] = 1.0;
            let mut a = vec![vec![0.0; k]; k];
            for (i, row) in a.iter_mut().enumerate() {
                let len = flat.iter().filter(|&&l| l == i).count() as f64 / obs.len() as f64;
                if i + 1 < k {
                    let leave = 1.0 / len.max(1.0);
                    row[i] = 1.0 - leave;
                    row[i + 1] = leave;
                } else {
                    row[i] = 1.0;
                }
            }
            (prior, a)
        }
        Topology::Full => {
            // Counts of the k-means labels, plus one of every kind, so that
            // every transition stays possible.
            let mut prior = vec![1.0; k];
            let mut a = vec![vec![1.0; k]; k];
            for l in &labels {
                prior[l[0]] += 1.0;
                for w in l.windows(2) {
                    a[w[0]][w[1]] += 1.0;
                }
            }
            let ps: f64 = prior.iter().sum();
            prior.iter_mut().for_each(|p| *p /= ps);
            for row in &mut a {
                let s: f64 = row.iter().sum();
                row.iter_mut().for_each(|x| *x /= s);
            }
            (prior, a)
        }
    };
    Hmm::new(prior, transition, emissions)
}

/// A state's duration model from its visits `[u.., log d]`: lognormal
/// without input, else a GMM of `K^D` components regularised relative to
/// `pooled_scale`, the variance of `[u, log d]` over the visits of all
/// states (a state whose visits all saw about the same input must not
/// extrapolate with huge slopes); the conditional variance of `log d` is
/// raised to the floor where below it.
fn fit_duration(
    samples: &[Vec<f64>],
    m: usize,
    pooled_scale: &[f64],
    options: &FitOptions,
) -> Result<Duration, duration::DurationError> {
    let em = EmOptions {
        components: options.duration_components,
        regularization: options.duration_regularization,
        variance_scale: Some(pooled_scale.to_vec()),
        seed: options.seed,
        ..EmOptions::default()
    };
    let floor = options.duration_var_floor;
    if m == 0 {
        let logs: Vec<f64> = samples.iter().map(|s| s[0]).collect();
        let ln = Lognormal::fit(&logs, &em)?;
        return Ok(Lognormal::new(ln.mu(), ln.var().max(floor))?.into());
    }
    let g = GmmDuration::fit(samples, &em)?;
    let mut comps = Vec::with_capacity(g.gmm().len());
    for c in g.gmm().components() {
        let cov = c.cov();
        let suu = cov.view((0, 0), (m, m)).into_owned();
        let sud = cov.view((0, m), (m, 1)).into_owned();
        let cond = match suu.clone().cholesky() {
            Some(ch) => cov[(m, m)] - (sud.transpose() * ch.solve(&sud))[(0, 0)],
            None => 0.0,
        };
        let mut cov = cov.clone();
        if cond < floor {
            cov[(m, m)] += floor - cond;
        }
        comps.push(Gaussian::new(c.mean().clone(), cov)?);
    }
    Ok(GmmDuration::new(Gmm::new(g.gmm().weights().to_vec(), comps)?)?.into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_statistics_count_visits_and_refuse_unvisited_states() {
        let demo = |u: f64, n: usize| Demo::new(vec![vec![0.0]; n], vec![vec![u]; n]).unwrap();
        let demos = [demo(1.0, 5), demo(3.0, 4)];
        let paths = [vec![0, 0, 1, 1, 1], vec![0, 2, 2, 1]];
        let (prior, a, samples) = segment_statistics(3, &paths, &demos).unwrap();
        assert_eq!(prior, vec![1.0, 0.0, 0.0]);
        assert_eq!(
            a,
            vec![vec![0.0, 0.5, 0.5], vec![0.0; 3], vec![0.0, 1.0, 0.0]]
        );
        assert_eq!(samples[1], vec![vec![1.0, 3f64.ln()], vec![3.0, 0.0]]);
        let e = segment_statistics(3, &paths[..1], &demos[..1]).unwrap_err();
        assert!(e.to_string().starts_with("state 2 is never visited"), "{e}");
        assert_eq!(
            visits(&[4, 4, 1]),
            vec![
                Visit {
                    state: 4,
                    start: 0,
                    len: 2
                },
                Visit {
                    state: 1,
                    start: 2,
                    len: 1
                }
            ]
        );
    }
}
