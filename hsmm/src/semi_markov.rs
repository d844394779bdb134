//! The semi-Markov model: priors, transitions, one emission and one duration
//! model per state, generic over both (HSMM with lognormal durations, ADHSMM
//! with input-conditioned ones, HMM with geometric ones: one code path).
use crate::{Emission, HsmmError};
use duration::{Duration, DurationModel};
use gauss::Gaussian;
use model_file::{Model, ModelParts, SUM_TOLERANCE};
use serde_json::{Map, Value};

/// An HSMM (Rozo et al. 2016, section 3.1): `Pi_i`, `a_{j,i}`, emissions
/// `N_{s,i}` and duration models `P_i(log d | u)`.
///
/// The transition matrix is used as given (SPEC section 3: the
/// self-transitions of an HSMM are 0; a non-zero `a_{i,i}` is kept in
/// eq. 3 as written). A row of zeros marks a final state.
#[derive(Debug, Clone, PartialEq)]
pub struct Hsmm<E, D> {
    prior: Vec<f64>,
    transition: Vec<Vec<f64>>,
    emissions: Vec<E>,
    durations: Vec<D>,
}

/// The model of the file format: Gaussian emissions, lognormal or GMM durations.
pub type Adhsmm = Hsmm<Gaussian, Duration>;

impl<E: Emission, D: DurationModel> Hsmm<E, D> {
    /// Checks and assembles a model.
    ///
    /// # Errors
    /// [`HsmmError::InvalidModel`] naming the field: sizes not agreeing with
    /// K, a prior or transition row that is negative, not finite or does not
    /// sum to 1 (a transition row may be all 0), emissions of different
    /// dimensions, duration models of different input dimensions.
    pub fn new(
        prior: Vec<f64>,
        transition: Vec<Vec<f64>>,
        emissions: Vec<E>,
        durations: Vec<D>,
    ) -> Result<Self, HsmmError> {
        let k = prior.len();
        let bad = |field: String, reason: String| HsmmError::InvalidModel { field, reason };
        if k == 0 {
            return Err(bad("prior".into(), "no state".into()));
        }
        check_simplex("prior".into(), &prior, false)?;
        if transition.len() != k {
            return Err(bad(
                "transition".into(),
                format!("{} rows, expected K = {k}", transition.len()),
            ));
        }
        for (i, row) in transition.iter().enumerate() {
            if row.len() != k {
                return Err(bad(
                    format!("transition[{i}]"),
                    format!("{} values, expected K = {k}", row.len()),
                ));
            }
            check_simplex(format!("transition[{i}]"), row, true)?;
        }
        if emissions.len() != k {
            return Err(bad(
                "emissions".into(),
                format!("{} entries, expected K = {k}", emissions.len()),
            ));
        }
        if let Some(i) = emissions.iter().position(|e| e.dim() != emissions[0].dim()) {
            return Err(bad(
                format!("emissions[{i}]"),
                format!(
                    "dimension {}, but emissions[0] has {}",
                    emissions[i].dim(),
                    emissions[0].dim()
                ),
            ));
        }
        if durations.len() != k {
            return Err(bad(
                "durations".into(),
                format!("{} entries, expected K = {k}", durations.len()),
            ));
        }
        let m = durations.iter().map(|d| d.input_dim()).max().unwrap_or(0);
        if let Some(i) = durations
            .iter()
            .position(|d| d.input_dim() != 0 && d.input_dim() != m)
        {
            return Err(bad(
                format!("durations[{i}]"),
                format!(
                    "input dimension {}, another state has {m}",
                    durations[i].input_dim()
                ),
            ));
        }
        Ok(Hsmm {
            prior,
            transition,
            emissions,
            durations,
        })
    }

    /// Number of states K.
    pub fn num_states(&self) -> usize {
        self.prior.len()
    }

    /// Initial state distribution `Pi`.
    pub fn prior(&self) -> &[f64] {
        &self.prior
    }

