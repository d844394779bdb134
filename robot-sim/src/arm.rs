//! The simulated arm: state, torque saturation, fourth-order Runge-Kutta
//! integration of the forward dynamics, and joint-limit stops.

use crate::dynamics::{cholesky, inverse_dynamics_trig, mass_matrix_with};
use crate::error::{all_finite, positive, SimError};
use crate::kinematics::{Frames, Trig};
use crate::wam::{ArmModel, Vector7, NJ};

/// The default integration step: 500 Hz, the WAM's control rate.
pub const DEFAULT_DT: f64 = 0.002;

/// What happened during one integration step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepReport {
    /// Joints whose commanded torque was clipped to the torque limit (bit j).
    pub saturated: u8,
    /// Joints stopped at a joint limit during this step (bit j).
    pub at_limit: u8,
}

/// A simulated arm: its model and its state `(q, qd)` at time `t`.
///
/// Integration: classical RK4 on `(q, qd)` with the torque held over the step
/// (zero-order hold), at `dt` (default 2 ms = 500 Hz). Joint limits are hard
/// inelastic stops: after a step, a joint beyond its limit is put back on it
/// and its velocity into the limit is zeroed. Torques are clipped to
/// `model.tau_max` before integration.
#[derive(Debug, Clone)]
pub struct Arm {
    model: ArmModel,
    q: Vector7,
    qd: Vector7,
    /// The saturated torques of the last step (`None` before the first:
    /// the arm is at rest).
    tau: Option<Vector7>,
    t: f64,
    dt: f64,
}

impl Arm {
    /// An arm at rest at `q0`, integrated at step `dt` (s).
    ///
    /// # Errors
    /// An invalid model, a non-finite `q0`, `q0` outside the joint limits, or
    /// `dt` not in (0, 0.01] (slower than 100 Hz is refused).
    pub fn new(model: ArmModel, q0: Vector7, dt: f64) -> Result<Self, SimError> {
        model.validate()?;
        positive("dt", dt)?;
        if dt > 0.01 {
            return Err(SimError::OutOfRange {
                what: "dt".into(),
                value: dt,
                range: "(0, 0.01]",
            });
        }
        all_finite("q0", q0.iter())?;
        for j in 0..NJ {
            if q0[j] < model.q_min[j] || q0[j] > model.q_max[j] {
                return Err(SimError::OutOfRange {
                    what: format!("q0[{j}]"),
                    value: q0[j],
                    range: "[q_min, q_max] of the model",
                });
            }
        }
        Ok(Arm {
            model,
            q: q0,
            qd: Vector7::zeros(),
            tau: None,
            t: 0.0,
            dt,
        })
    }

    /// The model.
    pub fn model(&self) -> &ArmModel {
        &self.model
    }

    /// Sets the payload of link 7 (hand, sensor, carried object).
    ///
    /// # Errors
    /// See [`ArmModel::set_payload`].
    pub fn set_payload(&mut self, payload: crate::RigidBody) -> Result<(), SimError> {
        self.model.set_payload(payload)
    }

    pub(crate) fn set_payload_trusted(&mut self, payload: crate::RigidBody) {
        self.model.set_payload_trusted(payload);
    }

    /// Joint angles (rad).
    pub fn q(&self) -> &Vector7 {
        &self.q
    }

    /// Joint velocities (rad/s).
    pub fn qd(&self) -> &Vector7 {
        &self.qd
    }

