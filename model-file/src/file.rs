//! The model interchange file `adhsmm/1` (SPEC section 6).

use crate::ModelError;
use duration::{Duration, DurationModel, GmmDuration, Lognormal};
use gauss::{Gaussian, Gmm};
use nalgebra::{DMatrix, DVector};
use serde_json::{Map, Value};
use std::path::Path;

/// The format tag of the file.
pub const FORMAT: &str = "adhsmm/1";

/// Tolerance on "sums to 1" for `prior`, `transition` rows and mixture weights.
pub const SUM_TOLERANCE: f64 = 1e-6;

/// A validated ADHSMM: priors, transitions, Gaussian emissions over
/// `zeta = [x, dx, ddx]` and one duration model per state.
///
/// Built only through [`Model::new`] or [`Model::from_json`], which check
/// everything SPEC section 6 lists, so every `Model` is consistent.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    nb_deriv: usize,
    dt: f64,
    prior: Vec<f64>,
    transition: Vec<Vec<f64>>,
    emissions: Vec<Gaussian>,
    durations: Vec<Duration>,
    metadata: Map<String, Value>,
}

/// The parts of a [`Model`], before validation.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelParts {
    /// Number of derivative blocks in an observation, 1 to 3.
    pub nb_deriv: usize,
    /// Time step in seconds, > 0.
    pub dt: f64,
    /// Initial state distribution `Pi` (K values summing to 1).
    pub prior: Vec<f64>,
    /// `a_{i,j}`, K rows of K; each row sums to 1, or is all 0 (a final state).
    pub transition: Vec<Vec<f64>>,
    /// One emission per state, dimension `E = D * nb_deriv`.
    pub emissions: Vec<Gaussian>,
    /// One duration model per state.
    pub durations: Vec<Duration>,
    /// Extra top-level fields (training metadata), written back on save.
    pub metadata: Map<String, Value>,
}

