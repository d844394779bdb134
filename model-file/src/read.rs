//! The reader of the model file: JSON to the validated [`hsmm::Model`],
//! naming the path of every field in errors. The model's checks are those
//! of [`Hsmm::new`] and [`Model::new`]; this module only parses.
use crate::file::KNOWN_FIELDS;
use crate::{ModelError, ModelFile, FORMAT};
use duration::{DurationKind, GmmDuration, Lognormal};
use gauss::{check_simplex, Gaussian, Gmm, NbDeriv, SimplexError};
use hsmm::{Hsmm, Model};
use nalgebra::{DMatrix, DVector};
use serde_json::{Map, Value};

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

pub(crate) fn parse_model(v: &Value) -> Result<ModelFile, ModelError> {
    let top = object(v, "(top level)")?;
    let format = get(top, "", "format")?;
    if format.as_str() != Some(FORMAT) {
        return Err(ModelError::field(
            "format",
            format!("{format} is not \"{FORMAT}\""),
        ));
    }
    let nb_deriv = NbDeriv::new(integer(get(top, "", "nb_deriv")?, "nb_deriv")?)
        .map_err(|e| ModelError::field("nb_deriv", e.to_string()))?;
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
    let hsmm = Hsmm::new(prior, transition, emissions, durations).map_err(ModelError::from)?;
    let model = Model::new(hsmm, nb_deriv, dt).map_err(ModelError::from)?;
    Ok(ModelFile { model, metadata })
}

fn parse_duration(v: &Value, path: &str) -> Result<DurationKind, ModelError> {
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
                .map(DurationKind::from)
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
            check_simplex(&weights, false).map_err(|e| {
                let field = match e {
                    SimplexError::Entry { index, .. } => format!("{path}.weights[{index}]"),
                    SimplexError::Sum { .. } => join(path, "weights"),
                };
                ModelError::field(field, e.to_string())
            })?;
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
                .map(DurationKind::from)
                .map_err(|e| ModelError::field(covs_path, e.to_string()))
        }
        _ => Err(ModelError::field(
            join(path, "type"),
            format!("{kind} is not \"lognormal\" or \"gmm\""),
        )),
    }
}
