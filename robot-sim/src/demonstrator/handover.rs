//! The handover-and-transport teacher (section 4.2): the robot guided to
//! the partner's hand at the partner's pace, then along a path to a
//! destination at the teacher's own pace; the input is the partner's hand
//! position seen by motion capture.

use super::{scale, steps_per_row, Wobble};
use crate::arm::{Arm, DEFAULT_DT};
use crate::control::operational_space;
use crate::error::{non_negative, positive, SimError};
use crate::human::{min_jerk, Human, HumanSpec, Speed};
use crate::kinematics::Frames;
use crate::wam::{ArmModel, RigidBody, Vector7};
use crate::world::{barrett_hand, World};
use csv_table::Table;
use gauss::Rng;
use nalgebra::Vector3;
use std::collections::VecDeque;

/// The handover-and-transport teacher: approaches the partner's hand at the
/// partner's pace, takes the object, and carries it along a path to a
/// destination at its own pace.
#[derive(Debug, Clone, PartialEq)]
pub struct HandoverDemonstrator {
    /// Start posture.
    pub start: Vector7,
    /// The grasp point in frame 7 (between the BarrettHand's fingers, m).
    pub tool: Vector3<f64>,
    /// The partner.
    pub human: HumanSpec,
    /// The teacher closes the fingers once the grasp point is this close to
    /// the partner's hand (m): kinesthetic teaching brings the gripper onto
    /// the object, where a reproduction gets it as soon as it is within the
    /// partner's [`HumanSpec::grasp_distance`]. The smaller of the two
    /// applies while recording.
    pub grasp_distance: f64,
    /// The object handed over, in frame 7 once grasped.
    pub object: RigidBody,
    /// The via point of the transport path (base frame, m).
    pub via: Vector3<f64>,
    /// Where the object goes (m).
    pub destination: Vector3<f64>,
    /// Standard deviation of the destination per axis and trial (m).
    pub destination_jitter: f64,
    /// Duration of the transport (s).
    pub transport_duration: f64,
    /// Relative standard deviation of the transport duration.
    pub jitter: f64,
    /// The teacher's reaction time (s): the gripper is moved toward the
    /// hand as the teacher saw it this long ago (a person guiding the arm
    /// follows what they have seen), so at a given point of the approach a
    /// fast partner's hand is further along than a slow one's.
    pub reaction: f64,
    /// The teacher's lag behind the hand so seen (s): the time constant
    /// of the gripper's first-order approach to it.
    pub lag: f64,
    /// Amplitude of the path noise (m).
    pub path_noise: f64,
    /// Rest at the destination before the recording ends (s).
    pub rest: f64,
    /// Recording period (s), 0.04 in the paper.
    pub record_dt: f64,
    /// Longest trial before giving up (s).
    pub max_time: f64,
}

impl Default for HandoverDemonstrator {
    fn default() -> Self {
        HandoverDemonstrator {
            start: Vector7::from([0.3, 0.3, 0.0, 2.0, 0.0, -0.6, 0.0]),
            tool: Vector3::new(0.0, 0.0, 0.12),
            human: HumanSpec::default(),
            grasp_distance: 0.02,
            // A screwdriver: 0.15 kg, 0.2 m long, across the fingers.
            object: RigidBody::cylinder(
                0.15,
                0.012,
                0.2,
                Vector3::x(),
                Vector3::new(0.0, 0.0, 0.12),
            ),
            via: Vector3::new(0.5, 0.35, 0.15),
            destination: Vector3::new(0.3, 0.55, -0.15),
            destination_jitter: 0.01,
            transport_duration: 2.5,
            jitter: 0.06,
            reaction: 0.35,
            lag: 0.15,
            path_noise: 0.004,
            rest: 0.4,
            record_dt: 0.04,
            max_time: 30.0,
        }
    }
}

/// A recorded handover demonstration and what happened in it.
#[derive(Debug, Clone, PartialEq)]
pub struct HandoverDemo {
    /// Columns `x,y,z,u0,u1,u2`: the end-effector position from the
    /// measured joints and the partner's hand as seen by motion capture
    /// (30 Hz, held over dropped frames), base frame (m); with a partner who
    /// shows a choice, then `p`, their pointing hand's lateral offset (m).
    pub demonstration: Table,
    /// Where this partner's hand started (m).
    pub hand_start: Vector3<f64>,
    /// This partner's handover point (m).
    pub hand_goal: Vector3<f64>,
    /// When the object passed to the robot (s).
    pub grasp_time: f64,
    /// The partner's reach duration in this trial (s).
    pub reach_duration: f64,
}