impl Model {
    /// Validates the parts (SPEC section 6).
    ///
    /// # Errors
    /// [`ModelError::Field`] naming the first offending field.
    pub fn new(parts: ModelParts) -> Result<Self, ModelError> {
        let ModelParts {
            nb_deriv,
            dt,
            prior,
            transition,
            emissions,
            durations,
            metadata,
        } = parts;
        if !(1..=3).contains(&nb_deriv) {
            return Err(ModelError::field(
                "nb_deriv",
                format!("{nb_deriv} is not 1, 2 or 3"),
            ));
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ModelError::field(
                "dt",
                format!("{dt} is not a finite positive number"),
            ));
        }
        let k = prior.len();
        if k == 0 {
            return Err(ModelError::field("prior", "no state"));
        }
        check_distribution("prior", &prior, false)?;
        if transition.len() != k {
            return Err(ModelError::field(
                "transition",
                format!("{} rows, expected K = {k}", transition.len()),
            ));
        }
        for (i, row) in transition.iter().enumerate() {
            let name = format!("transition[{i}]");
            if row.len() != k {
                return Err(ModelError::field(
                    name,
                    format!("{} values, expected K = {k}", row.len()),
                ));
            }
            check_distribution(&name, row, true)?;
        }
        if emissions.len() != k {
            return Err(ModelError::field(
                "emissions",
                format!("{} entries, expected K = {k}", emissions.len()),
            ));
        }
        let e = emissions[0].dim();
        for (i, em) in emissions.iter().enumerate() {
            if em.dim() != e {
                return Err(ModelError::field(
                    format!("emissions[{i}].mean"),
                    format!("{} values, expected E = {e} as in emissions[0]", em.dim()),
                ));
            }
        }
        if e % nb_deriv != 0 {
            return Err(ModelError::field(
                "emissions[0].mean",
                format!("E = {e} values is not a multiple of nb_deriv = {nb_deriv}"),
            ));
        }
        if durations.len() != k {
            return Err(ModelError::field(
                "durations",
                format!("{} entries, expected K = {k}", durations.len()),
            ));
        }
        let mut input_dim = None;
        for (i, d) in durations.iter().enumerate() {
            if let Duration::Gmm(_) = d {
                match input_dim {
                    None => input_dim = Some((i, d.input_dim())),
                    Some((j, m)) if m != d.input_dim() => {
                        return Err(ModelError::field(
                            format!("durations[{i}].input_dim"),
                            format!("{} but durations[{j}].input_dim is {m}", d.input_dim()),
                        ))
                    }
                    Some(_) => {}
                }
            }
        }
        Ok(Model {
            nb_deriv,
            dt,
            prior,
            transition,
            emissions,
            durations,
            metadata,
        })
    }

    /// Number of states K.
    pub fn num_states(&self) -> usize {
        self.prior.len()
    }

    /// Number of derivative blocks (1 position, 2 + velocity, 3 + acceleration).
    pub fn nb_deriv(&self) -> usize {
        self.nb_deriv
    }

    /// Time step in seconds.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Emission dimension `E = D * nb_deriv`.
    pub fn emission_dim(&self) -> usize {
        self.emissions[0].dim()
    }

    /// Position dimension `D`.
    pub fn position_dim(&self) -> usize {
        self.emission_dim() / self.nb_deriv
    }

    /// Input dimension of the duration models (0 when all are lognormal).
    pub fn input_dim(&self) -> usize {
        self.durations
            .iter()
            .map(|d| d.input_dim())
            .max()
            .unwrap_or(0)
    }

    /// Initial state distribution.
    pub fn prior(&self) -> &[f64] {
        &self.prior
    }

    /// Transition matrix, row `i` = from state `i`.
    pub fn transition(&self) -> &[Vec<f64>] {
        &self.transition
    }

    /// Whether state `i` is final (its transition row is all 0).
    pub fn is_final(&self, i: usize) -> bool {
        self.transition
            .get(i)
            .is_some_and(|row| row.iter().all(|&a| a == 0.0))
    }

    /// Emissions, one per state.
    pub fn emissions(&self) -> &[Gaussian] {
        &self.emissions
    }

    /// Duration models, one per state.
    pub fn durations(&self) -> &[Duration] {
        &self.durations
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

    /// The parts, for building a modified model.
    pub fn into_parts(self) -> ModelParts {
        ModelParts {
            nb_deriv: self.nb_deriv,
            dt: self.dt,
            prior: self.prior,
            transition: self.transition,
            emissions: self.emissions,
            durations: self.durations,
            metadata: self.metadata,
        }
    }

    /// Parses and validates a model file's text.
    ///
    /// # Errors
    /// [`ModelError::Json`] for text that is not JSON, [`ModelError::Field`]
    /// naming the field for anything SPEC section 6 refuses.
    pub fn from_json(text: &str) -> Result<Self, ModelError> {
        let value: Value =
            serde_json::from_str(text).map_err(|e| ModelError::Json(e.to_string()))?;
        parse_model(&value)
    }

    /// Reads a model file; errors name the file.
    ///
    /// # Errors
    /// [`ModelError::Io`], or [`ModelError::InFile`] around those of
    /// [`Self::from_json`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ModelError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        Self::from_json(&text).map_err(|e| ModelError::InFile {
            path: path.display().to_string(),
            error: Box::new(e),
        })
    }

    /// The model file's text: JSON indented by two spaces, an array of
    /// numbers on one line (a matrix is one row per line), numbers in the
    /// shortest form that reads back to the same `f64`, metadata after the
    /// format's fields. Deterministic: the same model gives the same bytes.
    pub fn to_json(&self) -> String {
        let num = |x: f64| Json::Scalar(Value::from(x));
        let vector = |v: &[f64]| Json::Array(v.iter().map(|&x| num(x)).collect());
        let matrix = |m: &DMatrix<f64>| Json::Array(rows(m).iter().map(|r| vector(r)).collect());
        let obj = |fields: Vec<(&str, Json)>| {
            Json::Object(
                fields
                    .into_iter()
                    .map(|(k, v)| (k.to_string(), v))
                    .collect(),
            )
        };
        let emissions = self
            .emissions
            .iter()
            .map(|g| {
                obj(vec![
                    ("mean", vector(g.mean().as_slice())),
                    ("cov", matrix(g.cov())),
                ])
            })
            .collect();
        let durations = self
            .durations
            .iter()
            .map(|d| match d {
                Duration::Lognormal(l) => obj(vec![
                    ("type", Json::Scalar(Value::from("lognormal"))),
                    ("mu", num(l.mu())),
                    ("var", num(l.var())),
                ]),
                Duration::Gmm(g) => obj(vec![
                    ("type", Json::Scalar(Value::from("gmm"))),
                    ("input_dim", Json::Scalar(Value::from(g.input_dim()))),
                    ("weights", vector(g.gmm().weights())),
                    (
                        "means",
                        Json::Array(
                            g.gmm()
                                .components()
                                .iter()
                                .map(|c| vector(c.mean().as_slice()))
                                .collect(),
                        ),
                    ),
                    (
                        "covs",
                        Json::Array(
                            g.gmm()
                                .components()
                                .iter()
                                .map(|c| matrix(c.cov()))
                                .collect(),
                        ),
                    ),
                ]),
            })
            .collect();
        let mut fields = vec![
            ("format", Json::Scalar(Value::from(FORMAT))),
            ("nb_deriv", Json::Scalar(Value::from(self.nb_deriv))),
            ("dt", num(self.dt)),
            ("prior", vector(&self.prior)),
            (
                "transition",
                Json::Array(self.transition.iter().map(|r| vector(r)).collect()),
            ),
            ("emissions", Json::Array(emissions)),
            ("durations", Json::Array(durations)),
        ];
        fields.extend(
            self.metadata
                .iter()
                .map(|(k, v)| (k.as_str(), Json::from(v))),
        );
        let mut s = String::new();
        obj(fields).write(0, &mut s);
        s.push('\n');
        s
    }

    /// Writes the model file.
    ///
    /// # Errors
    /// [`ModelError::Io`] naming the file.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), ModelError> {
        let path = path.as_ref();
        std::fs::write(path, self.to_json()).map_err(|e| ModelError::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        })
    }
}

