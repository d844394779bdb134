//! A seeded fuzz of the `adhsmm` binary's readers: model files, CSV files
//! and `fit`'s demonstrations, mutated (extreme numbers, bytes, repeated
//! keys, sizes just around the memory budget) and run under an
//! address-space limit of the budget plus [`ADDRESS_SPACE_MARGIN_MIB`].
//!
//! A case passes when the binary exits 0 or 2 within [`CASE_TIMEOUT`],
//! prints only finite numbers, and on exit 2 says one line without a
//! panic. Anything else is a finding, kept with its files and command line.
//! `cargo xtask fuzz` runs it for minutes; `cli/tests/fuzz.rs` runs a
//! seeded slice in CI.

use gauss::Rng;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// The memory budget the cases run under (`ADHSMM_MEMORY_MB`), in MiB.
pub const BUDGET_MIB: u64 = 64;

/// Address space the binary may use beyond the budget: its code, stacks
/// and allocator arenas (a fit's threads reserve 64 MiB each).
pub const ADDRESS_SPACE_MARGIN_MIB: u64 = 320;

/// Longest a case may run.
pub const CASE_TIMEOUT: Duration = Duration::from_secs(60);

/// Two states, D = 1; the second state's duration reads one input.
pub const MODEL: &str = r#"{"format": "adhsmm/1", "nb_deriv": 1, "dt": 0.04,
  "prior": [1.0, 0.0], "transition": [[0.0, 1.0], [0.0, 0.0]],
  "emissions": [{"mean": [0.5], "cov": [[0.1]]}, {"mean": [1.0], "cov": [[0.1]]}],
  "durations": [{"type": "lognormal", "mu": 2.3, "var": 0.05},
    {"type": "gmm", "input_dim": 1, "weights": [1.0],
     "means": [[12.5, 2.1]], "covs": [[[0.4, 0.02], [0.02, 0.03]]],
     "learned_range": {"log_d": [1.8, 2.4], "input": [[11.0, 14.0]]}}]}"#;

/// Three states, D = 1: state 0 then 1 or 2, the branch a softmax of the
/// input (`transition_input`, conventions "Input-dependent transitions").
pub const BRANCHING_MODEL: &str = r#"{"format": "adhsmm/1", "nb_deriv": 1, "dt": 0.04,
  "prior": [1.0, 0.0, 0.0], "transition": [[0.0, 0.5, 0.5], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
  "emissions": [{"mean": [0.5], "cov": [[0.1]]}, {"mean": [1.0], "cov": [[0.1]]},
    {"mean": [0.0], "cov": [[0.1]]}],
  "durations": [{"type": "lognormal", "mu": 2.3, "var": 0.05},
    {"type": "lognormal", "mu": 2.0, "var": 0.05}, {"type": "lognormal", "mu": 2.0, "var": 0.05}],
  "transition_input": {"inputs": [0],
    "weights": [[[0.0], [3.0], [-3.0]], [[0.0], [0.0], [0.0]], [[0.0], [0.0], [0.0]]],
    "bias": [[0.0, 0.2, -0.2], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]}}"#;

/// Two states, D = 1, task-parameterised: each state one Gaussian per
/// frame (conventions, "Task parameters"), frames read by `--frames`.
pub const TP_MODEL: &str = r#"{"format": "adhsmm/1", "nb_deriv": 1, "dt": 0.04,
  "prior": [1.0, 0.0], "transition": [[0.0, 1.0], [0.0, 0.0]],
  "emissions": [{"frames": [{"mean": [0.0], "cov": [[0.01]]}, {"mean": [-0.5], "cov": [[1.0]]}]},
    {"frames": [{"mean": [0.5], "cov": [[1.0]]}, {"mean": [0.0], "cov": [[0.01]]}]}],
  "durations": [{"type": "lognormal", "mu": 2.3, "var": 0.05},
    {"type": "gmm", "input_dim": 1, "weights": [1.0],
     "means": [[12.5, 2.1]], "covs": [[[0.4, 0.02], [0.02, 0.03]]]}]}"#;

/// Numbers a hostile file might hold.
pub const EXTREMES: [&str; 18] = [
    "1e308",
    "-1e308",
    "0",
    "-0",
    "5e-324",
    "1e-320",
    "1e400",
    "-1e400",
    "2.0",
    "-1",
    "1",
    "3",
    "18446744073709551616",
    "9007199254740993",
    "NaN",
    "inf",
    "\"1\"",
    "1e-200",
];

