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

pub mod budget;
pub mod durations;
pub mod error;
pub mod fit;
pub mod forward;
pub mod frames;
pub mod gains;
pub mod inputs;
pub mod origin;
pub mod output;
pub mod reproduce;
pub mod retrieve;
pub mod score;
pub mod states;

pub use error::{printable, Error};
pub use inputs::Inputs;
pub use origin::Origin;
pub use output::Csv;

pub use {csv_table, duration, gauss, hsmm, lqr, model_file, online, trajectory};
