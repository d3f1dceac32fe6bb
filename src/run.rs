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
}

impl SettingsError {
    /// The setting's key in a scene file (`solver.dt`, `engine.dt`, `solver.rtol`, ...).
    pub fn key(&self) -> &'static str {
        match self {
            SettingsError::StepTooLarge { key, .. } | SettingsError::Tolerance { key, .. } => key,
            SettingsError::OutputStep { .. } => "solver.output_dt",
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
    #[error("too many steps ({max_steps})")]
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

/// Largest contact force a run may report, in P0: the paper's hammering peaks are a few
/// P0; a thousand is a numerical blow-up, not an impact.
pub const MAX_FORCE_P0: f64 = 1e3;

/// The rule every run obeys, checked on its samples above the backends so that both obey it
/// alike: a run has left the physics when a state or force is not finite, a contact force
/// exceeds [`MAX_FORCE_P0`] times P0, or a body has moved farther from where it started
/// than its own size (its centre's displacement against twice its larger half-extent). A body whose slip speed reaches zero (or changes sign) under a
/// friction law with a jump at zero slip (Coulomb, Stribeck), where the friction it can
/// take, mu(0+) times its normal forces, holds the other tangential forces on it, sticks:
/// the model has no stick phase, so the run fails there too.
pub struct Guard<'a, O: Observer + ?Sized> {
    model: &'a Model,
    /// The model without friction: the tangential forces friction would have to hold.
    frictionless: System<'a>,
    inner: &'a mut O,
    start: Option<Vec<f64>>,
    /// Slip speed of each contact at the previous sample (NaN before the first).
    prev: Vec<f64>,
    /// mu(0+) when the model's friction has a jump at zero slip.
    jump: Option<f64>,
    /// Why the run was stopped, if it was.
    pub failure: Option<RunError>,
}

use crate::mechanics::System;
use crate::model::{Law, Model};

/// mu(0+) of a friction law with a jump at zero slip (None: continuous, e.g. regularised).
fn friction_jump(f: &crate::laws::Friction) -> Option<f64> {
    if f.stick_slip().is_some() {
        return None; // the stick-slip law has its stick phase
    }
    let mu = f.mu(f64::MIN_POSITIVE);
    (mu.abs() > 0.0 && f.mu(0.0) == 0.0).then_some(mu.abs())
}

impl<'a, O: Observer + ?Sized> Guard<'a, O> {
    /// `inner` behind the rule for `model`.
    pub fn new(model: &'a Model, inner: &'a mut O) -> Self {
        Guard {
            model,
            frictionless: System::with_friction(model, model.friction.off()),
            inner,
            start: None,
            prev: vec![f64::NAN; model.contacts.len()],
            jump: friction_jump(&model.friction),
            failure: None,
        }
    }

    /// Slip speed of contact `j` at state `y` (the model's [`crate::model::Slip`] choice).
    fn slip(&self, j: usize, y: &[f64]) -> f64 {
        self.frictionless.slip_speed(j, y)
    }

    /// Whether friction can hold body `b` at state `y` with normal forces `forces` (N/P0):
    /// (|other tangential force|, holding friction) when it can.
    pub fn holds(&self, b: usize, y: &[f64], forces: &[f64]) -> Option<(f64, f64)> {
        let mu0 = self.jump?;
        let m = self.model;
        let mut gaps = vec![None; m.contacts.len()];
        self.frictionless.contact_gaps(y, &mut gaps);
        let engaged: Vec<bool> = gaps.iter().map(|g| g.is_none_or(|g| g < 0.0)).collect();
        let mut q = vec![0.0; 3 * m.bodies.len()];
        self.frictionless.loads(y, &engaged, &mut q);
        let normal: f64 = m
            .contacts
            .iter()
            .zip(forces)
            .filter(|(c, _)| c.body == b && c.law == Law::Paper)
            .map(|(_, f)| f.max(0.0) * m.pretension)
            .sum();
        let (force, holding) = (q[3 * b].abs(), mu0 * normal);
        (force <= holding).then_some((force, holding))
    }

    /// The sticking failure of body `b` at `t`, if friction holds it there.
    fn sticks(&self, t: f64, b: usize, y: &[f64], forces: &[f64]) -> Option<RunError> {
        let (force, holding) = self.holds(b, y, forces)?;
        Some(RunError::Sticks {
            t,
            body: self.model.bodies[b].name.clone(),
            force,
            holding,
        })
    }

    /// A stalled run (the ODE's steps shrink or run out) at a state where a body slides at
    /// the disc speed: that body sticks. Also the ODE's own sticking diagnosis.
    pub fn stalled(&self, e: RunError) -> RunError {
        let RunError::Diverged {
            t, reason, state, ..
        } = &e
        else {
            return e;
        };
        let stall = matches!(
            reason,
            Diverged::Sticking { .. }
                | Diverged::Chatter { .. }
                | Diverged::TooManySteps { .. }
                | Diverged::StepSizeUnderflow { .. }
        );
        if !stall || self.jump.is_none() || state.len() != self.model.state_len() {
            return e;
        }
        let v = self.model.disc_speed;
        let mut forces = vec![0.0; self.model.contacts.len()];
        let engaged = vec![true; forces.len()];
        self.frictionless
            .contact_forces(state, &engaged, &mut forces);
        for f in forces.iter_mut() {
            *f /= self.model.pretension;
        }
        for (j, c) in self.model.contacts.iter().enumerate() {
            if c.law == Law::Paper && self.slip(j, state).abs() <= 1e-6 * v.abs().max(1e-3) {
                // Only where friction can hold the body is it sticking; otherwise the step
                // error (or chatter) stands as it is, with its own numbers.
                if let Some((force, holding)) = self.holds(c.body, state, &forces) {
                    return RunError::Sticks {
                        t: *t,
                        body: self.model.bodies[c.body].name.clone(),
                        force,
                        holding,
                    };
                }
            }
        }
        e
    }