const KNOWN_FIELDS: [&str; 7] = [
    "format",
    "nb_deriv",
    "dt",
    "prior",
    "transition",
    "emissions",
    "durations",
];

/// JSON with the field order kept (the format's fields first), written
/// indented with arrays of scalars on one line.
enum Json {
    Scalar(Value),
    Array(Vec<Json>),
    Object(Vec<(String, Json)>),
}

impl From<&Value> for Json {
    fn from(v: &Value) -> Self {
        match v {
            Value::Array(a) => Json::Array(a.iter().map(Json::from).collect()),
            Value::Object(m) => {
                Json::Object(m.iter().map(|(k, v)| (k.clone(), Json::from(v))).collect())
            }
            scalar => Json::Scalar(scalar.clone()),
        }
    }
}

impl Json {
    fn write(&self, indent: usize, out: &mut String) {
        let pad = |n: usize, out: &mut String| out.extend(std::iter::repeat_n(' ', n));
        match self {
            Json::Scalar(v) => out.push_str(&v.to_string()),
            Json::Array(items) if items.iter().all(|x| matches!(x, Json::Scalar(_))) => {
                out.push('[');
                for (i, x) in items.iter().enumerate() {
                    if i > 0 {
                        out.push_str(", ");
                    }
                    x.write(indent, out);
                }
                out.push(']');
            }
            Json::Array(items) => {
                out.push_str("[\n");
                for (i, x) in items.iter().enumerate() {
                    pad(indent + 2, out);
                    x.write(indent + 2, out);
                    out.push_str(if i + 1 < items.len() { ",\n" } else { "\n" });
                }
                pad(indent, out);
                out.push(']');
            }
            Json::Object(fields) if fields.is_empty() => out.push_str("{}"),
            Json::Object(fields) => {
                out.push_str("{\n");
                for (i, (k, x)) in fields.iter().enumerate() {
                    pad(indent + 2, out);
                    out.push_str(&Value::String(k.clone()).to_string());
                    out.push_str(": ");
                    x.write(indent + 2, out);
                    out.push_str(if i + 1 < fields.len() { ",\n" } else { "\n" });
                }
                pad(indent, out);
                out.push('}');
            }
        }
    }
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|r| (0..m.ncols()).map(|c| m[(r, c)]).collect())
        .collect()
}

