//! Parameter sweeps: a scene run over a grid of any numeric scene keys (re-parsed with
//! [`Scene::parse_with`] at each point), in parallel, with per-point summaries only (never
//! time histories), written as one CSV row per grid point.
//!
//! The grid is the Cartesian product of the axes in the order given, the first axis
//! outermost; point `i` is the same point whatever the thread count or shard. A shard
//! `K/N` runs the points with `i % N == K - 1` (round robin, so neighbouring, similarly
//! expensive points spread over the shards); [`merge`] joins shard outputs back into the
//! bytes a single run writes.

use super::spectrum::ForceBuffer;
use super::stability;
use super::Statistics;
use crate::run::Backend;
use crate::scene::Scene;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

mod grid;
pub(crate) mod join;
mod shard;
pub use grid::{parse_values, Axis, Grid, MAX_GRID_POINTS};
pub use shard::{replace_dir, Shard, SLURM_VARS};

/// What a sweep runs.
#[derive(Clone, Debug)]
pub struct Spec {
    /// Scene text and its path (for messages and the manifest).
    pub scene_src: String,
    pub scene_path: PathBuf,
    pub grid: Grid,
    pub backend: Backend,
    /// Transient cut of the spectra, s (the statistics count every sample, as `run` does).
    pub transient: f64,
    /// Step budget of each point's ODE run, replacing `solver.max_steps` when smaller (a
    /// point that chatters, e.g. sticking at V - dX/dt = 0 under Coulomb friction, would
    /// otherwise spend the scene's 5e7 steps, ~30 s, before failing).
    pub max_steps: Option<u64>,
}

/// Default step budget per sweep point: 300x what a 0.01 s paper run needs (~3e3), 20x
/// the 0.3 s case-1 run (5e4).
pub const DEFAULT_MAX_STEPS: u64 = 1_000_000;

/// One row of sweep.csv (all cells already formatted).
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub index: usize,
    pub cells: Vec<String>,
}

/// FNV-1a 64 of the scene text: the manifest's check that shards ran the same scene.
pub fn fingerprint(s: &str) -> String {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in s.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("{h:016x}")
}

/// Columns of sweep.csv for `base` (the scene at the grid's first point).
pub fn header(base: &Scene, grid: &Grid) -> Vec<String> {
    let mut h = vec!["index".to_string()];
    h.extend(grid.axes.iter().map(|a| a.key.clone()));
    for c in &base.model.contacts {
        for s in ["mean", "pp", "min", "max", "in_contact", "dominant_hz"] {
            h.push(format!("{}.{s}", c.name));
        }
    }
    for b in 0..base.model.bodies.len() {
        if base.model.contacts_of(b).len() >= 2 {
            for s in ["both", "leading_only", "trailing_only", "none"] {
                h.push(format!("{}.{s}", base.model.bodies[b].name));
            }
        }
    }
    h.push("max_growth_rate".into());
    h.push("error".into());
    h
}

fn fmt(v: f64) -> String {
    format!("{v}")
}

/// Grid point `i`'s scene, validated as a run of it would be: the scene with the point's
/// keys, then the settings checks of the sweep's backend. The error is the failed row's
/// reason (`scene: ...` or `settings: ...`).
pub fn point_scene(spec: &Spec, i: usize) -> Result<Scene, String> {
    let mut scene = Scene::parse_with(&spec.scene_src, &spec.scene_path, &spec.grid.overrides(i))
        .map_err(|e| format!("scene: {e}"))?;
    if let Some(m) = spec.max_steps {
        scene.solver.max_steps = scene.solver.max_steps.min(m);
    }
    let sim =
        crate::Simulation::new(&scene.model).settings(crate::simulation::scene_settings(&scene));
    if let Ok(y0) = sim.initial_state() {
        sim.check_at(spec.backend, &y0)
            .map_err(|e| format!("settings: {e}"))?;
    }
    Ok(scene)
}

