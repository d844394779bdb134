//! The subcommands of `adhsmm` (docs/CONVENTIONS.md, section 8) as functions: the binary
//! parses the arguments and calls them; the Python package (`python/`)
//! calls the same functions on arrays, so both give the same numbers and
//! the same one-line error messages.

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

pub mod demo;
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

pub use error::{printable, CliError};
pub use inputs::Inputs;
pub use output::Csv;

/// The budgets' environment variables ([`csv_table::limits`]), where set,
/// hold positive whole numbers: a value that does not (`abc`, `0`, `-5`)
/// is refused, not silently replaced by the default.
///
/// # Errors
/// [`CliError::Input`] naming the variable and its value.
pub fn check_budget_variables() -> Result<(), CliError> {
    use csv_table::limits::{budget_value, MEMORY_BUDGET_VAR, WORK_BUDGET_VAR};
    for (var, unit) in [
        (MEMORY_BUDGET_VAR, "MiB"),
        (WORK_BUDGET_VAR, "millions of terms"),
    ] {
        let Some(value) = std::env::var_os(var) else {
            continue;
        };
        let text = value.to_string_lossy();
        if budget_value(&text).is_none() {
            return Err(CliError::input(format!(
                "{var}={text:?}: not a positive whole number ({unit})"
            )));
        }
    }
    Ok(())
}
