//! Scripted teachers (the kinesthetic teaching of the paper's section 4)
//! that record demonstrations at the paper's rate, dt = 0.04 s.
//!
//! The teacher is modelled as an impedance around a scripted reference, on
//! top of the gravity compensation the WAM runs while it is guided: in joint
//! space (pouring) by computed torque, in task space (handover) by the
//! operational-space law. Human-like variability comes from per-trial timing
//! jitter, small smooth path noise and a reaction lag, all drawn from the
//! caller's [`Rng`], so the same seed gives the same demonstration.

use gauss::Rng;
use nalgebra::Vector3;

use crate::arm::{Arm, DEFAULT_DT};
use crate::bottle::{Bottle, BottleSpec};
use crate::control::{computed_torque, operational_space};
use crate::error::{positive, SimError};
use crate::human::{min_jerk, Human, HumanSpec, Speed};
use crate::kinematics::Frames;
use crate::sensors::Wrench;
use crate::wam::{ArmModel, RigidBody, Vector7};
use crate::world::{barrett_hand, World};
use csv_table::Table;

/// `1 + jitter * N(0, 1)`, kept above one half.
fn scale(rng: &mut Rng, jitter: f64) -> f64 {
    (1.0 + jitter * rng.normal()).max(0.5)
}

/// Integration steps per recorded row.
fn steps_per_row(record_dt: f64) -> Result<usize, SimError> {
    positive("record_dt", record_dt)?;
    let r = record_dt / DEFAULT_DT;
    if (r - r.round()).abs() > 1e-6 * r || !(1.0..=1e4).contains(&r.round()) {
        return Err(SimError::OutOfRange {
            what: "record_dt / 0.002 s".into(),
            value: r,
            range: "a whole number in [1, 10000]",
        });
    }
    Ok(r.round() as usize)
}

/// A smooth random wobble `sum_k a_k sin(2 pi f_k t + phi_k)`, for path noise.
#[derive(Debug, Clone)]
struct Wobble([(f64, f64, f64); 2]);

impl Wobble {
    fn new(rng: &mut Rng, amplitude: f64) -> Self {
        Wobble(std::array::from_fn(|_| {
            (
                amplitude * rng.uniform_in(0.3, 0.7),
                rng.uniform_in(0.3, 1.2),
                rng.uniform_in(0.0, std::f64::consts::TAU),
            )
        }))
    }

    /// Value and time derivative at `t`.
    fn at(&self, t: f64) -> (f64, f64) {
        self.0.iter().fold((0.0, 0.0), |(v, d), &(a, f, p)| {
            let w = std::f64::consts::TAU * f;
            (v + a * (w * t + p).sin(), d + a * w * (w * t + p).cos())
        })
    }
}

/// The pouring teacher: rotates the bottle with joint 7, lets joint 6 give
/// a little, holds the others, and pours until the stream stops.
#[derive(Debug, Clone, PartialEq)]
pub struct PouringDemonstrator {
    /// Start posture: the tool axis horizontal, the bottle upright.
    pub start: Vector7,
    /// The bottle.
    pub bottle: BottleSpec,
    /// Joint-7 rotation of the pouring posture (rad).
    pub pour_rotation: f64,
    /// Duration of the rotation to the pouring posture with an empty
    /// bottle (s); a full bottle adds [`Self::rotate_per_fill`].
    pub rotate_duration: f64,
    /// Extra rotation time for a full bottle (s): a careful teacher tilts a
    /// full bottle more slowly.
    pub rotate_per_fill: f64,
    /// Duration of the rotation back (s), independent of the bottle.
    pub return_duration: f64,
    /// Rest before and after the movement (s).
    pub rest: f64,
    /// Relative standard deviation of every duration.
    pub jitter: f64,
    /// Teacher's reaction time after the stream stops (s).
    pub reaction: f64,
    /// Typical joint-6 deflection during the pour (rad).
    pub q6_sway: f64,
    /// Amplitude of the joint-7 path noise (rad).
    pub path_noise: f64,
    /// Recording period (s), 0.04 in the paper.
    pub record_dt: f64,
    /// Longest pour before the teacher gives up waiting (s).
    pub max_pour: f64,
}