impl HandoverDemonstrator {
    /// The start of a handover trial: the arm at [`Self::start`] with the
    /// grasp point [`Self::tool`] as its end-effector, and a partner `human`
    /// at speed level `speed` holding [`Self::object`] (their trial's
    /// variability drawn from `rng`). Used by [`Self::record`] and by
    /// reproductions with a new partner (e.g. one who stops mid-way).
    ///
    /// # Errors
    /// A non-finite tool point or invalid partner settings.
    pub fn setup(&self, human: &HumanSpec, speed: Speed, rng: &mut Rng) -> Result<World, SimError> {
        crate::error::all_finite("tool", self.tool.iter())?;
        let mut model = ArmModel::wam7();
        model.tool = self.tool;
        let arm = Arm::new(model, self.start, DEFAULT_DT)?;
        let mut world = World::new(arm, barrett_hand(), rng.next_u64())?;
        world.set_human(Human::new(*human, speed, rng)?, self.object)?;
        Ok(world)
    }

    /// Records one demonstration with a partner at speed level `speed`.
    ///
    /// # Errors
    /// Invalid settings, a simulation failure, or [`SimError::Timeout`] if
    /// the handover or the transport does not finish within `max_time`.
    pub fn record(&self, speed: Speed, rng: &mut Rng) -> Result<HandoverDemo, SimError> {
        self.record_to(speed, &self.via, &self.destination, rng)
    }

