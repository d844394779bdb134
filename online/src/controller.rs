//! The online controller (ours, for the handover of 4.2): filter -> predictor ->
//! receding-horizon retrieval -> LQR gains, one control period per call.

use crate::fault::{Faults, SafeStop};
use crate::options::command_bound;
use crate::{OnlineError, OnlineOptions};
use duration::DurationModel;
use gauss::GaussianView;
use hsmm::filter::ModelRef;
use hsmm::reproduce::NaturalEnd;
use hsmm::{most_likely_state, Emission, Filter, HsmmError, Model};
use lqr::{Controller, DoubleIntegrator, LinearSystem, LqrTracker, Reference};
use trajectory::{RecedingHorizon, Retriever, Trajectory, TrajectoryError};

mod faults;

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
    /// The task's natural end (conventions section 8) has been reached, at
    /// this step or before: from then on the controller holds the goal
    /// ([`OnlineController::goal`]) instead of re-planning.
    pub ended: bool,
    /// The task is done: it has [`Self::ended`] and the plant has settled
    /// at the goal, its position within one standard deviation of it (the
    /// Mahalanobis distance under the goal's covariance at most 1) and, on
    /// the double integrator, its velocity within one standard deviation a
    /// second. Stepping on holds the goal.
    pub finished: bool,
    /// A state's duration was conditioned on the input clamped to its
    /// learned range ([`hsmm::filter::FilterStep::clamped`]).
    pub clamped: bool,
    /// The sensor faults met and what was done ([`crate::fault`]); always
    /// [`Faults::NONE`] from [`OnlineController::step`].
    pub faults: Faults,
}

/// The online controller (ours; the paper, 4.2, does not detail one): every control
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
    window: Vec<usize>,
    state: Option<usize>,
    h: Vec<f64>,
    command: Vec<f64>,
    end: NaturalEnd,
    steps: usize,
    dt: f64,
    input: Vec<f64>,
    valid_input: bool,
    input_age: usize,
    fallback: Option<Vec<f64>>,
    input_range: Option<(Vec<f64>, Vec<f64>)>,
    hold_reference: Vec<f64>,
    /// From the natural end on: the goal held (`zeta` at rest, `D nb_deriv`
    /// values) and the Cholesky factor of its position covariance (`D x D`,
    /// row-major, lower), room reserved at construction.
    ended: bool,
    /// The states followed, the last `past + ahead` of them (the goal's plan).
    followed: Vec<usize>,
    goal: Vec<f64>,
    goal_cov: Vec<f64>,
    goal_chol: Vec<f64>,
    scratch: Vec<f64>,
    /// The first of the retriever's copies of the states pinned at the
    /// start and at the end ([`OnlineController::with_ends`]).
    pins: Pins,
    /// The states of a plan with its pinned copies (room for a window).
    pinned: Vec<usize>,
}

/// Where [`OnlineController::with_ends`] put the pinned copies of the
/// states in the retriever (`first + i` is state `i` pinned): at the
/// start, at the end, and at both (for a plan of one step, which is the
/// run's first and the goal's).
#[derive(Debug, Clone, Copy, Default)]
struct Pins {
    start: Option<usize>,
    end: Option<usize>,
    both: Option<usize>,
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
    pub fn from_model(
        model: &'m Model<E, D>,
        mut options: OnlineOptions,
    ) -> Result<Self, OnlineError> {
        let (nb_deriv, dt) = (model.nb_deriv().get(), model.dt());
        let retriever = Retriever::new(model.emissions(), nb_deriv, dt)?;
        options.max_command = options
            .max_command
            .or_else(|| Some(command_bound(model.emissions(), nb_deriv, dt)));
        Self::new(model.hsmm(), retriever, options)
    }
}

