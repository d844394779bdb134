//! `adhsmm forward` against a straightforward implementation of the conventions'
//! eq. (3), written here from the formula: O(T^2 K^2), log space, no
//! running sums, no ring buffers.

mod common;
use common::*;
use gauss::proptest::{dvector, left_right, probability_vector, stochastic_matrix};
use nalgebra::{DMatrix, DVector};
use proptest::collection::vec;
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use serde_json::{json, Value};
use std::cell::Cell;

fn lse(xs: &[f64]) -> f64 {
    let m = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    if m == f64::NEG_INFINITY {
        return m;
    }
    m + xs.iter().map(|x| (x - m).exp()).sum::<f64>().ln()
}

fn log_normal_pdf(x: &DVector<f64>, mean: &DVector<f64>, cov: &DMatrix<f64>) -> f64 {
    let n = x.len() as f64;
    let d = x - mean;
    let quad = (d.transpose() * cov.clone().try_inverse().unwrap() * &d)[(0, 0)];
    -0.5 * (quad + n * (2.0 * std::f64::consts::PI).ln() + cov.determinant().ln())
}

/// conventions section 3, literally:
/// `alpha_{t,i} = [t+1 <= dmax_i] Pi_i N^D_{t+1,i} prod_{s=0..t} N_{s,i}
///  + sum_{d=1..min(t, dmax_i)} sum_j alpha_{t-d,j} a_{j,i} N^D_{d,i} prod_{s=t-d+1..t} N_{s,i}`,
/// durations conditioned on `u_t`; `h_t = alpha_t / sum_k alpha_{t,k}`.
fn naive(
    prior: &[f64],
    trans: &[Vec<f64>],
    durs: &[Dur],
    log_obs: &[Vec<f64>], // [t][i] = ln N_{t,i} (0 without observations)
    inputs: &[Vec<f64>],
) -> Vec<Vec<f64>> {
    let k = prior.len();
    let t_len = log_obs.len();
    let mut log_alpha: Vec<Vec<f64>> = Vec::new();
    let mut h = Vec::new();
    for t in 0..t_len {
        let mut row = vec![f64::NEG_INFINITY; k];
        for i in 0..k {
            let (mu, var) = durs[i].at(&inputs[t]);
            let dmax = ((mu + 2.0 * var.sqrt()).exp().floor()).max(1.0) as usize;
            // N(log d | mu, var) normalised over 1..=dmax (conventions section 2).
            let density = |d: usize| -0.5 * ((d as f64).ln() - mu).powi(2) / var;
            let log_total = lse(&(1..=dmax).map(density).collect::<Vec<_>>());
            let log_nd = |d: usize| density(d) - log_total;
            let mut terms = Vec::new();
            if t < dmax {
                let emis: f64 = (0..=t).map(|s| log_obs[s][i]).sum();
                terms.push(prior[i].ln() + log_nd(t + 1) + emis);
            }
            for d in 1..=t.min(dmax) {
                let emis: f64 = (t + 1 - d..=t).map(|s| log_obs[s][i]).sum();
                for j in 0..k {
                    terms.push(log_alpha[t - d][j] + trans[j][i].ln() + log_nd(d) + emis);
                }
            }
            row[i] = lse(&terms);
        }
        let z = lse(&row);
        h.push(row.iter().map(|a| (a - z).exp()).collect());
        log_alpha.push(row);
    }
    h
}

/// One random forward problem.
#[derive(Debug)]
struct Problem {
    full: bool,
    with_obs: bool,
    varying: bool,
    input_dim: usize,
    nb: usize,
    prior: Vec<f64>,
    trans: Vec<Vec<f64>>,
    durs: Vec<Dur>,
    emis: Vec<(DVector<f64>, DMatrix<f64>)>,
    inputs: Vec<Vec<f64>>,
    obs: Vec<Vec<f64>>,
}

