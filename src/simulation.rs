//! Running a model: the entry point above both backends. The initial state (the statics of
//! `model.initial`) is computed here once and handed to the backend, so both start alike.
//!
//! ```no_run
//! # fn demo(model: &squeal::Model) -> Result<(), squeal::RunError> {
//! use squeal::{run::Discard, settings::Settings, Backend, Simulation};
//! let settings = Settings { t_end: 0.002, ..Settings::default() };
//! let stats = Simulation::new(model).settings(settings).run(Backend::Engine, &mut Discard)?;
//! # Ok(()) }
//! ```

use crate::mechanics::limits::{self, DOP853_REACH, DOPRI5_REACH, LEAPFROG_LIMIT, RK4_LIMIT, SAFETY};
use crate::model::Model;
use crate::run::{Backend, Guard, Observer, RunError, RunStats, SettingsError};
use crate::scene::{Scene, SceneError};
use crate::settings::{Atol, Method, Settings, SpringMode};

/// Loosest relative tolerance accepted: 1 %. Looser, the step control lets errors of the
/// size of the solution through (the issue's rtol = 1 gives mean N/P0 = 8e7).
pub const MAX_RTOL: f64 = 1e-2;
/// Loosest absolute tolerance accepted, as a fraction of the model's smallest contact
/// compression P0/k (the length that sets every contact force): 1 %.
pub const MAX_ATOL_FRACTION: f64 = 1e-2;

/// A model with the settings to run it.
#[derive(Clone, Debug)]
pub struct Simulation<'m> {
    model: &'m Model,
    settings: Settings,
}

impl<'m> Simulation<'m> {
    /// `model` with the default [`Settings`].
    pub fn new(model: &'m Model) -> Self {
        Simulation {
            model,
            settings: Settings::default(),
        }
    }

    /// Replace the settings.
    pub fn settings(mut self, settings: Settings) -> Self {
        self.settings = settings;
        self
    }

    /// The settings a run would use.
    pub fn current_settings(&self) -> &Settings {
        &self.settings
    }

    /// The state a run starts from (`model.initial`: reference or an equilibrium, plus the
    /// perturbation).
    pub fn initial_state(&self) -> Result<Vec<f64>, RunError> {
        Ok(crate::mechanics::statics::initial_state(self.model)?)
    }

    /// Whether the settings can drive `backend` accurately on this model (see
    /// [`Simulation::check_at`]), at the run's start state.
    pub fn check(&self, backend: Backend) -> Result<(), RunError> {
        let y0 = self.initial_state()?;
        Ok(self.check_at(backend, &y0)?)
    }

    /// The settings checks, one place for every command: the ODE's tolerances (rtol at most
    /// [`MAX_RTOL`], atol at most [`MAX_ATOL_FRACTION`] of the smallest P0/k) and RK4's
    /// step; the engine's step and output grid. A fixed step must satisfy
    /// `h omega_max <= SAFETY * limit` ([`limits`]: RK4 2.83, leapfrog 2) with omega_max
    /// the model's highest natural frequency at `y0`.
    pub fn check_at(&self, backend: Backend, y0: &[f64]) -> Result<(), SettingsError> {
        let s = &self.settings;
        let step = |key, value: f64, scheme, limit: f64, springs| {
            let omega = limits::highest_frequency(self.model, y0, springs);
            let hw = SAFETY * limit;
            if value * omega > hw {
                return Err(SettingsError::StepTooLarge {
                    key,
                    value,
                    scheme,
                    omega,
                    limit: hw / omega,
                    hw,
                });
            }
            Ok(())
        };
        match backend {
            Backend::Ode => {
                let sv = &s.solver;
                if sv.method == Method::Rk4 {
                    return step("solver.dt", sv.dt, "RK4", RK4_LIMIT, true);
                }
                if !(sv.rtol <= MAX_RTOL) {
                    return Err(SettingsError::Tolerance {
                        key: "solver.rtol",
                        value: sv.rtol,
                        max: MAX_RTOL,
                        why: "a looser relative tolerance lets errors of the size of the \
                              solution through"
                            .into(),
                    });
                }
                let scale = self.model.contact_compression();
                let r = crate::text::readable;
                let (key, value, max, why) = match sv.atol {
                    Atol::Scalar(a) => (
                        "solver.atol",
                        a,
                        MAX_ATOL_FRACTION * scale,
                        format!(
                            "1 % of the smallest contact compression P0/k = {} m, the \
                             length that sets the contact forces",
                            r(scale)
                        ),
                    ),
                    Atol::Natural(c) => (
                        "solver.atol_scale",
                        c,
                        MAX_ATOL_FRACTION,
                        "the factor that makes a position's tolerance 1 % of its natural size \
                         (the smallest contact compression P0/k)"
                            .to_string(),
                    ),
                };
                let bounded = scale.is_finite() || matches!(sv.atol, Atol::Natural(_));
                if bounded && !(value <= max) {
                    return Err(SettingsError::Tolerance {
                        key,
                        value,
                        max,
                        why,
                    });
                }
                // The step budget against the fewest steps stability allows: a run that
                // cannot finish is refused now, not after max_steps steps of work.
                let (method, reach) = match sv.method {
                    Method::Dop853 => ("DOP853", DOP853_REACH),
                    _ => ("Dormand-Prince 5(4)", DOPRI5_REACH),
                };
                // Without the contacts, which may open during the run: the bound then holds
                // at every state, not only at the start.
                let bare = Model {
                    contacts: Vec::new(),
                    ..self.model.clone()
                };
                let omega = limits::highest_frequency(&bare, y0, true);
                let needed = s.t_end * omega / reach;
                if needed > sv.max_steps as f64 {
                    return Err(SettingsError::StepBudget {
                        method,
                        t_end: s.t_end,
                        omega,
                        reach,
                        needed,
                        max_steps: sv.max_steps,
                    });
                }
                Ok(())
            }
            Backend::Engine => {
                let e = &s.engine;
                let r = s.solver.output_dt / e.dt;
                let n = r.round();
                if n < 1.0 || (r - n).abs() > 1e-9 * n {
                    return Err(SettingsError::OutputStep {
                        output_dt: s.solver.output_dt,
                        dt: e.dt,
                    });
                }
                // Joint mode: rapier integrates the support springs implicitly; the
                // contacts stay explicit in the force hook.
                let springs = e.springs == SpringMode::Force;
                step(
                    "engine.dt",
                    e.dt,
                    "the engine's leapfrog step",
                    LEAPFROG_LIMIT,
                    springs,
                )
            }
        }
    }