impl<'m, E: Emission, D: DurationModel> OnlineController<'m, E, D>
where
    D::Distribution: Clone,
{
    /// The controller of `model` (borrowed, or shared by an `Arc` for a
    /// `'static` controller), retrieving with `retriever` (built from the
    /// model's emissions, its `nb_deriv` and `dt`; the LQR runs on the
    /// double integrator with that `dt`).
    ///
    /// # Errors
    /// [`OnlineError::Mismatch`] when the retriever's states or dimension
    /// differ from the model's, and those of the planner and the LQR.
    pub fn new(
        model: impl Into<ModelRef<'m, E, D>>,
        retriever: Retriever,
        options: OnlineOptions,
    ) -> Result<Self, OnlineError> {
        Self::observing(model.into(), retriever, options, 1)
    }

    /// [`Self::new`] for a model whose observation is the retriever's seen
    /// from `frames` task frames, stacked (a [`hsmm::TpGaussian`] model).
    pub(crate) fn observing(
        model: ModelRef<'m, E, D>,
        retriever: Retriever,
        options: OnlineOptions,
        frames: usize,
    ) -> Result<Self, OnlineError> {
        let phi = retriever.phi();
        let (d, nb_deriv, dt) = (phi.position_dim(), phi.nb_deriv(), phi.dt());
        for (what, m, r) in [
            ("states", model.num_states(), retriever.num_states()),
            (
                "emission dimensions",
                model.emission_dim(),
                frames * d * nb_deriv,
            ),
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
        let left_right = model
            .transition()
            .iter()
            .enumerate()
            .all(|(j, row)| row[..j].iter().all(|&a| a == 0.0));
        Ok(OnlineController {
            filter: Filter::new(model.clone()),
            ahead: Filter::new(model.clone()),
            planner,
            reference,
            tracker,
            options,
            left_right,
            d,
            nb_deriv,
            window: Vec::with_capacity(window),
            state: None,
            h: model.prior().to_vec(),
            command: vec![0.0; d],
            end: NaturalEnd::new(),
            steps: 0,
            dt,
            input: vec![0.0; model.input_dim()],
            valid_input: model.input_dim() == 0,
            input_age: 0,
            fallback: None,
            input_range: None,
            hold_reference: vec![0.0; d * nb_deriv],
            ended: false,
            followed: Vec::with_capacity(window),
            goal: vec![0.0; d * nb_deriv],
            goal_cov: vec![0.0; d * d],
            goal_chol: vec![0.0; d * d],
            scratch: vec![0.0; d],
            pins: Pins::default(),
            pinned: Vec::with_capacity(window),
        })
    }

    /// This controller starting and ending its plans where asked (ours,
    /// beyond the paper, as `adhsmm reproduce --start --end`): a plan that
    /// begins at the run's first step starts at `start`, and the goal held
    /// from the natural end is `end`, each pinned with
    /// [`trajectory::PIN`] times its state's position covariance
    /// ([`trajectory::Retriever::push_pinned_states`]). Eq. (19) alone
    /// starts near the first state's mean and ends near the last one's.
    ///
    /// # Errors
    /// [`OnlineError::Trajectory`] for a position of another `D` or not
    /// finite.
    pub fn with_ends(
        mut self,
        start: Option<&[f64]>,
        end: Option<&[f64]>,
    ) -> Result<Self, OnlineError> {
        let retriever = self.planner.retriever_mut();
        if let Some(x) = start {
            self.pins.start = Some(retriever.push_pinned_states(x, trajectory::PIN)?);
        }
        if let Some(x) = end {
            self.pins.end = Some(retriever.push_pinned_states(x, trajectory::PIN)?);
        }
        if let (Some(a), Some(b)) = (start, end) {
            // Two pins of one covariance at one step: their product, at the
            // midpoint with half the covariance (as a batch reproduction of
            // one step takes them).
            let mid: Vec<f64> = a.iter().zip(b).map(|(a, b)| 0.5 * (a + b)).collect();
            self.pins.both = Some(retriever.push_pinned_states(&mid, 0.5 * trajectory::PIN)?);
        }
        Ok(self)
    }

    /// This controller driving `plant` instead of the double integrator:
    /// any `xi_{t+1} = A xi_t + B nu_t` whose state is whole blocks of the
    /// reference's `D` (`[x]`, `[x, dx]`, `[x, dx, ddx]`: the first `k`
    /// blocks of `zeta_hat_t` are its target, eq. 21-22 with `Q_t =
    /// diag((Sigma^x_t)^-1, 0)`). The plant state then has the system's
    /// `n` values and the command its `m`; a safe stop is the zero
    /// command (the double integrator's `-dx / dt` needs its structure);
    /// without a feed-forward (the double integrator's alone). Each
    /// re-plan solves a DARE of size `n` (the double integrator's per-axis
    /// path and its allocation-free steps are its own).
    ///
    /// # Errors
    /// [`OnlineError::Lqr`] when the system's state is not whole blocks of
    /// `D`, or a feed-forward was asked.
    pub fn with_plant(mut self, plant: LinearSystem) -> Result<Self, OnlineError> {
        self.tracker = LqrTracker::infinite_horizon(
            plant,
            &self.reference,
            self.options.r,
            self.options.feedforward,
        )?;
        self.command = vec![0.0; self.tracker.system().command_dim()];
        Ok(self)
    }

    /// The position covariance `Sigma^x_t` of the last step's reference
    /// (`D x D` row-major, eq. 20, scaled): `Q_t` of eq. 22 is its
    /// inverse. `None` before the first step.
    pub fn covariance(&self) -> Option<&[f64]> {
        if self.ended {
            return Some(&self.goal_cov);
        }
        if self.window.is_empty() {
            return None;
        }
        let at = self.window.len().saturating_sub(self.options.ahead);
        self.planner.last_plan().position_cov(at).ok()
    }

    /// The goal held since the natural end (`zeta` at rest: the position
    /// at the end of a plan over the last `past + ahead` states followed,
    /// every derivative 0), or `None` before it.
    pub fn goal(&self) -> Option<&[f64]> {
        self.ended.then_some(&self.goal[..])
    }

    /// The plant the commands drive ([`Self::with_plant`]; the double
    /// integrator by default).
    pub fn plant(&self) -> &LinearSystem {
        self.tracker.system()
    }

    /// The LQR gain `K_t` of the last step (eq. 22), `m x n` row-major
    /// (`m` = [`Self::command_dim`], `n` the plant state's size): the
    /// command was `K_t (target_t - xi_t)` (before the first step, the
    /// gain of the initial reference: the origin, identity covariance).
    pub fn gain(&self) -> &[f64] {
        let (m, n) = (self.command.len(), self.tracker.system().state_dim());
        &self.tracker.gains()[..m * n]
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
            (
                "plant state",
                self.tracker.system().state_dim(),
                plant_state.len(),
            ),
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
        if input.iter().any(|v| !v.is_finite()) {
            return Err(OnlineError::NonFinite {
                step,
                what: "input",
            });
        }
        self.input.copy_from_slice(input);
        (self.valid_input, self.input_age) = (true, 0);
        self.advance(observation, plant_state, None)
    }

    /// Filter, predictor, plan and command of one period, with the input in
    /// `self.input`. `faults` is `None` for [`Self::step`] (strict: an
    /// observation the filter refuses is an error), else the faults met so
    /// far (lenient: such an observation is skipped).
    fn advance(
        &mut self,
        observation: Option<&[f64]>,
        plant_state: &[f64],
        faults: Option<Faults>,
    ) -> Result<OnlineStep<'_>, OnlineError> {
        let step = self.steps;
        let lenient = faults.is_some();
        let mut faults = faults.unwrap_or(Faults::NONE);
        // The filter is unchanged when it refuses an observation (one whose
        // likelihood is not finite): a lenient step goes on without it.
        let (vanished, clamped) = match self.filter.step(observation, &self.input) {
            Ok(now) => {
                self.h.copy_from_slice(now.h);
                (now.vanished, now.clamped)
            }
            Err(HsmmError::NonFinite { .. }) if lenient && observation.is_some() => {
                faults.observation_skipped = true;
                let now = self.filter.step(None, &self.input)?;
                self.h.copy_from_slice(now.h);
                (now.vanished, now.clamped)
            }
            Err(e) => return Err(e.into()),
        };
        let state = self.follow(self.state, &self.h);
        self.state = Some(state);
        self.steps += 1;
        if self.followed.len() == self.options.past + self.options.ahead {
            self.followed.remove(0);
        }
        self.followed.push(state);
        let reached = self.end.reached(&self.filter, state);
        if self.ended {
            // The goal's one-step reference, from its start again.
            self.tracker.seek(0)?;
        } else {
            self.replan(state, reached)?;
        }
        if plant_state.iter().all(|v| v.is_finite()) {
            self.tracker.command(plant_state, &mut self.command)?;
            if self.command.iter().any(|v| !v.is_finite()) {
                faults.safe_stop = Some(SafeStop::Command);
            }
        } else {
            faults.safe_stop = Some(SafeStop::PlantState);
        }
        if faults.safe_stop.is_some() {
            self.safe_stop(plant_state, &mut faults);
        } else {
            self.clip(&mut faults);
        }

        let finished = self.ended && self.settled(plant_state);
        let reference = match self.ended {
            true => &self.goal[..],
            false => {
                let at = self.window.len().saturating_sub(self.options.ahead);
                self.planner.last_plan().zeta_row(at)?
            }
        };
        Ok(OnlineStep {
            step,
            state,
            h: &self.h,
            reference,
            command: &self.command,
            vanished,
            ended: self.ended,
            finished,
            clamped,
            faults,
        })
    }

    /// The look-ahead prediction and the receding-horizon plan of a step
    /// following `state`, and the tracker's reference; where the natural
    /// end is `reached`, the goal instead: the last row of a plan over the
    /// states followed so far (the end of a trajectory, as the batch
    /// reproduction ends at the natural end), at rest, held from then on.
    fn replan(&mut self, state: usize, reached: bool) -> Result<(), OnlineError> {
        // The next states, predicted with the input held.
        self.ahead.clone_from(&self.filter);
        // The past states and this one: the newest of those followed
        // (`state` the last of them).
        let from = self.followed.len().saturating_sub(self.options.past + 1);
        self.window.clear();
        self.window.extend_from_slice(&self.followed[from..]);
        let at = self.window.len() - 1;
        let mut predicted = state;
        let last = self.h.len().saturating_sub(1);
        for _ in 1..self.options.ahead {
            // In a left-right model the state followed never decreases:
            // once it is the last, so is every later one.
            if self.left_right && predicted == last {
                self.window.push(last);
                continue;
            }
            let next = self.ahead.step(None, &self.input)?;
            predicted = follow(self.left_right, Some(predicted), next.h);
            self.window.push(predicted);
        }
        if !reached {
            let at_start = from == 0 && self.steps == self.followed.len();
            let plan = plan_pinned(
                &mut self.planner,
                &mut self.pinned,
                &self.window,
                self.pins,
                [at_start, false],
                self.options.scale,
            )?;
            let reference = plan.zeta_row(at)?;
            self.reference
                .assign(self.d, self.nb_deriv, reference, plan.position_cov(at)?)?;
            self.tracker.set_reference(&self.reference)?;
            return Ok(());
        }
        self.hold_goal()
    }

    /// Holds the goal from now on: the end of a plan over the states
    /// followed so far (the last horizon of them), as a batch reproduction
    /// ends at its natural end, at rest.
    fn hold_goal(&mut self) -> Result<(), OnlineError> {
        let at_start = self.steps == self.followed.len();
        let plan = plan_pinned(
            &mut self.planner,
            &mut self.pinned,
            &self.followed,
            self.pins,
            [at_start, true],
            self.options.scale,
        )?;
        let d = self.d;
        let last = self.followed.len() - 1;
        self.goal.copy_from_slice(plan.zeta_row(last)?);
        self.goal[d..].fill(0.0);
        self.goal_cov.copy_from_slice(plan.position_cov(last)?);
        self.reference
            .assign(d, self.nb_deriv, &self.goal, &self.goal_cov)?;
        self.tracker.set_reference(&self.reference)?;
        cholesky(&self.goal_cov, &mut self.goal_chol, d);
        self.ended = true;
        Ok(())
    }

    /// Retrieves with `retriever` from the next step on (the product
    /// Gaussians of new task frames), which gets the one it replaces; a
    /// goal already held moves to the end of a plan under it.
    pub(crate) fn swap_retriever(&mut self, retriever: &mut Retriever) -> Result<(), OnlineError> {
        self.planner.swap_retriever(retriever)?;
        if self.ended {
            self.hold_goal()?;
        }
        Ok(())
    }

    /// Whether the plant is settled at the goal: its position (the first
    /// `D` values of its state) within one standard deviation of it, and on
    /// the double integrator its velocity within one a second.
    fn settled(&mut self, plant_state: &[f64]) -> bool {
        let d = self.d;
        if plant_state.len() < d || !plant_state.iter().all(|v| v.is_finite()) {
            return false;
        }
        for (s, (p, g)) in self
            .scratch
            .iter_mut()
            .zip(plant_state.iter().zip(&self.goal))
        {
            *s = p - g;
        }
        if mahalanobis_sq(&self.goal_chol, &mut self.scratch, d) > 1.0 {
            return false;
        }
        if self.tracker.system().as_double_integrator().is_none() {
            return true;
        }
        // The velocity over one second, against the same ellipse.
        self.scratch.copy_from_slice(&plant_state[d..2 * d]);
        mahalanobis_sq(&self.goal_chol, &mut self.scratch, d) <= 1.0
    }

    fn follow(&self, last: Option<usize>, h: &[f64]) -> usize {
        follow(self.left_right, last, h)
    }

    /// Control periods done (those of a [`SafeStop::NoInput`] included,
    /// which do not step the filter).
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

    /// Entries of the command: `D` on the double integrator (whose state
    /// has `2D`), the plant's `m` otherwise ([`Self::with_plant`]).
    pub fn command_dim(&self) -> usize {
        self.command.len()
    }
}

