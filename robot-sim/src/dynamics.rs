//! Rigid-body dynamics of the arm: recursive Newton-Euler inverse dynamics,
//! the composite-rigid-body mass matrix, the gravity vector, energy, and
//! forward dynamics through a Cholesky factor of `M(q)`.
//!
//! Equation of motion: `(M_links(q) + A) qdd + c(q, qd) + g(q) = tau - B qd`
//! with `A` the reflected rotor inertia and `B` the viscous friction.

use nalgebra::{Cholesky, Const, Matrix3, Vector3};

use crate::error::{check_joints, SimError};
use crate::kinematics::{link_motions, Frames, Trig};
use crate::wam::{ArmModel, Matrix7, Vector7, NJ};

/// Inverse dynamics by recursive Newton-Euler (Luh, Walker, Paul 1980) in
/// the link frames: `M(q) qdd + c(q, qd) + g(q)` (friction not included).
///
/// With `with_gravity = false` the gravity term is left out.
///
/// # Errors
/// A non-finite entry of `q`, `qd` or `qdd`.
pub fn rnea(
    model: &ArmModel,
    q: &Vector7,
    qd: &Vector7,
    qdd: &Vector7,
    with_gravity: bool,
) -> Result<Vector7, SimError> {
    check_joints(&[("q", q), ("qd", qd), ("qdd", qdd)])?;
    Ok(inverse_dynamics(model, q, qd, qdd, with_gravity))
}

/// [`rnea`] without the input checks, for the simulation's inner loop.
pub(crate) fn inverse_dynamics(
    model: &ArmModel,
    q: &Vector7,
    qd: &Vector7,
    qdd: &Vector7,
    with_gravity: bool,
) -> Vector7 {
    inverse_dynamics_trig(model, &Trig::new(model, q), qd, qdd, with_gravity)
}

/// [`inverse_dynamics`] from the sines and cosines of the configuration.
pub(crate) fn inverse_dynamics_trig(
    model: &ArmModel,
    trig: &Trig,
    qd: &Vector7,
    qdd: &Vector7,
    with_gravity: bool,
) -> Vector7 {
    let a0 = if with_gravity {
        -model.gravity
    } else {
        Vector3::zeros()
    };
    let mo = link_motions(model, trig, qd, qdd, a0);
    let mut tau = Vector7::zeros();
    // Force and moment (about the frame origin i-1) that link i receives from
    // link i-1, in frame i; the next link's are rotated back into frame i.
    let mut f_next = Vector3::zeros();
    let mut n_next = Vector3::zeros();
    for j in (0..NJ).rev() {
        let m = &mo[j];
        let b = model.body(j);
        let ac = m.a + m.wd.cross(&b.com) + m.w.cross(&m.w.cross(&b.com));
        let f = f_next + ac * b.mass;
        let n = n_next - b.com.cross(&f_next)
            + (m.r + b.com).cross(&f)
            + b.inertia * m.wd
            + m.w.cross(&(b.inertia * m.w));
        tau[j] = n.dot(&m.z_prev);
        f_next = m.rot * f;
        n_next = m.rot * n;
    }
    tau + model.armature * qdd
}

/// Centre of mass (base frame) and inertia about it (base axes) of each link.
fn links_in_base(model: &ArmModel, fr: &Frames) -> [(f64, Vector3<f64>, Matrix3<f64>); NJ] {
    std::array::from_fn(|j| {
        let b = model.body(j);
        let r = &fr.rot[j + 1];
        (
            b.mass,
            fr.origin[j + 1] + r * b.com,
            r * b.inertia * r.transpose(),
        )
    })
}

/// The mass matrix by the composite-rigid-body algorithm (Walker, Orin 1982),
/// including the reflected rotor inertia. Symmetric positive definite.
///
/// # Errors
/// A non-finite joint angle.
pub fn mass_matrix(model: &ArmModel, q: &Vector7) -> Result<Matrix7, SimError> {
    check_joints(&[("q", q)])?;
    Ok(mass_matrix_with(model, &Frames::new(model, q)))
}

