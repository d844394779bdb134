//! The last two layers: an LQR tracking a retrieved reference
//! (eq. 21-22, `Q_t = (Sigma^x_t)^-1`) and the simulated 7-DOF WAM that it
//! drives, in joint or task space, through robot-sim's [`Tracker`].
use crate::ExampleError;
use lqr::{DoubleIntegrator, LqrTracker, Reference};
use robot_sim::{
    run_closed_loop, world::barrett_hand, Arm, ArmModel, Space, Tracker, Vector7, World, DEFAULT_DT,
};
use trajectory::Trajectory;

/// The arm's start posture (rad): elbow bent, the hand in front of the base.
pub const START: [f64; 7] = [0.3, 0.3, 0.0, 2.0, 0.0, -0.6, 0.0];

/// How well the arm followed a reference.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tracking {
    /// Control steps run (one per reference step).
    pub steps: usize,
    /// RMS distance between the measured and the reference position.
    pub rms: f64,
    /// Distance between where the arm ended and the reference's last position.
    pub final_error: f64,
    /// Control steps during which a torque saturated.
    pub saturated_steps: usize,
}

/// Euclidean distance between two points.
pub fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p - q).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The simulated WAM with a BarrettHand, at rest in [`START`].
///
/// # Errors
/// Those of [`Arm::new`] and [`World::new`].
pub fn wam() -> Result<World, ExampleError> {
    let arm = Arm::new(ArmModel::wam7(), Vector7::from(START), DEFAULT_DT)?;
    Ok(World::new(arm, barrett_hand(), 1)?)
}

/// The state `[x, dx]` of `world` as `space` sees it (joint angles or the
/// tool point).
///
/// # Errors
/// Those of [`Tracker::new`] and [`Tracker::state`].
pub fn measure(world: &World, space: &Space, dt: f64) -> Result<Vec<f64>, ExampleError> {
    let tracker = Tracker::new(space.clone(), dt, DEFAULT_DT, Vector7::from(START))?;
    let d = tracker.command_dim();
    let mut xi = vec![0.0; 2 * d];
    let (q, qd) = world.measured();
    tracker.state(world.arm().model(), q, qd, &mut xi)?;
    Ok(xi)
}

/// Tracks `traj` (retrieved at period `dt`) on `world` in `space`: the
/// infinite-horizon LQR of each step on the double integrator, `R = r I`,
/// its acceleration command turned into torques at the simulator's rate.
///
/// # Errors
/// Those of the LQR (a reference of another dimension than `space`'s) and
/// of the simulation.
pub fn track(
    world: &mut World,
    space: Space,
    traj: &Trajectory,
    dt: f64,
    r: f64,
) -> Result<Tracking, ExampleError> {
    let d = traj.position_dim();
    let reference = Reference::new(
        d,
        traj.nb_deriv(),
        traj.zeta_hat(),
        traj.position_covariances(),
    )?;
    let mut lqr =
        LqrTracker::infinite_horizon(DoubleIntegrator::new(d, dt)?, &reference, r, false)?;
    let tracker = Tracker::new(space.clone(), dt, DEFAULT_DT, Vector7::from(START))?;
    let trace = run_closed_loop(world, &tracker, &mut lqr, traj.len())?;
    let x = traj.positions();
    let sq: f64 = trace
        .state
        .iter()
        .enumerate()
        .map(|(t, xi)| distance(&xi[..d], &x[t * d..(t + 1) * d]).powi(2))
        .sum();
    let end = measure(world, &space, dt)?;
    Ok(Tracking {
        steps: traj.len(),
        rms: (sq / traj.len() as f64).sqrt(),
        final_error: distance(&end[..d], &x[x.len() - d..]),
        saturated_steps: trace.saturated_steps,
    })
}