/// Run grid point `i` of `spec` (its row has `width` cells after the index). A point that
/// fails validation is a failed row with its reason, wherever it is in the grid.
pub fn run_point(spec: &Spec, i: usize, width: usize) -> Row {
    let point = spec.grid.point(i);
    let mut cells: Vec<String> = point.iter().map(|v| fmt(*v)).collect();
    let n_metrics = width - cells.len() - 1;
    let mut errors = Vec::new();
    match point_scene(spec, i) {
        Err(e) => {
            cells.extend(std::iter::repeat_n(String::new(), n_metrics));
            errors.push(e);
        }
        Ok(scene) => {
            let mut stats = Statistics::new(&scene.model, 0.0);
            let mut buf = ForceBuffer::for_scene(&scene, spec.transient);
            let run = crate::simulate(&scene, spec.backend, &mut (&mut stats, &mut buf));
            let mut m = Vec::with_capacity(n_metrics);
            match run {
                Ok(_) => {
                    let dom = buf.dominant();
                    for ((_, c), (_, d)) in stats.contacts().iter().zip(&dom) {
                        m.extend([c.mean, c.pp, c.min, c.max, c.in_contact].map(fmt));
                        m.push(d.dominant_hz.map(fmt).unwrap_or_default());
                    }
                    for f in stats.states().values() {
                        m.extend([f.both, f.leading_only, f.trailing_only, f.none].map(fmt));
                    }
                }
                Err(e) => errors.push(format!("run: {e}")),
            }
            m.resize(n_metrics - 1, String::new());
            match stability::max_growth_rate(&scene.model) {
                Ok(g) => m.push(fmt(g)),
                Err(e) => {
                    m.push(String::new());
                    errors.push(format!("stability: {e}"));
                }
            }
            cells.extend(m);
        }
    }
    cells.push(errors.join("; ").replace(['\n', '\r'], " "));
    let mut all = vec![i.to_string()];
    all.extend(cells);
    Row {
        index: i,
        cells: all,
    }
}

/// The manifest written beside sweep.csv (`sweep.json`): what was swept, so shards can be
/// checked and merged. Holds nothing run-dependent (no wall time), so a merged sweep's
/// manifest equals a single run's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// The squeal version that wrote it (shards of different versions are not merged).
    pub squeal_version: String,
    pub scene_name: String,
    pub scene_file: String,
    /// The scene's hash, [`fingerprint`] of its text.
    pub scene_fingerprint: String,
    pub backend: String,
    pub transient_s: f64,
    /// The step budget per point; absent (never null) when the scene's own is used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_steps: Option<u64>,
    pub grid: Grid,
    pub points: usize,
    pub shard: Shard,
    pub columns: Vec<String>,
}

impl Manifest {
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("manifest serialises");
        s.push('\n');
        s
    }
}

/// This build's version, recorded in every manifest.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// A finished sweep (or shard of one).
pub struct Output {
    pub manifest: Manifest,
    pub rows: Vec<Row>,
}

/// Check the sweep before any work and build the header. The header comes from the
/// unmodified scene (numeric keys cannot change its bodies or contacts). The sweep is bad
/// input only when no point of the whole grid validates (e.g. an unknown key), whatever
/// the shard: the first point's error is returned. Otherwise every point that fails
/// validation becomes a failed row, wherever it is.
pub fn prepare(spec: &Spec) -> Result<(String, Vec<String>), crate::SceneError> {
    let base = Scene::parse(&spec.scene_src, &spec.scene_path)?;
    let valid = (0..spec.grid.len()).any(|i| point_scene(spec, i).is_ok());
    if !valid {
        let first = Scene::parse_with(&spec.scene_src, &spec.scene_path, &spec.grid.overrides(0));
        return Err(match first {
            Err(e) => e,
            Ok(_) => crate::SceneError {
                file: spec.scene_path.clone(),
                line: None,
                key: None,
                message: format!(
                    "no point of the grid can run: {}",
                    point_scene(spec, 0).err().unwrap_or_default()
                ),
            },
        });
    }
    Ok((base.name.clone(), header(&base, &spec.grid)))
}

