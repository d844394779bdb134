//! The semi-Markov model: priors, transitions, one emission and one duration
//! model per state, generic over both (HSMM with lognormal durations, ADHSMM
//! with input-conditioned ones, HMM with geometric ones: one code path).
use crate::{Emission, HsmmError, InputTransitions};
use duration::{DurationKind, DurationModel};
use gauss::{Gaussian, NbDeriv, SimplexError};

/// An HSMM (Rozo et al. 2016, section 3.1): `Pi_i`, `a_{j,i}`, emissions
/// `N_{s,i}` and duration models `P_i(log d | u)`.
///
/// The transition matrix is used as given (conventions section 3: the
/// self-transitions of an HSMM are 0; a non-zero `a_{i,i}` is kept in
/// eq. 3 as written). A row of zeros marks a final state.
///
/// With [`Hsmm::with_input_transitions`] the transitions depend on the
/// input ([`InputTransitions`]); the matrix then gives their topology (its
/// non-zero entries).
#[derive(Debug, Clone, PartialEq)]
pub struct Hsmm<E, D> {
    prior: Vec<f64>,
    transition: Vec<Vec<f64>>,
    emissions: Vec<E>,
    durations: Vec<D>,
    input_transitions: Option<InputTransitions>,
}

/// The model of the file format: Gaussian emissions, lognormal or GMM durations.
pub type Adhsmm = Hsmm<Gaussian, DurationKind>;

/// The checks an HMM and an HSMM share: K > 0 states, a prior and
/// transition rows that are distributions (a transition row may be all 0),
/// K emissions of one dimension.
///
/// # Errors
/// [`HsmmError::InvalidModel`] naming the field.
pub(crate) fn check_chain<E: Emission>(
    prior: &[f64],
    transition: &[Vec<f64>],
    emissions: &[E],
) -> Result<(), HsmmError> {
    let k = prior.len();
    let bad = |field: String, reason: String| HsmmError::InvalidModel { field, reason };
    if k == 0 {
        return Err(bad("prior".into(), "no state".into()));
    }
    check_simplex("prior".into(), prior, false)?;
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
    let e = emissions[0].emission_dim();
    if let Some(i) = emissions.iter().position(|x| x.emission_dim() != e) {
        return Err(bad(
            format!("emissions[{i}].mean"),
            format!(
                "{} values, expected E = {e} as in emissions[0]",
                emissions[i].emission_dim()
            ),
        ));
    }
    Ok(())
}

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
        check_chain(&prior, &transition, &emissions)?;
        let k = prior.len();
        let bad = |field: String, reason: String| HsmmError::InvalidModel { field, reason };
        if durations.len() != k {
            return Err(bad(
                "durations".into(),
                format!("{} entries, expected K = {k}", durations.len()),
            ));
        }
        // The first duration that reads an input fixes the input dimension.
        if let Some(j) = durations.iter().position(|d| d.input_dim() != 0) {
            let m = durations[j].input_dim();
            if let Some(i) = durations
                .iter()
                .position(|d| d.input_dim() != 0 && d.input_dim() != m)
            {
                return Err(bad(
                    format!("durations[{i}].input_dim"),
                    format!(
                        "{} but durations[{j}].input_dim is {m}",
                        durations[i].input_dim()
                    ),
                ));
            }
        }
        Ok(Hsmm {
            prior,
            transition,
            emissions,
            durations,
            input_transitions: None,
        })
    }

    /// This model with transitions that depend on the input (beyond the
    /// paper, its section 5): `a_{i,j}(u_t)` of `transitions` replaces
    /// `a_{i,j}` wherever a step leaves a state.
    ///
    /// # Errors
    /// [`HsmmError::InvalidModel`] (field `transition_input`) when their
    /// topology is not that of [`Hsmm::transition`].
    pub fn with_input_transitions(
        mut self,
        transitions: InputTransitions,
    ) -> Result<Self, HsmmError> {
        let k = self.num_states();
        let same = transitions.num_states() == k
            && (0..k).all(|i| {
                let support: Vec<usize> = (0..k).filter(|&j| self.transition[i][j] > 0.0).collect();
                transitions.successors(i) == support.as_slice()
            });
        if !same {
            return Err(HsmmError::InvalidModel {
                field: "transition_input".into(),
                reason: "its successors are not the non-zero entries of the transition matrix"
                    .into(),
            });
        }
        self.input_transitions = Some(transitions);
        Ok(self)
    }

    /// This model with the input transitions of `other` (none if it has
    /// none), for a model rebuilt from another's parts.
    pub(crate) fn keeping_input_transitions_of<F, G>(
        self,
        other: &Hsmm<F, G>,
    ) -> Result<Self, HsmmError> {
        match &other.input_transitions {
            Some(t) => self.with_input_transitions(t.clone()),
            None => Ok(self),
        }
    }

    /// The input-dependent transitions, if the model has them.
    pub fn input_transitions(&self) -> Option<&InputTransitions> {
        self.input_transitions.as_ref()
    }

    /// Number of states K.
    pub fn num_states(&self) -> usize {
        self.prior.len()
    }

    /// Initial state distribution `Pi`.
    pub fn prior(&self) -> &[f64] {
        &self.prior
    }

    /// `a_{i,j}`: row `i` = from state `i` (the topology, for a model with
    /// [`Hsmm::input_transitions`]).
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
        self.emissions[0].emission_dim()
    }

    /// Number of input values the model reads (0: none): the durations'
    /// (the first values of a row), and the input transitions' entries.
    pub fn input_dim(&self) -> usize {
        self.duration_input_dim().max(
            self.input_transitions
                .as_ref()
                .map_or(0, InputTransitions::input_len),
        )
    }

    /// Number of input values the durations read (the first of a row).
    pub fn duration_input_dim(&self) -> usize {
        self.durations
            .iter()
            .map(|d| d.input_dim())
            .max()
            .unwrap_or(0)
    }

    /// The same model with other emissions, one per state (the durations
    /// and transitions, input-dependent ones included, unchanged).
    ///
    /// # Errors
    /// As [`Hsmm::new`] for the emissions.
    pub fn with_emissions<F: Emission>(&self, emissions: Vec<F>) -> Result<Hsmm<F, D>, HsmmError>
    where
        D: Clone,
    {
        let hsmm = Hsmm::new(
            self.prior.clone(),
            self.transition.clone(),
            emissions,
            self.durations.clone(),
        )?;
        match &self.input_transitions {
            Some(t) => hsmm.with_input_transitions(t.clone()),
            None => Ok(hsmm),
        }
    }

    /// Whether state `i` is final (its transition row is all 0).
    pub fn is_final(&self, i: usize) -> bool {
        self.transition
            .get(i)
            .is_some_and(|r| r.iter().all(|&a| a == 0.0))
    }
}