    /// The rule at one sample: the failure, if the run breaks it here.
    fn check(&mut self, t: f64, y: &[f64], forces: &[f64]) -> Option<RunError> {
        let m = self.model;
        if !(y.iter().all(|v| v.is_finite()) && forces.iter().all(|v| v.is_finite())) {
            return Some(RunError::diverged(m, t, Diverged::NonFinite, y));
        }
        for (c, f) in m.contacts.iter().zip(forces) {
            if f.abs() > MAX_FORCE_P0 {
                return Some(RunError::LeftPhysics {
                    t,
                    what: format!(
                        "contact `{}` carries N = {} P0, more than {} P0",
                        c.name,
                        readable(*f),
                        readable(MAX_FORCE_P0)
                    ),
                });
            }
        }
        let start = self.start.get_or_insert_with(|| y.to_vec());
        for (b, body) in m.bodies.iter().enumerate() {
            let o = crate::model::BODY_DOF * b;
            let (dx, dy) = (y[o] - start[o], y[o + 1] - start[o + 1]);
            let size = 2.0 * body.half_width.max(body.half_height);
            // Squared lengths per sample (no hypot); the distance only for the message.
            if dx * dx + dy * dy > size * size {
                let moved = dx.hypot(dy);
                return Some(RunError::LeftPhysics {
                    t,
                    what: format!(
                        "body `{}` has moved {} m from where it started, more than its size {} m",
                        body.name,
                        readable(moved),
                        readable(size)
                    ),
                });
            }
        }
        if self.jump.is_some() {
            let mut failure = None;
            for j in 0..m.contacts.len() {
                let s = self.slip(j, y);
                let p = self.prev[j];
                self.prev[j] = s;
                let crossed = s == 0.0 || (p != 0.0 && p.is_finite() && p.signum() != s.signum());
                if crossed && failure.is_none() && m.contacts[j].law == Law::Paper {
                    failure = self.sticks(t, m.contacts[j].body, y, forces);
                }
            }
            if failure.is_some() {
                return failure;
            }
        }
        None
    }
}

impl<O: Observer + ?Sized> Observer for Guard<'_, O> {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        if let Some(f) = self.check(t, state, forces) {
            self.failure = Some(f);
            return Err(std::io::Error::other("the run broke the physics rule"));
        }
        self.inner.sample(t, state, forces)
    }
}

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

    fn case3() -> crate::Scene {
        let p = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/paper/case3.toml");
        crate::Scene::load(std::path::Path::new(p)).unwrap()
    }

    /// Samples at rest in the reference state with `edit` applied to the second one.
    fn second_sample(model: &Model, edit: impl Fn(&mut [f64], &mut [f64])) -> Option<RunError> {
        let mut inner = Discard;
        let mut g = Guard::new(model, &mut inner);
        let mut y = model.reference_state();
        y[3] = 0.5 * model.disc_speed;
        let mut f = vec![1.0; model.contacts.len()];
        g.sample(0.0, &y, &f).unwrap();
        edit(&mut y, &mut f);
        g.sample(1e-6, &y, &f).err()?;
        g.failure
    }

    #[test]
    fn the_rule_stops_forces_and_displacements_beyond_the_physics() {
        let s = case3();
        let m = &s.model;
        assert!(second_sample(m, |_, f| f[1] = 999.0).is_none());
        let e = second_sample(m, |_, f| f[1] = 1001.0).unwrap();
        assert!(
            e.to_string().contains("`trailing` carries N = 1001 P0"),
            "{e}"
        );
        // The pad is 0.1 m wide: 0.09 m away is within its size, 0.11 m is not.
        assert!(second_sample(m, |y, _| y[0] += 0.09).is_none());
        let e = second_sample(m, |y, _| y[0] += 0.11).unwrap();
        assert!(e.to_string().contains("body `pad` has moved 0.11 m"), "{e}");
        let e = second_sample(m, |y, _| y[4] = f64::NAN).unwrap();
        assert!(
            matches!(
                e,
                RunError::Diverged {
                    reason: Diverged::NonFinite,
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn a_slip_reversal_passes_and_a_held_body_sticks() {
        let s = case3();
        let m = &s.model;
        // At the reference state the supports are unstretched: nothing but friction acts
        // along x, so friction holds a pad that reaches the disc speed.
        let e = second_sample(m, |y, _| y[3] = 1.01 * m.disc_speed).unwrap();
        assert!(matches!(e, RunError::Sticks { .. }), "{e}");
        // Pulled 1 mm along x the supports push with ~2e4 N, more than mu N = 780 N:
        // the slip reverses and the run goes on.
        assert!(second_sample(m, |y, _| {
            y[3] = 1.01 * m.disc_speed;
            y[0] += 1e-3;
        })
        .is_none());
    }
}
