//! `cargo xtask fuzz [--minutes M] [--seed S]`: the fuzz of the binary's
//! readers (`adhsmm_tests::fuzz`, model files, CSV files and `fit`'s
//! demonstrations) for two thirds of M minutes (default 10), then the
//! Python arrays (`python/tests/fuzz_arrays.py`) for the rest, where the
//! package is installed in `target/ci-venv` (as `.ci/run` leaves it).
//! Findings are kept under `target/fuzz/`.

use crate::status;
use std::path::Path;
use std::process::Command;
use std::time::Duration;

pub(crate) fn run(root: &Path, cargo: &str, args: &[String]) -> Result<(), String> {
    let (mut minutes, mut seed) = (10.0f64, 1u64);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let value = it.next().ok_or_else(|| format!("{a} needs a value"))?;
        match a.as_str() {
            "--minutes" => {
                minutes = value
                    .parse()
                    .ok()
                    .filter(|m: &f64| *m > 0.0 && m.is_finite())
                    .ok_or_else(|| format!("--minutes {value}: not a positive number"))?
            }
            "--seed" => {
                seed = value
                    .parse()
                    .map_err(|_| format!("--seed {value}: not a whole number"))?
            }
            _ => return Err(format!("fuzz: unknown option {a}")),
        }
    }
    status(
        Command::new(cargo)
            .args(["build", "--release", "-q", "-p", "adhsmm-cli"])
            .current_dir(root),
    )?;
    let binary = root.join("target/release/adhsmm");
    let scratch = root.join("target/fuzz");
    let python = root.join("target/ci-venv/bin/python");
    let share = if python.exists() { 2.0 / 3.0 } else { 1.0 };
    let time = Duration::from_secs_f64(minutes * 60.0 * share);
    eprintln!("xtask fuzz: the binary's readers for {time:?}, seed {seed}");
    let report = adhsmm_tests::fuzz::run(&binary, &scratch.join("binary"), seed, usize::MAX, time)?;
    eprintln!(
        "xtask fuzz: {} cases, {} accepted, {} refused, {} findings",
        report.cases,
        report.accepted,
        report.refused,
        report.findings.len()
    );
    for (what, dir) in &report.findings {
        eprintln!("  {}: {what}", dir.display());
    }
    let mut failed = !report.findings.is_empty();
    if python.exists() {
        let seconds = minutes * 60.0 * (1.0 - share);
        eprintln!("xtask fuzz: the Python arrays for {seconds:.0} s");
        let run = Command::new(&python)
            .arg(root.join("python/tests/fuzz_arrays.py"))
            .args([
                "--seconds",
                &format!("{seconds:.0}"),
                "--seed",
                &seed.to_string(),
            ])
            .current_dir(root)
            .status()
            .map_err(|e| format!("cannot run {}: {e}", python.display()))?;
        failed |= !run.success();
    } else {
        eprintln!(
            "xtask fuzz: no {}: the Python arrays are not fuzzed (run .ci/run once)",
            python.display()
        );
    }
    if failed {
        return Err("fuzz: findings above".into());
    }
    Ok(())
}
