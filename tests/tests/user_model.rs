//! A user's own emission (a diagonal Laplace) and duration model (uniform
//! up to the longest visit) go through fit -> reproduce -> retrieve with
//! only the crates' traits implemented.
use duration::{
    DurationDistribution, DurationError, DurationFitOptions, DurationModel, ExpectedVisits,
    FitDuration, RefitOptions,
};
use gauss::{GaussianView, Rng};
use hsmm::{fit, reproduction_states, Emission, End, FitEmission, FitOptions, HsmmError};
use hsmm::{Recording, SuffStat};
use nalgebra::{DMatrix, DVector};
use trajectory::Retriever;

/// `prod_j exp(-|x_j - m_j| / b_j) / (2 b_j)`.
#[derive(Debug, Clone, PartialEq)]
struct Laplace {
    location: Vec<f64>,
    scale: Vec<f64>,
}

/// Weighted sums of 1, x and x^2: the moments the fit matches.
#[derive(Debug, Clone)]
struct Moments {
    w: f64,
    sum: Vec<f64>,
    sq: Vec<f64>,
}

impl SuffStat for Moments {
    fn observe(&mut self, x: &[f64], w: f64) {
        self.w += w;
        for (j, v) in x.iter().enumerate() {
            self.sum[j] += w * v;
            self.sq[j] += w * v * v;
        }
    }
    fn merge(&mut self, o: &Self) {
        self.w += o.w;
        self.sum.iter_mut().zip(&o.sum).for_each(|(a, b)| *a += b);
        self.sq.iter_mut().zip(&o.sq).for_each(|(a, b)| *a += b);
    }
}

impl Emission for Laplace {
    fn emission_dim(&self) -> usize {
        self.location.len()
    }
    fn log_likelihood(&self, x: &[f64]) -> f64 {
        x.iter()
            .zip(&self.location)
            .zip(&self.scale)
            .map(|((v, m), b)| -(v - m).abs() / b - (2.0 * b).ln())
            .sum()
    }
}

impl FitEmission for Laplace {
    type Stats = Moments;
    /// The least scale.
    type Prior = f64;
    fn stats(dim: usize) -> Moments {
        Moments {
            w: 0.0,
            sum: vec![0.0; dim],
            sq: vec![0.0; dim],
        }
    }
    fn data_prior(_: &[&[f64]], _: usize, _: usize, regularization: f64, _: usize) -> f64 {
        regularization
    }
    /// Moment matching: variance `2 b^2`.
    fn solve(s: &Moments, floor: &f64) -> Result<Self, HsmmError> {
        if s.w <= 0.0 {
            return Err(HsmmError::Data("no weight".into()));
        }
        let location: Vec<f64> = s.sum.iter().map(|x| x / s.w).collect();
        let scale =
            s.sq.iter()
                .zip(&location)
                .map(|(q, m)| ((q / s.w - m * m).max(0.0) / 2.0).sqrt().max(*floor))
                .collect();
        Ok(Laplace { location, scale })
    }
    fn parameters(&self) -> usize {
        2 * self.location.len()
    }
}

impl GaussianView for Laplace {
    fn view_mean(&self) -> DVector<f64> {
        DVector::from_column_slice(&self.location)
    }
    fn view_cov(&self) -> DMatrix<f64> {
        DMatrix::from_diagonal(&DVector::from_iterator(
            self.scale.len(),
            self.scale.iter().map(|b| 2.0 * b * b),
        ))
    }
}

/// Every duration in `1..=dmax` equally likely.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Uniform(usize);

impl DurationDistribution for Uniform {
    fn dmax(&self) -> usize {
        self.0
    }
    fn log_weight(&self, d: usize) -> f64 {
        if (1..=self.0).contains(&d) {
            -(self.0 as f64).ln()
        } else {
            f64::NEG_INFINITY
        }
    }
}

impl DurationModel for Uniform {
    type Distribution = Uniform;
    fn input_dim(&self) -> usize {
        0
    }
    fn condition(&self, _: &[f64]) -> Result<Uniform, DurationError> {
        Ok(*self)
    }
}

impl FitDuration for Uniform {
    fn fit_visits(
        visits: &[Vec<f64>],
        m: usize,
        _: &DurationFitOptions,
    ) -> Result<Self, DurationError> {
        let longest = visits.iter().map(|v| v[m].exp().round() as usize).max();
        Ok(Uniform(longest.unwrap_or(1).max(1)))
    }
    /// Maximum likelihood: the longest visit of any weight.
    fn refit(&self, visits: &ExpectedVisits, _: &RefitOptions) -> Result<Self, DurationError> {
        Ok(Uniform(visits.counts.len().max(1)))
    }
    fn parameters(&self) -> usize {
        1
    }
}

#[test]
fn a_user_emission_and_duration_run_the_whole_pipeline() {
    let mut r = Rng::new(5);
    // Three levels held 12, 20 and 9 steps, with noise.
    let recordings: Vec<Recording> = (0..4)
        .map(|_| {
            let rows = [(0.0, 12), (1.0, 20), (-1.0, 9)]
                .iter()
                .flat_map(|&(level, n)| (0..n).map(move |_| level))
                .map(|level| vec![level + 0.02 * r.normal()])
                .collect();
            Recording::new(rows, Vec::new()).unwrap()
        })
        .collect();
    let options = FitOptions::new(3, 1, 0.1).unwrap();
    let fitted = fit::<Laplace, Uniform>(&recordings, &options).unwrap();
    let model = fitted.model.hsmm();
    let levels: Vec<f64> = model.emissions().iter().map(|e| e.location[0]).collect();
    for (got, want) in levels.iter().zip([0.0, 1.0, -1.0]) {
        assert!((got - want).abs() < 0.05, "{levels:?}");
    }
    assert_eq!(model.durations()[1], Uniform(20));
    let rep = reproduction_states(model, None, None).unwrap();
    assert_eq!(rep.end, End::Final { state: 2 });
    // The uniform median over 1..=9 is 5 steps of the final state.
    assert_eq!(rep.states.iter().rev().take_while(|&&s| s == 2).count(), 5);
    let traj = Retriever::new(model.emissions(), 1, 0.1)
        .unwrap()
        .retrieve(&rep.states, 1.0)
        .unwrap();
    let x = traj.positions();
    assert!((x[0] - 0.0).abs() < 0.05 && (x[x.len() - 1] + 1.0).abs() < 0.05);
}
