//! `adhsmm retrieve`: the trajectory of a state sequence (eq. 19-20).

use crate::output::Csv;
use crate::CliError;
use model_file::{AdhsmmFile, AdhsmmModel as Model};
use trajectory::{Retriever, Trajectory};

/// Column names of a retrieved trajectory: `x0..`, `dx0..`, `ddx0..` (as
/// many blocks as `nb_deriv`), then `c{i}_{j}` of `Sigma^x_t`, row-major.
pub fn header(d: usize, nb_deriv: usize) -> Vec<String> {
    let prefixes = ["x", "dx", "ddx"];
    let mut h: Vec<String> = prefixes[..nb_deriv]
        .iter()
        .flat_map(|p| (0..d).map(move |i| format!("{p}{i}")))
        .collect();
    h.extend((0..d * d).map(|k| format!("c{}_{}", k / d, k % d)));
    h
}

/// Loads a model file and a state file, and retrieves the trajectory.
pub fn from_files(
    model: &std::path::Path,
    states: &std::path::Path,
    scale: f64,
) -> Result<(Model, Trajectory), CliError> {
    let model = AdhsmmFile::load(model)?.model;
    let states = crate::states::read(states, model.num_states())?;
    let traj = retrieve(&model, &states, scale)?;
    Ok((model, traj))
}

/// Retrieves the trajectory of `states` under `model` (SPEC section 4).
pub fn retrieve(model: &Model, states: &[usize], scale: f64) -> Result<Trajectory, CliError> {
    let retriever = Retriever::new(model.emissions(), model.nb_deriv().get(), model.dt())?;
    Ok(retriever.retrieve(states, scale)?)
}

/// Writes one row per step: `zeta_hat_t` then `Sigma^x_t`, after `lead`
/// columns given per step (the state, for `reproduce`).
pub fn write(
    traj: &Trajectory,
    lead: Option<(&str, &[usize])>,
    out: &mut Csv,
) -> Result<(), CliError> {
    let (d, e) = (traj.position_dim(), traj.emission_dim());
    let mut names = Vec::new();
    if let Some((name, _)) = lead {
        names.push(name.to_string());
    }
    names.extend(header(d, traj.nb_deriv()));
    out.header(names)?;
    let zeta = traj.zeta_hat();
    let cov = traj.position_covariances();
    let mut row = Vec::with_capacity(1 + e + d * d);
    for t in 0..traj.len() {
        row.clear();
        if let Some((_, values)) = lead {
            row.push(values.get(t).copied().unwrap_or(0) as f64);
        }
        row.extend_from_slice(&zeta[t * e..(t + 1) * e]);
        row.extend_from_slice(&cov[t * d * d..(t + 1) * d * d]);
        out.row(&row)?;
    }
    Ok(())
}
