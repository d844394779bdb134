//! The human partner of the handover: a partner starts from a place (one
//! place in the paper's setting, their own in [`HumanSpec::varied`]) and
//! brings the object along minimum-jerk paths at their own pace (with an
//! early or late peak speed and perhaps a pause, when varied) to their own
//! handover point, where the hand stays; a partner may stop mid-way until the robot
//! moves toward it (or for good), and lets go of the object only once the
//! robot's hand is within grasp distance.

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

    /// The level's name as in the demonstration files: `low`, `medium`, `fast`.
    pub fn name(self) -> &'static str {
        match self {
            Speed::Low => "low",
            Speed::Medium => "medium",
            Speed::Fast => "fast",
        }
    }
}

/// A partner who stops during the reach (the proactive scenario, Fig. 7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stop {
    /// Fraction of the way to the handover point where the hand stops, in (0, 1).
    pub at: f64,
    /// Whether the partner resumes once the robot moves toward the hand;
    /// `false` is the paper's stated limitation (4.2.1.2): a partner who
    /// never understands what to do.
    pub resumes: bool,
}

/// A partner who shows where the object should go (beyond the paper: a
/// task with a choice): their other hand points to one side, seen as its
/// lateral offset from their body, and may change sides once during the
/// reach.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Choice {
    /// The side shown first: `1.0` or `-1.0`.
    pub side: f64,
    /// Where the partner changes their mind, as a fraction of the way to
    /// the handover point (`None`: never).
    pub switch_at: Option<f64>,
}

/// How far the pointing hand is held to the side (m).
pub const POINTING_OFFSET: f64 = 0.25;

/// Where the hand goes, how fast, and how the handover happens. Each
/// [`Human`] draws its own start, handover point, pace, speed profile and
/// hesitation from these, as different people would.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HumanSpec {
    /// Mean hand position at the start (base frame, m).
    pub start: Vector3<f64>,
    /// Standard deviation of the start per axis (m): people stand and reach
    /// from different places, so reach directions differ by tens of cm.
    pub start_spread: Vector3<f64>,
    /// The nominal handover point (m), where the demonstrations meet.
    pub handover: Vector3<f64>,
    /// Standard deviation of a partner's own handover point per axis (m).
    pub location_jitter: f64,
    /// Where the hand goes after letting go (m).
    pub rest: Vector3<f64>,
    /// Time the hand rests at its start before reaching (s).
    pub start_delay: f64,
    /// Reach durations for low, medium and fast (s).
    pub durations: [f64; 3],
    /// Relative standard deviation of the reach duration, per partner.
    pub duration_jitter: f64,
    /// Standard deviation of the log of the speed-profile exponent `p`
    /// (the minimum-jerk profile run on `tau^p`: early or late peak speed).
    pub profile_jitter: f64,
    /// Probability that a partner pauses once during the reach.
    pub hesitation: f64,
    /// Longest such pause (s).
    pub hesitation_pause: f64,
    /// The object passes when the end-effector is this close to the hand
    /// (m); the hand never moves toward the gripper.
    pub grasp_distance: f64,
    /// A stop during the reach (the proactive scenario), if any.
    pub stop: Option<Stop>,
    /// While stopped, resume once the end-effector has moved this far
    /// toward the hand (m).
    pub resume_distance: f64,
    /// Time between letting go and retracting (s).
    pub release_delay: f64,
    /// Duration of the retraction (s).
    pub retract_duration: f64,
    /// The side the partner shows, if any (a task with a choice).
    pub choice: Option<Choice>,
}

impl Default for HumanSpec {
    /// The paper's setting (section 4.2): one collaborator standing in front
    /// of the robot (base frame at the shoulder, x forward, z up), starting
    /// from the same place (within about 2 cm, 2 SD) and reaching in 3.0,
    /// 2.0 or 1.2 s along one speed profile, without pauses.
    fn default() -> Self {
        HumanSpec {
            start: Vector3::new(1.05, -0.35, -0.25),
            start_spread: Vector3::new(0.006, 0.006, 0.006),
            handover: Vector3::new(0.72, -0.05, 0.05),
            location_jitter: 0.012,
            rest: Vector3::new(1.1, -0.3, -0.3),
            start_delay: 0.4,
            durations: [3.0, 2.0, 1.2],
            duration_jitter: 0.08,
            profile_jitter: 0.0,
            hesitation: 0.0,
            hesitation_pause: 0.3,
            grasp_distance: 0.05,
            stop: None,
            resume_distance: 0.025,
            release_delay: 0.3,
            retract_duration: 1.0,
            choice: None,
        }
    }
}

