//! Sensor faults driven by a schedule: dropped and frozen motion-capture
//! frames, a hand tracker lost for a while, NaN samples, wrist force
//! spikes and NaN joint readings, each over a time window. A
//! [`FaultSchedule`] is given to the [`crate::World`] (joints, wrist) and
//! to [`crate::sensors::MotionCapture::update_with`] (the hand).

use gauss::Rng;

use crate::error::{finite, SimError};

/// What goes wrong during a [`FaultWindow`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SensorFault {
    /// Motion-capture frames are dropped (an occlusion, a lost tracker).
    MocapDrop,
    /// Motion capture repeats its last position bit for bit (a frozen frame).
    MocapFreeze,
    /// Motion-capture frames carry NaN.
    MocapNan,
    /// The wrist sensor reads this extra force (N) along z of frame 7.
    ForceSpike(f64),
    /// The joint encoders read NaN.
    JointNan,
}

/// A fault active over `[start, end)` (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultWindow {
    /// The fault.
    pub fault: SensorFault,
    /// Start time (s).
    pub start: f64,
    /// End time (s), excluded.
    pub end: f64,
}

/// The faults of a run: windows that may overlap.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FaultSchedule {
    windows: Vec<FaultWindow>,
}

impl FaultSchedule {
    /// No fault.
    pub fn none() -> Self {
        FaultSchedule::default()
    }

    /// The schedule of these windows.
    ///
    /// # Errors
    /// A start or end that is not finite, `end < start`, a spike that is
    /// not finite.
    pub fn new(windows: Vec<FaultWindow>) -> Result<Self, SimError> {
        for w in &windows {
            finite("fault start", w.start)?;
            finite("fault end", w.end)?;
            if w.end < w.start {
                return Err(SimError::OutOfRange {
                    what: "fault end".into(),
                    value: w.end,
                    range: "[start, +inf)",
                });
            }
            if let SensorFault::ForceSpike(f) = w.fault {
                finite("force spike", f)?;
            }
        }
        Ok(FaultSchedule { windows })
    }

    /// `count` random faults within `[0, horizon)` from `rng`: drops of
    /// 1-5 frames at 30 Hz, freezes of 0.1-0.5 s, tracker losses of 0.5-2 s,
    /// single NaN frames, force spikes of 10-50 ms up to 500 N, NaN joint
    /// readings of 2-20 ms.
    pub fn random(rng: &mut Rng, horizon: f64, count: usize) -> Self {
        let horizon = if horizon.is_finite() {
            horizon.max(0.0)
        } else {
            0.0
        };
        let windows = (0..count)
            .map(|_| {
                let start = rng.uniform() * horizon;
                let (fault, length) = match rng.below(6) {
                    0 => (SensorFault::MocapDrop, rng.uniform_in(1.0, 5.0) / 30.0),
                    1 => (SensorFault::MocapFreeze, rng.uniform_in(0.1, 0.5)),
                    2 => (SensorFault::MocapDrop, rng.uniform_in(0.5, 2.0)),
                    3 => (SensorFault::MocapNan, 1.0 / 30.0),
                    4 => (
                        SensorFault::ForceSpike(rng.uniform_in(-500.0, 500.0)),
                        rng.uniform_in(0.01, 0.05),
                    ),
                    _ => (SensorFault::JointNan, rng.uniform_in(0.002, 0.02)),
                };
                FaultWindow {
                    fault,
                    start,
                    end: start + length,
                }
            })
            .collect();
        FaultSchedule { windows }
    }

    /// The windows.
    pub fn windows(&self) -> &[FaultWindow] {
        &self.windows
    }

    /// The faults active at time `t`.
    pub fn active(&self, t: f64) -> impl Iterator<Item = SensorFault> + '_ {
        self.windows
            .iter()
            .filter(move |w| w.start <= t && t < w.end)
            .map(|w| w.fault)
    }

    /// True when `fault` (a spike of any size for [`SensorFault::ForceSpike`])
    /// is active at `t`.
    pub fn is_active(&self, t: f64, fault: SensorFault) -> bool {
        self.active(t)
            .any(|f| std::mem::discriminant(&f) == std::mem::discriminant(&fault))
    }

    /// The sum of the force spikes active at `t` (N).
    pub fn force_spike(&self, t: f64) -> f64 {
        self.active(t)
            .map(|f| match f {
                SensorFault::ForceSpike(v) => v,
                _ => 0.0,
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_are_checked_and_found() {
        let w = |fault, start, end| FaultWindow { fault, start, end };
        assert!(FaultSchedule::new(vec![w(SensorFault::MocapDrop, 1.0, 0.5)]).is_err());
        assert!(FaultSchedule::new(vec![w(SensorFault::MocapNan, f64::NAN, 1.0)]).is_err());
        let s = FaultSchedule::new(vec![
            w(SensorFault::ForceSpike(100.0), 0.0, 0.1),
            w(SensorFault::ForceSpike(-30.0), 0.05, 0.2),
            w(SensorFault::JointNan, 1.0, 1.5),
        ])
        .unwrap();
        assert_eq!(s.force_spike(0.06), 70.0);
        assert_eq!(s.force_spike(0.2), 0.0);
        assert!(
            s.is_active(1.0, SensorFault::JointNan) && !s.is_active(1.5, SensorFault::JointNan)
        );
        assert!(s.is_active(0.0, SensorFault::ForceSpike(0.0)));
        let r = FaultSchedule::random(&mut Rng::new(1), 10.0, 40);
        assert_eq!(r.windows().len(), 40);
        assert!(r
            .windows()
            .iter()
            .all(|w| (0.0..12.0).contains(&w.start) && w.end >= w.start));
        assert_eq!(
            FaultSchedule::random(&mut Rng::new(1), 10.0, 40),
            r,
            "seeded"
        );
    }
}
