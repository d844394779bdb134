//! Forward kinematics, the geometric Jacobian and the Jacobian's bias term
//! `Jdot qd`, for the standard-DH chain of [`ArmModel`].

use nalgebra::{Matrix3, SMatrix, Vector3};

use crate::error::{check_joints, SimError};
use crate::wam::{ArmModel, Dh, Vector7, NJ};

/// The 6 x 7 geometric Jacobian: rows 0-2 linear velocity, rows 3-5 angular
/// velocity of the tool, both in the base frame.
pub type Jacobian = SMatrix<f64, 6, NJ>;

/// The sines and cosines of the joint angles `q` and of the twists of
/// `model`, computed once per configuration for the frames and the
/// Newton-Euler pass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Trig {
    /// `(sin q_j, cos q_j)`.
    pub q: [(f64, f64); NJ],
    /// `(sin alpha_j, cos alpha_j)`.
    pub alpha: [(f64, f64); NJ],
}

impl Trig {
    /// The sines and cosines at `q`.
    #[inline]
    pub(crate) fn new(model: &ArmModel, q: &Vector7) -> Self {
        Trig {
            q: std::array::from_fn(|j| q[j].sin_cos()),
            alpha: std::array::from_fn(|j| model.twist_sin_cos(j)),
        }
    }
}

/// The rotation and the origin of frame `j + 1` in frame `j` (standard
/// DH: `Rz(theta) Tz(d) Tx(a) Rx(alpha)`), from the sines and cosines.
#[inline]
pub(crate) fn dh_transform(dh: &Dh, trig: &Trig, j: usize) -> (Matrix3<f64>, Vector3<f64>) {
    let (st, ct) = trig.q[j];
    let (sa, ca) = trig.alpha[j];
    let r = Matrix3::new(ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0.0, sa, ca);
    (r, Vector3::new(dh.a * ct, dh.a * st, dh.d))
}

/// All frames of the chain in the base frame: `rot[i]`, `origin[i]` for
/// `i = 0..=7`, frame 0 the base. Joint `j` (0-based) turns about the z axis
/// of frame `j` through `origin[j]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Frames {
    /// Rotation of frame `i` in the base frame.
    pub rot: [Matrix3<f64>; NJ + 1],
    /// Origin of frame `i` in the base frame.
    pub origin: [Vector3<f64>; NJ + 1],
}

impl Frames {
    /// The frames of `model` at joint angles `q`.
    pub fn new(model: &ArmModel, q: &Vector7) -> Self {
        Self::with_trig(model, &Trig::new(model, q))
    }

    /// [`Frames::new`] from the sines and cosines of the configuration.
    pub(crate) fn with_trig(model: &ArmModel, trig: &Trig) -> Self {
        let mut rot = [Matrix3::identity(); NJ + 1];
        let mut origin = [Vector3::zeros(); NJ + 1];
        for j in 0..NJ {
            let (r, p) = dh_transform(&model.dh[j], trig, j);
            origin[j + 1] = origin[j] + rot[j] * p;
            rot[j + 1] = rot[j] * r;
        }
        Frames { rot, origin }
    }

    /// The axis of joint `j` in the base frame.
    #[inline]
    pub fn axis(&self, j: usize) -> Vector3<f64> {
        self.rot[j].column(2).into_owned()
    }

    /// The tool point of `model` in the base frame.
    #[inline]
    pub fn tool(&self, model: &ArmModel) -> Vector3<f64> {
        self.origin[NJ] + self.rot[NJ] * model.tool
    }

    /// The geometric Jacobian of the tool point of `model`.
    pub fn jacobian(&self, model: &ArmModel) -> Jacobian {
        let p = self.tool(model);
        let mut jac = Jacobian::zeros();
        for j in 0..NJ {
            let z = self.axis(j);
            let v = z.cross(&(p - self.origin[j]));
            jac.fixed_view_mut::<3, 1>(0, j).copy_from(&v);
            jac.fixed_view_mut::<3, 1>(3, j).copy_from(&z);
        }
        jac
    }

    /// `Jdot qd` of the tool point's linear velocity: its acceleration when
    /// `qdd = 0` (base frame).
    pub fn bias_acceleration(&self, model: &ArmModel, qd: &Vector7) -> Vector3<f64> {
        let mut w = Vector3::zeros();
        let mut wd = Vector3::zeros();
        let mut a = Vector3::zeros();
        for j in 0..NJ {
            let z = self.axis(j);
            wd += (w * qd[j]).cross(&z);
            w += z * qd[j];
            let r = self.origin[j + 1] - self.origin[j];
            a += wd.cross(&r) + w.cross(&w.cross(&r));
        }
        let r = self.tool(model) - self.origin[NJ];
        a + wd.cross(&r) + w.cross(&w.cross(&r))
    }
}