impl Default for PouringDemonstrator {
    fn default() -> Self {
        // J2 + J4 + J6 = pi/2 (all three pitch about parallel axes): the tool
        // axis is horizontal, so joint 7 tilts the bottle by its own angle.
        let q6 = std::f64::consts::FRAC_PI_2 - 0.6 - 1.7;
        let mut start = Vector7::from([0.0, 0.6, 0.0, 1.7, 0.0, q6, 0.0]);
        start[6] = upright_q7(&ArmModel::wam7(), &start, &BottleSpec::water());
        PouringDemonstrator {
            start,
            bottle: BottleSpec::water(),
            pour_rotation: 2.0,
            rotate_duration: 0.9,
            rotate_per_fill: 1.2,
            return_duration: 1.2,
            rest: 0.6,
            jitter: 0.08,
            reaction: 0.25,
            q6_sway: 0.04,
            path_noise: 0.01,
            record_dt: 0.04,
            max_pour: 20.0,
        }
    }
}

/// The joint-7 angle that puts the bottle axis closest to upright, the
/// other joints at `q`.
pub fn upright_q7(model: &ArmModel, q: &Vector7, bottle: &BottleSpec) -> f64 {
    // rot7 = rot6 Rz(q7): the axis's z is c . (cos q7 a_x - sin q7 a_y, sin q7 a_x + cos q7 a_y).
    let mut q0 = *q;
    q0[6] = 0.0;
    let r6 = Frames::new(model, &q0).rot[6];
    let (c0, c1) = (r6[(2, 0)], r6[(2, 1)]);
    let (ax, ay) = (bottle.axis.x, bottle.axis.y);
    // z(q7) = A cos q7 + B sin q7
    let a = c0 * ax + c1 * ay;
    let b = -c0 * ay + c1 * ax;
    b.atan2(a)
}

/// A recorded pouring demonstration and what happened in it.
#[derive(Debug, Clone, PartialEq)]
pub struct PouringDemo {
    /// Columns `u0,q6,q7`: the initial vertical force (constant column) and
    /// the measured angles of joints 6 and 7 (the paper's 1-based names).
    pub demonstration: Table,
    /// Vertical wrist force at the start, sensor tared with the bare hand (N).
    pub u0: f64,
    /// Liquid poured (kg).
    pub poured: f64,
    /// Liquid left in the bottle (kg).
    pub remaining: f64,
    /// Time spent holding the pouring posture (s).
    pub pour_time: f64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum PourPhase {
    Rest,
    Rotate,
    Pour,
    Back,
    RestAfter,
}

/// One step of the teacher's joint PD (computed torque, `kp = 400`,
/// `kd = 40`) towards `(q_ref, qd_ref)`.
fn drive(world: &mut World, q_ref: &Vector7, qd_ref: &Vector7) -> Result<(), SimError> {
    let (kp, kd) = (400.0, 40.0);
    let (q, qd) = world.measured();
    let qdd = (q_ref - q) * kp + (qd_ref - qd) * kd;
    let tau = computed_torque(world.arm().model(), q, qd, &qdd)?;
    world.step(&tau).map(|_| ())
}

impl PouringDemonstrator {
    /// The start of a pouring trial, as the paper senses the bottle: the arm
    /// held at [`Self::start`], the wrist sensor tared on the bare hand
    /// (0.1 s), the bottle filled to `fill` put in the hand and left to
    /// settle (0.3 s), then the vertical wrist force averaged over 0.2 s
    /// held still: the input `u` of the duration models (section 4.1).
    /// Returns the world and that force (N).
    ///
    /// # Errors
    /// `fill` outside [0, 1] or a simulation failure.
    pub fn setup(&self, fill: f64, seed: u64) -> Result<(World, f64), SimError> {
        let bottle = Bottle::new(self.bottle, fill)?;
        let arm = Arm::new(ArmModel::wam7(), self.start, DEFAULT_DT)?;
        let mut world = World::new(arm, barrett_hand(), seed)?;
        let zero = Vector7::zeros();
        let mut tare = Wrench::zero();
        let n_tare = 50;
        for k in 0..100 {
            drive(&mut world, &self.start, &zero)?;
            if k >= 100 - n_tare {
                let w = world.read_wrench();
                tare.force += w.force / n_tare as f64;
                tare.torque += w.torque / n_tare as f64;
            }
        }
        world.tare_force_sensor(&tare);
        world.set_bottle(Some(bottle));
        for _ in 0..150 {
            drive(&mut world, &self.start, &zero)?;
        }
        let n_weigh = 100;
        let mut force = 0.0;
        for _ in 0..n_weigh {
            force += world.read_vertical_force() / n_weigh as f64;
            drive(&mut world, &self.start, &zero)?;
        }
        Ok((world, force))
    }

