//! Hostile-user failures, each run on the built binary:
//! bounded time and memory, one-line messages that name the right field,
//! nothing written before the input is validated, and the judgement calls
//! docs/errors-and-budgets.md settles.

mod common;

use common::{adhsmm, adhsmm_env, adhsmm_within, assert_refused, scratch, write, Run};
use proptest::prelude::*;
use std::path::Path;
use std::time::{Duration, Instant};

/// Two states, D = 1, `nb_deriv` 1; `durations` is the JSON of both.
fn model(durations: &str) -> String {
    format!(
        r#"{{"format": "adhsmm/1", "nb_deriv": 1, "dt": 0.04,
  "prior": [1.0, 0.0], "transition": [[0.0, 1.0], [0.0, 0.0]],
  "emissions": [{{"mean": [0.5], "cov": [[0.1]]}}, {{"mean": [1.0], "cov": [[0.1]]}}],
  "durations": {durations}}}"#
    )
}

const LOGNORMAL: &str = r#"[{"type": "lognormal", "mu": 2.3, "var": 0.05},
    {"type": "lognormal", "mu": 1.5, "var": 0.05}]"#;

const GMM: &str = r#"[{"type": "lognormal", "mu": 2.3, "var": 0.05},
    {"type": "gmm", "input_dim": 1, "weights": [1.0],
     "means": [[12.5, 2.1]], "covs": [[[0.4, 0.02], [0.02, 0.03]]]}]"#;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Every message: one line, at most ~200 characters.
fn assert_short(run: &Run) {
    for line in run.stderr.lines() {
        assert!(line.chars().count() <= 200, "{} chars: {line}", line.len());
    }
    assert!(
        run.stderr.trim_end().lines().count() <= 1,
        "{:?}",
        run.stderr
    );
}

#[test]
fn huge_step_counts_are_refused_at_once_naming_the_budget() {
    let dir = scratch("robust-steps");
    let m = write(&dir, "m.json", &model(LOGNORMAL));
    let start = Instant::now();
    let run = adhsmm(["reproduce", "--model", s(&m), "--steps", "100000000"]);
    assert_refused(
        &run,
        "over the memory budget of 512 MiB (set ADHSMM_MEMORY_MB",
    );
    assert!(run.stdout.is_empty());
    let run = adhsmm(["forward", "--model", s(&m), "--steps", "100000000"]);
    assert_refused(&run, "memory budget");
    assert!(start.elapsed() < Duration::from_secs(5));
    // The budget is configurable: a smaller one refuses a smaller run.
    let run = adhsmm_env(
        ["reproduce", "--model", s(&m), "--steps", "100000"],
        &[("ADHSMM_MEMORY_MB", "1")],
    );
    assert_refused(&run, "over the memory budget of 1 MiB");
}

#[test]
fn one_step_takes_little_memory_whatever_dmax() {
    let dir = scratch("robust-history");
    // K = 6 states with dmax ~ 2.5e6, then ~ 10^12 and ~ 10^300: the filter
    // holds what the run reaches, not dmax (it once kept 10^7 steps).
    let k = 6;
    let row = |i: usize| {
        let r: Vec<&str> = (0..k)
            .map(|j| if j == i + 1 { "1.0" } else { "0.0" })
            .collect();
        format!("[{}]", r.join(", "))
    };
    for (mu, var) in [(13.73, 0.25), (27.0, 0.36), (690.0, 0.25)] {
        let duration = format!(r#"{{"type": "lognormal", "mu": {mu}, "var": {var}}}"#);
        let text = format!(
            r#"{{"format": "adhsmm/1", "nb_deriv": 1, "dt": 0.04, "prior": [1.0{}],
  "transition": [{}], "emissions": [{}], "durations": [{}]}}"#,
            ", 0.0".repeat(k - 1),
            (0..k).map(row).collect::<Vec<_>>().join(", "),
            vec![r#"{"mean": [0.0], "cov": [[0.1]]}"#; k].join(", "),
            vec![duration.as_str(); k].join(", "),
        );
        let m = write(&dir, &format!("m{mu}.json"), &text);
        let run = adhsmm_within(50, &[], &["forward", "--model", s(&m), "--steps", "1"]);
        assert_eq!(run.code, 0, "mu = {mu}: {}", run.stderr);
        assert_eq!(run.stdout, "h0,h1,h2,h3,h4,h5\n1.0,0.0,0.0,0.0,0.0,0.0\n");
        let run = adhsmm_within(50, &[], &["forward", "--model", s(&m), "--steps", "2000"]);
        assert_eq!(run.code, 0, "mu = {mu}: {}", run.stderr);
        assert_eq!(run.stdout.lines().count(), 2001);
    }
}

