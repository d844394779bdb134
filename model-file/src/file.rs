//! The model file `adhsmm/1` (conventions section 6): the validated model
//! ([`hsmm::Model`] of Gaussian or task-parameterised emissions and
//! lognormal or GMM durations) and the extra top-level fields it carries
//! (training metadata).

use crate::{read, write, FileDuration, FileEmission, ModelError};
use duration::DurationKind;
use gauss::Gaussian;
use hsmm::{Fitted, Model, TpGaussian};
use serde_json::{Map, Value};
use std::path::Path;

/// The format tag of the file.
pub const FORMAT: &str = "adhsmm/1";

/// The model of the file format: Gaussian emissions, lognormal or GMM durations.
pub type AdhsmmModel = Model<Gaussian, DurationKind>;

/// A task-parameterised model: each state's emission one Gaussian per task
/// frame ([`TpGaussian`]), lognormal or GMM durations.
pub type TpModel = Model<TpGaussian, DurationKind>;

/// A model file: the model and the extra top-level fields (metadata).
/// `D` is [`DurationKind`] for the ADHSMM file, [`duration::Geometric`] for
/// an HMM's; `E` is [`Gaussian`], or [`TpGaussian`] for a
/// task-parameterised model's.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelFile<D = DurationKind, E = Gaussian> {
    /// The model, valid by construction.
    pub model: Model<E, D>,
    pub(crate) metadata: Map<String, Value>,
}

/// The ADHSMM's model file (lognormal or GMM durations): what the CLI reads.
pub type AdhsmmFile = ModelFile<DurationKind>;

/// The model file of a task-parameterised ADHSMM (emissions of `frames`).
pub type TpFile = ModelFile<DurationKind, TpGaussian>;

pub(crate) const KNOWN_FIELDS: [&str; 8] = [
    "format",
    "nb_deriv",
    "dt",
    "prior",
    "transition",
    "emissions",
    "durations",
    crate::read::TRANSITION_INPUT,
];

impl<D: FileDuration, E: FileEmission> ModelFile<D, E> {
    /// A file of `model` without metadata.
    pub fn new(model: Model<E, D>) -> Self {
        ModelFile {
            model,
            metadata: Map::new(),
        }
    }

    /// The file of a fitted model: its `training` object records the report.
    pub fn from_fitted(fitted: &Fitted<E, D>) -> Self {
        let mut metadata = Map::new();
        metadata.insert("training".into(), write::training(&fitted.report));
        ModelFile {
            model: fitted.model.clone(),
            metadata,
        }
    }

    /// Extra top-level fields (training metadata).
    pub fn metadata(&self) -> &Map<String, Value> {
        &self.metadata
    }

    /// Replaces the extra top-level fields; the format's own keys are
    /// refused.
    ///
    /// # Errors
    /// [`ModelError::Field`] when a key is one of the format's fields.
    pub fn set_metadata(&mut self, metadata: Map<String, Value>) -> Result<(), ModelError> {
        if let Some(k) = metadata.keys().find(|k| KNOWN_FIELDS.contains(&k.as_str())) {
            return Err(ModelError::field(k.clone(), "reserved by the format"));
        }
        self.metadata = metadata;
        Ok(())
    }

    /// Parses and validates a model file's text.
    ///
    /// # Errors
    /// [`ModelError::Json`] for text that is not JSON, [`ModelError::Field`]
    /// naming the field for anything conventions section 6 refuses (a key
    /// given twice among them).
    pub fn from_json(text: &str) -> Result<Self, ModelError> {
        Self::from_json_within(text, u64::MAX)
    }

    /// [`Self::from_json`], refused before the parse when it would take
    /// more than `budget` bytes (its JSON values counted first, about 96
    /// bytes each).
    ///
    /// # Errors
    /// Those of [`Self::from_json`], and [`ModelError::Budget`].
    pub fn from_json_within(text: &str, budget: u64) -> Result<Self, ModelError> {
        read::parse_model(&json_value(text, budget)?)
    }

