//! Transitions that depend on an input (beyond the paper, its section 5;
//! in the manner of input-output HMMs, Bengio and Frasconi 1995):
//! `a_{i,j}(u) = exp(w_{i,j}' u + c_{i,j}) / sum_k exp(w_{i,k}' u + c_{i,k})`
//! over the successors `j` of state `i` that the topology allows, 0
//! elsewhere. The transition out of state `i` at step `t` reads the input
//! at `t`, the step where `i` is left. With every `w = 0` and
//! `c_{i,j} = ln a_{i,j}` it is the constant matrix `a`.
use crate::HsmmError;
use nalgebra::{DMatrix, DVector};

/// The weight of the Gaussian prior of the learning on each standardised
/// parameter: the objective gains `-RIDGE / 2 sum (w~^2 + c~^2)` over every
/// transition of the topology, `w~ = w sd` and `c~ = c + w . mean` the
/// parameters on inputs standardised over the demonstrations, so that
/// branches the inputs separate exactly keep finite weights.
pub const TRANSITION_RIDGE: f64 = 1e-2;

/// Newton steps of one M-step of a state's transitions (each a gain, or
/// the step is halved until it is one).
const NEWTON_STEPS: usize = 25;

/// The softmax transitions of a model: per state its successors (the
/// topology, fixed), and per transition `i -> j` a weight vector `w_{i,j}`
/// over the inputs it reads and a bias `c_{i,j}`.
#[derive(Debug, Clone, PartialEq)]
pub struct InputTransitions {
    /// The entries of the model's input `u` the transitions read, in the
    /// order of the weights (indices into the input row).
    inputs: Vec<usize>,
    /// `successors[i]`: the states `j` with `a_{i,j}` allowed, increasing
    /// (none: `i` is final).
    successors: Vec<Vec<usize>>,
    /// `weights[i][n]`: `w_{i,j}` for `j = successors[i][n]`, one value
    /// per entry of `inputs`.
    weights: Vec<Vec<Vec<f64>>>,
    /// `bias[i][n]`: `c_{i,j}` for `j = successors[i][n]`.
    bias: Vec<Vec<f64>>,
}

impl InputTransitions {
    /// The transitions whose topology is the support of `transition` (the
    /// states `j` with `a_{i,j} > 0` are the successors of `i`), reading
    /// the entries `inputs` of the input, with weights `weights[i][j]`
    /// (`inputs.len()` values) and biases `bias[i][j]`, both K x K (the
    /// entries outside the support are not read and must be 0).
    ///
    /// # Errors
    /// [`HsmmError::InvalidModel`] naming the field: sizes that do not
    /// agree with K or with `inputs`, a value that is not finite, a weight
    /// or bias outside the support that is not 0, an input index used
    /// twice.
    pub fn new(
        transition: &[Vec<f64>],
        inputs: Vec<usize>,
        weights: Vec<Vec<Vec<f64>>>,
        bias: Vec<Vec<f64>>,
    ) -> Result<Self, HsmmError> {
        let bad = |field: String, reason: String| HsmmError::InvalidModel { field, reason };
        let k = transition.len();
        let m = inputs.len();
        for (n, &i) in inputs.iter().enumerate() {
            if inputs[..n].contains(&i) {
                return Err(bad(
                    format!("transition_input.inputs[{n}]"),
                    format!("input {i} is listed twice"),
                ));
            }
        }
        if weights.len() != k {
            return Err(bad(
                "transition_input.weights".into(),
                format!("{} rows, expected K = {k}", weights.len()),
            ));
        }
        if bias.len() != k {
            return Err(bad(
                "transition_input.bias".into(),
                format!("{} rows, expected K = {k}", bias.len()),
            ));
        }
        let mut successors = Vec::with_capacity(k);
        let (mut w_out, mut c_out) = (Vec::with_capacity(k), Vec::with_capacity(k));
        for (i, row) in transition.iter().enumerate() {
            if weights[i].len() != k || bias[i].len() != k {
                return Err(bad(
                    format!("transition_input.weights[{i}]"),
                    format!(
                        "{} weight vectors and {} biases, expected K = {k} of each",
                        weights[i].len(),
                        bias[i].len()
                    ),
                ));
            }
            let succ: Vec<usize> = (0..k).filter(|&j| row[j] > 0.0).collect();
            for j in 0..k {
                let w = &weights[i][j];
                if w.len() != m {
                    return Err(bad(
                        format!("transition_input.weights[{i}][{j}]"),
                        format!("{} values, expected {m} (one per input read)", w.len()),
                    ));
                }
                let c = bias[i][j];
                if let Some(x) = w.iter().chain([&c]).find(|x| !x.is_finite()) {
                    return Err(bad(
                        format!("transition_input.weights[{i}][{j}]"),
                        format!("{x} is not finite"),
                    ));
                }
                if !succ.contains(&j) && (c != 0.0 || w.iter().any(|&x| x != 0.0)) {
                    return Err(bad(
                        format!("transition_input.weights[{i}][{j}]"),
                        format!(
                            "the transition {i} -> {j} is not in the topology \
                             (a_{{{i},{j}}} = 0): its weights and bias must be 0"
                        ),
                    ));
                }
            }
            w_out.push(succ.iter().map(|&j| weights[i][j].clone()).collect());
            c_out.push(succ.iter().map(|&j| bias[i][j]).collect());
            successors.push(succ);
        }
        Ok(InputTransitions {
            inputs,
            successors,
            weights: w_out,
            bias: c_out,
        })
    }