impl HumanSpec {
    /// Many partners (beyond the paper's setting): each starts from their own
    /// place (about 25 cm spread, 2 SD), reaches along their own speed
    /// profile (an early or late peak speed), and pauses once with
    /// probability 0.3; otherwise as [`HumanSpec::default`].
    pub fn varied() -> Self {
        HumanSpec {
            start_spread: Vector3::new(0.1, 0.12, 0.08),
            profile_jitter: 0.15,
            hesitation: 0.3,
            ..HumanSpec::default()
        }
    }
}

impl HumanSpec {
    fn validate(&self) -> Result<(), SimError> {
        all_finite("human start", self.start.iter())?;
        all_finite("human start_spread", self.start_spread.iter())?;
        for v in self.start_spread.iter() {
            non_negative("human start_spread", *v)?;
        }
        all_finite("human handover", self.handover.iter())?;
        all_finite("human rest", self.rest.iter())?;
        for (i, d) in self.durations.iter().enumerate() {
            positive(&format!("human durations[{i}]"), *d)?;
        }
        non_negative("human start_delay", self.start_delay)?;
        non_negative("human duration_jitter", self.duration_jitter)?;
        non_negative("human profile_jitter", self.profile_jitter)?;
        non_negative("human location_jitter", self.location_jitter)?;
        non_negative("human hesitation_pause", self.hesitation_pause)?;
        positive("human grasp_distance", self.grasp_distance)?;
        positive("human resume_distance", self.resume_distance)?;
        non_negative("human release_delay", self.release_delay)?;
        positive("human retract_duration", self.retract_duration)?;
        if let Some(c) = self.choice {
            if c.side != 1.0 && c.side != -1.0 {
                return Err(SimError::OutOfRange {
                    what: "human choice.side".into(),
                    value: c.side,
                    range: "1 or -1",
                });
            }
        }
        let fractions = [
            ("human hesitation", Some(self.hesitation), 0.0..=1.0),
            ("human stop.at", self.stop.map(|s| s.at), 1e-6..=1.0 - 1e-6),
            (
                "human choice.switch_at",
                self.choice.and_then(|c| c.switch_at),
                0.0..=1.0,
            ),
        ];
        for (what, v, range) in fractions {
            if let Some(f) = v {
                finite(what, f)?;
                if !range.contains(&f) {
                    return Err(SimError::OutOfRange {
                        what: what.into(),
                        value: f,
                        range: "[0, 1] (stop: strictly inside)",
                    });
                }
            }
        }
        Ok(())
    }
}

/// Where a partner stands (beyond the paper's setting, where the
/// collaborator stands at one place): their handover point moved by
/// `shift` (base frame, m) and the partner turned by `bearing` (rad, about
/// the vertical through that point); [`HumanSpec::placed`] moves a spec
/// there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stance {
    /// Displacement of the handover point (m).
    pub shift: Vector3<f64>,
    /// Turn about the vertical axis, counter-clockwise seen from above (rad).
    pub bearing: f64,
}

impl Stance {
    /// Where the paper's collaborator stands: no shift, no turn.
    pub const NOMINAL: Stance = Stance {
        shift: Vector3::new(0.0, 0.0, 0.0),
        bearing: 0.0,
    };