/// A model with the sampling of its observations: `nb_deriv` blocks
/// `[x, dx, ddx]` a step `dt` seconds apart (conventions section 1). What
/// [`crate::fit`] returns and the model file stores.
#[derive(Debug, Clone, PartialEq)]
pub struct Model<E, D> {
    hsmm: Hsmm<E, D>,
    nb_deriv: NbDeriv,
    dt: f64,
}

impl<E: Emission, D: DurationModel> Model<E, D> {
    /// # Errors
    /// [`HsmmError::InvalidModel`]: `dt` not finite positive, or so small
    /// that `1/dt^2` overflows (field `dt`; retrieval's derivatives, eq.
    /// 10-11, divide by it), `E` not a multiple of `nb_deriv` (field
    /// `emissions[0].mean`).
    pub fn new(hsmm: Hsmm<E, D>, nb_deriv: NbDeriv, dt: f64) -> Result<Self, HsmmError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(HsmmError::InvalidModel {
                field: "dt".into(),
                reason: format!("{dt} is not a finite positive number"),
            });
        }
        if !(1.0 / (dt * dt)).is_finite() {
            return Err(HsmmError::InvalidModel {
                field: "dt".into(),
                reason: format!(
                    "{dt:e} is too small: 1/dt^2 overflows (the derivatives of eq. 10-11)"
                ),
            });
        }
        let e = hsmm.emission_dim();
        if e % nb_deriv.get() != 0 {
            return Err(HsmmError::InvalidModel {
                field: "emissions[0].mean".into(),
                reason: format!("E = {e} values is not a multiple of nb_deriv = {nb_deriv}"),
            });
        }
        Ok(Model { hsmm, nb_deriv, dt })
    }

    /// The HSMM.
    pub fn hsmm(&self) -> &Hsmm<E, D> {
        &self.hsmm
    }

    /// The HSMM, `nb_deriv` and `dt`.
    pub fn into_parts(self) -> (Hsmm<E, D>, NbDeriv, f64) {
        (self.hsmm, self.nb_deriv, self.dt)
    }

    /// Derivative blocks per observation.
    pub fn nb_deriv(&self) -> NbDeriv {
        self.nb_deriv
    }

    /// Time step in seconds.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Position dimension `D = E / nb_deriv`.
    pub fn position_dim(&self) -> usize {
        self.hsmm.emission_dim() / self.nb_deriv.get()
    }
}

impl<E, D> std::ops::Deref for Model<E, D> {
    type Target = Hsmm<E, D>;
    fn deref(&self) -> &Hsmm<E, D> {
        &self.hsmm
    }
}

fn check_simplex(field: String, p: &[f64], may_be_zero: bool) -> Result<(), HsmmError> {
    gauss::check_simplex(p, may_be_zero).map_err(|e| HsmmError::InvalidModel {
        field: match e {
            SimplexError::Entry { index, .. } => format!("{field}[{index}]"),
            SimplexError::Sum { .. } => field,
        },
        reason: e.to_string(),
    })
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
        let ln = || DurationKind::from(Lognormal::new(1.0, 0.1).unwrap());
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
        let timed = Model::new(m.clone(), NbDeriv::ONE, 0.1).unwrap();
        assert_eq!((timed.hsmm(), timed.position_dim()), (&m, 1));
        let e = Model::new(m.clone(), NbDeriv::TWO, 0.1).unwrap_err();
        assert_eq!(
            e.to_string(),
            "emissions[0].mean: E = 1 values is not a multiple of nb_deriv = 2"
        );
        assert!(Model::new(m, NbDeriv::ONE, -1.0).is_err());
    }
}
