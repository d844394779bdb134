//! The command's error: the toolkit's, or the simulated world's (the demo).
use thiserror::Error;

/// Everything the `adhsmm` command can fail with; each is printed as one
/// line on standard error, with exit code 2.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum CliError {
    /// The toolkit failed (files, models, the algorithms).
    #[error(transparent)]
    Toolkit(#[from] adhsmm::Error),
    /// The simulated world failed.
    #[error(transparent)]
    Sim(#[from] robot_sim::SimError),
}

impl CliError {
    /// [`adhsmm::Error::Input`] with `msg`.
    pub fn input(msg: impl Into<String>) -> Self {
        CliError::Toolkit(adhsmm::Error::input(msg))
    }
}

/// The errors of the layers, through the toolkit's.
macro_rules! through_toolkit {
    ($($t:ty),*) => {$(
        impl From<$t> for CliError {
            fn from(e: $t) -> Self {
                CliError::Toolkit(e.into())
            }
        }
    )*};
}

through_toolkit!(
    model_file::ModelError,
    csv_table::CsvError,
    duration::DurationError,
    trajectory::TrajectoryError,
    lqr::LqrError,
    hsmm::HsmmError,
    online::OnlineError,
    std::io::Error
);
