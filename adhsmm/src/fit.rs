//! `adhsmm fit`: learn a model file from demonstrations (conventions section 8).

use crate::Error;
use csv_table::Table;
use duration::DurationKind;
use gauss::Gaussian;
use hsmm::learn::StatesSelection;
use hsmm::learn::TrainingReport;
use hsmm::{fit, FitEmission, FitOptions, Fitted, Recording, Topology, TpGaussian};
use model_file::{AnyFile, ModelFile};
use std::path::PathBuf;
use std::str::FromStr;

/// `--states`: a number K, or `auto[:MIN-MAX]` (default range 2-12).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum States {
    /// K states.
    Fixed(usize),
    /// The K in `min..=max` of the lowest BIC.
    Auto { min: usize, max: usize },
}

/// The range `auto` tries without one.
const AUTO_RANGE: (usize, usize) = (2, 12);

impl FromStr for States {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("{s:?} is not a number of states or auto[:MIN-MAX]");
        let Some(rest) = s.strip_prefix("auto") else {
            return s.parse().map(States::Fixed).map_err(|_| bad());
        };
        let (min, max) = match rest.strip_prefix(':') {
            None if rest.is_empty() => AUTO_RANGE,
            None => return Err(bad()),
            Some(range) => {
                let (a, b) = range.split_once('-').ok_or_else(bad)?;
                (a.parse().map_err(|_| bad())?, b.parse().map_err(|_| bad())?)
            }
        };
        if min == 0 || min > max {
            return Err(format!("{s:?}: the range must be 1 <= MIN <= MAX"));
        }
        Ok(States::Auto { min, max })
    }
}

/// What `adhsmm fit` was asked.
#[derive(Debug)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct FitArgs {
    /// Number of states K, or `auto[:MIN-MAX]`: the K of the lowest BIC
    /// (`-2 ln L + p ln N`, L the HSMM likelihood, p the free parameters, N
    /// the observations) among MIN..=MAX (default 2-12).
    #[cfg_attr(feature = "clap", arg(long))]
    pub states: States,
    /// Derivative blocks per observation: 1 (x), 2 (x, dx) or 3 (x, dx, ddx).
    #[cfg_attr(feature = "clap", arg(long = "nb-deriv"))]
    pub nb_deriv: usize,
    /// Time step of the demonstrations (s).
    #[cfg_attr(feature = "clap", arg(long, allow_hyphen_values = true))]
    pub dt: f64,
    /// Components K^D of each state's duration GMM over [u, log d].
    #[cfg_attr(
        feature = "clap",
        arg(long = "duration-components", default_value_t = 1)
    )]
    pub duration_components: usize,
    /// Columns of the demonstrations that are the input u (comma separated names).
    #[cfg_attr(feature = "clap", arg(long = "input-cols", value_delimiter = ','))]
    pub input_cols: Vec<String>,
    /// Columns that drive the transitions (comma separated names; beyond
    /// the paper): each state's successor is a softmax of them. They may
    /// differ from --input-cols.
    #[cfg_attr(
        feature = "clap",
        arg(long = "transition-input", value_delimiter = ',')
    )]
    pub transition_input: Vec<String>,
    /// Topology of the transition matrix.
    #[cfg_attr(feature = "clap", arg(long, default_value = "left-right"))]
    pub topology: Topology,
    /// Seed of the initialisation.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 0))]
    pub seed: u64,
    /// The largest variance of ln d a state's durations may take (default
    /// min(0.05, 2 K v), v the variance of the demonstrations' log-lengths;
    /// never below the floor 0.005). A larger cap lets durations spread,
    /// and reproductions without observations run longer.
    #[cfg_attr(
        feature = "clap",
        arg(long = "duration-var-max", allow_hyphen_values = true)
    )]
    pub duration_var_max: Option<f64>,
    /// Task frames P (beyond the paper): each demonstration's columns
    /// f{j}_b{k} and f{j}_a{r}{c}, j < P, give frame j's origin b_j and
    /// matrix A_j at every step; they are neither positions nor inputs, and
    /// every state learns one Gaussian per frame. 0: no frames.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 0))]
    pub frames: usize,
    /// Where to write the model file.
    #[cfg_attr(feature = "clap", arg(long))]
    pub out: PathBuf,
    /// The demonstrations.
    #[cfg_attr(feature = "clap", arg(required = true))]
    pub demos: Vec<PathBuf>,
}

/// A fitted model of either kind: Gaussian emissions, or task-parameterised
/// ones (`--frames P`).
#[derive(Debug, Clone)]
pub enum AnyFitted {
    /// Gaussian emissions.
    Plain(Fitted<Gaussian, DurationKind>),
    /// One Gaussian per task frame in each state.
    Tp(Fitted<TpGaussian, DurationKind>),
}

