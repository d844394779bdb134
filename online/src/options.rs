//! The settings of the online controller and the default limit of its
//! command.

use crate::OnlineError;
use gauss::GaussianView;

/// The settings of an [`OnlineController`](crate::OnlineController), checked once, at construction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnlineOptions {
    pub(crate) r: f64,
    pub(crate) past: usize,
    pub(crate) ahead: usize,
    pub(crate) scale: f64,
    pub(crate) feedforward: bool,
    pub(crate) input_hold: usize,
    /// `None`: [`command_bound`] of the model where the controller sees its
    /// emissions ([`OnlineController::from_model`](crate::OnlineController::from_model)), else the range
    /// of `f64`.
    pub(crate) max_command: Option<f64>,
}

impl OnlineOptions {
    /// Control weight `R = r I` (eq. 21), a window of 10 past and 50
    /// planned steps, `scale` 1, no feed-forward, an input held 25 periods
    /// (1 s at 0.04 s) when it fails, and commands limited to the model's
    /// [`command_bound`] ([`OnlineController::from_model`](crate::OnlineController::from_model); with
    /// [`OnlineController::new`](crate::OnlineController::new), which does not see the emissions' means,
    /// to the finite range of `f64`): every command is finite.
    ///
    /// # Errors
    /// [`OnlineError::InvalidOption`] for `r` not positive and finite.
    pub fn new(r: f64) -> Result<Self, OnlineError> {
        if !(r > 0.0 && r.is_finite()) {
            return Err(OnlineError::InvalidOption {
                name: "r",
                reason: "must be finite and > 0",
            });
        }
        Ok(OnlineOptions {
            r,
            past: 10,
            ahead: 50,
            scale: 1.0,
            feedforward: false,
            input_hold: 25,
            max_command: None,
        })
    }

    /// Periods for which [`OnlineController::step_sensed`](crate::OnlineController::step_sensed) holds the last
    /// valid input over missing or invalid ones before falling back (the
    /// policy of [`crate::fault`]); 0 falls back at once.
    pub fn with_input_hold(mut self, periods: usize) -> Self {
        self.input_hold = periods;
        self
    }

    /// Clips every entry of the command to `[-max, max]` (an acceleration;
    /// infinity: the finite range of `f64`), in place of the default.
    ///
    /// # Errors
    /// [`OnlineError::InvalidOption`] for `max` not positive.
    pub fn with_max_command(mut self, max: f64) -> Result<Self, OnlineError> {
        if max.is_nan() || max <= 0.0 {
            return Err(OnlineError::InvalidOption {
                name: "max_command",
                reason: "must be > 0",
            });
        }
        self.max_command = Some(max.min(f64::MAX));
        Ok(self)
    }

    /// The re-planning window: the states of the last `past` steps (for
    /// continuity with what was done) and `ahead` steps from the current one
    /// on (the current one included, so `ahead >= 1`).
    ///
    /// # Errors
    /// [`OnlineError::InvalidOption`] for `ahead = 0` or a window that
    /// overflows.
    pub fn with_window(mut self, past: usize, ahead: usize) -> Result<Self, OnlineError> {
        if ahead == 0 || past.checked_add(ahead).is_none() {
            return Err(OnlineError::InvalidOption {
                name: "window",
                reason: "needs ahead >= 1 and past + ahead within usize",
            });
        }
        (self.past, self.ahead) = (past, ahead);
        Ok(self)
    }

    /// The covariance scale `sigma` of eq. (20).
    ///
    /// # Errors
    /// [`OnlineError::InvalidOption`] for `scale` not positive and finite.
    pub fn with_scale(mut self, scale: f64) -> Result<Self, OnlineError> {
        if !(scale > 0.0 && scale.is_finite()) {
            return Err(OnlineError::InvalidOption {
                name: "scale",
                reason: "must be finite and > 0",
            });
        }
        self.scale = scale;
        Ok(self)
    }

    /// Adds the retrieved `ddx_hat_t` to the command (conventions section 5;
    /// needs `nb_deriv = 3`, else it is 0).
    pub fn with_feedforward(mut self, feedforward: bool) -> Self {
        self.feedforward = feedforward;
        self
    }
}

/// Times the largest command of the demonstrated region that
/// [`command_bound`] allows.
pub const COMMAND_BOUND_FACTOR: f64 = 10.0;

/// The default limit of the command (an acceleration) for a model with
/// `emissions`, `nb_deriv` blocks and period `dt`: [`COMMAND_BOUND_FACTOR`]
/// times the dead-beat command `span_x / dt^2 + span_dx / dt` that would
/// cancel, in one period, a position error across the whole region the
/// states cover (per axis, the means +- 3 sd) and a velocity error across
/// theirs (without velocities, `span_x / dt`); the largest over the axes.
/// A command beyond it would take the robot off the map of the task (a
/// plant state of 1e308 asks for one). The range of `f64` where the
/// emissions give no finite span.
pub fn command_bound<G: GaussianView>(emissions: &[G], nb_deriv: usize, dt: f64) -> f64 {
    let e = emissions.first().map_or(0, |g| g.view_mean().len());
    let d = e / nb_deriv.max(1);
    let span = |index: usize| {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for g in emissions {
            let (m, sd) = (g.view_mean()[index], g.view_cov()[(index, index)].sqrt());
            lo = lo.min(m - 3.0 * sd);
            hi = hi.max(m + 3.0 * sd);
        }
        hi - lo
    };
    let bound = (0..d)
        .map(|p| {
            let x = span(p);
            let v = if nb_deriv >= 2 { span(d + p) } else { x / dt };
            COMMAND_BOUND_FACTOR * (x / (dt * dt) + v / dt)
        })
        .fold(0.0, f64::max);
    if bound.is_finite() && bound > 0.0 {
        bound
    } else {
        f64::MAX
    }
}
