use thiserror::Error;

/// Everything the toolkit's functions can fail with (the `adhsmm` command
/// prints each as one line on standard error, with exit code 2; Python
/// raises it as a `ValueError`).
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum Error {
    /// A model file is unusable.
    #[error(transparent)]
    Model(model_file::ModelError),
    /// A CSV file is unusable.
    #[error(transparent)]
    Csv(csv_table::CsvError),
    /// A run or a file would need more memory than the budget allows
    /// ([`crate::budget`]).
    #[error("{what} needs about {needed_mib} MiB, over the memory budget of {budget_mib} MiB (set {} to change it)", crate::budget::MEMORY_VAR)]
    Budget {
        what: String,
        needed_mib: u64,
        budget_mib: u64,
    },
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
    /// The arguments or the files do not fit together.
    #[error("{0}")]
    Input(String),
    /// The forward variable vanished at `step` (every alpha is 0,
    /// conventions section 3); `message` says why, naming the step and,
    /// with observations, their row. The steps before it were computed.
    #[error("{message}")]
    Vanished { step: usize, message: String },
    /// Writing the output failed.
    #[error("writing the output: {0}")]
    Output(#[from] std::io::Error),
}

impl From<csv_table::CsvError> for Error {
    /// A CSV error; one over the budget as [`Error::Budget`], which names
    /// its variable.
    fn from(e: csv_table::CsvError) -> Self {
        match e {
            csv_table::CsvError::Budget {
                what,
                needed_mib,
                budget_mib,
            } => Error::Budget {
                what,
                needed_mib,
                budget_mib,
            },
            e => Error::Csv(e),
        }
    }
}

impl From<model_file::ModelError> for Error {
    /// A model-file error; one over the budget (in a named file or not) as
    /// [`Error::Budget`], which names its variable.
    fn from(e: model_file::ModelError) -> Self {
        use model_file::ModelError;
        let over = |prefix: &str, e: &csv_table::CsvError| match e {
            csv_table::CsvError::Budget {
                what,
                needed_mib,
                budget_mib,
            } => Some(Error::Budget {
                what: format!("{prefix}{what}"),
                needed_mib: *needed_mib,
                budget_mib: *budget_mib,
            }),
            _ => None,
        };
        let budget = match &e {
            ModelError::Budget(b) => over("", b),
            ModelError::InFile { path, error } => match error.as_ref() {
                ModelError::Budget(b) => over(&format!("{path}: "), b),
                _ => None,
            },
            _ => None,
        };
        budget.unwrap_or(Error::Model(e))
    }
}

impl Error {
    /// [`Error::Input`] with `msg`.
    pub fn input(msg: impl Into<String>) -> Self {
        Error::Input(msg.into())
    }
}

/// Longest message printed on standard error, in characters.
pub const MAX_MESSAGE: usize = 200;

/// Longest word kept whole in a message (a value echoed from a file).
pub const MAX_WORD: usize = 48;

/// A message as one line of at most [`MAX_MESSAGE`] characters: control
/// characters escaped (`\n` in a path), long words shortened with their
/// length, then the whole cut with its length.
pub fn printable(msg: &str) -> String {
    let mut escaped = String::with_capacity(msg.len());
    for c in msg.chars() {
        if c.is_control() {
            escaped.extend(c.escape_default());
        } else {
            escaped.push(c);
        }
    }
    let shorten = |s: &str, keep: usize| -> String {
        let n = s.chars().count();
        if n <= keep + 16 {
            return s.to_string();
        }
        let head: String = s.chars().take(keep).collect();
        format!("{head}... ({n} characters)")
    };
    // A shortened word keeps its closing quote or punctuation (`"1111...",`).
    let word = |w: &str| {
        let body = w.trim_end_matches(['"', '\'', ',', ':', ';', ')', ']']);
        format!("{}{}", shorten(body, MAX_WORD), &w[body.len()..])
    };
    let words: Vec<String> = escaped.split(' ').map(word).collect();
    shorten(&words.join(" "), MAX_MESSAGE - 24)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_words_are_shortened_keeping_their_closing_quote() {
        let digits = "1".repeat(400);
        let msg = printable(&format!("row 2: \"{digits}\" is not a finite number"));
        assert_eq!(
            msg,
            format!(
                "row 2: \"{}... (401 characters)\" is not a finite number",
                "1".repeat(47)
            )
        );
        assert_eq!(printable("a\nb"), "a\\nb");
        let long = printable(&"word ".repeat(100));
        assert!(long.chars().count() <= MAX_MESSAGE, "{long}");
        assert!(long.ends_with("characters)"), "{long}");
    }
}
