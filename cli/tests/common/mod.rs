//! Helpers shared by the CLI tests: run the built binary, write files,
//! parse its CSV output.
#![allow(dead_code)]

use gauss::Rng;
use nalgebra::{DMatrix, DVector};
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
    let out = Command::new(env!("CARGO_BIN_EXE_adhsmm"))
        .args(args)
        .output()
        .expect("the adhsmm binary runs");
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

/// A random SPD matrix of size n.
pub fn spd(r: &mut Rng, n: usize, scale: f64) -> DMatrix<f64> {
    let a = DMatrix::from_fn(n, n, |_, _| r.normal());
    (&a * a.transpose() + DMatrix::identity(n, n) * 0.3) * scale
}

pub fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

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
