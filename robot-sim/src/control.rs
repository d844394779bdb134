//! Tracking control: a command that is an acceleration (the double
//! integrator of conventions section 5) turned into joint torques, in joint space by
//! computed torque and in task space (end-effector position) by the
//! operational-space formulation with gravity compensation and null-space
//! damping. [`run_closed_loop`] drives any [`lqr::Controller`].
//!
//! Rates: a model learned at the demonstration rate (`model_dt` = 0.04 s)
//! is asked for a command once per model step, from the state measured at
//! that instant; the command is held (zero-order hold, exactly the
//! assumption of the discrete double integrator) for the `model_dt / dt`
//! integration steps (20 at 500 Hz) that follow, during which the torque law
//! runs at every step with the latest joint measurements.

use lqr::Controller;
use nalgebra::{Matrix3, SMatrix, Vector3};

use crate::arm::StepReport;
use crate::dynamics::{cholesky, inverse_dynamics, inverse_dynamics_trig, mass_matrix_with};
use crate::error::{all_finite, check_joints, positive, SimError};
use crate::kinematics::{Frames, Trig};
use crate::wam::{ArmModel, Vector7, NJ};
use crate::world::World;

/// Computed torque: `tau = M(q) qdd + c(q, qd) + g(q) + B qd` for the
/// desired joint accelerations `qdd`.
///
/// # Errors
/// A non-finite entry of `q`, `qd` or `qdd`.
pub fn computed_torque(
    model: &ArmModel,
    q: &Vector7,
    qd: &Vector7,
    qdd: &Vector7,
) -> Result<Vector7, SimError> {
    check_joints(&[("q", q), ("qd", qd), ("qdd", qdd)])?;
    Ok(inverse_dynamics(model, q, qd, qdd, true) + model.friction * qd)
}

/// Operational-space control of the tool point (Khatib 1987):
/// `tau = J' Lambda (xdd - Jdot qd) + N' M qdd0 + c + g + B qd` with
/// `Lambda = (J M^-1 J')^-1` over the linear rows of the Jacobian and the
/// dynamically consistent null-space projector `N = I - J^+ J`; the tool
/// point then accelerates by `xdd` and the redundant motion by `qdd0`
/// projected into the null space.
///
/// # Errors
/// A non-finite input, or [`SimError::NotPositiveDefinite`] at a singular
/// configuration.
pub fn operational_space(
    model: &ArmModel,
    q: &Vector7,
    qd: &Vector7,
    xdd: &Vector3<f64>,
    qdd0: &Vector7,
) -> Result<Vector7, SimError> {
    check_joints(&[("q", q), ("qd", qd), ("qdd0", qdd0)])?;
    all_finite("xdd", xdd.iter())?;
    let trig = Trig::new(model, q);
    let fr = Frames::with_trig(model, &trig);
    let m = mass_matrix_with(model, &fr);
    let chol = cholesky(m, 0.0)?;
    let jv: SMatrix<f64, 3, NJ> = fr.jacobian(model).fixed_rows::<3>(0).into_owned();
    let minv_jt = chol.solve(&jv.transpose());
    let lambda_inv: Matrix3<f64> = jv * minv_jt;
    let lambda = lambda_inv
        .cholesky()
        .ok_or(SimError::NotPositiveDefinite {
            what: "operational-space inertia (singular arm)",
            t: 0.0,
        })?
        .inverse();
    let jbar = minv_jt * lambda; // 7 x 3 dynamically consistent inverse
    let force = lambda * (xdd - fr.bias_acceleration(model, qd));
    let tau0 = m * qdd0;
    let tau_null = tau0 - jv.transpose() * (jbar.transpose() * tau0);
    Ok(jv.transpose() * force
        + tau_null
        + inverse_dynamics_trig(model, &trig, qd, &Vector7::zeros(), true)
        + model.friction * qd)
}

/// Gains of the parts of the torque law that the command does not set, as
/// accelerations (1/s^2 and 1/s), so they suit every joint's inertia.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// Joint space: stiffness holding the joints that are not commanded.
    pub hold_kp: f64,
    /// Joint space: damping of the joints that are not commanded.
    pub hold_kd: f64,
    /// Task space: null-space stiffness toward the rest posture.
    pub null_kp: f64,
    /// Task space: null-space damping.
    pub null_kd: f64,
}

