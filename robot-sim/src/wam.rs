//! The Barrett WAM 7-DOF model: kinematic and inertial parameters as published
//! by Barrett, joint and torque limits, reflected motor inertia and friction.
//!
//! Sources (all Barrett Technology):
//! - DH table and link masses, centres of mass and inertias: libbarrett
//!   `config/wam7w.conf` ("From inertial specifications Sept 2008", i.e. the
//!   WAM Inertial Specifications document AC-02). Convention: **standard
//!   (distal) Denavit-Hartenberg**, `T_{i-1,i} = Rz(theta_i) Tz(d_i) Tx(a_i)
//!   Rx(alpha_i)`; joint `i` turns about `z_{i-1}`. Link `i`'s centre of mass
//!   and its inertia (about the centre of mass) are given in frame `i`.
//!   libbarrett lists `alpha_7 = -pi/2` followed by a tool plate with
//!   `alpha = +pi/2`; here the two are merged into `alpha_7 = 0`, so frame 7
//!   is the tool plate (z along the wrist-twist axis, pointing out of the
//!   palm), the frame in which link 7's disk-shaped inertia is diagonal with
//!   `Izz = 2 Ixx` as a disk's.
//! - Transmission (joint-to-motor) matrix `j2mp`: the same file.
//! - Motor rotor inertia, viscous friction and maximum continuous torque:
//!   Barrett support wiki, "WAM Specifications: Motors, Materials, Power"
//!   (J1-J4 motors: 9.293e-5 kg m^2, 7.549e-5 Nm/rpm, 1.490 Nm; J5-J6:
//!   1.472e-5, 8.899e-6, 0.356; J7: 1.349e-6, 1.259e-6, 0.091). Reflected to
//!   the joints through `j2mp`: `A = P' diag(I_m) P`, `B = P' diag(b_m) P`;
//!   the joint torque limit is `sum_m |P_mj| tau_m,max` (the continuous
//!   rating of the motors, so a conservative limit).
//! - Joint ranges: Barrett's WAM URDF (`barrett_model`, joint `limit`
//!   tags): J1 +-2.6, J2 +-1.985, J3 +-2.8, J4 [-0.9, pi], J5 [-4.8, 1.3],
//!   J6 +-1.5707, J7 +-2.95 rad.
//!
//! The base frame is frame 0 of the DH chain: its origin is the shoulder (the
//! intersection of J1 and J2, 0.346 m above the mounting surface), z up.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use crate::error::{all_finite, finite, non_negative, SimError};

/// Number of joints of the arm.
pub const NJ: usize = 7;
/// A vector of one value per joint.
pub type Vector7 = SVector<f64, NJ>;
/// A joint-space matrix.
pub type Matrix7 = SMatrix<f64, NJ, NJ>;

/// Standard gravity (m/s^2).
pub const GRAVITY: f64 = 9.81;

/// One row of a standard DH table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dh {
    /// Link length along `x_i` (m).
    pub a: f64,
    /// Link twist about `x_i` (rad).
    pub alpha: f64,
    /// Link offset along `z_{i-1}` (m).
    pub d: f64,
}

/// Mass, centre of mass and inertia of a rigid body in some link frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidBody {
    /// Mass (kg).
    pub mass: f64,
    /// Centre of mass in the link frame (m).
    pub com: Vector3<f64>,
    /// Inertia about the centre of mass, axes of the link frame (kg m^2).
    pub inertia: Matrix3<f64>,
}

impl RigidBody {
    /// A massless body.
    pub fn zero() -> Self {
        RigidBody {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia: Matrix3::zeros(),
        }
    }

    /// A body after checking that mass and inertia are physical.
    ///
    /// # Errors
    /// Non-finite entries, a negative mass, or an inertia that is not
    /// symmetric positive semi-definite.
    pub fn new(mass: f64, com: Vector3<f64>, inertia: Matrix3<f64>) -> Result<Self, SimError> {
        non_negative("rigid body mass", mass)?;
        all_finite("rigid body com", com.iter())?;
        all_finite("rigid body inertia", inertia.iter())?;
        let asym = (inertia - inertia.transpose()).abs().max();
        let min_eig = inertia.symmetric_eigenvalues().min();
        if asym > 1e-12 || min_eig < -1e-12 {
            return Err(SimError::OutOfRange {
                what: "rigid body inertia (min eigenvalue)".into(),
                value: min_eig,
                range: "symmetric, eigenvalues >= 0",
            });
        }
        Ok(RigidBody { mass, com, inertia })
    }