/// [`mass_matrix`] with the frames already computed.
pub(crate) fn mass_matrix_with(model: &ArmModel, fr: &Frames) -> Matrix7 {
    let links = links_in_base(model, fr);
    let mut m = model.armature;
    // Composite body of links j..7: mass, first moment, inertia about the base origin.
    let mut mass = 0.0;
    let mut moment = Vector3::zeros();
    let mut inertia_o = Matrix3::zeros();
    for j in (0..NJ).rev() {
        let (mj, pj, ij) = &links[j];
        mass += mj;
        moment += pj * *mj;
        inertia_o += ij + (Matrix3::identity() * pj.norm_squared() - pj * pj.transpose()) * *mj;
        if mass <= 0.0 {
            continue;
        }
        let c = moment / mass;
        let inertia_c =
            inertia_o - (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * mass;
        let zj = fr.axis(j);
        // Wrench needed to give the composite unit acceleration about joint j.
        let force = zj.cross(&(c - fr.origin[j])) * mass;
        let moment_c = inertia_c * zj;
        for i in 0..=j {
            let zi = fr.axis(i);
            let mij = zi.dot(&(moment_c + (c - fr.origin[i]).cross(&force)));
            m[(i, j)] += mij;
            if i != j {
                m[(j, i)] += mij;
            }
        }
    }
    m
}

/// The gravity torques `g(q)`, from the centre-of-mass Jacobians
/// (`g_i = -sum_k m_k gravity . (z_i x (p_k - o_i))`), independent of [`rnea`].
///
/// # Errors
/// A non-finite joint angle.
pub fn gravity_torques(model: &ArmModel, q: &Vector7) -> Result<Vector7, SimError> {
    check_joints(&[("q", q)])?;
    let fr = Frames::new(model, q);
    let links = links_in_base(model, &fr);
    let mut g = Vector7::zeros();
    // Mass and first moment of links j..7.
    let mut mass = 0.0;
    let mut moment = Vector3::zeros();
    for j in (0..NJ).rev() {
        mass += links[j].0;
        moment += links[j].1 * links[j].0;
        let lever = moment - fr.origin[j] * mass;
        g[j] = -model.gravity.dot(&fr.axis(j).cross(&lever));
    }
    Ok(g)
}

/// Potential energy `-sum_k m_k gravity . p_k` (J), zero at the base origin.
///
/// # Errors
/// A non-finite joint angle.
pub fn potential_energy(model: &ArmModel, q: &Vector7) -> Result<f64, SimError> {
    check_joints(&[("q", q)])?;
    let fr = Frames::new(model, q);
    Ok(links_in_base(model, &fr)
        .iter()
        .map(|(m, p, _)| -m * model.gravity.dot(p))
        .sum())
}

/// Total mechanical energy `qd' M qd / 2 + V(q)` (J).
///
/// # Errors
/// A non-finite joint angle or velocity.
pub fn energy(model: &ArmModel, q: &Vector7, qd: &Vector7) -> Result<f64, SimError> {
    check_joints(&[("qd", qd)])?;
    Ok(0.5 * qd.dot(&(mass_matrix(model, q)? * qd)) + potential_energy(model, q)?)
}

/// Joint accelerations for torques `tau` (friction included):
/// solves `M(q) qdd = tau - B qd - c(q, qd) - g(q)` with a Cholesky factor.
///
/// # Errors
/// A non-finite input, or [`SimError::NotPositiveDefinite`] if `M(q)` has
/// no Cholesky factor (only possible with a non-physical model).
pub fn forward_dynamics(
    model: &ArmModel,
    q: &Vector7,
    qd: &Vector7,
    tau: &Vector7,
) -> Result<Vector7, SimError> {
    check_joints(&[("tau", tau)])?;
    let m = mass_matrix(model, q)?;
    let bias = rnea(model, q, qd, &Vector7::zeros(), true)? + model.friction * qd;
    let chol = cholesky(m, 0.0)?;
    Ok(chol.solve(&(tau - bias)))
}

/// The Cholesky factor of a mass matrix, or an error at time `t`.
pub(crate) fn cholesky(m: Matrix7, t: f64) -> Result<Cholesky<f64, Const<NJ>>, SimError> {
    Cholesky::new(m).ok_or(SimError::NotPositiveDefinite {
        what: "mass matrix",
        t,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wam::RigidBody;
    use proptest::prelude::*;

    fn vec7() -> impl Strategy<Value = Vector7> {
        proptest::collection::vec(-2.0f64..2.0, NJ).prop_map(|v| Vector7::from_column_slice(&v))
    }

    fn model_with_payload() -> ArmModel {
        let mut m = ArmModel::wam7();
        let body = RigidBody::cylinder(1.2, 0.05, 0.15, Vector3::z(), Vector3::new(0.01, 0.0, 0.1));
        m.set_payload(body).unwrap();
        m
    }

    /// Coriolis and centrifugal torques from the Christoffel symbols of
    /// finite differences of `M(q)`: independent of Newton-Euler.
    fn coriolis_from_mass_matrix(m: &ArmModel, q: &Vector7, qd: &Vector7) -> Vector7 {
        let h = 1e-6;
        let dm: Vec<Matrix7> = (0..NJ)
            .map(|k| {
                let mut qp = *q;
                let mut qm = *q;
                qp[k] += h;
                qm[k] -= h;
                (mass_matrix(m, &qp).unwrap() - mass_matrix(m, &qm).unwrap()) / (2.0 * h)
            })
            .collect();
        let mut c = Vector7::zeros();
        for i in 0..NJ {
            for j in 0..NJ {
                for k in 0..NJ {
                    c[i] += (dm[k][(i, j)] - 0.5 * dm[i][(j, k)]) * qd[j] * qd[k];
                }
            }
        }
        c
    }

    fn grad_potential(m: &ArmModel, q: &Vector7) -> Vector7 {
        let h = 1e-6;
        Vector7::from_fn(|k, _| {
            let mut qp = *q;
            let mut qm = *q;
            qp[k] += h;
            qm[k] -= h;
            (potential_energy(m, &qp).unwrap() - potential_energy(m, &qm).unwrap()) / (2.0 * h)
        })
    }

    #[test]
    fn gravity_at_horizontal_upper_arm() {
        // J2 = pi/2 lays the arm along +x: J2 holds the whole arm's moment
        // about the shoulder; J1 (vertical axis) holds nothing.
        let m = ArmModel::wam7();
        let mut q = Vector7::zeros();
        q[1] = std::f64::consts::FRAC_PI_2;
        let g = gravity_torques(&m, &q).unwrap();
        assert!(g[0].abs() < 1e-12);
        // Hand estimate: turning about +y moves a point at +x down (y x x = -z),
        // so dV/dq2 = -sum over links 2..7 of m_k * 9.81 * x_k.
        let fr = Frames::new(&m, &q);
        let expected: f64 = (1..NJ)
            .map(|j| {
                let b = m.body(j);
                -b.mass * 9.81 * (fr.origin[j + 1] + fr.rot[j + 1] * b.com).x
            })
            .sum();
        assert!((g[1] - expected).abs() < 1e-9, "{} vs {}", g[1], expected);
        assert!(g[1] < -5.0, "the arm's weight must load J2: {}", g[1]);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(32))]

        #[test]
        fn mass_matrix_is_symmetric_positive_definite(q in vec7()) {
            let m = mass_matrix(&model_with_payload(), &q).unwrap();
            prop_assert!((m - m.transpose()).abs().max() < 1e-12);
            prop_assert!(m.symmetric_eigenvalues().min() > 0.0);
        }

        #[test]
        fn rnea_equals_crba_plus_christoffel_plus_gravity(q in vec7(), qd in vec7(), qdd in vec7()) {
            let m = model_with_payload();
            let tau = rnea(&m, &q, &qd, &qdd, true).unwrap();
            let built = mass_matrix(&m, &q).unwrap() * qdd
                + coriolis_from_mass_matrix(&m, &q, &qd)
                + grad_potential(&m, &q);
            prop_assert!((tau - built).norm() < 1e-5 * (1.0 + tau.norm()), "{} vs {}", tau, built);
        }

        #[test]
        fn gravity_vector_is_the_potential_gradient(q in vec7()) {
            let m = model_with_payload();
            let g = gravity_torques(&m, &q).unwrap();
            prop_assert!((g - grad_potential(&m, &q)).norm() < 1e-6);
            let g_rnea = rnea(&m, &q, &Vector7::zeros(), &Vector7::zeros(), true).unwrap();
            prop_assert!((g - g_rnea).norm() < 1e-10);
        }

        #[test]
        fn forward_dynamics_inverts_rnea(q in vec7(), qd in vec7(), qdd in vec7()) {
            let m = model_with_payload();
            let tau = rnea(&m, &q, &qd, &qdd, true).unwrap() + m.friction * qd;
            let back = forward_dynamics(&m, &q, &qd, &tau).unwrap();
            prop_assert!((back - qdd).norm() < 1e-8 * (1.0 + qdd.norm()));
        }
    }
}
