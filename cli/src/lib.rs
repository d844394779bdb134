//! The subcommands of `adhsmm` (docs/CONVENTIONS.md, section 8) as functions: the binary
//! parses the arguments and calls them; the Python package (`python/`)
//! calls the same functions on arrays, so both give the same numbers and
//! the same one-line error messages.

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
