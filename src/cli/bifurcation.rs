//! `squeal bifurcation SCENE --param KEY=FROM:TO:STEP`: placeholder.
use super::Failure;
use std::path::{Path, PathBuf};
pub(super) fn bifurcation(
    _p: &Path,
    _param: &str,
    _out: Option<PathBuf>,
    _jobs: Option<usize>,
) -> Result<(), Failure> {
    Ok(())
}
