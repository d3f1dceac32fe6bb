//! propensity.csv (one row per draw) written and read back, and shards of a study joined
//! into the single run's draws, with the refusals of a sweep's merge: foreign, duplicate
//! and missing shards, rows that are not the shard's draws, non-finite cells.

use super::{header, Draw, Manifest, ModeCells, Outcome, Output, Spec};
use crate::analysis::sweep::{join, replace_dir, Shard};
use std::path::{Path, PathBuf};

fn fmt(v: f64) -> String {
    format!("{v}")
}

fn opt(v: Option<f64>) -> String {
    v.map(fmt).unwrap_or_default()
}

/// propensity.csv text: header, then one row per draw (RFC 4180 quoting where needed).
pub fn csv_text(columns: &[String], draws: &[Draw], n_modes: usize) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(columns).expect("in-memory write");
    for d in draws {
        let mut r = vec![d.index.to_string()];
        r.extend(d.values.iter().map(|v| fmt(*v)));
        r.push(d.outcome.as_str().into());
        r.push(opt(d.max_growth_rate));
        r.push(opt(d.growth_bound));
        r.push(opt(d.frequency_hz));
        r.push(d.mechanism.clone().unwrap_or_default());
        for k in 0..n_modes {
            match d.modes.get(k) {
                Some(m) => {
                    r.extend([fmt(m.frequency_hz), fmt(m.growth_rate), opt(m.growth_bound)])
                }
                None => r.extend(std::iter::repeat_n(String::new(), 3)),
            }
        }
        r.push(d.error.clone());
        w.write_record(&r).expect("in-memory write");
    }
    String::from_utf8(w.into_inner().expect("in-memory flush")).expect("utf-8 cells")
}

/// Write a shard's propensity.csv and propensity.json into `out/shard-K-of-N/`, replacing an
/// earlier run's directory whole; returns that directory.
pub fn write_shard(out: &Path, result: &Output) -> std::io::Result<PathBuf> {
    let dir = out.join(result.manifest.shard.dir_name());
    let csv = csv_text(&result.manifest.columns, &result.draws, result.manifest.modes);
    let json = result.to_json();
    replace_dir(
        &dir,
        &[
            ("propensity.csv", csv.as_bytes()),
            ("propensity.json", json.as_bytes()),
        ],
    )?;
    Ok(dir)
}

