//! The fault policy of a control period (the rules of [`crate::fault`]):
//! the fallback input and the valid input range it uses,
//! [`OnlineController::step_sensed`] on faulty sensors, the input chosen
//! for a period, the safe stop and the command's clipping.

use super::{OnlineController, OnlineStep};
use crate::fault::{Faults, InputUse, SafeStop, Sample};
use crate::OnlineError;
use duration::DurationModel;
use hsmm::Emission;

impl<'m, E: Emission, D: DurationModel> OnlineController<'m, E, D>
where
    D::Distribution: Clone,
{
    /// The input that conditions the durations once a failed input has
    /// been held past the hold time (or before any valid input), e.g. the
    /// mean input of the demonstrations.
    ///
    /// # Errors
    /// [`OnlineError::Dimension`] / [`OnlineError::NonFinite`] for a bad input.
    pub fn set_fallback_input(&mut self, input: &[f64]) -> Result<(), OnlineError> {
        self.check_input("fallback input", input)?;
        self.fallback = Some(input.to_vec());
        Ok(())
    }

    /// The range `[low, high]` (per entry) outside which an input sample of
    /// [`OnlineController::step_sensed`] is invalid (a spike) and treated
    /// as missing.
    ///
    /// # Errors
    /// [`OnlineError::Dimension`] for bounds of the wrong size,
    /// [`OnlineError::InvalidOption`] for NaN bounds or `low > high`.
    pub fn set_input_range(&mut self, low: &[f64], high: &[f64]) -> Result<(), OnlineError> {
        self.check_len("input range low", low)?;
        self.check_len("input range high", high)?;
        if low
            .iter()
            .zip(high)
            .any(|(l, h)| l.is_nan() || h.is_nan() || l > h)
        {
            return Err(OnlineError::InvalidOption {
                name: "input range",
                reason: "needs low <= high, not NaN",
            });
        }
        self.input_range = Some((low.to_vec(), high.to_vec()));
        Ok(())
    }

    fn check_len(&self, what: &'static str, v: &[f64]) -> Result<(), OnlineError> {
        let expected = self.input.len();
        if v.len() != expected {
            return Err(OnlineError::Dimension {
                step: self.steps,
                what,
                expected,
                found: v.len(),
            });
        }
        Ok(())
    }

    fn check_input(&self, what: &'static str, input: &[f64]) -> Result<(), OnlineError> {
        self.check_len(what, input)?;
        if input.iter().any(|v| !v.is_finite()) {
            return Err(OnlineError::NonFinite {
                step: self.steps,
                what,
            });
        }
        Ok(())
    }

    /// One control period with faulty sensors: like [`Self::step`], but a
    /// sample may be missing, stale or invalid, and the plant state may
    /// hold NaN; the fault policy of [`crate::fault`] applies and the
    /// result reports it in [`OnlineStep::faults`]. The command is always
    /// finite and within [`OnlineOptions::with_max_command`].
    /// `observation: None` means the controller is run without observations
    /// (not a fault); `Some(Sample::Missing)` is a dropped one.
    ///
    /// # Errors
    /// [`OnlineError::Dimension`] for a sample or plant state of the wrong
    /// size (a wiring error, not a sensor fault); the retrieval's and LQR's
    /// errors.
    ///
    /// [`OnlineOptions::with_max_command`]: crate::OnlineOptions::with_max_command
    pub fn step_sensed(
        &mut self,
        observation: Option<Sample<'_>>,
        input: Sample<'_>,
        plant_state: &[f64],
    ) -> Result<OnlineStep<'_>, OnlineError> {
        let step = self.steps;
        let model = self.filter.model();
        let e = model.emission_dim();
        let m = self.input.len();
        let sizes = [
            ("observation", e, observation.and_then(|o| o.values())),
            ("input", m, input.values()),
            (
                "plant state",
                self.tracker.system().state_dim(),
                Some(plant_state),
            ),
        ];
        for (what, expected, v) in sizes {
            if let Some(v) = v.filter(|v| v.len() != expected) {
                return Err(OnlineError::Dimension {
                    step,
                    what,
                    expected,
                    found: v.len(),
                });
            }
        }
        let mut faults = Faults::NONE;
        let observation = match observation {
            None => None,
            // An observation that no state can have (every likelihood 0)
            // would make the forward variable vanish for good: an outlier.
            Some(Sample::Fresh(x))
                if x.iter().all(|v| v.is_finite())
                    && model
                        .emissions()
                        .iter()
                        .any(|em| em.log_likelihood(x).is_finite()) =>
            {
                Some(x)
            }
            Some(_) => {
                faults.observation_skipped = true;
                None
            }
        };
        faults.input = self.resolve_input(input);
        if faults.input == InputUse::None {
            faults.safe_stop = Some(SafeStop::NoInput);
            self.steps += 1;
            let d = self.d;
            self.hold_reference.fill(0.0);
            if plant_state[..d].iter().all(|v| v.is_finite()) {
                self.hold_reference[..d].copy_from_slice(&plant_state[..d]);
            }
            self.safe_stop(plant_state, &mut faults);
            return Ok(OnlineStep {
                step,
                state: self.state.unwrap_or(0),
                h: &self.h,
                reference: &self.hold_reference,
                command: &self.command,
                vanished: false,
                ended: self.ended,
                finished: false,
                clamped: false,
                faults,
            });
        }
        self.advance(observation, plant_state, Some(faults))
    }

    /// Puts the input to use this period in `self.input` (the policy of
    /// [`crate::fault`]).
    fn resolve_input(&mut self, input: Sample<'_>) -> InputUse {
        let valid = |x: &[f64]| {
            x.iter().all(|v| v.is_finite())
                && self.input_range.as_ref().is_none_or(|(lo, hi)| {
                    x.iter()
                        .zip(lo.iter().zip(hi))
                        .all(|(v, (l, h))| (*l..=*h).contains(v))
                })
        };
        match input {
            Sample::Fresh(x) if valid(x) => {
                self.input.copy_from_slice(x);
                self.valid_input = true;
                self.input_age = 0;
                return InputUse::Fresh;
            }
            Sample::Stale(x) if valid(x) && !self.valid_input => {
                // A repeated reading before any fresh one is still the best known.
                self.input.copy_from_slice(x);
                self.valid_input = true;
                self.input_age = 1;
            }
            _ => self.input_age = self.input_age.saturating_add(1),
        }
        if self.valid_input && self.input_age <= self.options.input_hold {
            return InputUse::Held {
                age: self.input_age,
            };
        }
        match &self.fallback {
            Some(f) => {
                self.input.copy_from_slice(f);
                InputUse::Fallback
            }
            None if self.valid_input => InputUse::Fallback,
            None => InputUse::None,
        }
    }

    /// The safe-stop command: on the double integrator `-dx / dt` (at rest
    /// one period later), 0 where `dx` is not finite, clipped to the limit
    /// (a quotient that overflows is clipped like any other); on another
    /// plant ([`Self::with_plant`]) the zero command.
    pub(super) fn safe_stop(&mut self, plant_state: &[f64], faults: &mut Faults) {
        let (d, dt) = (self.d, self.dt);
        if self.tracker.system().as_double_integrator().is_some() {
            for (c, v) in self.command.iter_mut().zip(&plant_state[d..]) {
                *c = if v.is_finite() { -v / dt } else { 0.0 };
            }
        } else {
            self.command.fill(0.0);
        }
        self.clip(faults);
    }

    /// Every entry of the command within `[-max_command, max_command]`
    /// (finite: an infinity is clipped, a NaN, which no path gives, becomes
    /// 0).
    pub(super) fn clip(&mut self, faults: &mut Faults) {
        let max = self.options.max_command.unwrap_or(f64::MAX);
        for c in &mut self.command {
            if c.is_nan() {
                *c = 0.0;
                faults.command_clipped = true;
            } else if c.abs() > max {
                *c = c.clamp(-max, max);
                faults.command_clipped = true;
            }
        }
    }
}
