//! The online controller of section 3.3 and 4.2: filter -> predictor ->
//! receding-horizon retrieval -> LQR gains, one control period per call.

use crate::OnlineError;
use duration::DurationModel;
use gauss::GaussianView;
use hsmm::{most_likely_state, Emission, Filter, Hsmm, Model, NaturalEnd};
use lqr::{Controller, DoubleIntegrator, LqrTracker, Reference};
use trajectory::{RecedingHorizon, Retriever, Trajectory};

/// The settings of an [`OnlineController`], checked once, at construction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnlineOptions {
    r: f64,
    past: usize,
    ahead: usize,
    scale: f64,
    feedforward: bool,
}

impl OnlineOptions {
    /// Control weight `R = r I` (eq. 21), a window of 10 past and 50
    /// planned steps, `scale` 1, no feed-forward.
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
        })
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

/// What one [`OnlineController::step`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnlineStep<'a> {
    /// The step index, from 0.
    pub step: usize,
    /// The state followed (conventions section 3, last rule).
    pub state: usize,
    /// `h_t` of eq. (3); the last defined `h` when `vanished`.
    pub h: &'a [f64],
    /// The reference of this step, `zeta_hat_t` (`D nb_deriv` values, the conventions
    /// section 4) of the re-planned window.
    pub reference: &'a [f64],
    /// The command `nu_t` (`D` values, an acceleration).
    pub command: &'a [f64],
    /// Every `alpha_t` is 0 (the sequence outran every `dmax`): the state is held.
    pub vanished: bool,
    /// The task's natural end is reached at this step (conventions section 8).
    pub finished: bool,
}

/// The paper's online controller (section 3.3, used in 4.2): every control
/// period, one step of the forward filter (eq. 3, durations conditioned on
/// the input), a look-ahead predictor (a copy of the filter run ahead
/// without observations, the input held) that gives the next states, a
/// receding-horizon retrieval (eq. 19-20) over the past and predicted
/// states, and the infinite-horizon LQR gain of the current step (eq.
/// 21-22) on the double integrator: `nu_t = K_t ([x_hat_t, dx_hat_t] - xi_t)`.
///
/// The state followed is conventions section 3's: in a left-right model (no
/// transition to a lower state) `s_t = max(s_{t-1}, argmax_i h_t,i)`, so
/// the reference never returns to an earlier state when a new input
/// re-shapes the durations; otherwise `argmax_i h_t,i` (ties to the lower
/// index). Predicted states follow the same rule from `s_t` on.
///
/// [`OnlineController::step`] allocates nothing after the first call (for
/// `D <= 3` and duration GMMs of up to 16 components).
pub struct OnlineController<'m, E, D: DurationModel> {
    filter: Filter<'m, E, D>,
    ahead: Filter<'m, E, D>,
    planner: RecedingHorizon,
    reference: Reference,
    tracker: LqrTracker,
    options: OnlineOptions,
    left_right: bool,
    d: usize,
    nb_deriv: usize,
    past: Vec<usize>,
    window: Vec<usize>,
    state: Option<usize>,
    h: Vec<f64>,
    command: Vec<f64>,
    end: NaturalEnd,
    steps: usize,
}

impl<'m, E: Emission + GaussianView, D: DurationModel> OnlineController<'m, E, D>
where
    D::Distribution: Clone,
{
    /// The controller of a model with its sampling: the retrieval uses its
    /// emissions, `nb_deriv` and `dt`.
    ///
    /// # Errors
    /// Those of [`Retriever::new`] and [`OnlineController::new`].
    pub fn from_model(model: &'m Model<E, D>, options: OnlineOptions) -> Result<Self, OnlineError> {
        let retriever = Retriever::new(model.emissions(), model.nb_deriv().get(), model.dt())?;
        Self::new(model.hsmm(), retriever, options)
    }
}