    /// Reads a model file; errors name the file.
    ///
    /// # Errors
    /// [`ModelError::Io`], or [`ModelError::InFile`] around those of
    /// [`Self::from_json`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ModelError> {
        Self::load_within(path, u64::MAX)
    }

    /// [`Self::load`] within `budget` bytes ([`Self::from_json_within`]).
    ///
    /// # Errors
    /// Those of [`Self::load`], and [`ModelError::InFile`] around
    /// [`ModelError::Budget`].
    pub fn load_within(path: impl AsRef<Path>, budget: u64) -> Result<Self, ModelError> {
        load_text(path.as_ref(), |text| Self::from_json_within(text, budget))
    }

    /// The model file's text: JSON indented by two spaces, an array of
    /// numbers on one line (a matrix is one row per line), numbers in the
    /// shortest form that reads back to the same `f64`, metadata after the
    /// format's fields. Deterministic: the same model gives the same bytes.
    pub fn to_json(&self) -> String {
        write::to_json(self)
    }

    /// Writes the model file atomically: a temporary file beside it, then
    /// renamed over it, so that a failure never leaves half a file. A path
    /// that is a symbolic link writes the file it points to (the link
    /// stays); one that is not a regular file (a FIFO, a device) is written
    /// to directly; a directory is refused.
    ///
    /// # Errors
    /// [`ModelError::Io`] naming the file.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), ModelError> {
        save_text(path.as_ref(), &self.to_json())
    }
}

/// A model file's text as JSON, refused before the parse when it would
/// take more than `budget` bytes or repeats a key.
fn json_value(text: &str, budget: u64) -> Result<Value, ModelError> {
    crate::scan::check(text, budget)?;
    serde_json::from_str(text).map_err(|e| ModelError::Json(e.to_string()))
}

/// `parse` of the text of the file `path`, its errors naming the file.
fn load_text<T>(
    path: &Path,
    parse: impl FnOnce(&str) -> Result<T, ModelError>,
) -> Result<T, ModelError> {
    let text = csv_table::limits::read_text(path).map_err(|reason| ModelError::Io {
        path: csv_table::path_name(path),
        reason,
    })?;
    parse(&text).map_err(|e| ModelError::InFile {
        path: csv_table::path_name(path),
        error: Box::new(e),
    })
}

/// Writes `text` to `given` atomically ([`ModelFile::save`]).
fn save_text(given: &Path, text: &str) -> Result<(), ModelError> {
    let err = |reason: String| ModelError::Io {
        path: csv_table::path_name(given),
        reason,
    };
    let io = |e: std::io::Error| err(e.to_string());
    // Where the bytes go: the link's target, if the path is one.
    let path = std::fs::canonicalize(given).unwrap_or_else(|_| given.to_path_buf());
    match std::fs::metadata(&path) {
        Ok(m) if m.is_dir() => return Err(err("is a directory".into())),
        Ok(m) if !m.is_file() => return std::fs::write(&path, text).map_err(io),
        _ => {}
    }
    let name = path
        .file_name()
        .ok_or_else(|| err("not a file name".into()))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".tmp-{}", std::process::id()));
    let tmp = path.with_file_name(tmp_name);
    std::fs::write(&tmp, text)
        .and_then(|()| std::fs::rename(&tmp, &path))
        .map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            io(e)
        })
}

/// A model file of either kind, told apart by its first emission: one that
/// holds `frames` makes the file a task-parameterised model's
/// (docs/CONVENTIONS.md, "Task parameters"); any other is read as the
/// plain ADHSMM's, exactly as [`AdhsmmFile`] reads it.
#[derive(Debug, Clone, PartialEq)]
pub enum AnyFile {
    /// Gaussian emissions (`mean`, `cov`).
    Plain(AdhsmmFile),
    /// Task-parameterised emissions (`frames`).
    Tp(TpFile),
}

impl AnyFile {
    /// Parses and validates a model file's text of either kind.
    ///
    /// # Errors
    /// Those of [`ModelFile::from_json`].
    pub fn from_json(text: &str) -> Result<Self, ModelError> {
        Self::from_json_within(text, u64::MAX)
    }

    /// [`Self::from_json`] within `budget` bytes ([`ModelFile::from_json_within`]).
    ///
    /// # Errors
    /// Those of [`ModelFile::from_json_within`].
    pub fn from_json_within(text: &str, budget: u64) -> Result<Self, ModelError> {
        let value = json_value(text, budget)?;
        let first = value
            .get("emissions")
            .and_then(|e| e.get(0))
            .and_then(Value::as_object);
        if first.is_some_and(|e| e.contains_key("frames")) {
            read::parse_model(&value).map(AnyFile::Tp)
        } else {
            read::parse_model(&value).map(AnyFile::Plain)
        }
    }

