//! The emissions a model file holds (`emissions[i]`): a Gaussian
//! (`{"mean", "cov"}`, conventions section 6) or a task-parameterised one
//! (`{"frames": [{"mean", "cov"}, ...]}`, one Gaussian per task frame in
//! that frame's coordinates; conventions, "Task parameters").
use crate::read::{array, gaussian, get, join, matrix, object, vector};
use crate::ModelError;
use gauss::{Gaussian, NbDeriv};
use hsmm::{Emission, TpGaussian};
use nalgebra::DMatrix;
use serde_json::{Map, Value};

/// An emission the file format can hold: [`Gaussian`] (`mean`, `cov`) or
/// [`TpGaussian`] (`frames`, each a `mean` and a `cov`).
pub trait FileEmission: Emission + Clone + std::fmt::Debug + PartialEq + Sized {
    /// The fields of `emissions[i]`, in file order.
    fn fields(&self) -> Vec<(&'static str, Value)>;

    /// Parses `emissions[i]` (its path `path` names fields in errors);
    /// `first` is `emissions[0]` once read, whose sizes the others share.
    ///
    /// # Errors
    /// [`ModelError::Field`] naming the field.
    fn parse(
        v: &Value,
        path: &str,
        nb_deriv: NbDeriv,
        first: Option<&Self>,
    ) -> Result<Self, ModelError>;
}

fn numbers(v: &[f64]) -> Value {
    Value::Array(v.iter().map(|&x| Value::from(x)).collect())
}

fn rows(m: &DMatrix<f64>) -> Value {
    Value::Array(
        (0..m.nrows())
            .map(|r| Value::Array((0..m.ncols()).map(|c| Value::from(m[(r, c)])).collect()))
            .collect(),
    )
}

/// `mean` then `cov` of a Gaussian.
fn gaussian_fields(g: &Gaussian) -> Vec<(&'static str, Value)> {
    vec![
        ("mean", numbers(g.mean().as_slice())),
        ("cov", rows(g.cov())),
    ]
}

/// The `mean` (of `len` values when given, else any whole number of
/// `nb_deriv` blocks) and `cov` of the object `obj` at `path`.
fn parse_gaussian(
    obj: &Map<String, Value>,
    path: &str,
    nb_deriv: NbDeriv,
    len: Option<usize>,
) -> Result<Gaussian, ModelError> {
    let mean_path = join(path, "mean");
    let mean = vector(get(obj, path, "mean")?, &mean_path, len)?;
    if mean.is_empty() {
        return Err(ModelError::field(mean_path, "empty"));
    }
    if mean.len() % nb_deriv.get() != 0 {
        // E = D nb_deriv: named here, not as the next emission's mismatch.
        return Err(ModelError::field(
            mean_path,
            format!(
                "E = {} values is not a multiple of nb_deriv = {nb_deriv}",
                mean.len()
            ),
        ));
    }
    let cov_path = join(path, "cov");
    let cov = matrix(get(obj, path, "cov")?, &cov_path, mean.len())?;
    gaussian(mean, cov, &cov_path)
}

/// The message of an emission of the other kind than the model's first.
fn other_kind(path: &str, has: &str, first: &str) -> ModelError {
    ModelError::field(
        path,
        format!("{has}, but emissions[0] {first}: the emissions of a model are all of one kind"),
    )
}

impl FileEmission for Gaussian {
    /// `{"mean": [...], "cov": [[...], ...]}`.
    fn fields(&self) -> Vec<(&'static str, Value)> {
        gaussian_fields(self)
    }

    fn parse(
        v: &Value,
        path: &str,
        nb_deriv: NbDeriv,
        first: Option<&Self>,
    ) -> Result<Self, ModelError> {
        let obj = object(v, path)?;
        if obj.contains_key("frames") {
            return Err(match first {
                Some(_) => other_kind(path, "has frames (task parameters)", "has none"),
                None => ModelError::field(
                    path,
                    "has frames: a task-parameterised emission, not a Gaussian (read the file \
                     as a task-parameterised model)",
                ),
            });
        }
        parse_gaussian(obj, path, nb_deriv, first.map(Gaussian::dim))
    }
}

impl FileEmission for TpGaussian {
    /// `{"frames": [{"mean": [...], "cov": [[...], ...]}, ...]}`, frame `j`
    /// at `[j]`.
    fn fields(&self) -> Vec<(&'static str, Value)> {
        let frames = self
            .frames()
            .iter()
            .map(|g| {
                Value::Object(
                    gaussian_fields(g)
                        .into_iter()
                        .map(|(k, v)| (k.into(), v))
                        .collect(),
                )
            })
            .collect();
        vec![("frames", Value::Array(frames))]
    }

    fn parse(
        v: &Value,
        path: &str,
        nb_deriv: NbDeriv,
        first: Option<&Self>,
    ) -> Result<Self, ModelError> {
        let obj = object(v, path)?;
        if let Some(key) = ["mean", "cov"].into_iter().find(|k| obj.contains_key(*k)) {
            return Err(match (first, obj.contains_key("frames")) {
                (Some(_), false) => {
                    other_kind(path, "has no frames", "has frames (task parameters)")
                }
                _ => ModelError::field(
                    join(path, key),
                    "a task-parameterised emission holds its Gaussians in frames, not a mean \
                     and cov of its own",
                ),
            });
        }
        let frames_path = join(path, "frames");
        let entries = array(get(obj, path, "frames")?, &frames_path)?;
        if entries.is_empty() {
            return Err(ModelError::field(frames_path, "no frame"));
        }
        if let Some(p) = first.map(TpGaussian::num_frames) {
            if entries.len() != p {
                return Err(ModelError::field(
                    frames_path,
                    format!(
                        "{} frames, expected P = {p} as in emissions[0]",
                        entries.len()
                    ),
                ));
            }
        }
        let mut len = first.map(TpGaussian::local_dim);
        let mut gaussians = Vec::with_capacity(entries.len());
        for (j, entry) in entries.iter().enumerate() {
            let frame_path = format!("{frames_path}[{j}]");
            let g = parse_gaussian(object(entry, &frame_path)?, &frame_path, nb_deriv, len)?;
            len = Some(g.dim());
            gaussians.push(g);
        }
        TpGaussian::new(gaussians).map_err(|e| ModelError::field(frames_path, e.to_string()))
    }
}
