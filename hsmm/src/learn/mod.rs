//! Learning an HSMM from demonstrations (Rozo et al. 2016, section 4;
//! conventions sections 1 and 8 `fit`).
//!
//! Observations `zeta_t = [x_t, dx_t, ddx_t]` by forward differences; the
//! emissions are initialised like PbD practice (left-right: K equal time
//! segments per recording; full: k-means) and trained by HMM Baum-Welch with the
//! topology fixed; every recording is segmented by its Viterbi path; each visit of
//! state i gives `[u at the visit's last step, log(visit length)]`, to which
//! the state's duration model is fitted ([`FitDuration`]: lognormal without
//! input, a GMM with `K^D` components over `[u, log d]` with one, or
//! geometric for an HMM); priors and transitions of the HSMM are counted
//! from the segmentations (self-transitions 0; a state never left is final).
//!
//! That model is then the first of several seeded starts of the
//! semi-Markov EM (explicit-duration forward-backward, emissions and
//! durations learnt under the HSMM itself, through [`FitEmission`] and
//! [`FitDuration::refit`]: the same path for the model file's types and a
//! user's); the others start from a binary segmentation of each recording
//! into K segments by its changes, the same segmentation of the
//! recordings' mean, then random splits (left-right), or from k-means with
//! other seeds (full); the best objective is kept. The recordings are
//! segmented by the explicit-duration Viterbi path.
//!
//! Modules: [`options`] (what to fit), [`recording`] (the training data),
//! [`visits`](mod@visits) (visits and the counts of the segmentations),
//! `starts` (the starts' initial segmentations), this pipeline.
pub mod options;
pub mod recording;
mod starts;
pub(crate) mod threads;
pub mod visits;

pub use options::{FitOptions, Topology, DURATION_VAR_MAX, VAR_PER_STATE};
pub use recording::{read_frames, Recording, MAX_FRAME_DIM};
pub use visits::{visits, Visit};

use crate::hmm::{BaumWelchOptions, BaumWelchReport, Hmm};
use crate::semi_markov_em::{
    best_of_starts, segmentations as segment_paths, EmSettings, Sequence, WorkMeter,
};
use crate::transition::InputScale;
use crate::{FitEmission, Hsmm, HsmmError, InputTransitions, Model};
use duration::{DurationFitOptions, FitDuration};
use gauss::EmOptions;
use nalgebra::{DMatrix, DVector};
use starts::initial_labels;
use std::fmt;
use std::sync::Arc;
use visits::segment_statistics;

pub use crate::semi_markov_em::START_ITERATIONS;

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
    /// Baum-Welch iterations of the HMM initialisation.
    pub hmm_iterations: usize,
    /// HMM log-likelihood of the observations after Baum-Welch.
    pub hmm_log_likelihood: f64,
    /// What the semi-Markov EM climbed ([`OBJECTIVE`]).
    pub objective: &'static str,
    /// Its value for the returned model.
    pub objective_value: f64,
    /// Seeded starts of the semi-Markov EM.
    pub restarts: usize,
    /// The start whose result was kept (0: the HMM initialisation).
    pub best_start: usize,
    /// Semi-Markov EM iterations (the kept start's, all told).
    pub iterations: usize,
    /// Whether it reached its tolerance.
    pub converged: bool,
    /// Whether it stopped because its next E-step would have passed the
    /// work bound ([`FitOptions::with_max_terms`]).
    pub stopped_on_work_bound: bool,
    /// HSMM log-likelihood of the observations under the returned model.
    pub log_likelihood: f64,
    /// Free parameters of the model (for BIC).
    pub parameters: usize,
    /// Emission regulariser (relative to the data's variance).
    pub emission_regularization: f64,
    /// Duration regulariser (relative to the pooled variance of `[u, log d]`).
    pub duration_regularization: f64,
    /// Least conditional variance of `log d`.
    pub duration_var_floor: f64,
    /// Largest conditional variance of `log d` in the semi-Markov EM (the
    /// option's, or the default from the data).
    pub duration_var_max: f64,
    /// Visits per state.
    pub visits: Vec<usize>,
    /// Duration terms the semi-Markov E-steps summed, every start's: the
    /// fit's work ([`FitOptions::with_max_terms`]).
    pub duration_terms: u64,
    /// How K was chosen, when it was (`fit --states auto`).
    pub states_selection: Option<StatesSelection>,
}

