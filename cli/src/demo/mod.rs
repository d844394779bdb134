//! `adhsmm demo`: the paper's two experiments (Rozo et al. 2016, section 4)
//! on the simulated WAM: demonstrations by the scripted teacher, learning,
//! reproduction on the arm with the LQR of eq. (21)-(22), trials over many
//! partners and bottles, figures, and a report of every claim of sections
//! 4.1.1 and 4.2.1 beside what was measured.
//!
//! - Pouring (4.1): six demonstrations (three almost empty, three full
//!   bottles), an ADHSMM of 6 states over `[q6, q7, dq6, dq7]` with
//!   `K^D = 1` durations conditioned on the bottle's weight, reproduced for
//!   the two demonstrated bottles and a half-full one.
//! - Handover and transport (4.2): twelve demonstrations (four per partner
//!   speed), 9 states over `[x, dx]` with `K^D = 2` durations conditioned on
//!   the partner's 3-D hand position (the paper's input; `--handover-input
//!   distance-speed` for the variant); reproduced online with a slow and a
//!   fast partner (reactive), one who stops early and resumes when the
//!   robot moves (proactive, Fig. 7), the same partner without the stop,
//!   and one who never resumes.
//! - Both are learned from [`DemoOptions::draws`] demonstration draws
//!   ([`draw_seed`]); the handover in two settings ([`Setting`]: the
//!   paper's one collaborator, and varied partners beyond it). Claims are
//!   judged on every draw of the paper's setting, trials run over every
//!   draw of both.
//!
//! - Beyond the paper, a handover with a choice (its section 5): the partner
//!   shows which of two places the object goes to (`choice.rs`); and
//!   partners at other places, a task-parameterised ADHSMM with the
//!   partner's frame against the base-frame model (`places.rs`).
//!
//! Layout of the output folder: `pouring/` (`empty_1..3.csv`,
//! `full_1..3.csv`, `model.json`, reproductions, figures), `handover/`
//! (`low_1..4.csv`, `medium_1..4.csv`, `fast_1..4.csv`, `model.json`,
//! reproductions, figures), `choice/` (`left_1..6.csv`, `front_1..6.csv`,
//! `model.json`, `model_constant.json`, reproductions, figure), `places/`
//! (`place{1..4}_{low,medium,fast}.csv`, `model_tp.json`,
//! `model_tp_follow.json`, `model_base.json`, reproductions, figures),
//! `report.md`, `report.json`, `trials.png`.

mod choice;
mod figs;
mod handover;
mod places;
mod pouring;
mod report;
mod trials;

pub use handover::{HandoverInput, Setting};

use crate::CliError;
use csv_table::Table;
use duration::DurationKind;
use gauss::Gaussian;
use hsmm::{most_likely_state, Fitted, Recording};
use model_file::ModelFile;
use std::io::Write as _;
use std::path::Path;
use std::time::Instant;

/// Seed of every random draw of the demo: the same run, bit for bit.
pub const SEED: u64 = 2016;

/// The seed of demonstration draw `d`: the pouring demonstrations are drawn
/// from it, the handover's from the next seed. Draw 0 (seeds 2016 and 2017)
/// gives the figures and the showcase runs.
pub fn draw_seed(d: usize) -> u64 {
    SEED + 100 * d as u64
}

/// What the demo runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DemoOptions {
    /// The input of the handover model shown in the reproductions.
    pub handover_input: HandoverInput,
    /// Partners per handover condition and draw, and bottles of the
    /// pouring trials.
    pub trials: usize,
    /// Demonstration draws per setting.
    pub draws: usize,
}

impl Default for DemoOptions {
    fn default() -> Self {
        DemoOptions {
            handover_input: HandoverInput::Position,
            trials: 20,
            draws: 5,
        }
    }
}

/// A progress line on standard output, as the phases finish.
struct Progress(Instant);

impl Progress {
    fn line(&self, text: &str) {
        let mut out = std::io::stdout();
        let _ = writeln!(out, "[{:5.1} s] {text}", self.0.elapsed().as_secs_f64());
        let _ = out.flush();
    }
}

