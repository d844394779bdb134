//! `adhsmm forward` against a straightforward implementation of SPEC's
//! eq. (3), written here from the formula: O(T^2 K^2), log space, no
//! running sums, no ring buffers.

mod common;
use common::*;
use gauss::Rng;
use nalgebra::{DMatrix, DVector};
use serde_json::{json, Value};

fn lse(xs: &[f64]) -> f64 {
    let m = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    if m == f64::NEG_INFINITY {
        return m;
    }
    m + xs.iter().map(|x| (x - m).exp()).sum::<f64>().ln()
}

enum Dur {
    Lognormal(f64, f64),
    Gmm(Vec<Comp>),
}

impl Dur {
    fn at(&self, u: &[f64]) -> (f64, f64) {
        match self {
            Dur::Lognormal(m, v) => (*m, *v),
            Dur::Gmm(c) => textbook(c, u),
        }
    }
}

fn log_normal_pdf(x: &DVector<f64>, mean: &DVector<f64>, cov: &DMatrix<f64>) -> f64 {
    let n = x.len() as f64;
    let d = x - mean;
    let quad = (d.transpose() * cov.clone().try_inverse().unwrap() * &d)[(0, 0)];
    -0.5 * (quad + n * (2.0 * std::f64::consts::PI).ln() + cov.determinant().ln())
}

/// SPEC section 3, literally:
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
            let log_nd = |d: usize| {
                -0.5 * ((d as f64).ln() - mu).powi(2) / var
                    - 0.5 * (2.0 * std::f64::consts::PI * var).ln()
            };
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

