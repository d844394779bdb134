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
//!   robot moves (proactive, Fig. 7) and one who never resumes.
//!
//! Layout of the output folder: `pouring/` (`empty_1..3.csv`,
//! `full_1..3.csv`, `model.json`, reproductions, figures), `handover/`
//! (`low_1..4.csv`, `medium_1..4.csv`, `fast_1..4.csv`, `model.json`,
//! reproductions, figures), `report.md`, `report.json`, `trials.png`.

mod figs;
mod handover;
mod pouring;
mod report;
mod trials;

pub use handover::HandoverInput;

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

/// What the demo runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DemoOptions {
    /// The input of the handover model shown in the reproductions.
    pub handover_input: HandoverInput,
    /// Partners per handover condition and bottles of the pouring trials.
    pub trials: usize,
}

impl Default for DemoOptions {
    fn default() -> Self {
        DemoOptions {
            handover_input: HandoverInput::Position,
            trials: 20,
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
    create_dir(out)?;
    let progress = Progress(Instant::now());
    progress.line(&format!(
        "adhsmm demo: the experiments of Rozo et al. 2016 on the simulated WAM (files in {})",
        out.display()
    ));
    let (pour, pour_reps) = pouring::run()?;
    progress.line(&format!(
        "== Pouring (4.1): 6 demonstrations, model ({}), reproductions: {}",
        pour.fitted,
        pour_reps
            .iter()
            .map(|r| format!("fill {:.2} -> {} steps", r.fill, r.states.len()))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    let exp = handover::learn()?;
    progress.line(&format!(
        "== Handover (4.2): 12 demonstrations, models fitted: paper's (3-D hand, K^D = 2), distance-speed (K^D = 1), plain HSMM; paper's: {}",
        exp.position.fitted
    ));
    let shows = report::handover_showcase(&exp, opts.handover_input)?;
    for (name, o) in &shows {
        progress.line(&format!(
            "   {name}: object {}, closest approach {:.3} m, end {:.2} s, states {}",
            o.grasp
                .map_or("NOT taken".to_string(), |g| format!("taken at {g:.2} s")),
            o.closest,
            o.end_time,
            o.runs()
        ));
    }
    let pour_trials = trials::pouring(&pour, opts.trials)?;
    progress.line(&format!(
        "pouring trials: {} bottles (fill 0.1-1.0), correlation fill/duration {:.3}, least poured {:.3}",
        pour_trials.runs.len(),
        pour_trials.correlation(),
        pour_trials.min_poured()
    ));
    let hand_trials = trials::handover(&exp, opts.trials)?;
    progress.line(&format!(
        "handover trials: {} conditions x {} models x {} partners",
        handover::CONDITIONS.len(),
        trials::ABLATION.len(),
        opts.trials
    ));
    let claims = report::claims(&pour, &pour_reps, &exp, &shows, &pour_trials, &hand_trials)?;
    // Every file, from the results above.
    pouring::write(&out.join("pouring"), &pour, &pour_reps)?;
    handover::write(&out.join("handover"), &exp, &shows)?;
    let figures = figs::all(out, &pour, &pour_reps, &exp, &shows, &hand_trials)?;
    progress.line(&format!("figures: {} PNG files", figures.len()));
    let table = report::write(out, opts, &claims, &figures, &pour_trials, &hand_trials)?;
    progress.line("report: report.md, report.json");
    Ok(table)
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