/// K in 1..=3 states, left-right or full (no self-transitions), half the
/// durations lognormal, half GMMs over an input of 1 or 2 values; D and
/// `nb_deriv` in 1..=2; 5 to 34 steps, constant or varying inputs, with or
/// without observations.
fn problem() -> impl Strategy<Value = Problem> {
    let flags = (any::<bool>(), any::<bool>(), any::<bool>());
    let sizes = (1usize..=3, 1usize..=2, 1usize..=2, 1usize..=2, 5usize..=34);
    (flags, sizes).prop_flat_map(
        |((full, with_obs, varying), (k, input_dim, d, nb, t_len))| {
            let e = d * nb;
            let prior = if full {
                probability_vector(k).boxed()
            } else {
                Just((0..k).map(|i| if i == 0 { 1.0 } else { 0.0 }).collect()).boxed()
            };
            let trans = if full && k > 1 {
                stochastic_matrix(k, false).boxed()
            } else {
                Just(left_right(k)).boxed()
            };
            let dur = prop_oneof![
                lognormal(0.3..2.0, 0.02..0.4),
                gmm(input_dim, 1..=2, 2.0, 0.5..1.8, 0.1),
            ];
            let emission = (dvector(e, -2.0..2.0), spd(e, 0.5));
            (
                prior,
                trans,
                vec(dur, k),
                vec(emission, k),
                normal_rows(if varying { t_len } else { 1 }, input_dim),
                normal_rows(t_len, e),
            )
                .prop_map(move |(prior, trans, durs, emis, inputs, obs)| Problem {
                    full,
                    with_obs,
                    varying,
                    input_dim,
                    nb,
                    prior,
                    trans,
                    durs,
                    emis,
                    inputs,
                    obs,
                })
        },
    )
}