impl AnyFitted {
    /// The model file of the fit, its `training` recording the report.
    pub fn file(&self) -> AnyFile {
        match self {
            AnyFitted::Plain(f) => ModelFile::from_fitted(f).into(),
            AnyFitted::Tp(f) => ModelFile::from_fitted(f).into(),
        }
    }

    /// How the training went.
    pub fn report(&self) -> &TrainingReport {
        match self {
            AnyFitted::Plain(f) => &f.report,
            AnyFitted::Tp(f) => &f.report,
        }
    }
}

impl std::fmt::Display for AnyFitted {
    /// The short training summary `adhsmm fit` prints to stderr.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AnyFitted::Plain(fitted) => fitted.fmt(f),
            AnyFitted::Tp(fitted) => fitted.fmt(f),
        }
    }
}

/// Reads the demonstrations and fits the model; with `--states auto`, every
/// K of the range, the table of candidates to stderr, and the choice in the
/// model file's `training.states_selection`.
pub fn run(args: &FitArgs) -> Result<AnyFitted, Error> {
    if args.demos.is_empty() {
        return Err(Error::input("no demonstration file given"));
    }
    let out = std::fs::canonicalize(&args.out).ok();
    if let Some(p) = args
        .demos
        .iter()
        .find(|p| out.is_some() && std::fs::canonicalize(p).ok() == out)
    {
        return Err(Error::input(if *p == args.out {
            format!(
                "--out {} is one of the demonstrations",
                csv_table::path_name(p)
            )
        } else {
            format!(
                "--out {} is the demonstration {} (the same file)",
                csv_table::path_name(&args.out),
                csv_table::path_name(p)
            )
        }));
    }
    let tables = args
        .demos
        .iter()
        .map(|p| Ok((csv_table::path_name(p), crate::budget::read_table(p)?)))
        .collect::<Result<Vec<_>, Error>>()?;
    from_tables(args, &tables)
}

/// What a fit says as it goes: the choice of K, a range it skipped or
/// whose edge it chose, an EM stopped at the work budget.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Note {
    /// How much it matters.
    pub kind: NoteKind,
    /// One line.
    pub text: String,
}

/// The kind of a [`Note`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoteKind {
    /// What the fit does.
    Info,
    /// What the user may want to change (a choice at the edge of its
    /// range, an EM stopped before it converged).
    Warning,
    /// A line of the candidates' table of `--states auto`
    /// (`K,log_likelihood,parameters,bic`, header first).
    Table,
}

/// A note as `adhsmm fit` prints it on stderr: the table's lines bare,
/// the others after `adhsmm fit: `.
pub fn print_note(note: Note) {
    match note.kind {
        NoteKind::Table => crate::note!("{}", note.text),
        NoteKind::Info => crate::note!("adhsmm fit: {}", note.text),
        NoteKind::Warning => crate::note!("adhsmm fit: warning: {}", note.text),
    }
}

/// [`from_tables_noting`], the notes printed on stderr ([`print_note`]).
pub fn from_tables(args: &FitArgs, tables: &[(String, Table)]) -> Result<AnyFitted, Error> {
    from_tables_noting(args, tables, &mut print_note)
}

/// Fits the model to demonstrations already parsed, each named for its
/// errors (`args.demos` and `args.out` are not read), handing what it says
/// to `notes` as it goes; with `args.frames > 0`, a task-parameterised
/// model on the frames of the demonstrations' columns.
pub fn from_tables_noting(
    args: &FitArgs,
    tables: &[(String, Table)],
    notes: &mut dyn FnMut(Note),
) -> Result<AnyFitted, Error> {
    match args.frames {
        0 => fit_tables(args, tables, notes).map(AnyFitted::Plain),
        _ => fit_tables(args, tables, notes).map(AnyFitted::Tp),
    }
}

