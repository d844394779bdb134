//! Where rows come from, so that a message points at them as their reader
//! counts: the lines of a CSV file, the rows of an array.

/// The origin of a table's rows, named as messages name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Origin<'a> {
    /// A CSV file (or the command's name for one): row `t` is line `t + 2`,
    /// after the header.
    File(&'a str),
    /// An array given from Python under this argument name: row `t` is
    /// `name[t]`, 0-based as numpy counts.
    Array(&'a str),
}

impl Origin<'_> {
    /// Its name alone (`obs.csv`, `obs`).
    pub fn name(&self) -> &str {
        match self {
            Origin::File(n) | Origin::Array(n) => n,
        }
    }

    /// Row `t`, as a message names it: `obs.csv line 5`, `obs[3]`.
    pub fn row(&self, t: usize) -> String {
        match self {
            Origin::File(n) => format!("{n} line {}", t + 2),
            Origin::Array(n) => format!("{n}[{t}]"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn files_count_lines_and_arrays_rows() {
        assert_eq!(Origin::File("o.csv").row(0), "o.csv line 2");
        assert_eq!(Origin::Array("obs").row(0), "obs[0]");
        assert_eq!(Origin::Array("demos[2]").name(), "demos[2]");
    }
}
