//! Developer tasks:
//! - `cargo xtask ci`: exactly what CI runs (`.ci/run`, the Python package too);
//! - `cargo xtask bench [FILTER] [--runs N]`: every criterion bench of the
//!   workspace in a quick mode and the CLI timings, summed up in one table
//!   (`target/bench-summary.md`; see `bench.rs`), each row's least median
//!   over N runs (1 by default);
//! - `cargo xtask scaling`: `adhsmm retrieve` run time at T = 2*10^4 and
//!   2*10^5 steps (D = 3, nb_deriv = 3), output included: it must grow
//!   linearly (ratio at most ~14);
//! - `cargo xtask lasa [SHAPE..] [--states K,..]`: the LASA benchmark table
//!   (fit, reproduce and score every handwriting shape at K = 6..24);
//! - `cargo xtask fuzz [--minutes M] [--seed S]`: the readers fuzzed for M
//!   minutes (see `fuzz.rs`).

mod fuzz;
mod lasa;

mod bench;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::time::Instant;

fn workspace_root() -> PathBuf {
    // xtask/ sits at the root of the workspace.
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

pub(crate) fn status(cmd: &mut Command) -> Result<(), String> {
    match cmd.status() {
        Ok(s) if s.success() => Ok(()),
        Ok(s) => Err(format!("{cmd:?} failed: {s}")),
        Err(e) => Err(format!("cannot run {cmd:?}: {e}")),
    }
}

/// A 3-state model over [x, dx, ddx] in 3 dimensions, and a state file of
/// `steps` rows cycling through the states.
pub(crate) fn write_problem(dir: &Path, steps: usize) -> Result<(PathBuf, PathBuf), String> {
    let model = write_model(dir, false)?;
    Ok((model, write_states(dir, steps)?))
}

/// The model of [`write_problem`]; `coupled`: the axes of each derivative
/// correlated (covariance 0.002 between different axes), as in fitted
/// models, so that retrieval cannot split by axis (`model_coupled.json`).
pub(crate) fn write_model(dir: &Path, coupled: bool) -> Result<PathBuf, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let e: usize = 9;
    let mut emissions = Vec::new();
    for k in 0..3 {
        let mean: Vec<String> = (0..e)
            .map(|i| format!("{}", (k * e + i) as f64 * 0.01))
            .collect();
        let cov: Vec<String> = (0..e)
            .map(|i| {
                let row: Vec<String> = (0..e)
                    .map(|j| {
                        let v = if i == j {
                            0.02 + 0.01 * k as f64
                        } else if i.abs_diff(j) == 3 {
                            0.004
                        } else if coupled && i / 3 == j / 3 {
                            0.002
                        } else {
                            0.0
                        };
                        format!("{v}")
                    })
                    .collect();
                format!("[{}]", row.join(","))
            })
            .collect();
        emissions.push(format!(
            "{{\"mean\":[{}],\"cov\":[{}]}}",
            mean.join(","),
            cov.join(",")
        ));
    }
    let model = format!(
        "{{\"format\":\"adhsmm/1\",\"nb_deriv\":3,\"dt\":0.04,\"prior\":[1,0,0],\
         \"transition\":[[0,1,0],[0,0,1],[1,0,0]],\"emissions\":[{}],\
         \"durations\":[{{\"type\":\"lognormal\",\"mu\":3,\"var\":0.1}},{{\"type\":\"lognormal\",\"mu\":3,\"var\":0.1}},{{\"type\":\"lognormal\",\"mu\":3,\"var\":0.1}}]}}",
        emissions.join(",")
    );
    let mpath = dir.join(if coupled {
        "model_coupled.json"
    } else {
        "model.json"
    });
    std::fs::write(&mpath, model).map_err(|e| e.to_string())?;
    Ok(mpath)
}

/// The state file of [`write_problem`]: `steps` rows cycling through the
/// three states, 20 steps each.
fn write_states(dir: &Path, steps: usize) -> Result<PathBuf, String> {
    let mut states = String::from("state\n");
    for t in 0..steps {
        let _ = writeln!(states, "{}", (t / 20) % 3);
    }
    let spath = dir.join(format!("states_{steps}.csv"));
    std::fs::write(&spath, states).map_err(|e| e.to_string())?;
    Ok(spath)
}

