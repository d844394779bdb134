//! The simulated scene: the arm with its hand, its sensors, and optionally a
//! bottle in the hand or a human partner handing over an object. One call
//! of [`World::step`] advances everything by one integration step.

use gauss::Rng;
use nalgebra::Vector3;

use crate::arm::{Arm, StepReport};
use crate::bottle::Bottle;
use crate::error::SimError;
use crate::faults::{FaultSchedule, SensorFault};
use crate::human::{HandPhase, Human};
use crate::kinematics::Frames;
use crate::sensors::{ForceTorqueSensor, JointSensor, MotionCapture, Wrench};
use crate::wam::{RigidBody, Vector7, NJ};

/// The BarrettHand BH8-280 as a payload in frame 7: about 1.2 kg (Barrett's
/// datasheet gives 1.18 kg), a 0.045 m x 0.12 m cylinder along z_7 with its
/// centre 0.06 m out of the tool plate.
pub fn barrett_hand() -> RigidBody {
    RigidBody::cylinder(
        1.18,
        0.045,
        0.12,
        Vector3::z(),
        Vector3::new(0.0, 0.0, 0.06),
    )
}

/// The arm, its sensors, and what it interacts with.
#[derive(Debug, Clone)]
pub struct World {
    arm: Arm,
    joint_sensor: JointSensor,
    ft_sensor: ForceTorqueSensor,
    mocap: MotionCapture,
    hand: RigidBody,
    bottle: Option<Bottle>,
    human: Option<Human>,
    object: RigidBody,
    holding_object: bool,
    rng: Rng,
    q_meas: Vector7,
    qd_meas: Vector7,
    q_valid: Vector7,
    qd_valid: Vector7,
    faults: FaultSchedule,
}

impl World {
    /// A world around `arm` with the WAM's joint sensor, a wrist force-torque
    /// sensor and an OptiTrack-like motion capture; sensor noise drawn from
    /// a generator seeded by `seed`. The arm's payload becomes `hand`.
    ///
    /// # Errors
    /// A `hand` body that is not physical.
    pub fn new(mut arm: Arm, hand: RigidBody, seed: u64) -> Result<Self, SimError> {
        arm.set_payload(hand)?;
        let mut rng = Rng::new(seed);
        let joint_sensor = JointSensor::wam();
        let (q_meas, qd_meas) = joint_sensor.read(&arm, &mut rng);
        Ok(World {
            arm,
            joint_sensor,
            ft_sensor: ForceTorqueSensor::wrist(),
            mocap: MotionCapture::optitrack(),
            hand,
            bottle: None,
            human: None,
            object: RigidBody::zero(),
            holding_object: false,
            rng,
            q_meas,
            qd_meas,
            q_valid: q_meas,
            qd_valid: qd_meas,
            faults: FaultSchedule::none(),
        })
    }

    /// Injects the sensor faults of `faults` from now on (by simulated
    /// time): NaN joint readings, wrist force spikes, and motion-capture
    /// faults of the partner's hand.
    pub fn set_faults(&mut self, faults: FaultSchedule) {
        self.faults = faults;
    }

    /// The fault schedule.
    pub fn faults(&self) -> &FaultSchedule {
        &self.faults
    }

    /// Replaces the joint sensor.
    pub fn set_joint_sensor(&mut self, sensor: JointSensor) {
        self.joint_sensor = sensor;
    }

    /// Replaces the motion-capture system.
    pub fn set_motion_capture(&mut self, mocap: MotionCapture) {
        self.mocap = mocap;
    }

    /// Puts `bottle` in the hand (or takes it out with `None`).
    pub fn set_bottle(&mut self, bottle: Option<Bottle>) {
        self.bottle = bottle;
        self.refresh_payload();
    }

    /// Adds a partner who hands over `object` (a body in frame 7 once grasped).
    ///
    /// # Errors
    /// An `object` body that is not physical.
    pub fn set_human(&mut self, human: Human, object: RigidBody) -> Result<(), SimError> {
        self.object = RigidBody::new(object.mass, object.com, object.inertia)?;
        self.human = Some(human);
        self.holding_object = false;
        Ok(())
    }

    fn refresh_payload(&mut self) {
        let mut p = self.hand;
        if let Some(b) = &self.bottle {
            p = p.combine(&b.body());
        }
        if self.holding_object {
            p = p.combine(&self.object);
        }
        self.arm.set_payload_trusted(p);
    }

    /// The arm (true state).
    pub fn arm(&self) -> &Arm {
        &self.arm
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.arm.time()
    }

    /// The joint sensor's latest `(q, qd)` reading (NaN under a
    /// [`SensorFault::JointNan`]).
    pub fn measured(&self) -> (&Vector7, &Vector7) {
        (&self.q_meas, &self.qd_meas)
    }

    /// The latest finite joint reading: [`World::measured`] held over NaN
    /// readings (what the low-level torque loop uses).
    pub fn measured_finite(&self) -> (&Vector7, &Vector7) {
        (&self.q_valid, &self.qd_valid)
    }

    /// The bottle in the hand, if any.
    pub fn bottle(&self) -> Option<&Bottle> {
        self.bottle.as_ref()
    }

    /// The partner, if any.
    pub fn human(&self) -> Option<&Human> {
        self.human.as_ref()
    }

    /// Whether the robot holds the handed-over object.
    pub fn holding_object(&self) -> bool {
        self.holding_object
    }

    /// The partner's hand as last seen by motion capture (held over drops).
    pub fn hand_measured(&self) -> Option<Vector3<f64>> {
        self.mocap.latest()
    }

    /// The motion-capture system (frame counts).
    pub fn motion_capture(&self) -> &MotionCapture {
        &self.mocap
    }

