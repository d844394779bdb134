//! Retrieval anchored at its ends (ours: neither the paper nor the
//! conventions have it). A Gaussian belief `N(m, S)` about the first or the
//! last position, such as where the demonstrations start and end, joins the
//! least squares of eq. (19) as one more term `(x_t - m)' S^-1 (x_t - m)`:
//! the step's state Gaussian times the belief. Eq. (19) alone starts a
//! reproduction near the first state's mean, the average of the first
//! segments, not at their start. Without anchors nothing changes.

use super::Retriever;
use crate::{Trajectory, TrajectoryError};
use gauss::dense::{cholesky_in_place, solve_lower_in_place, spd_inverse_in_place};

/// The covariance of a pin over its state's position covariance, as
/// `adhsmm reproduce --start --end` and the online controller's ends use
/// it: a pinned trajectory passes within about a thousandth of the state's
/// spread of the position.
pub const PIN: f64 = 1e-6;

/// A Gaussian belief `N(mean, cov)` about one step's position (`D` values).
#[derive(Debug, Clone, PartialEq)]
pub struct PositionPrior {
    mean: Vec<f64>,
    /// `cov^-1`, `D x D` row-major.
    precision: Vec<f64>,
}

impl PositionPrior {
    /// The belief `N(mean, cov)`: `D = mean.len()` values and `D x D`
    /// row-major (its lower triangle read).
    ///
    /// # Errors
    /// [`TrajectoryError::Length`] for no value or a `cov` of other than
    /// `D x D` values; [`TrajectoryError::Anchor`] for a value that is not
    /// finite or a `cov` that is not positive definite, or whose inverse
    /// overflows.
    pub fn new(mean: &[f64], cov: &[f64]) -> Result<Self, TrajectoryError> {
        let d = mean.len();
        if d == 0 {
            return Err(TrajectoryError::Length {
                what: "anchor mean",
                expected: 1,
                found: 0,
            });
        }
        if cov.len() != d * d {
            return Err(TrajectoryError::Length {
                what: "anchor covariance",
                expected: d * d,
                found: cov.len(),
            });
        }
        let fail = |reason: &str| TrajectoryError::Anchor {
            what: "prior",
            reason: reason.into(),
        };
        if mean.iter().chain(cov).any(|v| !v.is_finite()) {
            return Err(fail("a value is not finite"));
        }
        let mut precision = cov.to_vec();
        let mut work = vec![0.0; d * d];
        spd_inverse_in_place(&mut precision, d, &mut work)
            .map_err(|_| fail("the covariance is not positive definite"))?;
        if precision.iter().any(|v| !v.is_finite()) {
            return Err(fail("the covariance's inverse overflows"));
        }
        Ok(PositionPrior {
            mean: mean.to_vec(),
            precision,
        })
    }

    /// The position `D`.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Its mean.
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    /// Its precision `cov^-1`, `D x D` row-major.
    pub fn precision(&self) -> &[f64] {
        &self.precision
    }
}

/// Beliefs about the first and the last position of a retrieval.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Anchors {
    /// About `x_0`.
    pub start: Option<PositionPrior>,
    /// About `x_{T-1}`.
    pub end: Option<PositionPrior>,
}

impl Anchors {
    /// Whether there is neither.
    pub fn is_empty(&self) -> bool {
        self.start.is_none() && self.end.is_none()
    }
}

