//! `adhsmm durations`: the conditioned duration of every state at every step.

use crate::inputs::Inputs;
use crate::output::{Cell, Csv};
use crate::CliError;
use duration::DurationModel;
use model_file::AdhsmmModel as Model;

/// Rows `t,state,mu,var,dmax` (SPEC section 8): eq. (5)-(9) at `u_t` and
/// `dmax` of SPEC section 2, for every step of `inputs` and every state.
pub fn run(model: &Model, inputs: &Inputs, out: &mut Csv) -> Result<(), CliError> {
    out.header(["t", "state", "mu", "var", "dmax"].map(String::from))?;
    for t in 0..inputs.len() {
        let u = inputs
            .at(t)
            .ok_or_else(|| CliError::input(format!("{}: no row {t}", inputs.source())))?;
        for (i, d) in model.durations().iter().enumerate() {
            let c = d.condition(u).map_err(|e| {
                CliError::input(format!("{} row {}: state {i}: {e}", inputs.source(), t + 2))
            })?;
            out.row_mixed(&[
                Cell::Int(t as u64),
                Cell::Int(i as u64),
                Cell::Num(c.mu()),
                Cell::Num(c.var()),
                Cell::Whole(c.dmax_exact()),
            ])?;
        }
    }
    Ok(())
}