/// How `fit --states auto` chose K: the criterion, every candidate tried
/// and the choice.
#[derive(Debug, Clone, PartialEq)]
pub struct StatesSelection {
    /// The criterion, in words.
    pub criterion: &'static str,
    /// Every K tried and what it gave.
    pub candidates: Vec<(usize, Candidate)>,
    /// The K chosen.
    pub chosen: usize,
}

/// A candidate K of [`StatesSelection`]: `(log-likelihood, parameters,
/// BIC)`, or why it could not be fitted.
pub type Candidate = Result<(f64, usize, f64), String>;

/// What the semi-Markov EM climbs (recorded in the model file).
pub const OBJECTIVE: &str =
    "HSMM log-likelihood of the demonstrations plus the log-priors of the regularisers (MAP)";

/// What [`fit`] says it did.
pub const FIT_METHOD: &str =
    "HMM Baum-Welch (topology fixed) and Viterbi segmentation as the first start, \
     then semi-Markov EM (explicit-duration forward-backward), best of the seeded starts";

/// The result of [`fit`]: the model and how it was trained.
#[derive(Debug, Clone, PartialEq)]
pub struct Fitted<E, D> {
    /// The model with its `nb_deriv` and `dt`.
    pub model: Model<E, D>,
    /// How it was trained.
    pub report: TrainingReport,
    /// The explicit-duration Viterbi segmentation of every recording.
    pub segmentations: Vec<Vec<usize>>,
    /// The semi-Markov objective after every iteration of the kept start:
    /// never decreasing.
    pub history: Vec<f64>,
    /// Whether the semi-Markov EM stopped at an M-step that would have
    /// lowered the objective (round-off, or a user's M-step that is not
    /// exact; see the module doc).
    pub stopped_on_decrease: bool,
}

impl<E, D> Fitted<E, D> {
    /// The Bayesian information criterion `-2 ln L + p ln N` of the
    /// model's likelihood (lower is better).
    pub fn bic(&self) -> f64 {
        let r = &self.report;
        -2.0 * r.log_likelihood + r.parameters as f64 * (r.observations as f64).ln()
    }
}

impl<E, D> fmt::Display for Fitted<E, D> {
    /// The short training summary `adhsmm fit` prints to stderr.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let r = &self.report;
        let state = match (
            r.converged,
            self.stopped_on_decrease,
            r.stopped_on_work_bound,
        ) {
            (true, _, false) => "converged",
            (true, _, true) => "converged; the other starts stopped at the work bound",
            (false, true, _) => "stopped: the next M-step would lower the objective",
            (false, false, true) => "stopped: the next E-step would pass the work bound",
            (false, false, false) => "not converged",
        };
        let n = |count: usize, one: &str| {
            let s = if count == 1 { "" } else { "s" };
            format!("{count} {one}{s}")
        };
        write!(
            f,
            "{} from {}: HMM Baum-Welch {}, then semi-Markov EM {} ({state}, best of {}: {}), objective {:.6} (penalised HSMM log-likelihood), log-likelihood {:.6}, visits per state {:?}, {:.1} M duration terms",
            n(r.states, "state"),
            n(self.segmentations.len(), "demo"),
            n(r.hmm_iterations, "iteration"),
            n(r.iterations, "iteration"),
            n(r.restarts, "start"),
            r.best_start,
            r.objective_value,
            r.log_likelihood,
            r.visits,
            r.duration_terms as f64 / 1e6,
        )
    }
}

