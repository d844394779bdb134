//! Inputs built to exhaust the tools (issue 23, second robustness pass),
//! each run on the built binary under an address-space limit where the
//! case is about memory: a refusal (exit 2, one line) or a result, never an
//! abort, and memory checked before it is taken.

mod common;

use common::{adhsmm_env, adhsmm_within, assert_refused, scratch, write, Run};
use std::path::{Path, PathBuf};

/// Two states, D = 1; the second state's duration reads one input.
const MODEL: &str = r#"{"format": "adhsmm/1", "nb_deriv": 1, "dt": 0.04,
  "prior": [1.0, 0.0], "transition": [[0.0, 1.0], [0.0, 0.0]],
  "emissions": [{"mean": [0.5], "cov": [[0.1]]}, {"mean": [1.0], "cov": [[0.1]]}],
  "durations": [{"type": "lognormal", "mu": 2.3, "var": 0.05},
    {"type": "gmm", "input_dim": 1, "weights": [1.0],
     "means": [[12.5, 2.1]], "covs": [[[0.4, 0.02], [0.02, 0.03]]]}]}"#;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A one-column CSV file of `rows` rows of `value`.
fn column(dir: &Path, name: &str, header: &str, value: &str, rows: usize) -> PathBuf {
    let mut text = String::with_capacity(header.len() + rows * (value.len() + 1) + 1);
    text.push_str(header);
    text.push('\n');
    for _ in 0..rows {
        text.push_str(value);
        text.push('\n');
    }
    write(dir, name, &text)
}