    /// A reading of the wrist force-torque sensor (frame 7).
    ///
    /// # Errors
    /// See [`Arm::qdd`].
    pub fn read_wrench(&mut self) -> Result<Wrench, SimError> {
        let mut w = self.ft_sensor.read(&self.arm, &mut self.rng)?;
        w.force.z += self.faults.force_spike(self.arm.time());
        Ok(w)
    }

    /// The vertical force (base z, up) of a fresh force-torque reading (N).
    ///
    /// # Errors
    /// See [`Arm::qdd`].
    pub fn read_vertical_force(&mut self) -> Result<f64, SimError> {
        let w = self.read_wrench()?;
        Ok(ForceTorqueSensor::vertical_force(&self.arm, &w))
    }

    /// Tares the force-torque sensor with the given (mean) reading.
    pub fn tare_force_sensor(&mut self, reading: &Wrench) {
        self.ft_sensor.tare(reading);
    }

    /// Advances one integration step with joint torques `tau`: the arm, then
    /// the liquid flow and the payload, the partner, motion capture and the
    /// joint sensor.
    ///
    /// # Errors
    /// See [`Arm::step`].
    pub fn step(&mut self, tau: &Vector7) -> Result<StepReport, SimError> {
        let report = self.arm.step(tau)?;
        let model = self.arm.model();
        let frames = Frames::new(model, self.arm.q());
        let ee = frames.tool(model);
        let t = self.arm.time();
        let mut payload_changed = false;
        if let Some(b) = &mut self.bottle {
            let tilt = b.tilt(&frames.rot[NJ]);
            payload_changed |= b.pour(tilt, self.arm.dt()) > 0.0;
        }
        if let Some(h) = &mut self.human {
            let phase = h.update(t, &ee)?;
            if phase == HandPhase::Released && !self.holding_object {
                self.holding_object = true;
                payload_changed = true;
            }
            let truth = *h.position();
            self.mocap
                .update_with(t, &truth, &mut self.rng, &self.faults)?;
        }
        if payload_changed {
            self.refresh_payload();
        }
        let (q, qd) = self.joint_sensor.read(&self.arm, &mut self.rng);
        if self.faults.is_active(t, SensorFault::JointNan) {
            self.q_meas = Vector7::repeat(f64::NAN);
            self.qd_meas = Vector7::repeat(f64::NAN);
        } else {
            (self.q_meas, self.qd_meas) = (q, qd);
            (self.q_valid, self.qd_valid) = (q, qd);
        }
        Ok(report)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::DEFAULT_DT;
    use crate::control::{Space, Tracker};
    use crate::human::{HumanSpec, Speed};
    use crate::wam::ArmModel;

    /// One model step of a tool-point velocity damper.
    fn damp(world: &mut World, tracker: &Tracker) {
        let mut state = [0.0; 6];
        let (q, qd) = (*world.measured().0, *world.measured().1);
        tracker
            .state(world.arm().model(), &q, &qd, &mut state)
            .unwrap();
        let nu: Vec<f64> = (0..3).map(|i| -10.0 * state[3 + i]).collect();
        tracker.advance(world, &nu).unwrap();
    }

    #[test]
    fn proactive_handover_waits_then_passes_the_object() {
        let q0 = Vector7::from([0.3, 0.3, 0.0, 2.0, 0.0, -0.6, 0.0]);
        let mut model = ArmModel::wam7();
        model.tool = Vector3::new(0.0, 0.0, 0.12);
        let arm = Arm::new(model, q0, DEFAULT_DT).unwrap();
        let mut world = World::new(arm, barrett_hand(), 9).unwrap();
        let spec = HumanSpec {
            stop: Some(crate::human::Stop {
                at: 0.5,
                resumes: true,
            }),
            ..HumanSpec::default()
        };
        let human = Human::new(spec, Speed::Fast, &mut Rng::new(9)).unwrap();
        let object =
            RigidBody::cylinder(0.3, 0.01, 0.2, Vector3::x(), Vector3::new(0.0, 0.0, 0.12));
        world.set_human(human, object).unwrap();
        let tracker = Tracker::new(Space::Task, 0.04, DEFAULT_DT, q0).unwrap();
        let mut state = [0.0; 6];
        let mut waited = 0;
        // Robot holds still for 3 s: the partner stops mid-way and waits.
        for _ in 0..75 {
            damp(&mut world, &tracker);
            waited += usize::from(world.human().unwrap().phase() == HandPhase::Waiting);
        }
        assert!(waited > 40, "the partner must wait: {waited}");
        let f_before = world.read_vertical_force().unwrap();
        // Robot moves toward the seen hand: the partner resumes, the object passes.
        for _ in 0..150 {
            let (q, qd) = (*world.measured().0, *world.measured().1);
            tracker
                .state(world.arm().model(), &q, &qd, &mut state)
                .unwrap();
            let hand = world.hand_measured().unwrap();
            let nu: Vec<f64> = (0..3)
                .map(|i| 16.0 * (hand[i] - state[i]) - 8.0 * state[3 + i])
                .collect();
            tracker.advance(&mut world, &nu).unwrap();
            if world.holding_object() {
                break;
            }
        }
        assert!(world.holding_object());
        // Let the arm settle, then the wrist feels the object's weight.
        for _ in 0..25 {
            damp(&mut world, &tracker);
        }
        let f_after: f64 = (0..50)
            .map(|_| world.read_vertical_force().unwrap())
            .sum::<f64>()
            / 50.0;
        assert!(
            (f_after - f_before - 0.3 * 9.81).abs() < 0.3,
            "{f_before} -> {f_after}"
        );
    }
}