    /// The constant matrix `transition` as softmax transitions reading
    /// `inputs` with every weight 0 and `c_{i,j} = ln a_{i,j}`: the same
    /// `a_{i,j}(u)` for every input, up to rounding.
    ///
    /// # Errors
    /// As [`InputTransitions::new`].
    pub fn constant(transition: &[Vec<f64>], inputs: Vec<usize>) -> Result<Self, HsmmError> {
        let k = transition.len();
        let m = inputs.len();
        let weights = vec![vec![vec![0.0; m]; k]; k];
        let bias = transition
            .iter()
            .map(|row| {
                row.iter()
                    .map(|&a| if a > 0.0 { a.ln() } else { 0.0 })
                    .collect()
            })
            .collect();
        Self::new(transition, inputs, weights, bias)
    }

    /// Number of states K.
    pub fn num_states(&self) -> usize {
        self.successors.len()
    }

    /// The entries of the model's input the transitions read.
    pub fn inputs(&self) -> &[usize] {
        &self.inputs
    }

    /// The length an input row must have: one past the largest entry read.
    pub fn input_len(&self) -> usize {
        self.inputs.iter().map(|&i| i + 1).max().unwrap_or(0)
    }

    /// The successors of state `i` (increasing; none for a final state).
    pub fn successors(&self, i: usize) -> &[usize] {
        &self.successors[i]
    }

    /// `w_{i,j}` (0 outside the topology), one value per input read.
    pub fn weight(&self, i: usize, j: usize) -> Vec<f64> {
        match self.successors[i].iter().position(|&s| s == j) {
            Some(n) => self.weights[i][n].clone(),
            None => vec![0.0; self.inputs.len()],
        }
    }

    /// `c_{i,j}` (0 outside the topology).
    pub fn bias(&self, i: usize, j: usize) -> f64 {
        self.successors[i]
            .iter()
            .position(|&s| s == j)
            .map_or(0.0, |n| self.bias[i][n])
    }