impl<'m, E: Emission, D: DurationModel> OnlineController<'m, E, D>
where
    D::Distribution: Clone,
{
    /// The controller of `model`, retrieving with `retriever` (built from
    /// the model's emissions, its `nb_deriv` and `dt`; the LQR runs on the
    /// double integrator with that `dt`).
    ///
    /// # Errors
    /// [`OnlineError::Mismatch`] when the retriever's states or dimension
    /// differ from the model's, and those of the planner and the LQR.
    pub fn new(
        model: &'m Hsmm<E, D>,
        retriever: Retriever,
        options: OnlineOptions,
    ) -> Result<Self, OnlineError> {
        let phi = retriever.phi();
        let (d, nb_deriv, dt) = (phi.position_dim(), phi.nb_deriv(), phi.dt());
        for (what, m, r) in [
            ("states", model.num_states(), retriever.num_states()),
            ("emission dimensions", model.emission_dim(), d * nb_deriv),
        ] {
            if m != r {
                return Err(OnlineError::Mismatch {
                    what,
                    model: m,
                    retriever: r,
                });
            }
        }
        let window = options.past + options.ahead;
        let planner = RecedingHorizon::new(retriever, window)?;
        let mut start = vec![0.0; d * d];
        start.iter_mut().step_by(d + 1).for_each(|v| *v = 1.0);
        let reference = Reference::new(d, nb_deriv, &vec![0.0; d * nb_deriv], &start)?;
        let system = DoubleIntegrator::new(d, dt)?;
        let tracker =
            LqrTracker::infinite_horizon(system, &reference, options.r, options.feedforward)?;
        let k = model.num_states();
        let left_right = model
            .transition()
            .iter()
            .enumerate()
            .all(|(j, row)| row[..j].iter().all(|&a| a == 0.0));
        Ok(OnlineController {
            filter: Filter::new(model),
            ahead: Filter::new(model),
            planner,
            reference,
            tracker,
            options,
            left_right,
            d,
            nb_deriv,
            past: Vec::with_capacity(options.past + 1),
            window: Vec::with_capacity(window),
            state: None,
            h: vec![0.0; k],
            command: vec![0.0; d],
            end: NaturalEnd::new(),
            steps: 0,
        })
    }

    /// One control period: `observation` (`None`: the filter runs without
    /// observations, every `N = 1`; else `zeta_t`, `E` values), the input
    /// `u_t` (`input_dim` values) conditioning the durations, and the
    /// measured `plant_state` `xi_t = [x, dx]` (`2D` values) give the
    /// command `nu_t`.
    ///
    /// # Errors
    /// [`OnlineError::Dimension`] / [`OnlineError::NonFinite`] for a bad
    /// input or plant state and [`OnlineError::Hsmm`] for a bad observation
    /// (the controller is then unchanged); the filter's, retrieval's and
    /// LQR's errors otherwise.
    pub fn step(
        &mut self,
        observation: Option<&[f64]>,
        input: &[f64],
        plant_state: &[f64],
    ) -> Result<OnlineStep<'_>, OnlineError> {
        let step = self.steps;
        let model = self.filter.model();
        for (what, expected, found) in [
            ("input", model.input_dim(), input.len()),
            ("plant state", 2 * self.d, plant_state.len()),
        ] {
            if expected != found {
                return Err(OnlineError::Dimension {
                    step,
                    what,
                    expected,
                    found,
                });
            }
        }
        if plant_state.iter().any(|v| !v.is_finite()) {
            return Err(OnlineError::NonFinite {
                step,
                what: "plant state",
            });
        }
        let now = self.filter.step(observation, input)?;
        let vanished = now.vanished;
        self.h.copy_from_slice(now.h);
        let state = self.follow(self.state, &self.h);
        self.state = Some(state);
        self.steps += 1;
        let finished = self.end.reached(&self.filter, state);

        // The next states, predicted with the input held.
        self.ahead.clone_from(&self.filter);
        self.window.clear();
        self.window.extend_from_slice(&self.past);
        let at = self.window.len();
        self.window.push(state);
        let mut predicted = state;
        for _ in 1..self.options.ahead {
            let next = self.ahead.step(None, input)?;
            predicted = follow(self.left_right, Some(predicted), next.h);
            self.window.push(predicted);
        }
        let plan = self.planner.plan(&self.window, self.options.scale)?;
        let reference = plan.zeta_row(at)?;
        self.reference
            .assign(self.d, self.nb_deriv, reference, plan.position_cov(at)?)?;
        self.tracker.set_reference(&self.reference)?;
        self.tracker.command(plant_state, &mut self.command)?;

        if self.options.past > 0 {
            if self.past.len() == self.options.past {
                self.past.remove(0);
            }
            self.past.push(state);
        }
        Ok(OnlineStep {
            step,
            state,
            h: &self.h,
            reference,
            command: &self.command,
            vanished,
            finished,
        })
    }

    fn follow(&self, last: Option<usize>, h: &[f64]) -> usize {
        follow(self.left_right, last, h)
    }

    /// Steps done.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The last state followed (`None` before the first step).
    pub fn state(&self) -> Option<usize> {
        self.state
    }

    /// True when the model is left-right (no transition to a lower state),
    /// so the state followed never decreases.
    pub fn is_left_right(&self) -> bool {
        self.left_right
    }

    /// The states of the last re-planning window: the past ones, the
    /// current one, the predicted ones.
    pub fn window(&self) -> &[usize] {
        &self.window
    }

    /// The last plan: the retrieval over [`Self::window`] (eq. 19-20).
    pub fn plan(&self) -> &Trajectory {
        self.planner.last_plan()
    }

    /// The forward filter (its durations are those of the last input).
    pub fn filter(&self) -> &Filter<'m, E, D> {
        &self.filter
    }

    /// `D`: entries of the command (the plant state has `2D`).
    pub fn command_dim(&self) -> usize {
        self.d
    }
}

/// conventions section 3's state: `max(last, argmax h)` in a left-right model,
/// else `argmax h` (ties to the lower index).
fn follow(left_right: bool, last: Option<usize>, h: &[f64]) -> usize {
    let best = most_likely_state(h);
    match last {
        Some(last) if left_right => best.max(last),
        _ => best,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_followed_state_is_monotone_only_in_a_left_right_model() {
        let h = [0.6, 0.4];
        assert_eq!(follow(true, Some(1), &h), 1);
        assert_eq!(follow(false, Some(1), &h), 0);
        assert_eq!(follow(true, None, &h), 0);
        assert_eq!(follow(true, Some(0), &[0.5, 0.5]), 0, "ties to the lower");
        assert_eq!(follow(true, Some(0), &[0.4, 0.6]), 1);
    }

    #[test]
    fn options_are_checked() {
        assert!(OnlineOptions::new(0.0).is_err());
        assert!(OnlineOptions::new(f64::NAN).is_err());
        let o = OnlineOptions::new(1e-3).unwrap();
        assert!(o.with_window(3, 0).is_err());
        assert!(o.with_window(usize::MAX, 1).is_err());
        assert!(o.with_scale(-1.0).is_err());
        assert!(o.with_window(0, 1).is_ok());
    }
}