    /// A solid cylinder of `mass`, `radius` and `length`, its axis along
    /// `axis` (a unit vector of the link frame), centred at `center`.
    pub fn cylinder(
        mass: f64,
        radius: f64,
        length: f64,
        axis: Vector3<f64>,
        center: Vector3<f64>,
    ) -> Self {
        let along = 0.5 * mass * radius * radius;
        let across = mass * (3.0 * radius * radius + length * length) / 12.0;
        let inertia = Matrix3::identity() * across + axis * axis.transpose() * (along - across);
        RigidBody {
            mass,
            com: center,
            inertia,
        }
    }

    /// The single rigid body made of `self` and `other` (same frame).
    pub fn combine(&self, other: &RigidBody) -> RigidBody {
        let mass = self.mass + other.mass;
        if mass <= 0.0 {
            return RigidBody::zero();
        }
        let com = (self.com * self.mass + other.com * other.mass) / mass;
        let shifted = |b: &RigidBody| {
            let d = b.com - com;
            b.inertia + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * b.mass
        };
        RigidBody {
            mass,
            com,
            inertia: shifted(self) + shifted(other),
        }
    }
}

/// The arm's model: kinematics, link bodies, a payload on the last link,
/// reflected motor inertia, viscous friction and limits.
///
/// The fields are public so that a test or an experiment can change them
/// (e.g. switch friction off); [`crate::Arm::new`] validates them.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmModel {
    /// The DH table, one row per joint.
    pub dh: [Dh; NJ],
    /// The links' bodies, link `i` in frame `i` (without payload).
    pub links: [RigidBody; NJ],
    /// Reflected motor (rotor) inertia `A`, added to the mass matrix.
    pub armature: Matrix7,
    /// Viscous friction `B`: friction torque `-B qd`.
    pub friction: Matrix7,
    /// Lower joint limits (rad).
    pub q_min: Vector7,
    /// Upper joint limits (rad).
    pub q_max: Vector7,
    /// Torque limits (N m), symmetric.
    pub tau_max: Vector7,
    /// Gravity in the base frame (m/s^2).
    pub gravity: Vector3<f64>,
    /// The tool point (end-effector) in frame 7 (m).
    pub tool: Vector3<f64>,
    payload: RigidBody,
    last_link: RigidBody,
    /// `(alpha bits, sin alpha, cos alpha)` of each DH row as built: the
    /// kinematics reuses them while `dh[j].alpha` is unchanged.
    twist: [(u64, f64, f64); NJ],
}

/// Inertia matrix from its six distinct entries (row-major upper triangle).
fn sym(xx: f64, xy: f64, xz: f64, yy: f64, yz: f64, zz: f64) -> Matrix3<f64> {
    Matrix3::new(xx, xy, xz, xy, yy, yz, xz, yz, zz)
}

