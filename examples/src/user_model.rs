//! A user's own model, end to end: demonstrations of joints 6 and 7 ->
//! `fit::<StudentT, DurationTable>` -> the reproduction's state sequence
//! (natural end) -> trajectory retrieval -> LQR -> the simulated arm in
//! joint space. Nothing here but the crates' traits knows the two types.
use crate::arm::{self, Tracking, START};
use crate::teacher::ViaPointTeacher;
use crate::{DurationTable, ExampleError, StudentT};
use duration::DurationDistribution;
use gauss::Rng;
use hsmm::{fit, reproduction_states, End, FitOptions, Fitted};
use robot_sim::Space;
use std::fmt;
use trajectory::Retriever;

/// Period of the demonstrations and of the controller (s).
pub const DT: f64 = 0.04;
/// HSMM states.
pub const STATES: usize = 6;
/// Control weight `R = r I` (rad, s).
pub const R: f64 = 1e-3;

/// What [`run`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct UserModelRun {
    /// The training summary.
    pub fit: String,
    /// Each state's location over `[q6, q7]` (rad).
    pub locations: Vec<[f64; 2]>,
    /// Each state's duration table: median and `dmax` (steps).
    pub durations: Vec<(usize, usize)>,
    /// Steps of the reproduction, and how it ended.
    pub steps: usize,
    /// How the reproduction ended.
    pub end: End,
    /// The demonstrations' lengths (steps).
    pub demo_steps: Vec<usize>,
    /// The arm tracking the reference.
    pub tracking: Tracking,
}

/// The teacher: joints 6 and 7 (0-based 5 and 6) from the start posture
/// out, up and back to a goal, with 5 mrad of sensor noise.
pub fn teacher() -> ViaPointTeacher {
    let (q6, q7) = (START[5], START[6]);
    ViaPointTeacher {
        via: vec![
            vec![q6, q7],
            vec![q6 + 0.3, q7 + 0.6],
            vec![q6 + 0.1, q7 + 1.0],
        ],
        hold: 0.4,
        travel: 1.0,
        jitter: 0.15,
        noise: 5e-3,
        dt: DT,
    }
}

/// Five demonstrations of the [`teacher`] (seed `seed`) and the
/// Student-t-emission HSMM with tabulated durations fitted to them, with
/// the demonstrations' lengths.
///
/// # Errors
/// Those of the teacher and of [`fit`].
pub fn fit_demonstrations(
    seed: u64,
) -> Result<(Fitted<StudentT, DurationTable>, Vec<usize>), ExampleError> {
    let mut rng = Rng::new(seed);
    let teacher = teacher();
    let demos = (0..5)
        .map(|_| teacher.record(&mut rng))
        .collect::<Result<Vec<_>, _>>()?;
    // The observations are [q, dq] (nb_deriv = 2): velocities by differences.
    let options = FitOptions::new(STATES, 2, DT)?.with_seed(seed);
    let fitted = fit::<StudentT, DurationTable>(&demos, &options)?;
    Ok((fitted, demos.iter().map(|d| d.len()).collect()))
}

/// Fits the model ([`fit_demonstrations`]), reproduces it to its natural
/// end, retrieves the reference and tracks it on the arm.
///
/// # Errors
/// Those of each layer; [`ExampleError::Check`] when the reproduction does
/// not reach the natural end.
pub fn run(seed: u64) -> Result<UserModelRun, ExampleError> {
    let (fitted, demo_steps) = fit_demonstrations(seed)?;
    let model = &fitted.model;

    let rep = reproduction_states(model.hsmm(), None, None)?;
    if !matches!(rep.end, End::Final { .. }) {
        return Err(ExampleError::Check(format!(
            "the reproduction ended by {:?}",
            rep.end
        )));
    }

    let retriever = Retriever::new(model.emissions(), model.nb_deriv().get(), model.dt())?;
    let traj = retriever.retrieve(&rep.states, 1.0)?;

    let mut world = arm::wam()?;
    let tracking = arm::track(&mut world, Space::Joint(vec![5, 6]), &traj, DT, R)?;

    Ok(UserModelRun {
        fit: fitted.to_string(),
        locations: model
            .emissions()
            .iter()
            .map(|e| [e.location()[0], e.location()[1]])
            .collect(),
        durations: model
            .durations()
            .iter()
            .map(|d| (d.median_steps(), d.dmax()))
            .collect(),
        steps: rep.states.len(),
        end: rep.end,
        demo_steps,
        tracking,
    })
}

impl fmt::Display for UserModelRun {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "fit::<StudentT, DurationTable>: {}", self.fit)?;
        for (i, (l, (median, dmax))) in self.locations.iter().zip(&self.durations).enumerate() {
            writeln!(
                f,
                "  state {i}: q6 {:+.3} q7 {:+.3} rad, duration median {median} dmax {dmax} steps",
                l[0], l[1]
            )?;
        }
        writeln!(
            f,
            "reproduction: {} steps ({:?}); demonstrations {:?} steps",
            self.steps, self.end, self.demo_steps
        )?;
        let t = &self.tracking;
        write!(
            f,
            "arm (joint-space LQR, r = {R}): RMS error {:.4} rad, {:.4} rad from the goal, {} saturated steps",
            t.rms, t.final_error, t.saturated_steps
        )
    }
}
