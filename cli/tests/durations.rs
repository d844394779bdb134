//! `adhsmm durations` against an independent, textbook implementation of
//! eq. (5)-(9) and the conventions' dmax, on random models.

mod common;
use common::*;
use proptest::collection::vec;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use serde_json::json;
use std::cell::Cell;

/// A random duration problem: `input_dim`, 1 to 3 states (a third
/// lognormal, the others GMMs) and 1 to 6 input rows, the first far from
/// every component (40 standard deviations), the others near them.
fn problem() -> impl Strategy<Value = (usize, Vec<Dur>, Vec<Vec<f64>>)> {
    (1usize..=3, 1usize..=3, 1usize..=6).prop_flat_map(|(input_dim, k, t_len)| {
        let dur = prop_oneof![
            1 => lognormal(0.5..4.0, 0.01..0.3),
            2 => gmm(input_dim, 1..=3, 4.0, 1.0..4.0, 0.2),
        ];
        let inputs = normal_rows(t_len, input_dim).prop_map(|mut rows| {
            for (t, row) in rows.iter_mut().enumerate() {
                let s = if t == 0 { 40.0 } else { 2.0 };
                row.iter_mut().for_each(|x| *x *= s);
            }
            rows
        });
        (Just(input_dim), vec(dur, k), inputs)
    })
}

#[test]
fn agrees_with_textbook_gmr_and_spec_dmax() {
    let dir = scratch("durations_random");
    let checked = Cell::new(0);
    let config = Config {
        cases: 40,
        failure_persistence: None,
        ..Config::default()
    };
    let result = TestRunner::new(config).run(&problem(), |(input_dim, durations, inputs)| {
        let k = durations.len();
        let model = json!({
            "format": "adhsmm/1", "nb_deriv": 1, "dt": 0.04,
            "prior": (0..k).map(|i| if i == 0 { 1.0 } else { 0.0 }).collect::<Vec<_>>(),
            "transition": (0..k).map(|i| (0..k).map(|j| if j == i + 1 { 1.0 } else { 0.0 }).collect::<Vec<_>>()).collect::<Vec<_>>(),
            "emissions": (0..k).map(|_| json!({"mean": [0.0], "cov": [[1.0]]})).collect::<Vec<_>>(),
            "durations": durations.iter().map(Dur::to_json).collect::<Vec<_>>(),
        });
        let mpath = write(&dir, "m.json", &serde_json::to_string_pretty(&model).unwrap());
        let t_len = inputs.len();
        let names: Vec<String> = (0..input_dim).map(|i| format!("u{i}")).collect();
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        let upath = write(&dir, "u.csv", &csv(&names, &inputs));
        let run = adhsmm([
            "durations",
            "--model",
            mpath.to_str().unwrap(),
            "--input",
            upath.to_str().unwrap(),
        ]);
        prop_assert_eq!(run.code, 0, "{}", run.stderr);
        let (header, out) = parse_csv(&run.stdout);
        prop_assert_eq!(header, ["t", "state", "mu", "var", "dmax"]);
        prop_assert_eq!(out.len(), t_len * k);
        for (row_i, row) in out.iter().enumerate() {
            let (t, i) = (row_i / k, row_i % k);
            prop_assert_eq!((row[0], row[1]), (t as f64, i as f64));
            let (mu, var) = durations[i].at(&inputs[t]);
            prop_assert!(
                close(row[2], mu, 1e-9),
                "t {} state {}: mu {} vs {}",
                t, i, row[2], mu
            );
            prop_assert!(
                close(row[3], var, 1e-9),
                "t {} state {}: var {} vs {}",
                t, i, row[3], var
            );
            // dmax from the values printed, exactly as conventions section 2 says.
            let dmax = ((row[2] + 2.0 * row[3].sqrt()).exp().floor()).max(1.0);
            prop_assert_eq!(row[4], dmax, "t {} state {}", t, i);
            checked.set(checked.get() + 1);
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    assert!(checked.get() > 100, "{} rows checked", checked.get());
}

#[test]
fn a_constant_input_row_and_a_lognormal_only_model() {
    let dir = scratch("durations_lognormal");
    let model = json!({
        "format": "adhsmm/1", "nb_deriv": 1, "dt": 0.04, "prior": [1.0], "transition": [[0.0]],
        "emissions": [{"mean": [0.0], "cov": [[1.0]]}],
        "durations": [{"type": "lognormal", "mu": 2.0, "var": 0.25}],
    });
    let m = write(&dir, "m.json", &model.to_string());
    let u = write(&dir, "u.csv", "whatever\n1\n2\n");
    let run = adhsmm([
        "durations",
        "--model",
        m.to_str().unwrap(),
        "--input",
        u.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    assert_eq!(
        run.stdout,
        "t,state,mu,var,dmax\n0,0,2.0,0.25,20\n1,0,2.0,0.25,20\n"
    );
}

#[test]
fn bad_input_is_refused_on_one_line() {
    let dir = scratch("durations_bad");
    let model = json!({
        "format": "adhsmm/1", "nb_deriv": 1, "dt": 0.04, "prior": [1.0], "transition": [[0.0]],
        "emissions": [{"mean": [0.0], "cov": [[1.0]]}],
        "durations": [{"type": "gmm", "input_dim": 2, "weights": [1.0], "means": [[0.0, 0.0, 2.0]],
                       "covs": [[[1.0, 0.0, 0.1], [0.0, 1.0, 0.0], [0.1, 0.0, 0.2]]]}],
    });
    let m = write(&dir, "m.json", &model.to_string());
    let m = m.to_str().unwrap();
    let good = write(&dir, "good.csv", "a,b\n1,2\n");
    let short = write(&dir, "short.csv", "a,b\n1,2\n3\n");
    let narrow = write(&dir, "narrow.csv", "a\n1\n");
    let text = write(&dir, "text.csv", "a,b\n1,x\n");
    let empty = write(&dir, "empty.csv", "a,b\n");
    assert_eq!(
        adhsmm(["durations", "--model", m, "--input", good.to_str().unwrap()]).code,
        0
    );
    assert_refused(
        &adhsmm([
            "durations",
            "--model",
            m,
            "--input",
            short.to_str().unwrap(),
        ]),
        "short.csv line 3: expected 2 columns, found 1",
    );
    assert_refused(
        &adhsmm([
            "durations",
            "--model",
            m,
            "--input",
            narrow.to_str().unwrap(),
        ]),
        "1 columns, the model's durations take an input of 2",
    );
    assert_refused(
        &adhsmm(["durations", "--model", m, "--input", text.to_str().unwrap()]),
        "text.csv line 2: column 2: \"x\" is not a number",
    );
    assert_refused(
        &adhsmm([
            "durations",
            "--model",
            m,
            "--input",
            empty.to_str().unwrap(),
        ]),
        "no data row",
    );
    assert_refused(
        &adhsmm([
            "durations",
            "--model",
            "/nonexistent.json",
            "--input",
            good.to_str().unwrap(),
        ]),
        "/nonexistent.json",
    );
    let bad = write(
        &dir,
        "bad.json",
        &model.to_string().replace("[1.0,0.0,0.1]", "[-1.0,0.0,0.1]"),
    );
    assert_refused(
        &adhsmm([
            "durations",
            "--model",
            bad.to_str().unwrap(),
            "--input",
            good.to_str().unwrap(),
        ]),
        "durations[0].covs[0]: not positive definite",
    );
    assert_refused(&adhsmm(["durations", "--model", m]), "--input");
    assert_refused(&adhsmm(["durations", "--bogus"]), "--bogus");
    assert_refused(&adhsmm(["frobnicate"]), "frobnicate");
}
