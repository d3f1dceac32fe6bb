//! The mechanics of a model, shared by the ODE backend and every analysis: closed-form
//! kinematics of each body, load assembly from the element laws, and static equilibria.
//!
//! The engine backend does not use this module for its dynamics (it has its own kinematics:
//! rapier poses and parry queries); that independence is what makes the two backends'
//! agreement mean something.

pub mod limits;
pub mod rayleigh;
pub mod statics;
pub mod stick;
pub mod tolerance;
mod system;

pub use system::{set_param, Exactness, Param, System};
