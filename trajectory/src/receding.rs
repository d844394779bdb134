//! Receding-horizon retrieval: eq. (19)-(20) over the next `H` states,
//! re-solved every control step without allocation.

use crate::retrieve::{Retriever, Trajectory};
use crate::TrajectoryError;

/// Retrieval over a sliding window of at most `H` predicted states (e.g. the
/// most likely states of the forward variable for the next `H` steps), so
/// that a controller can re-plan every step. The window's last step follows
/// The conventions' border rule like any trajectory end. Storage for `H` steps is
/// allocated once, at construction.
#[derive(Debug, Clone, PartialEq)]
pub struct RecedingHorizon {
    retriever: Retriever,
    horizon: usize,
    plan: Trajectory,
}

impl RecedingHorizon {
    /// A planner over windows of up to `horizon` steps.
    ///
    /// # Errors
    /// [`TrajectoryError::ZeroHorizon`], [`TrajectoryError::Allocation`]
    /// when storage for `horizon` steps is not available.
    pub fn new(retriever: Retriever, horizon: usize) -> Result<Self, TrajectoryError> {
        if horizon == 0 {
            return Err(TrajectoryError::ZeroHorizon);
        }
        let plan = Trajectory::with_capacity(retriever.phi(), horizon)?;
        Ok(RecedingHorizon {
            retriever,
            horizon,
            plan,
        })
    }

    /// The window length `H`.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// The retriever underneath.
    pub fn retriever(&self) -> &Retriever {
        &self.retriever
    }

    /// The retriever underneath, to change (e.g. to add pinned copies of
    /// its states, [`Retriever::push_pinned_states`]); the plans' storage
    /// does not depend on it.
    pub fn retriever_mut(&mut self) -> &mut Retriever {
        &mut self.retriever
    }

    /// Plans from now on with `retriever` (other state Gaussians, e.g. those
    /// of new task frames), which gets the one it replaces: no allocation.
    ///
    /// # Errors
    /// [`TrajectoryError::Replaced`] when its states or operator `Phi`
    /// differ from those of the retriever it replaces (both unchanged).
    pub fn swap_retriever(&mut self, retriever: &mut Retriever) -> Result<(), TrajectoryError> {
        if retriever.num_states() != self.retriever.num_states()
            || retriever.phi() != self.retriever.phi()
        {
            return Err(TrajectoryError::Replaced {
                states: retriever.num_states(),
                expected: self.retriever.num_states(),
            });
        }
        std::mem::swap(&mut self.retriever, retriever);
        Ok(())
    }

    /// The last plan (empty before the first).
    pub fn last_plan(&self) -> &Trajectory {
        &self.plan
    }

    /// Re-plans over `window` (1 to `H` predicted states, the first being
    /// the current step), eq. (19)-(20); allocation-free.
    ///
    /// # Errors
    /// [`TrajectoryError::Horizon`] for a window longer than `H`, and those
    /// of [`Retriever::retrieve`].
    pub fn plan(&mut self, window: &[usize], scale: f64) -> Result<&Trajectory, TrajectoryError> {
        if window.len() > self.horizon {
            return Err(TrajectoryError::Horizon {
                horizon: self.horizon,
                found: window.len(),
            });
        }
        self.retriever
            .retrieve_into(window, scale, &mut self.plan)?;
        Ok(&self.plan)
    }

    /// Re-plans at step `step` of a predicted sequence `states`: over
    /// `states[step..min(step + H, len)]`.
    ///
    /// # Errors
    /// [`TrajectoryError::Index`] for `step >= states.len()`, and those of
    /// [`Self::plan`].
    pub fn plan_at(
        &mut self,
        states: &[usize],
        step: usize,
        scale: f64,
    ) -> Result<&Trajectory, TrajectoryError> {
        if step >= states.len() {
            return Err(TrajectoryError::Index {
                what: "step",
                index: step,
                len: states.len(),
            });
        }
        let end = step.saturating_add(self.horizon).min(states.len());
        self.plan(&states[step..end], scale)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gauss::Gaussian;

    #[test]
    fn window_plans_match_batch_retrieval_of_the_window() {
        let g0 = Gaussian::from_slices(&[0.0, 0.0], &[0.01, 0.0, 0.0, 1.0]).unwrap();
        let g1 = Gaussian::from_slices(&[1.0, 0.0], &[0.02, 0.001, 0.001, 0.5]).unwrap();
        let r = Retriever::new(&[g0, g1], 2, 0.1).unwrap();
        let states: Vec<usize> = (0..30).map(|t| usize::from(t >= 12)).collect();
        let mut rh = RecedingHorizon::new(r.clone(), 10).unwrap();
        for step in [0, 5, 25, 29] {
            let end = (step + 10).min(30);
            let expect = r.retrieve(&states[step..end], 1.5).unwrap();
            let got = rh.plan_at(&states, step, 1.5).unwrap();
            assert_eq!(got, &expect);
        }
        assert!(rh.plan_at(&states, 30, 1.0).is_err());
        assert!(matches!(
            rh.plan(&states[..11], 1.0),
            Err(TrajectoryError::Horizon {
                horizon: 10,
                found: 11
            })
        ));
        assert_eq!(
            RecedingHorizon::new(r, 0),
            Err(TrajectoryError::ZeroHorizon)
        );
    }
}
