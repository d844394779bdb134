use thiserror::Error;

/// Everything the `adhsmm` command can fail with; each is printed as one
/// line on standard error, with exit code 2.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum CliError {
    /// A model file is unusable.
    #[error(transparent)]
    Model(#[from] model_file::ModelError),
    /// A CSV file is unusable.
    #[error(transparent)]
    Csv(#[from] csv_table::CsvError),
    /// A duration model could not be conditioned.
    #[error(transparent)]
    Duration(#[from] duration::DurationError),
    /// Trajectory retrieval failed.
    #[error(transparent)]
    Trajectory(#[from] trajectory::TrajectoryError),
    /// The LQR could not be solved.
    #[error(transparent)]
    Lqr(#[from] lqr::LqrError),
    /// The HSMM failed (forward variable, learning, reproduction).
    #[error(transparent)]
    Hsmm(#[from] hsmm::HsmmError),
    /// The online controller failed.
    #[error(transparent)]
    Online(#[from] online::OnlineError),
    /// The simulated world failed.
    #[error(transparent)]
    Sim(#[from] robot_sim::SimError),
    /// The arguments or the files do not fit together.
    #[error("{0}")]
    Input(String),
    /// Writing the output failed.
    #[error("writing the output: {0}")]
    Output(#[from] std::io::Error),
}

impl CliError {
    pub fn input(msg: impl Into<String>) -> Self {
        CliError::Input(msg.into())
    }
}