impl ArmModel {
    /// The WAM 7-DOF with its published parameters, no payload, the tool
    /// point at the tool plate.
    // J6's range is the URDF's 1.5707, not pi/2: kept as published.
    #[allow(clippy::approx_constant)]
    pub fn wam7() -> Self {
        use std::f64::consts::FRAC_PI_2 as H;
        let dh = [
            Dh {
                a: 0.0,
                alpha: -H,
                d: 0.0,
            },
            Dh {
                a: 0.0,
                alpha: H,
                d: 0.0,
            },
            Dh {
                a: 0.045,
                alpha: -H,
                d: 0.55,
            },
            Dh {
                a: -0.045,
                alpha: H,
                d: 0.0,
            },
            Dh {
                a: 0.0,
                alpha: -H,
                d: 0.3,
            },
            Dh {
                a: 0.0,
                alpha: H,
                d: 0.0,
            },
            Dh {
                a: 0.0,
                alpha: 0.0,
                d: 0.0609,
            },
        ];
        let body = |mass: f64, com: [f64; 3], inertia: Matrix3<f64>| RigidBody {
            mass,
            com: Vector3::from(com),
            inertia,
        };
        let e6 = 1e-6;
        let links = [
            body(
                10.7677,
                [-4.43e-3, 121.89e-3, -0.66e-3],
                sym(134880.33, -2130.41, -124.85, 113283.69, 685.55, 90463.30) * e6,
            ),
            body(
                3.8749,
                [-2.37e-3, 31.06e-3, 15.42e-3],
                sym(21409.58, 271.72, 24.61, 13778.75, -1819.20, 15589.06) * e6,
            ),
            body(
                1.8023,
                [-38.26e-3, 207.51e-3, 0.03e-3],
                sym(59110.77, -2496.12, 7.38, 3245.50, -17.67, 59270.43) * e6,
            ),
            body(
                2.17266212,
                [0.00553408, 0.00006822, 0.11927695],
                sym(
                    0.01067491,
                    0.00004503,
                    -0.00135557,
                    0.01058659,
                    -0.00011002,
                    0.00282036,
                ),
            ),
            body(
                0.35655692,
                [0.00005483, 0.02886286, 0.00148493],
                sym(
                    0.00037112,
                    -0.00000008,
                    -0.00000003,
                    0.00019434,
                    -0.00001613,
                    0.00038209,
                ),
            ),
            body(
                0.40915886,
                [-0.00005923, -0.01686123, 0.02419052],
                sym(
                    0.00054889,
                    0.00000019,
                    -0.00000010,
                    0.00023846,
                    -0.00004430,
                    0.00045133,
                ),
            ),
            body(
                0.07548270,
                [0.00014836, 0.00007252, -0.00335185],
                sym(0.00003911, 0.00000019, 0.0, 0.00003877, 0.0, 0.00007614),
            ),
        ];
        // Joint-to-motor transmission (libbarrett `j2mp`).
        #[rustfmt::skip]
        let p = Matrix7::from_row_slice(&[
            -42.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
            0.0, 28.25, -16.8155, 0.0, 0.0, 0.0, 0.0,
            0.0, -28.25, -16.8155, 0.0, 0.0, 0.0, 0.0,
            0.0, 0.0, 0.0, -18.0, 0.0, 0.0, 0.0,
            0.0, 0.0, 0.0, 0.0, 9.7, -9.7, 0.0,
            0.0, 0.0, 0.0, 0.0, 9.7, 9.7, 0.0,
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -14.93,
        ]);
        let rpm = 60.0 / std::f64::consts::TAU; // (N m / rpm) -> (N m s / rad)
        let rotor = Vector7::from([
            9.293e-5, 9.293e-5, 9.293e-5, 9.293e-5, 1.472e-5, 1.472e-5, 1.349e-6,
        ]);
        let visc = Vector7::from([
            7.549e-5, 7.549e-5, 7.549e-5, 7.549e-5, 8.899e-6, 8.899e-6, 1.259e-6,
        ]) * rpm;
        let tau_motor = Vector7::from([1.490, 1.490, 1.490, 1.490, 0.356, 0.356, 0.091]);
        let armature = p.transpose() * Matrix7::from_diagonal(&rotor) * p;
        let friction = p.transpose() * Matrix7::from_diagonal(&visc) * p;
        let tau_max = p.abs().transpose() * tau_motor;
        let q_min = Vector7::from([-2.6, -1.985, -2.8, -0.9, -4.8, -1.5707, -2.95]);
        let q_max = Vector7::from([2.6, 1.985, 2.8, std::f64::consts::PI, 1.3, 1.5707, 2.95]);
        ArmModel {
            dh,
            links,
            armature,
            friction,
            q_min,
            q_max,
            tau_max,
            gravity: Vector3::new(0.0, 0.0, -GRAVITY),
            tool: Vector3::zeros(),
            payload: RigidBody::zero(),
            last_link: links[NJ - 1],
            twist: dh.map(|row| {
                let (s, c) = row.alpha.sin_cos();
                (row.alpha.to_bits(), s, c)
            }),
        }
    }

