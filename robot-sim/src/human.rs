//! The human partner of the handover: the hand brings an object along
//! minimum-jerk paths, may stop mid-way until the robot moves toward it, and
//! lets go of the object once the robot's hand is within grasp distance.

use gauss::Rng;
use nalgebra::Vector3;

use crate::error::{all_finite, finite, non_negative, positive, SimError};

/// The minimum-jerk profile (Flash and Hogan 1985) at normalised time
/// `tau` (clamped to [0, 1]): position `s`, and `ds/dtau`, `d2s/dtau2`.
pub fn min_jerk(tau: f64) -> (f64, f64, f64) {
    let x = tau.clamp(0.0, 1.0);
    let (x2, x3) = (x * x, x * x * x);
    (
        x3 * (10.0 - 15.0 * x + 6.0 * x2),
        30.0 * x2 * (1.0 - x) * (1.0 - x),
        60.0 * x * (1.0 - x) * (1.0 - 2.0 * x),
    )
}

/// The partner's speed level, as in the paper's demonstrations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Speed {
    /// Slow approach.
    Low,
    /// Medium approach.
    Medium,
    /// Fast approach.
    Fast,
}

impl Speed {
    /// All three levels.
    pub const ALL: [Speed; 3] = [Speed::Low, Speed::Medium, Speed::Fast];
}

/// Where the hand goes, how fast, and how the handover happens.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HumanSpec {
    /// Hand position at the start (base frame, m).
    pub start: Vector3<f64>,
    /// The nominal handover location (m).
    pub handover: Vector3<f64>,
    /// Where the hand goes after letting go (m).
    pub rest: Vector3<f64>,
    /// Time the hand rests at `start` before reaching (s).
    pub start_delay: f64,
    /// Reach durations for low, medium and fast (s).
    pub durations: [f64; 3],
    /// Relative standard deviation of the reach duration, per trial.
    pub duration_jitter: f64,
    /// Standard deviation of the handover location, per axis and trial (m).
    pub location_jitter: f64,
    /// The object passes when the end-effector is this close to the hand (m).
    pub grasp_distance: f64,
    /// Stop at this fraction of the way and wait (the proactive scenario).
    pub stop_at: Option<f64>,
    /// While stopped, resume once the end-effector has moved this far
    /// toward the hand (m).
    pub resume_distance: f64,
    /// While reaching or offering, a partner whose hand is this close to
    /// the end-effector (m) moves it into the gripper, as people do when
    /// they hand something over: the robot only has to come near.
    pub meet_distance: f64,
    /// Duration of that last move to the gripper (s).
    pub meet_duration: f64,
    /// Time between letting go and retracting (s).
    pub release_delay: f64,
    /// Duration of the retraction (s).
    pub retract_duration: f64,
}

impl Default for HumanSpec {
    /// A partner standing in front of the robot (base frame at the shoulder,
    /// x forward, z up), reaching in 3.0, 2.0 or 1.2 s.
    fn default() -> Self {
        HumanSpec {
            start: Vector3::new(1.05, -0.35, -0.25),
            handover: Vector3::new(0.72, -0.05, 0.05),
            rest: Vector3::new(1.1, -0.3, -0.3),
            start_delay: 0.4,
            durations: [3.0, 2.0, 1.2],
            duration_jitter: 0.08,
            location_jitter: 0.02,
            grasp_distance: 0.05,
            stop_at: None,
            resume_distance: 0.04,
            meet_distance: 0.12,
            meet_duration: 0.3,
            release_delay: 0.3,
            retract_duration: 1.0,
        }
    }
}

impl HumanSpec {
    fn validate(&self) -> Result<(), SimError> {
        all_finite("human start", self.start.iter())?;
        all_finite("human handover", self.handover.iter())?;
        all_finite("human rest", self.rest.iter())?;
        for (i, d) in self.durations.iter().enumerate() {
            positive(&format!("human durations[{i}]"), *d)?;
        }
        non_negative("human start_delay", self.start_delay)?;
        non_negative("human duration_jitter", self.duration_jitter)?;
        non_negative("human location_jitter", self.location_jitter)?;
        positive("human grasp_distance", self.grasp_distance)?;
        positive("human resume_distance", self.resume_distance)?;
        positive("human meet_distance", self.meet_distance)?;
        positive("human meet_duration", self.meet_duration)?;
        non_negative("human release_delay", self.release_delay)?;
        positive("human retract_duration", self.retract_duration)?;
        if let Some(f) = self.stop_at {
            finite("human stop_at", f)?;
            if !(f > 0.0 && f < 1.0) {
                return Err(SimError::OutOfRange {
                    what: "human stop_at".into(),
                    value: f,
                    range: "(0, 1)",
                });
            }
        }
        Ok(())
    }
}

/// What the hand is doing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HandPhase {
    /// Moving toward the handover location (or the stop point).
    Reaching,
    /// Stopped mid-way, waiting for the robot to move toward it.
    Waiting,
    /// Holding the object out at the handover location.
    Offering,
    /// The object has passed to the robot.
    Released,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Segment {
    t0: f64,
    from: Vector3<f64>,
    to: Vector3<f64>,
    duration: f64,
}

