//! `squeal check SCENE`: validate a scene and print what it describes.

use super::{load, Failure};
use std::path::Path;

pub(super) fn check(path: &Path, set: &[String]) -> Result<(), Failure> {
    let l = load(path, set)?;
    let s = l.scene;
    // Every backend's settings checks, so `check` accepts only what both would run.
    crate::simulation::check_scene(&s, &[crate::Backend::Ode, crate::Backend::Engine])?;
    print!("{}", s.describe());
    for (k, v) in l.overrides.list() {
        println!("set by --set: {k} = {}", crate::text::exact(*v));
    }
    Ok(())
}