    /// `(sin, cos)` of joint `j`'s twist `dh[j].alpha`: kept from
    /// construction while the twist is unchanged (the same bits either way).
    #[inline]
    pub(crate) fn twist_sin_cos(&self, j: usize) -> (f64, f64) {
        let (bits, s, c) = self.twist[j];
        let alpha = self.dh[j].alpha;
        if alpha.to_bits() == bits {
            (s, c)
        } else {
            alpha.sin_cos()
        }
    }

    /// The payload carried by link 7 (hand, sensor, object), in frame 7.
    pub fn payload(&self) -> &RigidBody {
        &self.payload
    }

    /// Sets the payload carried by link 7 (in frame 7).
    ///
    /// # Errors
    /// A payload that is not a physical rigid body (see [`RigidBody::new`]).
    pub fn set_payload(&mut self, payload: RigidBody) -> Result<(), SimError> {
        let checked = RigidBody::new(payload.mass, payload.com, payload.inertia)?;
        self.payload = checked;
        self.last_link = self.links[NJ - 1].combine(&checked);
        Ok(())
    }

    /// Sets a payload known to be physical (built from checked bodies).
    pub(crate) fn set_payload_trusted(&mut self, payload: RigidBody) {
        self.payload = payload;
        self.last_link = self.links[NJ - 1].combine(&payload);
    }

    /// Link `i`'s body as the dynamics sees it (link 7 includes the payload).
    #[inline]
    pub fn body(&self, i: usize) -> &RigidBody {
        if i == NJ - 1 {
            &self.last_link
        } else {
            &self.links[i]
        }
    }

    /// Refreshes the cached last-link body after `links` was edited by hand.
    pub fn refresh(&mut self) {
        self.last_link = self.links[NJ - 1].combine(&self.payload);
    }

    /// Checks every parameter: finite values, limits ordered, positive
    /// torque limits, symmetric PSD friction and armature.
    ///
    /// # Errors
    /// The first parameter that is not valid, by name.
    pub fn validate(&self) -> Result<(), SimError> {
        for (i, row) in self.dh.iter().enumerate() {
            finite(&format!("dh[{i}].a"), row.a)?;
            finite(&format!("dh[{i}].alpha"), row.alpha)?;
            finite(&format!("dh[{i}].d"), row.d)?;
        }
        for (i, l) in self.links.iter().enumerate() {
            RigidBody::new(l.mass, l.com, l.inertia).map_err(|e| match e {
                SimError::OutOfRange { value, range, .. } => SimError::OutOfRange {
                    what: format!("links[{i}]"),
                    value,
                    range,
                },
                other => other,
            })?;
        }
        all_finite("armature", self.armature.iter())?;
        all_finite("friction", self.friction.iter())?;
        all_finite("tau_max", self.tau_max.iter())?;
        all_finite("gravity", self.gravity.iter())?;
        all_finite("tool", self.tool.iter())?;
        for (name, m) in [("armature", &self.armature), ("friction", &self.friction)] {
            let asym = (m - m.transpose()).abs().max();
            let min_eig = m.symmetric_eigenvalues().min();
            if asym > 1e-9 || min_eig < -1e-9 {
                return Err(SimError::OutOfRange {
                    what: format!("{name} (min eigenvalue)"),
                    value: min_eig,
                    range: "symmetric, eigenvalues >= 0",
                });
            }
        }
        for j in 0..NJ {
            if self.q_min[j].is_nan() || self.q_max[j].is_nan() || self.q_min[j] >= self.q_max[j] {
                return Err(SimError::OutOfRange {
                    what: format!("q_min[{j}] (q_max[{j}] = {})", self.q_max[j]),
                    value: self.q_min[j],
                    range: "(-inf, q_max)",
                });
            }
            if self.tau_max[j] <= 0.0 {
                return Err(SimError::OutOfRange {
                    what: format!("tau_max[{j}]"),
                    value: self.tau_max[j],
                    range: "(0, inf)",
                });
            }
        }
        Ok(())
    }
}

impl Default for ArmModel {
    fn default() -> Self {
        ArmModel::wam7()
    }
}
