//! `cargo xtask lasa [SHAPE..] [--states K,K..] [--var-max V]`: the LASA benchmark table
//! of docs/learning.md. Every shape of `data/lasa/` fitted at K = 6, 8, 12, 16, 24
//! (left-right, nb_deriv 2, dt of the data's README, seed 1), reproduced
//! without observations, and scored: path error (% of the extent),
//! time-normalised RMSE over the demonstrations' own, length ratio, states
//! visited in order, fit time; and, as a diagnostic of the contract, the
//! length had the reproduction followed the state most likely occupied.
//! Built in release (it re-runs itself so).

use adhsmm_tests::lasa::{load, score_with, SHAPES, STATES};
use hsmm::FitOptions;
use std::path::Path;
use std::process::Command;

/// Runs the table (in release: re-invokes itself through cargo when built
/// for debugging).
pub fn run(root: &Path, cargo: &str, args: &[String]) -> Result<(), String> {
    if cfg!(debug_assertions) {
        return crate::status(
            Command::new(cargo)
                .current_dir(root)
                .args([
                    "run",
                    "--release",
                    "--quiet",
                    "--package",
                    "xtask",
                    "--",
                    "lasa",
                ])
                .args(args),
        );
    }
    let mut shapes: Vec<&str> = Vec::new();
    let mut states: Vec<usize> = STATES.to_vec();
    let mut var_max = None;
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if a == "--var-max" {
            let v = it.next().ok_or("--var-max needs a number")?;
            var_max = Some(
                v.parse::<f64>()
                    .map_err(|_| format!("--var-max: {v:?} is not a number"))?,
            );
        } else if a == "--states" {
            let list = it.next().ok_or("--states needs a list, e.g. 8,16")?;
            states = list
                .split(',')
                .map(|s| {
                    s.trim()
                        .parse()
                        .map_err(|_| format!("--states: {s:?} is not a number"))
                })
                .collect::<Result<_, _>>()?;
        } else if SHAPES.iter().any(|(s, _)| s == a) {
            shapes.push(a);
        } else {
            return Err(format!(
                "unknown shape {a:?} (the shapes: {:?})",
                SHAPES.map(|s| s.0)
            ));
        }
    }
    println!("| shape | K | path error (% extent) | RMSE / demos' RMSE | length ratio | states in order | EM iterations | fit time (s) | length ratio, occupied state followed |");
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    let mut failures = 0;
    for (name, dt) in SHAPES {
        if !shapes.is_empty() && !shapes.contains(&name) {
            continue;
        }
        let shape = load(name, dt)?;
        for &k in &states {
            let mut options = FitOptions::new(k, 2, dt)
                .map_err(|e| e.to_string())?
                .with_seed(1);
            if let Some(v) = var_max {
                options = options
                    .with_duration_var_max(v)
                    .map_err(|e| e.to_string())?;
            }
            match score_with(&shape, &options) {
                Ok(s) => {
                    if !s.passes() {
                        failures += 1;
                    }
                    println!(
                        "| {name} | {k} | {:.2} | {:.2} | {:.3} | {} | {} | {:.1} | {:.3} |",
                        s.path_error_pct,
                        s.rmse_ratio,
                        s.length_ratio,
                        if s.in_order {
                            "yes".to_string()
                        } else {
                            format!("no: {:?}", s.visited)
                        },
                        s.iterations,
                        s.fit_seconds,
                        s.occupied_length_ratio
                    );
                }
                Err(e) => {
                    failures += 1;
                    println!("| {name} | {k} | failed: {e} | | | | | | |");
                }
            }
        }
    }
    if failures > 0 {
        return Err(format!(
            "{failures} rows miss the bar (path <= 2 %, RMSE <= 1.3x, length within 10 %, states in order)"
        ));
    }
    Ok(())
}
