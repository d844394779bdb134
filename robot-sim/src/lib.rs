//! A simulated 7-DOF backdrivable arm (Barrett WAM), a simulated human
//! partner, a bottle, and scripted demonstrators that record the
//! demonstrations of the paper's two experiments (Rozo et al. 2016, section 4).

pub mod arm;
pub mod bottle;
pub mod control;
pub mod demonstration;
pub mod demonstrator;
pub mod dynamics;
mod error;
pub mod human;
pub mod kinematics;
pub mod sensors;
pub mod wam;
pub mod world;

pub use arm::{Arm, StepReport, DEFAULT_DT};
pub use bottle::{Bottle, BottleSpec};
pub use control::{run_closed_loop, Gains, PdController, Space, Trace, Tracker};
pub use demonstration::Demonstration;
pub use demonstrator::{HandoverDemo, HandoverDemonstrator, PouringDemo, PouringDemonstrator};
pub use error::SimError;
pub use human::{HandPhase, Human, HumanSpec, Speed};
pub use wam::{ArmModel, Matrix7, RigidBody, Vector7, NJ};
pub use world::World;
