//! `adhsmm retrieve`: the trajectory of a state sequence (eq. 19-20).

use crate::output::Csv;
use crate::Error;
use model_file::{AdhsmmModel as Model, AnyFile};
use std::path::Path;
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

/// Loads a model file (of either kind) and a state file, and retrieves the
/// trajectory; a task-parameterised model's under the frames of the file
/// `frames` ([`crate::frames::retrieve`]), which `command` (`retrieve`,
/// `lqr`) then needs. Returns the model's `dt` with it.
pub fn from_files(
    model: &Path,
    states: &Path,
    frames: Option<&Path>,
    scale: f64,
    command: &str,
) -> Result<(f64, Trajectory), Error> {
    let name = csv_table::path_name(model);
    match (crate::budget::load_any(model)?, frames) {
        (AnyFile::Plain(file), None) => {
            let states = crate::states::read(states, file.model.num_states())?;
            Ok((file.model.dt(), retrieve(&file.model, &states, scale)?))
        }
        (AnyFile::Plain(_), Some(_)) => Err(crate::frames::unexpected(&name)),
        (AnyFile::Tp(file), None) => Err(crate::frames::needed(
            &name,
            file.model.num_frames(),
            command,
            true,
        )),
        (AnyFile::Tp(file), Some(path)) => {
            let model = &file.model;
            let states = crate::states::read(states, model.num_states())?;
            let frames = crate::frames::Frames::read(path, model)?;
            let traj = crate::frames::retrieve(model, &states, &frames, scale)?;
            Ok((model.dt(), traj))
        }
    }
}

/// Bytes that retrieving `steps` steps of `model` needs: the band of
/// `R` (`T D x nb_deriv D`), `x_hat`, `zeta_hat`, `Sigma^x` and the states.
pub fn memory(model: &Model, steps: usize) -> u64 {
    memory_of(model.position_dim(), model.emission_dim(), steps)
}

/// [`memory`] for positions of `d` values and observations of `e`.
fn memory_of(d: usize, e: usize, steps: usize) -> u64 {
    let (d, e) = (d as u64, e as u64);
    (steps as u64).saturating_mul(8 * (d * e + d + e + d * d + 1))
}

/// Where a retrieval starts and ends, when given (ours, beyond the
/// conventions: `reproduce --start/--end`, Python's `reproduce(start=,
/// end=)`): positions of `D` values. Each joins eq. (19) as a Gaussian
/// belief whose covariance is [`PIN`] times its step's state's position
/// covariance ([`Retriever::push_pinned_states`]): the trajectory passes
/// within about a thousandth of that state's spread of it, in the model's
/// own units.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Ends {
    /// `x_0`.
    pub start: Option<Vec<f64>>,
    /// `x_{T-1}`.
    pub end: Option<Vec<f64>>,
}

/// The refusal of ends (`names`: how the caller spells them) given with a
/// task-parameterised model, whose trajectory follows its frames.
pub fn ends_need_a_plain_model(names: &str) -> Error {
    Error::input(format!(
        "{names} are for a plain model; a task-parameterised model's trajectory follows its \
         frames"
    ))
}

/// The covariance of an end of [`Ends`] over its state's position
/// covariance.
pub use trajectory::PIN;

/// Retrieves the trajectory of `states` under `model` (conventions section 4),
/// within the memory budget; a covariance that `scale` makes underflow to 0
/// is refused rather than printed.
pub fn retrieve(model: &Model, states: &[usize], scale: f64) -> Result<Trajectory, Error> {
    retrieve_between(model, states, scale, &Ends::default())
}

/// [`retrieve`] from and to the positions of `ends`.
pub fn retrieve_between(
    model: &Model,
    states: &[usize],
    scale: f64,
    ends: &Ends,
) -> Result<Trajectory, Error> {
    let (nb_deriv, dt) = (model.nb_deriv().get(), model.dt());
    retrieve_emissions(model.emissions(), nb_deriv, dt, states, scale, ends)
}

