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

    /// Take consecutive samples in one call (one dispatch per batch, not per sample), as if
    /// each were given to [`Observer::sample`] in turn; on an error, the samples before the
    /// failing one are taken.
    fn samples(&mut self, s: &Samples<'_>) -> Result<(), Stopped> {
        for i in 0..s.len() {
            self.sample(s.t[i], s.state(i), s.forces(i))
                .map_err(|error| Stopped { at: i, error })?;
        }
        Ok(())
    }
}

/// Consecutive output samples: times, states (`dim` each) and contact forces (`nc` each).
#[derive(Clone, Copy, Debug)]
pub struct Samples<'a> {
    pub t: &'a [f64],
    /// States, `dim` values per sample, one sample after another.
    pub states: &'a [f64],
    /// Contact forces N/P0, `nc` per sample.
    pub forces: &'a [f64],
    pub dim: usize,
    pub nc: usize,
}

impl<'a> Samples<'a> {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }
    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
    /// State of sample `i`.
    #[inline]
    pub fn state(&self, i: usize) -> &'a [f64] {
        &self.states[i * self.dim..(i + 1) * self.dim]
    }
    /// Contact forces of sample `i`.
    #[inline]
    pub fn forces(&self, i: usize) -> &'a [f64] {
        &self.forces[i * self.nc..(i + 1) * self.nc]
    }
    /// The first `n` samples.
    pub fn prefix(&self, n: usize) -> Samples<'a> {
        Samples {
            t: &self.t[..n],
            states: &self.states[..n * self.dim],
            forces: &self.forces[..n * self.nc],
            ..*self
        }
    }
}

/// An observer's failure within [`Samples`]: the index of the failing sample and its error.
#[derive(Debug)]
pub struct Stopped {
    pub at: usize,
    pub error: std::io::Error,
}

/// Several observers fed from one run.
impl<A: Observer, B: Observer> Observer for (A, B) {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        self.0.sample(t, state, forces)?;
        self.1.sample(t, state, forces)
    }

    /// `A` takes the batch, then `B`; when `A` fails at a sample, `B` has taken the ones
    /// before it (as sample by sample).
    fn samples(&mut self, s: &Samples<'_>) -> Result<(), Stopped> {
        match self.0.samples(s) {
            Ok(()) => self.1.samples(s),
            Err(stop) => {
                self.1.samples(&s.prefix(stop.at))?;
                Err(stop)
            }
        }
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
/// that t_end = 0.01, dt = 1e-6 gives 10 001 samples), each computed without accumulation
/// and never past t_end (60 000 x 1e-5 rounds to 0.6000000000000001: that sample is at 0.6,
/// where a backend stops).
#[derive(Clone, Debug)]
pub struct Sampler {
    dt: f64,
    k: u64,
    last: u64,
    t_end: f64,
}

impl Sampler {
    pub fn new(t_end: f64, dt: f64) -> Sampler {
        Sampler {
            dt,
            k: 0,
            last: (t_end / dt * (1.0 + 1e-12)).floor() as u64,
            t_end,
        }
    }
    /// The next output time, if any is left.
    pub fn next_time(&self) -> Option<f64> {
        (self.k <= self.last).then(|| (self.k as f64 * self.dt).min(self.t_end))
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
    #[error("simulation {} at t = {} s: {reason}; last state: {}", reason.verb(), readable(*.t), describe_state(.bodies, .state))]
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
    /// A setting that cannot give an accurate run of this model, found before the run.
    #[error(transparent)]
    Invalid(#[from] SettingsError),
    /// The run left the physics while staying finite (see [`crate::run::guard`]).
    #[error("the run left the physics at t = {} s: {what}", readable(*.t))]
    LeftPhysics { t: f64, what: String },
    /// A body reached the disc speed where friction can hold it: it would stick, and its
    /// friction law (Coulomb, Stribeck: a jump at zero slip) has no stick phase.
    #[error(
        "at t = {} s body `{body}` slides at the disc speed and friction can hold it there \
         (|net tangential force| {} N <= mu N = {} N): it sticks, and this friction law \
         has no stick phase (Coulomb's sign(Vrel) chatters); friction law = \"stick-slip\" \
         (mu_static, mu_kinetic) models the stick phase, \"regularised\" approximates it",
        readable(*.t), readable(*.force), readable(*.holding)
    )]
    Sticks {
        t: f64,
        body: String,
        /// |sum of the tangential forces other than friction| and the friction that can
        /// hold the body (mu(0+) times its normal forces), N.
        force: f64,
        holding: f64,
    },
}

/// A setting that cannot give an accurate run of a model, naming the setting's key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SettingsError {
    /// An explicit scheme's step above its stability limit for the model's highest frequency.
    #[error(
        "{key} = {} s is too large for {scheme}: the model's highest natural frequency is {} Hz \
         (omega = {} rad/s), so the step must be at most {} s (h omega <= {}, half the \
         scheme's stability limit {})",
        readable(*.value), readable(*.omega / std::f64::consts::TAU), readable(*.omega),
        readable(*.limit), readable(*.hw), readable(*.hw / crate::mechanics::limits::SAFETY)
    )]
    StepTooLarge {
        key: &'static str,
        value: f64,
        scheme: &'static str,
        omega: f64,
        /// The largest accepted step, s, and the h omega it corresponds to.
        limit: f64,
        hw: f64,
    },
    /// A tolerance looser than the loosest that can give an accurate run.
    #[error("{key} = {} is looser than {} ({why})", readable(*.value), readable(*.max))]
    Tolerance {
        key: &'static str,
        value: f64,
        max: f64,
        why: String,
    },
    /// An output step that is not a whole multiple of the engine step.
    #[error(
        "solver.output_dt = {} s is not a whole multiple of engine.dt = {} s: the engine \
         backend samples at its own steps; choose an output step that is a multiple of the \
         engine step", readable(*.output_dt), readable(*.dt)
    )]
    OutputStep { output_dt: f64, dt: f64 },
    /// An adaptive explicit method that cannot reach t_end within its step budget: its
    /// step is bounded by the stability of the model's fastest mode, whatever the tolerance.
    #[error(
        "solver.max_steps = {max_steps} is too few for this model over t_end = {} s: its \
         fastest mode (|lambda| = {} 1/s) bounds the explicit {method} step to at most {} s \
         (h |lambda| <= {}), so the run needs at least {} steps; raise solver.max_steps (or \
         sweep --max-steps), shorten t_end, or check the stiffness and damping values",
        readable(*.t_end), readable(*.omega), readable(*.reach / *.omega), readable(*.reach),
        readable(*.needed)
    )]
    StepBudget {
        method: &'static str,
        t_end: f64,
        omega: f64,
        /// The largest h |lambda| the method's stability region reaches.
        reach: f64,
        needed: f64,
        max_steps: u64,
    },
}

