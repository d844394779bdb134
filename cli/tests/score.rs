//! `adhsmm score` and `adhsmm decode` against an enumeration of every
//! segmentation, written here from the conventions (sections 1-3): the
//! observations are the positions and their forward differences, a segment
//! of state i lasting d steps and ending at t has the weight `N(ln d | mu,
//! var) / sum_{d' <= dmax} N(ln d' | mu, var)` with `(mu, var)` conditioned
//! on `u_t` (eq. 5-9, the textbook formulas), the emissions are Gaussian.

mod common;
use common::*;
use gauss::Rng;
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;
use serde_json::json;

fn lse(xs: &[f64]) -> f64 {
    let m = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if m == f64::NEG_INFINITY {
        return m;
    }
    m + xs.iter().map(|x| (x - m).exp()).sum::<f64>().ln()
}

fn log_pdf(x: &[f64], mean: &[f64], cov: &DMatrix<f64>) -> f64 {
    let d = DVector::from_column_slice(x) - DVector::from_column_slice(mean);
    let quad = (d.transpose() * cov.clone().try_inverse().unwrap() * &d)[(0, 0)];
    let n = x.len() as f64;
    -0.5 * (quad + n * (2.0 * std::f64::consts::PI).ln() + cov.determinant().ln())
}

/// A random model: K states over D = 1 with `nb_deriv` 2, a left-right
/// chain or a full topology without self-transitions, lognormal or GMM
/// durations (on a 1-D input).
struct Problem {
    prior: Vec<f64>,
    trans: Vec<Vec<f64>>,
    means: Vec<Vec<f64>>,
    covs: Vec<DMatrix<f64>>,
    durs: Vec<Dur>,
    dt: f64,
}

impl Problem {
    fn new(k: usize, left_right: bool, r: &mut Rng) -> Self {
        let (prior, trans) = if left_right {
            let mut p = vec![0.0; k];
            p[0] = 1.0;
            let t = (0..k)
                .map(|j| (0..k).map(|i| f64::from(u8::from(i == j + 1))).collect())
                .collect();
            (p, t)
        } else {
            let weights = |n: usize, r: &mut Rng| {
                let w: Vec<f64> = (0..n).map(|_| r.uniform_in(0.2, 1.0)).collect();
                let s: f64 = w.iter().sum();
                w.into_iter().map(|x| x / s).collect::<Vec<f64>>()
            };
            let t = (0..k)
                .map(|j| {
                    let mut w = weights(k - 1, r).into_iter();
                    (0..k)
                        .map(|i| if i == j { 0.0 } else { w.next().unwrap_or(1.0) })
                        .collect()
                })
                .collect();
            (weights(k, r), t)
        };
        let means = (0..k)
            .map(|i| vec![i as f64 + 0.3 * r.normal(), 0.5 * r.normal()])
            .collect();
        let covs = (0..k)
            .map(|_| {
                let (a, b) = (r.uniform_in(0.2, 1.0), r.uniform_in(0.5, 3.0));
                let c = r.uniform_in(-0.5, 0.5) * (a * b).sqrt();
                DMatrix::from_row_slice(2, 2, &[a, c, c, b])
            })
            .collect();
        let durs = (0..k)
            .map(|i| {
                if i % 2 == 0 {
                    Dur::Lognormal(r.uniform_in(0.0, 1.3), r.uniform_in(0.05, 0.8))
                } else {
                    let comps = (0..1 + i % 3)
                        .map(|_| {
                            let (a, b) = (r.uniform_in(0.3, 1.0), r.uniform_in(0.05, 0.5));
                            let c = r.uniform_in(-0.7, 0.7) * (a * b).sqrt();
                            Comp {
                                w: 1.0,
                                mean: DVector::from_vec(vec![r.normal(), r.uniform_in(0.0, 1.3)]),
                                cov: DMatrix::from_row_slice(2, 2, &[a, c, c, b]),
                            }
                        })
                        .collect::<Vec<_>>();
                    let n = comps.len() as f64;
                    Dur::Gmm(
                        comps
                            .into_iter()
                            .map(|c| Comp { w: 1.0 / n, ..c })
                            .collect(),
                    )
                }
            })
            .collect();
        Problem {
            prior,
            trans,
            means,
            covs,
            durs,
            dt: 0.1,
        }
    }

    fn json(&self) -> String {
        json!({
            "format": "adhsmm/1", "nb_deriv": 2, "dt": self.dt,
            "prior": self.prior, "transition": self.trans,
            "emissions": self.means.iter().zip(&self.covs)
                .map(|(m, c)| json!({"mean": m, "cov": rows(c)})).collect::<Vec<_>>(),
            "durations": self.durs.iter().map(Dur::to_json).collect::<Vec<_>>(),
        })
        .to_string()
    }

    fn input_dim(&self) -> usize {
        usize::from(self.durs.iter().any(|d| matches!(d, Dur::Gmm(_))))
    }

