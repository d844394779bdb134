//! The writer of the model file: the format's fields in order, then the
//! metadata; arrays of numbers on one line, numbers in the shortest form
//! that reads back to the same `f64`.
use crate::{FileDuration, FileEmission, ModelFile, FORMAT};
use hsmm::learn::TrainingReport;
use serde_json::{json, Map, Value};

/// The model file's text: JSON indented by two spaces, an array of
/// numbers on one line (a matrix is one row per line), numbers in the
/// shortest form that reads back to the same `f64`, metadata after the
/// format's fields. Deterministic: the same model gives the same bytes.
pub(crate) fn to_json<D: FileDuration, E: FileEmission>(file: &ModelFile<D, E>) -> String {
    let model = &file.model;
    let num = |x: f64| Json::Scalar(Value::from(x));
    let vector = |v: &[f64]| Json::Array(v.iter().map(|&x| num(x)).collect());
    let obj = |fields: Vec<(&str, Json)>| {
        Json::Object(
            fields
                .into_iter()
                .map(|(k, v)| (k.to_string(), v))
                .collect(),
        )
    };
    let emissions = model
        .emissions()
        .iter()
        .map(|g| entry(g.fields()))
        .collect();
    let durations = model
        .durations()
        .iter()
        .map(|d| entry(d.fields()))
        .collect();
    let mut fields = vec![
        ("format", Json::Scalar(Value::from(FORMAT))),
        (
            "nb_deriv",
            Json::Scalar(Value::from(model.nb_deriv().get())),
        ),
        ("dt", num(model.dt())),
        ("prior", vector(model.prior())),
        (
            "transition",
            Json::Array(model.transition().iter().map(|r| vector(r)).collect()),
        ),
        ("emissions", Json::Array(emissions)),
        ("durations", Json::Array(durations)),
    ];
    if let Some(t) = model.hsmm().input_transitions() {
        let k = t.num_states();
        let ints = Json::Array(
            t.inputs()
                .iter()
                .map(|&i| Json::Scalar(Value::from(i)))
                .collect(),
        );
        let weights = (0..k)
            .map(|i| Json::Array((0..k).map(|j| vector(&t.weight(i, j))).collect()))
            .collect();
        let bias = (0..k)
            .map(|i| vector(&(0..k).map(|j| t.bias(i, j)).collect::<Vec<_>>()))
            .collect();
        fields.push((
            crate::read::TRANSITION_INPUT,
            obj(vec![
                ("inputs", ints),
                ("weights", Json::Array(weights)),
                ("bias", Json::Array(bias)),
            ]),
        ));
    }
    fields.extend(
        file.metadata
            .iter()
            .map(|(k, v)| (k.as_str(), Json::from(v))),
    );
    let mut s = String::new();
    obj(fields).write(0, &mut s);
    s.push('\n');
    s
}

/// An entry of `emissions` or `durations` from its fields, in their order;
/// within them, a `mean` comes before its `cov` (serde_json sorts the keys
/// of the objects it holds).
fn entry(fields: Vec<(&'static str, Value)>) -> Json {
    fn ordered(v: &Value) -> Json {
        match v {
            Value::Array(a) => Json::Array(a.iter().map(ordered).collect()),
            Value::Object(m) => {
                let rank = |k: &str| ["mean", "cov"].iter().position(|x| *x == k).unwrap_or(2);
                let mut entries: Vec<(&String, &Value)> = m.iter().collect();
                entries.sort_by_key(|(k, _)| rank(k));
                Json::Object(
                    entries
                        .into_iter()
                        .map(|(k, v)| (k.clone(), ordered(v)))
                        .collect(),
                )
            }
            scalar => Json::Scalar(scalar.clone()),
        }
    }
    Json::Object(
        fields
            .into_iter()
            .map(|(k, v)| (k.to_string(), ordered(&v)))
            .collect(),
    )
}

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

/// The `training` object of a fitted model (serde_json orders its keys).
pub(crate) fn training(report: &TrainingReport) -> Value {
    let mut entries: Vec<(&str, Value)> = vec![
        ("method", json!(report.method)),
        ("states", json!(report.states)),
        ("topology", json!(report.topology.to_string())),
        ("seed", json!(report.seed)),
        ("duration_components", json!(report.duration_components)),
        ("input_dim", json!(report.input_dim)),
        ("demos", json!(report.recordings)),
        ("observations", json!(report.observations)),
        ("iterations", json!(report.iterations)),
        ("converged", json!(report.converged)),
        ("log_likelihood", json!(report.log_likelihood)),
        (
            "emission_regularization",
            json!(report.emission_regularization),
        ),
        (
            "duration_regularization",
            json!(report.duration_regularization),
        ),
        ("duration_var_floor", json!(report.duration_var_floor)),
        ("visits", json!(report.visits)),
    ];
    entries.extend([
        ("objective", json!(report.objective)),
        ("objective_value", json!(report.objective_value)),
        ("restarts", json!(report.restarts)),
        ("best_start", json!(report.best_start)),
        ("hmm_iterations", json!(report.hmm_iterations)),
        ("hmm_log_likelihood", json!(report.hmm_log_likelihood)),
        ("duration_var_max", json!(report.duration_var_max)),
        ("parameters", json!(report.parameters)),
    ]);
    if let Some(sel) = &report.states_selection {
        let candidates: Vec<Value> = sel
            .candidates
            .iter()
            .map(|(k, c)| match c {
                Ok((ll, p, bic)) => json!({
                    "states": k, "log_likelihood": ll, "parameters": p, "bic": bic
                }),
                Err(e) => json!({ "states": k, "error": e }),
            })
            .collect();
        entries.push((
            "states_selection",
            json!({
                "criterion": sel.criterion,
                "candidates": candidates,
                "chosen": sel.chosen,
            }),
        ));
    }
    let mut training = Map::new();
    for (key, v) in entries {
        training.insert(key.into(), v);
    }
    Value::Object(training)
}