    /// `a_{i,j}(u)` into `out` (K x K, row `i` = from state `i`, row-major),
    /// for an input row `u` of at least [`Self::input_len`] finite values
    /// (the caller checks them). The softmax of each row is taken relative
    /// to its largest score, so that no input overflows it.
    pub fn fill(&self, u: &[f64], out: &mut [f64]) {
        let k = self.num_states();
        out.fill(0.0);
        for (i, succ) in self.successors.iter().enumerate() {
            let row = &mut out[i * k..(i + 1) * k];
            // The scores first, in place, then their softmax.
            let mut top = f64::NEG_INFINITY;
            for (n, &j) in succ.iter().enumerate() {
                row[j] = self.bias[i][n]
                    + self.weights[i][n]
                        .iter()
                        .zip(&self.inputs)
                        .map(|(w, &x)| w * u[x])
                        .sum::<f64>();
                top = top.max(row[j]);
            }
            let mut total = 0.0;
            for &j in succ {
                row[j] = (row[j] - top).exp();
                total += row[j];
            }
            for &j in succ {
                row[j] /= total;
            }
        }
    }
}

/// The standardisation of the inputs the transitions read, fixed for one
/// fit (the mean and standard deviation of each over every step of the
/// demonstrations; a constant input has standard deviation 1).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct InputScale {
    pub(crate) mean: Vec<f64>,
    pub(crate) sd: Vec<f64>,
}

impl InputScale {
    /// The scale of the entries `inputs` over the rows `rows`.
    pub(crate) fn of<'a>(rows: impl Iterator<Item = &'a [f64]> + Clone, inputs: &[usize]) -> Self {
        let n = rows.clone().count().max(1) as f64;
        let mean: Vec<f64> = inputs
            .iter()
            .map(|&x| rows.clone().map(|r| r[x]).sum::<f64>() / n)
            .collect();
        let sd = inputs
            .iter()
            .zip(&mean)
            .map(|(&x, m)| {
                let v = rows.clone().map(|r| (r[x] - m).powi(2)).sum::<f64>() / n;
                if v > 0.0 && v.is_finite() {
                    v.sqrt()
                } else {
                    1.0
                }
            })
            .collect();
        InputScale { mean, sd }
    }
}

/// One expected departure from a state: the inputs read at its step and
/// the expected number of moves to each successor (in the order of
/// [`InputTransitions::successors`]).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Departure {
    pub(crate) x: Vec<f64>,
    pub(crate) counts: Vec<f64>,
}

impl InputTransitions {
    /// The parameters of state `i` on standardised inputs: per successor
    /// `[w~ (m values), c~]`.
    fn standardised(&self, i: usize, scale: &InputScale) -> Vec<f64> {
        let mut theta = Vec::new();
        for (w, &c) in self.weights[i].iter().zip(&self.bias[i]) {
            theta.extend(w.iter().zip(&scale.sd).map(|(w, sd)| w * sd));
            theta.push(c + w.iter().zip(&scale.mean).map(|(w, m)| w * m).sum::<f64>());
        }
        theta
    }

    /// Sets the parameters of state `i` from standardised ones.
    fn set_standardised(&mut self, i: usize, theta: &[f64], scale: &InputScale) {
        let m = self.inputs.len();
        for (n, block) in theta.chunks_exact(m + 1).enumerate() {
            let w: Vec<f64> = block[..m]
                .iter()
                .zip(&scale.sd)
                .map(|(w, sd)| w / sd)
                .collect();
            let c = block[m] - w.iter().zip(&scale.mean).map(|(w, mu)| w * mu).sum::<f64>();
            self.weights[i][n] = w;
            self.bias[i][n] = c;
        }
    }

    /// `ln` of the prior density of the learning ([`TRANSITION_RIDGE`]), up
    /// to a constant.
    pub(crate) fn log_prior(&self, scale: &InputScale) -> f64 {
        (0..self.num_states())
            .map(|i| {
                let theta = self.standardised(i, scale);
                -0.5 * TRANSITION_RIDGE * theta.iter().map(|x| x * x).sum::<f64>()
            })
            .sum()
    }

