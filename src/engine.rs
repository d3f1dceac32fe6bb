//! Placeholder: the rapier2d-f64 backend (being written).
use crate::run::{Observer, RunError, RunStats};
use crate::scene::Scene;

/// Run `scene` on the engine backend.
pub fn run(_scene: &Scene, _obs: &mut dyn Observer) -> Result<RunStats, RunError> {
    Err(RunError::Setup(
        "the engine backend is not built yet".into(),
    ))
}
