//! The functions the `adhsmm` command and the Python package share
//! (`docs/CONVENTIONS.md`, section 8: one function per subcommand, on
//! files or on tables already read), so that both give the same numbers and
//! the same one-line error messages. The command line (`cli/`, with clap,
//! the figures and the demo) and the Python bindings (`python/`) sit above
//! this crate; below it are the layers (`hsmm`, `trajectory`, `lqr`,
//! `online`, `model-file`, `csv-table`), re-exported here for a single
//! dependency.

/// A line to standard error, as `eprintln!` writes it, except that a write
/// that fails (stderr full or unwritable) is let go: the result and the
/// exit code stand, where `eprintln!` would panic.
#[macro_export]
macro_rules! note {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

pub mod durations;
pub mod error;
pub mod fit;
pub mod forward;
pub mod gains;
pub mod inputs;
pub mod output;
pub mod reproduce;
pub mod retrieve;
pub mod states;

pub use error::{printable, Error};
pub use inputs::Inputs;
pub use output::Csv;

pub use {csv_table, duration, gauss, hsmm, lqr, model_file, online, trajectory};

/// The budgets' environment variables ([`csv_table::limits`]), where set,
/// hold positive whole numbers: a value that does not (`abc`, `0`, `-5`)
/// is refused, not silently replaced by the default.
///
/// # Errors
/// [`Error::Input`] naming the variable and its value.
pub fn check_budget_variables() -> Result<(), Error> {
    use csv_table::limits::{
        budget_value, FIT_WORK_BUDGET_VAR, MEMORY_BUDGET_VAR, WORK_BUDGET_VAR,
    };
    for (var, unit) in [
        (MEMORY_BUDGET_VAR, "MiB"),
        (WORK_BUDGET_VAR, "millions of terms"),
        (FIT_WORK_BUDGET_VAR, "millions of terms"),
    ] {
        let Some(value) = std::env::var_os(var) else {
            continue;
        };
        let text = value.to_string_lossy();
        if budget_value(&text).is_none() {
            return Err(Error::input(format!(
                "{var}={text:?}: not a positive whole number ({unit})"
            )));
        }
    }
    Ok(())
}