    /// The M-step: each state's parameters raised by Newton's method on
    /// its expected departures `departures[i]` (weighted multinomial
    /// logistic regression under the prior), from the current ones, so
    /// that `sum counts ln a + log_prior` never decreases. States with one
    /// successor or none keep theirs (their `a` is 1 or 0 whatever the
    /// input).
    pub(crate) fn refit(&self, departures: &[Vec<Departure>], scale: &InputScale) -> Self {
        let mut out = self.clone();
        for (i, deps) in departures.iter().enumerate() {
            if self.successors[i].len() < 2 {
                continue;
            }
            let theta = newton(&self.standardised(i, scale), deps, scale, self.inputs.len());
            out.set_standardised(i, &theta, scale);
        }
        out
    }
}

/// The objective of one state on standardised parameters `theta`: `sum_n
/// sum_s y_ns ln pi_s(x_n) - RIDGE/2 |theta|^2`, with its gradient and the
/// negated Hessian when asked.
fn objective(
    theta: &[f64],
    deps: &[Departure],
    scale: &InputScale,
    m: usize,
    derivatives: bool,
) -> (f64, DVector<f64>, DMatrix<f64>) {
    let p = theta.len();
    let s_count = p / (m + 1);
    let mut value = -0.5 * TRANSITION_RIDGE * theta.iter().map(|x| x * x).sum::<f64>();
    let mut grad = DVector::from_iterator(p, theta.iter().map(|x| -TRANSITION_RIDGE * x));
    let mut neg_h = DMatrix::<f64>::identity(p, p) * TRANSITION_RIDGE;
    let mut z = vec![1.0; m + 1];
    let mut pi = vec![0.0; s_count];
    for dep in deps {
        for (k, zk) in z.iter_mut().take(m).enumerate() {
            *zk = (dep.x[k] - scale.mean[k]) / scale.sd[k];
        }
        for (s, ps) in pi.iter_mut().enumerate() {
            *ps = theta[s * (m + 1)..(s + 1) * (m + 1)]
                .iter()
                .zip(&z)
                .map(|(a, b)| a * b)
                .sum();
        }
        let top = pi.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let lse = top + pi.iter().map(|x| (x - top).exp()).sum::<f64>().ln();
        let r: f64 = dep.counts.iter().sum();
        for (s, ps) in pi.iter_mut().enumerate() {
            value += dep.counts[s] * (*ps - lse);
            *ps = (*ps - lse).exp();
        }
        if !derivatives {
            continue;
        }
        for s in 0..s_count {
            let resid = dep.counts[s] - r * pi[s];
            for a in 0..=m {
                grad[s * (m + 1) + a] += resid * z[a];
            }
            for t in 0..s_count {
                let c = r * pi[s] * (f64::from(u8::from(s == t)) - pi[t]);
                if c == 0.0 {
                    continue;
                }
                for a in 0..=m {
                    for b in 0..=m {
                        neg_h[(s * (m + 1) + a, t * (m + 1) + b)] += c * z[a] * z[b];
                    }
                }
            }
        }
    }
    (value, grad, neg_h)
}