/// Bytes a mutation inserts.
const BYTES: &[u8] = b"0123456789-+.eE,[]{}\": \nx\r\xff";

/// What a run of the fuzz found.
#[derive(Debug, Default)]
pub struct Report {
    /// Cases run.
    pub cases: usize,
    /// Cases that exited 0.
    pub accepted: usize,
    /// Cases refused with one line and exit 2.
    pub refused: usize,
    /// What failed, each with the folder holding its files.
    pub findings: Vec<(String, PathBuf)>,
}

/// Runs cases drawn from `seed` with the binary `adhsmm` in `scratch`
/// until `cases` cases or `time` have passed, whichever comes first.
///
/// # Errors
/// A scratch folder or file that cannot be written.
pub fn run(
    adhsmm: &Path,
    scratch: &Path,
    seed: u64,
    cases: usize,
    time: Duration,
) -> Result<Report, String> {
    let mut rng = Rng::new(seed);
    let mut report = Report::default();
    let start = Instant::now();
    while report.cases < cases && start.elapsed() < time {
        let dir = scratch.join(format!("case-{}", report.cases));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let args = draw_case(&mut rng, &dir)?;
        report.cases += 1;
        match check(adhsmm, &args, &dir) {
            Ok(true) => report.accepted += 1,
            Ok(false) => report.refused += 1,
            Err(finding) => {
                std::fs::write(dir.join("command"), args.join(" "))
                    .map_err(|e| format!("{}: {e}", dir.display()))?;
                report.findings.push((finding, dir));
                continue;
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    Ok(report)
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> Result<String, String> {
    let path = dir.join(name);
    std::fs::write(&path, bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(path.to_string_lossy().into_owned())
}

/// Writes one case's files into `dir`; its command line.
fn draw_case(rng: &mut Rng, dir: &Path) -> Result<Vec<String>, String> {
    let (text, tp) = model_text(rng);
    let model = write(dir, "m.json", &text)?;
    let inputs = write(dir, "u.csv", &csv(rng, "u", "12.5", 3))?;
    let obs = write(dir, "o.csv", &csv(rng, "x", "0.6", 3))?;
    let states = write(dir, "s.csv", &csv(rng, "s", "1", 3))?;
    let frames = write(dir, "f.csv", &frames_text(rng))?;
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    let mut args = match rng.below(9) {
        0 => s(&["durations", "--model", &model, "--input", &inputs]),
        1 => s(&[
            "forward", "--model", &model, "--obs", &obs, "--input", &inputs,
        ]),
        2 => s(&[
            "forward", "--model", &model, "--steps", "50", "--input", &inputs,
        ]),
        3 => s(&["reproduce", "--model", &model, "--input", &inputs]),
        4 => s(&["retrieve", "--model", &model, "--states", &states]),
        5 => s(&["lqr", "--model", &model, "--states", &states, "--r", "0.1"]),
        6 | 7 => {
            let demo = write(dir, "d.csv", &demo_text(rng))?;
            let command = ["score", "decode"][rng.below(2)];
            let mut args = s(&[command, "--model", &model, "--input-cols", "u", &demo]);
            if rng.below(2) == 0 {
                args.push("--prefix".into());
            }
            args
        }
        _ => {
            let demo = write(dir, "d.csv", &demo_text(rng))?;
            let out = dir.join("fit.json").to_string_lossy().into_owned();
            let states = ["2", "3", "auto:1-6"][rng.below(3)];
            s(&[
                "fit",
                "--states",
                states,
                "--nb-deriv",
                "2",
                "--dt",
                "0.1",
                "--input-cols",
                "u",
                "--out",
                &out,
                &demo,
            ])
        }
    };
    // A task-parameterised model needs frames (mostly given), the others
    // refuse them (sometimes given).
    let given = if tp {
        rng.below(4) != 0
    } else {
        rng.below(8) == 0
    };
    if given && ["forward", "reproduce", "retrieve", "lqr"].contains(&args[0].as_str()) {
        args.extend(s(&["--frames", &frames]));
    }
    Ok(args)
}

/// The model text, mutated one way or another (or left valid), and
/// whether it is [`TP_MODEL`]'s.
fn model_text(rng: &mut Rng) -> (Vec<u8>, bool) {
    let pick = rng.below(3);
    (model_bytes(rng, pick), pick == 2)
}

fn model_bytes(rng: &mut Rng, pick: usize) -> Vec<u8> {
    let mut text = [MODEL, BRANCHING_MODEL, TP_MODEL][pick].to_string();
    match rng.below(6) {
        0 => {}
        1 => {
            for _ in 0..1 + rng.below(3) {
                text = swap_number(&text, rng.below(64), EXTREMES[rng.below(EXTREMES.len())]);
            }
        }
        2 => return mutate_bytes(rng, text.into_bytes()),
        3 => {
            // A key given twice, at the top or in an emission.
            let key = [r#""dt": 0.04,"#, r#""mean": [0.5],"#][rng.below(2)];
            text = text.replacen(key, &format!("{key} {key}"), 1);
        }
        4 => {
            // A prior of n values around what the budget lets be parsed.
            let n = around(rng, (BUDGET_MIB << 20) / 96);
            text = text.replacen("[1.0, 0.0]", &format!("[{}]", vec!["0"; n].join(",")), 1);
        }
        _ => {
            let cut = rng.below(text.len());
            text.truncate(cut);
        }
    }
    text.into_bytes()
}

/// A one-column CSV file of `rows` rows of `value`, mutated: extreme or
/// malformed fields, blank lines, a byte order mark, CRLF, or a size just
/// around the budget.
fn csv(rng: &mut Rng, header: &str, value: &str, rows: usize) -> Vec<u8> {
    let rows = if rng.below(8) == 0 {
        around(rng, (BUDGET_MIB << 20) / 62)
    } else {
        rows
    };
    let mut text = format!("{header}\n{}", format!("{value}\n").repeat(rows));
    match rng.below(5) {
        0 | 1 => {}
        2 => {
            let field = [
                "nan", "inf", "1e309", "-0", "", "1e-320", "0x10", "1,2", "1e400",
            ];
            let line = format!("{}\n", field[rng.below(field.len())]);
            let at = text.find('\n').map_or(0, |p| p + 1);
            text.insert_str(at, &line);
        }
        3 => text = text.replace('\n', "\r\n"),
        _ => return mutate_bytes(rng, text.into_bytes()),
    }
    text.into_bytes()
}

/// A demonstration of `x, u`: a ramp with a plateau, 20-200 rows, maybe
/// with a mutated field.
fn demo_text(rng: &mut Rng) -> Vec<u8> {
    let rows = 20 + rng.below(180);
    let mut text = String::from("x,u\n");
    for t in 0..rows {
        let x = (t as f64 / rows as f64 * 3.0).min(2.0) + 0.01 * rng.normal();
        text.push_str(&format!("{x},{}\n", 12.0 + rng.uniform()));
    }
    if rng.below(3) == 0 {
        let at = text.find('\n').map_or(0, |p| p + 1);
        text.insert_str(at, &format!("{},1\n", EXTREMES[rng.below(EXTREMES.len())]));
    }
    text.into_bytes()
}

/// The frames of [`TP_MODEL`] (D = 1, P = 2): one row, or one a step,
/// maybe with an extreme or singular value, or mutated bytes.
fn frames_text(rng: &mut Rng) -> Vec<u8> {
    let mut text = String::from("f0_b0,f0_a00,f1_b0,f1_a00\n");
    for _ in 0..[1, 3, 60][rng.below(3)] {
        text.push_str(&format!("0,1,{},{}\n", rng.uniform(), 0.5 + rng.uniform()));
    }
    match rng.below(4) {
        0 => {}
        1 => {
            text = text.replacen(
                "0,1,",
                &format!("0,{},", EXTREMES[rng.below(EXTREMES.len())]),
                1,
            )
        }
        2 => text = text.replacen("0,1,", "0,0,", 1),
        _ => return mutate_bytes(rng, text.into_bytes()),
    }
    text.into_bytes()
}

/// `n` scaled by a factor in [0.9, 1.1): sizes just under and over a limit.
fn around(rng: &mut Rng, n: u64) -> usize {
    (n as f64 * rng.uniform_in(0.9, 1.1)) as usize
}

/// A few bytes inserted, replaced or removed.
fn mutate_bytes(rng: &mut Rng, mut bytes: Vec<u8>) -> Vec<u8> {
    for _ in 0..1 + rng.below(5) {
        let at = rng.below(bytes.len() + 1);
        let b = BYTES[rng.below(BYTES.len())];
        match rng.below(3) {
            0 => bytes.insert(at, b),
            1 if at < bytes.len() => bytes[at] = b,
            _ if at < bytes.len() => {
                bytes.remove(at);
            }
            _ => {}
        }
    }
    bytes
}

/// Replaces the `n`-th number of `text` (mod their count) by `value`.
pub fn swap_number(text: &str, n: usize, value: &str) -> String {
    let bytes = text.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let starts = bytes[i].is_ascii_digit()
            || (bytes[i] == b'-' && bytes.get(i + 1).is_some_and(u8::is_ascii_digit));
        if starts && (i == 0 || !bytes[i - 1].is_ascii_alphanumeric()) {
            let start = i;
            i += 1;
            while i < bytes.len() && (bytes[i].is_ascii_digit() || b".eE+-".contains(&bytes[i])) {
                i += 1;
            }
            spans.push((start, i));
        } else {
            i += 1;
        }
    }
    let (a, b) = spans[n % spans.len()];
    format!("{}{value}{}", &text[..a], &text[b..])
}

/// Runs one case, its output to files in `dir` (a pipe left unread would
/// block a long output): `Ok(true)` accepted, `Ok(false)` refused as the
/// contract says, `Err` what broke it.
fn check(adhsmm: &Path, args: &[String], dir: &Path) -> Result<bool, String> {
    let limit_kib = (BUDGET_MIB + ADDRESS_SPACE_MARGIN_MIB) * 1024;
    let file = |name: &str| {
        std::fs::File::create(dir.join(name)).map_err(|e| format!("{}: {e}", dir.display()))
    };
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -v {limit_kib}; exec \"$0\" \"$@\""))
        .arg(adhsmm)
        .args(args)
        .env("ADHSMM_MEMORY_MB", BUDGET_MIB.to_string())
        .env("ADHSMM_WORK_MTERMS", "50")
        .env("ADHSMM_FIT_MTERMS", "200")
        .stdout(file("stdout")?)
        .stderr(file("stderr")?)
        .spawn()
        .map_err(|e| format!("cannot run {}: {e}", adhsmm.display()))?;
    let start = Instant::now();
    while child.try_wait().map_err(|e| e.to_string())?.is_none() {
        if start.elapsed() > CASE_TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!("still running after {CASE_TIMEOUT:?}"));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let status = child.wait().map_err(|e| e.to_string())?;
    let read = |name: &str| {
        std::fs::read(dir.join(name))
            .map(|b| String::from_utf8_lossy(&b).into_owned())
            .map_err(|e| format!("{}: {e}", dir.display()))
    };
    let (stdout, stderr) = (read("stdout")?, read("stderr")?);
    match status.code() {
        Some(0) => {
            // `score` prints -inf for a demonstration the model cannot
            // produce (conventions, "Scoring and decoding"); nothing prints NaN.
            let impossible = |f: &str| args[0] == "score" && f == "-inf";
            if let Some(bad) = stdout
                .lines()
                .skip(1)
                .flat_map(|l| l.split(','))
                .find(|f| !f.parse::<f64>().is_ok_and(f64::is_finite) && !impossible(f))
            {
                return Err(format!("exit 0 with {bad:?} on stdout"));
            }
            Ok(true)
        }
        Some(2) => {
            let lines = stderr.trim_end().lines().count();
            if lines != 1 || stderr.contains("panicked") || !stdout.is_empty() {
                return Err(format!(
                    "exit 2 with stderr {stderr:?} and {} bytes of stdout",
                    stdout.len()
                ));
            }
            // The estimates should have refused it first: a failed
            // allocation means the run took more than the budget and the margin.
            let memory = [
                "out of memory",
                "cannot reserve",
                "not fit in memory",
                "not enough memory",
            ];
            if memory.iter().any(|m| stderr.contains(m)) {
                return Err(format!("past the budget and its margin: {stderr:?}"));
            }
            Ok(false)
        }
        code => Err(format!(
            "exit {code:?} (a signal: an abort?), stderr {stderr:?}"
        )),
    }
}
