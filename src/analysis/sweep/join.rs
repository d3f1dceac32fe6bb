//! The checks of a merge of shards, for any sharded study (a sweep's grid points, a
//! propensity study's draws): one squeal version, one study, every shard 1..N exactly once,
//! each with exactly its items; then the items in index order.

use super::Shard;
use std::path::Path;

/// The words a merge's messages use for one kind of study.
pub struct Kind {
    /// "sweep", "propensity study".
    pub study: &'static str,
    /// Its manifest and table files: "sweep.json", "sweep.csv".
    pub manifest: &'static str,
    pub table: &'static str,
    /// One item: "grid point", "draw".
    pub item: &'static str,
}

/// What a merge needs to know of one shard: where it was read from, the version that
/// wrote it, its shard, the study's size, the fields its manifest differs in from the first
/// shard's (other than the shard) and the indices of the items it holds.
pub struct Part<'a> {
    pub dir: &'a Path,
    pub version: &'a str,
    pub shard: Shard,
    pub total: usize,
    pub differences: Vec<&'static str>,
    pub indices: Vec<usize>,
}

/// Check `parts` (the first is the reference) as the complete set of shards of one study.
/// A missing shard is named with the directory its array task writes (`shard-K-of-N`).
pub fn check(kind: &Kind, parts: &[Part]) -> Result<(), String> {
    let f = parts.first().ok_or("no shard directories given")?;
    let n = f.shard.n;
    let name = |p: &Part| format!("{} (shard {}/{})", p.dir.display(), p.shard.k, p.shard.n);
    if n == 0 {
        return Err(format!("{}: its {} has no shards", name(f), kind.manifest));
    }
    let mut seen: Vec<Option<&Path>> = vec![None; n];
    for p in parts {
        if p.version != f.version {
            return Err(format!(
                "{} was written by squeal {}, {} by squeal {}",
                name(p),
                p.version,
                name(f),
                f.version
            ));
        }
        if !p.differences.is_empty() {
            return Err(format!(
                "{} is not from the same {} as {}: their {} differ in {}",
                name(p),
                kind.study,
                name(f),
                kind.manifest,
                p.differences.join(", ")
            ));
        }
        if p.shard.n != n {
            return Err(format!(
                "{} and {}: shard counts differ ({} and {n})",
                name(p),
                name(f),
                p.shard.n
            ));
        }
        if p.shard.k == 0 || p.shard.k > n {
            return Err(format!("{}: shard {}/{n} does not exist", p.dir.display(), p.shard.k));
        }
        if let Some(other) = seen[p.shard.k - 1].replace(p.dir) {
            return Err(format!(
                "shard {}/{n} given twice: {} and {}",
                p.shard.k,
                other.display(),
                p.dir.display()
            ));
        }
        // Exactly this shard's items, each once (a truncated or padded table).
        let want = p.shard.indices(p.total);
        if p.indices != want {
            let missing = want.iter().find(|i| !p.indices.contains(i));
            return Err(format!(
                "{}: its {} has {} of its {} {}s{}",
                name(p),
                kind.table,
                p.indices.len(),
                want.len(),
                kind.item,
                match missing {
                    Some(i) => format!(" ({} {i} is missing: truncated?)", kind.item),
                    None => " (in the wrong order, repeated or from another shard)".into(),
                }
            ));
        }
    }
    let missing: Vec<String> = (1..=n)
        .filter(|&k| seen[k - 1].is_none())
        .map(|k| format!("{k}/{n} ({})", Shard { k, n }.dir_name()))
        .collect();
    if !missing.is_empty() {
        return Err(format!(
            "{} of {n} shards missing: {} (did an array task fail?)",
            missing.len(),
            missing.join(", ")
        ));
    }
    Ok(())
}

/// The items of checked shards (each with its index) in index order, `total` in all.
pub fn assemble<R>(total: usize, kind: &Kind, items: impl IntoIterator<Item = (usize, R)>) -> Result<Vec<R>, String> {
    let mut slots: Vec<Option<R>> = std::iter::repeat_with(|| None).take(total).collect();
    for (i, r) in items {
        if let Some(s) = slots.get_mut(i) {
            *s = Some(r);
        }
    }
    slots
        .into_iter()
        .enumerate()
        .map(|(i, r)| r.ok_or_else(|| format!("{} {i} is missing", kind.item)))
        .collect()
}
