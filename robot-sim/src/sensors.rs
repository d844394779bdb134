//! Sensors with noise: joint encoders, a wrist force-torque sensor, and a
//! 30 Hz motion-capture system tracking the partner's hand.

use gauss::Rng;
use nalgebra::Vector3;

use crate::arm::Arm;
use crate::error::{finite, non_negative, positive, SimError};
use crate::faults::{FaultSchedule, SensorFault};
use crate::kinematics::{link_motions, Frames, Trig};
use crate::wam::{Vector7, NJ};

fn noise3(rng: &mut Rng, std: f64) -> Vector3<f64> {
    Vector3::new(rng.normal(), rng.normal(), rng.normal()) * std
}

/// Joint encoders and the velocity estimate, with white Gaussian noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointSensor {
    /// Standard deviation of the angle reading (rad).
    pub position_std: f64,
    /// Standard deviation of the velocity estimate (rad/s).
    pub velocity_std: f64,
}

impl JointSensor {
    /// The WAM's encoders: 4096 counts per motor turn through 14.9-42:1
    /// transmissions, i.e. 4e-5 to 1e-4 rad per count; velocity by filtered
    /// differences. Noise 5e-5 rad and 3e-3 rad/s.
    pub fn wam() -> Self {
        JointSensor {
            position_std: 5e-5,
            velocity_std: 3e-3,
        }
    }

    /// A sensor with the given noise levels.
    ///
    /// # Errors
    /// Negative or non-finite standard deviations.
    pub fn new(position_std: f64, velocity_std: f64) -> Result<Self, SimError> {
        non_negative("position_std", position_std)?;
        non_negative("velocity_std", velocity_std)?;
        Ok(JointSensor {
            position_std,
            velocity_std,
        })
    }

    /// Noisy `(q, qd)` of `arm`.
    pub fn read(&self, arm: &Arm, rng: &mut Rng) -> (Vector7, Vector7) {
        let q = arm.q() + Vector7::from_fn(|_, _| rng.normal() * self.position_std);
        let qd = arm.qd() + Vector7::from_fn(|_, _| rng.normal() * self.velocity_std);
        (q, qd)
    }
}

/// A force (N) and a torque (N m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wrench {
    /// Force.
    pub force: Vector3<f64>,
    /// Torque (about the sensor origin).
    pub torque: Vector3<f64>,
}

impl Wrench {
    /// The zero wrench.
    pub fn zero() -> Self {
        Wrench {
            force: Vector3::zeros(),
            torque: Vector3::zeros(),
        }
    }
}

/// A 6-axis force-torque sensor between the wrist's tool plate (frame 7) and
/// the payload (hand and held object).
///
/// It reads the wrench that it applies to the payload, in frame 7: at rest,
/// the force is the payload's weight pointing up. Readings are the true
/// wrench minus the tare bias plus white noise.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceTorqueSensor {
    /// Force noise (N), per axis.
    pub force_std: f64,
    /// Torque noise (N m), per axis.
    pub torque_std: f64,
    bias: Wrench,
}

impl ForceTorqueSensor {
    /// An ATI-class wrist sensor: 0.05 N and 0.003 N m noise, not tared.
    pub fn wrist() -> Self {
        ForceTorqueSensor {
            force_std: 0.05,
            torque_std: 0.003,
            bias: Wrench::zero(),
        }
    }

    /// The noise-free wrench that supports the payload of `arm`, in frame 7,
    /// from the arm's current motion (Newton-Euler on the payload).
    ///
    /// # Errors
    /// See [`Arm::qdd`].
    pub fn true_wrench(arm: &Arm) -> Result<Wrench, SimError> {
        let model = arm.model();
        let motion = link_motions(
            model,
            &Trig::new(model, arm.q()),
            arm.qd(),
            &arm.qdd()?,
            -model.gravity,
        )[NJ - 1];
        let p = model.payload();
        let (w, wd) = (motion.w, motion.wd);
        let ac = motion.a + wd.cross(&p.com) + w.cross(&w.cross(&p.com));
        let force = ac * p.mass;
        let torque = p.inertia * wd + w.cross(&(p.inertia * w)) + p.com.cross(&force);
        Ok(Wrench { force, torque })
    }

    /// A noisy, tared reading (frame 7).
    ///
    /// # Errors
    /// See [`Arm::qdd`].
    pub fn read(&self, arm: &Arm, rng: &mut Rng) -> Result<Wrench, SimError> {
        let w = Self::true_wrench(arm)?;
        Ok(Wrench {
            force: w.force - self.bias.force + noise3(rng, self.force_std),
            torque: w.torque - self.bias.torque + noise3(rng, self.torque_std),
        })
    }

    /// Sets the bias subtracted from every later reading (e.g. the mean of
    /// readings with the bare hand), added to the present bias.
    pub fn tare(&mut self, reading: &Wrench) {
        self.bias.force += reading.force;
        self.bias.torque += reading.torque;
    }

