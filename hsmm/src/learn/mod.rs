//! Learning an HSMM from demonstrations (Rozo et al. 2016, section 4;
//! SPEC sections 1 and 8 `fit`).
//!
//! Observations `zeta_t = [x_t, dx_t, ddx_t]` by forward differences; the
//! emissions are initialised like PbD practice (left-right: K equal time
//! segments per recording; full: k-means) and trained by HMM Baum-Welch with the
//! topology fixed; every recording is segmented by its Viterbi path; each visit of
//! state i gives `[u averaged over the visit, log(visit length)]`, to which
//! the state's duration model is fitted ([`FitDuration`]: lognormal without
//! input, a GMM with `K^D` components over `[u, log d]` with one, or
//! geometric for an HMM); priors and transitions of the HSMM are counted
//! from the segmentations (self-transitions 0; a state never left is final).
//!
//! Modules: [`options`] (what to fit), [`recording`] (the training data),
//! [`segment`] (visits and the counts of the segmentations), this pipeline.
pub mod options;
pub mod recording;
pub mod segment;

pub use options::{FitOptions, Topology};
pub use recording::Recording;
pub use segment::{visits, Visit};

use crate::hmm::{BaumWelchOptions, Hmm};
use crate::{FitEmission, Hsmm, HsmmError, Model};
use duration::{DurationFitOptions, FitDuration};
use gauss::{kmeans, EmOptions};
use segment::segment_statistics;
use std::fmt;

/// How [`fit`] trained a model: the `training` object of the model file.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainingReport {
    /// What was done, in words.
    pub method: &'static str,
    /// K.
    pub states: usize,
    /// Topology of the training HMM.
    pub topology: Topology,
    /// Seed of k-means and of the duration GMMs.
    pub seed: u64,
    /// `K^D` (0 when the recordings have no input).
    pub duration_components: usize,
    /// Input dimension of the recordings.
    pub input_dim: usize,
    /// Number of recordings.
    pub recordings: usize,
    /// Observations in all.
    pub observations: usize,
    /// Baum-Welch iterations run.
    pub iterations: usize,
    /// Whether Baum-Welch converged.
    pub converged: bool,
    /// Total HMM log-likelihood of the observations.
    pub log_likelihood: f64,
    /// Emission regulariser (relative to the data's variance).
    pub emission_regularization: f64,
    /// Duration regulariser (relative to the pooled variance of `[u, log d]`).
    pub duration_regularization: f64,
    /// Least conditional variance of `log d`.
    pub duration_var_floor: f64,
    /// Visits per state.
    pub visits: Vec<usize>,
}

/// What [`fit`] says it did.
pub const FIT_METHOD: &str =
    "HMM Baum-Welch (topology fixed), Viterbi segmentation, duration fit per state";

/// The result of [`fit`]: the model and how it was trained.
#[derive(Debug, Clone, PartialEq)]
pub struct Fitted<E, D> {
    /// The model with its `nb_deriv` and `dt`.
    pub model: Model<E, D>,
    /// How it was trained.
    pub report: TrainingReport,
    /// The Viterbi segmentation of every recording.
    pub segmentations: Vec<Vec<usize>>,
}

impl<E, D> fmt::Display for Fitted<E, D> {
    /// The short training summary `adhsmm fit` prints to stderr.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let r = &self.report;
        write!(
            f,
            "{} states from {} demos: Baum-Welch {} iterations ({}), log-likelihood {:.6}, visits per state {:?}",
            r.states,
            self.segmentations.len(),
            r.iterations,
            if r.converged { "converged" } else { "not converged" },
            r.log_likelihood,
            r.visits
        )
    }
}