    /// Reads a model file of either kind; errors name the file.
    ///
    /// # Errors
    /// Those of [`ModelFile::load`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ModelError> {
        Self::load_within(path, u64::MAX)
    }

    /// [`Self::load`] within `budget` bytes.
    ///
    /// # Errors
    /// Those of [`ModelFile::load_within`].
    pub fn load_within(path: impl AsRef<Path>, budget: u64) -> Result<Self, ModelError> {
        load_text(path.as_ref(), |text| Self::from_json_within(text, budget))
    }

    /// The model file's text ([`ModelFile::to_json`]).
    pub fn to_json(&self) -> String {
        match self {
            AnyFile::Plain(f) => f.to_json(),
            AnyFile::Tp(f) => f.to_json(),
        }
    }

    /// Writes the model file atomically ([`ModelFile::save`]).
    ///
    /// # Errors
    /// [`ModelError::Io`] naming the file.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), ModelError> {
        save_text(path.as_ref(), &self.to_json())
    }

    /// Extra top-level fields (training metadata).
    pub fn metadata(&self) -> &Map<String, Value> {
        match self {
            AnyFile::Plain(f) => f.metadata(),
            AnyFile::Tp(f) => f.metadata(),
        }
    }

    /// Task frames `P` of the model: 0 for a plain one.
    pub fn num_frames(&self) -> usize {
        match self {
            AnyFile::Plain(_) => 0,
            AnyFile::Tp(f) => f.model.num_frames(),
        }
    }
}

impl From<AdhsmmFile> for AnyFile {
    fn from(f: AdhsmmFile) -> Self {
        AnyFile::Plain(f)
    }
}

