//! LQR tracking controllers for the ADHSMM toolkit (Rozo et al. 2016,
//! eq. 21-22; SPEC section 5): the [`Controller`] trait that the robot
//! simulator drives, a DARE solver, infinite-horizon gains with
//! `Q_t = (Sigma^x_t)^-1`, and the finite-horizon batch LQR.

mod controller;
mod error;

pub use controller::Controller;
pub use error::LqrError;
