//! Helpers shared by the CLI tests: run the built binary, write files,
//! parse its CSV output.
#![allow(dead_code)]

use gauss::proptest::{normals, probability_vector};
use nalgebra::{DMatrix, DVector};
use proptest::collection::vec;
use proptest::prelude::*;
use serde_json::{json, Value};
use std::ops::{Range, RangeInclusive};
use std::path::{Path, PathBuf};
use std::process::Command;

/// A fresh scratch folder under the target directory.
pub fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// What a run of `adhsmm` gave.
pub struct Run {
    pub code: i32,
    pub stdout: String,
    pub stderr: String,
}

/// Runs `adhsmm` with `args`.
pub fn adhsmm<I, S>(args: I) -> Run
where
    I: IntoIterator<Item = S>,
    S: AsRef<std::ffi::OsStr>,
{
    adhsmm_env(args, &[])
}

/// Runs `adhsmm` with `args` and the environment variables `env` added.
pub fn adhsmm_env<I, S>(args: I, env: &[(&str, &str)]) -> Run
where
    I: IntoIterator<Item = S>,
    S: AsRef<std::ffi::OsStr>,
{
    let out = Command::new(env!("CARGO_BIN_EXE_adhsmm"))
        .args(args)
        .envs(env.iter().copied())
        .output()
        .expect("the adhsmm binary runs");
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// Runs `adhsmm` with `args`, the environment variables `env` added, and
/// its address space limited to `mib` MiB (`ulimit -v`): a run that needs
/// more sees its allocations fail (an abort shows as code -1, a signal).
pub fn adhsmm_within(mib: u64, env: &[(&str, &str)], args: &[&str]) -> Run {
    let out = Command::new("sh")
        .arg("-c")
        .arg(format!("ulimit -v {}; exec \"$0\" \"$@\"", mib * 1024))
        .arg(env!("CARGO_BIN_EXE_adhsmm"))
        .args(args)
        .envs(env.iter().copied())
        .output()
        .expect("sh runs");
    Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// Asserts a bad-input run: exit code 2, nothing on stdout, one line on stderr
/// containing `needle`.
pub fn assert_refused(run: &Run, needle: &str) {
    assert_eq!(run.code, 2, "stderr: {}", run.stderr);
    assert_eq!(
        run.stderr.trim_end().lines().count(),
        1,
        "stderr: {:?}",
        run.stderr
    );
    assert!(
        run.stderr.contains(needle),
        "expected {needle:?} in {:?}",
        run.stderr
    );
    assert!(!run.stderr.contains("panicked"));
    assert!(run.stdout.is_empty(), "stdout: {:?}", run.stdout);
}

/// Parses CSV output: header and rows of numbers.
pub fn parse_csv(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let header = lines
        .next()
        .expect("a header row")
        .split(',')
        .map(String::from)
        .collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|x| x.parse::<f64>().expect("a number"))
                .collect()
        })
        .collect();
    (header, rows)
}

/// Writes `text` to `dir/name`, returns the path.
pub fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// A CSV text from a header and rows, numbers at full precision.
pub fn csv(header: &[&str], rows: &[Vec<f64>]) -> String {
    let mut s = header.join(",");
    s.push('\n');
    for r in rows {
        let cells: Vec<String> = r.iter().map(|x| format!("{x:?}")).collect();
        s.push_str(&cells.join(","));
        s.push('\n');
    }
    s
}

/// Relative closeness with an absolute floor.
pub fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1e-12)
}

/// A random SPD matrix of size n: `scale (A A' + 0.3 I)`.
pub fn spd(n: usize, scale: f64) -> impl Strategy<Value = DMatrix<f64>> + Clone {
    gauss::proptest::spd(n, 0.3).prop_map(move |c| c * scale)
}

/// `t` rows of `dim` standard normals.
pub fn normal_rows(t: usize, dim: usize) -> impl Strategy<Value = Vec<Vec<f64>>> + Clone {
    vec(normals(dim), t)
}

/// A duration model written for the model file and read by the textbook
/// formulas: lognormal `(mu, var)` or GMM components over `[u, log d]`.
#[derive(Debug, Clone)]
pub enum Dur {
    Lognormal(f64, f64),
    Gmm(Vec<Comp>),
}

impl Dur {
    /// `(mu_hat, var_hat)` at input `u` by the textbook eq. (5)-(9).
    pub fn at(&self, u: &[f64]) -> (f64, f64) {
        match self {
            Dur::Lognormal(m, v) => (*m, *v),
            Dur::Gmm(c) => textbook(c, u),
        }
    }

