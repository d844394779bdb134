//! The controller interface every tracking controller implements.

/// A feedback controller that follows its own current reference: given the
/// measured state, the command, after which the controller moves to its next
/// step. A controller that re-plans (e.g. [`crate::LqrTracker::set_reference`])
/// is given its new reference between calls, so an online loop keeps one
/// controller.
///
/// For the trackers of this crate on the double integrator the state is
/// `xi = [x, dx]` (`2D` values) and the command the acceleration `nu` (`D`
/// values) of conventions section 5. The command is written into a caller's buffer
/// so that a control loop allocates nothing per step.
pub trait Controller {
    /// The error a command can fail with.
    type Error: std::error::Error + Send + Sync + 'static;

    /// Number of entries of the measured state.
    fn state_dim(&self) -> usize;

    /// Number of entries of the command.
    fn command_dim(&self) -> usize;

    /// Writes the command for the measured `state` at the current step into
    /// `command`, then advances to the next step.
    ///
    /// # Errors
    /// When `state` or `command` have the wrong length, the state is not
    /// finite, or the controller's reference has no step left.
    fn command(&mut self, state: &[f64], command: &mut [f64]) -> Result<(), Self::Error>;
}