impl Retriever {
    /// [`Retriever::retrieve`] with the anchors' terms added to eq. (19).
    /// The rows of an anchored step (`R`, `c`: `||R z - c||^2` its term,
    /// footnote 5) become `U`, `U^-T (R'c + P m)` for the Cholesky factor
    /// `U'U = R'R + P` (`P = S^-1` on the step's position): the same least
    /// squares with `(x_t - m)' P (x_t - m)` added. A trajectory of one
    /// step takes both anchors at it. Without anchors this is
    /// [`Retriever::retrieve`].
    ///
    /// # Errors
    /// As [`Retriever::retrieve`]; [`TrajectoryError::Length`] for an
    /// anchor of another `D`, [`TrajectoryError::Anchor`] when a step's
    /// rows with its anchor are not finite.
    pub fn retrieve_anchored(
        &self,
        states: &[usize],
        scale: f64,
        anchors: &Anchors,
    ) -> Result<Trajectory, TrajectoryError> {
        self.check_request(states, scale)?;
        let d = self.phi.position_dim();
        for (what, prior) in [
            ("anchor start", &anchors.start),
            ("anchor end", &anchors.end),
        ] {
            if let Some(p) = prior.as_ref().filter(|p| p.dim() != d) {
                return Err(TrajectoryError::Length {
                    what,
                    expected: d,
                    found: p.dim(),
                });
            }
        }
        if anchors.is_empty() {
            return self.retrieve(states, scale);
        }
        let last = states.len() - 1;
        let steps: Vec<(usize, Vec<&PositionPrior>)> = if last == 0 {
            vec![(0, anchors.start.iter().chain(&anchors.end).collect())]
        } else {
            [(0, &anchors.start), (last, &anchors.end)]
                .into_iter()
                .filter_map(|(t, p)| p.as_ref().map(|p| (t, vec![p])))
                .collect()
        };
        // Each anchored step gets a state of its own: its state's rows
        // with the anchors' terms.
        let mut extended = self.clone();
        let mut sequence = states.to_vec();
        for (t, priors) in steps {
            let what = if t == 0 { "start" } else { "end" };
            let rows = extended.anchored_state(states[t], &priors, what)?;
            sequence[t] = extended.push_state_rows(&rows);
        }
        extended.retrieve(&sequence, scale)
    }

    /// Appends a copy of every state pinned at `position`: state `first +
    /// i` (`first` returned, the number of states before) is state `i` with
    /// the term of an anchor at `position` whose covariance is `ratio` times
    /// the state's own position covariance, at whatever step it is used (an
    /// online planner puts it at the first or last step of a plan). The
    /// copies are of the states as they are now.
    ///
    /// # Errors
    /// [`TrajectoryError::Length`] for a position of another `D`;
    /// [`TrajectoryError::Anchor`] for a value or `ratio` that is not
    /// finite and positive, or rows that are not finite with the anchor.
    pub fn push_pinned_states(
        &mut self,
        position: &[f64],
        ratio: f64,
    ) -> Result<usize, TrajectoryError> {
        let (d, nb) = (self.phi.position_dim(), self.phi.nb_deriv());
        if position.len() != d {
            return Err(TrajectoryError::Length {
                what: "pinned position",
                expected: d,
                found: position.len(),
            });
        }
        let fail = |reason: &str| TrajectoryError::Anchor {
            what: "pin",
            reason: reason.into(),
        };
        if position.iter().any(|v| !v.is_finite()) {
            return Err(fail("a value of the position is not finite"));
        }
        if !(ratio > 0.0 && ratio.is_finite()) {
            return Err(fail("the covariance ratio is not finite and positive"));
        }
        // Every copy's rows first, so that a failure leaves the states as
        // they were.
        let first = self.num_states;
        let mut copies = Vec::with_capacity(first);
        for i in 0..first {
            // The one-block rows whiten the position alone: R'R is the
            // inverse of the state's position covariance.
            let r = &self.rows[i * nb];
            let precision: Vec<f64> = (0..d * d)
                .map(|k| {
                    (0..d)
                        .map(|l| r[l * d + k / d] * r[l * d + k % d])
                        .sum::<f64>()
                        / ratio
                })
                .collect();
            if precision.iter().any(|v| !v.is_finite()) {
                return Err(fail("the pin's precision overflows"));
            }
            let prior = PositionPrior {
                mean: position.to_vec(),
                precision,
            };
            copies.push(self.anchored_state(i, &[&prior], "pin")?);
        }
        for rows in &copies {
            self.push_state_rows(rows);
        }
        Ok(first)
    }

    /// The rows of state `base` with the terms of `priors` at its step, for
    /// every border case (`m = 1..=nb_deriv` blocks), for
    /// [`Retriever::push_state_rows`].
    fn anchored_state(
        &self,
        base: usize,
        priors: &[&PositionPrior],
        what: &'static str,
    ) -> Result<Vec<StepRows>, TrajectoryError> {
        let (d, nb) = (self.phi.position_dim(), self.phi.nb_deriv());
        (0..nb)
            .map(|m| {
                let at = base * nb + m;
                anchored_rows(&self.rows[at], &self.rhs[at], d, priors)
                    .map_err(|reason| TrajectoryError::Anchor { what, reason })
            })
            .collect()
    }

