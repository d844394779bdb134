//! The reader of the model file: JSON to the validated [`hsmm::Model`],
//! naming the path of every field in errors. The model's checks are those
//! of [`Hsmm::new`] and [`Model::new`]; this module only parses.
use crate::file::KNOWN_FIELDS;
use crate::{FileDuration, FileEmission, ModelError, ModelFile, FORMAT};
use gauss::{Gaussian, NbDeriv};
use hsmm::{Hsmm, InputTransitions, Model};
use nalgebra::{DMatrix, DVector};
use serde_json::{Map, Value};

pub(crate) fn get<'a>(
    obj: &'a Map<String, Value>,
    path: &str,
    key: &str,
) -> Result<&'a Value, ModelError> {
    obj.get(key)
        .ok_or_else(|| ModelError::field(join(path, key), "missing"))
}

pub(crate) fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

pub(crate) fn object<'a>(v: &'a Value, path: &str) -> Result<&'a Map<String, Value>, ModelError> {
    v.as_object()
        .ok_or_else(|| ModelError::field(path, "expected an object"))
}

pub(crate) fn array<'a>(v: &'a Value, path: &str) -> Result<&'a Vec<Value>, ModelError> {
    v.as_array()
        .ok_or_else(|| ModelError::field(path, "expected an array"))
}

pub(crate) fn number(v: &Value, path: &str) -> Result<f64, ModelError> {
    v.as_f64()
        .filter(|x| x.is_finite())
        .ok_or_else(|| ModelError::field(path, "expected a finite number"))
}

pub(crate) fn integer(v: &Value, path: &str) -> Result<usize, ModelError> {
    v.as_u64()
        .and_then(|x| usize::try_from(x).ok())
        .ok_or_else(|| ModelError::field(path, "expected a non-negative integer"))
}

pub(crate) fn vector(v: &Value, path: &str, len: Option<usize>) -> Result<Vec<f64>, ModelError> {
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

/// `1 row`, `n rows`.
fn rows(n: usize) -> String {
    format!("{n} row{}", if n == 1 { "" } else { "s" })
}

pub(crate) fn matrix(v: &Value, path: &str, n: usize) -> Result<DMatrix<f64>, ModelError> {
    let a = array(v, path)?;
    if a.len() != n {
        return Err(ModelError::field(
            path,
            format!("{}, expected {n}", rows(a.len())),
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

pub(crate) fn gaussian(
    mean: Vec<f64>,
    cov: DMatrix<f64>,
    cov_path: &str,
) -> Result<Gaussian, ModelError> {
    let g = Gaussian::new(DVector::from_vec(mean), cov)
        .map_err(|e| ModelError::field(cov_path, e.to_string()))?;
    // Retrieval and the tracker read the inverse: a covariance whose
    // inverse overflows is refused here, for every command alike.
    if g.precision().iter().any(|x| !x.is_finite()) {
        return Err(ModelError::field(
            cov_path,
            "positive definite, but its inverse overflows (an eigenvalue below ~1e-308)",
        ));
    }
    Ok(g)
}

pub(crate) fn parse_model<D: FileDuration, E: FileEmission>(
    v: &Value,
) -> Result<ModelFile<D, E>, ModelError> {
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
                "{}, expected K = {k} (the length of prior)",
                rows(trans_v.len())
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
    let mut emissions: Vec<E> = Vec::with_capacity(k);
    for (i, ev) in em_v.iter().enumerate() {
        let e = E::parse(ev, &format!("emissions[{i}]"), nb_deriv, emissions.first())?;
        emissions.push(e);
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
        .map(|(i, d)| D::parse(d, &format!("durations[{i}]")))
        .collect::<Result<Vec<_>, _>>()?;

    let metadata: Map<String, Value> = top
        .iter()
        .filter(|(key, _)| !KNOWN_FIELDS.contains(&key.as_str()))
        .map(|(key, val)| (key.clone(), val.clone()))
        .collect();
    let hsmm = Hsmm::new(prior, transition, emissions, durations).map_err(ModelError::from)?;
    let hsmm = match top.get(TRANSITION_INPUT) {
        Some(t) => {
            let t = input_transitions(t, hsmm.transition())?;
            hsmm.with_input_transitions(t).map_err(ModelError::from)?
        }
        None => hsmm,
    };
    let model = Model::new(hsmm, nb_deriv, dt).map_err(ModelError::from)?;
    Ok(ModelFile { model, metadata })
}

/// The optional field of input-dependent transitions
/// (docs/CONVENTIONS.md, "Input-dependent transitions").
pub(crate) const TRANSITION_INPUT: &str = "transition_input";

/// `transition_input`: `{"inputs": [..], "weights": K x K x m, "bias": K x K}`.
fn input_transitions(v: &Value, transition: &[Vec<f64>]) -> Result<InputTransitions, ModelError> {
    let path = TRANSITION_INPUT;
    let obj = object(v, path)?;
    let k = transition.len();
    let inputs_path = join(path, "inputs");
    let inputs = array(get(obj, path, "inputs")?, &inputs_path)?
        .iter()
        .enumerate()
        .map(|(n, x)| integer(x, &format!("{inputs_path}[{n}]")))
        .collect::<Result<Vec<_>, _>>()?;
    if inputs.is_empty() {
        return Err(ModelError::field(
            inputs_path,
            "no input: leave the field out",
        ));
    }
    if let Some(&big) = inputs.iter().find(|&&i| i >= 1 << 20) {
        return Err(ModelError::field(
            inputs_path,
            format!("input {big} is beyond 2^20"),
        ));
    }
    let m = inputs.len();
    let w_path = join(path, "weights");
    let w_rows = array(get(obj, path, "weights")?, &w_path)?;
    if w_rows.len() != k {
        return Err(ModelError::field(
            &w_path,
            format!("{}, expected K = {k}", rows(w_rows.len())),
        ));
    }
    let mut weights = Vec::with_capacity(k);
    for (i, row) in w_rows.iter().enumerate() {
        let row_path = format!("{w_path}[{i}]");
        let cells = array(row, &row_path)?;
        if cells.len() != k {
            return Err(ModelError::field(
                &row_path,
                format!("{} entries, expected K = {k}", cells.len()),
            ));
        }
        weights.push(
            cells
                .iter()
                .enumerate()
                .map(|(j, c)| vector(c, &format!("{row_path}[{j}]"), Some(m)))
                .collect::<Result<Vec<_>, _>>()?,
        );
    }
    let b_path = join(path, "bias");
    let b_rows = array(get(obj, path, "bias")?, &b_path)?;
    if b_rows.len() != k {
        return Err(ModelError::field(
            &b_path,
            format!("{}, expected K = {k}", rows(b_rows.len())),
        ));
    }
    let bias = b_rows
        .iter()
        .enumerate()
        .map(|(i, r)| vector(r, &format!("{b_path}[{i}]"), Some(k)))
        .collect::<Result<Vec<_>, _>>()?;
    InputTransitions::new(transition, inputs, weights, bias).map_err(ModelError::from)
}