/// Fits an HSMM with emissions `E` and durations `D` to recordings (see the
/// module doc; conventions section 8 `fit`): `fit::<Gaussian, DurationKind>` is the
/// ADHSMM of the model file, `fit::<Gaussian, Geometric>` an HMM.
/// Deterministic: the same recordings and options give the same model,
/// with any number of threads ([`FitOptions::with_threads`]).
///
/// # Errors
/// [`HsmmError::Data`] saying what is missing: no recording, a recording shorter than
/// `nb_deriv`, recordings of different position or input dimensions, fewer
/// observations than states, a state that no initial segment or no Viterbi
/// visit covers; [`HsmmError::DurationFit`] for a state with fewer visits
/// than duration components; [`HsmmError::EmissionFit`].
pub fn fit<E, D>(recordings: &[Recording], options: &FitOptions) -> Result<Fitted<E, D>, HsmmError>
where
    E: FitEmission,
    D: FitDuration,
{
    let k = options.states;
    let (obs, m) = observations(recordings, options)?;
    let frames = recordings[0].num_frames().max(1);
    let e = recordings[0].position_dim() * options.nb_deriv.get() * frames;
    let all: Vec<&[f64]> = obs.iter().flatten().map(|x| x.as_slice()).collect();
    let emission_prior = E::data_prior(&all, e, frames, options.emission_regularization, k);
    let var_max = options
        .duration_var_max
        .unwrap_or_else(|| default_var_max(&obs, k, options.duration_var_floor));

    // The HMM stage, and the first HSMM from its Viterbi segmentations.
    let HmmStage {
        hmm,
        report: hmm_report,
        paths,
    } = hmm_stage::<E>(&obs, &all, &emission_prior, options)?;
    let (prior, counts, samples) = segment_statistics(k, m, &paths, recordings)?;
    let duration_options = duration_fit_options(&samples, m, options);
    let with_transitions = |h: Hsmm<E, D>| match options.transition_inputs.is_empty() {
        true => Ok(h),
        false => {
            let t = InputTransitions::constant(h.transition(), options.transition_inputs.clone())?;
            h.with_input_transitions(t)
        }
    };
    let durations = fit_durations::<D>(&samples, m, &duration_options)?;
    let mut first = Some(with_transitions(Hsmm::new(
        prior,
        counts,
        hmm.emissions().to_vec(),
        durations,
    )?)?);

    // The semi-Markov stage (module doc): the HMM's start, then the others.
    let from_labels = |labels: &[Vec<usize>]| {
        let emissions = label_emissions::<E>(labels, &all, &emission_prior, k)?;
        let (prior, counts, samples) = segment_statistics(k, m, labels, recordings)?;
        let durations = fit_durations::<D>(&samples, m, &duration_options)?;
        with_transitions(Hsmm::new(prior, counts, emissions, durations)?)
    };
    let starts = (0..options.restarts).map(|r| match first.take() {
        Some(h) => Ok(h),
        None => from_labels(&initial_labels(&obs, &all, options, r)?),
    });
    let seqs: Vec<Sequence> = obs
        .iter()
        .zip(recordings)
        .map(|(o, r)| Sequence {
            obs: o,
            inputs: &r.inputs,
        })
        .collect();
    let settings = EmSettings {
        max_iterations: options.em_iterations,
        tolerance: options.em_tolerance,
        emission_prior: emission_prior.clone(),
        duration_psi: duration_priors(&samples, m, &duration_options, options),
        duration_var_floor: options.duration_var_floor,
        duration_var_max: var_max,
        end_in_last: options.topology == Topology::LeftRight,
        threads: options.threads().get(),
        work: Arc::new(WorkMeter::new(options.max_terms)),
        transition_scale: (!options.transition_inputs.is_empty()).then(|| {
            let rows = recordings
                .iter()
                .flat_map(|r| r.inputs.iter().map(Vec::as_slice));
            InputScale::of(rows, &options.transition_inputs)
        }),
    };
    let (best, em, best_start) =
        best_of_starts(starts, &seqs, &settings).map_err(|e| naming_the_cap(e, var_max))?;
    let segmentations = segment_paths(&best, &seqs, settings.end_in_last)?;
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
        observations: all.len(),
        hmm_iterations: hmm_report.iterations,
        hmm_log_likelihood: hmm_report.log_likelihood,
        objective: OBJECTIVE,
        objective_value: em.objective(),
        restarts: options.restarts,
        best_start,
        iterations: em.iterations,
        converged: em.converged,
        stopped_on_work_bound: em.stopped_on_work_bound,
        log_likelihood: em.log_likelihood,
        parameters: parameter_count(&best),
        emission_regularization: options.emission_regularization,
        duration_regularization: options.duration_regularization,
        duration_var_floor: options.duration_var_floor,
        duration_var_max: var_max,
        visits: (0..k)
            .map(|i| {
                segmentations
                    .iter()
                    .map(|p| visits(p).iter().filter(|v| v.state == i).count())
                    .sum()
            })
            .collect(),
        duration_terms: settings.work.used(),
        states_selection: None,
    };
    Ok(Fitted {
        model: Model::new(best, options.nb_deriv, options.dt)?,
        report,
        segmentations,
        history: em.history,
        stopped_on_decrease: em.stopped_on_decrease,
    })
}