    /// A partner whose handover point `handover` is moved by `shift` and
    /// who turns to keep facing the robot's base (the origin, seen from
    /// above): the bearing is the change in the horizontal direction from
    /// the handover point to the base.
    ///
    /// # Errors
    /// A non-finite value, or a handover point (before or after the
    /// shift) on the base's vertical axis, whence no direction is defined.
    pub fn facing_base(handover: &Vector3<f64>, shift: Vector3<f64>) -> Result<Stance, SimError> {
        all_finite("stance handover", handover.iter())?;
        all_finite("stance shift", shift.iter())?;
        let moved = handover + shift;
        for (what, p) in [
            ("stance handover", handover),
            ("stance shifted handover", &moved),
        ] {
            if p.x.hypot(p.y) < 1e-6 {
                return Err(SimError::OutOfRange {
                    what: what.into(),
                    value: p.x.hypot(p.y),
                    range: "a horizontal distance from the base of at least 1e-6 m",
                });
            }
        }
        let toward = |p: &Vector3<f64>| (-p.y).atan2(-p.x);
        // The shorter way round, in (-pi, pi].
        let mut bearing = (toward(&moved) - toward(handover)).rem_euclid(std::f64::consts::TAU);
        if bearing > std::f64::consts::PI {
            bearing -= std::f64::consts::TAU;
        }
        Ok(Stance { shift, bearing })
    }

    /// The turn as a rotation matrix about the vertical axis (row-major,
    /// 3 x 3): what maps the partner's own axes to the base frame's.
    pub fn rotation(&self) -> [f64; 9] {
        let (s, c) = self.bearing.sin_cos();
        [c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0]
    }

    /// The horizontal distance of the shifted handover point from the
    /// nominal one (m).
    pub fn offset(&self) -> f64 {
        self.shift.x.hypot(self.shift.y)
    }
}

impl HumanSpec {
    /// This spec with the partner standing at `stance`: the handover point
    /// moved by its shift, and the start and the rest place turned by its
    /// bearing about the vertical through the moved handover point (the
    /// partner's body with them); the spreads and timings unchanged.
    ///
    /// # Errors
    /// A non-finite stance.
    pub fn placed(&self, stance: &Stance) -> Result<HumanSpec, SimError> {
        all_finite("stance shift", stance.shift.iter())?;
        finite("stance bearing", stance.bearing)?;
        let r = nalgebra::Matrix3::from_row_slice(&stance.rotation());
        let handover = self.handover + stance.shift;
        Ok(HumanSpec {
            start: handover + r * (self.start - self.handover),
            handover,
            rest: handover + r * (self.rest - self.handover),
            ..*self
        })
    }
}

/// What the hand is doing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HandPhase {
    /// Moving toward the handover point (or the stop point), pauses included.
    Reaching,
    /// Stopped mid-way, waiting for the robot to move toward it.
    Waiting,
    /// Holding the object out at its handover point.
    Offering,
    /// The object has passed to the robot.
    Released,
}

/// A minimum-jerk move on the warped time `tau^warp`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Segment {
    t0: f64,
    from: Vector3<f64>,
    to: Vector3<f64>,
    duration: f64,
    warp: f64,
}

impl Segment {
    fn end(&self) -> f64 {
        self.t0 + self.duration
    }

    fn at(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let tau = ((t - self.t0) / self.duration).clamp(0.0, 1.0);
        let w = tau.powf(self.warp);
        let dw = if tau > 0.0 { self.warp * w / tau } else { 0.0 };
        let (s, ds, _) = min_jerk(w);
        let d = self.to - self.from;
        (self.from + d * s, d * (ds * dw / self.duration))
    }
}

/// A simulated partner for one trial.
#[derive(Debug, Clone, PartialEq)]
pub struct Human {
    spec: HumanSpec,
    start: Vector3<f64>,
    goal: Vector3<f64>,
    reach_duration: f64,
    warp: f64,
    /// The moves planned so far, in time order; the hand holds still
    /// between them and after the last.
    plan: Vec<Segment>,
    phase: HandPhase,
    will_stop: bool,
    ee_at_stop: Vector3<f64>,
    released_at: Option<f64>,
    /// Whether the partner has changed their mind ([`Choice::switch_at`]).
    switched: bool,
    position: Vector3<f64>,
    velocity: Vector3<f64>,
}

/// Duration of a minimum-jerk move over a fraction `f` of the full reach.
fn part(reach: f64, f: f64) -> f64 {
    reach * (0.2 + 0.8 * f)
}

