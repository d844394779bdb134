//! `adhsmm`: the command line of the ADHSMM toolkit (SPEC section 8).
//! Results go to standard output as CSV; errors to standard error as one
//! line, exit code 2.

mod durations;
mod error;
mod gains;
mod inputs;
mod output;
mod retrieve;
mod states;

use clap::{Parser, Subcommand};
use error::CliError;
use inputs::Inputs;
use model::Model;
use output::Csv;
use std::path::PathBuf;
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
    /// The most likely trajectory of a state sequence and its covariance (eq. 19-20).
    Retrieve {
        /// Model file (adhsmm/1).
        #[arg(long)]
        model: PathBuf,
        /// State file: one column of 0-based state indices, one row per step.
        #[arg(long)]
        states: PathBuf,
        /// Covariance scale sigma of eq. (20), > 0.
        #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
        scale: f64,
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
        #[arg(long, allow_negative_numbers = true)]
        r: f64,
        /// Covariance scale sigma of eq. (20), > 0.
        #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
        scale: f64,
    },
}

fn run(cli: Cli) -> Result<(), CliError> {
    let stdout = std::io::stdout();
    let mut out = Csv::new(stdout.lock());
    match cli.command {
        Command::Durations { model, input } => {
            let model = Model::load(&model)?;
            let inputs = Inputs::read(&input, &model)?;
            durations::run(&model, &inputs, &mut out)?;
        }
        Command::Retrieve {
            model,
            states,
            scale,
        } => {
            let model = Model::load(&model)?;
            let states = states::read(&states, model.num_states())?;
            let traj = retrieve::retrieve(&model, &states, scale)?;
            retrieve::write(&traj, None, &mut out)?;
        }
        Command::Lqr {
            model,
            states,
            r,
            scale,
        } => {
            let model = Model::load(&model)?;
            let states = states::read(&states, model.num_states())?;
            let traj = retrieve::retrieve(&model, &states, scale)?;
            let tracker = gains::tracker(&traj, model.dt(), r, false)?;
            gains::write(&tracker, traj.dim(), &mut out)?;
        }
    }
    out.finish()?;
    Ok(())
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
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) {
                let _ = e.print();
                return if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                    ExitCode::from(2)
                } else {
                    ExitCode::SUCCESS
                };
            }
            eprintln!("adhsmm: {}", one_line(&e.render().to_string()));
            return ExitCode::from(2);
        }
    };
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("adhsmm: {e}");
            ExitCode::from(2)
        }
    }
}