    /// Records one demonstration with the bottle filled to `fill` (0..=1).
    ///
    /// # Errors
    /// `fill` outside [0, 1], invalid settings, or a simulation failure.
    pub fn record(&self, fill: f64, rng: &mut Rng) -> Result<PouringDemo, SimError> {
        let per_row = steps_per_row(self.record_dt)?;
        for (what, v) in [
            ("rotate_duration", self.rotate_duration),
            ("return_duration", self.return_duration),
            ("rest", self.rest),
            ("max_pour", self.max_pour),
        ] {
            positive(what, v)?;
        }
        crate::error::all_finite(
            "pouring settings",
            [
                self.pour_rotation,
                self.rotate_per_fill,
                self.jitter,
                self.reaction,
                self.q6_sway,
                self.path_noise,
            ]
            .iter(),
        )?;
        let (mut world, u0) = self.setup(fill, rng.next_u64())?;
        let zero = Vector7::zeros();
        // The trial's variability.
        let rest_before = self.rest * scale(rng, self.jitter);
        let rotate = (self.rotate_duration + self.rotate_per_fill * fill) * scale(rng, self.jitter);
        let back = self.return_duration * scale(rng, self.jitter);
        let rest_after = self.rest * scale(rng, self.jitter);
        let reaction = (self.reaction * scale(rng, 2.0 * self.jitter)).max(0.05);
        let rotation = self.pour_rotation * scale(rng, 0.03);
        let sway = self.q6_sway * scale(rng, 0.3);
        let wobble = Wobble::new(rng, self.path_noise);
        let (q6_0, q7_0) = (self.start[5], self.start[6]);

        let mut demo = Table::with_header(["u0", "q6", "q7"]);
        let mut positions = Vec::new();
        let mut phase = PourPhase::Rest;
        let mut t_phase = 0.0;
        let mut quiet = 0.0;
        let mut pour_time = 0.0;
        let mut q7_back_from = q7_0 + rotation;
        let dt = DEFAULT_DT;
        let max_steps =
            ((rest_before + rotate + self.max_pour + back + rest_after) / dt) as usize + 10;
        for k in 0..max_steps {
            let t = k as f64 * dt;
            let tp = t - t_phase;
            // Reference for joints 6 and 7 (0-based 5, 6): angle and rate.
            let (mut q6, mut q6d, mut q7, mut q7d) = (q6_0, 0.0, q7_0, 0.0);
            match phase {
                PourPhase::Rest | PourPhase::RestAfter => {}
                PourPhase::Rotate => {
                    let (s, ds, _) = min_jerk(tp / rotate);
                    q7 = q7_0 + rotation * s;
                    q7d = rotation * ds / rotate;
                    q6 = q6_0 + sway * s;
                    q6d = sway * ds / rotate;
                }
                PourPhase::Pour => {
                    let ramp = (tp / 0.3).min(1.0);
                    let (w, wd) = wobble.at(tp);
                    q7 = q7_0 + rotation + w * ramp;
                    q7d = wd * ramp;
                    q6 = q6_0 + sway;
                }
                PourPhase::Back => {
                    let (s, ds, _) = min_jerk(tp / back);
                    q7 = q7_back_from + (q7_0 - q7_back_from) * s;
                    q7d = (q7_0 - q7_back_from) * ds / back;
                    q6 = q6_0 + sway * (1.0 - s);
                    q6d = -sway * ds / back;
                }
            }
            let mut q_ref = self.start;
            let mut qd_ref = zero;
            q_ref[5] = q6;
            q_ref[6] = q7;
            qd_ref[5] = q6d;
            qd_ref[6] = q7d;
            if k % per_row == 0 {
                let (qm, _) = world.measured();
                positions.push((qm[5], qm[6]));
            }
            drive(&mut world, &q_ref, &qd_ref)?;
            // Phase changes.
            let rot7 = Frames::new(world.arm().model(), world.arm().q()).rot[7];
            let flowing = world
                .bottle()
                .is_some_and(|b| b.remaining() > 0.0 && b.tilt(&rot7) > b.pouring_angle());
            let tp = t + dt - t_phase;
            match phase {
                PourPhase::Rest if tp >= rest_before => {
                    (phase, t_phase) = (PourPhase::Rotate, t + dt)
                }
                PourPhase::Rotate if tp >= rotate => (phase, t_phase) = (PourPhase::Pour, t + dt),
                PourPhase::Pour => {
                    quiet = if flowing { 0.0 } else { quiet + dt };
                    if quiet >= reaction || tp >= self.max_pour {
                        pour_time = tp;
                        q7_back_from = q7;
                        (phase, t_phase) = (PourPhase::Back, t + dt);
                    }
                }
                PourPhase::Back if tp >= back => (phase, t_phase) = (PourPhase::RestAfter, t + dt),
                PourPhase::RestAfter if tp >= rest_after => break,
                _ => {}
            }
        }
        for (q6, q7) in positions {
            demo.push(vec![u0, q6, q7])?;
        }
        let b = world.bottle().ok_or(SimError::Timeout {
            what: "pouring demonstration (bottle lost)",
            seconds: world.time(),
        })?;
        Ok(PouringDemo {
            demonstration: demo,
            u0,
            poured: b.poured(),
            remaining: b.remaining(),
            pour_time,
        })
    }
}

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
    /// The teacher's lag behind the partner's hand (s).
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
    /// Columns `h0,h1,h2,x,y,z`: the partner's hand as seen by motion
    /// capture (held over dropped frames) and the end-effector position
    /// from the measured joints, base frame (m).
    pub demonstration: Table,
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
        let per_row = steps_per_row(self.record_dt)?;
        positive("transport_duration", self.transport_duration)?;
        positive("lag", self.lag)?;
        positive("max_time", self.max_time)?;
        crate::error::all_finite("via", self.via.iter())?;
        crate::error::all_finite("destination", self.destination.iter())?;
        let mut world = self.setup(&self.human, speed, rng)?;
        let reach_duration = world.human().map_or(0.0, Human::reach_duration);
        let lag = self.lag * scale(rng, 0.2);
        let transport = self.transport_duration * scale(rng, self.jitter);
        let dest = self.destination
            + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * self.destination_jitter;
        let wobble: [Wobble; 3] = std::array::from_fn(|_| Wobble::new(rng, self.path_noise));
        let (kp, kd) = (150.0, 25.0);
        let (null_kp, null_kd) = (10.0, 10.0);

