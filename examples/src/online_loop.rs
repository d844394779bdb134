//! The user's model of [`crate::user_model`] driving the arm online, the
//! handover's loop (section 4.2) through `online::OnlineController`: every
//! 0.04 s the forward filter observes the arm's own `[q, dq]`, a look-ahead
//! copy predicts the next states, the window is retrieved and the LQR gain
//! of the step gives the command; the run stops at the task's natural end.
//! The Student-t's heavy tails keep the forward variable from vanishing
//! when the arm lags behind a state.
use crate::arm::{self, distance, START};
use crate::user_model::{self, DT, R};
use crate::ExampleError;
use online::{OnlineController, OnlineOptions};
use robot_sim::{Space, Tracker, Vector7, DEFAULT_DT};
use std::fmt;

/// What [`run`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct OnlineRun {
    /// Control steps until the natural end.
    pub steps: usize,
    /// The state followed at each step.
    pub states: Vec<usize>,
    /// Steps at which the forward variable vanished (the state was held).
    pub vanished_steps: usize,
    /// Distance between the arm's `[q6, q7]` at the end and the last state's location (rad).
    pub final_error: f64,
    /// The demonstrations' lengths (steps).
    pub demo_steps: Vec<usize>,
}

/// Fits the user's model as [`user_model::run`] does (seed `seed`) and
/// drives joints 6 and 7 with the online controller, at most `4` times the
/// longest demonstration.
///
/// # Errors
/// Those of each layer; [`ExampleError::Check`] when the natural end is not
/// reached in time.
pub fn run(seed: u64) -> Result<OnlineRun, ExampleError> {
    let (fitted, demo_steps) = user_model::fit_demonstrations(seed)?;
    let model = &fitted.model;
    let options = OnlineOptions::new(R)?.with_window(10, 50)?;
    let mut ctrl = OnlineController::from_model(model, options)?;

    let mut world = arm::wam()?;
    let space = Space::Joint(vec![5, 6]);
    let tracker = Tracker::new(space, DT, DEFAULT_DT, Vector7::from(START))?;
    let mut xi = [0.0; 4];
    let limit = 4 * demo_steps.iter().max().copied().unwrap_or(1);
    let (mut states, mut vanished_steps) = (Vec::new(), 0);
    loop {
        let (q, qd) = world.measured();
        tracker.state(world.arm().model(), q, qd, &mut xi)?;
        // zeta_t = [q, dq] is the arm's state itself (nb_deriv = 2).
        let step = ctrl.step(Some(&xi), &[], &xi)?;
        states.push(step.state);
        vanished_steps += usize::from(step.vanished);
        tracker.advance(&mut world, step.command)?;
        // The natural end (the arm, with its own dynamics under the
        // double integrator's commands, need not settle within one sd).
        if step.ended {
            break;
        }
        if states.len() >= limit {
            return Err(ExampleError::Check(format!(
                "no natural end in {limit} steps (state {})",
                step.state
            )));
        }
    }
    let (q, qd) = world.measured();
    tracker.state(world.arm().model(), q, qd, &mut xi)?;
    let last = model.emissions()[model.num_states() - 1].location();
    Ok(OnlineRun {
        steps: states.len(),
        states,
        vanished_steps,
        final_error: distance(&xi[..2], last.as_slice()),
        demo_steps,
    })
}

impl fmt::Display for OnlineRun {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mut visits = Vec::new();
        for &s in &self.states {
            match visits.last_mut() {
                Some((last, n)) if *last == s => *n += 1,
                _ => visits.push((s, 1)),
            }
        }
        writeln!(
            f,
            "online (filter observing the arm, 10 past + 50 planned steps, r = {R}): natural end after {} steps \
             (demonstrations {:?}), {} steps with a vanished forward variable",
            self.steps, self.demo_steps, self.vanished_steps
        )?;
        writeln!(f, "states followed (state, steps): {visits:?}")?;
        write!(
            f,
            "arm: {:.4} rad from the last state's location",
            self.final_error
        )
    }
}
