//! Scripted teachers (the kinesthetic teaching of the paper's section 4)
//! that record demonstrations at the paper's rate, dt = 0.04 s.
//!
//! The teacher is modelled as an impedance around a scripted reference, on
//! top of the gravity compensation the WAM runs while it is guided: in joint
//! space (pouring) by computed torque, in task space (handover) by the
//! operational-space law. Human-like variability comes from per-trial timing
//! jitter, small smooth path noise and a reaction lag, all drawn from the
//! caller's [`Rng`], so the same seed gives the same demonstration.

mod handover;
mod pouring;

pub use handover::{HandoverDemo, HandoverDemonstrator};
pub use pouring::{upright_q7, PouringDemo, PouringDemonstrator};

use crate::arm::DEFAULT_DT;
use crate::error::{positive, SimError};
use gauss::Rng;

/// `1 + jitter * N(0, 1)`, kept above one half.
pub(crate) fn scale(rng: &mut Rng, jitter: f64) -> f64 {
    (1.0 + jitter * rng.normal()).max(0.5)
}

/// Integration steps per recorded row.
pub(crate) fn steps_per_row(record_dt: f64) -> Result<usize, SimError> {
    positive("record_dt", record_dt)?;
    let r = record_dt / DEFAULT_DT;
    if (r - r.round()).abs() > 1e-6 * r || !(1.0..=1e4).contains(&r.round()) {
        return Err(SimError::OutOfRange {
            what: "record_dt / 0.002 s".into(),
            value: r,
            range: "a whole number in [1, 10000]",
        });
    }
    Ok(r.round() as usize)
}

/// A smooth random wobble `sum_k a_k sin(2 pi f_k t + phi_k)`, for path noise.
#[derive(Debug, Clone)]
pub(crate) struct Wobble([(f64, f64, f64); 2]);

impl Wobble {
    pub(crate) fn new(rng: &mut Rng, amplitude: f64) -> Self {
        Wobble(std::array::from_fn(|_| {
            (
                amplitude * rng.uniform_in(0.3, 0.7),
                rng.uniform_in(0.3, 1.2),
                rng.uniform_in(0.0, std::f64::consts::TAU),
            )
        }))
    }

    /// Value and time derivative at `t`.
    pub(crate) fn at(&self, t: f64) -> (f64, f64) {
        self.0.iter().fold((0.0, 0.0), |(v, d), &(a, f, p)| {
            let w = std::f64::consts::TAU * f;
            (v + a * (w * t + p).sin(), d + a * w * (w * t + p).cos())
        })
    }
}
