use thiserror::Error;

/// Everything the toolkit's functions can fail with (the `adhsmm` command
/// prints each as one line on standard error, with exit code 2; Python
/// raises it as a `ValueError`).
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum Error {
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
    /// The arguments or the files do not fit together.
    #[error("{0}")]
    Input(String),
    /// Writing the output failed.
    #[error("writing the output: {0}")]
    Output(#[from] std::io::Error),
}

impl Error {
    /// [`Error::Input`] with `msg`.
    pub fn input(msg: impl Into<String>) -> Self {
        Error::Input(msg.into())
    }
}

/// Longest message printed on standard error, in characters.
const MAX_MESSAGE: usize = 200;

/// Longest word kept whole in a message (a value echoed from a file).
const MAX_WORD: usize = 48;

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
