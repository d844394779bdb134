//! `adhsmm score` and `adhsmm decode`: demonstrations the model has not
//! seen, read as `fit` reads them (positions and named input columns, the
//! derivatives by forward differences), scored by the normaliser of the
//! forward variable (eq. 3) and decoded by the explicit-duration Viterbi
//! and forward-backward ([`mod@hsmm::score`]).

use crate::output::{Cell, Csv};
use crate::Error;
use csv_table::Table;
use duration::DurationKind;
use gauss::Gaussian;
use hsmm::score::{recording_rows, RecordingRows};
use hsmm::{Decoding, Ending, FitEmission, HsmmError, Inputs, Model, Recording, Score, TpGaussian};
use std::path::Path;

/// An emission whose model scores and decodes demonstrations: how many
/// task frames each row of a demonstration carries for it, and its
/// observations.
pub trait DemoEmission: FitEmission + Clone {
    /// Task frames of a demonstration's rows (0: none): read from its
    /// columns `f{j}_b{k}` and `f{j}_a{r}{c}`.
    fn demo_frames(model: &Model<Self, DurationKind>) -> usize;

    /// The observations and inputs of `recording` (the table `table`, its
    /// input columns `input_cols`), of the dimensions of `model`.
    ///
    /// # Errors
    /// [`HsmmError::Data`]: fewer rows than `nb_deriv`, a derivative too
    /// large to score.
    fn rows(
        model: &Model<Self, DurationKind>,
        recording: &Recording,
        table: &Table,
        input_cols: &[String],
    ) -> Result<RecordingRows, HsmmError>;
}

impl DemoEmission for Gaussian {
    fn demo_frames(_: &Model<Self, DurationKind>) -> usize {
        0
    }

    /// [`recording_rows`].
    fn rows(
        model: &Model<Self, DurationKind>,
        recording: &Recording,
        _: &Table,
        _: &[String],
    ) -> Result<RecordingRows, HsmmError> {
        recording_rows(model, recording)
    }
}

impl DemoEmission for TpGaussian {
    fn demo_frames(model: &Model<Self, DurationKind>) -> usize {
        model.num_frames()
    }

    /// The observations seen from each row's frames, stacked; the inputs
    /// from the named columns of `table`.
    fn rows(
        model: &Model<Self, DurationKind>,
        recording: &Recording,
        table: &Table,
        input_cols: &[String],
    ) -> Result<RecordingRows, HsmmError> {
        let nb = model.nb_deriv();
        if recording.len() < nb.get() {
            return Err(HsmmError::Data(format!(
                "{} rows, fewer than nb_deriv = {nb}",
                recording.len()
            )));
        }
        let observations = recording.checked_observations(nb, model.dt())?;
        let columns: Vec<usize> = (input_cols.iter())
            .filter_map(|c| table.column_index(c))
            .collect();
        let inputs = (table.rows[..observations.len()].iter())
            .map(|r| columns.iter().map(|&j| r[j]).collect())
            .collect();
        Ok(RecordingRows {
            observations,
            inputs,
        })
    }
}

/// The demonstrations of `tables` (each named by its file) as `model`
/// reads them, checked against the memory budget: their rows and, per
/// step, `per_step` bytes more, and `fixed` bytes.
fn read<E: DemoEmission>(
    model: &Model<E, DurationKind>,
    tables: &[(String, Table)],
    input_cols: &[String],
    (per_step, fixed): (u64, u64),
    what: &str,
) -> Result<Vec<RecordingRows>, Error> {
    let frames = E::demo_frames(model);
    let recordings = crate::fit::recordings_with_frames(tables, input_cols, frames)?;
    let (d, m) = (model.position_dim() / frames.max(1), model.input_dim());
    let steps: u64 = tables.iter().map(|(_, t)| t.rows.len() as u64).sum();
    let held: u64 = (tables.iter())
        .map(|(_, t)| csv_table::limits::table_bytes(t.rows.len() as u64, t.width()))
        .sum();
    let e = model.emission_dim() as u64;
    let rows = csv_table::limits::table_bytes(steps, (e as usize) + m);
    crate::budget::check(
        &format!("{what} of {steps} rows"),
        held.saturating_add(rows)
            .saturating_add(steps.saturating_mul(per_step))
            .saturating_add(fixed),
    )?;
    tables
        .iter()
        .zip(&recordings)
        .map(|((name, table), rec)| {
            if rec.input_dim() != m {
                return Err(Error::input(format!(
                    "{name}: {} input columns named, the model's durations take an input of {m} \
                     (name them with --input-cols)",
                    rec.input_dim()
                )));
            }
            if rec.position_dim() != d {
                // Frame columns read as positions: the model has no frames.
                let hint = match (frames, table.column_index("f0_b0")) {
                    (0, Some(_)) => {
                        " (its columns f{j}_b{k}, f{j}_a{r}{c} are task frames, but \
                                     the model is not task-parameterised)"
                    }
                    _ => "",
                };
                return Err(Error::input(format!(
                    "{name}: {} position columns, the model has D = {d}{hint}",
                    rec.position_dim()
                )));
            }
            E::rows(model, rec, table, input_cols).map_err(|e| Error::input(format!("{name}: {e}")))
        })
        .collect()
}