/// The lower Cholesky factor of the `d x d` row-major `a` into `l`
/// (symmetric positive definite; a pivot that is not positive is kept at
/// the smallest positive value, so that the factor stays usable).
fn cholesky(a: &[f64], l: &mut [f64], d: usize) {
    l.fill(0.0);
    for i in 0..d {
        for j in 0..=i {
            let mut s = a[i * d + j];
            for k in 0..j {
                s -= l[i * d + k] * l[j * d + k];
            }
            l[i * d + j] = if i == j {
                s.max(f64::MIN_POSITIVE).sqrt()
            } else {
                s / l[j * d + j]
            };
        }
    }
}

/// `v' Sigma^-1 v` for `Sigma = L L'` (`l` from [`cholesky`]), overwriting
/// `v` with `L^-1 v`.
fn mahalanobis_sq(l: &[f64], v: &mut [f64], d: usize) -> f64 {
    let mut norm = 0.0;
    for i in 0..d {
        let mut x = v[i];
        for j in 0..i {
            x -= l[i * d + j] * v[j];
        }
        v[i] = x / l[i * d + i];
        norm += v[i] * v[i];
    }
    norm
}

/// Plans over `states`, the first mapped to its copy pinned at the start
/// when it is the run's first step (`at[0]`) and the last to its copy
/// pinned at the end when it is the goal's (`at[1]`; a one-step plan that
/// is both takes the copy pinned at both): `pinned` holds the states
/// planned then.
fn plan_pinned<'p>(
    planner: &'p mut RecedingHorizon,
    pinned: &mut Vec<usize>,
    states: &[usize],
    pins: Pins,
    at: [bool; 2],
    scale: f64,
) -> Result<&'p Trajectory, TrajectoryError> {
    let both = pins.both.filter(|_| at[0] && at[1] && states.len() == 1);
    let start = pins.start.filter(|_| at[0] && both.is_none());
    let end = pins.end.filter(|_| at[1] && both.is_none());
    if start.is_none() && end.is_none() && both.is_none() {
        return planner.plan(states, scale);
    }
    pinned.clear();
    pinned.extend_from_slice(states);
    if let (Some(first), Some(s)) = (start.or(both), pinned.first_mut()) {
        *s += first;
    }
    if let (Some(first), Some(s)) = (end, pinned.last_mut()) {
        *s += first;
    }
    planner.plan(pinned, scale)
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