impl Segment {
    fn at(&self, t: f64) -> (Vector3<f64>, Vector3<f64>, bool) {
        let tau = (t - self.t0) / self.duration;
        let (s, ds, _) = min_jerk(tau);
        let d = self.to - self.from;
        (self.from + d * s, d * (ds / self.duration), tau >= 1.0)
    }
}

/// A simulated partner for one trial.
#[derive(Debug, Clone, PartialEq)]
pub struct Human {
    spec: HumanSpec,
    goal: Vector3<f64>,
    reach_duration: f64,
    segment: Segment,
    phase: HandPhase,
    will_stop: bool,
    /// Moving the hand into the gripper (see [`HumanSpec::meet_distance`]).
    meeting: bool,
    ee_at_stop: Vector3<f64>,
    released_at: Option<f64>,
    position: Vector3<f64>,
    velocity: Vector3<f64>,
}

impl Human {
    /// A trial at speed level `speed`; the reach duration and the handover
    /// location are drawn from `rng` around the spec's values.
    ///
    /// # Errors
    /// An invalid spec.
    pub fn new(spec: HumanSpec, speed: Speed, rng: &mut Rng) -> Result<Self, SimError> {
        spec.validate()?;
        let nominal = spec.durations[speed as usize];
        let reach_duration = nominal * (1.0 + spec.duration_jitter * rng.normal()).max(0.5);
        let jitter = Vector3::new(rng.normal(), rng.normal(), rng.normal());
        let goal = spec.handover + jitter * spec.location_jitter;
        let (to, duration) = match spec.stop_at {
            Some(f) => (
                spec.start + (goal - spec.start) * f,
                reach_duration * (0.4 + 0.6 * f),
            ),
            None => (goal, reach_duration),
        };
        Ok(Human {
            spec,
            goal,
            reach_duration,
            segment: Segment {
                t0: spec.start_delay,
                from: spec.start,
                to,
                duration,
            },
            phase: HandPhase::Reaching,
            will_stop: spec.stop_at.is_some(),
            meeting: false,
            ee_at_stop: Vector3::zeros(),
            released_at: None,
            position: spec.start,
            velocity: Vector3::zeros(),
        })
    }

    /// The handover location of this trial.
    pub fn goal(&self) -> &Vector3<f64> {
        &self.goal
    }

    /// The reach duration of this trial (s), without any stop.
    pub fn reach_duration(&self) -> f64 {
        self.reach_duration
    }

    /// True hand position (m).
    pub fn position(&self) -> &Vector3<f64> {
        &self.position
    }

    /// True hand velocity (m/s).
    pub fn velocity(&self) -> &Vector3<f64> {
        &self.velocity
    }

    /// What the hand is doing.
    pub fn phase(&self) -> HandPhase {
        self.phase
    }

    /// When the object passed to the robot (s), if it has.
    pub fn released_at(&self) -> Option<f64> {
        self.released_at
    }

    /// Fraction of the way from the start to the handover location, in [0, 1].
    pub fn progress(&self) -> f64 {
        let total = (self.goal - self.spec.start).norm();
        if total <= 0.0 {
            return 1.0;
        }
        (1.0 - (self.goal - self.position).norm() / total).clamp(0.0, 1.0)
    }

