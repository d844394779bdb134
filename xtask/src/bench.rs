//! `cargo xtask bench`: the criterion benches of the workspace in a quick
//! mode, then the whole-process CLI timings, summed up in one table
//! (printed, and written to `target/bench-summary.md`).
//!
//! The benches name their results for this table: group = operation,
//! function = `adhsmm` (ours), `baseline` (measured in the same run: the
//! dense solve + inverse of eq. 19-20, the naive forward recursion) or a
//! variant, parameter = size, throughput = steps per iteration.

use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use std::process::{Command, Stdio};
use std::time::{Instant, SystemTime};

/// Criterion settings of the quick mode (the whole run stays under ~5 min).
const QUICK: [&str; 6] = [
    "--warm-up-time",
    "0.3",
    "--measurement-time",
    "1",
    "--noplot",
    "--quick",
];

/// One measurement: an operation at a size.
#[derive(Debug, Clone)]
struct Row {
    operation: String,
    variant: String,
    size: f64,
    median_s: f64,
    steps: f64,
}

impl Row {
    fn per_step(&self) -> f64 {
        self.median_s / self.steps
    }
}

/// Runs the benches (those matching `filter`, if given) and the CLI
/// timings `runs` times (at least once), and prints and writes the summary
/// of the best (least) median of each row over the runs: on a machine whose
/// speed drifts, the best of several runs is the one least disturbed.
pub fn run(root: &Path, cargo: &str, filter: Option<&str>, runs: usize) -> Result<(), String> {
    let runs = runs.max(1);
    let mut best: Vec<Row> = Vec::new();
    let problems = cli_problems(root, cargo)?;
    for _ in 0..runs {
        let start = SystemTime::now();
        let mut cmd = Command::new(cargo);
        cmd.current_dir(root)
            .args(["bench", "--workspace", "--"])
            .args(QUICK);
        if let Some(f) = filter {
            cmd.arg(f);
        }
        crate::status(&mut cmd)?;
        let mut rows = collect(&root.join("target/criterion"), start)?;
        rows.extend(cli_timings(&problems)?);
        keep_best(&mut best, rows);
    }
    let table = summary(&best);
    let machine = machine();
    let of = match runs {
        1 => String::new(),
        n => format!("; the least median of each row over {n} runs"),
    };
    let text = format!("# cargo xtask bench\n\n{machine}{of}.\n\n{table}");
    println!("{text}");
    let out = root.join("target/bench-summary.md");
    std::fs::write(&out, text).map_err(|e| format!("{}: {e}", out.display()))?;
    println!("written to {}", out.display());
    Ok(())
}

/// Merges the rows of one run into `best`, keeping each row's least median.
fn keep_best(best: &mut Vec<Row>, rows: Vec<Row>) {
    for r in rows {
        let same =
            |o: &&mut Row| o.operation == r.operation && o.variant == r.variant && o.size == r.size;
        match best.iter_mut().find(same) {
            Some(o) => {
                if r.median_s < o.median_s {
                    *o = r;
                }
            }
            None => best.push(r),
        }
    }
}

/// Every criterion result written since `since`.
fn collect(dir: &Path, since: SystemTime) -> Result<Vec<Row>, String> {
    let mut rows = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.ends_with("new/benchmark.json") {
                let fresh = e
                    .metadata()
                    .and_then(|m| m.modified())
                    .is_ok_and(|t| t >= since);
                if fresh {
                    rows.push(read_result(&p)?);
                }
            }
        }
    }
    rows.sort_by(|a, b| {
        (&a.operation, &a.variant)
            .cmp(&(&b.operation, &b.variant))
            .then(a.size.total_cmp(&b.size))
    });
    Ok(rows)
}

fn read_json(p: &Path) -> Result<Value, String> {
    let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))
}

fn read_result(bench: &Path) -> Result<Row, String> {
    let id = read_json(bench)?;
    let est = read_json(&bench.with_file_name("estimates.json"))?;
    let median_ns = est["median"]["point_estimate"]
        .as_f64()
        .ok_or_else(|| format!("{}: no median", bench.display()))?;
    let text = |v: &Value| v.as_str().unwrap_or("").to_string();
    let value = text(&id["value_str"]);
    let steps = id["throughput"]["Elements"].as_f64().unwrap_or(1.0);
    Ok(Row {
        operation: text(&id["group_id"]),
        variant: match text(&id["function_id"]) {
            f if f.is_empty() => "adhsmm".into(),
            f => f,
        },
        size: value.parse().unwrap_or(steps),
        median_s: median_ns * 1e-9,
        steps,
    })
}

