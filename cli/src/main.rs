//! `adhsmm`: the command line of the ADHSMM toolkit (conventions section 8).
//! Results go to standard output as CSV; errors to standard error as one
//! line, exit code 2.

use adhsmm::frames::{self, Frames};
use adhsmm::{durations, fit, forward, gains, reproduce, retrieve, score, Csv, Inputs};
use adhsmm_cli::{demo, CliError};
use clap::{Parser, Subcommand};
use duration::DurationKind;
use hsmm::{Emission, Model};
use model_file::AnyFile;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(
    name = "adhsmm",
    version,
    about = "Learn reactive and proactive robot controllers from demonstrations with the adaptive-duration HSMM"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Per step and state: mean and variance of log d given u_t, and dmax (eq. 5-9).
    Durations {
        /// Model file (adhsmm/1).
        #[arg(long)]
        model: PathBuf,
        /// Input file: input_dim columns, one row per step.
        #[arg(long)]
        input: PathBuf,
    },
    /// The rescaled forward variable h_t of every step (eq. 2-3).
    Forward {
        /// Model file (adhsmm/1).
        #[arg(long)]
        model: PathBuf,
        /// Observation file: E columns [x, dx, ddx], one row per step.
        #[arg(long)]
        obs: Option<PathBuf>,
        /// Input file: input_dim columns, one row per step or one constant row.
        #[arg(long)]
        input: Option<PathBuf>,
        /// Number of steps, when neither observations nor a several-row input set it.
        #[arg(long, allow_hyphen_values = true)]
        steps: Option<usize>,
        /// Task frames of a task-parameterised model (columns f{j}_b{k}, f{j}_a{r}{c}): one row, the frames of every step.
        #[arg(long)]
        frames: Option<PathBuf>,
    },
    /// Learn a model file from demonstrations (one CSV file each).
    Fit(fit::FitArgs),
    /// The log-likelihood of demonstrations under a model (the normaliser of eq. 3); BIC and AIC on stderr.
    Score {
        #[command(flatten)]
        read: Reading,
        /// Demonstration files, as fit reads them.
        #[arg(required = true)]
        demos: Vec<PathBuf>,
    },
    /// The most likely state sequence of a demonstration (explicit-duration Viterbi) and the posterior of every state.
    Decode {
        #[command(flatten)]
        read: Reading,
        /// Demonstration file, as fit reads it.
        demo: PathBuf,
    },
    /// The state sequence without observations, then its trajectory.
    Reproduce {
        /// Model file (adhsmm/1).
        #[arg(long)]
        model: PathBuf,
        /// Input file: input_dim columns, one row per step or one constant row.
        #[arg(long)]
        input: Option<PathBuf>,
        /// Number of steps (else the input's rows, else the task's natural end).
        #[arg(long, allow_hyphen_values = true)]
        steps: Option<usize>,
        /// Covariance scale sigma of eq. (20), > 0.
        #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
        scale: f64,
        /// Task frames of a task-parameterised model (columns f{j}_b{k}, f{j}_a{r}{c}): one row (fixed), or one per step (they set the length).
        #[arg(long)]
        frames: Option<PathBuf>,
        /// Start the trajectory at this position (D values, comma-separated; beyond the conventions: docs/cli.md).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        start: Option<Vec<f64>>,
        /// End the trajectory at this position (D values, comma-separated; beyond the conventions: docs/cli.md).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        end: Option<Vec<f64>>,
    },
    /// The most likely trajectory of a state sequence and its covariance (eq. 19-20).
    Retrieve {
        /// Model file (adhsmm/1).
        #[arg(long)]
        model: PathBuf,
        /// State file: one column of 0-based state indices, one row per step.
        #[arg(long)]
        states: PathBuf,
        /// Covariance scale sigma of eq. (20), > 0.
        #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
        scale: f64,
        /// Task frames of a task-parameterised model (columns f{j}_b{k}, f{j}_a{r}{c}): one row (fixed), or one per step.
        #[arg(long)]
        frames: Option<PathBuf>,
    },
    /// Infinite-horizon LQR gains K_t tracking the retrieved trajectory (eq. 21-22).
    Lqr {
        /// Model file (adhsmm/1).
        #[arg(long)]
        model: PathBuf,
        /// State file: one column of 0-based state indices, one row per step.
        #[arg(long)]
        states: PathBuf,
        /// Control weight: R = r I, r > 0.
        #[arg(long, allow_hyphen_values = true)]
        r: f64,
        /// Covariance scale sigma of eq. (20), > 0.
        #[arg(long, default_value_t = 1.0, allow_hyphen_values = true)]
        scale: f64,
        /// Task frames of a task-parameterised model (columns f{j}_b{k}, f{j}_a{r}{c}): one row (fixed), or one per step.
        #[arg(long)]
        frames: Option<PathBuf>,
    },
    /// The experiments of the paper on the simulated arm: pouring, handover (reactive and proactive), trials, figures and a report.
    Demo {
        /// Folder for the demonstrations, models, reproductions, figures and report.
        #[arg(long, default_value = "out/demo")]
        out: PathBuf,
        /// Input of the handover durations in the reproductions: the paper's 3-D hand position, or the hand's distance and speed.
        #[arg(long, value_enum, default_value = "position")]
        handover_input: demo::HandoverInput,
        /// Seeded partners per handover condition and draw, and bottles in the pouring trials.
        #[arg(long, default_value_t = 20)]
        trials: usize,
        /// Demonstration draws (seeds) per setting; the first gives the figures.
        #[arg(long, default_value_t = 5)]
        draws: usize,
    },
}