    /// Appends a state of the rows `rows` ([`Retriever::anchored_state`]):
    /// its index.
    fn push_state_rows(&mut self, rows: &[StepRows]) -> usize {
        let (d, nb) = (self.phi.position_dim(), self.phi.nb_deriv());
        let new = self.num_states;
        for (m, (a, b)) in (1..=nb).zip(rows) {
            self.rows.push(vec![0.0; a.len()]);
            self.rhs.push(vec![0.0; b.len()]);
            if let Some(axes) = &mut self.axes {
                for _ in 0..d {
                    axes.rows.push(vec![0.0; m * m]);
                    axes.rhs.push(vec![0.0; m]);
                }
            }
            self.store_rows(new * nb + m - 1, a, b);
        }
        self.num_states += 1;
        new
    }
}

/// One border case's whitened rows (`md x md`, row-major) and their
/// right-hand side (`md`).
type StepRows = (Vec<f64>, Vec<f64>);

/// `U` (upper triangular, `md x md` row-major) and `U^-T (R'c + sum P m)`
/// for `U'U = R'R + sum P`, the precisions `P` of `priors` on the first
/// `d` of the `md` unknowns (the step's position).
fn anchored_rows(
    r: &[f64],
    c: &[f64],
    d: usize,
    priors: &[&PositionPrior],
) -> Result<StepRows, String> {
    let md = c.len();
    let mut a = vec![0.0; md * md];
    let mut y = vec![0.0; md];
    for i in 0..md {
        for j in 0..=i {
            a[i * md + j] = (0..md).map(|k| r[k * md + i] * r[k * md + j]).sum();
        }
        y[i] = (0..md).map(|k| r[k * md + i] * c[k]).sum();
    }
    for p in priors {
        for i in 0..d {
            for j in 0..=i {
                a[i * md + j] += p.precision[i * d + j];
            }
            y[i] += (0..d)
                .map(|j| p.precision[i * d + j] * p.mean[j])
                .sum::<f64>();
        }
    }
    cholesky_in_place(&mut a, md)
        .map_err(|_| "the step's rows with it are not positive definite".to_string())?;
    solve_lower_in_place(&a, md, &mut y, 1).map_err(|e| e.to_string())?;
    let upper: Vec<f64> = (0..md * md).map(|k| a[(k % md) * md + k / md]).collect();
    if upper.iter().chain(&y).any(|v| !v.is_finite()) {
        return Err("the step's rows with it are not finite".into());
    }
    Ok((upper, y))
}

#[cfg(test)]
mod tests {
    use super::*;
    use gauss::Gaussian;
    use nalgebra::{DMatrix, DVector};
    use proptest::prelude::*;

    const DT: f64 = 0.1;

    /// Two states over `[x, y, dx, dy]` (`nb_deriv = 2`): covariances that
    /// couple the axes when `coupled`, else diagonal.
    fn model(coupled: bool) -> Vec<Gaussian> {
        let cov = |s: f64| {
            let mut c = DMatrix::from_diagonal(&DVector::from_vec(vec![0.01, 0.02, 1.0, 1.5]));
            if coupled {
                c[(0, 1)] = 0.005;
                c[(1, 0)] = 0.005;
                c[(2, 0)] = 0.02 * s;
                c[(0, 2)] = 0.02 * s;
            }
            c
        };
        let g = |mean: [f64; 4], s| Gaussian::new(DVector::from_vec(mean.to_vec()), cov(s));
        vec![
            g([0.0, 0.5, 0.0, 0.0], 1.0).unwrap(),
            g([1.0, -0.5, 0.0, 0.0], -1.0).unwrap(),
        ]
    }

    fn states(n: usize) -> Vec<usize> {
        (0..n).map(|t| usize::from(2 * t >= n)).collect()
    }