/// The `adhsmm` binary and the files its timings read.
struct CliProblems {
    bin: PathBuf,
    fmodel: PathBuf,
    obs: PathBuf,
    rmodel: PathBuf,
    states: PathBuf,
    cmodel: PathBuf,
}

/// Builds `adhsmm` and writes the problems of [`cli_timings`] (once for
/// all the runs).
fn cli_problems(root: &Path, cargo: &str) -> Result<CliProblems, String> {
    crate::status(Command::new(cargo).current_dir(root).args([
        "build",
        "--release",
        "-p",
        "adhsmm-cli",
    ]))?;
    let dir = root.join("target/xtask-bench");
    let (fmodel, obs) = forward_problem(&dir, 9, 20_000)?;
    let (rmodel, states) = crate::write_problem(&dir, 100_000)?;
    let cmodel = crate::write_model(&dir, true)?;
    Ok(CliProblems {
        bin: root.join("target/release/adhsmm"),
        fmodel,
        obs,
        rmodel,
        states,
        cmodel,
    })
}

/// `adhsmm forward` (K = 9, T = 20 000, 6-D observations) and `adhsmm
/// retrieve` (T = 10^5, D = 3, nb_deriv = 3; axes independent, and
/// coupled): whole process, output to a pipe, best of 5.
fn cli_timings(p: &CliProblems) -> Result<Vec<Row>, String> {
    let CliProblems {
        bin,
        fmodel,
        obs,
        rmodel,
        states,
        cmodel,
    } = p;
    let time = |args: &[&std::ffi::OsStr]| -> Result<f64, String> {
        let mut best = f64::INFINITY;
        for _ in 0..5 {
            let t0 = Instant::now();
            crate::status(Command::new(bin).args(args).stdout(Stdio::null()))?;
            best = best.min(t0.elapsed().as_secs_f64());
        }
        Ok(best)
    };
    let os = |s: &'static str| std::ffi::OsStr::new(s);
    let forward = time(&[
        os("forward"),
        os("--model"),
        fmodel.as_os_str(),
        os("--obs"),
        obs.as_os_str(),
    ])?;
    let retrieve = time(&[
        os("retrieve"),
        os("--model"),
        rmodel.as_os_str(),
        os("--states"),
        states.as_os_str(),
    ])?;
    let coupled = time(&[
        os("retrieve"),
        os("--model"),
        cmodel.as_os_str(),
        os("--states"),
        states.as_os_str(),
    ])?;
    let row = |operation: &str, size: f64, s: f64| Row {
        operation: operation.into(),
        variant: "adhsmm".into(),
        size,
        median_s: s,
        steps: size,
    };
    let retrieve_op = "process: adhsmm retrieve D=3, nb_deriv=3, CSV in and out (best of 5)";
    Ok(vec![
        row(
            "process: adhsmm forward K=9, 6-D observations, CSV in and out (best of 5)",
            20_000.0,
            forward,
        ),
        row(retrieve_op, 100_000.0, retrieve),
        Row {
            variant: "adhsmm, coupled axes".into(),
            ..row(retrieve_op, 100_000.0, coupled)
        },
    ])
}

/// `t ~ size^p`: least-squares `p` over the sizes of one variant.
fn exponent(rows: &[&Row]) -> Option<f64> {
    if rows.len() < 2 {
        return None;
    }
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| (r.size.ln(), r.median_s.ln()))
        .collect();
    let n = pts.len() as f64;
    let (mx, my) = pts
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
    let sxx: f64 = pts.iter().map(|(x, _)| (x - mx) * (x - mx)).sum();
    let sxy: f64 = pts.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

fn duration(s: f64) -> String {
    match s {
        s if s >= 1.0 => format!("{s:.3} s"),
        s if s >= 1e-3 => format!("{:.3} ms", s * 1e3),
        s if s >= 1e-6 => format!("{:.3} µs", s * 1e6),
        s => format!("{:.1} ns", s * 1e9),
    }
}