/// Fits an HSMM with emissions `E` and durations `D` to recordings (see the
/// module doc; SPEC section 8 `fit`): `fit::<Gaussian, DurationKind>` is the
/// ADHSMM of the model file, `fit::<Gaussian, Geometric>` an HMM.
/// Deterministic: the same recordings and options give the same model.
///
/// # Errors
/// [`HsmmError::Data`] saying what is missing: no recording, a recording shorter than
/// `nb_deriv`, recordings of different position or input dimensions, fewer
/// observations than states, a state that no initial segment or no Viterbi
/// visit covers; [`HsmmError::DurationFit`] for a state with fewer visits
/// than duration components; [`HsmmError::EmissionFit`].
pub fn fit<E: FitEmission, D: FitDuration>(
    recordings: &[Recording],
    options: &FitOptions,
) -> Result<Fitted<E, D>, HsmmError> {
    let k = options.states;
    let nb_deriv = options.nb_deriv;
    let first = recordings
        .first()
        .ok_or_else(|| HsmmError::Data("no demonstration".into()))?;
    let (d_pos, m) = (first.position_dim(), first.input_dim());
    let mut obs = Vec::with_capacity(recordings.len());
    for (n, rec) in recordings.iter().enumerate() {
        if rec.position_dim() != d_pos || rec.input_dim() != m {
            return Err(HsmmError::Data(format!(
                "demo {n}: {} positions and {} inputs, but demo 0 has {d_pos} and {m}",
                rec.position_dim(),
                rec.input_dim()
            )));
        }
        if rec.len() < nb_deriv.get() {
            return Err(HsmmError::Data(format!(
                "demo {n}: {} rows, fewer than nb_deriv = {nb_deriv}",
                rec.len(),
            )));
        }
        obs.push(rec.observations(nb_deriv, options.dt));
    }
    let total: usize = obs.iter().map(|o| o.len()).sum();
    if total < k {
        return Err(HsmmError::Data(format!(
            "{total} observations in all, fewer than the K = {k} states need"
        )));
    }
    let e = d_pos * nb_deriv.get();
    let all: Vec<&[f64]> = obs.iter().flatten().map(|x| x.as_slice()).collect();
    let emission_prior = E::data_prior(&all, e, options.emission_regularization, k);

    let mut hmm = initial_hmm::<E>(&obs, &all, &emission_prior, options)?;
    let bw = BaumWelchOptions {
        max_iterations: options.max_iterations,
        tolerance: options.tolerance,
        emission_prior,
    };
    let report = hmm.baum_welch(&obs, &bw)?;

    let mut segmentations = Vec::with_capacity(recordings.len());
    for (n, o) in obs.iter().enumerate() {
        let (path, _) = hmm
            .viterbi(o)
            .map_err(|err| HsmmError::Data(format!("demo {n}: {err}")))?;
        segmentations.push(path);
    }
    let (prior, counts, samples) = segment_statistics(k, &segmentations, recordings)?;
    let pooled: Vec<&Vec<f64>> = samples.iter().flatten().collect();
    let duration_options = DurationFitOptions {
        em: EmOptions {
            components: options.duration_components,
            regularization: options.duration_regularization,
            variance_scale: Some(gauss::gmm::variance_scale(&pooled, m + 1)),
            seed: options.seed,
            ..EmOptions::default()
        },
        var_floor: options.duration_var_floor,
    };
    let durations = samples
        .iter()
        .enumerate()
        .map(|(i, s)| {
            D::fit_visits(s, m, &duration_options)
                .map_err(|source| HsmmError::DurationFit { state: i, source })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let hsmm = Hsmm::new(prior, counts, hmm.emissions().to_vec(), durations)?;
    let model = Model::new(hsmm, nb_deriv, options.dt)?;
    let report = TrainingReport {
        method: FIT_METHOD,
        states: k,
        topology: options.topology,
        seed: options.seed,
        duration_components: if m == 0 {
            0
        } else {
            options.duration_components
        },
        input_dim: m,
        recordings: recordings.len(),
        observations: total,
        iterations: report.iterations,
        converged: report.converged,
        log_likelihood: report.log_likelihood,
        emission_regularization: options.emission_regularization,
        duration_regularization: options.duration_regularization,
        duration_var_floor: options.duration_var_floor,
        visits: samples.iter().map(|s| s.len()).collect(),
    };
    Ok(Fitted {
        model,
        report,
        segmentations,
    })
}

/// The HMM Baum-Welch starts from (left-right: K equal segments per demo;
/// full: k-means labels).
fn initial_hmm<E: FitEmission>(
    obs: &[Vec<Vec<f64>>],
    all: &[&[f64]],
    emission_prior: &E::Prior,
    options: &FitOptions,
) -> Result<Hmm<E>, HsmmError> {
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
    let dim = all.first().map_or(0, |x| x.len());
    let mut emissions = Vec::with_capacity(k);
    for i in 0..k {
        let w: Vec<f64> = flat.iter().map(|&l| f64::from(u8::from(l == i))).collect();
        if w.iter().all(|&x| x == 0.0) {
            return Err(HsmmError::Data(format!(
                "state {i} gets no observation in the initial segmentation: the demos are too short for K = {k} states"
            )));
        }
        emissions.push(
            E::fit_weighted(all, &w, dim, emission_prior).map_err(|source| {
                HsmmError::EmissionFit {
                    state: i,
                    source: Box::new(source),
                }
            })?,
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