    /// `x_hat` from the normal equations of eq. (19) with the anchors'
    /// terms, formed densely: `(Phi' W Phi + P) x = Phi' W mu + P m`.
    fn dense_anchored(model: &[Gaussian], states: &[usize], anchors: &Anchors) -> Vec<f64> {
        let (d, len) = (2, states.len());
        let phi = crate::Phi::new(d, 2, DT).unwrap();
        let n = len * d;
        let mut a = DMatrix::<f64>::zeros(n, n);
        let mut y = DVector::<f64>::zeros(n);
        for (t, &s) in states.iter().enumerate() {
            let md = phi.kept(t, len) * d;
            let local = phi.local(md / d);
            let g = &model[s];
            let w = g
                .cov()
                .view((0, 0), (md, md))
                .into_owned()
                .try_inverse()
                .unwrap();
            let block = local.transpose() * &w * &local;
            let rhs = local.transpose() * &w * g.mean().rows(0, md);
            for i in 0..md {
                y[t * d + i] += rhs[i];
                for j in 0..md {
                    a[(t * d + i, t * d + j)] += block[(i, j)];
                }
            }
        }
        for (t, p) in [(0, &anchors.start), (len - 1, &anchors.end)] {
            if let Some(p) = p {
                for i in 0..d {
                    for j in 0..d {
                        a[(t * d + i, t * d + j)] += p.precision()[i * d + j];
                        y[t * d + i] += p.precision()[i * d + j] * p.mean()[j];
                    }
                }
            }
        }
        a.lu().solve(&y).unwrap().as_slice().to_vec()
    }

    fn prior(mean: [f64; 2], sd: f64) -> PositionPrior {
        PositionPrior::new(
            &mean,
            &[sd * sd, 0.3 * sd * sd, 0.3 * sd * sd, 2.0 * sd * sd],
        )
        .unwrap()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// The anchored retrieval solves eq. (19) with the anchors' terms,
        /// whatever the length (1 step: both anchors at it), for coupled and
        /// per-axis emissions.
        #[test]
        fn anchored_retrieval_solves_the_normal_equations_with_the_anchors(
            len in 1usize..30,
            coupled: bool,
            which in 1u8..4,
            start in prop::array::uniform2(-2.0f64..2.0),
            end in prop::array::uniform2(-2.0f64..2.0),
            log_sd in -6.0f64..0.0,
        ) {
            let model = model(coupled);
            let sd = 10f64.powf(log_sd);
            let anchors = Anchors {
                start: (which & 1 != 0).then(|| prior(start, sd)),
                end: (which & 2 != 0).then(|| prior(end, 2.0 * sd)),
            };
            let states = states(len);
            let r = Retriever::new(&model, 2, DT).unwrap();
            let got = r.retrieve_anchored(&states, 1.0, &anchors).unwrap();
            let want = dense_anchored(&model, &states, &anchors);
            let top = want.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            for (g, w) in got.positions().iter().zip(&want) {
                prop_assert!((g - w).abs() <= 1e-7 * top, "{g} against {w}");
            }
        }
    }

    #[test]
    fn a_tight_anchor_pins_the_end_it_anchors() {
        let r = Retriever::new(&model(false), 2, DT).unwrap();
        let states = states(40);
        let plain = r.retrieve(&states, 1.0).unwrap();
        let anchors = Anchors {
            start: Some(prior([-0.4, 0.9], 1e-4)),
            end: Some(prior([1.2, -0.7], 1e-4)),
        };
        let anchored = r.retrieve_anchored(&states, 1.0, &anchors).unwrap();
        let x = anchored.positions();
        assert!(
            (x[0] + 0.4).abs() < 1e-5 && (x[1] - 0.9).abs() < 1e-5,
            "{x:?}"
        );
        assert!(
            (x[78] - 1.2).abs() < 1e-5 && (x[79] + 0.7).abs() < 1e-5,
            "{x:?}"
        );
        // Eq. (19) alone starts near the first state's mean.
        let p = plain.positions();
        assert!(p[0].abs() < 0.2 && (p[1] - 0.5).abs() < 0.2, "{p:?}");
        // The anchored position covariance shrinks at the anchors.
        let (c0, c1) = (
            anchored.position_cov(0).unwrap(),
            plain.position_cov(0).unwrap(),
        );
        assert!(c0[0] < 1e-6 && c1[0] > 1e-3, "{c0:?} {c1:?}");
    }

