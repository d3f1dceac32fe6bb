//! Running a model: the entry point above both backends.

use crate::run::{Backend, Observer, RunError, RunStats};
use crate::scene::Scene;

/// Run `scene` on `backend`, feeding every output sample to `obs`.
pub fn simulate(
    scene: &Scene,
    backend: Backend,
    obs: &mut dyn Observer,
) -> Result<RunStats, RunError> {
    match backend {
        Backend::Ode => crate::ode::run(scene, obs),
        Backend::Engine => crate::engine::run(scene, obs),
    }
}
