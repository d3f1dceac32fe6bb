//! What every backend shares: the output sampling grid, the observer that consumes samples
//! as they are produced (so a long run never holds its history), and run errors and stats.

use crate::text::readable;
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
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> std::io::Result<()>;
}

/// Several observers fed from one run.
impl<A: Observer, B: Observer> Observer for (A, B) {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        self.0.sample(t, state, forces)?;
        self.1.sample(t, state, forces)
    }
}

/// An observer that does nothing (for timing a run without output).
pub struct Discard;

impl Observer for Discard {
    fn sample(&mut self, _: f64, _: &[f64], _: &[f64]) -> std::io::Result<()> {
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
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The settings cannot drive this model (e.g. an output step the engine cannot sample on).
    #[error("{0}")]
    Settings(String),
    /// The model has no state to start from (no static equilibrium).
    #[error(transparent)]
    Equilibrium(#[from] crate::mechanics::statics::EquilibriumError),
    /// The integration diverged or stalled at time `t`.
    #[error("simulation diverged at t = {} s: {reason}; last state: {}", readable(*.t), describe_state(.bodies, .state))]
    Diverged {
        t: f64,
        reason: Diverged,
        /// The last state (6 per body) and the names of the bodies, in model order.
        state: Vec<f64>,
        bodies: Vec<String>,
    },
    /// An observer failed (e.g. writing output).
    #[error("output: {0}")]
    Output(#[from] std::io::Error),
}

/// What stopped a diverging run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Diverged {
    /// The adaptive step fell below its floor.
    #[error("step size {} s below the floor", readable(*.h))]
    StepSizeUnderflow { h: f64 },
    /// The step budget ran out.
    #[error("too many steps ({max_steps})")]
    TooManySteps { max_steps: u64 },
    /// A state or force became NaN or infinite.
    #[error("non-finite state or force")]
    NonFinite,
    /// rapier quarantined a body.
    #[error("rapier quarantined a body with non-finite state")]
    Quarantined,
    /// A body slides at the disc speed and Coulomb's sign(Vrel) chatters (with the step error).
    #[error(
        "{cause}: body `{body}` slides at the disc speed, so it sticks and Coulomb friction's \
         sign(Vrel) chatters; friction law = \"regularised\" with v_regularise models sticking"
    )]
    Sticking { body: String, cause: Box<Diverged> },
}

/// Bodies' states as `name: x = .. m, ...`, readable numbers.
pub fn describe_state(bodies: &[String], y: &[f64]) -> String {
    let mut parts = Vec::new();
    for (b, name) in bodies.iter().enumerate() {
        let o = crate::model::BODY_DOF * b;
        if o + crate::model::BODY_DOF > y.len() {
            break;
        }
        parts.push(format!(
            "{name}: x = {} m, y = {} m, theta = {} rad, vx = {} m/s, vy = {} m/s, omega = {} rad/s",
            readable(y[o]),
            readable(y[o + 1]),
            readable(y[o + 2]),
            readable(y[o + 3]),
            readable(y[o + 4]),
            readable(y[o + 5])
        ));
    }
    parts.join("; ")
}

impl RunError {
    /// A divergence of `model` at `t` in state `y`.
    pub fn diverged(model: &crate::model::Model, t: f64, reason: Diverged, y: &[f64]) -> RunError {
        RunError::Diverged {
            t,
            reason,
            state: y.to_vec(),
            bodies: model.bodies.iter().map(|b| b.name.clone()).collect(),
        }
    }
}

impl<O: Observer + ?Sized> Observer for &mut O {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        (**self).sample(t, state, forces)
    }
}
