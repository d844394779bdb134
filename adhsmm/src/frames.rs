//! Task frames for a task-parameterised model (docs/CONVENTIONS.md, "Task
//! parameters"): the frames file `F` of `reproduce`, `retrieve`, `lqr` and
//! `forward` (`--frames F.csv`), and the state Gaussians they give.
//!
//! A frames file has, for each frame `j < P`, the columns `f{j}_b{k}`
//! (the origin `b_j`, `k < D`) and `f{j}_a{r}{c}` (the matrix `A_j`, row
//! `r`, column `c`), in any order, beside any other columns (ignored, so a
//! demonstration's file gives its own frames). One row holds the frames
//! fixed for the whole run; several rows give them step by step.

use crate::retrieve;
use crate::{Error, Origin};
use csv_table::Table;
use gauss::{Frame, Gaussian};
use model_file::{AdhsmmModel, TpModel};
use std::path::Path;
use trajectory::Trajectory;

/// The task frames of every step (or of all steps, in one row).
#[derive(Debug, Clone, PartialEq)]
pub struct Frames {
    rows: Vec<Vec<Frame>>,
    source: String,
}

/// Bytes that `rows` rows of `p` frames of dimension `d` take once read:
/// per frame `A`, `A^-1` and `b`, three allocations.
pub fn memory(rows: usize, p: usize, d: usize) -> u64 {
    let frame = 8 * (2 * d * d + d) as u64 + 3 * 48 + 24;
    (rows as u64).saturating_mul(p as u64 * frame + 24)
}

/// The columns of `p` frames of dimension `d`, in the order an array of
/// frames holds them: for each frame `j`, `f{j}_b0..f{j}_b{d-1}` (its
/// origin), then `f{j}_a00, f{j}_a01, ..` (its matrix, row by row).
pub fn column_names(p: usize, d: usize) -> Vec<String> {
    (0..p)
        .flat_map(|j| {
            (0..d)
                .map(move |k| format!("f{j}_b{k}"))
                .chain((0..d * d).map(move |i| format!("f{j}_a{}{}", i / d, i % d)))
        })
        .collect()
}

/// `origin: message`, the ` (line N)` of a row left out for an array,
/// whose rows numpy counts from 0 as the message's `row t` does.
pub(crate) fn in_origin(origin: Origin<'_>, message: &str) -> String {
    let message = match origin {
        Origin::File(_) => message.to_string(),
        Origin::Array(_) => without_lines(message),
    };
    format!("{}: {message}", origin.name())
}

/// `message` without its ` (line N)` parts: a message about the rows of
/// an array, which are not the lines of a CSV file (the frames of the
/// demonstrations given to Python's `fit`).
pub fn without_lines(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    let mut rest = message;
    while let Some(i) = rest.find(" (line ") {
        let tail = &rest[i + " (line ".len()..];
        let digits = tail.bytes().take_while(u8::is_ascii_digit).count();
        if digits > 0 && tail[digits..].starts_with(')') {
            out.push_str(&rest[..i]);
            rest = &tail[digits + 1..];
        } else {
            out.push_str(&rest[..i + 1]);
            rest = &rest[i + 1..];
        }
    }
    out.push_str(rest);
    out
}

impl Frames {
    /// Reads the frames file `path` for `model` (its `P` frames of the
    /// position dimension `D`), within the memory budget.
    ///
    /// # Errors
    /// Those of [`Self::from_table`], and the file's own.
    pub fn read(path: &Path, model: &TpModel) -> Result<Self, Error> {
        let table = crate::budget::read_table(path)?;
        Self::from_table(&table, Origin::File(&csv_table::path_name(path)), model)
    }

    /// The frames of a parsed table whose rows come from `origin`.
    ///
    /// # Errors
    /// [`Error::Input`] naming the origin, and the row and column where
    /// one is at fault: no data row, a frame column missing or of a frame
    /// beyond `P`, frames of another dimension than the model's positions,
    /// a value not finite, a singular `A`.
    pub fn from_table(table: &Table, origin: Origin<'_>, model: &TpModel) -> Result<Self, Error> {
        let (p, d) = (model.num_frames(), model.base_position_dim());
        if table.rows.is_empty() {
            return Err(Error::input(format!("{}: no data row", origin.name())));
        }
        let what = format!("reading the frames of {} rows", table.rows.len());
        crate::budget::check(&what, memory(table.rows.len(), p, d))?;
        let rows = read(table, origin, p, d)?;
        Ok(Frames {
            rows,
            source: origin.name().to_string(),
        })
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.rows.len()
    }

    /// Never true (frames have at least one row).
    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }

    /// Whether the frames are one row, fixed for every step.
    pub fn is_fixed(&self) -> bool {
        self.rows.len() == 1
    }

    /// The frames of row `t`.
    pub fn row(&self, t: usize) -> Option<&[Frame]> {
        self.rows.get(t).map(Vec::as_slice)
    }

    /// Where the frames came from (a file, an array).
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The plain model of the first row's frames ([`hsmm::Model::given`]):
    /// the model of the situation, every state's Gaussian the product of
    /// its frames' Gaussians.
    ///
    /// # Errors
    /// [`Error::Input`] naming the source when a product is numerically
    /// singular.
    pub fn first_model(&self, model: &TpModel) -> Result<AdhsmmModel, Error> {
        model
            .given(&self.rows[0])
            .map_err(|e| Error::input(format!("{}: {e}", self.source)))
    }

    /// [`Self::first_model`] for a command that takes fixed frames only
    /// (`what`, e.g. `forward`): several rows are refused.
    ///
    /// # Errors
    /// [`Error::Input`] for several rows; those of [`Self::first_model`].
    pub fn fixed_model(&self, model: &TpModel, what: &str) -> Result<AdhsmmModel, Error> {
        if !self.is_fixed() {
            return Err(Error::input(format!(
                "{}: {} rows of frames, but {what} takes one row (fixed frames)",
                self.source,
                self.rows.len()
            )));
        }
        self.first_model(model)
    }
}