/// The tool's pose: rotation of frame 7 and tool-point position, base frame.
///
/// # Errors
/// A non-finite joint angle.
pub fn forward_kinematics(
    model: &ArmModel,
    q: &Vector7,
) -> Result<(Matrix3<f64>, Vector3<f64>), SimError> {
    check_joints(&[("q", q)])?;
    let f = Frames::new(model, q);
    Ok((f.rot[NJ], f.tool(model)))
}

/// The geometric Jacobian of the tool point at `q`.
///
/// # Errors
/// A non-finite joint angle.
pub fn jacobian(model: &ArmModel, q: &Vector7) -> Result<Jacobian, SimError> {
    check_joints(&[("q", q)])?;
    Ok(Frames::new(model, q).jacobian(model))
}

/// `Jdot qd` of the tool point (its acceleration when `qdd = 0`).
///
/// # Errors
/// A non-finite joint angle or velocity.
pub fn bias_acceleration(
    model: &ArmModel,
    q: &Vector7,
    qd: &Vector7,
) -> Result<Vector3<f64>, SimError> {
    check_joints(&[("q", q), ("qd", qd)])?;
    Ok(Frames::new(model, q).bias_acceleration(model, qd))
}

/// Motion of one link, in its own frame: angular velocity and acceleration,
/// acceleration of the frame origin (including `-gravity` when asked).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LinkMotion {
    pub rot: Matrix3<f64>,
    pub w: Vector3<f64>,
    pub wd: Vector3<f64>,
    pub a: Vector3<f64>,
    /// Origin of frame i-1 to origin of frame i, in frame i.
    pub r: Vector3<f64>,
    /// z axis of frame i-1 in frame i.
    pub z_prev: Vector3<f64>,
}

