//! `adhsmm demo`: the paper's two experiments (Rozo et al. 2016, section 4)
//! on the simulated WAM: demonstrations by the scripted teacher, learning,
//! and reproduction on the arm with the LQR of eq. (21)-(22).
//!
//! - Pouring (4.1): six demonstrations (three almost empty, three full
//!   bottles), an ADHSMM of 6 states over `[q6, q7, dq6, dq7]` with
//!   `K^D = 1` durations conditioned on the bottle's weight, reproduced for
//!   the two demonstrated bottles and a half-full one.
//! - Handover and transport (4.2): twelve demonstrations (four per partner
//!   speed), 9 states over `[x, dx]` with `K^D = 2` durations conditioned on
//!   the partner's hand; reproduced online with a slow and a fast partner
//!   (reactive) and with one who stops mid-way (proactive).
//!
//! Everything is written as CSV (and the models as `adhsmm/1` files) under
//! the output folder; a summary goes to standard output.

mod handover;
mod pouring;

use crate::CliError;
use csv_table::Table;
use hsmm::most_likely_state;
use model_file::ModelFile;
use std::fmt::Write as _;
use std::path::Path;

/// Seed of every random draw of the demo: the same run, bit for bit.
pub const SEED: u64 = 2016;

/// Runs both experiments, writes their files under `out`, returns the summary.
pub fn run(out: &Path) -> Result<String, CliError> {
    create_dir(out)?;
    let mut report = String::new();
    let _ = writeln!(
        report,
        "adhsmm demo: the experiments of Rozo et al. 2016 on the simulated WAM (files in {})\n",
        out.display()
    );
    pouring::run(&out.join("pouring"), &mut report)?;
    report.push('\n');
    handover::run(&out.join("handover"), &mut report)?;
    Ok(report)
}

fn create_dir(dir: &Path) -> Result<(), CliError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| CliError::input(format!("{}: cannot create the folder: {e}", dir.display())))
}

/// Writes a table under `dir`.
fn save_table(dir: &Path, name: &str, table: &Table) -> Result<(), CliError> {
    Ok(table.write_file(dir.join(name))?)
}

/// Writes a model file under `dir`.
fn save_model(dir: &Path, name: &str, model: &ModelFile) -> Result<(), CliError> {
    Ok(model.save(dir.join(name))?)
}

/// Steps spent in each state by a state sequence.
fn occupancy(states: &[usize], k: usize) -> Vec<usize> {
    let mut n = vec![0; k];
    for &s in states {
        if s < k {
            n[s] += 1;
        }
    }
    n
}