#[test]
fn agrees_with_the_formula_on_random_models() {
    let dir = scratch("forward_random");
    let mut compared = 0;
    for seed in 0..48u64 {
        let mut r = Rng::new(seed);
        let k = 1 + r.below(3);
        let full = seed % 2 == 1;
        let with_obs = (seed / 2) % 2 == 1;
        let varying = (seed / 4) % 2 == 1;
        let input_dim = 1 + r.below(2);
        let (d, nb) = (1 + r.below(2), 1 + r.below(2));
        let e = d * nb;
        let simplex = |r: &mut Rng, n: usize| {
            let raw: Vec<f64> = (0..n).map(|_| 0.1 + r.uniform()).collect();
            let s: f64 = raw.iter().sum();
            raw.into_iter().map(|x| x / s).collect::<Vec<_>>()
        };
        let prior = if full {
            simplex(&mut r, k)
        } else {
            (0..k).map(|i| if i == 0 { 1.0 } else { 0.0 }).collect()
        };
        let trans: Vec<Vec<f64>> = (0..k)
            .map(|i| {
                if full && k > 1 {
                    let off = simplex(&mut r, k - 1);
                    let mut row = vec![0.0; k];
                    let mut it = off.into_iter();
                    for (j, a) in row.iter_mut().enumerate() {
                        if j != i {
                            *a = it.next().unwrap();
                        }
                    }
                    row
                } else {
                    (0..k).map(|j| if j == i + 1 { 1.0 } else { 0.0 }).collect()
                }
            })
            .collect();
        let mut durs = Vec::new();
        let mut dur_json = Vec::new();
        for _ in 0..k {
            if r.below(2) == 0 {
                let (mu, var) = (r.uniform_in(0.3, 2.0), r.uniform_in(0.02, 0.4));
                dur_json.push(json!({"type": "lognormal", "mu": mu, "var": var}));
                durs.push(Dur::Lognormal(mu, var));
            } else {
                let kd = 1 + r.below(2);
                let w = simplex(&mut r, kd);
                let comps: Vec<Comp> = w
                    .into_iter()
                    .map(|w| {
                        let mut mean = DVector::from_fn(input_dim + 1, |_, _| r.normal());
                        mean[input_dim] = r.uniform_in(0.5, 1.8);
                        Comp {
                            w,
                            mean,
                            cov: spd(&mut r, input_dim + 1, 0.1),
                        }
                    })
                    .collect();
                dur_json.push(json!({
                    "type": "gmm", "input_dim": input_dim,
                    "weights": comps.iter().map(|c| c.w).collect::<Vec<_>>(),
                    "means": comps.iter().map(|c| c.mean.iter().copied().collect::<Vec<_>>()).collect::<Vec<_>>(),
                    "covs": comps.iter().map(|c| rows(&c.cov)).collect::<Vec<_>>(),
                }));
                durs.push(Dur::Gmm(comps));
            }
        }
        let emis: Vec<(DVector<f64>, DMatrix<f64>)> = (0..k)
            .map(|_| (DVector::from_fn(e, |_, _| r.normal()), spd(&mut r, e, 0.5)))
            .collect();
        let model = json!({
            "format": "adhsmm/1", "nb_deriv": nb, "dt": 0.1, "prior": prior, "transition": trans,
            "emissions": emis.iter().map(|(m, c)| json!({"mean": m.iter().copied().collect::<Vec<_>>(), "cov": rows(c)})).collect::<Vec<Value>>(),
            "durations": dur_json,
        });
        let m = write(&dir, &format!("m{seed}.json"), &model.to_string());
        let t_len = 5 + r.below(30);
        let inputs: Vec<Vec<f64>> = if varying {
            (0..t_len)
                .map(|_| (0..input_dim).map(|_| r.normal()).collect())
                .collect()
        } else {
            vec![(0..input_dim).map(|_| r.normal()).collect()]
        };
        let obs: Vec<Vec<f64>> = (0..t_len)
            .map(|_| (0..e).map(|_| r.normal()).collect())
            .collect();
        let has_gmm = durs.iter().any(|d| matches!(d, Dur::Gmm(_)));
        let names: Vec<String> = (0..input_dim).map(|i| format!("u{i}")).collect();
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        let u = write(&dir, &format!("u{seed}.csv"), &csv(&names, &inputs));
        let onames: Vec<String> = (0..e).map(|i| format!("z{i}")).collect();
        let onames: Vec<&str> = onames.iter().map(String::as_str).collect();
        let o = write(&dir, &format!("o{seed}.csv"), &csv(&onames, &obs));
        let steps = t_len.to_string();
        let mut args = vec![
            "forward".to_string(),
            "--model".into(),
            m.to_str().unwrap().into(),
            "--input".into(),
            u.to_str().unwrap().into(),
        ];
        if with_obs {
            args.extend(["--obs".into(), o.to_str().unwrap().into()]);
        } else if !varying {
            args.extend(["--steps".into(), steps]);
        }
        let run = adhsmm(&args);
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
        if want.iter().any(|row| row.iter().any(|x| x.is_nan())) {
            // Every alpha vanished: the command must say so, not print NaN.
            assert_eq!(run.code, 2, "seed {seed}: {}", run.stdout);
            assert!(
                run.stderr.contains("vanished"),
                "seed {seed}: {}",
                run.stderr
            );
            continue;
        }
        assert_eq!(run.code, 0, "seed {seed} (gmm {has_gmm}): {}", run.stderr);
        let (header, got) = parse_csv(&run.stdout);
        assert_eq!(header, (0..k).map(|i| format!("h{i}")).collect::<Vec<_>>());
        assert_eq!(got.len(), t_len);
        for t in 0..t_len {
            for i in 0..k {
                assert!(
                    (got[t][i] - want[t][i]).abs() <= 1e-8,
                    "seed {seed} t {t} i {i}: {} vs {}",
                    got[t][i],
                    want[t][i]
                );
            }
        }
        compared += 1;
    }
    assert!(
        compared >= 24,
        "only {compared} of 48 random runs did not vanish"
    );
}

#[test]
fn long_runs_stay_normalised_and_bad_input_is_refused() {
    let dir = scratch("forward_misc");
    let model = json!({
        "format": "adhsmm/1", "nb_deriv": 1, "dt": 0.04, "prior": [0.5, 0.5],
        "transition": [[0.0, 1.0], [1.0, 0.0]],
        "emissions": [{"mean": [0.0], "cov": [[1.0]]}, {"mean": [1.0], "cov": [[1.0]]}],
        "durations": [{"type": "lognormal", "mu": 3.0, "var": 0.1}, {"type": "lognormal", "mu": 2.0, "var": 0.3}],
    });
    let m = write(&dir, "m.json", &model.to_string());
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
