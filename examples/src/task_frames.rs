//! A user's own task frames (beyond the paper, its section 5): a planar
//! reach to an object that the user places anew in every demonstration.
//! Each demonstration carries two frames, the robot's base and the object
//! (at its position, turned by its orientation); a task-parameterised
//! ADHSMM ([`hsmm::TpGaussian`] emissions) learns each state in both, and
//! `online::TpController` drives a point mass to objects placed where no
//! demonstration put one, one of them moved while the robot is on its
//! way. A base-frame model of the same demonstrations goes where they
//! went on average.
use crate::ExampleError;
use duration::DurationKind;
use gauss::{Frame, Gaussian, Rng};
use hsmm::{fit, FitOptions, Recording, TpGaussian};
use lqr::DoubleIntegrator;
use nalgebra::{DMatrix, DVector};
use online::{OnlineController, OnlineOptions, TpController};
use std::fmt;

/// Sampling period (s).
pub const DT: f64 = 0.05;
/// Control weight of the LQR.
pub const R: f64 = 1e-3;

/// An object on the table: position (m) and orientation (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Object {
    /// `[x, y]` in the base frame.
    pub at: [f64; 2],
    /// Turn of the object's frame about the vertical.
    pub yaw: f64,
}

impl Object {
    /// The object's frame: `x = A x' + b` with `A` its rotation, `b` its
    /// position.
    ///
    /// # Errors
    /// [`ExampleError::Gauss`] for a position or yaw that is not finite.
    pub fn frame(&self) -> Result<Frame, ExampleError> {
        let (s, c) = self.yaw.sin_cos();
        Ok(Frame::new(
            DMatrix::from_row_slice(2, 2, &[c, -s, s, c]),
            DVector::from_column_slice(&self.at),
        )?)
    }

    /// The frames of a situation with this object: the base, then the object.
    ///
    /// # Errors
    /// As [`Self::frame`].
    pub fn frames(&self) -> Result<[Frame; 2], ExampleError> {
        Ok([Frame::identity(2), self.frame()?])
    }
}

/// What [`run`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskFramesRun {
    /// The demonstrated objects.
    pub demonstrated: Vec<Object>,
    /// The new objects, and how far the TP model and the base-frame model
    /// ended from each (m).
    pub trials: Vec<(Object, f64, f64)>,
    /// The object moved at step 15 from the first to the second, and how
    /// far the TP controller ended from where it went (m).
    pub moved: (Object, Object, f64),
}

/// A demonstration to `object`: still at the start, then a minimum-jerk
/// reach to 15 cm before the object along its axis, then onto it and still;
/// noise of 3 mm: the positions, a row a step.
fn demonstrate(rng: &mut Rng, object: &Object) -> Result<Vec<Vec<f64>>, ExampleError> {
    let frame = object.frame()?;
    let to_base = |p: [f64; 2]| {
        let x = frame.a() * DVector::from_column_slice(&p) + frame.b();
        [x[0], x[1]]
    };
    let waypoints = [[0.0, 0.0], to_base([-0.15, 0.0]), to_base([0.0, 0.0])];
    let mut rows = vec![[0.0, 0.0]; 10];
    for pair in waypoints.windows(2) {
        let n = 24;
        for s in 1..=n {
            let t = s as f64 / n as f64;
            let a = t * t * t * (10.0 - 15.0 * t + 6.0 * t * t);
            rows.push([
                pair[0][0] + a * (pair[1][0] - pair[0][0]),
                pair[0][1] + a * (pair[1][1] - pair[0][1]),
            ]);
        }
    }
    rows.extend([waypoints[2]; 12]);
    Ok(rows
        .iter()
        .map(|x| x.iter().map(|v| v + 0.003 * rng.normal()).collect())
        .collect())
}

/// Drives a point mass from the start with `step` (one control period:
/// plant state in, command out) until the task is done, at most 600
/// periods; the final position.
fn drive(
    mut step: impl FnMut(usize, &[f64; 4]) -> Result<(Vec<f64>, bool), ExampleError>,
) -> Result<[f64; 2], ExampleError> {
    let plant = DoubleIntegrator::new(2, DT)?;
    let mut xi = [0.0; 4];
    for t in 0..600 {
        let (command, finished) = step(t, &xi)?;
        if finished {
            break;
        }
        plant.step(&mut xi, &command)?;
    }
    Ok([xi[0], xi[1]])
}

fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Demonstrates 6 reaches (objects 0.6-0.9 m away, bearings -0.5 to 0.5
/// rad, seed `seed`), fits the TP model and the base-frame one (K = 4,
/// `[x, dx]`), then reaches for objects between and beyond the
/// demonstrated ones with each.
///
/// # Errors
/// Those of each layer.
pub fn run(seed: u64) -> Result<TaskFramesRun, ExampleError> {
    let mut rng = Rng::new(seed);
    let demonstrated: Vec<Object> = (0..6)
        .map(|n| {
            let bearing = -0.5 + 0.2 * n as f64;
            let reach = 0.6 + 0.3 * rng.uniform();
            Object {
                at: [reach * bearing.cos(), reach * bearing.sin()],
                yaw: bearing + 0.4 * (rng.uniform() - 0.5),
            }
        })
        .collect();
    let mut plain = Vec::new();
    let mut framed = Vec::new();
    for object in &demonstrated {
        let rows = demonstrate(&mut rng, object)?;
        let frames = vec![object.frames()?.to_vec(); rows.len()];
        framed.push(Recording::new(rows.clone(), Vec::new())?.with_frames(frames)?);
        plain.push(Recording::new(rows, Vec::new())?);
    }
    let options = FitOptions::new(4, 2, DT)?.with_seed(seed);
    let tp = fit::<TpGaussian, DurationKind>(&framed, &options)?.model;
    let base = fit::<Gaussian, DurationKind>(&plain, &options)?.model;

    let online = || Ok::<_, ExampleError>(OnlineOptions::new(R)?.with_window(10, 50)?);
    let reach_tp = |objects: &[Object]| -> Result<[f64; 2], ExampleError> {
        let mut ctrl = TpController::from_model(&tp, &objects[0].frames()?, online()?)?;
        drive(|t, xi| {
            if t == 15 && objects.len() > 1 {
                ctrl.set_frames(&objects[1].frames()?)?;
            }
            let s = ctrl.step(None, &[], xi)?;
            Ok((s.command.to_vec(), s.finished))
        })
    };
    // The base-frame model knows no object: it goes to one place, always.
    let mut ctrl = OnlineController::from_model(&base, online()?)?;
    let base_end = drive(|_, xi| {
        let s = ctrl.step(None, &[], xi)?;
        Ok((s.command.to_vec(), s.finished))
    })?;
    let mut trials = Vec::new();
    for object in [
        Object {
            at: [0.75 * 0.2f64.cos(), 0.75 * 0.2f64.sin()],
            yaw: 0.0,
        },
        Object {
            at: [0.5, -0.1],
            yaw: -0.6,
        },
        Object {
            at: [0.9 * 0.9f64.cos(), 0.9 * 0.9f64.sin()],
            yaw: 1.0,
        },
        Object {
            at: [0.3, -0.8],
            yaw: -1.2,
        },
    ] {
        let tp_end = reach_tp(&[object])?;
        trials.push((
            object,
            distance(tp_end, object.at),
            distance(base_end, object.at),
        ));
    }
    let (from, to) = (
        Object {
            at: [0.8, 0.0],
            yaw: 0.0,
        },
        Object {
            at: [0.5, 0.5],
            yaw: 0.8,
        },
    );
    let end = reach_tp(&[from, to])?;
    Ok(TaskFramesRun {
        demonstrated,
        trials,
        moved: (from, to, distance(end, to.at)),
    })
}

impl fmt::Display for TaskFramesRun {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "demonstrated objects (x, y, yaw):")?;
        for o in &self.demonstrated {
            writeln!(f, "  {:6.3} {:6.3} {:6.3}", o.at[0], o.at[1], o.yaw)?;
        }
        writeln!(
            f,
            "new object (x, y, yaw)   TP model ends   base-frame model ends"
        )?;
        for (o, tp, base) in &self.trials {
            writeln!(
                f,
                "  {:6.3} {:6.3} {:6.3}   {:6.1} mm away    {:6.1} mm away",
                o.at[0],
                o.at[1],
                o.yaw,
                1e3 * tp,
                1e3 * base
            )?;
        }
        let (from, to, miss) = &self.moved;
        write!(
            f,
            "object moved from ({:.2}, {:.2}) to ({:.2}, {:.2}) on the way: the TP model ends {:.1} mm from it",
            from.at[0],
            from.at[1],
            to.at[0],
            to.at[1],
            1e3 * miss
        )
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_tp_model_reaches_new_objects_the_base_frame_model_misses() {
        let run = super::run(5).unwrap();
        for (object, tp, _) in &run.trials {
            assert!(*tp < 0.05, "TP model {tp} m from {object:?}");
        }
        // Beyond the demonstrated bearings the base-frame model is far off.
        let far = run.trials.iter().filter(|(_, _, base)| *base > 0.2).count();
        assert!(far >= 2, "{run}");
        assert!(run.moved.2 < 0.05, "{run}");
    }
}