#[test]
fn a_huge_dmax_stops_within_the_work_budget() {
    let dir = scratch("robust-dmax");
    // The final state has dmax ~ 10^6 and a median of 3.6e5 steps.
    let m = write(
        &dir,
        "m.json",
        &model(
            r#"[{"type": "lognormal", "mu": 2.3, "var": 0.05},
                {"type": "lognormal", "mu": 12.8, "var": 0.25}]"#,
        ),
    );
    let start = Instant::now();
    let run = adhsmm_env(
        ["reproduce", "--model", s(&m)],
        &[("ADHSMM_WORK_MTERMS", "20")],
    );
    assert_refused(&run, "over the work budget of 20000000 duration terms");
    assert!(run.stderr.contains("ADHSMM_WORK_MTERMS"), "{}", run.stderr);
    assert!(start.elapsed() < Duration::from_secs(20));
    assert_short(&run);
    // A natural-end run was given no --steps to lower.
    assert!(!run.stderr.contains("--steps"), "{}", run.stderr);

    // The forward variable over as many steps as asked: the same budget.
    let start = Instant::now();
    let run = adhsmm_env(
        ["forward", "--model", s(&m), "--steps", "1000000"],
        &[("ADHSMM_WORK_MTERMS", "20")],
    );
    assert_refused(&run, "over the work budget of 20000000 duration terms");
    assert!(
        run.stderr
            .contains("run fewer steps or raise ADHSMM_WORK_MTERMS"),
        "{}",
        run.stderr
    );
    assert!(start.elapsed() < Duration::from_secs(20));

    // A dmax past usize is named as it is (exp(690 + 2 sqrt(0.05)) =
    // 7.2e299), not saturated at 1.8e19.
    let m = write(
        &dir,
        "m300.json",
        &model(
            r#"[{"type": "lognormal", "mu": 2.3, "var": 0.05},
                {"type": "lognormal", "mu": 690.0, "var": 0.05}]"#,
        ),
    );
    let run = adhsmm_env(
        ["reproduce", "--model", s(&m)],
        &[("ADHSMM_WORK_MTERMS", "1")],
    );
    assert_refused(&run, "(dmax up to 7.2013");
    assert!(run.stderr.contains("e299)"), "{}", run.stderr);
    assert_short(&run);
}

