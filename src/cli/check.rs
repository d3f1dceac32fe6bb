//! `squeal check SCENE`: validate a scene and print what it describes.

use super::Failure;
use crate::scene::Scene;
use std::path::Path;

pub(super) fn check(path: &Path) -> Result<(), Failure> {
    let s = Scene::load(path)?;
    print!("{}", s.describe());
    Ok(())
}