/// [`Ending::Prefix`] where `prefix`, else [`Ending::Complete`].
pub fn ending(prefix: bool) -> Ending {
    if prefix {
        Ending::Prefix
    } else {
        Ending::Complete
    }
}

/// The score of every demonstration and of them all.
#[derive(Debug, Clone, PartialEq)]
pub struct Scores {
    /// One per demonstration, in their order.
    pub each: Vec<Score>,
    /// The sum of their log-likelihoods (`-inf` if one is).
    pub log_likelihood: f64,
    /// The observations scored, `N` of the criteria.
    pub observations: usize,
    /// The model's free parameters, `p` of the criteria (as `fit` counts them).
    pub parameters: usize,
}

impl Scores {
    /// The Bayesian information criterion `-2 ln L + p ln N` (lower is better).
    pub fn bic(&self) -> f64 {
        -2.0 * self.log_likelihood + self.parameters as f64 * (self.observations as f64).ln()
    }

    /// The Akaike information criterion `-2 ln L + 2 p` (lower is better).
    pub fn aic(&self) -> f64 {
        -2.0 * self.log_likelihood + 2.0 * self.parameters as f64
    }
}

impl std::fmt::Display for Scores {
    /// The summary `adhsmm score` prints to stderr.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let n = self.each.len();
        write!(
            f,
            "{n} {}, {} observations: log-likelihood {}, {} parameters, BIC {}, AIC {}",
            plural(n, "demonstration", "demonstrations"),
            self.observations,
            self.log_likelihood,
            self.parameters,
            self.bic(),
            self.aic()
        )?;
        let vanished = self.each.iter().filter(|s| s.vanished_at.is_some()).count();
        if vanished > 0 {
            write!(
                f,
                " ({vanished} {} vanished: scored up to there)",
                plural(vanished, "demonstration", "demonstrations")
            )?;
        }
        Ok(())
    }
}

/// `one` for 1, `many` otherwise.
pub fn plural<'a>(n: usize, one: &'a str, many: &'a str) -> &'a str {
    if n == 1 {
        one
    } else {
        many
    }
}

/// The score of every demonstration of `tables` ([`hsmm::score()`], within
/// the work budget of [`crate::budget::work`] for them all).
pub fn score_tables<E: DemoEmission>(
    model: &Model<E, DurationKind>,
    tables: &[(String, Table)],
    input_cols: &[String],
    ending: Ending,
) -> Result<Scores, Error> {
    let per_step = 8 * model.emission_dim() as u64;
    let demos = read(model, tables, input_cols, (per_step, 0), "scoring")?;
    let mut budget = crate::budget::work();
    let mut each = Vec::with_capacity(demos.len());
    for ((name, _), demo) in tables.iter().zip(&demos) {
        let u = Inputs::Rows(&demo.inputs);
        let s = hsmm::score(model.hsmm(), &demo.observations, u, ending, budget)
            .map_err(|e| run_error(name, e))?;
        // The budget is the command's: what one demonstration summed, the
        // next may not.
        budget = budget.saturating_sub(s.duration_terms);
        each.push(s);
    }
    Ok(Scores {
        log_likelihood: each.iter().map(|s| s.log_likelihood).sum(),
        observations: demos.iter().map(|d| d.observations.len()).sum(),
        parameters: hsmm::learn::parameter_count(model.hsmm()),
        each,
    })
}

/// An error of a run on the demonstration `name`, naming it; past the
/// work budget, saying how to change it.
fn run_error(name: &str, e: HsmmError) -> Error {
    match e {
        e @ HsmmError::WorkBudget { .. } => Error::input(format!(
            "{name}: {e}; shorten the demonstration or raise {} (millions)",
            crate::budget::WORK_VAR
        )),
        e => Error::input(format!("{name}: {e}")),
    }
}