/// How `score` and `decode` read demonstrations under a model.
#[derive(clap::Args, Debug)]
struct Reading {
    /// Model file (adhsmm/1).
    #[arg(long)]
    model: PathBuf,
    /// The input columns, as fit was given them; all others are positions.
    #[arg(long = "input-cols", value_delimiter = ',')]
    input_cols: Vec<String>,
    /// The demonstrations may stop in any state (else they end in a final state, as whole tasks).
    #[arg(long)]
    prefix: bool,
}

/// Refuses a closed standard output (`>&-`), where a run would exit 0
/// having written nothing: the Rust runtime opens `/dev/null` for reading
/// and writing on a standard descriptor it finds closed, which a shell's
/// `> /dev/null` (write only) does not (Linux, through `/proc`).
fn check_stdout_open() -> Result<(), CliError> {
    let on_null = std::fs::read_link("/proc/self/fd/1")
        .is_ok_and(|target| target == std::path::Path::new("/dev/null"));
    let read_write = || {
        let info = std::fs::read_to_string("/proc/self/fdinfo/1").unwrap_or_default();
        info.lines()
            .find_map(|l| l.strip_prefix("flags:"))
            .and_then(|f| u32::from_str_radix(f.trim(), 8).ok())
            .is_some_and(|flags| flags & 0o3 == 0o2)
    };
    if on_null && read_write() {
        return Err(CliError::input(
            "standard output is closed: the output would be lost",
        ));
    }
    Ok(())
}

