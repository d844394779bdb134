//! The controller interface every tracking controller implements.

/// A feedback controller: given the measured state at a step, the command.
///
/// For the trackers of this crate the state is `xi = [x, dx]` (`2D` values)
/// and the command the acceleration `nu` (`D` values) of the double
/// integrator of SPEC section 5. The command is written into a caller's
/// buffer so that a control loop allocates nothing per step.
pub trait Controller {
    /// The error a command can fail with.
    type Error: std::error::Error + Send + Sync + 'static;

    /// Number of entries of the measured state.
    fn state_dim(&self) -> usize;

    /// Number of entries of the command.
    fn command_dim(&self) -> usize;

    /// Writes the command for `state` at time step `step` into `command`.
    ///
    /// # Errors
    /// When `state` or `command` have the wrong length, or `step` is outside
    /// the controller's horizon.
    fn command(
        &mut self,
        step: usize,
        state: &[f64],
        command: &mut [f64],
    ) -> Result<(), Self::Error>;
}
