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

impl Method {
    /// The adaptive method a run gets when it names none: DOP853 below rtol 1e-6, where it
    /// needs 1.4-1.7x fewer right-hand sides for the same paper scene (docs/performance.md),
    /// Dormand-Prince 5(4) above, where the two cost the same.
    pub fn for_tolerance(rtol: f64) -> Method {
        if rtol < 1e-6 {
            Method::Dop853
        } else {
            Method::Dopri5
        }
    }
}

/// The adaptive ODE's absolute tolerance: one value for every state component, or each
/// component's natural size times a factor (src/mechanics/tolerance.rs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Atol {
    /// `solver.atol`: the same absolute tolerance (m, rad, m/s, rad/s alike) for every
    /// component, as in Hairer's codes with a scalar ATOL.
    Scalar(f64),
    /// `solver.atol_scale` (default: rtol): component i gets `factor * natural_i`, with
    /// positions scaled by the contact compression P0/k, angles by that over the body's
    /// half-width, velocities by those times the highest natural frequency; never below the
    /// rounding floor of the force sums.
    Natural(f64),
}

impl Atol {
    /// The same kind of tolerance, `by` times tighter or looser.
    pub fn scaled(self, by: f64) -> Atol {
        match self {
            Atol::Scalar(a) => Atol::Scalar(a * by),
            Atol::Natural(c) => Atol::Natural(c * by),
        }
    }
}

/// Settings of the direct ODE backend and of the output sampling.
#[derive(Clone, Debug, PartialEq)]
pub struct SolverSettings {
    pub method: Method,
    pub rtol: f64,
    pub atol: Atol,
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

/// Time-stepping scheme of the engine backend (force springs, half-step start).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Scheme {
    /// One rapier step per engine step: Stormer-Verlet, second order.
    #[default]
    Verlet,
    /// Yoshida's symmetric composition of three Verlet substeps, fourth order, three force
    /// evaluations per step.
    Yoshida4,
    /// Ruth's splitting: third order, three force evaluations per step.
    Ruth3,
    /// McLachlan's Runge-Kutta-Nystrom splitting: fourth order, four force evaluations per
    /// step, an error constant far below Yoshida's.
    McLachlan4,
    /// Blanes and Moan's Runge-Kutta-Nystrom splitting SRKN_11^b: sixth order, eleven force
    /// evaluations per step.
    #[serde(rename = "blanes-moan6")]
    BlanesMoan6,
}

impl Scheme {
    /// Every scheme, in declaration order (for tests, benches and tables over all of them).
    pub const ALL: [Scheme; 5] = [
        Scheme::Verlet,
        Scheme::Yoshida4,
        Scheme::Ruth3,
        Scheme::McLachlan4,
        Scheme::BlanesMoan6,
    ];
}

/// Settings of the rapier engine backend.
#[derive(Clone, Debug, PartialEq)]
pub struct EngineSettings {
    pub dt: f64,
    pub springs: SpringMode,
    pub half_step_start: bool,
    pub substeps: usize,
    pub scheme: Scheme,
}

/// Everything a run needs beside the model: its length and each backend's settings.
///
/// The output step lives in [`SolverSettings::output_dt`] (both backends sample on that
/// grid; the engine needs it to be a whole multiple of its step).
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Simulated time, s.
    pub t_end: f64,
    pub solver: SolverSettings,
    pub engine: EngineSettings,
}

/// Default tolerances and steps: the values a scene file gets when it omits them.
impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            method: Method::for_tolerance(1e-10),
            rtol: 1e-10,
            atol: Atol::Natural(1e-10),
            dt: 1e-7,
            max_steps: 50_000_000,
            output_dt: 1e-6,
        }
    }
}

impl Default for EngineSettings {
    fn default() -> Self {
        EngineSettings {
            dt: 1e-6,
            springs: SpringMode::Force,
            half_step_start: true,
            substeps: 1,
            scheme: Scheme::Verlet,
        }
    }
}

/// 0.01 s (the paper's window) with the default solver and engine settings.
impl Default for Settings {
    fn default() -> Self {
        Settings {
            t_end: 0.01,
            solver: SolverSettings::default(),
            engine: EngineSettings::default(),
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Method::Dopri5 => "Dormand-Prince 5(4)",
            Method::Dop853 => "Dormand-Prince 8(5,3)",
            Method::Rk4 => "RK4",
        })
    }
}

impl std::fmt::Display for SpringMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            SpringMode::Force => "force",
            SpringMode::Joint => "joint",
        })
    }
}