    #[test]
    fn pinned_copies_are_anchored_states_of_the_pin_ratio() {
        for coupled in [false, true] {
            let model = model(coupled);
            let mut r = Retriever::new(&model, 2, DT).unwrap();
            let plain = r.clone();
            let first = r.push_pinned_states(&[0.3, -0.2], 1e-4).unwrap();
            assert_eq!((first, r.num_states()), (2, 4));
            let states = states(20);
            // The copies pinned at the first step and the last.
            let mut pinned = states.clone();
            pinned[0] += first;
            pinned[19] += first;
            let got = r.retrieve(&pinned, 1.0).unwrap();
            let prior = |s: usize| {
                let c = model[s].cov();
                let cov: Vec<f64> = (0..4).map(|k| 1e-4 * c[(k / 2, k % 2)]).collect();
                PositionPrior::new(&[0.3, -0.2], &cov).unwrap()
            };
            let anchors = Anchors {
                start: Some(prior(states[0])),
                end: Some(prior(states[19])),
            };
            let want = plain.retrieve_anchored(&states, 1.0, &anchors).unwrap();
            for (g, w) in got.positions().iter().zip(want.positions()) {
                assert!((g - w).abs() < 1e-9, "{g} against {w}");
            }
            // The original states are as they were.
            assert_eq!(
                r.retrieve(&states, 1.0).unwrap(),
                plain.retrieve(&states, 1.0).unwrap()
            );
        }
        let mut r = Retriever::new(&model(false), 2, DT).unwrap();
        assert!(matches!(
            r.push_pinned_states(&[0.0], 1e-4),
            Err(TrajectoryError::Length {
                expected: 2,
                found: 1,
                ..
            })
        ));
        assert!(r.push_pinned_states(&[0.0, 0.0], 0.0).is_err());
        assert!(r.push_pinned_states(&[f64::INFINITY, 0.0], 1e-4).is_err());
        assert_eq!(r.num_states(), 2);
    }

    #[test]
    fn without_anchors_it_is_the_plain_retrieval() {
        for coupled in [false, true] {
            let r = Retriever::new(&model(coupled), 2, DT).unwrap();
            let states = states(25);
            let plain = r.retrieve(&states, 2.0).unwrap();
            let none = r
                .retrieve_anchored(&states, 2.0, &Anchors::default())
                .unwrap();
            assert_eq!(plain, none);
        }
    }

    #[test]
    fn bad_anchors_are_refused_with_what_is_wrong() {
        let r = Retriever::new(&model(false), 2, DT).unwrap();
        let one = PositionPrior::new(&[0.0], &[1.0]).unwrap();
        let e = r
            .retrieve_anchored(
                &states(5),
                1.0,
                &Anchors {
                    start: Some(one),
                    end: None,
                },
            )
            .unwrap_err();
        assert!(matches!(
            e,
            TrajectoryError::Length {
                what: "anchor start",
                expected: 2,
                found: 1
            }
        ));
        let e = PositionPrior::new(&[0.0, 0.0], &[1.0, 2.0, 2.0, 1.0]).unwrap_err();
        assert!(e.to_string().contains("not positive definite"), "{e}");
        let e = PositionPrior::new(&[f64::NAN, 0.0], &[1.0, 0.0, 0.0, 1.0]).unwrap_err();
        assert!(e.to_string().contains("not finite"), "{e}");
        let e = PositionPrior::new(&[0.0, 0.0], &[1.0, 0.0, 0.0]).unwrap_err();
        assert!(matches!(
            e,
            TrajectoryError::Length {
                expected: 4,
                found: 3,
                ..
            }
        ));
        assert!(matches!(
            PositionPrior::new(&[], &[]).unwrap_err(),
            TrajectoryError::Length { .. }
        ));
        // A user's state out of range is named at its step, not the extra one's.
        let anchors = Anchors {
            start: Some(prior([0.0, 0.0], 0.1)),
            end: None,
        };
        let e = r.retrieve_anchored(&[0, 2], 1.0, &anchors).unwrap_err();
        assert!(matches!(
            e,
            TrajectoryError::StateOutOfRange {
                step: 1,
                state: 2,
                k: 2
            }
        ));
    }
}