/// `adhsmm score`: one row per demonstration, `demo,steps,scored_steps,
/// log_likelihood,prefix_log_likelihood` (`demo` its 0-based place among
/// the files, `scored_steps < steps` where the forward variable vanished);
/// the summary with BIC and AIC is returned for stderr.
pub fn run_files<E: DemoEmission>(
    model: &Model<E, DurationKind>,
    demos: &[impl AsRef<Path>],
    input_cols: &[String],
    ending: Ending,
    out: &mut Csv,
) -> Result<Scores, Error> {
    let tables = read_files(demos)?;
    let scores = score_tables(model, &tables, input_cols, ending)?;
    out.header(
        [
            "demo",
            "steps",
            "scored_steps",
            "log_likelihood",
            "prefix_log_likelihood",
        ]
        .map(String::from),
    )?;
    for (n, s) in scores.each.iter().enumerate() {
        out.row_mixed(&[
            Cell::Int(n as u64),
            Cell::Int(s.steps as u64),
            Cell::Int(s.vanished_at.unwrap_or(s.steps) as u64),
            Cell::Num(s.log_likelihood),
            Cell::Num(s.prefix_log_likelihood),
        ])?;
    }
    Ok(scores)
}

fn read_files(demos: &[impl AsRef<Path>]) -> Result<Vec<(String, Table)>, Error> {
    if demos.is_empty() {
        return Err(Error::input("no demonstration file given"));
    }
    demos
        .iter()
        .map(|p| {
            let p = p.as_ref();
            Ok((csv_table::path_name(p), crate::budget::read_table(p)?))
        })
        .collect()
}

/// The decoding of the demonstration `table` named `name`
/// ([`hsmm::decode`], within the memory and work budgets).
pub fn decode_table<E: DemoEmission>(
    model: &Model<E, DurationKind>,
    name: &str,
    table: Table,
    input_cols: &[String],
    ending: Ending,
) -> Result<Decoding, Error> {
    let k = model.num_states() as u64;
    let cell = std::mem::size_of::<duration::LogDuration>() as u64;
    let fixed = hsmm::score::decode_memory(0, k, cell);
    let per_step = hsmm::score::decode_memory(1, k, cell) - fixed;
    let tables = [(name.to_string(), table)];
    let demo = read(model, &tables, input_cols, (per_step, fixed), "decoding")?.remove(0);
    let u = Inputs::Rows(&demo.inputs);
    hsmm::decode(
        model.hsmm(),
        &demo.observations,
        u,
        ending,
        crate::budget::work(),
    )
    .map_err(|e| match e {
        HsmmError::Infeasible(m) => Error::input(format!(
            "{name}: {m} (decode them as a prefix: --prefix, or prefix=True in Python)"
        )),
        e => run_error(name, e),
    })
}

/// `adhsmm decode`: one row per decoded step, `t,state,segment,p0..p{K-1}`
/// (the Viterbi state, the index of its segment, the posteriors); the
/// decoding is returned for the summary on stderr.
pub fn run_file<E: DemoEmission>(
    model: &Model<E, DurationKind>,
    demo: &Path,
    input_cols: &[String],
    ending: Ending,
    out: &mut Csv,
) -> Result<Decoding, Error> {
    let (name, table) = read_files(&[demo])?.remove(0);
    let d = decode_table(model, &name, table, input_cols, ending)?;
    let k = model.num_states();
    let fixed = ["t", "state", "segment"].map(String::from);
    out.header(fixed.into_iter().chain((0..k).map(|i| format!("p{i}"))))?;
    let mut cells = Vec::with_capacity(3 + k);
    for (n, seg) in d.segments.iter().enumerate() {
        for t in seg.start..seg.start + seg.duration {
            cells.clear();
            cells.extend([t, seg.state, n].map(|v| Cell::Int(v as u64)));
            cells.extend(d.posteriors.row(t).iter().map(|&p| Cell::Num(p)));
            out.row_mixed(&cells)?;
        }
    }
    Ok(d)
}

/// The summary `adhsmm decode` prints to stderr.
pub fn summary(d: &Decoding) -> String {
    let (t, n) = (d.states.len(), d.segments.len());
    let mut text = format!(
        "{t} {} in {n} {}: ln P(path, data) {}, log-likelihood {}",
        plural(t, "step", "steps"),
        plural(n, "segment", "segments"),
        d.log_probability,
        d.log_likelihood
    );
    if let Some(v) = d.vanished_at {
        text.push_str(&format!(
            "; the forward variable vanished at step {v}: the steps before it are decoded as a \
             prefix"
        ));
    }
    text
}
