//! Run settings of the backends and of the output sampling, apart from the model: the ODE
//! integrator's method and tolerances, the engine's step and spring realisation.

use serde::Deserialize;

/// Integration method of the ODE backend.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Adaptive Dormand-Prince 5(4) with dense output and events.
    Dopri5,
    /// Adaptive Dormand-Prince 8(5,3) (Hairer's DOP853) with 7th-order dense output and events.
    Dop853,
    /// Classical fixed-step Runge-Kutta 4 (for comparisons), step `solver.dt`.
    Rk4,
}

/// Settings of the direct ODE backend and of the output sampling.
#[derive(Clone, Debug, PartialEq)]
pub struct SolverSettings {
    pub method: Method,
    pub rtol: f64,
    pub atol: f64,
    /// Fixed step of RK4, s.
    pub dt: f64,
    pub max_steps: u64,
    /// Output (and statistics) sampling step, s.
    pub output_dt: f64,
}

/// How the engine backend realises the support springs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SpringMode {
    /// Exact Hooke force applied by the force hook each step (agrees with the ODE).
    Force,
    /// rapier's SpringJoint (implicit, numerically damped).
    Joint,
}

/// Settings of the rapier engine backend.
#[derive(Clone, Debug, PartialEq)]
pub struct EngineSettings {
    pub dt: f64,
    pub springs: SpringMode,
    pub half_step_start: bool,
    pub substeps: usize,
}