        let model = world.arm().model().clone();
        let x0 = Frames::new(&model, &self.start).tool(&model);
        let mut x_ref = x0;
        let mut grasp: Option<(f64, Vector3<f64>)> = None;
        let mut demo = Table::with_header(["h0", "h1", "h2", "x", "y", "z"]);
        let dt = DEFAULT_DT;
        let max_steps = (self.max_time / dt) as usize;
        for k in 0..max_steps {
            let t = k as f64 * dt;
            let (q, qd) = (*world.measured().0, *world.measured().1);
            let fr = Frames::new(&model, &q);
            let x = fr.tool(&model);
            if k % per_row == 0 {
                let h = world.hand_measured().unwrap_or(self.human.start);
                demo.push(vec![h.x, h.y, h.z, x.x, x.y, x.z])?;
            }
            let v_ref;
            match grasp {
                None => {
                    // Approach at the partner's pace, lagging behind it.
                    let (s, hand) = world
                        .human()
                        .map_or((1.0, x0), |h| (h.progress(), *h.position()));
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
                            grasp_time: tg,
                            reach_duration,
                        });
                    }
                    // Quadratic Bezier through the via point, min-jerk timing.
                    let (s, ds, _) = min_jerk(tau);
                    let p =
                        xg * (1.0 - s).powi(2) + self.via * (2.0 * s * (1.0 - s)) + dest * (s * s);
                    let dp = (self.via - xg) * (2.0 * (1.0 - s)) + (dest - self.via) * (2.0 * s);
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
    fn the_bottle_starts_upright() {
        let d = PouringDemonstrator::default();
        let m = ArmModel::wam7();
        let fr = Frames::new(&m, &d.start);
        let b = Bottle::new(d.bottle, 0.5).unwrap();
        assert!(b.tilt(&fr.rot[7]) < 1e-6, "{}", b.tilt(&fr.rot[7]));
        // The tool axis is horizontal: joint 7 tilts the bottle by its own angle.
        let mut q = d.start;
        q[6] += 0.7;
        let fr = Frames::new(&m, &q);
        assert!((b.tilt(&fr.rot[7]) - 0.7).abs() < 1e-9);
    }