/// [`from_tables_noting`] for emissions of the type `E`.
fn fit_tables<E: FitEmission + Clone>(
    args: &FitArgs,
    tables: &[(String, Table)],
    notes: &mut dyn FnMut(Note),
) -> Result<Fitted<E, DurationKind>, Error> {
    let mut say = |kind, text: String| notes(Note { kind, text });
    check_args(args)?;
    let (min, max) = match args.states {
        States::Fixed(k) => (k, k),
        States::Auto { min, max } => (min, max),
    };
    let budget = crate::budget::fit_work();
    let (options, columns) = options_and_columns(args, min, budget)?;
    // The frames of every row, checked before they are read (D: the
    // columns f0_b{k}).
    let frame_bytes = |t: &Table| {
        let d = t.header.iter().filter(|h| h.starts_with("f0_b")).count();
        crate::frames::memory(t.rows.len(), args.frames, d)
    };
    let frames_held: u64 = tables.iter().map(|(_, t)| frame_bytes(t)).sum();
    let rows: usize = tables.iter().map(|(_, t)| t.rows.len()).sum();
    crate::budget::check(&format!("reading the frames of {rows} rows"), frames_held)?;
    let demos = recordings_with_frames(tables, &columns, args.frames)?;
    let mut lengths = Vec::with_capacity(tables.len());
    for ((name, _), rec) in tables.iter().zip(&demos) {
        // A derivative too large to learn from, named in its file.
        lengths.push(
            rec.checked_observations(options.nb_deriv(), args.dt)
                .map_err(|e| Error::input(format!("{name}: {e}")))?
                .len(),
        );
    }
    let Some(demo) = demos.first() else {
        return Err(Error::input("no demonstration given"));
    };
    let observations: usize = lengths.iter().sum();
    // The observation of one frame, and the stacked one of all of them.
    let local_dim = demo.position_dim() * options.nb_deriv().get();
    let emission_dim = local_dim * args.frames.max(1);
    let per_state = parameters_per_state(local_dim, args.input_cols.len(), args);
    // More free parameters than observations leave BIC (and the fit)
    // without meaning: the range stops there, so a huge MAX is not a
    // million refusals.
    let tried = match args.states {
        States::Fixed(_) => max,
        States::Auto { .. } => max.min((observations.saturating_sub(1) / per_state).max(min)),
    };
    // The tables, and the frames of their rows.
    let held: u64 = tables
        .iter()
        .map(|(_, t)| csv_table::limits::table_bytes(t.rows.len() as u64, t.width()))
        .sum::<u64>()
        .saturating_add(frames_held);
    let largest = options.clone().with_states(tried)?;
    let bytes = held.saturating_add(hsmm::learn::fit_memory(&lengths, emission_dim, &largest));
    crate::budget::check(
        &format!("fitting K = {tried} states to {observations} observations"),
        bytes,
    )?;
    if let States::Fixed(_) = args.states {
        return bounded_fit(&demos, &options, budget, &mut say);
    }
    say(
        NoteKind::Info,
        "choosing K by BIC = -2 ln L + p ln N (HSMM likelihood)".into(),
    );
    if tried < max {
        say(
            NoteKind::Info,
            format!(
                "K = {}-{max} skipped: {per_state} parameters a state, more than the \
                 {observations} observations allow",
                tried + 1
            ),
        );
    }
    by_bic(
        &demos,
        &options,
        (min, tried),
        tried < max,
        budget,
        &mut say,
    )
}

/// The refusals of `fit`'s arguments that no demonstration is needed for:
/// several duration components without an input, a `dt` whose powers
/// overflow.
fn check_args(args: &FitArgs) -> Result<(), Error> {
    if args.input_cols.is_empty() && args.duration_components > 1 {
        return Err(Error::input(format!(
            "--duration-components {} needs --input-cols: without an input the durations are \
             lognormal, one component each",
            args.duration_components
        )));
    }
    // The covariance of the k-th difference scales as dt^-2k (eq. 10-11).
    let k = args.nb_deriv.saturating_sub(1).min(2) as i32;
    let dt2k = args.dt.powi(2 * k);
    if args.dt > 0.0
        && args.dt.is_finite()
        && k > 0
        && !(dt2k.is_normal() && dt2k.recip().is_normal())
    {
        return Err(Error::input(format!(
            "--dt {:e} with --nb-deriv {} puts dt^{} = {dt2k:e} out of range: the derivatives' \
             covariances would overflow or underflow",
            args.dt,
            args.nb_deriv,
            2 * k
        )));
    }
    if args.dt > 0.0 && !(1.0 / (args.dt * args.dt)).is_finite() {
        return Err(Error::input(format!(
            "--dt {:e} is too small: 1/dt^2 overflows (the derivatives of eq. 10-11)",
            args.dt
        )));
    }
    Ok(())
}