/// Newton's method from `theta`, each step halved until it raises the
/// objective (at most [`NEWTON_STEPS`] steps): never below the start.
fn newton(theta: &[f64], deps: &[Departure], scale: &InputScale, m: usize) -> Vec<f64> {
    let mut theta = theta.to_vec();
    for _ in 0..NEWTON_STEPS {
        let (value, grad, neg_h) = objective(&theta, deps, scale, m, true);
        let Some(chol) = neg_h.cholesky() else {
            break;
        };
        let step = chol.solve(&grad);
        let mut t = 1.0;
        let mut moved = false;
        for _ in 0..30 {
            let trial: Vec<f64> = theta
                .iter()
                .zip(step.iter())
                .map(|(a, d)| a + t * d)
                .collect();
            let (v, _, _) = objective(&trial, deps, scale, m, false);
            if v > value {
                let gain = v - value;
                theta = trial;
                moved = gain > 1e-12 * value.abs().max(1.0);
                break;
            }
            t *= 0.5;
        }
        if !moved {
            break;
        }
    }
    theta
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn chain3() -> Vec<Vec<f64>> {
        vec![
            vec![0.0, 0.7, 0.3],
            vec![0.0, 0.0, 1.0],
            vec![0.0, 0.0, 0.0],
        ]
    }

    #[test]
    fn zero_weights_give_the_constant_matrix() {
        let a = chain3();
        let t = InputTransitions::constant(&a, vec![0]).unwrap();
        let mut out = vec![0.0; 9];
        for u in [-5.0, 0.0, 3.0] {
            t.fill(&[u], &mut out);
            for i in 0..3 {
                for j in 0..3 {
                    assert!((out[i * 3 + j] - a[i][j]).abs() < 1e-15, "{out:?}");
                }
            }
        }
        assert_eq!(t.successors(0), &[1, 2]);
        assert!(t.successors(2).is_empty());
    }

    #[test]
    fn the_input_chooses_the_branch() {
        let a = chain3();
        let mut w = vec![vec![vec![0.0]; 3]; 3];
        w[0][1] = vec![4.0];
        w[0][2] = vec![-4.0];
        let c = vec![vec![0.0; 3]; 3];
        let t = InputTransitions::new(&a, vec![1], w, c).unwrap();
        let mut out = vec![0.0; 9];
        t.fill(&[9.0, 1.0], &mut out);
        assert!(out[1] > 0.999 && out[2] < 0.001, "{out:?}");
        t.fill(&[9.0, -1.0], &mut out);
        assert!(out[2] > 0.999, "{out:?}");
        assert_eq!(out[5], 1.0);
        assert_eq!(t.input_len(), 2);
        // No overflow for a huge input.
        t.fill(&[0.0, 1e300], &mut out);
        assert!(out.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn bad_parameters_are_refused_by_name() {
        let a = chain3();
        let zeros = || vec![vec![vec![0.0]; 3]; 3];
        let mut w = zeros();
        w[1][0] = vec![1.0];
        let e = InputTransitions::new(&a, vec![0], w, vec![vec![0.0; 3]; 3]).unwrap_err();
        assert!(e.to_string().contains("weights[1][0]"), "{e}");
        let mut w = zeros();
        w[0][1] = vec![f64::NAN];
        assert!(InputTransitions::new(&a, vec![0], w, vec![vec![0.0; 3]; 3]).is_err());
        let e = InputTransitions::new(&a, vec![0, 0], zeros(), vec![vec![0.0; 3]; 3]).unwrap_err();
        assert!(e.to_string().contains("listed twice"), "{e}");
        let e = InputTransitions::new(&a, vec![0], zeros(), vec![vec![0.0; 3]; 2]).unwrap_err();
        assert!(e.to_string().contains("bias"), "{e}");
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        #[test]
        fn rows_are_distributions_over_the_successors(
            w in proptest::collection::vec(-20.0f64..20.0, 6),
            c in proptest::collection::vec(-5.0f64..5.0, 3),
            u in proptest::collection::vec(-10.0f64..10.0, 2),
        ) {
            let a = chain3();
            let mut ws = vec![vec![vec![0.0; 2]; 3]; 3];
            let mut cs = vec![vec![0.0; 3]; 3];
            ws[0][1] = w[0..2].to_vec();
            ws[0][2] = w[2..4].to_vec();
            ws[1][2] = w[4..6].to_vec();
            cs[0][1] = c[0];
            cs[0][2] = c[1];
            cs[1][2] = c[2];
            let t = InputTransitions::new(&a, vec![0, 1], ws, cs).unwrap();
            let mut out = vec![0.0; 9];
            t.fill(&u, &mut out);
            for i in 0..2 {
                let s: f64 = out[i * 3..i * 3 + 3].iter().sum();
                prop_assert!((s - 1.0).abs() < 1e-12);
            }
            prop_assert!(out[6..].iter().all(|&x| x == 0.0));
            prop_assert!(out[0] == 0.0 && out[3] == 0.0 && out[4] == 0.0);
        }
    }
}
