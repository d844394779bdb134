//! `adhsmm durations`: the conditioned duration of every state at every step.

use crate::inputs::Inputs;
use crate::output::{Cell, Csv};
use crate::Error;
use duration::DurationKind;
use duration::DurationModel;
use hsmm::{Emission, Model};

/// Rows `t,state,mu,var,dmax` (conventions section 8): eq. (5)-(9) at `u_t` and
/// `dmax` of conventions section 2, for every step of `inputs` and every state.
/// Every row is conditioned once before anything is written, so that a bad
/// row late in the input leaves standard output empty.
pub fn run<E: Emission>(
    model: &Model<E, DurationKind>,
    inputs: &Inputs,
    out: &mut Csv,
) -> Result<(), Error> {
    each(model, inputs, |_| Ok(()))?;
    out.header(["t", "state", "mu", "var", "dmax"].map(String::from))?;
    each(model, inputs, |cells| Ok(out.row_mixed(cells)?))
}

/// Calls `f` with the cells of every (step, state) in order.
fn each<E: Emission>(
    model: &Model<E, DurationKind>,
    inputs: &Inputs,
    mut f: impl FnMut(&[Cell]) -> Result<(), Error>,
) -> Result<(), Error> {
    for t in 0..inputs.len() {
        for (i, [mu, var, dmax]) in at(model, inputs, t)?.into_iter().enumerate() {
            f(&[
                Cell::Int(t as u64),
                Cell::Int(i as u64),
                Cell::Num(mu),
                Cell::Num(var),
                Cell::Whole(dmax),
            ])?;
        }
    }
    Ok(())
}

/// `[mu, var, dmax]` of every state at step `t`: eq. (5)-(9) at `u_t`, and
/// `dmax` (docs/CONVENTIONS.md, section 2) with all its digits (a whole number).
pub fn at<E: Emission>(
    model: &Model<E, DurationKind>,
    inputs: &Inputs,
    t: usize,
) -> Result<Vec<[f64; 3]>, Error> {
    let u = inputs
        .at(t)
        .ok_or_else(|| Error::input(format!("{}: no row {t}", inputs.source())))?;
    model
        .durations()
        .iter()
        .enumerate()
        .map(|(i, d)| {
            let c = d.condition(u).map_err(|e| {
                Error::input(format!("{} row {}: state {i}: {e}", inputs.source(), t + 2))
            })?;
            Ok([c.mu(), c.var(), c.dmax_exact()])
        })
        .collect()
}