fn scaling(root: &Path, cargo: &str) -> Result<(), String> {
    status(
        Command::new(cargo)
            .current_dir(root)
            .args(["build", "--release", "-p", "adhsmm-cli"]),
    )?;
    let bin = root.join("target/release/adhsmm");
    let dir = root.join("target/xtask-scaling");
    let mut best = Vec::new();
    for steps in [20_000usize, 200_000] {
        let (m, s) = write_problem(&dir, steps)?;
        let mut times = Vec::new();
        for _ in 0..3 {
            let start = Instant::now();
            status(
                Command::new(&bin)
                    .args(["retrieve", "--model"])
                    .arg(&m)
                    .arg("--states")
                    .arg(&s)
                    .stdout(Stdio::null()),
            )?;
            times.push(start.elapsed().as_secs_f64());
        }
        let t = times.iter().cloned().fold(f64::INFINITY, f64::min);
        println!(
            "retrieve T = {steps:>7}, D = 3, nb_deriv = 3: {t:.3} s (best of 3, output included)"
        );
        best.push(t);
    }
    let ratio = best[1] / best[0];
    println!("ratio for 10x the steps: {ratio:.2} (linear: 10; accepted up to 14)");
    if ratio > 14.0 {
        return Err(format!(
            "retrieve grows faster than linearly: ratio {ratio:.2}"
        ));
    }
    Ok(())
}

/// `bench [FILTER] [--runs N]`: the filter and the number of runs (1 by
/// default).
fn bench_args(args: &[String]) -> Result<(Option<&str>, usize), String> {
    let (mut filter, mut runs) = (None, 1);
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--runs" => {
                let n = it.next().ok_or("--runs needs a number")?;
                runs = n
                    .parse()
                    .ok()
                    .filter(|&n| n >= 1)
                    .ok_or_else(|| format!("--runs {n}: not a whole number of at least 1"))?;
            }
            f if filter.is_none() => filter = Some(f),
            f => return Err(format!("bench: unexpected argument {f}")),
        }
    }
    Ok((filter, runs))
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let root = workspace_root();
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let result = match args.first().map(String::as_str) {
        Some("ci") => status(
            Command::new("bash")
                .arg(root.join(".ci/run"))
                .current_dir(&root),
        ),
        Some("bench") => bench_args(&args[1..])
            .and_then(|(filter, runs)| bench::run(&root, &cargo, filter, runs)),
        Some("scaling") => scaling(&root, &cargo),
        Some("lasa") => lasa::run(&root, &cargo, &args[1..]),
        Some("fuzz") => fuzz::run(&root, &cargo, &args[1..]),
        _ => {
            eprintln!("usage: cargo xtask <ci | bench [FILTER] [--runs N] | scaling | lasa [SHAPE..] [--states K,..] [--var-max V] | fuzz [--minutes M] [--seed S]>");
            eprintln!("  ci       run .ci/run: cargo test --workspace, cargo fmt --check, cargo clippy -D warnings, the Python tests");
            eprintln!("  bench    the criterion benches (optionally those matching FILTER), quick mode, and the CLI timings: one table, target/bench-summary.md; --runs N: each row's least median over N runs");
            eprintln!("  scaling  time adhsmm retrieve at T = 2e4 and 2e5 steps: linear growth");
            eprintln!("  lasa     the LASA table: path error, RMSE ratio, length ratio, states in order, fit time");
            eprintln!("  fuzz     hostile model files, CSV files and Python arrays for M minutes (default 10) from seed S: no abort, no memory past the budget, nothing non-finite");
            return ExitCode::from(2);
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask: {e}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::bench_args;

    #[test]
    fn bench_takes_a_filter_and_a_number_of_runs() {
        let args = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert_eq!(bench_args(&args(&[])), Ok((None, 1)));
        assert_eq!(bench_args(&args(&["filter"])), Ok((Some("filter"), 1)));
        assert_eq!(bench_args(&args(&["--runs", "3", "f"])), Ok((Some("f"), 3)));
        assert_eq!(bench_args(&args(&["f", "--runs", "2"])), Ok((Some("f"), 2)));
        for bad in [
            &["--runs"][..],
            &["--runs", "0"],
            &["--runs", "x"],
            &["a", "b"],
        ] {
            assert!(bench_args(&args(bad)).is_err(), "{bad:?}");
        }
    }
}
