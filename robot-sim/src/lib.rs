//! A simulated 7-DOF backdrivable arm (Barrett WAM), a simulated human
//! partner, a bottle, and scripted demonstrators that record the
//! demonstrations of the paper's two experiments (Rozo et al. 2016,
//! section 4: 4.1 pouring, 4.2 handover and transportation).
//!
//! "Conventions section N" refers to `docs/CONVENTIONS.md` in the repository:
//! The conventions every crate, the CLI and outside tools share.
//!
//! - The arm ([`wam`], [`kinematics`], [`dynamics`], [`arm`]): Barrett's
//!   published DH table and link inertias (sources in [`wam`]), forward
//!   kinematics, geometric Jacobian, Newton-Euler inverse dynamics,
//!   composite-rigid-body mass matrix, forward dynamics through a Cholesky
//!   factor, viscous friction, RK4 at 500 Hz with joint stops and torque
//!   saturation.
//! - Control ([`control`]): acceleration commands (the double integrator of
//!   conventions section 5) turned into torques in joint space (computed torque) or
//!   task space (operational space, null-space damping); any
//!   [`lqr::Controller`] runs at the model rate (0.04 s) with the command
//!   held over the 20 integration steps of each model step.
//! - The world ([`sensors`], [`bottle`], [`human`], [`world`]): noisy
//!   joints, a wrist force-torque sensor, 30 Hz motion capture with dropped
//!   frames, a bottle that pours past its fill level's pouring angle, a
//!   partner who reaches from their own start to their own handover point
//!   along minimum-jerk paths and may wait mid-way;
//!   sensor faults ([`faults`]: dropped, frozen and NaN frames, a lost
//!   tracker, wrist force spikes, NaN joint readings) from a seeded schedule.
//! - Demonstrators ([`demonstrator`]: pouring and handover) record each
//!   demonstration as a [`Table`]: the CSV files that `adhsmm fit` reads
//!   (conventions sections 7-8).
//!
//! ```
//! use gauss::Rng;
//! use robot_sim::{HandoverDemonstrator, PouringDemonstrator, Speed};
//! use robot_sim::{run_closed_loop, Arm, ArmModel, PdController, Space, Tracker, World, DEFAULT_DT};
//!
//! let mut rng = Rng::new(7);
//! // Pouring with a full bottle: columns u0 (input), q6, q7.
//! let pour = PouringDemonstrator::default().record(1.0, &mut rng)?;
//! let mut csv = Vec::new();
//! pour.demonstration.write_to(&mut csv).unwrap();
//! assert!(String::from_utf8(csv).unwrap().starts_with("u0,q6,q7\n"));
//! assert!(pour.poured > 0.7);
//! // Handover with a fast partner: columns x,y,z, then u0,u1,u2 (the hand).
//! let handover = HandoverDemonstrator::default().record(Speed::Fast, &mut rng)?;
//! assert_eq!(handover.demonstration.header, ["x", "y", "z", "u0", "u1", "u2"]);
//!
//! // Closed loop: a controller at dt = 0.04 s commanding joints 6 and 7.
//! let q0 = PouringDemonstrator::default().start;
//! let arm = Arm::new(ArmModel::wam7(), q0, DEFAULT_DT)?;
//! let mut world = World::new(arm, robot_sim::world::barrett_hand(), 1)?;
//! let tracker = Tracker::new(Space::Joint(vec![5, 6]), 0.04, DEFAULT_DT, q0)?;
//! let mut pd = PdController::new(&[q0[5], q0[6] + 1.0], 25.0, 10.0)?;
//! let trace = run_closed_loop(&mut world, &tracker, &mut pd, 75)?;
//! assert!((world.arm().q()[6] - (q0[6] + 1.0)).abs() < 0.01);
//! assert_eq!(trace.state[0].len(), 4);
//! # Ok::<(), robot_sim::SimError>(())
//! ```

pub mod arm;
pub mod bottle;
pub mod control;
pub mod demonstrator;
pub mod dynamics;
mod error;
pub mod faults;
pub mod human;
pub mod kinematics;
pub mod sensors;
pub mod wam;
pub mod world;

pub use arm::{Arm, StepReport, DEFAULT_DT};
pub use bottle::{Bottle, BottleSpec};
pub use control::{run_closed_loop, Gains, PdController, Space, Trace, Tracker};
pub use csv_table::Table;
pub use demonstrator::{HandoverDemo, HandoverDemonstrator, PouringDemo, PouringDemonstrator};
pub use error::SimError;
pub use faults::{FaultSchedule, FaultWindow, SensorFault};
pub use human::{Choice, HandPhase, Human, HumanSpec, Speed, Stance, Stop, POINTING_OFFSET};
pub use wam::{ArmModel, Matrix7, RigidBody, Vector7, NJ};
pub use world::World;
