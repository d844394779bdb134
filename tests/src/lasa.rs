//! The LASA handwriting benchmark: fit and reproduce a shape at
//! K states (left-right, nb_deriv 2, dt of the data's README) and score the
//! reproduction against the demonstrations. Shared by `cargo test` (a
//! reduced set, tests/tests/lasa.rs) and `cargo xtask lasa` (the table).

use crate::{mean_distance, repo_data, resample};
use csv_table::Table;
use duration::DurationKind;
use gauss::Gaussian;
use hsmm::learn::visits;
use hsmm::{fit, reproduction_states, Filter, FitOptions, Hsmm, Recording};
use std::time::Instant;
use trajectory::Retriever;

/// The shapes in `data/lasa/` and their dt (s), from the data's README.
pub const SHAPES: [(&str, f64); 5] = [
    ("Angle", 0.002968502735264841),
    ("CShape", 0.0038637225557244434),
    ("GShape", 0.00591251759479233),
    ("Sshape", 0.004622234108395177),
    ("WShape", 0.00465920237247465),
];

/// The K of the benchmark table.
pub const STATES: [usize; 5] = [6, 8, 12, 16, 24];

/// Points of the time-normalised comparison.
const RESAMPLED: usize = 200;

/// One shape's demonstrations: positions, one row of D values a step.
#[derive(Debug, Clone)]
pub struct Shape {
    /// Folder name in `data/lasa/`.
    pub name: &'static str,
    /// Time step (s).
    pub dt: f64,
    /// The demonstrations.
    pub demos: Vec<Vec<Vec<f64>>>,
}

impl Shape {
    /// Every `step`-th sample of each demonstration, dt scaled alike (the
    /// reduced set `cargo test` runs: learning costs O(T^2) per demo).
    pub fn subsampled(&self, step: usize) -> Shape {
        let step = step.max(1);
        Shape {
            name: self.name,
            dt: self.dt * step as f64,
            demos: self
                .demos
                .iter()
                .map(|d| d.iter().step_by(step).cloned().collect())
                .collect(),
        }
    }
}

/// Reads `data/lasa/<name>/demo_*.csv`.
///
/// # Errors
/// A missing or unreadable file.
pub fn load(name: &'static str, dt: f64) -> Result<Shape, String> {
    let dir = repo_data().join("lasa").join(name);
    let mut demos = Vec::new();
    for n in 0.. {
        let path = dir.join(format!("demo_{n}.csv"));
        if !path.exists() {
            break;
        }
        let t = Table::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        demos.push(t.rows);
    }
    if demos.is_empty() {
        return Err(format!("no demo_0.csv in {}", dir.display()));
    }
    Ok(Shape { name, dt, demos })
}

/// How a reproduction compares with the demonstrations.
#[derive(Debug, Clone, PartialEq)]
pub struct Score {
    /// Mean distance from the mean demonstration's path (time-normalised)
    /// to the nearest point of the reproduction, % of the extent (the
    /// largest distance of a demonstrated point from the origin, where
    /// every demonstration ends).
    pub path_error_pct: f64,
    /// Time-normalised RMSE of the reproduction to the mean demonstration,
    /// divided by the demonstrations' own (mean over them).
    pub rmse_ratio: f64,
    /// Reproduction steps / mean demonstration steps.
    pub length_ratio: f64,
    /// The same ratio had the reproduction followed the state most likely
    /// *occupied* at each step rather than the contract's `argmax h_t`
    /// ([`occupied_length`]): a diagnostic of the contract, not its output.
    pub occupied_length_ratio: f64,
    /// Every state the most likely state at some step, in order 0..K-1.
    pub in_order: bool,
    /// The visited states, in order.
    pub visited: Vec<usize>,
    /// Seconds to fit.
    pub fit_seconds: f64,
    /// Semi-Markov EM iterations.
    pub iterations: usize,
}

fn hsmm_duration(d: &DurationKind) -> (f64, f64) {
    use duration::DurationModel;
    d.condition(&[])
        .map_or((0.0, 0.0), |c| (c.mu().exp(), c.var().sqrt()))
}

fn rmse(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    let n = a.len().min(b.len()).max(1) as f64;
    (a.iter()
        .zip(b)
        .map(|(p, q)| p.iter().zip(q).map(|(x, y)| (x - y).powi(2)).sum::<f64>())
        .sum::<f64>()
        / n)
        .sqrt()
}