impl SettingsError {
    /// The setting's key in a scene file (`solver.dt`, `engine.dt`, `solver.rtol`, ...).
    pub fn key(&self) -> &'static str {
        match self {
            SettingsError::StepTooLarge { key, .. } | SettingsError::Tolerance { key, .. } => key,
            SettingsError::OutputStep { .. } => "solver.output_dt",
            SettingsError::StepBudget { .. } => "solver.max_steps",
        }
    }
}

/// What stopped a diverging run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Diverged {
    /// The adaptive step fell below its floor.
    #[error("step size {} s below the floor", readable(*.h))]
    StepSizeUnderflow { h: f64 },
    /// The step budget ran out.
    #[error("too many steps ({max_steps}): the step budget ran out")]
    TooManySteps { max_steps: u64 },
    /// A state or force became NaN or infinite.
    #[error("non-finite state or force")]
    NonFinite,
    /// rapier quarantined a body.
    #[error("rapier quarantined a body with non-finite state")]
    Quarantined,
    /// Within 10 us a contact's slip speed changed sign more often than a real oscillation
    /// can, or the steps crawled along its zero slip: friction's jump at zero slip chatters.
    #[error(
        "friction chatter at contact `{contact}`: {steps} steps and {flips} slip reversals \
         within 10 us of simulated time"
    )]
    Chatter {
        contact: String,
        flips: u32,
        steps: u32,
    },
    /// A body slides at the disc speed and Coulomb's sign(Vrel) chatters (with the step error).
    #[error(
        "{cause}: body `{body}` slides at the disc speed, so it sticks and Coulomb friction's \
         sign(Vrel) chatters; friction law = \"stick-slip\" models the stick phase"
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

impl Diverged {
    /// How the run ended, in a word: a spent step budget is a stop, not a divergence.
    fn verb(&self) -> &'static str {
        match self {
            Diverged::TooManySteps { .. } => "stopped",
            Diverged::Sticking { cause, .. } => cause.verb(),
            _ => "diverged",
        }
    }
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
    fn samples(&mut self, s: &Samples<'_>) -> Result<(), Stopped> {
        (**self).samples(s)
    }
}

pub mod guard;
pub use guard::{Guard, MAX_FORCE_P0};

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sampler_ends_on_t_end_when_k_dt_rounds_past_it() {
        assert!(60_000.0 * 1e-5 > 0.6);
        let mut s = Sampler::new(0.6, 1e-5);
        assert_eq!(s.count(), 60_001);
        let mut last = 0.0;
        while let Some(t) = s.next_time() {
            assert!(t <= 0.6 && t >= last);
            last = t;
            s.advance();
        }
        assert_eq!(last, 0.6);
    }
}