/// The frames of every row of `table` ([`hsmm::learn::read_frames`]), of
/// `p` frames of dimension `d`, errors naming `origin`.
fn read(table: &Table, origin: Origin<'_>, p: usize, d: usize) -> Result<Vec<Vec<Frame>>, Error> {
    let (rows, _) = hsmm::learn::read_frames(table, p)
        .map_err(|e| Error::input(in_origin(origin, &e.to_string())))?;
    let found = rows[0][0].dim();
    if found != d {
        return Err(Error::input(format!(
            "{}: frames of dimension {found} (columns f0_b0-f0_b{}), but the model's positions \
             have D = {d}",
            origin.name(),
            found - 1
        )));
    }
    Ok(rows)
}

/// The error of a task-parameterised model given to a command that needs
/// its frames (`model` names its file; `per_step`: the command takes one
/// row of frames per step, else only one row).
pub fn needed(model: &str, p: usize, command: &str, per_step: bool) -> Error {
    let rows = if per_step {
        "one row, or one per step"
    } else {
        "one row"
    };
    Error::input(format!(
        "{model} is a task-parameterised model ({p} frames): {command} needs them, pass --frames \
         F.csv (columns f{{j}}_b{{k}} and f{{j}}_a{{r}}{{c}}, {rows})"
    ))
}

/// The error of frames given with a model that has none (`model` names
/// its file).
pub fn unexpected(model: &str) -> Error {
    Error::input(format!(
        "--frames: {model} is not a task-parameterised model (its emissions have no frames)"
    ))
}

/// The trajectory of `states` (eq. 19-20) under the frames: fixed frames
/// retrieve from the plain model of the situation; frames of one row per
/// step from the Gaussian of each step's state given that step's frames.
///
/// # Errors
/// [`Error::Input`] when the frames are neither one row nor one per
/// state, or a step's product is numerically singular (naming its row);
/// those of [`retrieve::retrieve`].
pub fn retrieve(
    model: &TpModel,
    states: &[usize],
    frames: &Frames,
    scale: f64,
) -> Result<Trajectory, Error> {
    if frames.is_fixed() {
        return retrieve::retrieve(&frames.first_model(model)?, states, scale);
    }
    if frames.len() != states.len() {
        return Err(Error::input(format!(
            "{}: {} rows of frames for {} steps (give one row, or one per step)",
            frames.source,
            frames.len(),
            states.len()
        )));
    }
    let t = states.len();
    let (d, nb) = (model.base_position_dim(), model.nb_deriv().get());
    let e = d * nb;
    // Per step a Gaussian (mean, covariance, its factor twice) and the
    // retriever's copy of it, and the retriever's whitened rows (twice, as
    // it splits them by axis); the frames are still held.
    let gaussian = 8 * (e + 2 * e * e + e * (e + 1) / 2) as u64 + 4 * 40;
    let rows: u64 = (1..=nb)
        .map(|m| 8 * ((m * d) * (m * d) + m * d) as u64 + 2 * 40)
        .sum();
    let bytes = (t as u64)
        .saturating_mul(2 * gaussian + 2 * rows)
        .saturating_add(memory(t, model.num_frames(), d));
    crate::budget::check(
        &format!("retrieving {t} steps, each with its frames"),
        bytes,
    )?;
    let gaussians = states
        .iter()
        .zip(&frames.rows)
        .enumerate()
        .map(|(step, (&s, f))| step_gaussian(model, s, f, frames, step))
        .collect::<Result<Vec<Gaussian>, Error>>()?;
    let steps: Vec<usize> = (0..t).collect();
    retrieve::retrieve_emissions(
        &gaussians,
        model.nb_deriv().get(),
        model.dt(),
        &steps,
        scale,
        &retrieve::Ends::default(),
    )
}

/// State `s`'s Gaussian given the frames `f` of row `step` of `frames`.
fn step_gaussian(
    model: &TpModel,
    s: usize,
    f: &[Frame],
    frames: &Frames,
    step: usize,
) -> Result<Gaussian, Error> {
    let emission = model
        .emissions()
        .get(s)
        .ok_or_else(|| Error::input(format!("state {s} is not in 0..{}", model.num_states())))?;
    emission.given(f).map_err(|e| {
        Error::input(format!(
            "{}: row {step}: the product Gaussian of state {s} for these frames: {e}",
            frames.source
        ))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_go_frame_by_frame_origin_first() {
        let names = column_names(2, 2);
        assert_eq!(names.len(), 12);
        assert_eq!(
            names[..6],
            ["f0_b0", "f0_b1", "f0_a00", "f0_a01", "f0_a10", "f0_a11"]
        );
        assert_eq!(names[6], "f1_b0");
    }

    #[test]
    fn an_array_s_messages_leave_out_the_lines() {
        let m = "row 3 (line 5), column f0_b1: NaN is not finite";
        assert_eq!(in_origin(Origin::File("f.csv"), m), format!("f.csv: {m}"));
        assert_eq!(
            in_origin(Origin::Array("frames"), m),
            "frames: row 3, column f0_b1: NaN is not finite"
        );
        assert_eq!(without_lines("a (line x) b (line 12)"), "a (line x) b");
    }
}