/// Fits `shape` at K states (left-right, nb_deriv 2, `seed`), reproduces
/// it without observations until its natural end, retrieves the
/// trajectory and scores it.
///
/// # Errors
/// Any failure of fit, reproduce or retrieve, as text.
pub fn score(shape: &Shape, k: usize, seed: u64) -> Result<Score, String> {
    let options = FitOptions::new(k, 2, shape.dt)
        .map_err(|e| e.to_string())?
        .with_seed(seed);
    score_with(shape, &options)
}

/// [`score`] with the given fit options (K, seed, starts...; nb_deriv 2
/// and the shape's dt expected).
///
/// # Errors
/// As [`score`].
pub fn score_with(shape: &Shape, options: &FitOptions) -> Result<Score, String> {
    let k = options.states();
    let demos = shape
        .demos
        .iter()
        .map(|d| Recording::new(d.clone(), Vec::new()))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| e.to_string())?;
    let clock = Instant::now();
    let fitted = fit::<Gaussian, DurationKind>(&demos, options)
        .map_err(|e| format!("{} K={k}: fit: {e}", shape.name))?;
    let fit_seconds = clock.elapsed().as_secs_f64();
    let model = &fitted.model;
    if std::env::var_os("LASA_DEBUG").is_some() {
        eprintln!("{fitted}");
        for (i, d) in model.durations().iter().enumerate() {
            let c = hsmm_duration(d);
            eprintln!("  state {i}: median {:.1} sd(log d) {:.3}", c.0, c.1);
        }
        for p in &fitted.segmentations {
            eprintln!(
                "  {:?}",
                visits(p).iter().map(|v| v.len).collect::<Vec<_>>()
            );
        }
    }
    let rep = reproduction_states(model.hsmm(), None, None)
        .map_err(|e| format!("{} K={k}: reproduce: {e}", shape.name))?;
    if std::env::var_os("LASA_DEBUG").is_some() {
        let lens: Vec<usize> = visits(&rep.states).iter().map(|v| v.len).collect();
        eprintln!("  reproduction {:?} = {}", lens, rep.states.len());
    }
    let d = shape.demos[0][0].len();
    let traj = Retriever::new(model.emissions(), 2, shape.dt)
        .and_then(|r| r.retrieve(&rep.states, 1.0))
        .map_err(|e| format!("{} K={k}: retrieve: {e}", shape.name))?;
    let x: Vec<Vec<f64>> = traj.positions().chunks(d).map(<[f64]>::to_vec).collect();

    let n = shape.demos.len() as f64;
    let demos_r: Vec<Vec<Vec<f64>>> = shape.demos.iter().map(|t| resample(t, RESAMPLED)).collect();
    let mean: Vec<Vec<f64>> = (0..RESAMPLED)
        .map(|s| {
            (0..d)
                .map(|j| demos_r.iter().map(|r| r[s][j]).sum::<f64>() / n)
                .collect()
        })
        .collect();
    let extent = shape
        .demos
        .iter()
        .flatten()
        .map(|p| p.iter().map(|v| v * v).sum::<f64>().sqrt())
        .fold(0.0, f64::max);
    let path_error = mean
        .iter()
        .map(|p| {
            x.iter()
                .map(|q| mean_distance(std::slice::from_ref(p), std::slice::from_ref(q)))
                .fold(f64::INFINITY, f64::min)
        })
        .sum::<f64>()
        / RESAMPLED as f64;
    let own = demos_r.iter().map(|r| rmse(r, &mean)).sum::<f64>() / n;
    let mean_len = shape.demos.iter().map(Vec::len).sum::<usize>() as f64 / n;
    let visited: Vec<usize> = visits(&rep.states).iter().map(|v| v.state).collect();
    Ok(Score {
        path_error_pct: 100.0 * path_error / extent,
        rmse_ratio: rmse(&resample(&x, RESAMPLED), &mean) / own,
        length_ratio: x.len() as f64 / mean_len,
        occupied_length_ratio: occupied_length(model.hsmm())? as f64 / mean_len,
        in_order: visited == (0..k).collect::<Vec<_>>(),
        visited,
        fit_seconds,
        iterations: fitted.report.iterations,
    })
}

