//! The `adhsmm` command line above the [`adhsmm`] crate: its subcommands
//! are [`adhsmm`]'s functions, parsed by clap in `main.rs`; this library
//! adds what only the command has, the demo (the paper's experiments on the
//! simulated arm, with figures) and its error type.

pub mod demo;
pub mod error;

pub use error::CliError;
