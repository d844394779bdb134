//! `adhsmm fit` and `adhsmm reproduce` on pouring demonstrations recorded by
//! the simulated teacher (a tilt held longer for a heavier bottle).

mod common;
use common::*;
use gauss::Rng;
use robot_sim::PouringDemonstrator;

#[test]
fn pouring_fit_is_deterministic_and_interpolates_durations() {
    let dir = scratch("fit_pouring");
    let teacher = PouringDemonstrator::default();
    let mut rng = Rng::new(11);
    let mut files = Vec::new();
    let mut lengths = Vec::new();
    let mut forces = Vec::new();
    for (n, fill) in [0.15, 0.15, 0.15, 1.0, 1.0, 1.0].into_iter().enumerate() {
        let demo = teacher.record(fill, &mut rng).unwrap();
        let path = dir.join(format!("pour{n}.csv"));
        demo.demonstration
            .write_to(std::fs::File::create(&path).unwrap())
            .unwrap();
        lengths.push(demo.demonstration.rows.len());
        forces.push(demo.u0);
        files.push(path.to_str().unwrap().to_string());
    }
    let fit = |out: &str, seed: &str| {
        let mut args: Vec<String> = [
            "fit",
            "--states",
            "6",
            "--nb-deriv",
            "2",
            "--dt",
            "0.04",
            "--input-cols",
            "u0",
            "--seed",
            seed,
            "--out",
            out,
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        args.extend(files.iter().cloned());
        adhsmm(args)
    };
    let (a, b) = (dir.join("a.json"), dir.join("b.json"));
    let run = fit(a.to_str().unwrap(), "3");
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert!(
        run.stderr.contains("6 states from 6 demos"),
        "{}",
        run.stderr
    );
    assert_eq!(fit(b.to_str().unwrap(), "3").code, 0);
    assert_eq!(
        std::fs::read(&a).unwrap(),
        std::fs::read(&b).unwrap(),
        "same seed, same files, same bytes"
    );

    let light: f64 = forces[..3].iter().sum::<f64>() / 3.0;
    let heavy: f64 = forces[3..].iter().sum::<f64>() / 3.0;
    let reproduce = |u: f64| {
        let upath = write(&dir, &format!("u{u}.csv"), &format!("u0\n{u:?}\n"));
        let run = adhsmm([
            "reproduce",
            "--model",
            a.to_str().unwrap(),
            "--input",
            upath.to_str().unwrap(),
        ]);
        assert_eq!(run.code, 0, "{}", run.stderr);
        let (header, rows) = parse_csv(&run.stdout);
        assert_eq!(
            header,
            ["state", "x0", "x1", "dx0", "dx1", "c0_0", "c0_1", "c1_0", "c1_1"]
        );
        // The state is an integer, printed as one (conventions section 8).
        for line in run.stdout.lines().skip(1) {
            let state = line.split(',').next().unwrap();
            assert!(
                !state.is_empty() && state.bytes().all(|b| b.is_ascii_digit()),
                "{line}"
            );
        }
        // States in order, starting at 0.
        assert_eq!(rows[0][0], 0.0);
        assert!(rows.windows(2).all(|w| w[1][0] >= w[0][0]));
        rows
    };
    let short = reproduce(light).len();
    let long = reproduce(heavy).len();
    let mid = reproduce(0.5 * (light + heavy)).len();
    let (lo, hi) = (
        lengths[..3].iter().min().unwrap(),
        lengths[3..].iter().max().unwrap(),
    );
    assert!(short < mid && mid < long, "{short} {mid} {long}");
    assert!(
        *lo as f64 * 0.8 < short as f64 && (long as f64) < *hi as f64 * 1.2,
        "demos {lengths:?}, reproductions {short} {long}"
    );
    // The half-full bottle lies between the demonstrated durations.
    let max_light = *lengths[..3].iter().max().unwrap();
    let min_heavy = *lengths[3..].iter().min().unwrap();
    assert!(
        mid > max_light && mid < min_heavy,
        "half-full: {mid} steps, demos {lengths:?}"
    );

    // With --steps the run has exactly that length.
    let upath = write(&dir, "u_steps.csv", &format!("u0\n{light:?}\n"));
    let run = adhsmm([
        "reproduce",
        "--model",
        a.to_str().unwrap(),
        "--input",
        upath.to_str().unwrap(),
        "--steps",
        "250",
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_eq!(parse_csv(&run.stdout).1.len(), 250);
}

#[test]
fn bad_fits_are_refused() {
    let dir = scratch("fit_bad");
    let demo = write(&dir, "d.csv", "u,x\n1,0\n1,0.1\n1,0.2\n1,0.3\n");
    let tiny = write(&dir, "tiny.csv", "u,x\n1,0\n");
    let out = dir.join("m.json");
    let (demo, tiny, out) = (
        demo.to_str().unwrap(),
        tiny.to_str().unwrap(),
        out.to_str().unwrap(),
    );
    let base = |extra: &[&str]| {
        let mut a = vec!["fit", "--nb-deriv", "2", "--out", out];
        if !extra.contains(&"--dt") {
            a.extend(["--dt", "0.1"]);
        }
        a.extend_from_slice(extra);
        adhsmm(a)
    };
    assert_refused(
        &base(&["--states", "2", "--input-cols", "v", demo]),
        "input column \"v\" is not in the header",
    );
    assert_refused(
        &base(&["--states", "2", "--input-cols", "u", tiny]),
        "fewer than nb_deriv",
    );
    assert_refused(
        &base(&["--states", "9", "--input-cols", "u", demo]),
        "fewer than the K = 9 states need",
    );
    assert_refused(
        &base(&["--states", "2", "--dt", "-1", demo]),
        "dt: -1 is not a finite positive number",
    );
    assert_refused(
        &base(&[
            "--states",
            "2",
            "--duration-components",
            "3",
            "--input-cols",
            "u",
            demo,
        ]),
        "too few duration samples",
    );
    assert_refused(
        &base(&["--states", "2", "--topology", "circle", demo]),
        "circle",
    );
    assert_refused(&base(&["--states", "2", "--input-cols", "u"]), "DEMOS");
    for bad in ["0", "-0.1", "inf", "NaN"] {
        assert_refused(
            &base(&["--states", "2", "--duration-var-max", bad, demo]),
            "duration_var_max",
        );
    }
    assert_refused(
        &base(&["--states", "2", "--duration-var-max", "wide", demo]),
        "--duration-var-max",
    );
    assert!(
        !std::path::Path::new(out).exists(),
        "no model file is written on failure"
    );
}

#[test]
fn the_cap_on_the_duration_variance_is_taken_and_recorded() {
    let dir = scratch("fit_cap");
    let demo = write(&dir, "d.csv", "x\n0\n0.1\n0.2\n1\n1.1\n1.2\n1.3\n");
    let fit = |cap: Option<&str>| {
        let out = dir.join(format!("m{}.json", cap.unwrap_or("")));
        let mut a = vec!["fit", "--states", "2", "--nb-deriv", "1", "--dt", "0.1"];
        if let Some(c) = cap {
            a.extend(["--duration-var-max", c]);
        }
        let (o, d) = (out.to_str().unwrap(), demo.to_str().unwrap());
        a.extend(["--out", o, d]);
        let run = adhsmm(a);
        assert_eq!(run.code, 0, "{}", run.stderr);
        let doc: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
        doc["training"]["duration_var_max"].as_f64().unwrap()
    };
    // One demonstration: the default cap is 0.05 (docs/learning.md).
    assert_eq!(fit(None), 0.05);
    assert_eq!(fit(Some("0.3")), 0.3);
}