/// Run `shard` of the sweep on a local pool of `jobs` threads; `progress` is called once
/// per finished point (from worker threads). Rows come back in grid order.
pub fn run(
    spec: &Spec,
    shard: Shard,
    jobs: usize,
    progress: &(dyn Fn() + Sync),
) -> Result<Output, crate::SceneError> {
    let (scene_name, columns) = prepare(spec)?;
    let width = columns.len() - 1;
    let idx = shard.indices(spec.grid.len());
    let rows = par_map(jobs, &idx, |i| {
        let r = run_point(spec, i, width);
        progress();
        r
    });
    Ok(Output {
        manifest: Manifest {
            squeal_version: VERSION.to_string(),
            scene_name,
            scene_file: spec.scene_path.display().to_string(),
            scene_fingerprint: fingerprint(&spec.scene_src),
            backend: spec.backend.to_string(),
            transient_s: spec.transient,
            max_steps: spec.max_steps,
            points: spec.grid.len(),
            grid: spec.grid.clone(),
            shard,
            columns,
        },
        rows,
    })
}

/// `f` of every index in `idx` on a local pool of `jobs` threads, results in `idx`'s order
/// (whatever the thread count): how sweeps and propensity studies run their items.
pub(crate) fn par_map<T: Send>(jobs: usize, idx: &[usize], f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .build()
        .expect("thread pool");
    pool.install(|| idx.par_iter().map(|&i| f(i)).collect())
}

/// sweep.csv text: header, then rows (RFC 4180 quoting where needed).
pub fn csv_text(columns: &[String], rows: &[Row]) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(columns).expect("in-memory write");
    for r in rows {
        w.write_record(&r.cells).expect("in-memory write");
    }
    String::from_utf8(w.into_inner().expect("in-memory flush")).expect("utf-8 cells")
}

/// Write a shard's sweep.csv and sweep.json into `out/shard-K-of-N/`, replacing an earlier
/// run's directory whole ([`replace_dir`]); returns that directory.
pub fn write_shard(out: &Path, result: &Output) -> std::io::Result<PathBuf> {
    let dir = out.join(result.manifest.shard.dir_name());
    let csv = csv_text(&result.manifest.columns, &result.rows);
    let json = result.manifest.to_json();
    replace_dir(
        &dir,
        &[
            ("sweep.csv", csv.as_bytes()),
            ("sweep.json", json.as_bytes()),
        ],
    )?;
    Ok(dir)
}

/// Read a sweep directory (sweep.json + sweep.csv), refusing what a merge cannot trust:
/// rows of the wrong width, an index or a swept value that is not the grid's, a metric
/// cell that is neither empty nor a finite number. Messages name the file and the column.
pub fn read_dir(dir: &Path) -> Result<Output, String> {
    let mp = dir.join("sweep.json");
    let text = std::fs::read_to_string(&mp).map_err(|e| format!("{}: {e}", mp.display()))?;
    let manifest: Manifest =
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", mp.display()))?;
    let cp = dir.join("sweep.csv");
    let mut rd = csv::Reader::from_path(&cp).map_err(|e| format!("{}: {e}", cp.display()))?;
    let head: Vec<String> = rd
        .headers()
        .map_err(|e| format!("{}: {e}", cp.display()))?
        .iter()
        .map(String::from)
        .collect();
    if head != manifest.columns {
        return Err(format!(
            "{}: columns differ from its sweep.json",
            cp.display()
        ));
    }
    let axes = manifest.grid.axes.len();
    let total = manifest.grid.checked_len().unwrap_or(0);
    let mut rows = Vec::new();
    for (r, rec) in rd.records().enumerate() {
        let rec = rec.map_err(|e| format!("{}: {e}", cp.display()))?;
        let line = r + 2;
        let cells: Vec<String> = rec.iter().map(String::from).collect();
        let at = |col: usize| format!("{}: line {line}, column `{}`", cp.display(), head[col]);
        let index: usize = cells
            .first()
            .and_then(|c| c.parse().ok())
            .filter(|&i| i < total)
            .ok_or_else(|| format!("{}: not a grid point's index", at(0)))?;
        for (c, cell) in cells.iter().enumerate().take(head.len() - 1).skip(1) {
            let v = match cell.as_str() {
                "" if c > axes => continue,
                t => t.parse::<f64>().ok().filter(|v| v.is_finite()),
            };
            let Some(v) = v else {
                return Err(format!(
                    "{}: `{}` is not a finite number",
                    at(c),
                    crate::scene::shorten(cell)
                ));
            };
            if c <= axes && v != manifest.grid.point(index)[c - 1] {
                return Err(format!(
                    "{}: {} is not grid point {index}'s value {} (hand-edited?)",
                    at(c),
                    crate::text::exact(v),
                    crate::text::exact(manifest.grid.point(index)[c - 1])
                ));
            }
        }
        rows.push(Row { index, cells });
    }
    Ok(Output { manifest, rows })
}

