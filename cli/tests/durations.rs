//! `adhsmm durations` against an independent, textbook implementation of
//! eq. (5)-(9) and SPEC's dmax, on random models.

mod common;
use common::*;
use gauss::Rng;
use nalgebra::DVector;
use serde_json::json;

#[test]
fn agrees_with_textbook_gmr_and_spec_dmax() {
    let dir = scratch("durations_random");
    let mut checked = 0;
    for seed in 0..40u64 {
        let mut r = Rng::new(seed);
        let input_dim = 1 + r.below(3);
        let k = 1 + r.below(3);
        let mut durations = Vec::new();
        let mut models: Vec<Option<Vec<Comp>>> = Vec::new();
        for _ in 0..k {
            if r.below(3) == 0 {
                let mu = r.uniform_in(0.5, 4.0);
                let var = r.uniform_in(0.01, 0.3);
                durations.push(json!({"type": "lognormal", "mu": mu, "var": var}));
                models.push(None);
                let _ = (mu, var);
            } else {
                let kd = 1 + r.below(3);
                let raw: Vec<f64> = (0..kd).map(|_| 0.2 + r.uniform()).collect();
                let s: f64 = raw.iter().sum();
                let comps: Vec<Comp> = raw
                    .iter()
                    .map(|w| {
                        let mut mean = DVector::from_fn(input_dim + 1, |_, _| 2.0 * r.normal());
                        mean[input_dim] = r.uniform_in(1.0, 4.0);
                        Comp {
                            w: w / s,
                            mean,
                            cov: spd(&mut r, input_dim + 1, 0.2),
                        }
                    })
                    .collect();
                durations.push(json!({
                    "type": "gmm", "input_dim": input_dim,
                    "weights": comps.iter().map(|c| c.w).collect::<Vec<_>>(),
                    "means": comps.iter().map(|c| c.mean.iter().copied().collect::<Vec<_>>()).collect::<Vec<_>>(),
                    "covs": comps.iter().map(|c| rows(&c.cov)).collect::<Vec<_>>(),
                }));
                models.push(Some(comps));
            }
        }
        let model = json!({
            "format": "adhsmm/1", "nb_deriv": 1, "dt": 0.04,
            "prior": (0..k).map(|i| if i == 0 { 1.0 } else { 0.0 }).collect::<Vec<_>>(),
            "transition": (0..k).map(|i| (0..k).map(|j| if j == i + 1 { 1.0 } else { 0.0 }).collect::<Vec<_>>()).collect::<Vec<_>>(),
            "emissions": (0..k).map(|_| json!({"mean": [0.0], "cov": [[1.0]]})).collect::<Vec<_>>(),
            "durations": durations,
        });
        let mpath = write(
            &dir,
            &format!("m{seed}.json"),
            &serde_json::to_string_pretty(&model).unwrap(),
        );
        let t_len = 1 + r.below(6);
        // Inputs near the components and far from them.
        let inputs: Vec<Vec<f64>> = (0..t_len)
            .map(|t| {
                (0..input_dim)
                    .map(|_| {
                        if t == 0 {
                            40.0 * r.normal()
                        } else {
                            2.0 * r.normal()
                        }
                    })
                    .collect()
            })
            .collect();
        let names: Vec<String> = (0..input_dim).map(|i| format!("u{i}")).collect();
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        let upath = write(&dir, &format!("u{seed}.csv"), &csv(&names, &inputs));
        let run = adhsmm([
            "durations",
            "--model",
            mpath.to_str().unwrap(),
            "--input",
            upath.to_str().unwrap(),
        ]);
        assert_eq!(run.code, 0, "seed {seed}: {}", run.stderr);
        let (header, out) = parse_csv(&run.stdout);
        assert_eq!(header, ["t", "state", "mu", "var", "dmax"]);
        assert_eq!(out.len(), t_len * k);
        for (row_i, row) in out.iter().enumerate() {
            let (t, i) = (row_i / k, row_i % k);
            assert_eq!((row[0], row[1]), (t as f64, i as f64));
            let (mu, var) = match &models[i] {
                None => (
                    durations[i]["mu"].as_f64().unwrap(),
                    durations[i]["var"].as_f64().unwrap(),
                ),
                Some(comps) => textbook(comps, &inputs[t]),
            };
            assert!(
                close(row[2], mu, 1e-9),
                "seed {seed} t {t} state {i}: mu {} vs {mu}",
                row[2]
            );
            assert!(
                close(row[3], var, 1e-9),
                "seed {seed} t {t} state {i}: var {} vs {var}",
                row[3]
            );
            // dmax from the values printed, exactly as SPEC section 2 says.
            let dmax = ((row[2] + 2.0 * row[3].sqrt()).exp().floor()).max(1.0);
            assert_eq!(row[4], dmax, "seed {seed} t {t} state {i}");
            checked += 1;
        }
    }
    assert!(checked > 100);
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