/// The length of a reproduction without observations that follows the
/// state most likely to be occupied at each step, `argmax_i P(s_t = i)`,
/// instead of the contract's `argmax_i h_{t,i}` (the state most likely to
/// end a visit at t, conventions section 3), with the same natural end (a
/// final state followed for its median, `max(1, round(exp(mu)))` steps).
///
/// With the forward variable `alpha_t` without observations (a visit of
/// `i` ending at `t`: `h_t` times the filter's normaliser) and the starts
/// `b_{t,i} = Pi_i [t = 0] + sum_j alpha_{t-1,j} a_{j,i}`, a state is
/// occupied at `t` when a visit began at or before `t` and has not ended
/// before it: `P(s_t = i) = sum_{s <= t} b_{s,i} - sum_{s < t}
/// alpha_{s,i}`. Durations are those without input (the LASA models have
/// none).
///
/// # Errors
/// A duration that cannot be conditioned without input, a filter step that
/// fails, or no natural end within 100 times the sum of the states' `dmax`.
pub fn occupied_length(model: &Hsmm<Gaussian, DurationKind>) -> Result<usize, String> {
    use duration::{DurationDistribution, DurationModel};
    let k = model.num_states();
    let durations = model
        .durations()
        .iter()
        .map(|d| d.condition(&[]).map_err(|e| e.to_string()))
        .collect::<Result<Vec<_>, _>>()?;
    let horizon = 100 * durations.iter().map(|d| d.dmax()).sum::<usize>();
    let final_state = |i: usize| model.transition()[i].iter().all(|&a| a == 0.0);
    let mut filter = Filter::new(model);
    let (mut began, mut ended) = (model.prior().to_vec(), vec![0.0; k]);
    let mut alpha = vec![0.0; k];
    let (mut followed, mut held) = (usize::MAX, 0);
    for t in 0..horizon {
        if t > 0 {
            for (i, b) in began.iter_mut().enumerate() {
                *b += (0..k)
                    .map(|j| alpha[j] * model.transition()[j][i])
                    .sum::<f64>();
            }
        }
        let mut best = (f64::NEG_INFINITY, 0);
        for (i, (b, e)) in began.iter().zip(&ended).enumerate() {
            if b - e > best.0 {
                best = (b - e, i);
            }
        }
        filter.step(None, &[]).map_err(|e| e.to_string())?;
        let total = filter.log_normaliser().exp();
        for ((a, e), h) in alpha.iter_mut().zip(&mut ended).zip(filter.h()) {
            *a = h * total;
            *e += *a;
        }
        held = if best.1 == followed { held + 1 } else { 1 };
        followed = best.1;
        let median = durations[followed].mu().exp().round().max(1.0) as usize;
        if final_state(followed) && held >= median {
            return Ok(t + 1);
        }
    }
    Err(format!("no natural end within {horizon} steps"))
}

impl Score {
    /// Whether the reproduction meets the LASA bar (docs/learning.md): path error <= 2 % of
    /// the extent, RMSE <= 1.3 x the demonstrations' own, length within
    /// 10 %, every state visited in order.
    pub fn passes(&self) -> bool {
        self.path_error_pct <= 2.0
            && self.rmse_ratio <= 1.3
            && (self.length_ratio - 1.0).abs() <= 0.1
            && self.in_order
    }
}

#[cfg(test)]
mod tests {
    use super::occupied_length;
    use duration::{DurationKind, Lognormal};
    use gauss::Gaussian;
    use hsmm::Hsmm;
    use nalgebra::{DMatrix, DVector};

    /// Two states of (almost) certain durations, 10 then 7 steps: the
    /// second is occupied from step 10 and followed for its median.
    #[test]
    fn the_occupied_length_of_certain_durations_is_their_sum() {
        let g = Gaussian::new(DVector::from_element(1, 0.0), DMatrix::identity(1, 1)).unwrap();
        let durations = [10.0f64, 7.0]
            .map(|m| DurationKind::Lognormal(Lognormal::new(m.ln(), 1e-4).unwrap()))
            .to_vec();
        let model = Hsmm::new(
            vec![1.0, 0.0],
            vec![vec![0.0, 1.0], vec![0.0, 0.0]],
            vec![g.clone(), g],
            durations,
        )
        .unwrap();
        assert_eq!(occupied_length(&model), Ok(17));
    }
}