    /// The vertical component (base frame z, up) of a reading's force.
    pub fn vertical_force(arm: &Arm, reading: &Wrench) -> f64 {
        let fr = Frames::new(arm.model(), arm.q());
        (fr.rot[NJ] * reading.force).z
    }
}

/// One motion-capture frame: its time and, unless the marker was occluded,
/// the measured position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MocapFrame {
    /// Frame time (s).
    pub t: f64,
    /// Measured position, `None` when the sample was dropped.
    pub position: Option<Vector3<f64>>,
}

/// The state of the hand as motion capture last gave it, for a consumer
/// that must tell fresh readings from faults.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MocapReading {
    /// The last frame carried a position that differs from the one before
    /// (it may hold NaN under a fault).
    Fresh(Vector3<f64>),
    /// The last frame repeated the previous position bit for bit (a frozen
    /// frame; real frames carry noise and never repeat exactly).
    Repeated(Vector3<f64>),
    /// The last frame was dropped, or none came yet.
    Dropped,
}

/// A marker-based motion-capture system (the paper's OptiTrack at 30 fps).
///
/// Frames come at a fixed rate; each carries the true position plus white
/// noise, or is dropped. Drops come in short bursts (occlusions): after a
/// drop the next frame is dropped with probability `burst`.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionCapture {
    rate: f64,
    noise_std: f64,
    drop_prob: f64,
    burst: f64,
    next_t: f64,
    dropped_last: bool,
    latest: Option<Vector3<f64>>,
    reading: MocapReading,
    dropped: usize,
    frames: usize,
}

impl MotionCapture {
    /// 30 Hz, 0.5 mm noise, 3 % of frames dropped, bursts continue with 40 %.
    pub fn optitrack() -> Self {
        MotionCapture {
            rate: 30.0,
            noise_std: 5e-4,
            drop_prob: 0.03,
            burst: 0.4,
            next_t: 0.0,
            dropped_last: false,
            latest: None,
            reading: MocapReading::Dropped,
            dropped: 0,
            frames: 0,
        }
    }

    /// A system with the given frame rate (Hz), noise (m) and drop
    /// probabilities.
    ///
    /// # Errors
    /// A rate not in (0, 10000], negative noise, probabilities outside [0, 1).
    pub fn new(rate: f64, noise_std: f64, drop_prob: f64, burst: f64) -> Result<Self, SimError> {
        positive("mocap rate", rate)?;
        if rate > 1e4 {
            return Err(SimError::OutOfRange {
                what: "mocap rate".into(),
                value: rate,
                range: "(0, 10000]",
            });
        }
        non_negative("mocap noise_std", noise_std)?;
        for (what, p) in [("mocap drop_prob", drop_prob), ("mocap burst", burst)] {
            finite(what, p)?;
            if !(0.0..1.0).contains(&p) {
                return Err(SimError::OutOfRange {
                    what: what.into(),
                    value: p,
                    range: "[0, 1)",
                });
            }
        }
        Ok(MotionCapture {
            rate,
            noise_std,
            drop_prob,
            burst,
            ..MotionCapture::optitrack()
        })
    }

    /// The frame due at time `t`, if one is (at most one per call; call at
    /// least at the frame rate). `truth` is the marker's true position.
    ///
    /// # Errors
    /// A non-finite `t` or `truth`.
    pub fn update(
        &mut self,
        t: f64,
        truth: &Vector3<f64>,
        rng: &mut Rng,
    ) -> Result<Option<MocapFrame>, SimError> {
        self.update_with(t, truth, rng, &FaultSchedule::none())
    }

    /// [`MotionCapture::update`] under the faults of `faults` active at the
    /// frame's time: a drop gives no position, a freeze repeats the last
    /// position received, a NaN fault gives a NaN position.
    ///
    /// # Errors
    /// A non-finite `t` or `truth`.
    pub fn update_with(
        &mut self,
        t: f64,
        truth: &Vector3<f64>,
        rng: &mut Rng,
        faults: &FaultSchedule,
    ) -> Result<Option<MocapFrame>, SimError> {
        finite("mocap t", t)?;
        crate::error::all_finite("mocap truth", truth.iter())?;
        if t + 1e-12 < self.next_t {
            return Ok(None);
        }
        let frame_t = self.next_t;
        self.next_t += 1.0 / self.rate;
        self.frames += 1;
        let p_drop = if self.dropped_last {
            self.burst
        } else {
            self.drop_prob
        };
        self.dropped_last = rng.uniform() < p_drop;
        let mut position = if self.dropped_last {
            None
        } else {
            Some(truth + noise3(rng, self.noise_std))
        };
        if faults.is_active(frame_t, SensorFault::MocapDrop) {
            position = None;
        } else if faults.is_active(frame_t, SensorFault::MocapFreeze) && self.latest.is_some() {
            position = self.latest;
        } else if faults.is_active(frame_t, SensorFault::MocapNan) {
            position = Some(Vector3::repeat(f64::NAN));
        }
        self.reading = match position {
            None => {
                self.dropped += 1;
                MocapReading::Dropped
            }
            Some(p)
                if self
                    .latest
                    .is_some_and(|l| l.iter().zip(&p).all(|(a, b)| a.to_bits() == b.to_bits())) =>
            {
                MocapReading::Repeated(p)
            }
            Some(p) => MocapReading::Fresh(p),
        };
        if position.is_some() {
            self.latest = position;
        }
        Ok(Some(MocapFrame {
            t: frame_t,
            position,
        }))
    }