fn run(cli: Cli) -> Result<(), CliError> {
    adhsmm::budget::check_variables()?;
    if !matches!(cli.command, Command::Fit(_)) {
        check_stdout_open()?;
    }
    let stdout = std::io::stdout();
    let mut out = Csv::new(stdout.lock());
    // Said once on stderr, after a run that succeeded.
    let mut note = None;
    match cli.command {
        Command::Durations { model, input } => {
            note = match adhsmm::budget::load_any(&model)? {
                AnyFile::Plain(file) => durations_of(&file.model, &input, &mut out)?,
                AnyFile::Tp(file) => durations_of(&file.model, &input, &mut out)?,
            };
        }
        Command::Retrieve {
            model,
            states,
            scale,
            frames,
        } => {
            let (_, traj) =
                retrieve::from_files(&model, &states, frames.as_deref(), scale, "retrieve")?;
            retrieve::write(&traj, None, &mut out)?;
        }
        Command::Forward {
            model,
            obs,
            input,
            steps,
            frames,
        } => {
            let (obs, input) = (obs.as_deref(), input.as_deref());
            let clamp = forward_command(&model, obs, input, steps, frames, &mut out)?;
            note = clamp.map(|n| ("forward", n));
        }
        Command::Fit(args) => {
            let fitted = fit::run(&args)?;
            fitted.file().save(&args.out)?;
            adhsmm::note!("adhsmm fit: {fitted}");
        }
        Command::Score { read, demos } => {
            let ending = score::ending(read.prefix);
            let cols = &read.input_cols;
            let scores = match adhsmm::budget::load_any(&read.model)? {
                AnyFile::Plain(file) => {
                    score::run_files(&file.model, &demos, cols, ending, &mut out)?
                }
                AnyFile::Tp(file) => score::run_files(&file.model, &demos, cols, ending, &mut out)?,
            };
            out.finish()?;
            adhsmm::note!("adhsmm score: {scores}");
            return Ok(());
        }
        Command::Decode { read, demo } => {
            let ending = score::ending(read.prefix);
            let cols = &read.input_cols;
            let decoding = match adhsmm::budget::load_any(&read.model)? {
                AnyFile::Plain(file) => {
                    score::run_file(&file.model, &demo, cols, ending, &mut out)?
                }
                AnyFile::Tp(file) => score::run_file(&file.model, &demo, cols, ending, &mut out)?,
            };
            out.finish()?;
            adhsmm::note!("adhsmm decode: {}", score::summary(&decoding));
            return Ok(());
        }
        Command::Reproduce {
            model,
            input,
            steps,
            scale,
            frames,
            start,
            end,
        } => {
            let ends = adhsmm::retrieve::Ends { start, end };
            let clamp = reproduce_command(
                &model,
                input.as_deref(),
                steps,
                scale,
                frames,
                &ends,
                &mut out,
            )?;
            note = clamp.map(|n| ("reproduce", n));
        }
        Command::Demo {
            out: dir,
            handover_input,
            trials,
            draws,
        } => {
            let options = demo::DemoOptions {
                handover_input,
                trials,
                draws,
            };
            let report = demo::run(&dir, &options)?;
            out.text(&report)?;
        }
        Command::Lqr {
            model,
            states,
            r,
            scale,
            frames,
        } => {
            let (dt, traj) =
                retrieve::from_files(&model, &states, frames.as_deref(), scale, "lqr")?;
            let tracker = gains::tracker(&traj, dt, r, false)?;
            gains::write(&tracker, traj.position_dim(), &mut out)?;
        }
    }
    out.finish()?;
    if let Some((command, note)) = note {
        adhsmm::note!("adhsmm {command}: {}", adhsmm::printable(&note));
    }
    Ok(())
}

/// `adhsmm forward` of the model file `model`, with the frames of a
/// task-parameterised one: the clamping note, if any.
fn forward_command(
    model: &Path,
    obs: Option<&Path>,
    input: Option<&Path>,
    steps: Option<usize>,
    frames: Option<PathBuf>,
    out: &mut Csv,
) -> Result<Option<String>, CliError> {
    let name = csv_table::path_name(model);
    Ok(match (adhsmm::budget::load_any(model)?, frames) {
        (AnyFile::Plain(file), None) => forward_of(&file.model, obs, input, steps, out)?,
        (AnyFile::Plain(_), Some(_)) => return Err(frames::unexpected(&name).into()),
        // Without observations the emissions play no part.
        (AnyFile::Tp(file), None) if obs.is_none() => {
            forward_of(&file.model, obs, input, steps, out)?
        }
        (AnyFile::Tp(file), None) => {
            return Err(frames::needed(&name, file.model.num_frames(), "forward", false).into())
        }
        (AnyFile::Tp(file), Some(path)) => {
            let frames = Frames::read(&path, &file.model)?;
            let plain = frames.fixed_model(&file.model, "forward")?;
            forward_of(&plain, obs, input, steps, out)?
        }
    })
}