/// The fields in which two sweep manifests differ (other than the shard), by name.
fn differences(a: &Manifest, b: &Manifest) -> Vec<&'static str> {
    let mut d = Vec::new();
    for (differs, name) in [
        (a.scene_fingerprint != b.scene_fingerprint, "scene_fingerprint (the scene text)"),
        (a.scene_file != b.scene_file, "scene_file"),
        (a.grid != b.grid, "grid"),
        (a.points != b.points, "points"),
        (a.columns != b.columns, "columns"),
        (a.backend != b.backend, "backend"),
        (a.transient_s != b.transient_s, "transient_s"),
        (a.max_steps != b.max_steps, "max_steps"),
    ] {
        if differs {
            d.push(name);
        }
    }
    d
}

/// The words of a sweep's merge messages.
const SWEEP: join::Kind = join::Kind {
    study: "sweep",
    manifest: "sweep.json",
    table: "sweep.csv",
    item: "grid point",
};

/// Join shard outputs, each with the directory it was read from (named in messages), into
/// the complete sweep: same squeal version, scene, grid and columns, every shard 1..N
/// exactly once, each with exactly its grid points (`join::check`). A missing shard is
/// named with the directory its array task writes (`shard-K-of-N`).
pub fn merge(parts: Vec<(PathBuf, Output)>) -> Result<Output, String> {
    let (first_dir, first) = parts.first().ok_or("no shard directories given")?;
    let f = &first.manifest;
    if f.shard.n == 0 || f.grid.checked_len() != Some(f.points) {
        return Err(format!(
            "{} (shard {}/{}): its sweep.json is inconsistent (shard count or grid size)",
            first_dir.display(),
            f.shard.k,
            f.shard.n
        ));
    }
    let infos: Vec<join::Part> = parts
        .iter()
        .map(|(dir, p)| join::Part {
            dir,
            version: &p.manifest.squeal_version,
            shard: p.manifest.shard,
            total: p.manifest.points,
            differences: differences(&p.manifest, f),
            indices: p.rows.iter().map(|r| r.index).collect(),
        })
        .collect();
    join::check(&SWEEP, &infos)?;
    let mut manifest = f.clone();
    manifest.shard = Shard::ALL;
    let rows = join::assemble(
        manifest.points,
        &SWEEP,
        parts.into_iter().flat_map(|(_, p)| p.rows).map(|r| (r.index, r)),
    )?;
    Ok(Output { manifest, rows })
}

/// A metric's values over the rows: a column by name, or `<contact>.loss` = 1 - in_contact.
/// Empty or unparsable cells are None.
pub fn metric(columns: &[String], rows: &[Row], name: &str) -> Option<Vec<Option<f64>>> {
    let (col, loss) = match name.strip_suffix(".loss") {
        Some(c) => (format!("{c}.in_contact"), true),
        None => (name.to_string(), false),
    };
    let j = columns.iter().position(|c| *c == col)?;
    Some(
        rows.iter()
            .map(|r| {
                r.cells
                    .get(j)
                    .and_then(|c| c.parse::<f64>().ok())
                    .filter(|v| v.is_finite())
                    .map(|v| if loss { 1.0 - v } else { v })
            })
            .collect(),
    )
}