    #[test]
    fn fuller_bottles_weigh_more_and_take_longer() {
        let d = PouringDemonstrator::default();
        let mut rng = Rng::new(11);
        let low = d.record(0.15, &mut rng).unwrap();
        let full = d.record(1.0, &mut rng).unwrap();
        let bottle = |f: f64| 9.81 * (0.35 + 0.75 * f);
        assert!((low.u0 - bottle(0.15)).abs() < 0.3, "{}", low.u0);
        assert!((full.u0 - bottle(1.0)).abs() < 0.3, "{}", full.u0);
        assert!(full.demonstration.rows.len() > low.demonstration.rows.len() + 25);
        assert!(full.pour_time > low.pour_time);
        for d in [&low, &full] {
            assert!(d.remaining < 0.05 * 0.75, "{}", d.remaining);
            let q7 = d.demonstration.column("q7").unwrap();
            let q6 = d.demonstration.column("q6").unwrap();
            let span = |v: &[f64]| {
                v.iter().cloned().fold(f64::MIN, f64::max)
                    - v.iter().cloned().fold(f64::MAX, f64::min)
            };
            assert!(
                span(&q7) > 1.8 && span(&q6) < 0.15,
                "{} {}",
                span(&q7),
                span(&q6)
            );
            assert!(d
                .demonstration
                .column("u0")
                .unwrap()
                .iter()
                .all(|&u| u == d.u0));
        }
        // Same seed, same demonstration.
        let again = d.record(0.15, &mut Rng::new(11)).unwrap();
        assert_eq!(again, low);
    }

    #[test]
    fn handover_follows_the_hand_then_transports() {
        let d = HandoverDemonstrator::default();
        let mut rng = Rng::new(4);
        let slow = d.record(Speed::Low, &mut rng).unwrap();
        let fast = d.record(Speed::Fast, &mut rng).unwrap();
        assert!(
            slow.grasp_time > fast.grasp_time + 0.8,
            "{} {}",
            slow.grasp_time,
            fast.grasp_time
        );
        for demo in [&slow, &fast] {
            let rows = &demo.demonstration.rows;
            let last = rows.last().unwrap();
            let end = Vector3::new(last[3], last[4], last[5]);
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
}