/// One demonstration draw in the paper's setting: both experiments learned
/// from it, and the showcase runs of its handover model.
pub struct Draw {
    /// The seed of the draw ([`draw_seed`]).
    pub seed: u64,
    /// The pouring experiment.
    pub pour: pouring::Pouring,
    /// Its reproductions for the almost empty, half-full and full bottles.
    pub pour_reps: Vec<pouring::PourRep>,
    /// The handover experiment.
    pub exp: handover::Experiment,
    /// Its showcase runs (Fig. 5C, 6, 7).
    pub shows: Vec<(&'static str, handover::Outcome)>,
}

/// What every experiment of the demo gave, from which the files are
/// written.
struct Results {
    /// The draws of the paper's setting; the first gives the figures.
    draws: Vec<Draw>,
    /// The pouring trials of the first draw.
    pour_trials: trials::PourStats,
    /// The handover trials: the paper's setting, then the generalisation.
    hand_trials: Vec<trials::SettingTrials>,
    /// The handover with a choice (beyond the paper).
    choice: choice::ChoiceResults,
    /// Partners at other places (beyond the paper).
    places: places::PlacesResults,
}

/// Runs both experiments and the trials, then writes every file under
/// `out` from their results; returns the claims table.
///
/// # Errors
/// Options out of range, a simulation or learning failure, or a file that
/// cannot be written.
pub fn run(out: &Path, opts: &DemoOptions) -> Result<String, CliError> {
    if !(1..=1000).contains(&opts.trials) {
        return Err(CliError::input(format!(
            "--trials {}: expected 1 to 1000",
            opts.trials
        )));
    }
    if !(1..=20).contains(&opts.draws) {
        return Err(CliError::input(format!(
            "--draws {}: expected 1 to 20",
            opts.draws
        )));
    }
    create_dir(out)?;
    let progress = Progress(Instant::now());
    progress.line(&format!(
        "adhsmm demo: the experiments of Rozo et al. 2016 on the simulated WAM (files in {})",
        out.display()
    ));
    let results = experiments(opts, &progress)?;
    let table = write(out, opts, &results, &progress)?;
    progress.line(&format!(
        "report: report.md, report.json ({:.1} s in all)",
        progress.0.elapsed().as_secs_f64()
    ));
    Ok(table)
}

/// Every experiment and trial, each followed by its progress line.
fn experiments(opts: &DemoOptions, progress: &Progress) -> Result<Results, CliError> {
    // Every draw on the machine's cores: the demonstrations, both fits and
    // the showcase runs of each.
    let draws = parallel(opts.draws, |d| {
        let seed = draw_seed(d);
        let (pour, pour_reps) = pouring::run(seed)?;
        let exp = handover::learn(Setting::Paper, seed + 1, Some(opts.handover_input))?;
        let shows = report::handover_showcase(&exp, opts.handover_input)?;
        Ok(Draw {
            seed,
            pour,
            pour_reps,
            exp,
            shows,
        })
    })?;
    log_paper_setting(progress, &draws);
    let general = parallel(opts.draws, |d| {
        handover::learn(Setting::Generalisation, draw_seed(d) + 1, None)
    })?;
    progress.line("generalisation setting: models learned for every draw");
    let pour_trials = trials::pouring(&draws[0].pour, opts.trials)?;
    progress.line(&format!(
        "pouring trials: {} bottles (fill 0.1-1.0), correlation fill/duration {:.3}, least poured {:.3}",
        pour_trials.runs.len(),
        pour_trials.correlation(),
        pour_trials.min_poured()
    ));
    let paper_exps: Vec<&handover::Experiment> = draws.iter().map(|d| &d.exp).collect();
    let general_refs: Vec<&handover::Experiment> = general.iter().collect();
    let mut hand_trials = vec![trials::handover(&paper_exps, opts.trials)?];
    if !general_refs.is_empty() {
        hand_trials.push(trials::handover(&general_refs, opts.trials)?);
    }
    progress.line(&format!(
        "handover trials: {} draws x {} conditions x {} partners; paper's setting {} controllers, generalisation {}",
        opts.draws,
        trials::trial_conditions().len(),
        opts.trials,
        trials::variants(Setting::Paper).len(),
        trials::variants(Setting::Generalisation).len()
    ));
    let choice = choice::run(opts.trials)?;
    log_choice(progress, &choice, opts.trials);
    let places = places::run_all(opts.trials)?;
    log_places(progress, &places, opts.trials);
    Ok(Results {
        draws,
        pour_trials,
        hand_trials,
        choice,
        places,
    })
}

/// The progress lines of the paper's setting: the first draw's models and
/// showcase runs, and the draws' seeds.
fn log_paper_setting(progress: &Progress, draws: &[Draw]) {
    let first = &draws[0];
    progress.line(&format!(
        "== Pouring (4.1): 6 demonstrations, model ({}), reproductions: {}",
        first.pour.fitted,
        first
            .pour_reps
            .iter()
            .map(|r| format!("fill {:.2} -> {} steps", r.fill, r.states.len()))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    progress.line(&format!(
        "== Handover (4.2), the paper's setting: 12 demonstrations, models fitted: paper's (3-D hand, K^D = 2), plain HSMM; paper's: {}",
        first.exp.paper().fitted
    ));
    for (name, o) in &first.shows {
        progress.line(&format!(
            "   {name}: object {}, closest approach {:.3} m, end {:.2} s, states {}",
            o.grasp
                .map_or("NOT taken".to_string(), |g| format!("taken at {g:.2} s")),
            o.closest,
            o.end_time,
            o.runs()
        ));
    }
    progress.line(&format!(
        "draws: {} demonstration seeds learned in the paper's setting ({})",
        draws.len(),
        draws
            .iter()
            .map(|d| d.seed.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    ));
}

/// The progress lines of the handover with a choice.
fn log_choice(progress: &Progress, choice: &choice::ChoiceResults, trials: usize) {
    progress.line(&format!(
        "a handover with a choice (beyond the paper): {} demonstrations, {} partners per condition; delivered where shown: {}",
        choice.exp.demos.len(),
        trials,
        choice
            .trials
            .iter()
            .map(|t| format!("{} / {} {:.0} %", t.condition, t.model, 100.0 * t.rate()))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    for (name, o) in &choice.shows {
        progress.line(&format!(
            "   {name}: object {}, end {:.3} m from its place, states {}",
            o.grasp
                .map_or("NOT taken".to_string(), |g| format!("taken at {g:.2} s")),
            o.end_error,
            o.runs()
        ));
    }
}

/// The progress line of the partners at other places.
fn log_places(progress: &Progress, places: &places::PlacesResults, trials: usize) {
    progress.line(&format!(
        "partners at other places (beyond the paper): {} demonstrations at {} places, {} partners per offset; delivered at offsets up to {:.0} cm: {}",
        places.exp.demos.len(),
        places::DEMO_DIRECTIONS.len(),
        trials,
        100.0 * places::DEMO_RADIUS,
        (0..places::MODELS.len())
            .map(|m| {
                let (k, n) = places.pooled(m, places::DEMO_RADIUS);
                format!("{} {k} of {n}", places::MODELS[m])
            })
            .collect::<Vec<_>>()
            .join(", ")
    ));
}

/// Every file under `out` from the results: the experiments' files, the
/// figures, the report; returns the claims table.
fn write(
    out: &Path,
    opts: &DemoOptions,
    r: &Results,
    progress: &Progress,
) -> Result<String, CliError> {
    let first = &r.draws[0];
    let claims = report::claims(&r.draws, &r.pour_trials, &r.hand_trials)?;
    pouring::write(&out.join("pouring"), &first.pour, &first.pour_reps)?;
    handover::write(&out.join("handover"), &first.exp, &first.shows)?;
    choice::write(&out.join("choice"), &r.choice)?;
    places::write(&out.join("places"), &r.places)?;
    let mut figures = figs::all(
        out,
        &first.pour,
        &first.pour_reps,
        &first.exp,
        &first.shows,
        &r.hand_trials,
    )?;
    figures.push(figs::choice(out, &r.choice)?);
    figures.extend(figs::places(out, &r.places)?);
    progress.line(&format!("figures: {} PNG files", figures.len()));
    report::write(
        out,
        opts,
        &claims,
        &figures,
        &r.pour_trials,
        &r.hand_trials,
        report::Beyond {
            choice: &r.choice.trials,
            places: &r.places,
        },
    )
}

/// Runs `jobs` on the machine's cores, each thread taking the next job
/// from a shared counter (runs differ in length), and returns the results
/// in job order: the same for any number of threads; the first error in
/// that order.
pub(crate) fn parallel<T: Send, F: Fn(usize) -> Result<T, CliError> + Sync>(
    jobs: usize,
    f: F,
) -> Result<Vec<T>, CliError> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .clamp(1, jobs.max(1));
    let next = AtomicUsize::new(0);
    let done = std::thread::scope(|s| {
        let workers: Vec<_> = (0..threads)
            .map(|_| {
                s.spawn(|| {
                    let mut mine = Vec::new();
                    loop {
                        let j = next.fetch_add(1, Ordering::Relaxed);
                        if j >= jobs {
                            break mine;
                        }
                        mine.push((j, f(j)));
                    }
                })
            })
            .collect();
        workers.into_iter().map(|w| w.join()).collect::<Vec<_>>()
    });
    let mut slots: Vec<Option<Result<T, CliError>>> = (0..jobs).map(|_| None).collect();
    for worker in done {
        let mine = worker.map_err(|_| CliError::input("a trial thread panicked"))?;
        for (j, r) in mine {
            slots[j] = Some(r);
        }
    }
    slots
        .into_iter()
        .map(|r| r.unwrap_or_else(|| Err(CliError::input("a trial was not run"))))
        .collect()
}

fn create_dir(dir: &Path) -> Result<(), CliError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| CliError::input(format!("{}: cannot create the folder: {e}", dir.display())))
}

/// Writes a table under `dir`.
fn save_table(dir: &Path, name: &str, table: &Table) -> Result<(), CliError> {
    Ok(table.write_file(dir.join(name))?)
}

/// Writes a model file under `dir`.
fn save_model(dir: &Path, name: &str, model: &ModelFile) -> Result<(), CliError> {
    Ok(model.save(dir.join(name))?)
}

/// The 95 % quantile of the chi-square distribution with 1..=6 degrees of
/// freedom.
const CHI2_95: [f64; 6] = [3.841, 5.991, 7.815, 9.488, 11.070, 12.592];

/// Share of the observations of `demos` (components `dims` of `zeta_t`)
/// inside the 95 % region of the Gaussian of their Viterbi state: how well
/// the states encode the demonstrations (Fig. 2A, 5A).
fn within_95(
    fitted: &Fitted<Gaussian, DurationKind>,
    demos: &[Recording],
    dims: &[usize],
) -> Result<f64, CliError> {
    let model = &fitted.model;
    let limit = dims
        .len()
        .checked_sub(1)
        .and_then(|i| CHI2_95.get(i))
        .copied()
        .ok_or_else(|| CliError::input("within_95: 1 to 6 components"))?;
    let (mut inside, mut total) = (0usize, 0usize);
    let covs = model
        .emissions()
        .iter()
        .map(|g| {
            let c = nalgebra::DMatrix::from_fn(dims.len(), dims.len(), |a, b| {
                g.cov()[(dims[a], dims[b])]
            });
            c.try_inverse()
                .ok_or_else(|| CliError::input("within_95: a singular covariance"))
        })
        .collect::<Result<Vec<_>, _>>()?;
    for (demo, path) in demos.iter().zip(&fitted.segmentations) {
        for (zeta, &s) in demo
            .observations(model.nb_deriv(), model.dt())
            .iter()
            .zip(path)
        {
            let mean = model.emissions()[s].mean();
            let d = nalgebra::DVector::from_fn(dims.len(), |a, _| zeta[dims[a]] - mean[dims[a]]);
            let m2 = (d.transpose() * &covs[s] * &d)[(0, 0)];
            inside += usize::from(m2 <= limit);
            total += 1;
        }
    }
    Ok(inside as f64 / total.max(1) as f64)
}