    /// The last position received (held over dropped frames).
    pub fn latest(&self) -> Option<Vector3<f64>> {
        self.latest
    }

    /// What the last frame gave.
    pub fn reading(&self) -> MocapReading {
        self.reading
    }

    /// Frames produced and frames dropped so far.
    pub fn counts(&self) -> (usize, usize) {
        (self.frames, self.dropped)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wam::{ArmModel, RigidBody};

    #[test]
    fn force_sensor_reads_the_payload_weight_at_rest() {
        let q = Vector7::from([0.0, 0.6, 0.0, 1.7, 0.0, -0.73, 0.4]);
        let mut arm = Arm::new(ArmModel::wam7(), q, 0.002).unwrap();
        let body = RigidBody::cylinder(1.5, 0.04, 0.2, Vector3::x(), Vector3::new(0.0, 0.0, 0.1));
        arm.set_payload(body).unwrap();
        let w = ForceTorqueSensor::true_wrench(&arm).unwrap();
        let fz = ForceTorqueSensor::vertical_force(&arm, &w);
        assert!((fz - 1.5 * 9.81).abs() < 1e-9, "{fz}");
        // The horizontal components vanish in the base frame.
        let fr = Frames::new(arm.model(), arm.q());
        let f_base = fr.rot[NJ] * w.force;
        assert!(f_base.xy().norm() < 1e-9);
    }

    #[test]
    fn mocap_runs_at_its_rate_and_drops_some_frames() {
        let mut m = MotionCapture::optitrack();
        let mut rng = Rng::new(3);
        let truth = Vector3::new(1.0, 2.0, 3.0);
        let mut frames = 0;
        let mut err: f64 = 0.0;
        for k in 0..50_000 {
            if let Some(f) = m.update(k as f64 * 0.002, &truth, &mut rng).unwrap() {
                frames += 1;
                if let Some(p) = f.position {
                    err = err.max((p - truth).norm());
                }
            }
        }
        // 100 s at 30 Hz.
        assert!((frames as i64 - 3000).abs() <= 1, "{frames}");
        let (_, dropped) = m.counts();
        assert!(dropped > 30 && dropped < 300, "{dropped}");
        assert!(err > 0.0 && err < 5e-3);
        assert!(m.update(f64::NAN, &truth, &mut rng).is_err());
        assert!(MotionCapture::new(0.0, 0.0, 0.0, 0.0).is_err());
        assert!(MotionCapture::new(30.0, 0.0, 1.0, 0.0).is_err());
    }

    #[test]
    fn mocap_faults_drop_freeze_and_poison_frames() {
        use crate::faults::FaultWindow;
        let w = |fault, start, end| FaultWindow { fault, start, end };
        let faults = FaultSchedule::new(vec![
            w(SensorFault::MocapDrop, 1.0, 2.0),
            w(SensorFault::MocapFreeze, 3.0, 3.5),
            w(SensorFault::MocapNan, 4.0, 4.05),
        ])
        .unwrap();
        let mut m = MotionCapture::new(30.0, 1e-3, 0.0, 0.0).unwrap();
        let mut rng = Rng::new(5);
        let truth = Vector3::new(0.5, 0.0, 1.0);
        let mut seen = Vec::new();
        for k in 0..2500 {
            let t = k as f64 * 0.002;
            if let Some(f) = m.update_with(t, &truth, &mut rng, &faults).unwrap() {
                seen.push((f.t, m.reading()));
            }
        }
        for (t, r) in seen {
            let fresh = matches!(r, MocapReading::Fresh(p) if p.iter().all(|v| v.is_finite()));
            match t {
                t if (1.0..2.0).contains(&t) => assert_eq!(r, MocapReading::Dropped, "{t}"),
                t if (3.0..3.5).contains(&t) => {
                    assert!(matches!(r, MocapReading::Repeated(_)), "{t}")
                }
                t if (4.0..4.05).contains(&t) => {
                    assert!(matches!(r, MocapReading::Fresh(p) if p.x.is_nan()), "{t}")
                }
                t => assert!(fresh, "{t} {r:?}"),
            }
        }
    }
}