#[test]
fn a_model_file_of_many_values_is_refused_before_it_is_parsed() {
    let dir = scratch("hostile-model-values");
    // 2 M zeros: 4 MB on disk, ~90 MB once parsed. Under a 16 MiB budget
    // and a 60 MiB address space the parse would abort; it is refused
    // from the count of values instead.
    let zeros = vec!["0"; 2_000_000].join(",");
    let text = format!(r#"{{"format": "adhsmm/1", "nb_deriv": 1, "dt": 0.1, "prior": [{zeros}]}}"#);
    let m = write(&dir, "m.json", &text);
    let u = write(&dir, "u.csv", "u\n12.5\n");
    let env = [("ADHSMM_MEMORY_MB", "16")];
    for args in [
        vec!["durations", "--model", s(&m), "--input", s(&u)],
        vec!["forward", "--model", s(&m), "--steps", "3"],
        vec!["reproduce", "--model", s(&m), "--steps", "3"],
        vec!["lqr", "--model", s(&m), "--states", s(&u), "--r", "0.1"],
    ] {
        let run = adhsmm_within(60, &env, &args);
        assert_refused(
            &run,
            "a model file of 2000005 JSON values needs about 187 MiB",
        );
        assert!(run.stderr.contains(s(&m)), "{}", run.stderr);
    }
    // Under the budget the parse goes on, and the file's fault is named.
    let zeros = vec!["0"; 100_000].join(",");
    let text = format!(r#"{{"format": "adhsmm/1", "nb_deriv": 1, "dt": 0.1, "prior": [{zeros}]}}"#);
    let m = write(&dir, "small.json", &text);
    let run = adhsmm_within(60, &env, &["forward", "--model", s(&m), "--steps", "3"]);
    assert_refused(&run, "transition: missing");
}

#[test]
fn a_key_given_twice_is_refused() {
    let dir = scratch("hostile-duplicate-key");
    let text = MODEL.replacen(r#""dt": 0.04,"#, r#""dt": 0.04, "dt": 0.05,"#, 1);
    let m = write(&dir, "m.json", &text);
    let run = adhsmm_env(["forward", "--model", s(&m), "--steps", "2"], &[]);
    assert_refused(&run, r#"m.json: the model file: key "dt" appears twice"#);
    let text = MODEL.replacen(r#""mean": [0.5],"#, r#""mean": [0.5], "mean": [9.0],"#, 1);
    let m = write(&dir, "e.json", &text);
    let run = adhsmm_env(["forward", "--model", s(&m), "--steps", "2"], &[]);
    assert_refused(&run, r#"emissions[0]: key "mean" appears twice"#);
}

#[test]
fn csv_rows_are_estimated_as_they_are_held() {
    let dir = scratch("hostile-csv-rows");
    let m = write(&dir, "m.json", MODEL);
    // 600 000 rows of one column take ~37 MB (62 B a row with the text);
    // the old estimate, 48 B a row, let them pass a 32 MiB budget.
    let u = column(&dir, "u.csv", "u", "12.5", 600_000);
    let env = [("ADHSMM_MEMORY_MB", "32")];
    let run = adhsmm_within(
        200,
        &env,
        &["durations", "--model", s(&m), "--input", s(&u)],
    );
    assert_refused(&run, "u.csv (600001 lines) needs about 35 MiB");
    // A table that fits the budget runs.
    let env = [("ADHSMM_MEMORY_MB", "40")];
    let run = adhsmm_within(
        200,
        &env,
        &["durations", "--model", s(&m), "--input", s(&u)],
    );
    assert_eq!(run.code, 0, "{}", run.stderr);
}

#[test]
fn a_budget_above_the_memory_there_is_gives_errors_not_aborts() {
    let dir = scratch("hostile-csv-oom");
    let m = write(&dir, "m.json", MODEL);
    // 2 M rows take ~125 MB; a budget of 100 GB lets them past the
    // estimate, and a 100 MiB address space makes the allocations fail.
    let u = column(&dir, "u.csv", "u", "12.5", 2_000_000);
    let o = column(&dir, "o.csv", "x", "0.5", 2_000_000);
    let st = column(&dir, "s.csv", "state", "0", 2_000_000);
    let env = [("ADHSMM_MEMORY_MB", "100000")];
    for args in [
        vec!["durations", "--model", s(&m), "--input", s(&u)],
        vec![
            "forward",
            "--model",
            s(&m),
            "--obs",
            s(&o),
            "--input",
            s(&u),
        ],
        vec!["reproduce", "--model", s(&m), "--input", s(&u)],
        vec!["retrieve", "--model", s(&m), "--states", s(&st)],
        vec!["lqr", "--model", s(&m), "--states", s(&st), "--r", "0.1"],
    ] {
        let run = adhsmm_within(100, &env, &args);
        assert_refused(&run, "out of memory");
    }
}

/// A demonstration of `rows` rows of a slow sine with noise (one column).
fn sine_demo(dir: &Path, name: &str, rows: usize) -> PathBuf {
    let mut state = 1u64;
    let mut text = String::from("x\n");
    for t in 0..rows {
        // A small linear congruential noise, uniform in [-0.01, 0.01).
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let noise = ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.02;
        text.push_str(&format!(
            "{}\n",
            (3.0 * t as f64 / rows as f64).sin() + noise
        ));
    }
    write(dir, name, &text)
}

/// Runs `adhsmm fit` of one demonstration with the environment `env`.
fn fit(
    states: &str,
    nb_deriv: &str,
    dt: &str,
    out: &Path,
    demo: &Path,
    env: &[(&str, &str)],
) -> Run {
    let args = [
        "fit",
        "--states",
        states,
        "--nb-deriv",
        nb_deriv,
        "--dt",
        dt,
        "--out",
        s(out),
        s(demo),
    ];
    adhsmm_env(args, env)
}

#[test]
fn fit_is_refused_over_the_memory_budget_before_it_starts() {
    let dir = scratch("hostile-fit-memory");
    // K = 40 on 100 000 rows once took 760 MB and ran for more than ten
    // minutes; its estimate (~1.6 GB) is refused at once.
    let demo = sine_demo(&dir, "long.csv", 100_000);
    let out = dir.join("m.json");
    let run_fit = |env: &[(&str, &str)]| fit("40", "2", "0.01", &out, &demo, env);
    let start = std::time::Instant::now();
    let run = run_fit(&[]);
    assert_refused(
        &run,
        "fitting K = 40 states to 99999 observations needs about",
    );
    assert!(start.elapsed().as_secs() < 20, "{:?}", start.elapsed());
    assert!(!out.exists());
}

#[test]
fn fit_stops_at_its_work_budget() {
    let dir = scratch("hostile-fit-work");
    let demo = sine_demo(&dir, "d.csv", 2000);
    let out = dir.join("m.json");
    let run_fit = |env: &[(&str, &str)]| fit("6", "2", "0.01", &out, &demo, env);
    // Not even one E-step fits: refused, saying how to change it.
    let run = run_fit(&[("ADHSMM_FIT_MTERMS", "1")]);
    assert_refused(
        &run,
        "would pass the work bound of 1000000 (0 used); raise ADHSMM_FIT_MTERMS",
    );
    assert!(!out.exists());
    // Room for a few: the model so far, written, and said to be unfinished.
    let run = run_fit(&[("ADHSMM_FIT_MTERMS", "20")]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(
        run.stderr
            .contains("stopped at the work budget of 20 million"),
        "{}",
        run.stderr
    );
    assert!(
        run.stderr.contains("would pass the work bound"),
        "{}",
        run.stderr
    );
    assert!(out.exists());
    // The variable is checked like the others.
    let run = run_fit(&[("ADHSMM_FIT_MTERMS", "0")]);
    assert_refused(&run, "ADHSMM_FIT_MTERMS=\"0\": not a positive whole number");
}

#[test]
fn states_auto_stops_where_the_parameters_pass_the_observations() {
    let dir = scratch("hostile-fit-auto");
    let demo = sine_demo(&dir, "d.csv", 60);
    let out = dir.join("m.json");
    let run_fit = |env: &[(&str, &str)]| fit("auto:1-100000000000", "1", "0.1", &out, &demo, env);
    let run = run_fit(&[]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    // E = 1: 5 parameters a state, so at most 11 states for 60 observations.
    assert!(
        run.stderr.contains(
            "K = 12-100000000000 skipped: 5 parameters a state, more than the 60 observations allow"
        ),
        "{}",
        run.stderr
    );
    assert!(
        run.stderr.lines().any(|l| l.starts_with("11,")),
        "{}",
        run.stderr
    );
    assert!(
        !run.stderr.lines().any(|l| l.starts_with("12,")),
        "{}",
        run.stderr
    );
}

#[test]
fn a_model_file_is_usable_by_every_command_or_by_none() {
    let dir = scratch("hostile-one-rule");
    let u = write(&dir, "u.csv", "u\n12.5\n");
    let st = write(&dir, "s.csv", "s\n0\n1\n");
    let tiny = write(
        &dir,
        "tiny.json",
        &MODEL.replacen("[[0.1]]", "[[1e-320]]", 1),
    );
    let fine_dt = |dt: &str| MODEL.replacen(r#""dt": 0.04"#, &format!(r#""dt": {dt}"#), 1);
    let small_dt = write(&dir, "dt.json", &fine_dt("1e-200"));
    for (m, needle) in [
        (
            &tiny,
            "tiny.json: emissions[0].cov: positive definite, but its inverse overflows",
        ),
        (
            &small_dt,
            "dt.json: dt: 1e-200 is too small: 1/dt^2 overflows",
        ),
    ] {
        for args in [
            vec!["durations", "--model", s(m), "--input", s(&u)],
            vec!["forward", "--model", s(m), "--steps", "2", "--input", s(&u)],
            vec![
                "reproduce",
                "--model",
                s(m),
                "--steps",
                "2",
                "--input",
                s(&u),
            ],
            vec!["retrieve", "--model", s(m), "--states", s(&st)],
            vec!["lqr", "--model", s(m), "--states", s(&st), "--r", "0.1"],
        ] {
            assert_refused(&adhsmm_env(&args, &[]), needle);
        }
    }
    let demo = write(&dir, "d.csv", "x\n0\n1\n2\n3\n4\n5\n");
    let out = dir.join("m.json");
    let run = fit("2", "1", "1e-200", &out, &demo, &[]);
    assert_refused(&run, "--dt 1e-200 is too small: 1/dt^2 overflows");
}

#[test]
fn messages_name_what_is_wrong() {
    let dir = scratch("hostile-messages");
    let m = write(&dir, "m.json", MODEL);
    // A state index past 2^53 is not printed as another number.
    let st = write(&dir, "s.csv", "s\n0\n9007199254740993\n");
    let run = adhsmm_env(["retrieve", "--model", s(&m), "--states", s(&st)], &[]);
    assert_refused(
        &run,
        "line 3: a number of about 9.007199254740992e15 is not a state index",
    );
    // A vanishing with observations is not blamed on dmax alone.
    let o = write(&dir, "o.csv", &format!("x\n{}", "0.5\n".repeat(40)));
    let u = write(&dir, "u.csv", "u\n12.5\n");
    let run = adhsmm_env(
        [
            "forward",
            "--model",
            s(&m),
            "--obs",
            s(&o),
            "--input",
            s(&u),
        ],
        &[],
    );
    assert_refused(
        &run,
        "forward variable vanished: every state outlasted its dmax or gives",
    );
    // Bytes that are not UTF-8 are escaped, not replaced.
    use std::os::unix::ffi::OsStrExt;
    let name = std::ffi::OsStr::from_bytes(b"bad\xFF\xFEname.json");
    let run = adhsmm_env(
        [
            std::ffi::OsStr::new("forward"),
            "--model".as_ref(),
            name,
            "--steps".as_ref(),
            "2".as_ref(),
        ],
        &[],
    );
    assert_refused(&run, r"bad\xFF\xFEname.json: No such file or directory");
    // Key given twice: see a_key_given_twice_is_refused.
}

#[test]
fn a_reader_that_stops_reading_ends_the_run_quietly() {
    use std::io::Read;
    let dir = scratch("hostile-pipe");
    let m = write(&dir, "m.json", MODEL);
    let u = write(&dir, "u.csv", "u\n12.5\n");
    // Far more output than a pipe holds; the reader takes 100 bytes and goes.
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_adhsmm"))
        .args([
            "reproduce",
            "--model",
            s(&m),
            "--steps",
            "200000",
            "--input",
            s(&u),
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("adhsmm runs");
    let mut head = [0u8; 100];
    child
        .stdout
        .take()
        .expect("a pipe")
        .read_exact(&mut head)
        .expect("the first rows");
    let out = child.wait_with_output().expect("adhsmm ends");
    assert!(
        head.starts_with(b"state,x0"),
        "{}",
        String::from_utf8_lossy(&head)
    );
    assert_eq!(out.status.code(), Some(0));
    assert_eq!(String::from_utf8_lossy(&out.stderr), "");
}

#[test]
fn a_closed_standard_output_is_an_error() {
    let dir = scratch("hostile-stdout");
    let m = write(&dir, "m.json", MODEL);
    let u = write(&dir, "u.csv", "u\n12.5\n");
    let run = |redirect: &str| {
        let out = std::process::Command::new("sh")
            .arg("-c")
            .arg(format!("exec \"$0\" \"$@\" {redirect}"))
            .arg(env!("CARGO_BIN_EXE_adhsmm"))
            .args([
                "reproduce",
                "--model",
                s(&m),
                "--steps",
                "3",
                "--input",
                s(&u),
            ])
            .output()
            .expect("sh runs");
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, stderr) = run(">&-");
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("standard output is closed"), "{stderr}");
    assert_eq!(run("> /dev/null"), (Some(0), String::new()));
    let (code, stderr) = run("> /dev/full");
    assert_eq!(code, Some(2), "{stderr}");
}
