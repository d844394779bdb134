//! The pouring teacher (section 4.1): six demonstrations with almost empty
//! and full bottles, the input the wrist's vertical force at the start.

use super::{scale, steps_per_row, Wobble};
use crate::arm::{Arm, DEFAULT_DT};
use crate::bottle::{Bottle, BottleSpec};
use crate::control::computed_torque;
use crate::error::{positive, SimError};
use crate::human::min_jerk;
use crate::kinematics::Frames;
use crate::sensors::Wrench;
use crate::wam::{ArmModel, Vector7};
use crate::world::{barrett_hand, World};
use csv_table::Table;
use gauss::Rng;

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
    /// Rest before the movement (s).
    pub rest: f64,
    /// Rest after the movement, before the recording ends (s): short, as in
    /// the paper's data, whose last states are the rotation back (5-6).
    pub final_rest: f64,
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
            final_rest: 0.2,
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
                let w = world.read_wrench()?;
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
            force += world.read_vertical_force()? / n_weigh as f64;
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
            ("final_rest", self.final_rest),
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
        let rest_after = self.final_rest * scale(rng, self.jitter);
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
}