/// The forward pass of Newton-Euler: each link's motion in its own frame.
/// `a0` is the base acceleration (`-gravity` to include gravity).
pub(crate) fn link_motions(
    model: &ArmModel,
    trig: &Trig,
    qd: &Vector7,
    qdd: &Vector7,
    a0: Vector3<f64>,
) -> [LinkMotion; NJ] {
    let ez = Vector3::z();
    let mut w = Vector3::zeros();
    let mut wd = Vector3::zeros();
    let mut a = a0;
    let mut out = [LinkMotion {
        rot: Matrix3::identity(),
        w,
        wd,
        a,
        r: w,
        z_prev: ez,
    }; NJ];
    for j in 0..NJ {
        let dh = &model.dh[j];
        let (rot, _) = dh_transform(dh, trig, j);
        let rt = rot.transpose();
        let (sa, ca) = trig.alpha[j];
        let r = Vector3::new(dh.a, dh.d * sa, dh.d * ca);
        let wd_new = rt * (wd + ez * qdd[j] + w.cross(&ez) * qd[j]);
        let w_new = rt * (w + ez * qd[j]);
        let a_new = rt * a + wd_new.cross(&r) + w_new.cross(&w_new.cross(&r));
        w = w_new;
        wd = wd_new;
        a = a_new;
        out[j] = LinkMotion {
            rot,
            w,
            wd,
            a,
            r,
            z_prev: Vector3::new(0.0, sa, ca),
        };
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn close(a: &Vector3<f64>, b: &Vector3<f64>, tol: f64) -> bool {
        (a - b).norm() < tol
    }

    #[test]
    fn zero_pose_points_straight_up() {
        let m = ArmModel::wam7();
        let (r, p) = forward_kinematics(&m, &Vector7::zeros()).unwrap();
        // d3 + d5 + d7 = 0.55 + 0.3 + 0.0609; the two 0.045 offsets cancel.
        assert!(close(&p, &Vector3::new(0.0, 0.0, 0.9109), 1e-12), "{p}");
        assert!((r - Matrix3::identity()).norm() < 1e-12);
    }

    #[test]
    fn hand_computed_poses() {
        let m = ArmModel::wam7();
        // J2 (axis +y at the shoulder) by +pi/2 lays the arm along +x.
        let mut q = Vector7::zeros();
        q[1] = std::f64::consts::FRAC_PI_2;
        let (_, p) = forward_kinematics(&m, &q).unwrap();
        assert!(close(&p, &Vector3::new(0.9109, 0.0, 0.0), 1e-12), "{p}");
        // Elbow J4 (axis +y through (0.045, 0, 0.55)) by +pi/2: the forearm
        // and wrist (-0.045, 0, 0.3609) from the elbow turn to (0.3609, 0, 0.045).
        let mut q = Vector7::zeros();
        q[3] = std::f64::consts::FRAC_PI_2;
        let (r, p) = forward_kinematics(&m, &q).unwrap();
        assert!(close(&p, &Vector3::new(0.4059, 0.0, 0.595), 1e-12), "{p}");
        // The tool z axis now points along +x.
        assert!(close(&r.column(2).into_owned(), &Vector3::x(), 1e-12));
        // J1 by pi/2 turns that pose about the vertical: x -> y.
        q[0] = std::f64::consts::FRAC_PI_2;
        let (_, p) = forward_kinematics(&m, &q).unwrap();
        assert!(forward_kinematics(&m, &Vector7::repeat(f64::NAN)).is_err());
        assert!(close(&p, &Vector3::new(0.0, 0.4059, 0.595), 1e-12), "{p}");
        // A tool offset moves the point along the tool z axis.
        let mut m2 = m.clone();
        m2.tool = Vector3::new(0.0, 0.0, 0.1);
        let (_, p) = forward_kinematics(&m2, &q).unwrap();
        assert!(close(&p, &Vector3::new(0.0, 0.5059, 0.595), 1e-12), "{p}");
    }

    #[test]
    fn the_kept_twists_follow_a_changed_dh_table() {
        let mut m = ArmModel::wam7();
        let q = Vector7::from([0.1, 0.6, -0.2, 1.7, 0.3, -0.7, 0.2]);
        let t = Trig::new(&m, &q);
        for j in 0..NJ {
            assert_eq!(t.alpha[j], m.dh[j].alpha.sin_cos());
            assert_eq!(t.q[j], q[j].sin_cos());
        }
        assert_eq!(Frames::with_trig(&m, &t), Frames::new(&m, &q));
        // A twist changed after construction is read, not the kept one.
        m.dh[2].alpha += 0.3;
        let t2 = Trig::new(&m, &q);
        assert_eq!(t2.alpha[2], m.dh[2].alpha.sin_cos());
        assert_ne!(t2.alpha[2], t.alpha[2]);
        let (_, p) = forward_kinematics(&m, &q).unwrap();
        let (_, p0) = forward_kinematics(&ArmModel::wam7(), &q).unwrap();
        assert!((p - p0).norm() > 1e-3);
    }

    fn q_strategy() -> impl Strategy<Value = Vector7> {
        proptest::collection::vec(-2.5f64..2.5, NJ).prop_map(|v| Vector7::from_column_slice(&v))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        #[test]
        fn jacobian_matches_finite_differences(q in q_strategy()) {
            let mut m = ArmModel::wam7();
            m.tool = Vector3::new(0.01, -0.02, 0.12);
            let jac = jacobian(&m, &q).unwrap();
            let h = 1e-6;
            let (r0, _) = forward_kinematics(&m, &q).unwrap();
            for j in 0..NJ {
                let mut qp = q;
                let mut qm = q;
                qp[j] += h;
                qm[j] -= h;
                let (rp, pp) = forward_kinematics(&m, &qp).unwrap();
                let (rm, pm) = forward_kinematics(&m, &qm).unwrap();
                let v = (pp - pm) / (2.0 * h);
                prop_assert!((v - jac.fixed_view::<3, 1>(0, j)).norm() < 1e-8, "linear col {}", j);
                // dR/dq R' = [w]x
                let s = (rp - rm) / (2.0 * h) * r0.transpose();
                let w = Vector3::new(s[(2, 1)], s[(0, 2)], s[(1, 0)]);
                prop_assert!((w - jac.fixed_view::<3, 1>(3, j)).norm() < 1e-8, "angular col {}", j);
            }
        }

        #[test]
        fn bias_acceleration_is_jdot_qd(q in q_strategy(), qd in q_strategy()) {
            let mut m = ArmModel::wam7();
            m.tool = Vector3::new(0.0, 0.0, 0.12);
            let h = 1e-6;
            let jp = jacobian(&m, &(q + qd * h)).unwrap();
            let jm = jacobian(&m, &(q - qd * h)).unwrap();
            let jdot_qd = ((jp - jm) / (2.0 * h) * qd).fixed_rows::<3>(0).into_owned();
            let bias = Frames::new(&m, &q).bias_acceleration(&m, &qd);
            prop_assert!((bias - jdot_qd).norm() < 1e-6 * (1.0 + bias.norm()), "{} vs {}", bias, jdot_qd);
        }
    }
}