impl Human {
    /// A partner at speed level `speed`; their start, handover point, reach
    /// duration, speed profile and hesitation are drawn from `rng`.
    ///
    /// # Errors
    /// An invalid spec.
    pub fn new(spec: HumanSpec, speed: Speed, rng: &mut Rng) -> Result<Self, SimError> {
        spec.validate()?;
        let nominal = spec.durations[speed as usize];
        let reach_duration = nominal * (1.0 + spec.duration_jitter * rng.normal()).max(0.5);
        let draw = |rng: &mut Rng| Vector3::new(rng.normal(), rng.normal(), rng.normal());
        let start = spec.start + draw(rng).component_mul(&spec.start_spread);
        let goal = spec.handover + draw(rng) * spec.location_jitter;
        let warp = (spec.profile_jitter * rng.normal()).clamp(-0.5, 0.5).exp();
        let pause = (rng.uniform() < spec.hesitation).then(|| {
            (
                rng.uniform_in(0.3, 0.7),
                spec.hesitation_pause * rng.uniform(),
            )
        });
        let t0 = spec.start_delay;
        let seg = |t0: f64, from: Vector3<f64>, to: Vector3<f64>, duration: f64| Segment {
            t0,
            from,
            to,
            duration,
            warp,
        };
        let plan = match (spec.stop, pause) {
            (Some(stop), _) => {
                // A short move that stops: people who hesitate stop soon.
                let at = start + (goal - start) * stop.at;
                vec![seg(t0, start, at, 0.5 * reach_duration * stop.at.sqrt())]
            }
            (None, Some((f, p))) => {
                let mid = start + (goal - start) * f;
                let d1 = part(reach_duration, f);
                vec![
                    seg(t0, start, mid, d1),
                    seg(t0 + d1 + p, mid, goal, part(reach_duration, 1.0 - f)),
                ]
            }
            (None, None) => vec![seg(t0, start, goal, reach_duration)],
        };
        Ok(Human {
            spec,
            start,
            goal,
            reach_duration,
            warp,
            plan,
            phase: HandPhase::Reaching,
            will_stop: spec.stop.is_some(),
            ee_at_stop: Vector3::zeros(),
            released_at: None,
            switched: false,
            position: start,
            velocity: Vector3::zeros(),
        })
    }

    /// Where this partner's hand starts.
    pub fn start(&self) -> &Vector3<f64> {
        &self.start
    }

    /// The handover point of this partner.
    pub fn goal(&self) -> &Vector3<f64> {
        &self.goal
    }

    /// The reach duration of this partner (s), without any stop or pause.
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

    /// The side the partner shows now (`1.0` or `-1.0`; 0 without a
    /// choice): the first side until they have come `switch_at` of the
    /// way, the other one after.
    pub fn side(&self) -> f64 {
        match self.spec.choice {
            None => 0.0,
            Some(c) if self.switched => -c.side,
            Some(c) => c.side,
        }
    }

    /// The lateral offset of the pointing hand from the partner's body (m):
    /// [`POINTING_OFFSET`] times [`Human::side`].
    pub fn pointing(&self) -> f64 {
        POINTING_OFFSET * self.side()
    }

