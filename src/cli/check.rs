//! `squeal check SCENE`: validate a scene and print what it describes.

use super::Failure;
use crate::scene::Scene;
use std::path::Path;

pub(super) fn check(path: &Path) -> Result<(), Failure> {
    let s = Scene::load(path)?;
    // Every backend's settings checks, so `check` accepts only what both would run.
    crate::simulation::check_scene(&s, &[crate::Backend::Ode, crate::Backend::Engine])?;
    print!("{}", s.describe());
    Ok(())
}