/// The fit options of `args` at `min` states under the work `budget`, and
/// the model's input columns: `--input-cols`, then the transition columns
/// not among them (conventions section 9).
fn options_and_columns(
    args: &FitArgs,
    min: usize,
    budget: u64,
) -> Result<(FitOptions, Vec<String>), Error> {
    let mut options = FitOptions::new(min, args.nb_deriv, args.dt)?
        .with_duration_components(args.duration_components)?
        .with_topology(args.topology)
        .with_seed(args.seed)
        .with_max_terms(budget);
    if let Some(v) = args.duration_var_max {
        options = options.with_duration_var_max(v)?;
    }
    let mut columns = args.input_cols.clone();
    for (n, c) in args.transition_input.iter().enumerate() {
        if args.transition_input[..n].contains(c) {
            return Err(Error::input(format!(
                "--transition-input names the column {c} twice"
            )));
        }
        if !columns.contains(c) {
            columns.push(c.clone());
        }
    }
    if !args.transition_input.is_empty() {
        let read = args
            .transition_input
            .iter()
            .map(|c| columns.iter().position(|x| x == c).unwrap_or(0))
            .collect();
        options = options.with_transition_inputs(read, args.input_cols.len())?;
    }
    Ok((options, columns))
}

/// Fits every K of `range` (`capped`: the range was cut short where the
/// parameters outnumber the observations) within `budget` in all, and
/// keeps the lowest BIC, with the table of candidates in its report.
fn by_bic<E: FitEmission + Clone>(
    demos: &[Recording],
    options: &FitOptions,
    (min, max): (usize, usize),
    capped: bool,
    budget: u64,
    say: &mut impl FnMut(NoteKind, String),
) -> Result<Fitted<E, DurationKind>, Error> {
    say(NoteKind::Table, "K,log_likelihood,parameters,bic".into());
    let mut best: Option<Fitted<E, DurationKind>> = None;
    let mut candidates = Vec::new();
    let mut used = 0u64;
    for k in min..=max {
        let options = options
            .clone()
            .with_states(k)?
            .with_max_terms(budget - used);
        match bounded_fit(demos, &options, budget, say) {
            Ok(f) => {
                used += f.report.duration_terms;
                let (ll, p, bic) = (f.report.log_likelihood, f.report.parameters, f.bic());
                say(NoteKind::Table, format!("{k},{ll},{p},{bic}"));
                candidates.push((k, Ok((ll, p, bic))));
                if best.as_ref().is_none_or(|b| bic < b.bic()) {
                    best = Some(f);
                }
            }
            Err(e) => {
                say(NoteKind::Table, format!("{k},,,failed: {e}"));
                candidates.push((k, Err(e.to_string())));
            }
        }
    }
    let mut best =
        best.ok_or_else(|| Error::input(format!("no K in {min}-{max} could be fitted")))?;
    let chosen = best.report.states;
    say(NoteKind::Info, format!("chose K = {chosen} (lowest BIC)"));
    if let Some(edge) = range_edge(chosen, (min, max), capped) {
        say(NoteKind::Warning, edge);
    }
    best.report.states_selection = Some(StatesSelection {
        criterion: "BIC = -2 ln L + p ln N, L the HSMM likelihood of the demonstrations, p the free parameters, N the observations",
        candidates,
        chosen,
    });
    Ok(best)
}

/// The demonstrations of `fit` (and `score`, `decode`) from their tables,
/// each named by its file: the columns named in `input_cols` are the input
/// u, all others positions (conventions section 8); every table names the
/// same columns in the same order.
///
/// # Errors
/// An input column given twice or missing, tables with different columns,
/// the errors of [`Recording::new`], each naming its file.
pub fn recordings<S: AsRef<str>>(
    tables: &[(String, Table)],
    input_cols: &[S],
) -> Result<Vec<Recording>, Error> {
    recordings_with_frames(tables, input_cols, 0)
}

/// [`recordings`] with `frames` task frames in each table's columns
/// `f{j}_b{k}` and `f{j}_a{r}{c}` (neither positions nor inputs;
/// [`Recording::from_table_with_frames`]); `frames = 0` is [`recordings`].
///
/// # Errors
/// Those of [`recordings`]; a frame column missing, a value not finite, a
/// singular `A`, each naming its file, row and column.
pub fn recordings_with_frames<S: AsRef<str>>(
    tables: &[(String, Table)],
    input_cols: &[S],
    frames: usize,
) -> Result<Vec<Recording>, Error> {
    let cols: Vec<&str> = input_cols.iter().map(AsRef::as_ref).collect();
    if let Some((i, c)) = cols
        .iter()
        .enumerate()
        .find(|(i, c)| cols[..*i].contains(c))
    {
        return Err(Error::input(format!(
            "--input-cols: {c:?} given twice (entries {} and {})",
            cols.iter().position(|x| x == c).unwrap_or(0) + 1,
            i + 1
        )));
    }
    let mut first: Option<(&str, &[String])> = None;
    tables
        .iter()
        .map(|(name, table)| {
            match first {
                None => first = Some((name, &table.header)),
                Some((q, header)) if header != table.header.as_slice() => {
                    return Err(Error::input(format!(
                        "{name}: columns {} differ from those of {q} ({}): every demonstration \
                         names the same columns in the same order",
                        table.header.join(","),
                        header.join(",")
                    )))
                }
                Some(_) => {}
            }
            Recording::from_table_with_frames(table, &cols, frames)
                .map_err(|e| Error::input(format!("{name}: {e}")))
        })
        .collect()
}