#[test]
fn a_natural_end_cut_at_the_step_cap_says_so() {
    let dir = scratch("robust-cap");
    // States 0 and 1 alternate for ever; the final state 2 is unreachable.
    let m = write(
        &dir,
        "m.json",
        r#"{"format": "adhsmm/1", "nb_deriv": 1, "dt": 0.04,
  "prior": [1.0, 0.0, 0.0], "transition": [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
  "emissions": [{"mean": [0.5], "cov": [[0.1]]}, {"mean": [1.0], "cov": [[0.1]]},
                {"mean": [2.0], "cov": [[0.1]]}],
  "durations": [{"type": "lognormal", "mu": 1.0, "var": 0.01},
    {"type": "lognormal", "mu": 1.0, "var": 0.01}, {"type": "lognormal", "mu": 1.0, "var": 0.01}]}"#,
    );
    let run = adhsmm(["reproduce", "--model", s(&m)]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_eq!(run.stdout.lines().count(), 100_001);
    assert!(
        run.stderr.contains("no natural end within 100000 steps"),
        "{}",
        run.stderr
    );
    assert_short(&run);
}

#[test]
fn devices_and_huge_files_are_not_read_without_bound() {
    let dir = scratch("robust-files");
    let states = write(&dir, "s.csv", "s\n0\n1\n");
    let start = Instant::now();
    let run = adhsmm(["retrieve", "--model", "/dev/zero", "--states", s(&states)]);
    assert_refused(&run, "/dev/zero: larger than the 256 MiB a file may have");
    assert!(start.elapsed() < Duration::from_secs(10));
    // 2*10^7 rows: refused before the rows are stored.
    let m = write(&dir, "m.json", &model(LOGNORMAL));
    let big = dir.join("big.csv");
    std::fs::write(&big, format!("s\n{}", "0\n".repeat(20_000_000))).unwrap();
    let run = adhsmm(["retrieve", "--model", s(&m), "--states", s(&big)]);
    assert_refused(&run, "(20000001 lines) needs about");
    std::fs::remove_file(&big).unwrap();
}

#[test]
fn messages_are_one_short_line_naming_the_right_field() {
    let dir = scratch("robust-messages");
    let states = write(&dir, "s.csv", "s\n0\n1\n");
    // A newline in a path is escaped.
    let run = adhsmm(["retrieve", "--model", "a\nb.json", "--states", s(&states)]);
    assert_refused(&run, "a\\nb.json");
    // A mean of 1e308 is the mean's fault, not the covariance's.
    let m = write(
        &dir,
        "mean.json",
        &model(LOGNORMAL).replace("[0.5]", "[1e308]"),
    );
    let run = adhsmm(["retrieve", "--model", s(&m), "--states", s(&states)]);
    assert_refused(&run, "emissions[0].mean: too large for its covariance");
    // dt = 1e300 is valid, and makes B overflow.
    let m = write(&dir, "dt.json", &model(LOGNORMAL).replace("0.04", "1e300"));
    let run = adhsmm(["lqr", "--model", s(&m), "--states", s(&states), "--r", "1"]);
    assert_refused(&run, "dt = 1e300 makes B = [dt^2/2, dt] overflow");
    // An input of 1e300 to a GMM duration is named.
    let m = write(&dir, "gmm.json", &model(GMM));
    let u = write(&dir, "u.csv", "u\n1\n1e300\n");
    let run = adhsmm(["durations", "--model", s(&m), "--input", s(&u)]);
    assert_refused(&run, "u.csv row 3: state 1: input u = [1e300] is too far");
    // ... and nothing was written before the bad row was found.
    assert!(run.stdout.is_empty(), "{:?}", run.stdout);
    // An observation no emission can have is named, not blamed on dmax.
    let obs = write(&dir, "obs.csv", "x0\n0.5\n1e300\n");
    let m = write(&dir, "ok.json", &model(LOGNORMAL));
    let run = adhsmm(["forward", "--model", s(&m), "--obs", s(&obs)]);
    assert_refused(
        &run,
        "obs.csv line 3: zero density under every state's emission",
    );
    // A valid but huge log-duration mean is said to overflow, in short.
    let m = write(
        &dir,
        "mu.json",
        &model(LOGNORMAL).replace("\"mu\": 2.3", "\"mu\": 1e300"),
    );
    let run = adhsmm(["durations", "--model", s(&m), "--input", s(&u)]);
    assert_refused(
        &run,
        "durations[0]: maximum duration exp(1e300) overflows an f64",
    );
    // A 5 KB field is shortened with its length.
    let long = "x".repeat(5000);
    let m = write(
        &dir,
        "long.json",
        &model(LOGNORMAL).replace("adhsmm/1", &long),
    );
    let run = adhsmm(["retrieve", "--model", s(&m), "--states", s(&states)]);
    assert_refused(&run, "characters)");
    assert_short(&run);
}

#[test]
fn the_dare_solves_every_positive_r() {
    let dir = scratch("robust-dare");
    let m = write(&dir, "m.json", &model(LOGNORMAL));
    let states = write(&dir, "s.csv", "s\n0\n1\n");
    let cases = [
        ("1e-16", "1"),
        ("1e-100", "1"),
        ("1e100", "1"),
        ("1e300", "1"),
    ];
    let scales = [("1", "1e-300"), ("1", "1e300"), ("1", "1.7e308")];
    for (r, scale) in cases.into_iter().chain(scales) {
        let args = ["--states", s(&states), "--r", r, "--scale", scale];
        let run = adhsmm([&["lqr", "--model", s(&m)][..], &args].concat());
        assert_eq!(run.code, 0, "--r {r} --scale {scale}: {}", run.stderr);
        let (_, rows) = common::parse_csv(&run.stdout);
        assert!(
            rows.iter().flatten().all(|k| k.is_finite() && *k > 0.0),
            "--r {r}: {rows:?}"
        );
    }
}

#[test]
fn judgement_calls_are_settled() {
    let dir = scratch("robust-judgement");
    let m = write(&dir, "m.json", &model(LOGNORMAL));
    // A negative count is an invalid value, not an unknown flag.
    let run = adhsmm(["forward", "--model", s(&m), "--steps", "-1"]);
    assert_refused(&run, "invalid value '-1' for '--steps");
    // A value starting with '-' is the option's value, not a flag; a
    // scale that makes the covariance underflow is refused.
    let states = write(&dir, "s.csv", "s\n0\n1\n");
    let retrieve = |scale: &str| {
        let args = ["--states", s(&states), "--scale", scale];
        adhsmm([&["retrieve", "--model", s(&m)][..], &args].concat())
    };
    assert_refused(&retrieve("-inf"), "scale: must be finite and > 0, got -inf");
    assert_refused(
        &retrieve("5e-324"),
        "position covariance of step 0 underflow",
    );
    // No arguments: one line.
    let run = adhsmm(Vec::<&str>::new());
    assert_refused(&run, "no command");
    // A UTF-8 byte order mark is skipped, in CSV and JSON alike.
    let bom_states = write(&dir, "bom.csv", "\u{feff}s\n0\n1\n");
    let bom_model = write(&dir, "bom.json", &format!("\u{feff}{}", model(LOGNORMAL)));
    let run = adhsmm([
        "retrieve",
        "--model",
        s(&bom_model),
        "--states",
        s(&bom_states),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    // "nb_deriv": 2.0 is not an integer.
    let m2 = write(
        &dir,
        "nb.json",
        &model(LOGNORMAL).replace("\"nb_deriv\": 1", "\"nb_deriv\": 1.0"),
    );
    let run = adhsmm(["retrieve", "--model", s(&m2), "--states", s(&bom_states)]);
    assert_refused(&run, "nb_deriv: expected a non-negative integer");
    // A state file without its header would lose a row: refused.
    let bare = write(&dir, "bare.csv", "0\n1\n");
    let run = adhsmm(["retrieve", "--model", s(&m), "--states", s(&bare)]);
    assert_refused(&run, "the header is all numbers");
    // fit: --out among the demos, repeated input columns, differing headers.
    let demo = |name: &str, header: &str| {
        let rows: String = (0..40)
            .map(|t| format!("{},{}\n", (t as f64 * 0.1).sin(), t as f64 * 0.05))
            .collect();
        write(&dir, name, &format!("{header}\n{rows}"))
    };
    let (d1, d2, d3) = (
        demo("d1.csv", "x0,u0"),
        demo("d2.csv", "x0,u0"),
        demo("d3.csv", "u0,x0"),
    );
    let fit = |out: &Path, extra: &[&str], demos: &[&Path]| {
        let mut args = vec![
            "fit",
            "--states",
            "2",
            "--nb-deriv",
            "2",
            "--dt",
            "0.04",
            "--out",
            s(out),
        ];
        args.extend_from_slice(extra);
        args.extend(demos.iter().map(|p| s(p)));
        adhsmm(args)
    };
    let before = std::fs::read(&d1).unwrap();
    let run = fit(&d1, &["--input-cols", "u0"], &[&d1, &d2]);
    assert_refused(&run, "is one of the demonstrations");
    assert_eq!(std::fs::read(&d1).unwrap(), before);
    let out = dir.join("out.json");
    let run = fit(&out, &["--input-cols", "u0,u0"], &[&d1, &d2]);
    assert_refused(&run, "given twice");
    let run = fit(&out, &["--input-cols", "u0"], &[&d1, &d3]);
    assert_refused(&run, "differ from those of");
    // A dt that makes the velocities' covariance underflow is said so.
    let run = adhsmm([
        "fit",
        "--states",
        "2",
        "--nb-deriv",
        "2",
        "--dt",
        "1e300",
        "--out",
        s(&out),
        s(&d1),
    ]);
    assert_refused(
        &run,
        "--dt 1e300 with --nb-deriv 2 puts dt^2 = inf out of range",
    );
    let run = fit(&out, &["--input-cols", "u0"], &[&d1, &d2]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(out.exists());
    let leftovers = std::fs::read_dir(&dir)
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .contains(".tmp-")
        })
        .count();
    assert_eq!(leftovers, 0);
}

/// Demonstrations `u,x` of a 1-D reach whose middle hold lasts about
/// `10 + 10 u` steps, for u in [0.5, 2.5]; and the model `fit` learns from them.
fn reach_model(dir: &Path) -> std::path::PathBuf {
    let mut paths = Vec::new();
    for (n, u) in [0.5, 1.0, 1.5, 2.0, 2.5, 0.8].into_iter().enumerate() {
        let hold = (10.0 + 10.0 * u) as usize + n % 2;
        let ramp = |a: f64, t: usize| a + t as f64 / 11.0;
        let x: Vec<f64> = (0..12)
            .map(|t| ramp(0.0, t))
            .chain(std::iter::repeat_n(1.0, hold))
            .chain((0..12).map(|t| ramp(1.0, t)))
            .enumerate()
            .map(|(t, x)| x + 0.002 * ((t * 7 + n) as f64).sin())
            .collect();
        let body: String = x.iter().map(|x| format!("{u:?},{x:?}\n")).collect();
        paths.push(write(dir, &format!("r{n}.csv"), &format!("u,x\n{body}")));
    }
    let out = dir.join("reach.json");
    let mut args = vec!["fit", "--states", "3", "--nb-deriv", "2", "--dt", "0.04"];
    args.extend(["--input-cols", "u", "--seed", "5", "--out", s(&out)]);
    args.extend(paths.iter().map(|p| s(p)));
    let run = adhsmm(args);
    assert_eq!(run.code, 0, "{}", run.stderr);
    out
}

#[test]
fn durations_stay_within_what_was_learned() {
    let dir = scratch("robust-learned-range");
    let m = reach_model(&dir);
    let text = std::fs::read_to_string(&m).unwrap();
    assert_eq!(text.matches("\"learned_range\"").count(), 3, "{text}");
    // Far outside the learned u in [0.5, 2.5]: the durations are those of
    // u clamped to the range +- 50 % of its width, and stderr says so once.
    let far = write(&dir, "far.csv", "u\n1000\n");
    let edge = write(&dir, "edge.csv", "u\n3.5\n");
    let start = Instant::now();
    let run = adhsmm(["reproduce", "--model", s(&m), "--input", s(&far)]);
    assert!(start.elapsed() < Duration::from_secs(10));
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_eq!(
        run.stderr,
        "adhsmm reproduce: far.csv row 2: u = 1000.0 is outside [0.5, 2.5], learned by state 0; \
         durations clamp inputs to learned ranges +- 50% of their width\n"
    );
    assert_short(&run);
    let at_edge = adhsmm(["reproduce", "--model", s(&m), "--input", s(&edge)]);
    assert_eq!((at_edge.code, at_edge.stderr.as_str()), (0, ""));
    assert_eq!(run.stdout, at_edge.stdout);
    for command in ["durations", "forward"] {
        let many = write(&dir, "many.csv", "u\n1.0\n-1e300\n2000\n");
        let run = adhsmm([command, "--model", s(&m), "--input", s(&many)]);
        assert_eq!(run.code, 0, "{}", run.stderr);
        let note = format!("adhsmm {command}: many.csv row 3: u = -1e300 is outside [0.5, 2.5]");
        assert!(run.stderr.starts_with(&note), "{}", run.stderr);
        assert_short(&run);
    }
    // The same model without the field: GMR extrapolates log d linearly.
    let bare = write(
        &dir,
        "bare.json",
        &serde_json::to_string(&{
            let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
            for d in v["durations"].as_array_mut().unwrap() {
                d.as_object_mut().unwrap().remove("learned_range");
            }
            v
        })
        .unwrap(),
    );
    let (run, clamped) = (
        adhsmm(["durations", "--model", s(&bare), "--input", s(&far)]),
        adhsmm(["durations", "--model", s(&m), "--input", s(&far)]),
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
    let dmax = |r: &Run| {
        let (_, rows) = common::parse_csv(&r.stdout);
        rows.iter().map(|r| r[4]).fold(0.0, f64::max)
    };
    assert!(
        dmax(&run) > 1e9 && dmax(&clamped) < 1e3,
        "{} {}",
        dmax(&run),
        dmax(&clamped)
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    /// `fit` on arbitrary small numeric data: exit 0 or 2, never a panic,
    /// one short line on error, and a model file without NaN that loads.
    #[test]
    fn fit_on_arbitrary_small_data_never_panics_nor_writes_nan(
        demos in proptest::collection::vec(
            proptest::collection::vec((-1e6f64..1e6, prop_oneof![Just(0.0), -1e3f64..1e3]), 1..30),
            1..4,
        ),
        states in 1usize..4,
        nb_deriv in 1usize..4,
        with_input in any::<bool>(),
    ) {
        let dir = scratch("robust-fuzz-fit");
        let mut paths = Vec::new();
        for (i, rows) in demos.iter().enumerate() {
            let body: String = rows.iter().map(|(x, u)| format!("{x:?},{u:?}\n")).collect();
            paths.push(write(&dir, &format!("d{i}.csv"), &format!("x0,u0\n{body}")));
        }
        let out = dir.join("m.json");
        let (k, nb) = (states.to_string(), nb_deriv.to_string());
        let mut args = vec!["fit", "--states", &k, "--nb-deriv", &nb, "--dt", "0.04", "--out", s(&out)];
        if with_input {
            args.extend(["--input-cols", "u0"]);
        }
        args.extend(paths.iter().map(|p| s(p)));
        let run = adhsmm(args);
        prop_assert!(run.code == 0 || run.code == 2, "{}", run.stderr);
        prop_assert!(!run.stderr.contains("panicked"), "{}", run.stderr);
        if run.code == 2 {
            assert_short(&run);
            prop_assert!(!out.exists());
        } else {
            let text = std::fs::read_to_string(&out).unwrap();
            prop_assert!(!text.contains("NaN") && !text.contains("inf"), "{text}");
            let u = write(&dir, "u.csv", "u0\n0.5\n");
            let run = adhsmm(["reproduce", "--model", s(&out), "--input", s(&u), "--steps", "5"]);
            prop_assert!(run.code == 0 || run.code == 2, "{}", run.stderr);
            prop_assert!(!run.stderr.contains("panicked"), "{}", run.stderr);
        }
    }
}

#[test]
fn an_unwritable_stderr_leaves_the_exit_code_as_it_is() {
    let full = std::path::Path::new("/dev/full");
    if !full.exists() {
        return;
    }
    let dir = scratch("robust-stderr");
    let m = write(&dir, "m.json", &model(LOGNORMAL));
    use std::process::Command;
    let with_stderr = |args: &[&str]| {
        let err = std::fs::OpenOptions::new()
            .write(true)
            .open(full)
            .expect("/dev/full");
        Command::new(env!("CARGO_BIN_EXE_adhsmm"))
            .args(args)
            .stderr(err)
            .stdout(std::process::Stdio::null())
            .status()
            .expect("adhsmm runs")
            .code()
    };
    // An error: its line cannot be written, the exit code is still 2.
    assert_eq!(
        with_stderr(&["forward", "--model", "no-such-model.json", "--steps", "3"]),
        Some(2)
    );
    assert_eq!(
        with_stderr(&["forward", "--model", s(&m), "--steps", "3"]),
        Some(0)
    );
    // A fit whose summary line cannot be written still succeeds.
    let rows: String = (0..40)
        .map(|t| format!("{}\n", f64::from(t / 20) + 0.01 * f64::from(t % 3)))
        .collect();
    let demo = write(&dir, "demo.csv", &format!("x\n{rows}"));
    let out = dir.join("fitted.json");
    let fit = [
        "fit",
        "--states",
        "2",
        "--nb-deriv",
        "1",
        "--dt",
        "0.1",
        "--out",
        s(&out),
        s(&demo),
    ];
    assert_eq!(with_stderr(&fit), Some(0));
    assert!(out.exists());
}

#[test]
fn budget_variables_and_ignored_options_are_refused_not_let_pass() {
    let dir = scratch("robust-variables");
    let m = write(&dir, "m.json", &model(LOGNORMAL));
    let forward = ["forward", "--model", s(&m), "--steps", "3"];
    for (var, value) in [
        ("ADHSMM_MEMORY_MB", "abc"),
        ("ADHSMM_MEMORY_MB", "0"),
        ("ADHSMM_WORK_MTERMS", "-5"),
        ("ADHSMM_WORK_MTERMS", "1.5"),
    ] {
        let run = adhsmm_env(forward, &[(var, value)]);
        assert_refused(
            &run,
            &format!("{var}=\"{value}\": not a positive whole number"),
        );
    }
    assert_eq!(
        adhsmm_env(forward, &[("ADHSMM_WORK_MTERMS", " 7 ")]).code,
        0
    );
    let demo = write(&dir, "demo.csv", "x\n0\n0.1\n1\n1.1\n");
    let run = adhsmm([
        "fit",
        "--states",
        "2",
        "--nb-deriv",
        "1",
        "--dt",
        "0.1",
        "--duration-components",
        "2",
        "--out",
        s(&dir.join("o.json")),
        s(&demo),
    ]);
    assert_refused(&run, "--duration-components 2 needs --input-cols");
}
