//! The crate's own HMM, end to end: demonstrations of the tool point ->
//! `fit::<Gaussian, Geometric>` (geometric durations: a self-transition
//! probability per state) -> the reproduction's state sequence -> the
//! model file (`ModelFile::<Geometric>`) and back -> retrieval -> LQR -> the
//! simulated arm in task space.
use crate::arm::{self, distance, Tracking};
use crate::teacher::ViaPointTeacher;
use crate::ExampleError;
use duration::{DurationDistribution, DurationModel, Geometric};
use gauss::{Gaussian, Rng};
use hsmm::{fit, reproduction_states, End, FitOptions};
use model_file::ModelFile;
use robot_sim::Space;
use std::fmt;
use std::path::Path;
use trajectory::Retriever;

/// Period of the demonstrations and of the controller (s).
pub const DT: f64 = 0.04;
/// HMM states.
pub const STATES: usize = 5;
/// Control weight `R = r I` (m, s).
pub const R: f64 = 1e-4;

/// What [`run`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct HmmRun {
    /// The training summary.
    pub fit: String,
    /// Each state's self-transition probability and median duration (steps).
    pub stay: Vec<(f64, usize)>,
    /// Bytes of the model file, and whether it read back to the same model.
    pub file_bytes: usize,
    /// The model read back from the file equals the fitted one.
    pub round_trip: bool,
    /// Steps of the reproduction.
    pub steps: usize,
    /// How the reproduction ended.
    pub end: End,
    /// The tool's start and the goal (m, base frame).
    pub start: [f64; 3],
    /// The goal of the demonstrations.
    pub goal: [f64; 3],
    /// The retrieved reference's last position.
    pub reference_end: [f64; 3],
    /// The arm tracking the reference.
    pub tracking: Tracking,
}

/// The teacher: the tool point from `start` 10 cm forward and 10 cm up,
/// then down to 20 cm forward, with 1 mm of noise.
pub fn teacher(start: [f64; 3]) -> ViaPointTeacher {
    let at = |dx: f64, dz: f64| vec![start[0] + dx, start[1], start[2] + dz];
    ViaPointTeacher {
        via: vec![at(0.0, 0.0), at(0.1, 0.1), at(0.2, 0.0)],
        hold: 0.4,
        travel: 1.0,
        jitter: 0.15,
        noise: 1e-3,
        dt: DT,
    }
}

/// Fits an HMM to five demonstrations of the tool point (seed `seed`),
/// reproduces it to its natural end, writes its model file (to `save` if
/// given) and reads it back, retrieves the reference from the model read
/// and tracks it on the arm.
///
/// # Errors
/// Those of each layer; [`ExampleError::Check`] when the reproduction does
/// not reach the natural end.
pub fn run(seed: u64, save: Option<&Path>) -> Result<HmmRun, ExampleError> {
    let mut world = arm::wam()?;
    let xi = arm::measure(&world, &Space::Task, DT)?;
    let start = [xi[0], xi[1], xi[2]];
    let teacher = teacher(start);
    let mut rng = Rng::new(seed);
    let demos = (0..5)
        .map(|_| teacher.record(&mut rng))
        .collect::<Result<Vec<_>, _>>()?;

    let options = FitOptions::new(STATES, 2, DT)?.with_seed(seed);
    let fitted = fit::<Gaussian, Geometric>(&demos, &options)?;

    let rep = reproduction_states(fitted.model.hsmm(), None, None)?;
    if !matches!(rep.end, End::Final { .. }) {
        return Err(ExampleError::Check(format!(
            "the reproduction ended by {:?}",
            rep.end
        )));
    }

    let file = ModelFile::from_fitted(&fitted);
    let text = file.to_json();
    if let Some(path) = save {
        file.save(path)?;
    }
    let model = ModelFile::<Geometric>::from_json(&text)?.model;

    let retriever = Retriever::new(model.emissions(), model.nb_deriv().get(), model.dt())?;
    let traj = retriever.retrieve(&rep.states, 1.0)?;
    let tracking = arm::track(&mut world, Space::Task, &traj, DT, R)?;

    let stay = model
        .durations()
        .iter()
        .map(|g| Ok((g.stay(), g.condition(&[])?.median_steps())))
        .collect::<Result<_, ExampleError>>()?;
    let goal = &teacher.via[teacher.via.len() - 1];
    let end = &traj.positions()[traj.positions().len() - 3..];
    Ok(HmmRun {
        fit: fitted.to_string(),
        stay,
        file_bytes: text.len(),
        round_trip: model == fitted.model,
        steps: rep.states.len(),
        end: rep.end,
        start,
        goal: [goal[0], goal[1], goal[2]],
        reference_end: [end[0], end[1], end[2]],
        tracking,
    })
}

impl fmt::Display for HmmRun {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "fit::<Gaussian, Geometric>: {}", self.fit)?;
        for (i, (stay, median)) in self.stay.iter().enumerate() {
            writeln!(
                f,
                "  state {i}: stays with p = {stay:.4}, median {median} steps"
            )?;
        }
        writeln!(
            f,
            "model file: {} bytes, read back {}",
            self.file_bytes,
            if self.round_trip {
                "identical"
            } else {
                "DIFFERENT"
            }
        )?;
        writeln!(f, "reproduction: {} steps ({:?})", self.steps, self.end)?;
        let t = &self.tracking;
        write!(
            f,
            "arm (task-space LQR, r = {R}): tool from [{:.3}, {:.3}, {:.3}] m, reference ends {:.4} m from the goal; \
             RMS error {:.4} m, {:.4} m from the reference's end, {} saturated steps",
            self.start[0],
            self.start[1],
            self.start[2],
            distance(&self.reference_end, &self.goal),
            t.rms,
            t.final_error,
            t.saturated_steps
        )
    }
}
