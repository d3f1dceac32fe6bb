//! `squeal merge SHARD... --out DIR`: join sweep shards into one sweep.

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