    /// Fraction of the way from this partner's start to their handover
    /// point, in [0, 1].
    pub fn progress(&self) -> f64 {
        let total = (self.goal - self.start).norm();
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
        let seg = self
            .plan
            .iter()
            .rev()
            .find(|s| s.t0 <= t)
            .or(self.plan.first())
            .copied();
        let Some(seg) = seg else {
            return Ok(self.phase);
        };
        let (p, v) = seg.at(t);
        self.position = p;
        self.velocity = v;
        let done = self.plan.last().is_some_and(|s| t >= s.end());
        if let Some(f) = self.spec.choice.and_then(|c| c.switch_at) {
            self.switched |= self.phase != HandPhase::Released && self.progress() >= f;
        }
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
            HandPhase::Waiting if self.spec.stop.is_some_and(|s| s.resumes) => {
                let to_hand = self.position - self.ee_at_stop;
                let moved = (ee - self.ee_at_stop).dot(&to_hand) / to_hand.norm().max(1e-9);
                if moved > self.spec.resume_distance {
                    let f = self.spec.stop.map_or(0.0, |s| s.at);
                    self.plan.push(Segment {
                        t0: t,
                        from: self.position,
                        to: self.goal,
                        duration: part(self.reach_duration, 1.0 - f),
                        warp: self.warp,
                    });
                    self.phase = HandPhase::Reaching;
                }
            }
            _ => {}
        }
        if self.phase != HandPhase::Released
            && (ee - self.position).norm() < self.spec.grasp_distance
        {
            self.phase = HandPhase::Released;
            self.released_at = Some(t);
            self.plan.push(Segment {
                t0: t + self.spec.release_delay,
                from: self.position,
                to: self.spec.rest,
                duration: self.spec.retract_duration,
                warp: 1.0,
            });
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
    fn an_offering_partner_waits_for_the_gripper_at_their_own_point() {
        let spec = HumanSpec::default();
        let far = Vector3::new(-5.0, 0.0, 0.0);
        let mut h = Human::new(spec, Speed::Fast, &mut Rng::new(2)).unwrap();
        let mut t = 0.0;
        while h.update(t, &far).unwrap() != HandPhase::Offering {
            t += 0.01;
            assert!(t < 10.0);
        }
        let goal = *h.goal();
        assert!((h.position() - goal).norm() < 1e-9);
        assert!((goal - spec.handover).norm() < 0.1);
        // A gripper 6 cm away (beyond the grasp distance): the hand stays.
        let ee = goal + Vector3::new(0.0, 0.06, 0.0);
        for _ in 0..300 {
            t += 0.01;
            assert_eq!(h.update(t, &ee).unwrap(), HandPhase::Offering);
            assert!((h.position() - goal).norm() < 1e-9);
        }
        // Within 5 cm: the object passes.
        let ee = goal + Vector3::new(0.0, 0.045, 0.0);
        assert_eq!(h.update(t + 0.01, &ee).unwrap(), HandPhase::Released);
    }

    #[test]
    fn varied_partners_start_from_different_places() {
        let spec = HumanSpec::varied();
        let mut rng = Rng::new(5);
        let starts: Vec<_> = (0..12)
            .map(|_| *Human::new(spec, Speed::Medium, &mut rng).unwrap().start())
            .collect();
        // Not collinear: the spread of the starts has three sizeable axes.
        let mean = starts.iter().sum::<Vector3<f64>>() / 12.0;
        let cov = starts
            .iter()
            .map(|s| (s - mean) * (s - mean).transpose())
            .sum::<nalgebra::Matrix3<f64>>()
            / 11.0;
        let eig = cov.symmetric_eigenvalues();
        let smallest = eig.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(smallest.sqrt() > 0.03, "{eig:?}");
        let largest = eig.iter().copied().fold(0.0, f64::max);
        assert!(largest.sqrt() > 0.08, "{eig:?}");
    }

    #[test]
    fn the_papers_collaborator_starts_from_one_place_without_pauses() {
        let spec = HumanSpec::default();
        let mut rng = Rng::new(5);
        for _ in 0..50 {
            let h = Human::new(spec, Speed::Low, &mut rng).unwrap();
            assert!((h.start() - spec.start).norm() < 0.03, "{}", h.start());
            // One move from the start to the handover point: no pause.
            assert_eq!(h.plan.len(), 1);
            assert_eq!(h.warp, 1.0);
        }
    }

    #[test]
    fn a_partner_shows_a_side_and_may_change_their_mind() {
        let far = Vector3::new(-5.0, 0.0, 0.0);
        let run = |choice| {
            let spec = HumanSpec {
                choice,
                ..HumanSpec::default()
            };
            let mut h = Human::new(spec, Speed::Medium, &mut Rng::new(4)).unwrap();
            let mut sides = Vec::new();
            let mut t = 0.0;
            while h.update(t, &far).unwrap() != HandPhase::Offering {
                sides.push((h.progress(), h.pointing()));
                t += 0.01;
                assert!(t < 10.0);
            }
            sides
        };
        assert!(run(None).iter().all(|s| s.1 == 0.0));
        let steady = run(Some(Choice {
            side: -1.0,
            switch_at: None,
        }));
        assert!(steady.iter().all(|s| s.1 == -POINTING_OFFSET));
        let switching = run(Some(Choice {
            side: 1.0,
            switch_at: Some(0.5),
        }));
        for (progress, p) in switching {
            let want = if progress >= 0.5 { -1.0 } else { 1.0 };
            assert_eq!(p, want * POINTING_OFFSET, "at {progress}");
        }
        let bad = HumanSpec {
            choice: Some(Choice {
                side: 0.5,
                switch_at: None,
            }),
            ..HumanSpec::default()
        };
        assert!(Human::new(bad, Speed::Low, &mut Rng::new(0)).is_err());
    }

    #[test]
    fn a_partner_who_never_resumes_waits_for_good() {
        let spec = HumanSpec {
            stop: Some(Stop {
                at: 0.2,
                resumes: false,
            }),
            ..HumanSpec::default()
        };
        let mut h = Human::new(spec, Speed::Medium, &mut Rng::new(3)).unwrap();
        let mut ee = Vector3::new(0.3, 0.2, 0.0);
        let mut t = 0.0;
        while h.update(t, &ee).unwrap() != HandPhase::Waiting {
            t += 0.01;
            assert!(t < 10.0);
        }
        let stopped = *h.position();
        for _ in 0..300 {
            t += 0.01;
            ee += (stopped - ee) * 0.005;
            assert_eq!(h.update(t, &ee).unwrap(), HandPhase::Waiting);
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
            stop: Some(Stop {
                at: 0.4,
                resumes: true,
            }),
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
    fn a_placed_partner_turns_about_their_handover_point_to_face_the_base() {
        let spec = HumanSpec::default();
        // Nominal: nothing moves.
        assert_eq!(spec.placed(&Stance::NOMINAL).unwrap(), spec);
        // Moved 15 cm to the robot's right (-y): turned toward the base,
        // clockwise seen from above.
        let shift = Vector3::new(0.0, -0.15, 0.0);
        let st = Stance::facing_base(&spec.handover, shift).unwrap();
        let want = (0.05f64 / 0.72).atan() - (0.2f64 / 0.72).atan();
        assert!((st.bearing - want).abs() < 1e-12, "{}", st.bearing);
        assert!((st.offset() - 0.15).abs() < 1e-12);
        let placed = spec.placed(&st).unwrap();
        assert!((placed.handover - spec.handover - shift).norm() < 1e-12);
        // The reach keeps its length and height, turned by the bearing.
        let (r0, r1) = (spec.start - spec.handover, placed.start - placed.handover);
        assert!((r0.norm() - r1.norm()).abs() < 1e-12 && (r0.z - r1.z).abs() < 1e-12);
        let turned = r1.y.atan2(r1.x) - r0.y.atan2(r0.x);
        assert!((turned - st.bearing).abs() < 1e-12);
        let m = st.rotation();
        assert!((m[0] * m[4] - m[1] * m[3] - 1.0).abs() < 1e-12 && m[8] == 1.0);
        // A shift across the negative x axis wraps to the shorter turn.
        let behind = Vector3::new(-1.0, 0.01, 0.0);
        let st = Stance::facing_base(&behind, Vector3::new(0.0, -0.02, 0.0)).unwrap();
        assert!(st.bearing.abs() < 0.1, "{}", st.bearing);
        // No direction on the base's axis; non-finite values refused.
        assert!(Stance::facing_base(&Vector3::zeros(), shift).is_err());
        assert!(Stance::facing_base(&spec.handover, -spec.handover).is_err());
        assert!(Stance::facing_base(&spec.handover, Vector3::new(f64::NAN, 0.0, 0.0)).is_err());
        let bad = Stance {
            shift,
            bearing: f64::INFINITY,
        };
        assert!(spec.placed(&bad).is_err());
    }

    #[test]
    fn bad_specs_are_refused() {
        let mut rng = Rng::new(0);
        let s = HumanSpec {
            stop: Some(Stop {
                at: 1.5,
                resumes: true,
            }),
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