/// The default map metrics of a sweep: first contact's contact-loss fraction, last
/// contact's peak to peak (leading loss and trailing pp for the pad), the growth rate.
pub fn default_metrics(columns: &[String]) -> Vec<String> {
    let contacts: Vec<&str> = columns
        .iter()
        .filter_map(|c| c.strip_suffix(".in_contact"))
        .collect();
    let mut m = Vec::new();
    if let Some(c) = contacts.first() {
        m.push(format!("{c}.loss"));
    }
    if let Some(c) = contacts.last() {
        m.push(format!("{c}.pp"));
    }
    m.push("max_growth_rate".into());
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Shard `k` of `n` of a one-axis sweep of 6 points, its rows holding only the index,
    /// read from directory `dir-K`.
    fn part(k: usize, n: usize) -> (PathBuf, Output) {
        (PathBuf::from(format!("dir-{k}")), output(k, n))
    }

    fn output(k: usize, n: usize) -> Output {
        let grid = Grid {
            axes: vec![Axis {
                key: "friction.mu".into(),
                values: vec![0.1, 0.2, 0.3, 0.4, 0.5, 0.6],
            }],
        };
        let shard = Shard { k, n };
        let rows = shard
            .indices(grid.len())
            .into_iter()
            .map(|index| Row {
                index,
                cells: vec![index.to_string()],
            })
            .collect();
        Output {
            manifest: Manifest {
                squeal_version: VERSION.into(),
                scene_name: "s".into(),
                scene_file: "s.toml".into(),
                scene_fingerprint: fingerprint("scene"),
                backend: "ode".into(),
                transient_s: 0.0,
                max_steps: None,
                points: grid.len(),
                grid,
                shard,
                columns: vec!["index".into()],
            },
            rows,
        }
    }

    #[test]
    fn merge_joins_shards_in_grid_order() {
        let m = merge(vec![part(3, 3), part(1, 3), part(2, 3)]).unwrap();
        let idx: Vec<usize> = m.rows.iter().map(|r| r.index).collect();
        assert_eq!(idx, (0..6).collect::<Vec<_>>());
        assert_eq!(m.manifest.shard, Shard::ALL);
    }

    #[test]
    fn merge_names_every_missing_shard() {
        let e = merge(vec![part(2, 4)]).err().unwrap();
        assert_eq!(
            e,
            "3 of 4 shards missing: 1/4 (shard-1-of-4), 3/4 (shard-3-of-4), \
             4/4 (shard-4-of-4) (did an array task fail?)"
        );
        let e = merge(vec![part(1, 2), part(1, 2)]).err().unwrap();
        assert_eq!(e, "shard 1/2 given twice: dir-1 and dir-1");
        // A shard that lost rows is named, with the point it lacks.
        let mut b = part(2, 2);
        b.1.rows.pop();
        let e = merge(vec![part(1, 2), b]).err().unwrap();
        assert_eq!(
            e,
            "dir-2 (shard 2/2): its sweep.csv has 2 of its 3 grid points (grid point 5 is missing: truncated?)"
        );
    }

    #[test]
    fn merge_refuses_other_versions_scenes_and_broken_manifests() {
        let mut b = part(2, 2);
        b.1.manifest.squeal_version = "0.0.1".into();
        let e = merge(vec![part(1, 2), b]).err().unwrap();
        assert!(e.contains("dir-2 (shard 2/2) was written by squeal 0.0.1"), "{e}");
        let mut b = part(2, 2);
        b.1.manifest.scene_fingerprint = fingerprint("another scene");
        b.1.manifest.backend = "engine".into();
        let e = merge(vec![part(1, 2), b]).err().unwrap();
        assert_eq!(
            e,
            "dir-2 (shard 2/2) is not from the same sweep as dir-1 (shard 1/2): their sweep.json \
             differ in scene_fingerprint (the scene text), backend"
        );
        // Hand-edited manifests are refused, not a panic or a huge allocation.
        for (k, n, points) in [(0, 2, 6), (3, 2, 6), (1, 0, 6), (1, 2, usize::MAX)] {
            let mut a = part(1, 2);
            a.1.manifest.shard = Shard { k, n };
            a.1.manifest.points = points;
            let mut b = part(2, 2);
            b.1.manifest.shard.n = n;
            b.1.manifest.points = points;
            assert!(merge(vec![b, a]).is_err(), "k {k} n {n} points {points}");
        }
    }
}