fn check_distribution(name: &str, p: &[f64], may_be_zero: bool) -> Result<(), ModelError> {
    for (i, &x) in p.iter().enumerate() {
        if !(x.is_finite() && x >= 0.0) {
            return Err(ModelError::field(
                format!("{name}[{i}]"),
                format!("{x} is not a probability"),
            ));
        }
    }
    let sum: f64 = p.iter().sum();
    if may_be_zero && sum == 0.0 {
        return Ok(());
    }
    if (sum - 1.0).abs() > SUM_TOLERANCE {
        let expect = if may_be_zero { "1 (or all 0)" } else { "1" };
        return Err(ModelError::field(
            name,
            format!("sums to {sum}, expected {expect}"),
        ));
    }
    Ok(())
}

// ---- parsing, with the path of every field in errors ----

fn get<'a>(obj: &'a Map<String, Value>, path: &str, key: &str) -> Result<&'a Value, ModelError> {
    obj.get(key)
        .ok_or_else(|| ModelError::field(join(path, key), "missing"))
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

fn object<'a>(v: &'a Value, path: &str) -> Result<&'a Map<String, Value>, ModelError> {
    v.as_object()
        .ok_or_else(|| ModelError::field(path, "expected an object"))
}

fn array<'a>(v: &'a Value, path: &str) -> Result<&'a Vec<Value>, ModelError> {
    v.as_array()
        .ok_or_else(|| ModelError::field(path, "expected an array"))
}

fn number(v: &Value, path: &str) -> Result<f64, ModelError> {
    v.as_f64()
        .filter(|x| x.is_finite())
        .ok_or_else(|| ModelError::field(path, "expected a finite number"))
}

fn integer(v: &Value, path: &str) -> Result<usize, ModelError> {
    v.as_u64()
        .and_then(|x| usize::try_from(x).ok())
        .ok_or_else(|| ModelError::field(path, "expected a non-negative integer"))
}

fn vector(v: &Value, path: &str, len: Option<usize>) -> Result<Vec<f64>, ModelError> {
    let a = array(v, path)?;
    if let Some(n) = len {
        if a.len() != n {
            return Err(ModelError::field(
                path,
                format!("{} values, expected {n}", a.len()),
            ));
        }
    }
    a.iter()
        .enumerate()
        .map(|(i, x)| number(x, &format!("{path}[{i}]")))
        .collect()
}

fn matrix(v: &Value, path: &str, n: usize) -> Result<DMatrix<f64>, ModelError> {
    let a = array(v, path)?;
    if a.len() != n {
        return Err(ModelError::field(
            path,
            format!("{} rows, expected {n}", a.len()),
        ));
    }
    let mut m = DMatrix::zeros(n, n);
    for (r, row) in a.iter().enumerate() {
        let row = vector(row, &format!("{path}[{r}]"), Some(n))?;
        for (c, x) in row.into_iter().enumerate() {
            m[(r, c)] = x;
        }
    }
    Ok(m)
}

fn gaussian(mean: Vec<f64>, cov: DMatrix<f64>, cov_path: &str) -> Result<Gaussian, ModelError> {
    Gaussian::new(DVector::from_vec(mean), cov)
        .map_err(|e| ModelError::field(cov_path, e.to_string()))
}

fn parse_model(v: &Value) -> Result<Model, ModelError> {
    let top = object(v, "(top level)")?;
    let format = get(top, "", "format")?;
    if format.as_str() != Some(FORMAT) {
        return Err(ModelError::field(
            "format",
            format!("{format} is not \"{FORMAT}\""),
        ));
    }
    let nb_deriv = integer(get(top, "", "nb_deriv")?, "nb_deriv")?;
    let dt = number(get(top, "", "dt")?, "dt")?;
    let prior = vector(get(top, "", "prior")?, "prior", None)?;
    let k = prior.len();
    let trans_v = array(get(top, "", "transition")?, "transition")?;
    if trans_v.len() != k {
        return Err(ModelError::field(
            "transition",
            format!(
                "{} rows, expected K = {k} (the length of prior)",
                trans_v.len()
            ),
        ));
    }
    let transition = trans_v
        .iter()
        .enumerate()
        .map(|(i, r)| vector(r, &format!("transition[{i}]"), Some(k)))
        .collect::<Result<Vec<_>, _>>()?;

    let em_v = array(get(top, "", "emissions")?, "emissions")?;
    if em_v.len() != k {
        return Err(ModelError::field(
            "emissions",
            format!("{} entries, expected K = {k}", em_v.len()),
        ));
    }
    let mut emissions = Vec::with_capacity(k);
    let mut e_dim = None;
    for (i, ev) in em_v.iter().enumerate() {
        let path = format!("emissions[{i}]");
        let obj = object(ev, &path)?;
        let mean = vector(get(obj, &path, "mean")?, &join(&path, "mean"), e_dim)?;
        if mean.is_empty() {
            return Err(ModelError::field(join(&path, "mean"), "empty"));
        }
        e_dim = Some(mean.len());
        let cov_path = join(&path, "cov");
        let cov = matrix(get(obj, &path, "cov")?, &cov_path, mean.len())?;
        emissions.push(gaussian(mean, cov, &cov_path)?);
    }

    let du_v = array(get(top, "", "durations")?, "durations")?;
    if du_v.len() != k {
        return Err(ModelError::field(
            "durations",
            format!("{} entries, expected K = {k}", du_v.len()),
        ));
    }
    let durations = du_v
        .iter()
        .enumerate()
        .map(|(i, d)| parse_duration(d, &format!("durations[{i}]")))
        .collect::<Result<Vec<_>, _>>()?;

    let metadata: Map<String, Value> = top
        .iter()
        .filter(|(key, _)| !KNOWN_FIELDS.contains(&key.as_str()))
        .map(|(key, val)| (key.clone(), val.clone()))
        .collect();
    Model::new(ModelParts {
        nb_deriv,
        dt,
        prior,
        transition,
        emissions,
        durations,
        metadata,
    })
}