/// Free parameters a state adds (as BIC counts them): its emission's mean
/// and covariance (one of `e` values per task frame), its duration model,
/// its transition.
fn parameters_per_state(e: usize, m: usize, args: &FitArgs) -> usize {
    let duration = if m == 0 {
        2
    } else {
        let c = args.duration_components.max(1);
        c * ((m + 1) + (m + 1) * (m + 2) / 2) + c - 1
    };
    args.frames.max(1) * (e + e * (e + 1) / 2) + duration + 1 + args.transition_input.len()
}

/// What to say when BIC chose an edge of the range `min..=max` of
/// `--states auto` (`capped`: the range was cut short by the parameters
/// the observations allow, so its top could not be passed anyway).
fn range_edge(chosen: usize, (min, max): (usize, usize), capped: bool) -> Option<String> {
    if min == max {
        return None;
    }
    if chosen == max && !capped {
        Some(format!(
            "K = {chosen} is the top of the range {min}-{max}: BIC may fall further with more \
             states; widen the range (--states auto:{min}-{}, states=\"auto:{min}-{}\" in Python)",
            2 * max,
            2 * max
        ))
    } else if chosen == min && min > 1 {
        Some(format!(
            "K = {chosen} is the bottom of the range {min}-{max}: BIC may be lower with fewer \
             states; widen the range (--states auto:1-{max})"
        ))
    } else {
        None
    }
}

/// [`fit_recordings`] within the work of `options` (a part of the fit
/// command's `budget`): said to `say` where it stopped the EM, and an
/// error that says how to change it where not even one E-step fits.
fn bounded_fit<E: FitEmission + Clone>(
    demos: &[Recording],
    options: &FitOptions,
    budget: u64,
    say: &mut dyn FnMut(NoteKind, String),
) -> Result<Fitted<E, DurationKind>, Error> {
    let var = crate::budget::FIT_WORK_VAR;
    let fitted = fit_emissions(demos, options).map_err(|e| match e {
        Error::Hsmm(e @ hsmm::HsmmError::FitWorkBudget { .. }) => Error::input(format!(
            "{e}; raise {var} (millions, now {}) or shorten the demos (work ~T^2)",
            budget / 1_000_000
        )),
        e => e,
    })?;
    if fitted.report.stopped_on_work_bound {
        say(
            NoteKind::Warning,
            format!(
                "K = {}: the semi-Markov EM stopped at the work budget of {} million duration \
                 terms ({var}), before it converged",
                options.states(),
                budget / 1_000_000
            ),
        );
    }
    Ok(fitted)
}

/// The ADHSMM fitted to `demos` ([`hsmm::fit`]), each duration recording
/// the range of its training visits ([`hsmm::with_learned_ranges`]).
pub fn fit_recordings(
    demos: &[Recording],
    options: &FitOptions,
) -> Result<Fitted<Gaussian, DurationKind>, Error> {
    fit_emissions(demos, options)
}

/// [`fit_recordings`] for emissions of the type `E`.
fn fit_emissions<E: FitEmission + Clone>(
    demos: &[Recording],
    options: &FitOptions,
) -> Result<Fitted<E, DurationKind>, Error> {
    let fitted = fit::<E, DurationKind>(demos, options)?;
    Ok(hsmm::with_learned_ranges(fitted, demos)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_choice_at_an_edge_of_the_range_is_said() {
        let top = range_edge(12, (2, 12), false).unwrap();
        assert!(
            top.starts_with("K = 12 is the top of the range 2-12"),
            "{top}"
        );
        assert!(top.contains("--states auto:2-24"), "{top}");
        let bottom = range_edge(2, (2, 12), false).unwrap();
        assert!(bottom.contains("--states auto:1-12"), "{bottom}");
        // Inside the range, a range of one, a top the observations cap, K = 1.
        assert_eq!(range_edge(5, (2, 12), false), None);
        assert_eq!(range_edge(4, (4, 4), false), None);
        assert_eq!(range_edge(9, (2, 9), true), None);
        assert_eq!(range_edge(1, (1, 6), false), None);
    }
}