    /// [`Self::record`] with the transport through `via` to `destination`
    /// (for a task with a choice, where the partner shows the destination).
    ///
    /// # Errors
    /// As [`Self::record`].
    pub fn record_to(
        &self,
        speed: Speed,
        via: &Vector3<f64>,
        destination: &Vector3<f64>,
        rng: &mut Rng,
    ) -> Result<HandoverDemo, SimError> {
        let per_row = steps_per_row(self.record_dt)?;
        positive("transport_duration", self.transport_duration)?;
        positive("lag", self.lag)?;
        positive("grasp_distance", self.grasp_distance)?;
        non_negative("reaction", self.reaction)?;
        positive("max_time", self.max_time)?;
        crate::error::all_finite("via", via.iter())?;
        crate::error::all_finite("destination", destination.iter())?;
        let human = HumanSpec {
            grasp_distance: self.grasp_distance.min(self.human.grasp_distance),
            ..self.human
        };
        let mut world = self.setup(&human, speed, rng)?;
        let reach_duration = world.human().map_or(0.0, Human::reach_duration);
        let (hand_start, hand_goal) = world
            .human()
            .map_or((self.human.start, self.human.handover), |h| {
                (*h.start(), *h.goal())
            });
        let lag = self.lag * scale(rng, 0.2);
        let transport = self.transport_duration * scale(rng, self.jitter);
        let dest = destination
            + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * self.destination_jitter;
        let wobble: [Wobble; 3] = std::array::from_fn(|_| Wobble::new(rng, self.path_noise));
        let (kp, kd) = (150.0, 25.0);
        let (null_kp, null_kd) = (10.0, 10.0);

        let model = world.arm().model().clone();
        let x0 = Frames::new(&model, &self.start).tool(&model);
        let mut x_ref = x0;
        let mut grasp: Option<(f64, Vector3<f64>)> = None;
        // The hand's progress and position over the last `reaction` s, one
        // entry per step (`reaction_steps + 1` kept): the teacher follows
        // the oldest.
        let reaction_steps = (self.reaction / DEFAULT_DT).round() as usize;
        let mut seen: VecDeque<(f64, Vector3<f64>)> = VecDeque::new();
        let choice = self.human.choice.is_some();
        let mut header = vec!["x", "y", "z", "u0", "u1", "u2"];
        if choice {
            header.push("p");
        }
        let mut demo = Table::with_header(header);
        let dt = DEFAULT_DT;
        let max_steps = (self.max_time / dt) as usize;
        for k in 0..max_steps {
            let t = k as f64 * dt;
            let (q, qd) = (*world.measured().0, *world.measured().1);
            let fr = Frames::new(&model, &q);
            let x = fr.tool(&model);
            if k % per_row == 0 {
                let h = world.hand_measured().unwrap_or(hand_start);
                let mut row = vec![x.x, x.y, x.z, h.x, h.y, h.z];
                if choice {
                    row.push(world.human().map_or(0.0, Human::pointing));
                }
                demo.push(row)?;
            }
            let v_ref;
            match grasp {
                None => {
                    // Approach at the partner's pace, as seen `reaction` s
                    // ago, lagging behind it.
                    let now = world
                        .human()
                        .map_or((1.0, x0), |h| (h.progress(), *h.position()));
                    seen.push_back(now);
                    if seen.len() > reaction_steps.saturating_add(1) {
                        seen.pop_front();
                    }
                    let (s, hand) = seen.front().copied().unwrap_or(now);
                    let target = x0 + (hand - x0) * s;
                    let noise = Vector3::from_fn(|i, _| wobble[i].at(t).0)
                        * (std::f64::consts::PI * s).sin();
                    v_ref = (target + noise - x_ref) / lag;
                    x_ref += v_ref * dt;
                    if world.holding_object() {
                        grasp = Some((t, x_ref));
                    }
                }
                Some((tg, xg)) => {
                    let tau = (t - tg) / transport;
                    if tau >= 1.0 + self.rest / transport {
                        return Ok(HandoverDemo {
                            demonstration: demo,
                            hand_start,
                            hand_goal,
                            grasp_time: tg,
                            reach_duration,
                        });
                    }
                    // Quadratic Bezier through the via point, min-jerk timing.
                    let (s, ds, _) = min_jerk(tau);
                    let p = xg * (1.0 - s).powi(2) + via * (2.0 * s * (1.0 - s)) + dest * (s * s);
                    let dp = (via - xg) * (2.0 * (1.0 - s)) + (dest - via) * (2.0 * s);
                    x_ref = p;
                    v_ref = dp * (ds / transport);
                }
            }
            let v = fr.jacobian(&model).fixed_rows::<3>(0) * qd;
            let xdd = (x_ref - x) * kp + (v_ref - v) * kd;
            let qdd0 = (self.start - q) * null_kp - qd * null_kd;
            let tau = operational_space(world.arm().model(), &q, &qd, &xdd, &qdd0)?;
            world.step(&tau)?;
        }
        Err(SimError::Timeout {
            what: if grasp.is_some() {
                "handover demonstration (transport)"
            } else {
                "handover demonstration (the object never passed)"
            },
            seconds: self.max_time,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn handover_follows_the_hand_then_transports() {
        let d = HandoverDemonstrator::default();
        let mut rng = Rng::new(4);
        let slow = d.record(Speed::Low, &mut rng).unwrap();
        let fast = d.record(Speed::Fast, &mut rng).unwrap();
        assert!(
            slow.grasp_time > fast.grasp_time + 0.5,
            "{} {}",
            slow.grasp_time,
            fast.grasp_time
        );
        for demo in [&slow, &fast] {
            let rows = &demo.demonstration.rows;
            let last = rows.last().unwrap();
            let end = Vector3::new(last[0], last[1], last[2]);
            assert!(
                (end - d.destination).norm() < 0.05,
                "{}",
                (end - d.destination).norm()
            );
            // The transport after the grasp takes about the same time in both.
            let after = rows.len() as f64 * 0.04 - demo.grasp_time;
            assert!(
                (after - d.transport_duration - d.rest).abs() < 0.5,
                "{after}"
            );
        }
    }

    #[test]
    fn the_teacher_brings_the_gripper_onto_the_object() {
        // The closest the gripper came to the hand seen by motion capture
        // before the object passed.
        let closest = |d: &HandoverDemonstrator| {
            let demo = d.record(Speed::Medium, &mut Rng::new(9)).unwrap();
            let before = (demo.grasp_time / d.record_dt).ceil() as usize;
            demo.demonstration.rows[..before]
                .iter()
                .map(|r| (Vector3::new(r[0], r[1], r[2]) - Vector3::new(r[3], r[4], r[5])).norm())
                .fold(f64::INFINITY, f64::min)
        };
        let kinesthetic = HandoverDemonstrator::default();
        let loose = HandoverDemonstrator {
            grasp_distance: kinesthetic.human.grasp_distance,
            ..kinesthetic.clone()
        };
        let (near, far) = (closest(&kinesthetic), closest(&loose));
        assert!(near < 0.025, "{near}");
        assert!(far > 0.04 && far > near + 0.015, "{far} {near}");
        for bad in [0.0, -0.01, f64::NAN] {
            let d = HandoverDemonstrator {
                grasp_distance: bad,
                ..kinesthetic.clone()
            };
            assert!(d.record(Speed::Fast, &mut Rng::new(1)).is_err());
        }
    }

    #[test]
    fn the_teacher_follows_the_hand_it_saw_a_reaction_time_ago() {
        // When the gripper has first moved 1 cm from where it started.
        let moves_at = |d: &HandoverDemonstrator| {
            let demo = d.record(Speed::Fast, &mut Rng::new(3)).unwrap();
            let rows = &demo.demonstration.rows;
            let at = |r: &[f64]| Vector3::new(r[0], r[1], r[2]);
            let first = at(&rows[0]);
            rows.iter()
                .position(|r| (at(r) - first).norm() > 0.01)
                .unwrap() as f64
                * d.record_dt
        };
        let seen_late = HandoverDemonstrator::default();
        let at_once = HandoverDemonstrator {
            reaction: 0.0,
            ..seen_late.clone()
        };
        let delay = moves_at(&seen_late) - moves_at(&at_once);
        assert!(
            (delay - seen_late.reaction).abs() < 0.1,
            "{delay} against {}",
            seen_late.reaction
        );
        for bad in [-0.1, f64::INFINITY, f64::NAN] {
            let d = HandoverDemonstrator {
                reaction: bad,
                ..seen_late.clone()
            };
            assert!(d.record(Speed::Fast, &mut Rng::new(1)).is_err());
        }
    }
}