fn parse_duration(v: &Value, path: &str) -> Result<Duration, ModelError> {
    let obj = object(v, path)?;
    let kind = get(obj, path, "type")?;
    match kind.as_str() {
        Some("lognormal") => {
            let mu = number(get(obj, path, "mu")?, &join(path, "mu"))?;
            let var = number(get(obj, path, "var")?, &join(path, "var"))?;
            if var <= 0.0 {
                return Err(ModelError::field(
                    join(path, "var"),
                    format!("{var} is not positive"),
                ));
            }
            Lognormal::new(mu, var)
                .map(Duration::from)
                .map_err(|e| ModelError::field(path, e.to_string()))
        }
        Some("gmm") => {
            let input_dim = integer(get(obj, path, "input_dim")?, &join(path, "input_dim"))?;
            if input_dim == 0 {
                return Err(ModelError::field(
                    join(path, "input_dim"),
                    "must be at least 1",
                ));
            }
            let n = input_dim + 1;
            let weights = vector(get(obj, path, "weights")?, &join(path, "weights"), None)?;
            if weights.is_empty() {
                return Err(ModelError::field(join(path, "weights"), "no component"));
            }
            let kd = weights.len();
            check_distribution(&join(path, "weights"), &weights, false)?;
            let entries = |key: &str| -> Result<&Vec<Value>, ModelError> {
                let p = join(path, key);
                let v = array(get(obj, path, key)?, &p)?;
                if v.len() != kd {
                    return Err(ModelError::field(
                        p,
                        format!("{} entries, expected {kd} (the length of weights)", v.len()),
                    ));
                }
                Ok(v)
            };
            let (means_path, covs_path) = (join(path, "means"), join(path, "covs"));
            let (means_v, covs_v) = (entries("means")?, entries("covs")?);
            let mut comps = Vec::with_capacity(kd);
            for j in 0..kd {
                let mean = vector(&means_v[j], &format!("{means_path}[{j}]"), Some(n))?;
                let cp = format!("{covs_path}[{j}]");
                let cov = matrix(&covs_v[j], &cp, n)?;
                comps.push(gaussian(mean, cov, &cp)?);
            }
            let gmm = Gmm::new(weights, comps)
                .map_err(|e| ModelError::field(join(path, "weights"), e.to_string()))?;
            GmmDuration::new(gmm)
                .map(Duration::from)
                .map_err(|e| ModelError::field(covs_path, e.to_string()))
        }
        _ => Err(ModelError::field(
            join(path, "type"),
            format!("{kind} is not \"lognormal\" or \"gmm\""),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gauss::Rng;
    use proptest::prelude::*;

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

    fn with(edit: impl FnOnce(&mut Value)) -> Result<Model, ModelError> {
        let mut v: Value = serde_json::from_str(EXAMPLE).unwrap();
        edit(&mut v);
        Model::from_json(&v.to_string())
    }

    fn err(edit: impl FnOnce(&mut Value)) -> String {
        with(edit).unwrap_err().to_string()
    }

    #[test]
    fn spec_example_loads() {
        let m = Model::from_json(EXAMPLE).unwrap();
        assert_eq!(m.num_states(), 2);
        assert_eq!(m.emission_dim(), 2);
        assert_eq!(m.position_dim(), 1);
        assert_eq!(m.input_dim(), 1);
        assert!(!m.is_final(0) && m.is_final(1));
        assert_eq!(m.metadata()["training"]["seed"], 3);
        assert_eq!(Model::from_json(&m.to_json()).unwrap(), m);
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
            "transition: 1 rows, expected K = 2 (the length of prior)"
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
        assert!(Model::from_json("{")
            .unwrap_err()
            .to_string()
            .starts_with("not valid JSON"));
        assert_eq!(
            Model::from_json("[]").unwrap_err().to_string(),
            "(top level): expected an object"
        );
        // A final state may have an all-zero row anywhere; extra fields anywhere are ignored.
        assert!(with(|v| v["emissions"][0]["note"] = "x".into()).is_ok());
    }

    #[test]
    fn reserved_metadata_is_refused() {
        let mut m = Model::from_json(EXAMPLE).unwrap();
        let mut meta = Map::new();
        meta.insert("prior".into(), Value::Null);
        assert!(m.set_metadata(meta).is_err());
    }

    fn random_model(seed: u64) -> Model {
        let mut r = Rng::new(seed);
        let k = 1 + r.below(4);
        let nb_deriv = 1 + r.below(3);
        let d = 1 + r.below(3);
        let e = d * nb_deriv;
        let input_dim = 1 + r.below(3);
        let spd = |r: &mut Rng, n: usize| {
            let a = DMatrix::from_fn(n, n, |_, _| r.normal());
            &a * a.transpose() + DMatrix::identity(n, n) * r.uniform_in(0.01, 1.0)
        };
        let simplex = |r: &mut Rng, n: usize| {
            let raw: Vec<f64> = (0..n).map(|_| r.uniform() + 1e-3).collect();
            let s: f64 = raw.iter().sum();
            raw.iter().map(|x| x / s).collect::<Vec<f64>>()
        };
        let emissions = (0..k)
            .map(|_| {
                Gaussian::new(
                    DVector::from_fn(e, |_, _| r.normal() * 10.0),
                    spd(&mut r, e),
                )
                .unwrap()
            })
            .collect();
        let durations = (0..k)
            .map(|_| {
                if r.below(2) == 0 {
                    Lognormal::new(r.uniform_in(0.0, 4.0), r.uniform_in(0.001, 0.5))
                        .unwrap()
                        .into()
                } else {
                    let kd = 1 + r.below(3);
                    let comps = (0..kd)
                        .map(|_| {
                            let mut mean = DVector::from_fn(input_dim + 1, |_, _| r.normal());
                            mean[input_dim] = r.uniform_in(0.0, 3.0);
                            Gaussian::new(mean, spd(&mut r, input_dim + 1) * 0.1).unwrap()
                        })
                        .collect();
                    GmmDuration::new(Gmm::new(simplex(&mut r, kd), comps).unwrap())
                        .unwrap()
                        .into()
                }
            })
            .collect();
        let transition = (0..k)
            .map(|i| {
                if i + 1 == k {
                    vec![0.0; k]
                } else {
                    simplex(&mut r, k)
                }
            })
            .collect();
        Model::new(ModelParts {
            nb_deriv,
            dt: r.uniform_in(0.001, 0.1),
            prior: simplex(&mut r, k),
            transition,
            emissions,
            durations,
            metadata: Map::new(),
        })
        .unwrap()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn save_then_load_is_bit_identical(seed in 0u64..1_000_000) {
            let m = random_model(seed);
            let text = m.to_json();
            let back = Model::from_json(&text).unwrap();
            // PartialEq on f64 is bitwise for these finite values; compare the text too.
            prop_assert_eq!(&back, &m);
            prop_assert_eq!(back.to_json(), text);
            for (a, b) in back.emissions().iter().zip(m.emissions()) {
                for (x, y) in a.cov().iter().zip(b.cov().iter()) {
                    prop_assert_eq!(x.to_bits(), y.to_bits());
                }
            }
        }
    }
}
