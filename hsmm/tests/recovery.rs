//! Synthetic recovery: demonstrations sampled from a known left-right
//! process, fitted by `fit` as a user would (`adhsmm fit --states 6
//! --nb-deriv 2 --dt 0.05 [--input-cols u --duration-components 1] --seed
//! 1`); every learned median duration must be near the truth.

use duration::{DurationDistribution, DurationKind, DurationModel};
use gauss::{Gaussian, Rng};
use hsmm::{fit, FitOptions, Recording};

/// The process's median durations (steps) at `u = 0`.
const MEDIANS: [f64; 6] = [8.0, 40.0, 15.0, 60.0, 25.0, 10.0];
/// `ln d_i = ln MEDIANS[i] + SLOPES[i] u + SPREAD z` with the input.
const SLOPES: [f64; 6] = [0.0, 0.4, 0.0, 0.5, -0.3, 0.0];
/// Standard deviation of `ln d` around its median.
const SPREAD: f64 = 0.1;
const DT: f64 = 0.05;

/// One demonstration: state i moves the arm in direction `i * 60°` at the
/// speed that covers a unit length in its median duration, for a duration
/// drawn around that median (times `exp(slope u)` with the input), each
/// step's velocity with Gaussian noise of sd `noise`
/// (the velocities that `fit` differences from the positions); the input
/// column is `u` when `slopes` is given.
fn demo(r: &mut Rng, noise: f64, slopes: Option<(&[f64; 6], f64)>) -> Recording {
    let mut x = [0.0, 0.0];
    let mut rows: Vec<Vec<f64>> = Vec::new();
    for (i, median) in MEDIANS.iter().enumerate() {
        let shift = slopes.map_or(0.0, |(b, u)| b[i] * u);
        let d = (median.ln() + shift + SPREAD * r.normal())
            .exp()
            .round()
            .max(1.0) as usize;
        let a = i as f64 * std::f64::consts::FRAC_PI_3;
        let speed = 1.0 / (median * DT);
        let v = [speed * a.cos(), speed * a.sin()];
        for _ in 0..d {
            for (xk, vk) in x.iter_mut().zip(v) {
                *xk += DT * (vk + noise * r.normal());
            }
            rows.push(x.to_vec());
        }
    }
    let n = rows.len();
    let inputs = slopes.map_or_else(Vec::new, |(_, u)| vec![vec![u]; n]);
    Recording::new(rows, inputs).unwrap()
}

/// The median of a state's duration weights: the least `d` whose
/// cumulative weight reaches 1/2.
fn learned_median(d: &DurationKind, u: &[f64]) -> f64 {
    let dist = d.condition(u).unwrap();
    let mut acc = 0.0;
    for k in 1..=dist.dmax() {
        acc += dist.log_weight(k).exp();
        if acc >= 0.5 {
            return k as f64;
        }
    }
    dist.dmax() as f64
}

/// Fits `demos` and checks every state's learned median at each input in
/// `inputs` against the truth, within `tolerance` (relative); on failure
/// the message lists the truth beside every learned value.
fn check_recovery(demos: &[Recording], with_input: bool, inputs: &[f64], tolerance: f64) {
    let opts = FitOptions::new(6, 2, DT).unwrap().with_seed(1);
    let fitted = fit::<Gaussian, DurationKind>(demos, &opts).unwrap();
    let model = fitted.model.hsmm();
    let mut table = String::new();
    let mut worst: f64 = 0.0;
    for &u in inputs {
        let at: Vec<f64> = if with_input { vec![u] } else { vec![] };
        for (i, d) in model.durations().iter().enumerate() {
            let truth = MEDIANS[i] * (SLOPES[i] * u).exp();
            let truth = if with_input { truth } else { MEDIANS[i] };
            let learned = learned_median(d, &at);
            let error = (learned / truth - 1.0).abs();
            worst = worst.max(error);
            table += &format!(
                "u {u:5.2} state {i}: truth {truth:6.2} learned {learned:6.2} ({:+.1} %)\n",
                100.0 * (learned / truth - 1.0)
            );
        }
    }
    eprintln!("worst {:.1} %\n{table}", 100.0 * worst);
    assert!(
        worst <= tolerance,
        "worst error {:.1} % > {:.0} %:\n{table}{}",
        100.0 * worst,
        100.0 * tolerance,
        fitted
    );
}

#[test]
fn medians_are_recovered_at_low_noise() {
    let mut r = Rng::new(5);
    let demos: Vec<Recording> = (0..12).map(|_| demo(&mut r, 0.05, None)).collect();
    check_recovery(&demos, false, &[0.0], 0.15);
}

#[test]
fn medians_are_recovered_at_high_noise() {
    let mut r = Rng::new(6);
    let demos: Vec<Recording> = (0..12).map(|_| demo(&mut r, 0.3, None)).collect();
    check_recovery(&demos, false, &[0.0], 0.25);
}

#[test]
fn input_conditioned_medians_are_recovered() {
    let mut r = Rng::new(7);
    let demos: Vec<Recording> = (0..24)
        .map(|_| {
            let u = r.uniform_in(-1.0, 1.0);
            demo(&mut r, 0.05, Some((&SLOPES, u)))
        })
        .collect();
    check_recovery(&demos, true, &[-0.8, 0.0, 0.8], 0.15);
}