    /// `ln N^D_{d,i}` at input `u` (conventions section 2).
    fn log_duration(&self, i: usize, d: usize, u: &[f64]) -> f64 {
        let (mu, var) = self.durs[i].at(u);
        let dmax = ((mu + 2.0 * var.sqrt()).exp().floor()).max(1.0) as usize;
        if d > dmax {
            return f64::NEG_INFINITY;
        }
        let density = |d: usize| -0.5 * ((d as f64).ln() - mu).powi(2) / var;
        density(d) - lse(&(1..=dmax).map(density).collect::<Vec<_>>())
    }

    /// Every segmentation of the observations: `(states, ln P(states, zeta),
    /// complete)`, `complete` when it ends in a final state or the model
    /// has none.
    fn paths(&self, obs: &[Vec<f64>], u: &[Vec<f64>]) -> Vec<(Vec<usize>, f64, bool)> {
        let k = self.prior.len();
        let t_len = obs.len();
        let em: Vec<Vec<f64>> = obs
            .iter()
            .map(|z| {
                (0..k)
                    .map(|i| log_pdf(z, &self.means[i], &self.covs[i]))
                    .collect()
            })
            .collect();
        let is_final = |i: usize| self.trans[i].iter().all(|&a| a == 0.0);
        let any_final = (0..k).any(is_final);
        let mut out = Vec::new();
        let mut stack = vec![(Vec::<usize>::new(), 0.0f64)];
        while let Some((path, lp)) = stack.pop() {
            let t0 = path.len();
            for (i, prior) in self.prior.iter().enumerate() {
                let enter = match path.last() {
                    None => prior.ln(),
                    Some(&j) => self.trans[j][i].ln(),
                };
                for d in 1..=t_len - t0 {
                    let end = t0 + d - 1;
                    let e: f64 = (t0..=end).map(|s| em[s][i]).sum();
                    let v = lp + enter + self.log_duration(i, d, &u[end]) + e;
                    if v == f64::NEG_INFINITY {
                        continue;
                    }
                    let mut p = path.clone();
                    p.extend(std::iter::repeat_n(i, d));
                    if end + 1 == t_len {
                        out.push((p, v, !any_final || is_final(i)));
                    } else {
                        stack.push((p, v));
                    }
                }
            }
        }
        out
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]
    #[test]
    fn score_and_decode_match_every_segmentation(
        k in 1usize..4,
        left_right in any::<bool>(),
        rows in 2usize..8,
        seed in 0u64..10_000,
    ) {
        let mut r = Rng::new(seed);
        let p = Problem::new(k, left_right, &mut r);
        let m = p.input_dim();
        let x: Vec<f64> = (0..rows).map(|t| (t * k / rows) as f64 + 0.2 * r.normal()).collect();
        let u: Vec<Vec<f64>> = (0..rows).map(|_| (0..m).map(|_| r.normal()).collect()).collect();
        let obs: Vec<Vec<f64>> = (0..rows - 1).map(|t| vec![x[t], (x[t + 1] - x[t]) / p.dt]).collect();
        let dir = scratch(&format!("score_{seed}_{k}_{rows}"));
        let model = write(&dir, "m.json", &p.json());
        let header: &[&str] = if m == 1 { &["x", "u"] } else { &["x"] };
        let table: Vec<Vec<f64>> = (0..rows).map(|t| [vec![x[t]], u[t].clone()].concat()).collect();
        let demo = write(&dir, "demo.csv", &csv(header, &table));
        let cols: &[&str] = if m == 1 { &["--input-cols", "u"] } else { &[] };
        let paths = p.paths(&obs, &u);
        let complete: Vec<f64> = paths.iter().filter(|q| q.2).map(|q| q.1).collect();
        let all: Vec<f64> = paths.iter().map(|q| q.1).collect();
        for (prefix, lps) in [(false, &complete), (true, &all)] {
            let flag: &[&str] = if prefix { &["--prefix"] } else { &[] };
            let model_arg = ["--model", model.to_str().unwrap()];
            let args = |cmd: &'static str| {
                let mut a: Vec<&str> = vec![cmd];
                a.extend(model_arg);
                a.extend(cols);
                a.extend(flag);
                a.push(demo.to_str().unwrap());
                a
            };
            let run = adhsmm(args("score"));
            prop_assert_eq!(run.code, 0, "{}", run.stderr);
            let (head, out) = parse_csv(&run.stdout);
            prop_assert_eq!(head.join(","), "demo,steps,scored_steps,log_likelihood,prefix_log_likelihood");
            let want = lse(lps);
            prop_assert_eq!(out[0][1] as usize, rows - 1);
            if want == f64::NEG_INFINITY {
                prop_assert_eq!(out[0][3], f64::NEG_INFINITY);
                continue;
            }
            prop_assert!(close(out[0][3], want, 1e-9), "{} vs {want}", out[0][3]);
            let run = adhsmm(args("decode"));
            prop_assert_eq!(run.code, 0, "{}", run.stderr);
            let (_, out) = parse_csv(&run.stdout);
            let pool: Vec<&(Vec<usize>, f64, bool)> =
                paths.iter().filter(|q| prefix || q.2).collect();
            let best = pool.iter().max_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
            let states: Vec<usize> = out.iter().map(|row| row[1] as usize).collect();
            prop_assert_eq!(&states, &best.0);
            for (t, row) in out.iter().enumerate() {
                prop_assert_eq!(row[0] as usize, t);
                for i in 0..k {
                    let post: f64 = pool.iter().filter(|q| q.0[t] == i).map(|q| (q.1 - want).exp()).sum();
                    prop_assert!((row[3 + i] - post).abs() < 1e-9, "t {t} state {i}: {} vs {post}", row[3 + i]);
                }
            }
            prop_assert!(run.stderr.contains(&format!("ln P(path, data) {}", best.1).chars().take(28).collect::<String>()),
                "{}", run.stderr);
        }
    }
}

