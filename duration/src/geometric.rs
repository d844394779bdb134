//! Geometric durations, `P(d) = a^{d-1} (1 - a)` (eq. 1): the implicit
//! duration model of an HMM with self-transition `a`, so that the HMM is the
//! HSMM special case with these durations (conventions section 3).
use crate::distribution::DurationDistribution;
use crate::model::DurationModel;
use crate::{DurationError, MAX_DMAX};

/// The duration of a state left with probability `1 - stay` at every step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geometric {
    distribution: GeometricDistribution,
}

/// `P(d) = stay^{d-1} (1 - stay)` for `1 <= d <= dmax`, truncated where the
/// remaining tail `stay^dmax` falls below `f64::EPSILON`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeometricDistribution {
    stay: f64,
    log_stay: f64,
    log_leave: f64,
    dmax: usize,
}

impl Geometric {
    /// From the self-transition probability `0 <= stay < 1`.
    ///
    /// # Errors
    /// [`DurationError::InvalidParameter`] for `stay` outside `[0, 1)` or a
    /// truncation point beyond [`MAX_DMAX`].
    pub fn new(stay: f64) -> Result<Self, DurationError> {
        if !(0.0..1.0).contains(&stay) {
            return Err(DurationError::InvalidParameter {
                name: "stay",
                reason: format!("{stay} is not in [0, 1)"),
            });
        }
        let dmax = if stay == 0.0 {
            1.0
        } else {
            1.0 + (f64::EPSILON.ln() / stay.ln()).ceil()
        };
        if dmax > MAX_DMAX as f64 {
            return Err(DurationError::InvalidParameter {
                name: "stay",
                reason: format!("{stay} needs a dmax of {dmax} steps, beyond {MAX_DMAX}"),
            });
        }
        Ok(Geometric {
            distribution: GeometricDistribution {
                stay,
                log_stay: stay.ln(),
                log_leave: (-stay).ln_1p(),
                dmax: dmax as usize,
            },
        })
    }

    /// The self-transition probability.
    pub fn stay(&self) -> f64 {
        self.distribution.stay
    }
}

impl DurationDistribution for GeometricDistribution {
    fn dmax(&self) -> usize {
        self.dmax
    }

    fn log_weight(&self, d: usize) -> f64 {
        if d == 0 || d > self.dmax {
            f64::NEG_INFINITY
        } else if d == 1 {
            self.log_leave
        } else {
            self.log_leave + (d - 1) as f64 * self.log_stay
        }
    }

    /// The least `d` with `1 - stay^d >= 1/2`: `ceil(ln 0.5 / ln stay)`, at least 1.
    fn median_steps(&self) -> usize {
        if self.stay == 0.0 {
            1
        } else {
            ((0.5f64.ln() / self.log_stay).ceil() as usize).clamp(1, self.dmax)
        }
    }

    /// The weights decrease with `d` (`ln stay <= 0`): the largest is at 1.
    fn max_log_weight(&self, upto: usize) -> f64 {
        if upto == 0 {
            f64::NEG_INFINITY
        } else {
            self.log_weight(1)
        }
    }

    fn fill_log_weights(&self, out: &mut [f64]) {
        for (j, o) in out.iter_mut().enumerate() {
            *o = match j {
                0 => self.log_leave,
                j if j < self.dmax => self.log_leave + j as f64 * self.log_stay,
                _ => f64::NEG_INFINITY,
            };
        }
    }
}

impl DurationModel for Geometric {
    type Distribution = GeometricDistribution;

    fn input_dim(&self) -> usize {
        0
    }

    fn condition(&self, _u: &[f64]) -> Result<GeometricDistribution, DurationError> {
        Ok(self.distribution)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_largest_weight_is_the_scan_of_the_table() {
        for stay in [0.0, 0.3, 0.99] {
            let g = Geometric::new(stay).unwrap().condition(&[]).unwrap();
            for upto in [0, 1, 2, g.dmax(), g.dmax() + 5] {
                let scan = (1..=upto)
                    .map(|d| g.log_weight(d))
                    .fold(f64::NEG_INFINITY, f64::max);
                assert_eq!(g.max_log_weight(upto).to_bits(), scan.to_bits());
            }
        }
    }

    #[test]
    fn weights_are_geometric_and_truncated() {
        let g = Geometric::new(0.9).unwrap().condition(&[]).unwrap();
        assert!((g.log_weight(3) - (0.81f64 * 0.1).ln()).abs() < 1e-12);
        let tail: f64 = (1..=g.dmax()).map(|d| g.log_weight(d).exp()).sum();
        assert!((1.0 - tail).abs() < 1e-14 && 0.9f64.powi(g.dmax() as i32) <= f64::EPSILON);
        assert_eq!(g.log_weight(g.dmax() + 1), f64::NEG_INFINITY);
        assert_eq!(
            Geometric::new(0.0).unwrap().condition(&[]).unwrap().dmax(),
            1
        );
        assert!(Geometric::new(1.0).is_err() && Geometric::new(-0.1).is_err());
        assert!(Geometric::new(1.0 - 1e-12).is_err());
        let mut out = vec![0.0; g.dmax() + 2];
        g.fill_log_weights(&mut out);
        for (j, o) in out.iter().enumerate() {
            assert_eq!(o.to_bits(), g.log_weight(j + 1).to_bits());
        }
    }
}