    /// Advances the partner to time `t` (s, non-decreasing), seeing the
    /// robot's end-effector at `ee`; returns the phase.
    ///
    /// # Errors
    /// A non-finite `t` or `ee`.
    pub fn update(&mut self, t: f64, ee: &Vector3<f64>) -> Result<HandPhase, SimError> {
        finite("human update t", t)?;
        all_finite("human update ee", ee.iter())?;
        let (p, v, done) = self.segment.at(t);
        self.position = p;
        self.velocity = v;
        match self.phase {
            HandPhase::Reaching if done => {
                if self.will_stop {
                    self.will_stop = false;
                    self.ee_at_stop = *ee;
                    self.phase = HandPhase::Waiting;
                } else {
                    self.phase = HandPhase::Offering;
                }
            }
            HandPhase::Waiting => {
                let to_hand = self.position - self.ee_at_stop;
                let moved = (ee - self.ee_at_stop).dot(&to_hand) / to_hand.norm().max(1e-9);
                if moved > self.spec.resume_distance {
                    let f = self.spec.stop_at.unwrap_or(0.0);
                    self.segment = Segment {
                        t0: t,
                        from: self.position,
                        to: self.goal,
                        duration: self.reach_duration * (0.4 + 0.6 * (1.0 - f)),
                    };
                    self.phase = HandPhase::Reaching;
                }
            }
            _ => {}
        }
        if matches!(self.phase, HandPhase::Reaching | HandPhase::Offering)
            && !self.meeting
            && (ee - self.position).norm() < self.spec.meet_distance
        {
            self.meeting = true;
            self.phase = HandPhase::Offering;
            self.segment = Segment {
                t0: t,
                from: self.position,
                to: *ee,
                duration: self.spec.meet_duration,
            };
        }
        if self.phase != HandPhase::Released
            && (ee - self.position).norm() < self.spec.grasp_distance
        {
            self.phase = HandPhase::Released;
            self.released_at = Some(t);
            self.segment = Segment {
                t0: t + self.spec.release_delay,
                from: self.position,
                to: self.spec.rest,
                duration: self.spec.retract_duration,
            };
        }
        Ok(self.phase)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_jerk_is_smooth_rest_to_rest() {
        assert_eq!(min_jerk(0.0), (0.0, 0.0, 0.0));
        let (s, ds, dds) = min_jerk(1.0);
        assert!((s - 1.0).abs() < 1e-15 && ds.abs() < 1e-15 && dds.abs() < 1e-15);
        let h = 1e-6;
        for k in 1..10 {
            let x = k as f64 / 10.0;
            let (_, ds, dds) = min_jerk(x);
            let fd = (min_jerk(x + h).0 - min_jerk(x - h).0) / (2.0 * h);
            let fdd = (min_jerk(x + h).1 - min_jerk(x - h).1) / (2.0 * h);
            assert!((ds - fd).abs() < 1e-6 && (dds - fdd).abs() < 1e-5);
        }
    }

    #[test]
    fn an_offering_partner_meets_a_gripper_that_comes_near() {
        let spec = HumanSpec {
            location_jitter: 0.0,
            duration_jitter: 0.0,
            ..HumanSpec::default()
        };
        let far = Vector3::new(-5.0, 0.0, 0.0);
        let mut h = Human::new(spec, Speed::Fast, &mut Rng::new(2)).unwrap();
        let mut t = 0.0;
        while h.update(t, &far).unwrap() != HandPhase::Offering {
            t += 0.01;
        }
        // A gripper 9 cm away (beyond the grasp distance, within reach): the
        // hand comes to it and lets go.
        let ee = spec.handover + Vector3::new(0.0, 0.09, 0.0);
        let start = t;
        while h.update(t, &ee).unwrap() != HandPhase::Released {
            t += 0.01;
            assert!(t < start + 1.0, "never met the gripper");
        }
        // A gripper out of reach is not met.
        let mut h = Human::new(spec, Speed::Fast, &mut Rng::new(2)).unwrap();
        let ee = spec.handover + Vector3::new(0.0, 0.2, 0.0);
        for k in 0..500 {
            assert_ne!(h.update(k as f64 * 0.01, &ee).unwrap(), HandPhase::Released);
        }
    }

    #[test]
    fn faster_levels_arrive_sooner() {
        let far = Vector3::new(-5.0, 0.0, 0.0);
        let mut arrival = Vec::new();
        for speed in Speed::ALL {
            let mut h = Human::new(HumanSpec::default(), speed, &mut Rng::new(1)).unwrap();
            let mut t = 0.0;
            while h.update(t, &far).unwrap() != HandPhase::Offering {
                t += 0.01;
                assert!(t < 10.0);
            }
            arrival.push(t);
        }
        assert!(
            arrival[0] > arrival[1] && arrival[1] > arrival[2],
            "{arrival:?}"
        );
    }

    #[test]
    fn stops_midway_and_resumes_when_the_robot_approaches() {
        let spec = HumanSpec {
            stop_at: Some(0.4),
            ..HumanSpec::default()
        };
        let mut h = Human::new(spec, Speed::Medium, &mut Rng::new(2)).unwrap();
        let mut ee = Vector3::new(0.3, 0.2, 0.0);
        let mut t = 0.0;
        while h.update(t, &ee).unwrap() != HandPhase::Waiting {
            t += 0.01;
            assert!(t < 10.0);
        }
        let stopped_at = *h.position();
        // The robot stays put: the hand keeps waiting.
        for _ in 0..300 {
            t += 0.01;
            assert_eq!(h.update(t, &ee).unwrap(), HandPhase::Waiting);
        }
        assert!((h.position() - stopped_at).norm() < 1e-12);
        // The robot moves 5 cm toward the hand: it resumes, then offers.
        ee += (stopped_at - ee).normalize() * 0.05;
        t += 0.01;
        assert_eq!(h.update(t, &ee).unwrap(), HandPhase::Reaching);
        while h.update(t, &ee).unwrap() != HandPhase::Offering {
            t += 0.01;
            assert!(t < 20.0);
        }
        // The robot reaches the hand: the object passes.
        let hand = *h.position();
        assert_eq!(h.update(t + 0.01, &hand).unwrap(), HandPhase::Released);
        assert!(h.released_at().is_some());
    }

    #[test]
    fn bad_specs_are_refused() {
        let mut rng = Rng::new(0);
        let s = HumanSpec {
            stop_at: Some(1.5),
            ..HumanSpec::default()
        };
        assert!(Human::new(s, Speed::Low, &mut rng).is_err());
        let s = HumanSpec {
            durations: [1.0, 0.0, 1.0],
            ..HumanSpec::default()
        };
        assert!(Human::new(s, Speed::Low, &mut rng).is_err());
    }
}
