//! `adhsmm fit`: learn a model file from demonstrations (SPEC section 8).

use crate::CliError;
use csv_table::Table;
use duration::DurationKind;
use gauss::Gaussian;
use hsmm::{fit, FitOptions, Fitted, Recording, Topology};
use std::path::PathBuf;

/// What `adhsmm fit` was asked.
#[derive(clap::Args, Debug)]
pub struct FitArgs {
    /// Number of states K.
    #[arg(long)]
    pub states: usize,
    /// Derivative blocks per observation: 1 (x), 2 (x, dx) or 3 (x, dx, ddx).
    #[arg(long = "nb-deriv")]
    pub nb_deriv: usize,
    /// Time step of the demonstrations (s).
    #[arg(long, allow_negative_numbers = true)]
    pub dt: f64,
    /// Components K^D of each state's duration GMM over [u, log d].
    #[arg(long = "duration-components", default_value_t = 1)]
    pub duration_components: usize,
    /// Columns of the demonstrations that are the input u (comma separated names).
    #[arg(long = "input-cols", value_delimiter = ',')]
    pub input_cols: Vec<String>,
    /// Topology of the transition matrix.
    #[arg(long, default_value = "left-right")]
    pub topology: Topology,
    /// Seed of the initialisation.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Where to write the model file.
    #[arg(long)]
    pub out: PathBuf,
    /// The demonstrations.
    #[arg(required = true)]
    pub demos: Vec<PathBuf>,
}

/// Reads the demonstrations and fits the model.
pub fn run(args: &FitArgs) -> Result<Fitted<Gaussian, DurationKind>, CliError> {
    if args.demos.is_empty() {
        return Err(CliError::input("no demonstration file given"));
    }
    let tables = args
        .demos
        .iter()
        .map(|p| Ok((p.display().to_string(), Table::read(p)?)))
        .collect::<Result<Vec<_>, CliError>>()?;
    from_tables(args, &tables)
}

/// Fits the model to demonstrations already parsed, each named for its
/// errors (`args.demos` and `args.out` are not read).
pub fn from_tables(
    args: &FitArgs,
    tables: &[(String, Table)],
) -> Result<Fitted<Gaussian, DurationKind>, CliError> {
    let options = FitOptions::new(args.states, args.nb_deriv, args.dt)?
        .with_duration_components(args.duration_components)?
        .with_topology(args.topology)
        .with_seed(args.seed);
    let demos = tables
        .iter()
        .map(|(name, table)| {
            Recording::from_table(table, &args.input_cols)
                .map_err(|e| CliError::input(format!("{name}: {e}")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(fit::<Gaussian, DurationKind>(&demos, &options)?)
}
