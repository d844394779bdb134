//! Sensor faults: how a step's samples are given when they are missing or
//! invalid ([`Sample`]), and what the controller did about them ([`Faults`]).
//!
//! The policy, one rule per fault (see [`crate::OnlineController::step_sensed`]):
//! - **Observation** missing, stale (a frozen frame), not finite, or an
//!   outlier that no state can have (every emission likelihood 0 or not
//!   finite, which would make the forward variable vanish for good): the
//!   filter steps without it (every `N_t,i = 1` in eq. 3): `h` follows the
//!   model's own timing, the proactive path. A stale frame is never
//!   weighed twice.
//! - **Input** missing, stale or invalid (not finite, or outside the range
//!   set by [`crate::OnlineController::set_input_range`], e.g. a force
//!   spike): the last valid input is held for up to the hold time
//!   ([`crate::OnlineOptions::with_input_hold`]); past it, the durations are
//!   conditioned on the fallback input
//!   ([`crate::OnlineController::set_fallback_input`], e.g. the training
//!   mean: the model's nominal timing) or, without one, stay conditioned on
//!   the last valid input. With no valid input yet and no fallback, the
//!   step is a safe stop and the filter waits: the step reports the last
//!   state followed (0 before any), the last `h` (the prior before any),
//!   and a reference at rest at the measured position.
//! - **Plant state** not finite: the filter and the plan advance, the
//!   command is a safe stop.
//! - **Forward variable vanished** (every `alpha_t = 0`): the last `h` is
//!   held (conventions section 3), reported in [`crate::OnlineStep::vanished`].
//! - **Command**: always finite; each entry is clipped to
//!   [`crate::OnlineOptions::with_max_command`]; a command that is not
//!   finite becomes a safe stop.
//!
//! A safe stop is the acceleration `-dx / dt` that brings the double
//! integrator to rest in one period (clipped to the limit), or 0 when the
//! velocity is not known.

/// One sensor sample of a control period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Sample<'a> {
    /// A new reading.
    Fresh(&'a [f64]),
    /// A reading known to repeat an earlier one (a frozen frame, a held
    /// value): used as an input only within the hold time, never as an
    /// observation.
    Stale(&'a [f64]),
    /// No reading (a dropped frame, a lost tracker).
    Missing,
}

impl<'a> Sample<'a> {
    /// `Fresh(x)` for `Some(x)`, `Missing` for `None`.
    pub fn from_option(x: Option<&'a [f64]>) -> Self {
        x.map_or(Sample::Missing, Sample::Fresh)
    }

    /// The values, fresh or stale.
    pub fn values(&self) -> Option<&'a [f64]> {
        match *self {
            Sample::Fresh(x) | Sample::Stale(x) => Some(x),
            Sample::Missing => None,
        }
    }
}

/// Which input conditioned the durations of a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InputUse {
    /// The step's own input.
    Fresh,
    /// The last valid input, `age` periods old (`1..=` the hold).
    Held {
        /// Periods since the last valid input.
        age: usize,
    },
    /// Past the hold: the fallback input, or the last valid input when no
    /// fallback is set.
    Fallback,
    /// No valid input yet and no fallback: the filter did not step.
    None,
}

/// Why a step's command is a safe stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SafeStop {
    /// The plant state holds NaN or infinity.
    PlantState,
    /// No valid input was ever given and no fallback is set.
    NoInput,
    /// The tracker's command was not finite.
    Command,
}

/// The faults met by one step and what was done (the module doc's policy).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Faults {
    /// The observation was given but not used (stale or not finite), or
    /// was missing: the filter stepped without it.
    pub observation_skipped: bool,
    /// The input that conditioned the durations.
    pub input: InputUse,
    /// The command is a safe stop, and why.
    pub safe_stop: Option<SafeStop>,
    /// Some entry of the command was clipped to the limit.
    pub command_clipped: bool,
}

impl Faults {
    /// No fault.
    pub const NONE: Faults = Faults {
        observation_skipped: false,
        input: InputUse::Fresh,
        safe_stop: None,
        command_clipped: false,
    };

    /// True when nothing went wrong.
    pub fn is_none(&self) -> bool {
        *self == Faults::NONE
    }
}