    /// `a_{i,j}`: row `i` = from state `i`.
    pub fn transition(&self) -> &[Vec<f64>] {
        &self.transition
    }

    /// Emissions, one per state.
    pub fn emissions(&self) -> &[E] {
        &self.emissions
    }

    /// Duration models, one per state.
    pub fn durations(&self) -> &[D] {
        &self.durations
    }

    /// Observation dimension E.
    pub fn emission_dim(&self) -> usize {
        self.emissions[0].dim()
    }

    /// Number of input values the durations read (0: none reads an input).
    pub fn input_dim(&self) -> usize {
        self.durations
            .iter()
            .map(|d| d.input_dim())
            .max()
            .unwrap_or(0)
    }

    /// Whether state `i` is final (its transition row is all 0).
    pub fn is_final(&self, i: usize) -> bool {
        self.transition
            .get(i)
            .is_some_and(|r| r.iter().all(|&a| a == 0.0))
    }
}

impl Adhsmm {
    /// The model of a validated model file.
    pub fn from_model(model: &Model) -> Self {
        Hsmm {
            prior: model.prior().to_vec(),
            transition: model.transition().to_vec(),
            emissions: model.emissions().to_vec(),
            durations: model.durations().to_vec(),
        }
    }

    /// The model file of this model, with `nb_deriv`, `dt` and extra
    /// top-level fields (training metadata).
    ///
    /// # Errors
    /// [`HsmmError::Model`] when [`Model::new`] refuses the parts.
    pub fn to_model(
        &self,
        nb_deriv: usize,
        dt: f64,
        metadata: Map<String, Value>,
    ) -> Result<Model, HsmmError> {
        Ok(Model::new(ModelParts {
            nb_deriv,
            dt,
            prior: self.prior.clone(),
            transition: self.transition.clone(),
            emissions: self.emissions.clone(),
            durations: self.durations.clone(),
            metadata,
        })?)
    }
}

fn check_simplex(field: String, p: &[f64], may_be_zero: bool) -> Result<(), HsmmError> {
    if let Some(j) = p.iter().position(|&x| !(x.is_finite() && x >= 0.0)) {
        return Err(HsmmError::InvalidModel {
            field: format!("{field}[{j}]"),
            reason: format!("{} is not a finite non-negative number", p[j]),
        });
    }
    let sum: f64 = p.iter().sum();
    if (sum - 1.0).abs() > SUM_TOLERANCE && !(may_be_zero && sum == 0.0) {
        return Err(HsmmError::InvalidModel {
            field,
            reason: format!("sums to {sum}, expected 1"),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use duration::Lognormal;

    fn g(m: f64) -> Gaussian {
        Gaussian::from_slices(&[m], &[1.0]).unwrap()
    }

    #[test]
    fn validation_names_the_field() {
        let ln = || Duration::from(Lognormal::new(1.0, 0.1).unwrap());
        let err = |p: Vec<f64>, a: Vec<Vec<f64>>| {
            Adhsmm::new(p, a, vec![g(0.0), g(1.0)], vec![ln(), ln()])
                .unwrap_err()
                .to_string()
        };
        assert!(err(vec![0.5, 0.6], vec![vec![0.0, 1.0], vec![0.0; 2]]).starts_with("prior:"));
        assert!(
            err(vec![1.0, 0.0], vec![vec![0.0, 0.9], vec![0.0; 2]]).starts_with("transition[0]:")
        );
        assert!(
            err(vec![1.0, f64::NAN], vec![vec![0.0, 1.0], vec![0.0; 2]]).starts_with("prior[1]:")
        );
        let m = Adhsmm::new(
            vec![1.0, 0.0],
            vec![vec![0.0, 1.0], vec![0.0; 2]],
            vec![g(0.0), g(1.0)],
            vec![ln(), ln()],
        )
        .unwrap();
        assert!(m.is_final(1) && !m.is_final(0) && !m.is_final(7));
        let file = m.to_model(1, 0.1, Map::new()).unwrap();
        assert_eq!(Adhsmm::from_model(&file), m);
    }
}