/// `adhsmm reproduce` of the model file `model`, with the frames of a
/// task-parameterised one: the clamping note, if any.
fn reproduce_command(
    model: &Path,
    input: Option<&Path>,
    steps: Option<usize>,
    scale: f64,
    frames: Option<PathBuf>,
    ends: &adhsmm::retrieve::Ends,
    out: &mut Csv,
) -> Result<Option<String>, CliError> {
    let name = csv_table::path_name(model);
    Ok(match (adhsmm::budget::load_any(model)?, frames) {
        (AnyFile::Plain(file), None) => {
            let model = &file.model;
            let inputs = input.map(|p| Inputs::read(p, model)).transpose()?;
            reproduce::run(model, inputs.as_ref(), steps, scale, ends, out)?;
            inputs.and_then(|u| u.clamp_note(model))
        }
        (AnyFile::Plain(_), Some(_)) => return Err(frames::unexpected(&name).into()),
        (AnyFile::Tp(file), None) => {
            return Err(frames::needed(&name, file.model.num_frames(), "reproduce", true).into())
        }
        (AnyFile::Tp(_), Some(_)) if *ends != adhsmm::retrieve::Ends::default() => {
            return Err(adhsmm::retrieve::ends_need_a_plain_model("--start and --end").into())
        }
        (AnyFile::Tp(file), Some(path)) => {
            let model = &file.model;
            let inputs = input.map(|p| Inputs::read(p, model)).transpose()?;
            let frames = Frames::read(&path, model)?;
            reproduce::run_frames(model, &frames, inputs.as_ref(), steps, scale, out)?;
            inputs.and_then(|u| u.clamp_note(model))
        }
    })
}

/// `adhsmm durations` of `model` on the input file `input`: the clamping
/// note, if any.
fn durations_of<E: Emission>(
    model: &Model<E, DurationKind>,
    input: &Path,
    out: &mut Csv,
) -> Result<Option<(&'static str, String)>, CliError> {
    let inputs = Inputs::read(input, model)?;
    durations::run(model, &inputs, out)?;
    Ok(inputs.clamp_note(model).map(|n| ("durations", n)))
}

/// `adhsmm forward` of `model` on its files: the clamping note, if any.
fn forward_of<E: Emission>(
    model: &Model<E, DurationKind>,
    obs: Option<&Path>,
    input: Option<&Path>,
    steps: Option<usize>,
    out: &mut Csv,
) -> Result<Option<String>, CliError> {
    let inputs = forward::run_files(model, obs, input, steps, out)?;
    Ok(inputs.and_then(|u| u.clamp_note(model)))
}

/// Clap's multi-line usage error as one line: the message and its details,
/// without the usage block and the pointer to --help.
fn one_line(text: &str) -> String {
    let mut parts = Vec::new();
    for line in text.lines() {
        let line = line.trim();
        if line.starts_with("Usage:") || line.starts_with("For more information") {
            break;
        }
        if !line.is_empty() {
            parts.push(line.strip_prefix("error: ").unwrap_or(line));
        }
    }
    if parts.is_empty() {
        "usage error".into()
    } else {
        parts.join(" ")
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) {
                let _ = e.print();
                return ExitCode::SUCCESS;
            }
            if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                adhsmm::note!("adhsmm: no command (durations, forward, fit, score, decode, reproduce, retrieve, lqr, demo); see adhsmm --help");
                return ExitCode::from(2);
            }
            adhsmm::note!(
                "adhsmm: {}",
                adhsmm::printable(&one_line(&e.render().to_string()))
            );
            return ExitCode::from(2);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        // The reader of the output stopped reading (`adhsmm ... | head`):
        // what it read is what it asked for, as a pipe's writer ends on
        // SIGPIPE without a word.
        Err(CliError::Toolkit(adhsmm::Error::Output(e)))
            if e.kind() == std::io::ErrorKind::BrokenPipe =>
        {
            ExitCode::SUCCESS
        }
        Err(e) => {
            adhsmm::note!("adhsmm: {}", adhsmm::printable(&e.to_string()));
            ExitCode::from(2)
        }
    }
}