/// The markdown table: operation, size, median, per step, exponent,
/// baseline per step / ours per step (at the baseline's nearest size).
fn summary(rows: &[Row]) -> String {
    let mut out = String::from(
        "| operation | variant | size | median | per step | exponent | baseline / this |\n\
         | --- | --- | ---: | ---: | ---: | ---: | ---: |\n",
    );
    for (i, r) in rows.iter().enumerate() {
        let same = |v: &str| -> Vec<&Row> {
            rows.iter()
                .filter(|o| o.operation == r.operation && o.variant == v)
                .collect()
        };
        let peers = same(&r.variant);
        let first = rows[..i]
            .iter()
            .all(|o| o.operation != r.operation || o.variant != r.variant);
        let exp = match exponent(&peers) {
            Some(p) if first => format!("{p:.2}"),
            _ => String::new(),
        };
        let ratio = if r.variant == "baseline" {
            String::new()
        } else {
            same("baseline")
                .into_iter()
                .min_by(|a, b| {
                    let d = |o: &Row| (o.size.ln() - r.size.ln()).abs();
                    d(a).total_cmp(&d(b))
                })
                .map(|b| format!("{:.1}x", b.per_step() / r.per_step()))
                .unwrap_or_default()
        };
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {exp} | {ratio} |",
            r.operation,
            r.variant,
            r.size,
            duration(r.median_s),
            duration(r.per_step()),
        );
    }
    out
}

/// CPU model and core count, for docs/speed.md.
fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!(
        "Machine: {cpu}, {cores} cores available; criterion medians, quick mode ({})",
        QUICK.join(" ")
    )
}

/// A K-state cycle over 6-D observations (D = 3, nb_deriv = 2), lognormal
/// durations with dmax = 100, and `steps` observation rows.
fn forward_problem(dir: &Path, k: usize, steps: usize) -> Result<(PathBuf, PathBuf), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let e = 6;
    let list = |v: Vec<String>| v.join(",");
    let emissions: Vec<String> = (0..k)
        .map(|i| {
            let mean = list(
                (0..e)
                    .map(|j| format!("{}", 0.1 * (i + j) as f64))
                    .collect(),
            );
            let cov = list(
                (0..e)
                    .map(|r| {
                        let row = (0..e).map(|c| if r == c { "0.3" } else { "0" }.to_string());
                        format!("[{}]", list(row.collect()))
                    })
                    .collect(),
            );
            format!("{{\"mean\":[{mean}],\"cov\":[{cov}]}}")
        })
        .collect();
    let one_hot = |i: usize| list((0..k).map(|j| u8::from(j == i).to_string()).collect());
    let transition = list(
        (0..k)
            .map(|i| format!("[{}]", one_hot((i + 1) % k)))
            .collect(),
    );
    let duration = format!(
        "{{\"type\":\"lognormal\",\"mu\":{},\"var\":0.12}}",
        50f64.ln()
    );
    let model = format!(
        "{{\"format\":\"adhsmm/1\",\"nb_deriv\":2,\"dt\":0.04,\"prior\":[{}],\
         \"transition\":[{transition}],\"emissions\":[{}],\"durations\":[{}]}}",
        one_hot(0),
        list(emissions),
        list(vec![duration; k]),
    );
    let mpath = dir.join("forward_model.json");
    std::fs::write(&mpath, model).map_err(|e| e.to_string())?;
    let mut obs = String::from("x0,x1,x2,dx0,dx1,dx2\n");
    for t in 0..steps {
        let row: Vec<String> = (0..e)
            .map(|j| format!("{:?}", 0.5 * ((t as f64) * 0.01 + j as f64).sin() + 0.4))
            .collect();
        let _ = writeln!(obs, "{}", list(row));
    }
    let opath = dir.join(format!("obs_{steps}.csv"));
    std::fs::write(&opath, obs).map_err(|e| e.to_string())?;
    Ok((mpath, opath))
}

#[cfg(test)]
mod tests {
    use super::{keep_best, Row};

    fn row(variant: &str, size: f64, median_s: f64) -> Row {
        Row {
            operation: "op".into(),
            variant: variant.into(),
            size,
            median_s,
            steps: size,
        }
    }

    /// Each row keeps its least median over the runs; rows of one run only
    /// are kept too.
    #[test]
    fn the_best_of_the_runs_is_kept_row_by_row() {
        let mut best = Vec::new();
        keep_best(&mut best, vec![row("a", 1.0, 3.0), row("a", 2.0, 5.0)]);
        keep_best(
            &mut best,
            vec![row("a", 1.0, 4.0), row("a", 2.0, 2.0), row("b", 1.0, 1.0)],
        );
        let got: Vec<(String, f64, f64)> = best
            .iter()
            .map(|r| (r.variant.clone(), r.size, r.median_s))
            .collect();
        assert_eq!(
            got,
            [
                ("a".into(), 1.0, 3.0),
                ("a".into(), 2.0, 2.0),
                ("b".into(), 1.0, 1.0)
            ]
        );
    }
}
