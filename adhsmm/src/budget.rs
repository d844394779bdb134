//! The budgets of the command line and the Python package: the memory a
//! run's estimated working set must fit and the work the forward filter and
//! `fit` may do, each set by an environment variable. The readers below
//! (`csv-table`, `model-file`) take a budget as a parameter; this is where
//! its value comes from (docs/errors-and-budgets.md).

use crate::Error;
use csv_table::Table;
use model_file::{AdhsmmFile, AnyFile};
use std::path::Path;

/// Default memory budget of one command, in MiB.
pub const DEFAULT_MEMORY_MIB: u64 = 512;

/// Environment variable overriding the memory budget, in MiB.
pub const MEMORY_VAR: &str = "ADHSMM_MEMORY_MB";

/// Default work budget of a `forward` or `reproduce` run, in millions of
/// duration terms (`sum_t sum_i min(dmax_i, t + 1)`).
pub const DEFAULT_WORK_MTERMS: u64 = 500;

/// Environment variable overriding the work budget, in millions of terms.
pub const WORK_VAR: &str = "ADHSMM_WORK_MTERMS";

/// Default work budget of a fit, in millions of duration terms (the
/// E-steps' `sum_n sum_i sum_t min(dmax_i, t + 1)`, every iteration's:
/// under a minute on 2 cores).
pub const DEFAULT_FIT_WORK_MTERMS: u64 = 10_000;

/// Environment variable overriding the fit's work budget, in millions of
/// terms.
pub const FIT_WORK_VAR: &str = "ADHSMM_FIT_MTERMS";

/// A budget variable's value: a positive whole number (spaces around it
/// allowed), `None` for anything else.
pub fn value(text: &str) -> Option<u64> {
    text.trim().parse::<u64>().ok().filter(|&m| m > 0)
}

/// [`value`] of the environment variable `var`, else `default`.
fn variable(var: &str, default: u64) -> u64 {
    std::env::var(var)
        .ok()
        .as_deref()
        .and_then(value)
        .unwrap_or(default)
}

/// The memory budget in bytes ([`MEMORY_VAR`], else [`DEFAULT_MEMORY_MIB`]).
pub fn memory() -> u64 {
    variable(MEMORY_VAR, DEFAULT_MEMORY_MIB).saturating_mul(1 << 20)
}

/// The work budget in duration terms ([`WORK_VAR`], else
/// [`DEFAULT_WORK_MTERMS`], times 10^6).
pub fn work() -> u64 {
    variable(WORK_VAR, DEFAULT_WORK_MTERMS).saturating_mul(1_000_000)
}

/// The fit's work budget in duration terms ([`FIT_WORK_VAR`], else
/// [`DEFAULT_FIT_WORK_MTERMS`], times 10^6).
pub fn fit_work() -> u64 {
    variable(FIT_WORK_VAR, DEFAULT_FIT_WORK_MTERMS).saturating_mul(1_000_000)
}

/// The budgets' variables, where set, hold positive whole numbers: a value
/// that does not (`abc`, `0`, `-5`) is refused, not silently replaced by
/// the default (the command line's rule; the library functions use the
/// default).
///
/// # Errors
/// [`Error::Input`] naming the variable and its value.
pub fn check_variables() -> Result<(), Error> {
    for (var, unit) in [
        (MEMORY_VAR, "MiB"),
        (WORK_VAR, "millions of terms"),
        (FIT_WORK_VAR, "millions of terms"),
    ] {
        let Some(text) = std::env::var_os(var) else {
            continue;
        };
        let text = text.to_string_lossy();
        if value(&text).is_none() {
            return Err(Error::input(format!(
                "{var}={text:?}: not a positive whole number ({unit})"
            )));
        }
    }
    Ok(())
}

/// Refuses `what` when its estimated `bytes` exceed the memory budget.
///
/// # Errors
/// [`Error::Budget`] naming the estimate, the budget and its variable.
pub fn check(what: &str, bytes: u64) -> Result<(), Error> {
    Ok(csv_table::limits::check_within(what, bytes, memory())?)
}

/// A CSV file read within the memory budget ([`Table::read_within`]).
///
/// # Errors
/// Those of [`Table::read_within`].
pub fn read_table(path: &Path) -> Result<Table, Error> {
    Ok(Table::read_within(path, memory())?)
}

/// A model file read within the memory budget
/// ([`AdhsmmFile::load_within`]).
///
/// # Errors
/// Those of [`AdhsmmFile::load_within`].
pub fn load_model(path: &Path) -> Result<AdhsmmFile, Error> {
    Ok(AdhsmmFile::load_within(path, memory())?)
}

/// A model file of either kind read within the memory budget
/// ([`AnyFile::load_within`]).
///
/// # Errors
/// Those of [`AnyFile::load_within`].
pub fn load_any(path: &Path) -> Result<AnyFile, Error> {
    Ok(AnyFile::load_within(path, memory())?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_budget_is_a_positive_whole_number() {
        assert_eq!(value(" 12 "), Some(12));
        for bad in ["0", "-5", "abc", "1.5", ""] {
            assert_eq!(value(bad), None, "{bad:?}");
        }
    }

    #[test]
    fn the_budget_and_its_variable_are_named() {
        let e = check("x", u64::MAX).unwrap_err().to_string();
        assert!(
            e.contains("over the memory budget of") && e.contains(MEMORY_VAR),
            "{e}"
        );
        assert!(check("x", 1).is_ok());
    }
}