impl Default for Gains {
    fn default() -> Self {
        Gains {
            hold_kp: 400.0,
            hold_kd: 40.0,
            null_kp: 10.0,
            null_kd: 10.0,
        }
    }
}

/// Which space the command lives in.
#[derive(Debug, Clone, PartialEq)]
pub enum Space {
    /// The command is the acceleration of these joints (0-based); the other
    /// joints are held at the reference posture.
    Joint(Vec<usize>),
    /// The command is the acceleration of the tool point (3 values, base frame).
    Task,
}

/// Turns a held acceleration command into torques at the integration rate.
#[derive(Debug, Clone, PartialEq)]
pub struct Tracker {
    space: Space,
    gains: Gains,
    posture: Vector7,
    substeps: usize,
}

impl Tracker {
    /// A tracker in `space`, for a model at `model_dt` driving an arm
    /// integrated at `sim_dt`; `posture` holds the uncommanded joints (joint
    /// space) or is the null-space rest posture (task space).
    ///
    /// # Errors
    /// `model_dt` not a positive whole multiple of `sim_dt` (at most 10000),
    /// a joint index out of range or repeated, a non-finite posture.
    pub fn new(
        space: Space,
        model_dt: f64,
        sim_dt: f64,
        posture: Vector7,
    ) -> Result<Self, SimError> {
        positive("model_dt", model_dt)?;
        positive("sim_dt", sim_dt)?;
        all_finite("posture", posture.iter())?;
        let ratio = model_dt / sim_dt;
        let substeps = ratio.round();
        if !(1.0..=1e4).contains(&substeps) || (ratio - substeps).abs() > 1e-6 * ratio {
            return Err(SimError::OutOfRange {
                what: "model_dt / sim_dt".into(),
                value: ratio,
                range: "a whole number in [1, 10000]",
            });
        }
        if let Space::Joint(joints) = &space {
            if joints.is_empty() {
                return Err(SimError::Dimension {
                    what: "joint-space tracker joints".into(),
                    expected: 1,
                    found: 0,
                });
            }
            for (k, &j) in joints.iter().enumerate() {
                if j >= NJ || joints[..k].contains(&j) {
                    return Err(SimError::OutOfRange {
                        what: format!("joints[{k}]"),
                        value: j as f64,
                        range: "distinct joints in 0..7",
                    });
                }
            }
        }
        Ok(Tracker {
            space,
            gains: Gains::default(),
            posture,
            substeps: substeps as usize,
        })
    }

    /// The same tracker with other gains.
    ///
    /// # Errors
    /// A gain that is negative or not finite.
    pub fn with_gains(mut self, gains: Gains) -> Result<Self, SimError> {
        for (what, g) in [
            ("hold_kp", gains.hold_kp),
            ("hold_kd", gains.hold_kd),
            ("null_kp", gains.null_kp),
            ("null_kd", gains.null_kd),
        ] {
            crate::error::non_negative(what, g)?;
        }
        self.gains = gains;
        Ok(self)
    }

    /// `D`: the number of commanded values, as [`Controller::command_dim`]
    /// (the state has `2 D`).
    pub fn command_dim(&self) -> usize {
        match &self.space {
            Space::Joint(j) => j.len(),
            Space::Task => 3,
        }
    }

    /// Integration steps per model step.
    pub fn substeps(&self) -> usize {
        self.substeps
    }

    /// Writes the state `[x, dx]` for joint readings `(q, qd)`.
    ///
    /// # Errors
    /// `out` not of length `2 D`.
    pub fn state(
        &self,
        model: &ArmModel,
        q: &Vector7,
        qd: &Vector7,
        out: &mut [f64],
    ) -> Result<(), SimError> {
        check_joints(&[("q", q), ("qd", qd)])?;
        let d = self.command_dim();
        if out.len() != 2 * d {
            return Err(SimError::Dimension {
                what: "tracker state".into(),
                expected: 2 * d,
                found: out.len(),
            });
        }
        match &self.space {
            Space::Joint(joints) => {
                for (k, &j) in joints.iter().enumerate() {
                    out[k] = q[j];
                    out[d + k] = qd[j];
                }
            }
            Space::Task => {
                let fr = Frames::new(model, q);
                let x = fr.tool(model);
                let v = fr.jacobian(model).fixed_rows::<3>(0) * qd;
                out[..3].copy_from_slice(x.as_slice());
                out[3..].copy_from_slice(v.as_slice());
            }
        }
        Ok(())
    }

