//! The duration models a model file names (`durations[i].type`): how each
//! is written and read.
use crate::read::{array, gaussian, get, integer, join, matrix, number, object, vector};
use crate::ModelError;
use duration::{DurationKind, DurationModel, Geometric, GmmDuration, LearnedRange, Lognormal};
use gauss::{check_simplex, Gmm, SimplexError};
use serde_json::Value;

/// A duration model the file format can hold: `lognormal` or `gmm`
/// ([`DurationKind`], the ADHSMM's file), or `geometric` (an HMM's).
pub trait FileDuration: DurationModel + Clone + std::fmt::Debug + PartialEq + Sized {
    /// The fields of `durations[i]`, `type` first, in file order.
    fn fields(&self) -> Vec<(&'static str, Value)>;

    /// Parses `durations[i]` (its path `path` names fields in errors).
    ///
    /// # Errors
    /// [`ModelError::Field`] naming the field.
    fn parse(v: &Value, path: &str) -> Result<Self, ModelError>;
}

fn numbers(v: &[f64]) -> Value {
    Value::Array(v.iter().map(|&x| Value::from(x)).collect())
}

/// `learned_range` (beyond the contract): `{"log_d": [min, max]}`, and for a
/// `gmm` `"input": [[min, max], ...]`, one pair per input value.
fn range_field(range: &LearnedRange, with_input: bool) -> (&'static str, Value) {
    let mut obj = serde_json::Map::new();
    obj.insert("log_d".into(), numbers(&range.log_d()));
    if with_input {
        let pairs = range.input().iter().map(|p| numbers(p)).collect();
        obj.insert("input".into(), Value::Array(pairs));
    }
    ("learned_range", Value::Object(obj))
}

/// Parses the optional `learned_range` of `durations[i]` with `input_dim`
/// input pairs (none for a lognormal).
fn parse_range(
    obj: &serde_json::Map<String, Value>,
    path: &str,
    input_dim: usize,
) -> Result<Option<LearnedRange>, ModelError> {
    let Some(v) = obj.get("learned_range") else {
        return Ok(None);
    };
    let path = join(path, "learned_range");
    let r = object(v, &path)?;
    let pair = |v: &Value, p: &str| -> Result<[f64; 2], ModelError> {
        let x = vector(v, p, Some(2))?;
        if x[0] > x[1] {
            return Err(ModelError::field(p, "min above max"));
        }
        Ok([x[0], x[1]])
    };
    let log_d = pair(get(r, &path, "log_d")?, &join(&path, "log_d"))?;
    let input_path = join(&path, "input");
    let input = match (r.get("input"), input_dim) {
        (None, 0) => Vec::new(),
        (None, _) => return Err(ModelError::field(input_path, "missing")),
        (Some(v), m) => {
            let a = array(v, &input_path)?;
            if a.len() != m {
                let reason = match m {
                    0 => format!("{} entries, but a lognormal reads no input", a.len()),
                    m => format!("{} entries, expected {m} (input_dim)", a.len()),
                };
                return Err(ModelError::field(input_path, reason));
            }
            a.iter()
                .enumerate()
                .map(|(j, v)| pair(v, &format!("{input_path}[{j}]")))
                .collect::<Result<_, _>>()?
        }
    };
    LearnedRange::new(log_d, input)
        .map(Some)
        .map_err(|e| ModelError::field(path, e.to_string()))
}

impl FileDuration for DurationKind {
    fn fields(&self) -> Vec<(&'static str, Value)> {
        match self {
            DurationKind::Lognormal(l) => {
                let mut fields = vec![
                    ("type", Value::from("lognormal")),
                    ("mu", Value::from(l.mu())),
                    ("var", Value::from(l.var())),
                ];
                fields.extend(l.learned_range().map(|r| range_field(r, false)));
                fields
            }
            DurationKind::Gmm(g) => {
                let comps = g.gmm().components();
                let mut fields = vec![
                    ("type", Value::from("gmm")),
                    ("input_dim", Value::from(g.input_dim())),
                    ("weights", numbers(g.gmm().weights())),
                    (
                        "means",
                        Value::Array(comps.iter().map(|c| numbers(c.mean().as_slice())).collect()),
                    ),
                    (
                        "covs",
                        Value::Array(
                            comps
                                .iter()
                                .map(|c| {
                                    let m = c.cov();
                                    Value::Array(
                                        (0..m.nrows())
                                            .map(|r| {
                                                Value::Array(
                                                    (0..m.ncols())
                                                        .map(|k| Value::from(m[(r, k)]))
                                                        .collect(),
                                                )
                                            })
                                            .collect(),
                                    )
                                })
                                .collect(),
                        ),
                    ),
                ];
                fields.extend(g.learned_range().map(|r| range_field(r, true)));
                fields
            }
        }
    }

    fn parse(v: &Value, path: &str) -> Result<Self, ModelError> {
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
                let range = parse_range(obj, path, 0)?;
                let ln =
                    Lognormal::new(mu, var).map_err(|e| ModelError::field(path, e.to_string()))?;
                match range {
                    Some(r) => ln.with_learned_range(r),
                    None => Ok(ln),
                }
                .map(DurationKind::from)
                .map_err(|e| ModelError::field(join(path, "learned_range"), e.to_string()))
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
                let range = parse_range(obj, path, input_dim)?;
                let g = GmmDuration::new(gmm)
                    .map_err(|e| ModelError::field(covs_path, e.to_string()))?;
                match range {
                    Some(r) => g.with_learned_range(r),
                    None => Ok(g),
                }
                .map(DurationKind::from)
                .map_err(|e| ModelError::field(join(path, "learned_range"), e.to_string()))
            }
            _ => Err(ModelError::field(
                join(path, "type"),
                format!("{kind} is not \"lognormal\" or \"gmm\""),
            )),
        }
    }
}

impl FileDuration for Geometric {
    /// `{"type": "geometric", "stay": a_ii}`.
    fn fields(&self) -> Vec<(&'static str, Value)> {
        vec![
            ("type", Value::from("geometric")),
            ("stay", Value::from(self.stay())),
        ]
    }

    fn parse(v: &Value, path: &str) -> Result<Self, ModelError> {
        let obj = object(v, path)?;
        let kind = get(obj, path, "type")?;
        if kind.as_str() != Some("geometric") {
            return Err(ModelError::field(
                join(path, "type"),
                format!("{kind} is not \"geometric\""),
            ));
        }
        let stay_path = join(path, "stay");
        let stay = number(get(obj, path, "stay")?, &stay_path)?;
        Geometric::new(stay).map_err(|e| ModelError::field(stay_path, e.to_string()))
    }
}
