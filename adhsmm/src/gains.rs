//! `adhsmm lqr`: the infinite-horizon LQR gain of every step (conventions section 5).

use crate::output::Csv;
use crate::Error;
use lqr::{DoubleIntegrator, LqrTracker, Reference};
use trajectory::Trajectory;

/// The tracker of a retrieved trajectory: `Q_t = diag((Sigma^x_t)^-1, 0)`,
/// `R = r I`, on the double integrator with the model's `dt` (eq. 21-22).
/// The tracker's memory (its reference and gains, beside the trajectory's
/// own) is checked against the memory budget first.
pub fn tracker(traj: &Trajectory, dt: f64, r: f64, feedforward: bool) -> Result<LqrTracker, Error> {
    let (t, d) = (traj.len() as u64, traj.position_dim() as u64);
    let e = d * traj.nb_deriv() as u64;
    // zeta, eigenbases, variances; gains, targets, feedforward.
    let per_step = 8 * (e + d * d + d + 2 * d * d + 2 * d + d);
    let trajectory =
        traj.zeta_hat().len() as u64 * 8 + traj.position_covariances().len() as u64 * 8;
    crate::budget::check(
        &format!("the gains of {t} steps"),
        t.saturating_mul(per_step).saturating_add(trajectory),
    )?;
    let system = DoubleIntegrator::new(traj.position_dim(), dt)?;
    let reference = Reference::new(
        traj.position_dim(),
        traj.nb_deriv(),
        traj.zeta_hat(),
        traj.position_covariances(),
    )?;
    Ok(LqrTracker::infinite_horizon(
        system,
        &reference,
        r,
        feedforward,
    )?)
}

/// Writes `k0_0..`: `K_t` (`D x 2D`, row-major), one row per step.
pub fn write(tracker: &LqrTracker, d: usize, out: &mut Csv) -> Result<(), Error> {
    let width = 2 * d * d;
    out.header((0..width).map(|k| format!("k{}_{}", k / (2 * d), k % (2 * d))))?;
    for g in tracker.gains().chunks(width) {
        out.row(g)?;
    }
    Ok(())
}