    /// Joint torques realising the command `nu` at joint readings `(q, qd)`.
    ///
    /// # Errors
    /// `nu` of the wrong length or not finite; a singular arm (task space).
    pub fn torque(
        &self,
        model: &ArmModel,
        q: &Vector7,
        qd: &Vector7,
        nu: &[f64],
    ) -> Result<Vector7, SimError> {
        if nu.len() != self.command_dim() {
            return Err(SimError::Dimension {
                what: "command".into(),
                expected: self.command_dim(),
                found: nu.len(),
            });
        }
        all_finite("command", nu.iter())?;
        let g = &self.gains;
        match &self.space {
            Space::Joint(joints) => {
                let mut qdd = (self.posture - q) * g.hold_kp - qd * g.hold_kd;
                for (k, &j) in joints.iter().enumerate() {
                    qdd[j] = nu[k];
                }
                computed_torque(model, q, qd, &qdd)
            }
            Space::Task => {
                let xdd = Vector3::new(nu[0], nu[1], nu[2]);
                let qdd0 = (self.posture - q) * g.null_kp - qd * g.null_kd;
                operational_space(model, q, qd, &xdd, &qdd0)
            }
        }
    }

    /// Runs one model step: holds `nu` for [`Tracker::substeps`] integration
    /// steps, recomputing the torque from the latest finite joint readings
    /// each step ([`World::measured_finite`]: a NaN reading is held over).
    /// Returns the union of the steps' reports.
    ///
    /// # Errors
    /// See [`Tracker::torque`] and [`World::step`]: a command that is not
    /// finite is refused before any step, so it never reaches the dynamics.
    pub fn advance(&self, world: &mut World, nu: &[f64]) -> Result<StepReport, SimError> {
        let mut report = StepReport::default();
        for _ in 0..self.substeps {
            let (q, qd) = world.measured_finite();
            let tau = self.torque(world.arm().model(), q, qd, nu)?;
            let r = world.step(&tau)?;
            report.saturated |= r.saturated;
            report.at_limit |= r.at_limit;
        }
        Ok(report)
    }
}

/// What a closed-loop run did, one entry per model step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trace {
    /// Time at the start of each model step (s).
    pub t: Vec<f64>,
    /// The measured state `[x, dx]` given to the controller.
    pub state: Vec<Vec<f64>>,
    /// The controller's command.
    pub command: Vec<Vec<f64>>,
    /// Model steps during which some torque saturated.
    pub saturated_steps: usize,
    /// Model steps during which some joint was at a limit.
    pub limit_steps: usize,
}

/// Runs `steps` model steps of `controller` on `world` through `tracker`:
/// at each model step the controller gets the measured state (it follows
/// its own reference step by step), and its command is held for the step
/// (see the module doc).
///
/// # Errors
/// The controller's dimensions differ from the tracker's, the controller
/// fails ([`SimError::Controller`]), or the simulation fails.
pub fn run_closed_loop<C: Controller>(
    world: &mut World,
    tracker: &Tracker,
    controller: &mut C,
    steps: usize,
) -> Result<Trace, SimError> {
    let d = tracker.command_dim();
    if controller.state_dim() != 2 * d || controller.command_dim() != d {
        return Err(SimError::Dimension {
            what: "controller state_dim / command_dim vs tracker 2D / D".into(),
            expected: d,
            found: controller.command_dim(),
        });
    }
    let mut trace = Trace::default();
    let mut state = vec![0.0; 2 * d];
    let mut nu = vec![0.0; d];
    for k in 0..steps {
        let (q, qd) = world.measured();
        tracker.state(world.arm().model(), q, qd, &mut state)?;
        controller
            .command(&state, &mut nu)
            .map_err(|e| SimError::Controller {
                step: k,
                message: e.to_string(),
            })?;
        all_finite("controller command", nu.iter()).map_err(|e| SimError::Controller {
            step: k,
            message: e.to_string(),
        })?;
        trace.t.push(world.time());
        trace.state.push(state.clone());
        trace.command.push(nu.clone());
        let r = tracker.advance(world, &nu)?;
        trace.saturated_steps += usize::from(r.saturated != 0);
        trace.limit_steps += usize::from(r.at_limit != 0);
    }
    Ok(trace)
}