/// A two-state chain whose states last about 3 steps (dmax 4): eight steps
/// outlast it.
fn short_chain(dir: &std::path::Path) -> std::path::PathBuf {
    let model = json!({
        "format": "adhsmm/1", "nb_deriv": 1, "dt": 0.1,
        "prior": [1.0, 0.0], "transition": [[0.0, 1.0], [0.0, 0.0]],
        "emissions": [{"mean": [0.0], "cov": [[0.1]]}, {"mean": [1.0], "cov": [[0.1]]}],
        "durations": [{"type": "lognormal", "mu": 1.0, "var": 0.05},
                      {"type": "lognormal", "mu": 1.0, "var": 0.05}],
    });
    write(dir, "m.json", &model.to_string())
}

#[test]
fn a_demonstration_that_outlasts_the_model_is_scored_and_decoded_up_to_there() {
    let dir = scratch("score_vanish");
    let model = short_chain(&dir);
    let x: Vec<Vec<f64>> = (0..12).map(|t| vec![f64::from(t >= 3)]).collect();
    let long = write(&dir, "long.csv", &csv(&["x"], &x));
    let fits = write(&dir, "fits.csv", &csv(&["x"], &x[..6]));
    let m = model.to_str().unwrap();
    let run = adhsmm([
        "score",
        "--model",
        m,
        fits.to_str().unwrap(),
        long.to_str().unwrap(),
    ]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let (_, out) = parse_csv(&run.stdout);
    assert_eq!((out[0][1], out[0][2]), (6.0, 6.0));
    assert!(out[0][3].is_finite() && out[0][3] == out[0][4]);
    let v = out[1][2];
    assert!(out[1][1] == 12.0 && v > 2.0 && v < 12.0, "{out:?}");
    assert_eq!(out[1][3], f64::NEG_INFINITY);
    assert!(out[1][4].is_finite());
    assert!(
        run.stderr
            .contains("2 demonstrations, 18 observations: log-likelihood -inf")
            && run
                .stderr
                .contains("1 demonstration vanished: scored up to there"),
        "{}",
        run.stderr
    );
    let run = adhsmm(["decode", "--model", m, long.to_str().unwrap()]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let (head, out) = parse_csv(&run.stdout);
    assert_eq!(head.join(","), "t,state,segment,p0,p1");
    assert_eq!(out.len() as f64, v);
    assert!(
        run.stderr
            .contains(&format!("the forward variable vanished at step {v}")),
        "{}",
        run.stderr
    );
}

#[test]
fn demonstrations_that_do_not_fit_the_model_are_refused_naming_the_file() {
    let dir = scratch("score_refused");
    let model = short_chain(&dir);
    let m = model.to_str().unwrap();
    let two = write(&dir, "two.csv", "x,y\n0,0\n1,1\n");
    assert_refused(
        &adhsmm(["score", "--model", m, two.to_str().unwrap()]),
        "two.csv: 2 position columns, the model has D = 1",
    );
    assert_refused(
        &adhsmm([
            "score",
            "--model",
            m,
            "--input-cols",
            "y",
            two.to_str().unwrap(),
        ]),
        "two.csv: 1 input columns named, the model's durations take an input of 0",
    );
    let one = write(&dir, "one.csv", "x\n0\n");
    assert_refused(
        &adhsmm(["decode", "--model", m, one.to_str().unwrap()]),
        "one.csv: the 1 step cannot end in a final state (decode them as a prefix: --prefix",
    );
    let run = adhsmm(["decode", "--model", m, "--prefix", one.to_str().unwrap()]);
    assert_eq!(run.code, 0, "{}", run.stderr);
    let empty = write(&dir, "empty.csv", "x\n");
    assert_refused(
        &adhsmm(["score", "--model", m, empty.to_str().unwrap()]),
        "empty.csv",
    );
}
