//! What every backend shares: the output sampling grid, the observer that consumes samples
//! as they are produced (so a long run never holds its history), and run errors and stats.

use std::fmt;

/// Which backend produced a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// Direct ODE integration of the paper's equations.
    Ode,
    /// rapier2d-f64 rigid-body world with force hooks.
    Engine,
}

impl std::str::FromStr for Backend {
    type Err = String;
    fn from_str(s: &str) -> Result<Backend, String> {
        match s {
            "ode" => Ok(Backend::Ode),
            "engine" => Ok(Backend::Engine),
            _ => Err(format!("unknown backend `{s}` (ode or engine)")),
        }
    }
}

impl fmt::Display for Backend {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Backend::Ode => "ode",
            Backend::Engine => "engine",
        })
    }
}

/// Consumes output samples: time, full state (6 per body), and each contact's N/P0.
pub trait Observer {
    /// Take one sample; an error (e.g. a failed write) stops the run.
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> Result<(), String>;
}

/// Several observers fed from one run.
impl<A: Observer, B: Observer> Observer for (A, B) {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> Result<(), String> {
        self.0.sample(t, state, forces)?;
        self.1.sample(t, state, forces)
    }
}

/// An observer that does nothing (for timing a run without output).
pub struct Discard;

impl Observer for Discard {
    fn sample(&mut self, _: f64, _: &[f64], _: &[f64]) -> Result<(), String> {
        Ok(())
    }
}

/// Output times `k * dt`, k = 0..=K, K = floor(t_end / dt) (with a relative slack of 1e-12 so
/// that t_end = 0.01, dt = 1e-6 gives 10 001 samples), each computed without accumulation.
#[derive(Clone, Debug)]
pub struct Sampler {
    dt: f64,
    k: u64,
    last: u64,
}

impl Sampler {
    pub fn new(t_end: f64, dt: f64) -> Sampler {
        Sampler {
            dt,
            k: 0,
            last: (t_end / dt * (1.0 + 1e-12)).floor() as u64,
        }
    }
    /// The next output time, if any is left.
    pub fn next_time(&self) -> Option<f64> {
        (self.k <= self.last).then(|| self.k as f64 * self.dt)
    }
    pub fn advance(&mut self) {
        self.k += 1;
    }
    /// Number of samples on the whole grid.
    pub fn count(&self) -> u64 {
        self.last + 1
    }
}

/// Cost counters of a finished run.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct RunStats {
    pub backend: Backend,
    /// Accepted steps (ODE) or world steps (engine).
    pub steps: u64,
    pub rejected: u64,
    /// Right-hand-side evaluations (ODE) or force-hook evaluations (engine).
    pub rhs_evals: u64,
    /// Wall time of the integration loop, s (set-up and output files excluded).
    pub wall_s: f64,
}

/// Why a run failed.
#[derive(Debug, Clone, thiserror::Error)]
pub enum RunError {
    /// The model cannot be started (e.g. no static equilibrium).
    #[error("{0}")]
    Setup(String),
    /// The integration diverged or stalled.
    #[error("simulation diverged at t = {t:e} s: {reason}; last state: {state}")]
    Diverged {
        t: f64,
        reason: String,
        state: String,
    },
    /// An observer failed (e.g. writing output).
    #[error("output: {0}")]
    Output(String),
}

impl<O: Observer + ?Sized> Observer for &mut O {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> Result<(), String> {
        (**self).sample(t, state, forces)
    }
}