    /// Joint accelerations (rad/s^2) at the present state under the last
    /// step's torques (zero before the first step), computed when asked.
    ///
    /// # Errors
    /// A mass matrix without Cholesky factor.
    pub fn qdd(&self) -> Result<Vector7, SimError> {
        match &self.tau {
            Some(tau) => self.accel(&self.q, &self.qd, tau),
            None => Ok(Vector7::zeros()),
        }
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The integration step (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Sets the velocity (e.g. to start a free-motion experiment).
    ///
    /// # Errors
    /// A non-finite entry.
    pub fn set_velocity(&mut self, qd: Vector7) -> Result<(), SimError> {
        all_finite("qd", qd.iter())?;
        self.qd = qd;
        Ok(())
    }

    /// Joint accelerations for torques already saturated.
    fn accel(&self, q: &Vector7, qd: &Vector7, tau: &Vector7) -> Result<Vector7, SimError> {
        let trig = Trig::new(&self.model, q);
        let bias = inverse_dynamics_trig(&self.model, &trig, qd, &Vector7::zeros(), true)
            + self.model.friction * qd;
        let chol = cholesky(
            mass_matrix_with(&self.model, &Frames::with_trig(&self.model, &trig)),
            self.t,
        )?;
        Ok(chol.solve(&(tau - bias)))
    }

    /// Advances by one step `dt` with joint torques `tau` (N m).
    ///
    /// # Errors
    /// A non-finite torque, a mass matrix without Cholesky factor, or a
    /// non-finite state after the step ([`SimError::Diverged`]).
    pub fn step(&mut self, tau: &Vector7) -> Result<StepReport, SimError> {
        all_finite("tau", tau.iter())?;
        let mut report = StepReport::default();
        let mut tau_s = *tau;
        for j in 0..NJ {
            let lim = self.model.tau_max[j];
            if tau_s[j].abs() > lim {
                tau_s[j] = tau_s[j].clamp(-lim, lim);
                report.saturated |= 1 << j;
            }
        }
        let h = self.dt;
        let (q, qd) = (self.q, self.qd);
        let a1 = self.accel(&q, &qd, &tau_s)?;
        let (q2, v2) = (q + qd * (h / 2.0), qd + a1 * (h / 2.0));
        let a2 = self.accel(&q2, &v2, &tau_s)?;
        let (q3, v3) = (q + v2 * (h / 2.0), qd + a2 * (h / 2.0));
        let a3 = self.accel(&q3, &v3, &tau_s)?;
        let (q4, v4) = (q + v3 * h, qd + a3 * h);
        let a4 = self.accel(&q4, &v4, &tau_s)?;
        let mut q_new = q + (qd + v2 * 2.0 + v3 * 2.0 + v4) * (h / 6.0);
        let mut qd_new = qd + (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (h / 6.0);
        for j in 0..NJ {
            if !(q_new[j].is_finite() && qd_new[j].is_finite()) {
                return Err(SimError::Diverged {
                    t: self.t + h,
                    joint: j,
                });
            }
            if q_new[j] < self.model.q_min[j] {
                q_new[j] = self.model.q_min[j];
                qd_new[j] = qd_new[j].max(0.0);
                report.at_limit |= 1 << j;
            } else if q_new[j] > self.model.q_max[j] {
                q_new[j] = self.model.q_max[j];
                qd_new[j] = qd_new[j].min(0.0);
                report.at_limit |= 1 << j;
            }
        }
        self.q = q_new;
        self.qd = qd_new;
        self.t += h;
        self.tau = Some(tau_s);
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{energy, gravity_torques};
    use proptest::prelude::*;

    fn free_model() -> ArmModel {
        let mut m = ArmModel::wam7();
        m.friction = crate::Matrix7::zeros();
        m.q_min = Vector7::repeat(-1e3);
        m.q_max = Vector7::repeat(1e3);
        m
    }

    fn start() -> (Vector7, Vector7) {
        (
            Vector7::from([0.3, 0.8, -0.4, 1.2, 0.5, -0.6, 0.2]),
            Vector7::from([0.5, -0.3, 0.8, 0.2, -1.0, 0.7, 1.5]),
        )
    }

    #[test]
    fn energy_is_conserved_without_friction_and_torque() {
        let (q0, qd0) = start();
        let mut arm = Arm::new(free_model(), q0, DEFAULT_DT).unwrap();
        arm.set_velocity(qd0).unwrap();
        let e0 = energy(arm.model(), arm.q(), arm.qd()).unwrap();
        let mut max_dev: f64 = 0.0;
        let mut travel: f64 = 0.0;
        for _ in 0..1000 {
            arm.step(&Vector7::zeros()).unwrap();
            max_dev = max_dev.max((energy(arm.model(), arm.q(), arm.qd()).unwrap() - e0).abs());
            travel = travel.max((arm.q() - q0).norm());
        }
        // The arm falls and swings through large angles, yet RK4 at 500 Hz
        // keeps the energy to well under a millijoule.
        assert!(travel > 1.0, "the arm must really move: {travel}");
        assert!(max_dev < 1e-4, "energy drift {max_dev} J");
    }

    #[test]
    fn energy_decreases_with_friction() {
        let (q0, qd0) = start();
        let mut m = free_model();
        m.friction = ArmModel::wam7().friction;
        let mut arm = Arm::new(m, q0, DEFAULT_DT).unwrap();
        arm.set_velocity(qd0).unwrap();
        let mut e_prev = energy(arm.model(), arm.q(), arm.qd()).unwrap();
        let e0 = e_prev;
        for _ in 0..1000 {
            arm.step(&Vector7::zeros()).unwrap();
            let e = energy(arm.model(), arm.q(), arm.qd()).unwrap();
            assert!(e <= e_prev + 1e-7, "energy rose: {e_prev} -> {e}");
            e_prev = e;
        }
        assert!(
            e_prev < e0 - 1.0,
            "friction must dissipate: {e0} -> {e_prev}"
        );
    }

    #[test]
    fn torques_are_saturated_and_limits_stop_the_joints() {
        let q0 = Vector7::from([0.0, 1.9, 0.0, 1.0, 0.0, 0.0, 0.0]);
        let mut arm = Arm::new(ArmModel::wam7(), q0, DEFAULT_DT).unwrap();
        let mut tau = Vector7::zeros();
        tau[1] = 1e3; // far above J2's limit, pushes J2 into its upper stop
        let mut saturated = false;
        let mut stopped = false;
        for _ in 0..500 {
            let r = arm.step(&tau).unwrap();
            saturated |= r.saturated & 0b10 != 0;
            stopped |= r.at_limit & 0b10 != 0;
            assert!(arm.q()[1] <= arm.model().q_max[1]);
        }
        assert!(saturated && stopped);
        assert!(arm.step(&Vector7::repeat(f64::NAN)).is_err());
    }

    #[test]
    fn bad_construction_is_refused() {
        let m = ArmModel::wam7();
        assert!(Arm::new(m.clone(), Vector7::zeros(), 0.0).is_err());
        assert!(Arm::new(m.clone(), Vector7::zeros(), -1.0).is_err());
        assert!(Arm::new(m.clone(), Vector7::zeros(), 0.5).is_err());
        assert!(Arm::new(m.clone(), Vector7::repeat(10.0), 0.002).is_err());
        let mut bad = m;
        bad.links[2].mass = -1.0;
        assert!(Arm::new(bad, Vector7::zeros(), 0.002).is_err());
    }

    fn q_in_limits() -> impl Strategy<Value = Vector7> {
        let m = ArmModel::wam7();
        proptest::collection::vec(0.02f64..0.98, NJ).prop_map(move |u| {
            Vector7::from_fn(|j, _| m.q_min[j] + u[j] * (m.q_max[j] - m.q_min[j]))
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(32))]

        #[test]
        fn gravity_compensation_holds_any_pose_still(q0 in q_in_limits()) {
            let mut arm = Arm::new(ArmModel::wam7(), q0, DEFAULT_DT).unwrap();
            for _ in 0..250 {
                let tau = gravity_torques(arm.model(), arm.q()).unwrap();
                arm.step(&tau).unwrap();
            }
            prop_assert!((arm.q() - q0).norm() < 1e-9, "drift {}", (arm.q() - q0).norm());
        }
    }
}
