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

use crate::model::Model;
use crate::run::{Backend, Observer, RunError, RunStats};
use crate::scene::Scene;
use crate::settings::Settings;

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

    /// Run on `backend`, feeding every output sample to `obs`.
    pub fn run(&self, backend: Backend, obs: &mut dyn Observer) -> Result<RunStats, RunError> {
        let y0 = self.initial_state()?;
        match backend {
            Backend::Ode => crate::ode::run(self.model, &self.settings, &y0, obs),
            Backend::Engine => crate::engine::run(self.model, &self.settings, &y0, obs),
        }
    }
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
