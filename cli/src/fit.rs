//! `adhsmm fit`: learn a model file from demonstrations (SPEC section 8).

use crate::CliError;
use hsmm::{fit, Demo, FitOptions, Fitted, Topology};
use model::Table;
use std::path::PathBuf;

/// What `adhsmm fit` was asked.
pub struct FitArgs {
    pub states: usize,
    pub nb_deriv: usize,
    pub dt: f64,
    pub duration_components: usize,
    pub input_cols: Vec<String>,
    pub topology: Topology,
    pub seed: u64,
    pub demos: Vec<PathBuf>,
}

/// Reads the demonstrations and fits the model.
pub fn run(args: &FitArgs) -> Result<Fitted, CliError> {
    if args.demos.is_empty() {
        return Err(CliError::input("no demonstration file given"));
    }
    let options = FitOptions::new(args.states, args.nb_deriv, args.dt)?
        .with_duration_components(args.duration_components)?
        .with_topology(args.topology)
        .with_seed(args.seed);
    let demos = args
        .demos
        .iter()
        .map(|p| {
            let table = Table::read(p)?;
            Demo::from_table(&table, &args.input_cols)
                .map_err(|e| CliError::input(format!("{}: {e}", p.display())))
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(fit(&demos, &options)?)
}