#[test]
fn agrees_with_the_formula_on_random_models() {
    let dir = scratch("forward_random");
    let compared = Cell::new(0);
    let vanished = Cell::new(0);
    let config = Config {
        cases: 48,
        failure_persistence: None,
        ..Config::default()
    };
    let result = TestRunner::new(config).run(&problem(), |p| {
        let Problem { full, with_obs, varying, input_dim, nb, prior, trans, durs, emis, inputs, obs } = p;
        let (k, e, t_len) = (prior.len(), emis[0].0.len(), obs.len());
        let model = json!({
            "format": "adhsmm/1", "nb_deriv": nb, "dt": 0.1, "prior": prior, "transition": trans,
            "emissions": emis.iter().map(|(m, c)| json!({"mean": m.iter().copied().collect::<Vec<_>>(), "cov": rows(c)})).collect::<Vec<Value>>(),
            "durations": durs.iter().map(Dur::to_json).collect::<Vec<_>>(),
        });
        let m = write(&dir, "m.json", &model.to_string());
        let has_gmm = durs.iter().any(|d| matches!(d, Dur::Gmm(_)));
        // The command on the first `len` steps of the problem.
        let run_for = |len: usize| {
            let names: Vec<String> = (0..input_dim).map(|i| format!("u{i}")).collect();
            let names: Vec<&str> = names.iter().map(String::as_str).collect();
            let rows_u = if varying { &inputs[..len] } else { &inputs[..] };
            let u = write(&dir, "u.csv", &csv(&names, rows_u));
            let onames: Vec<String> = (0..e).map(|i| format!("z{i}")).collect();
            let onames: Vec<&str> = onames.iter().map(String::as_str).collect();
            let o = write(&dir, "o.csv", &csv(&onames, &obs[..len]));
            let mut args = vec![
                "forward".to_string(),
                "--model".into(),
                m.to_str().unwrap().into(),
                "--input".into(),
                u.to_str().unwrap().into(),
            ];
            if with_obs {
                args.extend(["--obs".into(), o.to_str().unwrap().into()]);
            } else if !varying || len == 1 {
                // A one-row input sets no length.
                args.extend(["--steps".into(), len.to_string()]);
            }
            adhsmm(&args)
        };
        let run = run_for(t_len);
        let all_inputs: Vec<Vec<f64>> = (0..t_len)
            .map(|t| inputs[if varying { t } else { 0 }].clone())
            .collect();
        let log_obs: Vec<Vec<f64>> = (0..t_len)
            .map(|t| {
                (0..k)
                    .map(|i| {
                        if with_obs {
                            log_normal_pdf(
                                &DVector::from_column_slice(&obs[t]),
                                &emis[i].0,
                                &emis[i].1,
                            )
                        } else {
                            0.0
                        }
                    })
                    .collect()
            })
            .collect();
        let want = naive(&prior, &trans, &durs, &log_obs, &all_inputs);
        let (run, t_len) = match want.iter().position(|row| row.iter().any(|x| x.is_nan())) {
            Some(step) => {
                // Every alpha vanished: the command must say so, naming the
                // step, not print NaN; the steps before it are compared.
                prop_assert_eq!(run.code, 2, "{}", run.stdout);
                prop_assert!(run.stderr.contains("vanished"), "{}", run.stderr);
                prop_assert!(run.stderr.contains(&format!("step {step}:")), "{}", run.stderr);
                vanished.set(vanished.get() + 1);
                (run_for(step), step)
            }
            None => (run, t_len),
        };
        prop_assert_eq!(run.code, 0, "(gmm {}, full {}): {}", has_gmm, full, run.stderr);
        let (header, got) = parse_csv(&run.stdout);
        prop_assert_eq!(header, (0..k).map(|i| format!("h{i}")).collect::<Vec<_>>());
        prop_assert_eq!(got.len(), t_len);
        for t in 0..t_len {
            for i in 0..k {
                prop_assert!(
                    (got[t][i] - want[t][i]).abs() <= 1e-8,
                    "t {} i {}: {} vs {}",
                    t, i, got[t][i], want[t][i]
                );
            }
        }
        compared.set(compared.get() + 1);
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    // Every run compares its rows (up to the step where it vanished); both
    // kinds of run occur.
    let (compared, vanished) = (compared.get(), vanished.get());
    assert!(
        compared >= 24 && vanished > 0 && vanished < compared,
        "{compared} of 48 random runs compared, {vanished} of them vanished"
    );
}

/// Two states that alternate, lognormal durations, 1-D emissions.
fn two_state_model() -> Value {
    json!({
        "format": "adhsmm/1", "nb_deriv": 1, "dt": 0.04, "prior": [0.5, 0.5],
        "transition": [[0.0, 1.0], [1.0, 0.0]],
        "emissions": [{"mean": [0.0], "cov": [[1.0]]}, {"mean": [1.0], "cov": [[1.0]]}],
        "durations": [{"type": "lognormal", "mu": 3.0, "var": 0.1}, {"type": "lognormal", "mu": 2.0, "var": 0.3}],
    })
}

#[test]
fn long_runs_stay_normalised_and_bad_input_is_refused() {
    let dir = scratch("forward_misc");
    let m = write(&dir, "m.json", &two_state_model().to_string());
    let m = m.to_str().unwrap();
    let run = adhsmm(["forward", "--model", m, "--steps", "20000"]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let (_, rows) = parse_csv(&run.stdout);
    assert_eq!(rows.len(), 20000);
    for r in &rows {
        assert!(r.iter().all(|x| x.is_finite() && *x >= 0.0));
        assert!((r.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    }
    // A left-right model without observations outruns its last state: an error naming the step.
    let lr = json!({
        "format": "adhsmm/1", "nb_deriv": 1, "dt": 0.04, "prior": [1.0],
        "transition": [[0.0]], "emissions": [{"mean": [0.0], "cov": [[1.0]]}],
        "durations": [{"type": "lognormal", "mu": 1.0, "var": 0.01}],
    });
    let lr = write(&dir, "lr.json", &lr.to_string());
    assert_refused(
        &adhsmm(["forward", "--model", lr.to_str().unwrap(), "--steps", "10"]),
        "step 3: forward variable vanished",
    );
    assert_refused(
        &adhsmm(["forward", "--model", m]),
        "number of steps is unknown",
    );
    assert_refused(
        &adhsmm(["forward", "--model", m, "--steps", "0"]),
        "at least 1",
    );
    let wide = write(&dir, "wide.csv", "a,b\n1,2\n");
    assert_refused(
        &adhsmm(["forward", "--model", m, "--obs", wide.to_str().unwrap()]),
        "2 columns, the model's observations have E = 1",
    );
    let o = write(&dir, "o.csv", "z\n1\n2\n3\n");
    assert_refused(
        &adhsmm([
            "forward",
            "--model",
            m,
            "--obs",
            o.to_str().unwrap(),
            "--steps",
            "4",
        ]),
        "--steps 4 disagrees with the 3 observation rows",
    );
    assert_eq!(
        adhsmm(["forward", "--model", m, "--obs", o.to_str().unwrap()]).code,
        0
    );
}

/// Whatever the length and the memory budget, the output is the rows in
/// order, and a run that fails late prints none.
#[test]
fn rows_formatted_during_the_run_are_the_rows_in_order() {
    let dir = scratch("forward_overlap");
    let m = write(&dir, "m.json", &two_state_model().to_string());
    let m = m.to_str().unwrap();
    let steps = |n: usize, env: &[(&str, &str)]| {
        let run = adhsmm_env(["forward", "--model", m, "--steps", &n.to_string()], env);
        assert_eq!(run.code, 0, "{}", run.stderr);
        run.stdout
    };
    // 60 000 rows of two numbers (~2.4 MB of text), also under a 2 MiB
    // budget.
    let long = steps(60_000, &[]);
    assert_eq!(steps(60_000, &[("ADHSMM_MEMORY_MB", "2")]), long);
    let lines: Vec<&str> = long.lines().collect();
    assert_eq!(lines.len(), 60_001);
    for n in [1, 1000, 1024, 1025, 2500] {
        let short = steps(n, &[]);
        assert_eq!(short.lines().collect::<Vec<_>>(), lines[..=n], "{n} steps");
    }
    // Observations no emission can have, after several blocks.
    let mut obs = String::from("x\n");
    for t in 0..5000 {
        obs.push_str(if t == 3000 { "1e300\n" } else { "0.5\n" });
    }
    let o = write(&dir, "far.csv", &obs);
    assert_refused(
        &adhsmm(["forward", "--model", m, "--obs", o.to_str().unwrap()]),
        "far.csv line 3002",
    );
}

/// The output of an observation file is that of its rows (the library's
/// `forward::compute` on the parsed table), and the file's errors come
/// first, before the inputs' and the run's.
#[test]
fn an_observation_file_gives_the_output_of_its_rows() {
    let dir = scratch("forward_alongside");
    let model = two_state_model();
    let m = write(&dir, "m.json", &model.to_string());
    let m = m.to_str().unwrap();
    // ~30 000 rows of ~20 bytes.
    let values: Vec<f64> = (0..30_000)
        .map(|t| (t as f64 * 0.013).sin() * 0.8 + 0.4)
        .collect();
    let mut text = String::from("x\n");
    for v in &values {
        text.push_str(&format!("{v:?}\n"));
    }
    let o = write(&dir, "o.csv", &text);
    let run = adhsmm(["forward", "--model", m, "--obs", o.to_str().unwrap()]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let file = model_file::AdhsmmFile::load(dir.join("m.json")).unwrap();
    let rows: Vec<Vec<f64>> = values.iter().map(|&v| vec![v]).collect();
    let h = adhsmm::forward::compute(&file.model, Some(&rows), None, None).unwrap();
    let mut expected = String::from("h0,h1\n");
    for row in h.rows() {
        csv_table::push_row(&mut expected, row);
    }
    assert_eq!(run.stdout, expected);

    // A bad line far down wins over an input file that cannot be read,
    // over a width the model refuses and over a vanishing at step 10.
    let bad = |body: &str, name: &str| {
        let mut t = String::from(body);
        let cut = t.len() - 20 * 100;
        let cut = cut + t[cut..].find('\n').unwrap() + 1;
        let line = t[..cut].lines().count() + 1;
        t.insert_str(cut, "oops\n");
        (write(&dir, name, &t), line)
    };
    let (late, line) = bad(&text, "late.csv");
    let late = late.to_str().unwrap();
    let needle = format!("late.csv line {line}: column 1: \"oops\" is not a number");
    let missing = dir.join("no_such_input.csv");
    assert_refused(
        &adhsmm([
            "forward",
            "--model",
            m,
            "--obs",
            late,
            "--input",
            missing.to_str().unwrap(),
        ]),
        &needle,
    );
    let wide: String = text.lines().map(|l| format!("{l},{l}\n")).collect();
    let (wide, line) = bad(&wide.replacen("x,x", "x,y", 1), "wide.csv");
    assert_refused(
        &adhsmm(["forward", "--model", m, "--obs", wide.to_str().unwrap()]),
        &format!("wide.csv line {line}"),
    );
    let mut far = String::from("x\n");
    for (t, v) in values.iter().enumerate() {
        far.push_str(&if t == 10 {
            "1e300\n".into()
        } else {
            format!("{v:?}\n")
        });
    }
    let (far, line) = bad(&far, "far.csv");
    let run = adhsmm(["forward", "--model", m, "--obs", far.to_str().unwrap()]);
    assert_refused(&run, &format!("far.csv line {line}"));
}