    /// Its entry of the model file's `durations`.
    pub fn to_json(&self) -> Value {
        match self {
            Dur::Lognormal(mu, var) => json!({"type": "lognormal", "mu": mu, "var": var}),
            Dur::Gmm(comps) => json!({
                "type": "gmm", "input_dim": comps[0].mean.len() - 1,
                "weights": comps.iter().map(|c| c.w).collect::<Vec<_>>(),
                "means": comps.iter().map(|c| c.mean.iter().copied().collect::<Vec<_>>()).collect::<Vec<_>>(),
                "covs": comps.iter().map(|c| rows(&c.cov)).collect::<Vec<_>>(),
            }),
        }
    }
}

/// A lognormal [`Dur`] with `mu` and `var` uniform in the ranges.
pub fn lognormal(mu: Range<f64>, var: Range<f64>) -> impl Strategy<Value = Dur> + Clone {
    (mu, var).prop_map(|(m, v)| Dur::Lognormal(m, v))
}

/// A GMM [`Dur`] over `[u, log d]`: a number of components in
/// `components`, weights a probability vector, input means uniform in
/// `[-mean, mean]`, log-duration means uniform in `log_d`, covariances
/// [`spd`]`(input_dim + 1, cov_scale)`.
pub fn gmm(
    input_dim: usize,
    components: RangeInclusive<usize>,
    mean: f64,
    log_d: Range<f64>,
    cov_scale: f64,
) -> impl Strategy<Value = Dur> + Clone {
    let comp = (
        vec(-mean..mean, input_dim),
        log_d,
        spd(input_dim + 1, cov_scale),
    );
    components
        .prop_flat_map(move |kd| (probability_vector(kd), vec(comp.clone(), kd)))
        .prop_map(|(w, comps)| {
            let comps = w
                .into_iter()
                .zip(comps)
                .map(|(w, (mut u, l, cov))| {
                    u.push(l);
                    Comp {
                        w,
                        mean: DVector::from_vec(u),
                        cov,
                    }
                })
                .collect();
            Dur::Gmm(comps)
        })
}

pub fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

#[derive(Debug, Clone)]
pub struct Comp {
    pub w: f64,
    pub mean: DVector<f64>,
    pub cov: DMatrix<f64>,
}

/// Eq. (5)-(9) with dense inverses and the textbook variance of eq. (6).
pub fn textbook(comps: &[Comp], u: &[f64]) -> (f64, f64) {
    let m = u.len();
    let uu = DVector::from_column_slice(u);
    let mut h = Vec::new();
    let mut mus = Vec::new();
    let mut vars = Vec::new();
    for c in comps {
        let suu = c.cov.view((0, 0), (m, m)).into_owned();
        let inv = suu.clone().try_inverse().unwrap();
        let du = &uu - c.mean.rows(0, m);
        let quad = (du.transpose() * &inv * &du)[(0, 0)];
        // Work with log-densities so that far inputs do not underflow.
        let log_n = -0.5 * quad
            - 0.5 * ((2.0 * std::f64::consts::PI).powi(m as i32) * suu.determinant()).ln();
        h.push(c.w.ln() + log_n);
        let sdu = c.cov.view((m, 0), (1, m)).into_owned();
        mus.push(c.mean[m] + (&sdu * &inv * &du)[(0, 0)]);
        vars.push(c.cov[(m, m)] - (&sdu * &inv * sdu.transpose())[(0, 0)]);
    }
    let max = h.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let z: f64 = h.iter().map(|x| (x - max).exp()).sum();
    let g: Vec<f64> = h.iter().map(|x| (x - max).exp() / z).collect();
    let mu: f64 = g.iter().zip(&mus).map(|(g, m)| g * m).sum();
    let var: f64 = g
        .iter()
        .zip(mus.iter().zip(&vars))
        .map(|(g, (m, v))| g * (v + m * m))
        .sum::<f64>()
        - mu * mu;
    (mu, var)
}

/// `adhsmm COMMAND --model MODEL --input U.csv`, with `U.csv` (written under
/// `dir`) one row `u` of the columns `header`.
pub fn with_input(dir: &Path, command: &str, model: &Path, header: &[&str], u: &[f64]) -> Run {
    let input = write(dir, "u.csv", &csv(header, &[u.to_vec()]));
    adhsmm([
        command,
        "--model",
        model.to_str().unwrap(),
        "--input",
        input.to_str().unwrap(),
    ])
}