/// Read a propensity directory (propensity.json + propensity.csv), refusing what a merge
/// cannot trust: columns not the manifest's, an index outside the study, drawn values that
/// are not the seed's draw (hand-edited), a verdict that is not one, a number cell that is
/// neither empty nor finite. Messages name the file, line and column.
pub fn read_dir(dir: &Path) -> Result<Output, String> {
    let mp = dir.join("propensity.json");
    let text = std::fs::read_to_string(&mp).map_err(|e| format!("{}: {e}", mp.display()))?;
    let manifest: Manifest =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", mp.display()))?;
    if manifest.samples > super::MAX_SAMPLES {
        return Err(format!("{}: {} samples is more than a study takes", mp.display(), manifest.samples));
    }
    let keys: Vec<String> = manifest.params.iter().map(|p| p.key.clone()).collect();
    let cp = dir.join("propensity.csv");
    if manifest.columns != header(&keys, manifest.modes) {
        return Err(format!("{}: its columns are not its parameters' and modes'", mp.display()));
    }
    let spec = Spec {
        scene_src: String::new(),
        scene_path: PathBuf::new(),
        params: manifest.params.clone(),
        samples: manifest.samples,
        seed: manifest.seed,
        overrides: Vec::new(),
    };
    let mut rd = csv::Reader::from_path(&cp).map_err(|e| format!("{}: {e}", cp.display()))?;
    let head: Vec<String> = rd
        .headers()
        .map_err(|e| format!("{}: {e}", cp.display()))?
        .iter()
        .map(String::from)
        .collect();
    if head != manifest.columns {
        return Err(format!("{}: columns differ from its propensity.json", cp.display()));
    }
    let np = keys.len();
    let mut draws = Vec::new();
    for (r, rec) in rd.records().enumerate() {
        let rec = rec.map_err(|e| format!("{}: {e}", cp.display()))?;
        let cells: Vec<&str> = rec.iter().collect();
        let at = |c: usize| format!("{}: line {}, column `{}`", cp.display(), r + 2, head[c]);
        let num = |c: usize| -> Result<Option<f64>, String> {
            match cells[c] {
                "" => Ok(None),
                t => t.parse::<f64>().ok().filter(|v| v.is_finite()).map(Some).ok_or_else(|| {
                    format!("{}: `{}` is not a finite number", at(c), crate::scene::shorten(t))
                }),
            }
        };
        let index: usize = cells[0]
            .parse()
            .ok()
            .filter(|&i| i < manifest.samples)
            .ok_or_else(|| format!("{}: not a draw's index", at(0)))?;
        let want = spec.values(index);
        let mut values = Vec::with_capacity(np);
        for j in 0..np {
            let v = num(1 + j)?.ok_or_else(|| format!("{}: empty", at(1 + j)))?;
            if v != want[j] {
                return Err(format!(
                    "{}: {} is not draw {index}'s value {} (hand-edited?)",
                    at(1 + j),
                    crate::text::exact(v),
                    crate::text::exact(want[j])
                ));
            }
            values.push(v);
        }
        let c = 1 + np;
        let outcome = Outcome::parse(cells[c]).ok_or_else(|| format!("{}: not a verdict", at(c)))?;
        let mut modes = Vec::new();
        for k in 0..manifest.modes {
            let b = c + 5 + 3 * k;
            if let (Some(f), Some(g)) = (num(b)?, num(b + 1)?) {
                modes.push(ModeCells {
                    frequency_hz: f,
                    growth_rate: g,
                    growth_bound: num(b + 2)?,
                });
            }
        }
        if !modes.is_empty() && modes.len() != manifest.modes {
            return Err(format!("{}: some modes are empty, others not", at(c + 5)));
        }
        draws.push(Draw {
            index,
            values,
            outcome,
            max_growth_rate: num(c + 1)?,
            growth_bound: num(c + 2)?,
            frequency_hz: num(c + 3)?,
            mechanism: Some(cells[c + 4].to_string()).filter(|m| !m.is_empty()),
            modes,
            error: cells[cells.len() - 1].to_string(),
        });
    }
    Ok(Output::new(manifest, draws))
}

/// The fields in which two manifests differ (other than the shard), by name.
fn differences(a: &Manifest, b: &Manifest) -> Vec<&'static str> {
    [
        (a.scene_fingerprint != b.scene_fingerprint, "scene_fingerprint (the scene text)"),
        (a.scene_file != b.scene_file, "scene_file"),
        (a.seed != b.seed, "seed"),
        (a.samples != b.samples, "samples"),
        (a.params != b.params, "params"),
        (a.modes != b.modes, "modes"),
        (a.columns != b.columns, "columns"),
    ]
    .into_iter()
    .filter_map(|(d, name)| d.then_some(name))
    .collect()
}

/// The words of a propensity merge's messages.
const PROPENSITY: join::Kind = join::Kind {
    study: "propensity study",
    manifest: "propensity.json",
    table: "propensity.csv",
    item: "draw",
};

/// Join shard outputs, each with the directory it was read from, into the complete study:
/// same squeal version, scene, seed and distributions, every shard 1..N exactly once, each
/// with exactly its draws (`join::check`, as for a sweep).
pub fn merge(parts: Vec<(PathBuf, Output)>) -> Result<Output, String> {
    let (_, first) = parts.first().ok_or("no shard directories given")?;
    let f = &first.manifest;
    let infos: Vec<join::Part> = parts
        .iter()
        .map(|(dir, p)| join::Part {
            dir,
            version: &p.manifest.squeal_version,
            shard: p.manifest.shard,
            total: p.manifest.samples,
            differences: differences(&p.manifest, f),
            indices: p.draws.iter().map(|d| d.index).collect(),
        })
        .collect();
    join::check(&PROPENSITY, &infos)?;
    let mut manifest = f.clone();
    manifest.shard = Shard::ALL;
    let draws = join::assemble(
        manifest.samples,
        &PROPENSITY,
        parts.into_iter().flat_map(|(_, p)| p.draws).map(|d| (d.index, d)),
    )?;
    Ok(Output::new(manifest, draws))
}
