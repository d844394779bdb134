//! What each state's duration saw in training: the [`LearnedRange`] of the
//! visits of the final segmentations, recorded on the fitted durations so
//! that conditioning on an input far outside it is bounded (eq. 5-9).
use crate::learn::visits;
use crate::{Emission, Fitted, Hsmm, HsmmError, Model, Recording};
use duration::{DurationKind, LearnedRange};

/// `fitted` with each duration's [`LearnedRange`]: per state, the range of
/// `[u at the visit's last step, ln(visit length)]` over the visits of
/// `fitted.segmentations` of `recordings` (the recordings `fitted` was
/// trained on). Nothing else changes.
///
/// # Errors
/// [`HsmmError::Data`] when the segmentations do not match the recordings
/// or leave a state unvisited.
pub fn with_learned_ranges<E: Emission + Clone>(
    fitted: Fitted<E, DurationKind>,
    recordings: &[Recording],
) -> Result<Fitted<E, DurationKind>, HsmmError> {
    let Fitted {
        model,
        report,
        segmentations,
        history,
        stopped_on_decrease,
    } = fitted;
    if segmentations.len() != recordings.len()
        || segmentations
            .iter()
            .zip(recordings)
            .any(|(s, r)| s.len() > r.len())
    {
        return Err(HsmmError::Data(
            "the segmentations are not those of these recordings".into(),
        ));
    }
    // The durations read the first values of a row (the transitions may
    // read more).
    let m = model.duration_input_dim();
    let (hsmm, nb_deriv, dt) = model.into_parts();
    // Every step of every visit: its input, then ln(visit length).
    let mut samples: Vec<Vec<Vec<f64>>> = vec![Vec::new(); hsmm.num_states()];
    for (path, recording) in segmentations.iter().zip(recordings) {
        for v in visits(path) {
            let log_d = (v.len as f64).ln();
            for u in &recording.inputs[v.start..v.start + v.len] {
                let mut sample = u[..m].to_vec();
                sample.push(log_d);
                samples[v.state].push(sample);
            }
        }
    }
    let durations = hsmm
        .durations()
        .iter()
        .zip(&samples)
        .map(|(d, visits)| {
            let range = LearnedRange::of_visits(visits, m);
            let with = match (d.clone(), range) {
                (DurationKind::Gmm(g), Some(r)) => g.with_learned_range(r).map(DurationKind::from),
                (DurationKind::Lognormal(l), Some(r)) => {
                    let r = LearnedRange::new(r.log_d(), Vec::new())?;
                    l.with_learned_range(r).map(DurationKind::from)
                }
                (d, None) => Ok(d),
            };
            with.map_err(|e| HsmmError::Data(format!("learned range: {e}")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let hsmm = Hsmm::new(
        hsmm.prior().to_vec(),
        hsmm.transition().to_vec(),
        hsmm.emissions().to_vec(),
        durations,
    )?
    .keeping_input_transitions_of(&hsmm)?;
    Ok(Fitted {
        model: Model::new(hsmm, nb_deriv, dt)?,
        report,
        segmentations,
        history,
        stopped_on_decrease,
    })
}
