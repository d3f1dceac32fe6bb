//! `squeal merge SHARD... --out DIR`: join sweep shards into one sweep, or propensity
//! shards (recognised by their propensity.json) into one propensity study.

use super::sweep::{write_maps, write_sweep};
use super::{Failure, OutDir};
use crate::analysis::sweep;
use std::path::{Path, PathBuf};

pub(super) fn merge(shards: &[PathBuf], out: &Path, maps: &[String]) -> Result<(), Failure> {
    // The merged sweep would overwrite that shard's files (and later merges would fail).
    if let Ok(o) = out.canonicalize() {
        if let Some(d) = shards
            .iter()
            .find(|d| d.canonicalize().is_ok_and(|d| d == o))
        {
            return Err(Failure::argument(
                "--out",
                format!(
                    "{} is also a shard given to merge: write the merged sweep elsewhere",
                    d.display()
                ),
            ));
        }
    }
    let propensity = shards.iter().filter(|d| d.join("propensity.json").is_file()).count();
    if propensity > 0 {
        if propensity < shards.len() {
            let other = shards
                .iter()
                .find(|d| !d.join("propensity.json").is_file())
                .expect("one is not a propensity shard");
            return Err(Failure::Shards(format!(
                "{} has no propensity.json, but other shards are propensity shards: \
                 sweep and propensity shards are not merged together",
                other.display()
            )));
        }
        if !maps.is_empty() {
            return Err(Failure::argument("--map", "heat maps are for sweeps, not propensity shards"));
        }
        return merge_propensity(shards, out);
    }
    let parts = shards
        .iter()
        .map(|d| sweep::read_dir(d).map(|o| (d.clone(), o)))
        .collect::<Result<Vec<_>, _>>()
        .map_err(Failure::Shards)?;
    let merged = sweep::merge(parts).map_err(Failure::Shards)?;
    let dir = OutDir::create(out)?;
    write_sweep(&dir, &merged)?;
    let files = write_maps(&dir, &merged, maps)?;
    let cp = dir.dest("sweep.csv");
    dir.commit()?;
    println!(
        "merged {} shards: {} grid points",
        shards.len(),
        merged.rows.len()
    );
    for f in files {
        println!("map: {}", f.display());
    }
    println!("wrote {}", cp.display());
    Ok(())
}

/// Propensity shards joined into the single run's propensity.csv, propensity.json and figures.
fn merge_propensity(shards: &[PathBuf], out: &Path) -> Result<(), Failure> {
    use crate::analysis::propensity;
    let parts = shards
        .iter()
        .map(|d| propensity::read_dir(d).map(|o| (d.clone(), o)))
        .collect::<Result<Vec<_>, _>>()
        .map_err(Failure::Shards)?;
    let merged = propensity::merge(parts).map_err(Failure::Shards)?;
    let dir = OutDir::create(out)?;
    let files = super::propensity::write(&dir, &merged, true)?;
    let shown = dir.dest("propensity.json");
    dir.commit()?;
    println!("merged {} shards: {} draws", shards.len(), merged.draws.len());
    print!("{}", super::propensity::summary(&merged));
    for f in files {
        println!("figure: {}", f.display());
    }
    println!("wrote {}", shown.display());
    Ok(())
}