/// What the HMM stage of [`fit`] gives the semi-Markov one.
struct HmmStage<E> {
    /// The HMM after Baum-Welch.
    hmm: Hmm<E>,
    /// How Baum-Welch went.
    report: BaumWelchReport,
    /// The Viterbi path of every recording under it.
    paths: Vec<Vec<usize>>,
}

/// The HMM stage of [`fit`]: Baum-Welch from the first start's labels,
/// its report and the Viterbi path of every recording.
fn hmm_stage<E: FitEmission>(
    obs: &[Vec<Vec<f64>>],
    all: &[&[f64]],
    emission_prior: &E::Prior,
    options: &FitOptions,
) -> Result<HmmStage<E>, HsmmError> {
    let labels = initial_labels(obs, all, options, 0)?;
    let mut hmm = initial_hmm::<E>(obs, all, emission_prior, &labels, options)?;
    let bw = BaumWelchOptions {
        max_iterations: options.max_iterations,
        tolerance: options.tolerance,
        emission_prior: emission_prior.clone(),
    };
    let report = hmm.baum_welch_threads(obs, &bw, options.threads())?;
    let paths = obs
        .iter()
        .enumerate()
        .map(|(n, o)| {
            hmm.viterbi(o)
                .map(|(path, _)| path)
                .map_err(|err| HsmmError::Data(format!("demo {n}: {err}")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(HmmStage { hmm, report, paths })
}

/// The error of a fit whose every start failed as infeasible, saying what
/// the user can change; any other error as it is.
fn naming_the_cap(e: HsmmError, var_max: f64) -> HsmmError {
    match e {
        HsmmError::Infeasible(m) => {
            let demo = m.split(':').next().unwrap_or("a demonstration");
            HsmmError::Infeasible(format!(
                "{demo}: no start of the semi-Markov EM can segment it, its durations too short \
                 under the cap {var_max} on the variance of ln d (a larger cap or fewer states \
                 may admit it)"
            ))
        }
        e => e,
    }
}

/// One recording's observations `zeta_t`, T rows of E.
type Observations = Vec<Vec<f64>>;

/// The observations `zeta` of every recording ([`Recording::checked_observations`])
/// and the number of input values the durations read, after the checks of
/// [`fit`]'s errors.
fn observations(
    recordings: &[Recording],
    options: &FitOptions,
) -> Result<(Vec<Observations>, usize), HsmmError> {
    let nb_deriv = options.nb_deriv;
    let first = recordings
        .first()
        .ok_or_else(|| HsmmError::Data("no demonstration".into()))?;
    let (d_pos, m_all) = (first.position_dim(), first.input_dim());
    // The durations read the first m input values, the transitions theirs.
    let m = options.duration_inputs.unwrap_or(m_all);
    if m > m_all {
        return Err(HsmmError::Data(format!(
            "the durations read {m} input values, but the demonstrations have {m_all}"
        )));
    }
    if let Some(x) = options.transition_inputs.iter().find(|&&x| x >= m_all) {
        return Err(HsmmError::Data(format!(
            "the transitions read input {x}, but the demonstrations have {m_all} inputs"
        )));
    }
    let mut obs = Vec::with_capacity(recordings.len());
    for (n, rec) in recordings.iter().enumerate() {
        if rec.num_frames() != first.num_frames() {
            return Err(HsmmError::Data(format!(
                "demo {n}: {} task frames, but demo 0 has {}",
                rec.num_frames(),
                first.num_frames()
            )));
        }
        if rec.position_dim() != d_pos || rec.input_dim() != m_all {
            return Err(HsmmError::Data(format!(
                "demo {n}: {} positions and {} inputs, but demo 0 has {d_pos} and {m_all}",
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
        let o = rec
            .checked_observations(nb_deriv, options.dt)
            .map_err(|e| HsmmError::Data(format!("demo {n}: {e}")))?;
        obs.push(o);
    }
    let total: usize = obs.iter().map(|o| o.len()).sum();
    if total < options.states {
        return Err(HsmmError::Data(format!(
            "{total} observations in all, fewer than the K = {} states need",
            options.states
        )));
    }
    Ok((obs, m))
}

/// How the first duration models are fitted to the `[u, log d]` samples of
/// each state's visits: the options' EM, its variance scale over the
/// samples of every state.
fn duration_fit_options(
    samples: &[Vec<Vec<f64>>],
    m: usize,
    options: &FitOptions,
) -> DurationFitOptions {
    let pooled: Vec<&Vec<f64>> = samples.iter().flatten().collect();
    DurationFitOptions {
        em: EmOptions {
            components: options.duration_components,
            regularization: options.duration_regularization,
            variance_scale: Some(gauss::gmm::variance_scale(&pooled, m + 1)),
            seed: options.seed,
            ..EmOptions::default()
        },
        var_floor: options.duration_var_floor,
    }
}

/// Each state's prior scatter over `[u, ln d]` for the semi-Markov EM:
/// the duration regularisation times the pooled variance scale, times the
/// state's visits per component.
fn duration_priors(
    samples: &[Vec<Vec<f64>>],
    m: usize,
    duration_options: &DurationFitOptions,
    options: &FitOptions,
) -> Vec<DMatrix<f64>> {
    let components = if m == 0 {
        1
    } else {
        options.duration_components
    };
    let scale = duration_options
        .em
        .variance_scale
        .clone()
        .unwrap_or_default();
    samples
        .iter()
        .map(|s| {
            let n = s.len() as f64 / components as f64;
            DMatrix::from_diagonal(&DVector::from_iterator(
                m + 1,
                scale
                    .iter()
                    .map(|v| options.duration_regularization * v * n),
            ))
        })
        .collect()
}

/// Bytes a fit's E-steps take per observation and state of a demonstration
/// in flight: its log-emission and conditioned duration, the posterior
/// passes' per-step entries and the segments kept for the M-step
/// (measured: 165-280 B on demonstrations of 10 000-30 000 rows at K = 6-40).
pub const FIT_BYTES_PER_CELL: u64 = 320;

/// Bytes of the duration-weight table each E-step thread may hold.
const WEIGHT_TABLE_BYTES: u64 = 16 << 20;

/// Bytes a fit holds per observation and state of every demonstration
/// during an E-step: the posterior, its log-emission and its conditioned
/// duration (all prepared before the recursions run, so that their work is
/// counted first).
pub const HELD_BYTES_PER_CELL: u64 = 80;

/// The memory [`fit`] takes, estimated before it starts, for demonstrations
/// of `lengths` observations of `emission_dim` values under `options`:
/// the observations, [`HELD_BYTES_PER_CELL`] per observation and state of
/// every demonstration, and for the demonstrations in flight (the longest,
/// one per thread) [`FIT_BYTES_PER_CELL`] per observation and state and a
/// weight table.
pub fn fit_memory(lengths: &[usize], emission_dim: usize, options: &FitOptions) -> u64 {
    let k = options.states() as u64;
    let total: u64 = lengths.iter().map(|&t| t as u64).sum();
    let mut longest: Vec<u64> = lengths.iter().map(|&t| t as u64).collect();
    longest.sort_unstable_by(|a, b| b.cmp(a));
    let in_flight: u64 = longest.iter().take(options.threads().get()).sum();
    let observations = total.saturating_mul(8 * emission_dim as u64 + 32);
    let posteriors = total.saturating_mul(k).saturating_mul(HELD_BYTES_PER_CELL);
    let e_steps = in_flight
        .saturating_mul(k)
        .saturating_mul(FIT_BYTES_PER_CELL)
        .saturating_add(WEIGHT_TABLE_BYTES.saturating_mul(options.threads().get() as u64));
    observations
        .saturating_add(posteriors)
        .saturating_add(e_steps)
}

/// The default cap on the variance of `ln d` (see
/// [`FitOptions::with_duration_var_max`]): `min(DURATION_VAR_MAX,
/// VAR_PER_STATE * K * v)`, `v` the sample variance of the recordings'
/// log-lengths, at least `floor`; [`DURATION_VAR_MAX`] for one recording.
fn default_var_max(obs: &[Vec<Vec<f64>>], k: usize, floor: f64) -> f64 {
    let n = obs.len();
    if n < 2 {
        return DURATION_VAR_MAX;
    }
    let logs: Vec<f64> = obs.iter().map(|o| (o.len() as f64).ln()).collect();
    let mean = logs.iter().sum::<f64>() / n as f64;
    let v = logs.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    (VAR_PER_STATE * k as f64 * v)
        .min(DURATION_VAR_MAX)
        .max(floor)
}

/// Free parameters of an HSMM (for BIC): per state the emission's and the
/// duration model's ([`FitEmission::parameters`],
/// [`FitDuration::parameters`]), plus the prior and transition entries that
/// are neither 0 nor forced by a row summing to 1 (for input-dependent
/// transitions, each such entry has a weight per input read and a bias).
pub fn parameter_count<E: FitEmission, D: FitDuration>(model: &Hsmm<E, D>) -> usize {
    let free = |row: &[f64]| row.iter().filter(|&&a| a > 0.0).count().saturating_sub(1);
    let per_entry = 1 + model.input_transitions().map_or(0, |t| t.inputs().len());
    model.emissions().iter().map(E::parameters).sum::<usize>()
        + model.durations().iter().map(D::parameters).sum::<usize>()
        + free(model.prior())
        + per_entry * model.transition().iter().map(|r| free(r)).sum::<usize>()
}

/// Each state's emission fitted to the observations its label holds.
fn label_emissions<E: FitEmission>(
    labels: &[Vec<usize>],
    all: &[&[f64]],
    emission_prior: &E::Prior,
    k: usize,
) -> Result<Vec<E>, HsmmError> {
    let flat: Vec<usize> = labels.iter().flatten().copied().collect();
    let dim = all.first().map_or(0, |x| x.len());
    (0..k)
        .map(|i| {
            let w: Vec<f64> = flat.iter().map(|&l| f64::from(u8::from(l == i))).collect();
            if w.iter().all(|&x| x == 0.0) {
                return Err(HsmmError::Data(format!(
                    "state {i} gets no observation in the initial segmentation: the demos are too short for K = {k} states"
                )));
            }
            E::fit_weighted(all, &w, dim, emission_prior).map_err(|source| HsmmError::EmissionFit {
                state: i,
                source: Box::new(source),
            })
        })
        .collect()
}

/// The HMM Baum-Welch starts from: emissions of the initial `labels`;
/// left-right: stay probabilities from the mean segment length; full:
/// counts of the labels' transitions.
fn initial_hmm<E: FitEmission>(
    obs: &[Vec<Vec<f64>>],
    all: &[&[f64]],
    emission_prior: &E::Prior,
    labels: &[Vec<usize>],
    options: &FitOptions,
) -> Result<Hmm<E>, HsmmError> {
    let k = options.states;
    let flat: Vec<usize> = labels.iter().flatten().copied().collect();
    let emissions = label_emissions::<E>(labels, all, emission_prior, k)?;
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
            for l in labels {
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

/// Each state's duration model fitted to its visits' `[u, log d]` samples.
fn fit_durations<D: FitDuration>(
    samples: &[Vec<Vec<f64>>],
    input_dim: usize,
    options: &DurationFitOptions,
) -> Result<Vec<D>, HsmmError> {
    samples
        .iter()
        .enumerate()
        .map(|(i, s)| {
            D::fit_visits(s, input_dim, options)
                .map_err(|source| HsmmError::DurationFit { state: i, source })
        })
        .collect()
}