    /// Run on `backend`, feeding every output sample to `obs`: the settings checked first
    /// ([`Simulation::check_at`]), every sample under the physics rule of [`Guard`].
    pub fn run(&self, backend: Backend, obs: &mut dyn Observer) -> Result<RunStats, RunError> {
        let y0 = self.initial_state()?;
        self.run_from(backend, &y0, obs)
    }

    /// Run on `backend` from the state `y0` (6 per body) instead of `model.initial`, for
    /// `settings.t_end` (time counted from 0): the flow map of the autonomous model, with the
    /// same checks, events and physics rule as [`Simulation::run`].
    pub fn run_from(
        &self,
        backend: Backend,
        y0: &[f64],
        obs: &mut dyn Observer,
    ) -> Result<RunStats, RunError> {
        let y0 = y0.to_vec();
        self.check_at(backend, &y0)?;
        let mut guard = Guard::new(self.model, obs);
        let r = match backend {
            Backend::Ode => crate::ode::run(self.model, &self.settings, &y0, &mut guard),
            Backend::Engine => crate::engine::run(self.model, &self.settings, &y0, &mut guard),
        };
        match r {
            Ok(stats) => Ok(stats),
            Err(e) => Err(match guard.failure.take() {
                Some(f) => f,
                None => guard.stalled(e),
            }),
        }
    }
}

/// The settings checks of `scene` for each of `backends`, as a scene error (exit 2) that
/// names the key and, when the key is in the file, its line and column. The frequencies
/// are taken at the start state, or at the reference state when the statics fail (the run
/// reports that failure itself).
pub fn check_scene(scene: &Scene, backends: &[Backend]) -> Result<(), SceneError> {
    let sim = Simulation::new(&scene.model).settings(scene_settings(scene));
    let y0 = sim
        .initial_state()
        .unwrap_or_else(|_| scene.model.reference_state());
    for &b in backends {
        if let Err(e) = sim.check_at(b, &y0) {
            // The file's text for the key's line (the one reader: bounded, regular files only).
            let src = crate::scene::read_source(&scene.path).unwrap_or_default();
            return Err(SceneError {
                file: scene.path.clone(),
                line: crate::scene::key_position(&src, e.key()),
                key: Some(e.key().to_string()),
                message: format!("{e} (backend {b})"),
            });
        }
    }
    Ok(())
}

/// The settings of `scene` (its t_end, solver and engine tables).
pub fn scene_settings(scene: &Scene) -> Settings {
    Settings {
        t_end: scene.t_end,
        solver: scene.solver.clone(),
        engine: scene.engine.clone(),
    }
}

/// Run `scene` on `backend`, feeding every output sample to `obs`.
pub fn simulate(
    scene: &Scene,
    backend: Backend,
    obs: &mut dyn Observer,
) -> Result<RunStats, RunError> {
    Simulation::new(&scene.model)
        .settings(scene_settings(scene))
        .run(backend, obs)
}