/// [`retrieve_between`] with the Gaussians `emissions` (state `i` at `[i]`)
/// of observations of `nb_deriv` blocks sampled every `dt` seconds.
pub fn retrieve_emissions(
    emissions: &[gauss::Gaussian],
    nb_deriv: usize,
    dt: f64,
    states: &[usize],
    scale: f64,
    ends: &Ends,
) -> Result<Trajectory, Error> {
    let e = emissions.first().map_or(0, gauss::Gaussian::dim);
    let what = format!("retrieving {} steps", states.len());
    let bytes = memory_of(e / nb_deriv.max(1), e, states.len());
    crate::budget::check(&what, bytes)?;
    let mut retriever = Retriever::new(emissions, nb_deriv, dt)?;
    let mut traj = Trajectory::with_capacity(retriever.phi(), states.len())?;
    match pin_ends(&mut retriever, states, ends)? {
        None => retriever.retrieve_into(states, scale, &mut traj)?,
        Some(sequence) => retriever.retrieve_into(&sequence, scale, &mut traj)?,
    }
    let d = traj.position_dim();
    let cov = traj.position_covariances();
    if let Some(t) =
        (0..traj.len()).find(|t| (0..d).any(|i| cov[(t * d + i) * d + i] < f64::MIN_POSITIVE))
    {
        return Err(Error::input(format!(
            "--scale {scale:e} makes the position covariance of step {t} underflow (below 2.2e-308)"
        )));
    }
    Ok(traj)
}

/// `ends` checked: positions of `D` finite values.
fn check_ends(ends: &Ends, d: usize) -> Result<(), Error> {
    for (what, position) in [("start", &ends.start), ("end", &ends.end)] {
        let Some(position) = position else { continue };
        if position.len() != d {
            return Err(Error::input(format!(
                "{what}: {} {}, but the model's positions have D = {d}",
                position.len(),
                crate::score::plural(position.len(), "value", "values")
            )));
        }
        if let Some((i, v)) = position.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(Error::input(format!(
                "{what}[{i}]: {v} is not a finite number"
            )));
        }
    }
    Ok(())
}

/// Adds to `retriever` copies of its states pinned at the ends
/// ([`Retriever::push_pinned_states`], [`PIN`]) and gives `states` with its
/// first and last steps mapped to them (a one-step sequence with both to a
/// copy pinned at their midpoint); `None` without ends or for a state
/// sequence the retrieval refuses (empty, or a state out of range: its
/// error names the step), `retriever` then unchanged.
fn pin_ends(
    retriever: &mut Retriever,
    states: &[usize],
    ends: &Ends,
) -> Result<Option<Vec<usize>>, Error> {
    let k = retriever.num_states();
    if (ends.start.is_none() && ends.end.is_none())
        || states.is_empty()
        || states.iter().any(|&s| s >= k)
    {
        return Ok(None);
    }
    check_ends(ends, retriever.position_dim())?;
    let mut sequence = states.to_vec();
    let last = sequence.len() - 1;
    match (&ends.start, &ends.end) {
        // Both at one step: the product of the two beliefs, of equal
        // covariance, is the one at their midpoint of half that covariance.
        (Some(a), Some(b)) if last == 0 => {
            let mid: Vec<f64> = a.iter().zip(b).map(|(a, b)| 0.5 * (a + b)).collect();
            sequence[0] += retriever.push_pinned_states(&mid, 0.5 * PIN)?;
        }
        (start, end) => {
            if let Some(x) = start {
                sequence[0] += retriever.push_pinned_states(x, PIN)?;
            }
            if let Some(x) = end {
                sequence[last] += retriever.push_pinned_states(x, PIN)?;
            }
        }
    }
    Ok(Some(sequence))
}

/// Writes one row per step: `zeta_hat_t` then `Sigma^x_t`, after `lead`
/// columns given per step (the state, for `reproduce`).
pub fn write(
    traj: &Trajectory,
    lead: Option<(&str, &[usize])>,
    out: &mut Csv,
) -> Result<(), Error> {
    let (d, e) = (traj.position_dim(), traj.emission_dim());
    let mut names = Vec::new();
    if let Some((name, _)) = lead {
        names.push(name.to_string());
    }
    names.extend(header(d, traj.nb_deriv()));
    out.header(names)?;
    let zeta = traj.zeta_hat();
    let cov = traj.position_covariances();
    let put = |t: usize, row: &mut Vec<f64>| {
        row.extend_from_slice(&zeta[t * e..(t + 1) * e]);
        row.extend_from_slice(&cov[t * d * d..(t + 1) * d * d]);
    };
    match lead {
        None => out.rows(traj.len(), put)?,
        // The lead column holds integers (the state), printed as such.
        Some((_, values)) => {
            let mut row = Vec::with_capacity(e + d * d);
            for t in 0..traj.len() {
                row.clear();
                put(t, &mut row);
                out.row_after(values.get(t).copied().unwrap_or(0) as u64, &row)?;
            }
        }
    }
    Ok(())
}