/// A PD tracker of a fixed set-point, `nu = kp (x* - x) - kd dx`: the
/// simplest [`Controller`], for tests and examples.
#[derive(Debug, Clone, PartialEq)]
pub struct PdController {
    target: Vec<f64>,
    kp: f64,
    kd: f64,
}

impl PdController {
    /// A PD controller toward `target` (`D` values).
    ///
    /// # Errors
    /// An empty or non-finite target, negative or non-finite gains.
    pub fn new(target: &[f64], kp: f64, kd: f64) -> Result<Self, SimError> {
        if target.is_empty() {
            return Err(SimError::Dimension {
                what: "PD target".into(),
                expected: 1,
                found: 0,
            });
        }
        all_finite("PD target", target.iter())?;
        crate::error::non_negative("PD kp", kp)?;
        crate::error::non_negative("PD kd", kd)?;
        Ok(PdController {
            target: target.to_vec(),
            kp,
            kd,
        })
    }
}

impl Controller for PdController {
    type Error = SimError;

    fn state_dim(&self) -> usize {
        2 * self.target.len()
    }

    fn command_dim(&self) -> usize {
        self.target.len()
    }

    fn command(&mut self, state: &[f64], command: &mut [f64]) -> Result<(), SimError> {
        let d = self.target.len();
        if state.len() != 2 * d || command.len() != d {
            return Err(SimError::Dimension {
                what: "PD state / command".into(),
                expected: 2 * d,
                found: state.len(),
            });
        }
        for k in 0..d {
            command[k] = self.kp * (self.target[k] - state[k]) - self.kd * state[d + k];
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::{Arm, DEFAULT_DT};
    use crate::world::barrett_hand;

    fn world(q0: Vector7, tool: Vector3<f64>) -> World {
        let mut model = ArmModel::wam7();
        model.tool = tool;
        let arm = Arm::new(model, q0, DEFAULT_DT).unwrap();
        World::new(arm, barrett_hand(), 5).unwrap()
    }

    #[test]
    fn operational_space_gives_the_commanded_tool_acceleration() {
        let mut model = ArmModel::wam7();
        model.tool = Vector3::new(0.0, 0.0, 0.12);
        model.set_payload(barrett_hand()).unwrap();
        let q = Vector7::from([0.2, 0.5, -0.3, 1.6, 0.4, -0.5, 0.3]);
        let qd = Vector7::from([0.3, -0.2, 0.1, 0.4, -0.5, 0.2, 0.6]);
        let xdd = Vector3::new(0.5, -1.0, 2.0);
        let tau = operational_space(&model, &q, &qd, &xdd, &Vector7::repeat(0.7)).unwrap();
        let qdd = crate::dynamics::forward_dynamics(&model, &q, &qd, &tau).unwrap();
        let fr = Frames::new(&model, &q);
        let acc = fr.jacobian(&model).fixed_rows::<3>(0) * qdd + fr.bias_acceleration(&model, &qd);
        assert!((acc - xdd).norm() < 1e-8, "{acc} vs {xdd}");
    }

    #[test]
    fn joint_space_pd_reaches_its_target_and_holds_the_rest() {
        let q0 = Vector7::from([0.0, 0.6, 0.0, 1.7, 0.0, -0.7, 0.0]);
        let mut w = world(q0, Vector3::zeros());
        let tracker = Tracker::new(Space::Joint(vec![5, 6]), 0.04, DEFAULT_DT, q0).unwrap();
        let mut pd = PdController::new(&[-0.5, 1.0], 25.0, 10.0).unwrap();
        let trace = run_closed_loop(&mut w, &tracker, &mut pd, 100).unwrap();
        assert_eq!(trace.state.len(), 100);
        let q = w.arm().q();
        assert!(
            (q[5] + 0.5).abs() < 0.01 && (q[6] - 1.0).abs() < 0.01,
            "{q}"
        );
        for j in 0..5 {
            assert!(
                (q[j] - q0[j]).abs() < 1e-3,
                "joint {j} drifted: {}",
                q[j] - q0[j]
            );
        }
        assert!((w.time() - 4.0).abs() < 1e-9);
    }

    #[test]
    fn task_space_pd_moves_the_tool_point() {
        let q0 = Vector7::from([0.0, 0.5, 0.0, 1.8, 0.0, -0.7, 0.0]);
        let tool = Vector3::new(0.0, 0.0, 0.12);
        let mut w = world(q0, tool);
        let start = Frames::new(w.arm().model(), &q0).tool(w.arm().model());
        let goal = start + Vector3::new(0.1, 0.15, 0.05);
        let tracker = Tracker::new(Space::Task, 0.04, DEFAULT_DT, q0).unwrap();
        let mut pd = PdController::new(goal.as_slice(), 16.0, 8.0).unwrap();
        run_closed_loop(&mut w, &tracker, &mut pd, 100).unwrap();
        let end = Frames::new(w.arm().model(), w.arm().q()).tool(w.arm().model());
        assert!((end - goal).norm() < 2e-3, "{}", (end - goal).norm());
    }

    #[test]
    fn mismatched_controllers_and_rates_are_refused() {
        let q0 = Vector7::from([0.0, 0.6, 0.0, 1.7, 0.0, -0.7, 0.0]);
        assert!(Tracker::new(Space::Task, 0.041, DEFAULT_DT, q0).is_err());
        assert!(Tracker::new(Space::Joint(vec![7]), 0.04, DEFAULT_DT, q0).is_err());
        assert!(Tracker::new(Space::Joint(vec![2, 2]), 0.04, DEFAULT_DT, q0).is_err());
        let mut w = world(q0, Vector3::zeros());
        let tracker = Tracker::new(Space::Task, 0.04, DEFAULT_DT, q0).unwrap();
        let mut pd = PdController::new(&[0.0, 0.0], 1.0, 1.0).unwrap();
        assert!(run_closed_loop(&mut w, &tracker, &mut pd, 1).is_err());
        assert!(tracker
            .torque(w.arm().model(), &q0, &q0, &[f64::NAN, 0.0, 0.0])
            .is_err());
    }

    #[test]
    fn a_nan_command_never_reaches_the_arm_and_nan_readings_are_held_over() {
        use crate::faults::{FaultSchedule, FaultWindow, SensorFault};
        let q0 = Vector7::from([0.0, 0.6, 0.0, 1.7, 0.0, -0.73, 0.4]);
        let mut w = world(q0, Vector3::zeros());
        let tracker = Tracker::new(Space::Joint(vec![5, 6]), 0.04, DEFAULT_DT, q0).unwrap();
        for nu in [[f64::NAN, 0.0], [0.0, f64::INFINITY]] {
            assert!(tracker.advance(&mut w, &nu).is_err());
            assert_eq!((w.time(), *w.arm().q()), (0.0, q0), "the arm did not move");
        }
        let nan = FaultWindow {
            fault: SensorFault::JointNan,
            start: 0.01,
            end: 0.05,
        };
        w.set_faults(FaultSchedule::new(vec![nan]).unwrap());
        let mut saw_nan = false;
        for _ in 0..5 {
            tracker.advance(&mut w, &[0.0, 0.0]).unwrap();
            saw_nan |= w.time() < 0.05 && w.measured().0[0].is_nan();
            assert!(w.measured_finite().0.iter().all(|v| v.is_finite()));
        }
        assert!(w.measured().0.iter().all(|v| v.is_finite()));
        assert!(
            (w.arm().q() - q0).norm() < 1e-3,
            "held still through the NaN readings"
        );
        assert!(saw_nan);
    }
}
