//! A simulated 7-DOF backdrivable arm (Barrett WAM), a simulated human
//! partner, a bottle, and scripted demonstrators that record the
//! demonstrations of the paper's two experiments (Rozo et al. 2016, section 4).

pub mod arm;
pub mod dynamics;
mod error;
pub mod kinematics;
pub mod wam;

pub use arm::{Arm, StepReport, DEFAULT_DT};
pub use error::SimError;
pub use wam::{ArmModel, Matrix7, RigidBody, Vector7, NJ};