impl From<TpFile> for AnyFile {
    fn from(f: TpFile) -> Self {
        AnyFile::Tp(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use duration::proptest::{gmm_duration, lognormal};
    use gauss::proptest::{dvector, gaussian, probability_vector, spd};
    use gauss::NbDeriv;
    use hsmm::Hsmm;
    use nalgebra::DMatrix;
    use proptest::collection::vec;
    use proptest::prelude::*;
    use serde_json::json;

    const EXAMPLE: &str = r#"{
      "format": "adhsmm/1", "nb_deriv": 2, "dt": 0.04,
      "prior": [1.0, 0.0],
      "transition": [[0.0, 1.0], [0.0, 0.0]],
      "emissions": [{"mean": [0.1, 0.0], "cov": [[0.01, 0.0], [0.0, 0.02]]},
                    {"mean": [0.5, 0.1], "cov": [[0.02, 0.001], [0.001, 0.02]]}],
      "durations": [{"type": "lognormal", "mu": 2.3, "var": 0.05},
                    {"type": "gmm", "input_dim": 1, "weights": [1.0],
                     "means": [[12.5, 2.1]], "covs": [[[0.4, 0.02], [0.02, 0.03]]]}],
      "training": {"seed": 3}
    }"#;

    fn with(edit: impl FnOnce(&mut Value)) -> Result<AdhsmmFile, ModelError> {
        let mut v: Value = serde_json::from_str(EXAMPLE).unwrap();
        edit(&mut v);
        AdhsmmFile::from_json(&v.to_string())
    }

    fn err(edit: impl FnOnce(&mut Value)) -> String {
        with(edit).unwrap_err().to_string()
    }

    #[test]
    fn spec_example_loads() {
        let file = AdhsmmFile::from_json(EXAMPLE).unwrap();
        let m = &file.model;
        assert_eq!(m.num_states(), 2);
        assert_eq!(m.emission_dim(), 2);
        assert_eq!(m.position_dim(), 1);
        assert_eq!(m.input_dim(), 1);
        assert!(!m.is_final(0) && m.is_final(1));
        assert_eq!(file.metadata()["training"]["seed"], 3);
        assert_eq!(AdhsmmFile::from_json(&file.to_json()).unwrap(), file);
    }

    #[test]
    fn input_transitions_round_trip_and_are_checked_by_name() {
        let three = |v: &mut Value| {
            v["prior"] = json!([1.0, 0.0, 0.0]);
            v["transition"] = json!([[0.0, 0.7, 0.3], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]);
            let e = v["emissions"][0].clone();
            v["emissions"].as_array_mut().unwrap().push(e);
            let d = v["durations"][0].clone();
            v["durations"].as_array_mut().unwrap().push(d);
        };
        let with_t = |t: Value| {
            move |v: &mut Value| {
                three(v);
                v["transition_input"] = t;
            }
        };
        let good = json!({
            "inputs": [1],
            "weights": [[[0.0], [2.5], [-2.5]], [[0.0], [0.0], [0.0]], [[0.0], [0.0], [0.0]]],
            "bias": [[0.0, 0.1, -0.2], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
        });
        let file = with(with_t(good.clone())).unwrap();
        let t = file.model.hsmm().input_transitions().unwrap();
        assert_eq!(t.inputs(), &[1]);
        assert_eq!(t.weight(0, 1), vec![2.5]);
        assert_eq!(t.bias(0, 2), -0.2);
        // The durations read input 0, the transitions input 1: rows of 2.
        assert_eq!(file.model.input_dim(), 2);
        let text = file.to_json();
        assert!(text.contains("\"transition_input\""), "{text}");
        assert_eq!(AdhsmmFile::from_json(&text).unwrap(), file);
        // A file without the field has none.
        assert!(with(three)
            .unwrap()
            .model
            .hsmm()
            .input_transitions()
            .is_none());
        let mut bad = good.clone();
        bad["weights"][1][0] = json!([1.0]);
        let e = err(with_t(bad));
        assert!(
            e.starts_with(
                "transition_input.weights[1][0]: the transition 1 -> 0 is not in the topology"
            ),
            "{e}"
        );
        let mut bad = good.clone();
        bad["weights"][0][1] = json!([1.0, 2.0]);
        assert_eq!(
            err(with_t(bad)),
            "transition_input.weights[0][1]: 2 values, expected 1"
        );
        let mut bad = good.clone();
        bad["bias"] = json!([[0.0, 0.0, 0.0]]);
        assert_eq!(
            err(with_t(bad)),
            "transition_input.bias: 1 row, expected K = 3"
        );
        let mut bad = good;
        bad["inputs"] = json!([]);
        assert_eq!(
            err(with_t(bad)),
            "transition_input.inputs: no input: leave the field out"
        );
    }

    #[test]
    fn every_check_names_its_field() {
        assert_eq!(
            err(|v| v["format"] = "adhsmm/2".into()),
            "format: \"adhsmm/2\" is not \"adhsmm/1\""
        );
        assert_eq!(
            err(|v| v["nb_deriv"] = 4.into()),
            "nb_deriv: 4 is not 1, 2 or 3"
        );
        assert_eq!(
            err(|v| v["nb_deriv"] = 1.5.into()),
            "nb_deriv: expected a non-negative integer"
        );
        assert_eq!(
            err(|v| v["dt"] = (-1.0).into()),
            "dt: -1 is not a finite positive number"
        );
        assert_eq!(
            err(|v| v["prior"] = serde_json::json!([0.5, 0.4])),
            "prior: sums to 0.9, expected 1"
        );
        assert_eq!(
            err(|v| v["prior"] = serde_json::json!([1.5, -0.5])),
            "prior[1]: -0.5 is not a probability"
        );
        assert_eq!(
            err(|v| v["transition"][0] = serde_json::json!([0.5, 0.6])),
            "transition[0]: sums to 1.1, expected 1 (or all 0)"
        );
        assert_eq!(
            err(|v| v["transition"][1] = serde_json::json!([1.0])),
            "transition[1]: 1 values, expected 2"
        );
        assert_eq!(
            err(|v| v["transition"] = serde_json::json!([[0.0, 1.0]])),
            "transition: 1 row, expected K = 2 (the length of prior)"
        );
        assert_eq!(
            err(|v| v["emissions"][1]["cov"] = serde_json::json!([[1.0, 2.0], [2.0, 1.0]])),
            "emissions[1].cov: not positive definite"
        );
        assert_eq!(
            err(|v| v["emissions"][0]["cov"] = serde_json::json!([[1.0, 0.5], [0.0, 1.0]])),
            "emissions[0].cov: not symmetric"
        );
        assert_eq!(
            err(|v| v["emissions"][1]["mean"] = serde_json::json!([1.0])),
            "emissions[1].mean: 1 values, expected 2"
        );
        assert_eq!(
            err(|v| v["emissions"][1]["cov"][1] = serde_json::json!([0.1, "x"])),
            "emissions[1].cov[1][1]: expected a finite number"
        );
        assert_eq!(
            err(|v| {
                v["emissions"][0].as_object_mut().unwrap().remove("cov");
            }),
            "emissions[0].cov: missing"
        );
        // The first emission wrong is named, not the second against it.
        assert_eq!(
            err(|v| v["emissions"][0]["mean"] = serde_json::json!([1.0, 2.0, 3.0])),
            "emissions[0].mean: E = 3 values is not a multiple of nb_deriv = 2"
        );
        assert_eq!(
            err(|v| v["nb_deriv"] = 3.into()),
            "emissions[0].mean: E = 2 values is not a multiple of nb_deriv = 3"
        );
        assert_eq!(
            err(|v| v["durations"][0]["var"] = 0.0.into()),
            "durations[0].var: 0 is not positive"
        );
        assert_eq!(
            err(|v| v["durations"][0]["type"] = "gamma".into()),
            "durations[0].type: \"gamma\" is not \"lognormal\" or \"gmm\""
        );
        assert_eq!(
            err(|v| v["durations"][1]["weights"] = serde_json::json!([0.5])),
            "durations[1].weights: sums to 0.5, expected 1"
        );
        assert_eq!(
            err(|v| v["durations"][1]["means"] = serde_json::json!([[1.0]])),
            "durations[1].means[0]: 1 values, expected 2"
        );
        assert_eq!(
            err(|v| v["durations"][1]["covs"][0] = serde_json::json!([[1.0, 2.0], [2.0, 1.0]])),
            "durations[1].covs[0]: not positive definite"
        );
        assert_eq!(
            err(|v| v["durations"][1]["input_dim"] = 0.into()),
            "durations[1].input_dim: must be at least 1"
        );
        assert_eq!(
            err(|v| v["durations"] = serde_json::json!([])),
            "durations: 0 entries, expected K = 2"
        );
        assert!(err(|v| v["durations"][0]["mu"] = 800.0.into())
            .starts_with("durations[0]: maximum duration"));
        assert!(AdhsmmFile::from_json("{")
            .unwrap_err()
            .to_string()
            .starts_with("not valid JSON"));
        assert_eq!(
            AdhsmmFile::from_json("[]").unwrap_err().to_string(),
            "(top level): expected an object"
        );
        // A final state may have an all-zero row anywhere; extra fields anywhere are ignored.
        assert!(with(|v| v["emissions"][0]["note"] = "x".into()).is_ok());
    }

    #[test]
    fn learned_ranges_round_trip_and_are_checked() {
        let range = json!({"log_d": [1.8, 2.4], "input": [[11.0, 14.0]]});
        let file = with(|v| {
            v["durations"][0]["learned_range"] = json!({"log_d": [2.0, 2.6]});
            v["durations"][1]["learned_range"] = range.clone();
        })
        .unwrap();
        let d = file.model.durations();
        assert_eq!(d[0].learned_range().map(|r| r.log_d()), Some([2.0, 2.6]));
        assert_eq!(d[1].learned_range().unwrap().input(), &[[11.0, 14.0]]);
        let text = file.to_json();
        assert!(
            text.contains(
                r#""learned_range": {
        "input": [
          [11.0, 14.0]
        ],
        "log_d": [1.8, 2.4]
      }"#
            ),
            "{text}"
        );
        assert_eq!(AdhsmmFile::from_json(&text).unwrap(), file);
        // Without the field, the file writes back as before.
        let plain = AdhsmmFile::from_json(EXAMPLE).unwrap();
        assert!(plain
            .model
            .durations()
            .iter()
            .all(|d| d.learned_range().is_none()));
        assert!(!plain.to_json().contains("learned_range"));
        let bad = |r: Value| err(|v| v["durations"][1]["learned_range"] = r);
        assert_eq!(
            bad(json!({"log_d": [2.4, 1.8], "input": [[11.0, 14.0]]})),
            "durations[1].learned_range.log_d: min above max"
        );
        assert_eq!(
            bad(json!({"log_d": [1.8, 2.4]})),
            "durations[1].learned_range.input: missing"
        );
        assert_eq!(
            bad(json!({"log_d": [1.8, 2.4], "input": []})),
            "durations[1].learned_range.input: 0 entries, expected 1 (input_dim)"
        );
        assert_eq!(
            bad(json!({"log_d": [1.8], "input": [[11.0, 14.0]]})),
            "durations[1].learned_range.log_d: 1 values, expected 2"
        );
        assert_eq!(
            err(|v| v["durations"][0]["learned_range"] = range.clone()),
            "durations[0].learned_range.input: 1 entries, but a lognormal reads no input"
        );
    }

    #[test]
    fn a_geometric_hmm_round_trips() {
        let g = |m: f64| Gaussian::from_slices(&[m], &[0.1]).unwrap();
        let stay = |a: f64| duration::Geometric::new(a).unwrap();
        let hsmm = Hsmm::new(
            vec![1.0, 0.0],
            vec![vec![0.0, 1.0], vec![0.0, 0.0]],
            vec![g(0.0), g(1.0)],
            vec![stay(0.9), stay(0.75)],
        )
        .unwrap();
        let file = ModelFile::new(Model::new(hsmm, NbDeriv::ONE, 0.04).unwrap());
        let text = file.to_json();
        assert!(text.contains("\"type\": \"geometric\""), "{text}");
        assert_eq!(ModelFile::from_json(&text).unwrap(), file);
        let lognormal = AdhsmmFile::from_json(EXAMPLE).unwrap().to_json();
        let e = ModelFile::<duration::Geometric>::from_json(&lognormal).unwrap_err();
        assert_eq!(
            e.to_string(),
            "durations[0].type: \"lognormal\" is not \"geometric\""
        );
    }

    #[test]
    fn reserved_metadata_is_refused() {
        let mut m = AdhsmmFile::from_json(EXAMPLE).unwrap();
        let mut meta = Map::new();
        meta.insert("prior".into(), Value::Null);
        assert!(m.set_metadata(meta).is_err());
    }

    /// A random valid model: K in 1..=4, nb_deriv in 1..=3, D in 1..=3,
    /// lognormal and GMM durations mixed (one input_dim in 1..=3), the last
    /// state final.
    fn random_model() -> impl Strategy<Value = AdhsmmFile> {
        (1usize..=4, 1usize..=3, 1usize..=3, 1usize..=3)
            .prop_flat_map(|(k, nb_deriv, d, input_dim)| {
                let e = d * nb_deriv;
                let duration = prop_oneof![
                    lognormal(0.0..4.0, 0.001..0.5).prop_map(DurationKind::from),
                    gmm_duration(input_dim, 1..=3, 0.0..3.0).prop_map(DurationKind::from),
                ];
                let emission = gaussian(dvector(e, -30.0..30.0), floored_spd(e));
                random_parts(k, nb_deriv, vec(emission, k), vec(duration, k))
            })
            .prop_filter_map("model refused", assemble)
    }

    /// An `e x e` covariance whose eigenvalues are at least 0.01.
    fn floored_spd(e: usize) -> impl Strategy<Value = DMatrix<f64>> + Clone {
        (spd(e, 0.0), 0.01f64..1.0).prop_map(move |(c, floor)| c + DMatrix::identity(e, e) * floor)
    }

    /// The parts of a random model of `k` states whose last state is final.
    fn random_parts<E: std::fmt::Debug>(
        k: usize,
        nb_deriv: usize,
        emissions: impl Strategy<Value = Vec<E>>,
        durations: impl Strategy<Value = Vec<DurationKind>>,
    ) -> impl Strategy<Value = Parts<E>> {
        let transition = vec(probability_vector(k), k).prop_map(|mut rows| {
            *rows.last_mut().unwrap() = vec![0.0; rows.len()];
            rows
        });
        (
            Just(nb_deriv),
            0.001f64..0.1,
            probability_vector(k),
            transition,
            emissions,
            durations,
        )
    }

    type Parts<E> = (
        usize,
        f64,
        Vec<f64>,
        Vec<Vec<f64>>,
        Vec<E>,
        Vec<DurationKind>,
    );

    /// The file of the parts, where they make a valid model.
    fn assemble<E: FileEmission>(
        (nb_deriv, dt, prior, transition, emissions, durations): Parts<E>,
    ) -> Option<ModelFile<DurationKind, E>> {
        let hsmm = Hsmm::new(prior, transition, emissions, durations).ok()?;
        let nb_deriv = NbDeriv::new(nb_deriv).ok()?;
        Some(ModelFile::new(Model::new(hsmm, nb_deriv, dt).ok()?))
    }

    /// [`EXAMPLE`] with task-parameterised emissions: two frames per state.
    fn tp_example() -> Value {
        let mut v: Value = serde_json::from_str(EXAMPLE).unwrap();
        let frame = |m: f64, c: f64| json!({"mean": [m, 0.0], "cov": [[c, 0.0], [0.0, 0.02]]});
        v["emissions"] = json!([
            {"frames": [frame(0.1, 0.01), frame(-0.2, 0.03)]},
            {"frames": [frame(0.5, 0.02), frame(0.0, 0.01)]}
        ]);
        v
    }

    fn tp_err(edit: impl FnOnce(&mut Value)) -> String {
        let mut v = tp_example();
        edit(&mut v);
        AnyFile::from_json(&v.to_string()).unwrap_err().to_string()
    }

    #[test]
    fn a_task_parameterised_file_round_trips_and_is_told_apart() {
        let text = tp_example().to_string();
        let AnyFile::Tp(file) = AnyFile::from_json(&text).unwrap() else {
            panic!("read as a plain model");
        };
        let m = &file.model;
        assert_eq!(
            (m.num_frames(), m.base_position_dim(), m.emission_dim()),
            (2, 1, 4)
        );
        assert_eq!(m.emissions()[1].frames()[0].mean().as_slice(), &[0.5, 0.0]);
        let written = file.to_json();
        // Each frame's mean before its cov, one Gaussian per frame.
        assert!(
            written.contains(
                r#""frames": [
        {
          "mean": [0.1, 0.0],
          "cov": [
            [0.01, 0.0],
            [0.0, 0.02]
          ]
        },"#
            ),
            "{written}"
        );
        assert_eq!(TpFile::from_json(&written).unwrap(), file);
        assert_eq!(
            AnyFile::from_json(&written).unwrap(),
            AnyFile::Tp(file.clone())
        );
        assert_eq!(AnyFile::from(file.clone()).num_frames(), 2);
        // A file without frames reads as before, through either reader.
        let plain = AdhsmmFile::from_json(EXAMPLE).unwrap();
        assert_eq!(
            AnyFile::from_json(EXAMPLE).unwrap(),
            AnyFile::Plain(plain.clone())
        );
        assert_eq!(AnyFile::Plain(plain.clone()).to_json(), plain.to_json());
        assert_eq!(AnyFile::Plain(plain).num_frames(), 0);
        // The plain reader names what it found.
        let e = AdhsmmFile::from_json(&written).unwrap_err().to_string();
        assert!(
            e.starts_with("emissions[0]: has frames: a task-parameterised emission"),
            "{e}"
        );
    }

    #[test]
    fn every_check_of_the_frames_names_its_field() {
        assert_eq!(
            tp_err(|v| v["emissions"][1]["frames"][1]["cov"] = json!([[1.0, 2.0], [2.0, 1.0]])),
            "emissions[1].frames[1].cov: not positive definite"
        );
        assert_eq!(
            tp_err(|v| v["emissions"][0]["frames"][1]["mean"] = json!([1.0, 2.0, 3.0, 4.0])),
            "emissions[0].frames[1].mean: 4 values, expected 2"
        );
        assert_eq!(
            tp_err(|v| v["emissions"][1]["frames"][0]["mean"] = json!([1.0])),
            "emissions[1].frames[0].mean: 1 values, expected 2"
        );
        assert_eq!(
            tp_err(|v| v["emissions"][0]["frames"][0]["mean"] = json!([1.0, 2.0, 3.0])),
            "emissions[0].frames[0].mean: E = 3 values is not a multiple of nb_deriv = 2"
        );
        assert_eq!(
            tp_err(|v| {
                let f = v["emissions"][1]["frames"][0].clone();
                v["emissions"][1]["frames"].as_array_mut().unwrap().push(f);
            }),
            "emissions[1].frames: 3 frames, expected P = 2 as in emissions[0]"
        );
        assert_eq!(
            tp_err(|v| v["emissions"][0]["frames"] = json!([])),
            "emissions[0].frames: no frame"
        );
        assert_eq!(
            tp_err(|v| v["emissions"][0]["frames"] = json!({"mean": [0.0]})),
            "emissions[0].frames: expected an array"
        );
        assert_eq!(
            tp_err(|v| {
                v["emissions"][0]["frames"][1]
                    .as_object_mut()
                    .unwrap()
                    .remove("cov");
            }),
            "emissions[0].frames[1].cov: missing"
        );
        assert_eq!(
            tp_err(|v| v["emissions"][1] =
                json!({"mean": [0.1, 0.0], "cov": [[0.1, 0.0], [0.0, 0.1]]})),
            "emissions[1]: has no frames, but emissions[0] has frames (task parameters): the \
             emissions of a model are all of one kind"
        );
        assert_eq!(
            tp_err(|v| v["emissions"][0]["mean"] = json!([0.0, 0.0])),
            "emissions[0].mean: a task-parameterised emission holds its Gaussians in frames, \
             not a mean and cov of its own"
        );
        // A plain file with frames in a later emission.
        let e = err(|v| v["emissions"][1] = tp_example()["emissions"][1].clone());
        assert_eq!(
            e,
            "emissions[1]: has frames (task parameters), but emissions[0] has none: the \
             emissions of a model are all of one kind"
        );
        // Extra fields in a frame are ignored, as anywhere.
        let mut v = tp_example();
        v["emissions"][0]["frames"][0]["note"] = "x".into();
        assert!(AnyFile::from_json(&v.to_string()).is_ok());
    }

    /// A random valid task-parameterised model: K in 1..=3, P in 1..=3,
    /// nb_deriv in 1..=3, D in 1..=2, lognormal durations.
    fn random_tp_model() -> impl Strategy<Value = TpFile> {
        (1usize..=3, 1usize..=3, 1usize..=3, 1usize..=2)
            .prop_flat_map(|(k, p, nb_deriv, d)| {
                let e = d * nb_deriv;
                let emission = vec(gaussian(dvector(e, -30.0..30.0), floored_spd(e)), p)
                    .prop_map(|g| TpGaussian::new(g).unwrap());
                let duration = lognormal(0.0..4.0, 0.001..0.5).prop_map(DurationKind::from);
                random_parts(k, nb_deriv, vec(emission, k), vec(duration, k))
            })
            .prop_filter_map("model refused", assemble)
    }

    #[cfg(unix)]
    #[test]
    fn save_writes_through_links_and_refuses_directories() {
        let dir = std::env::temp_dir().join(format!("model-file-save-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let file = AdhsmmFile::from_json(EXAMPLE).unwrap();
        // A link: its target gets the file, the link stays a link.
        let target = dir.join("target.json");
        std::fs::write(&target, "old").unwrap();
        let link = dir.join("link.json");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        file.save(&link).unwrap();
        assert!(std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink());
        assert_eq!(std::fs::read_to_string(&target).unwrap(), file.to_json());
        // A directory, with or without its slash, is named as one.
        for d in [dir.clone(), dir.join("./")] {
            let e = file.save(&d).unwrap_err().to_string();
            assert!(e.contains("is a directory"), "{e}");
        }
        // A device is written to, not replaced (the write fails on /dev/full).
        let full = Path::new("/dev/full");
        if full.exists() {
            assert!(file.save(full).is_err());
            assert!(!std::fs::metadata(full).unwrap().is_file());
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn a_tp_model_saved_then_loaded_is_bit_identical(m in random_tp_model()) {
            let text = m.to_json();
            let AnyFile::Tp(back) = AnyFile::from_json(&text).unwrap() else {
                panic!("read as a plain model: {text}");
            };
            prop_assert_eq!(&back, &m);
            prop_assert_eq!(back.to_json(), text);
        }

        #[test]
        fn save_then_load_is_bit_identical(m in random_model()) {
            let text = m.to_json();
            let back = AdhsmmFile::from_json(&text).unwrap();
            // PartialEq on f64 is bitwise for these finite values; compare the text too.
            prop_assert_eq!(&back, &m);
            prop_assert_eq!(back.to_json(), text);
            for (a, b) in back.model.emissions().iter().zip(m.model.emissions()) {
                for (x, y) in a.cov().iter().zip(b.cov().iter()) {
                    prop_assert_eq!(x.to_bits(), y.to_bits());
                }
            }
        }
    }
}
