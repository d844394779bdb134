//! A scripted teacher: demonstrations through via points, each a little
//! faster or slower than the last, with sensor noise (the data `fit`
//! learns from).
use crate::ExampleError;
use gauss::Rng;
use hsmm::Recording;

/// Moves through `via` points (each `D` values): holds the first for
/// `hold` seconds, goes to each next one by a minimum-jerk motion of
/// `travel` seconds, holds the last for `hold` seconds; every hold and
/// travel time is scaled by a factor drawn in `[1 - jitter, 1 + jitter]`,
/// and every sample gets Gaussian noise of standard deviation `noise`.
#[derive(Debug, Clone, PartialEq)]
pub struct ViaPointTeacher {
    /// The via points, the first the start and the last the goal.
    pub via: Vec<Vec<f64>>,
    /// Hold at the start and at the goal (s).
    pub hold: f64,
    /// Time from one via point to the next (s).
    pub travel: f64,
    /// Relative spread of the times.
    pub jitter: f64,
    /// Standard deviation of the position noise.
    pub noise: f64,
    /// Sampling period (s).
    pub dt: f64,
}

/// Minimum-jerk progress `10 s^3 - 15 s^4 + 6 s^5` at `s` in `[0, 1]`.
fn minimum_jerk(s: f64) -> f64 {
    s * s * s * (10.0 + s * (-15.0 + 6.0 * s))
}

impl ViaPointTeacher {
    /// One demonstration, positions only (no input).
    ///
    /// # Errors
    /// [`ExampleError::Check`] for fewer than two via points or of different
    /// lengths, a time or period that is not positive; those of
    /// [`Recording::new`].
    pub fn record(&self, rng: &mut Rng) -> Result<Recording, ExampleError> {
        let d = self.via.first().map_or(0, Vec::len);
        if self.via.len() < 2 || d == 0 || self.via.iter().any(|p| p.len() != d) {
            return Err(ExampleError::Check(
                "a teacher needs two or more via points of one non-zero dimension".into(),
            ));
        }
        let positive = self.hold > 0.0 && self.travel > 0.0 && self.dt > 0.0;
        if !(positive && (0.0..1.0).contains(&self.jitter)) {
            return Err(ExampleError::Check(
                "hold, travel and dt must be > 0 and jitter in [0, 1)".into(),
            ));
        }
        let mut time = |t: f64| -> usize {
            let f = rng.uniform_in(1.0 - self.jitter, 1.0 + self.jitter);
            ((t * f / self.dt).round() as usize).max(1)
        };
        // (from, to, steps): holds are moves from a point to itself.
        let mut segments = vec![(0, 0, time(self.hold))];
        for k in 1..self.via.len() {
            segments.push((k - 1, k, time(self.travel)));
        }
        let last = self.via.len() - 1;
        segments.push((last, last, time(self.hold)));
        let mut rows = Vec::new();
        for (a, b, n) in segments {
            for step in 0..n {
                let s = minimum_jerk((step + 1) as f64 / n as f64);
                let row = self.via[a]
                    .iter()
                    .zip(&self.via[b])
                    .map(|(p, q)| p + s * (q - p) + self.noise * rng.normal())
                    .collect();
                rows.push(row);
            }
        }
        Ok(Recording::new(rows, Vec::new())?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_demonstration_goes_from_the_start_to_the_goal() {
        let teacher = ViaPointTeacher {
            via: vec![vec![0.0], vec![1.0], vec![-1.0]],
            hold: 0.2,
            travel: 0.5,
            jitter: 0.1,
            noise: 0.0,
            dt: 0.05,
        };
        let rec = teacher.record(&mut Rng::new(1)).unwrap();
        // 4 + 10 + 10 + 4 steps, each within 10 % (rounded).
        assert!((24..=32).contains(&rec.len()), "{}", rec.len());
        let bad = ViaPointTeacher {
            via: vec![vec![0.0]],
            ..teacher.clone()
        };
        assert!(bad.record(&mut Rng::new(1)).is_err());
        let bad = ViaPointTeacher {
            jitter: 1.0,
            ..teacher
        };
        assert!(bad.record(&mut Rng::new(1)).is_err());
    }
}
