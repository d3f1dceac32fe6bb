//! `squeal sweep SCENE`: a scene run over a grid of keys, with heat maps of the results.

use super::{check_transient, default_out, load, Failure, OutDir};
use crate::analysis::sweep::{self, Axis, Grid, Output, Shard, Spec};
use crate::output::write_atomic;
use crate::report::maps::{self, Maps};
use crate::run::Backend;
use std::path::{Path, PathBuf};

/// The sweep command's arguments, keys already paired with their value lists.
pub(super) struct Args<'a> {
    pub path: &'a Path,
    /// (dotted key, values as given: FROM:TO:STEP, A,B,C or one value), in grid order.
    pub axes: Vec<(String, String)>,
    pub jobs: Option<usize>,
    pub shard: Option<&'a str>,
    pub backend: Backend,
    pub out: Option<PathBuf>,
    pub transient: f64,
    pub maps: &'a [String],
    pub max_steps: Option<u64>,
}

pub(super) fn sweep(a: Args) -> Result<(), Failure> {
    let grid = grid(a.axes)?;
    // An explicit --shard wins; else a Slurm array task's own (written to OUT/shard-K-of-N).
    let (shard, array_task) = match a.shard {
        Some(s) => (
            Shard::parse(s).map_err(|e| Failure::argument("--shard", e))?,
            false,
        ),
        None => match Shard::from_env().map_err(|e| Failure::argument("Slurm array task", e))? {
            Some(s) => (s, true),
            None => (Shard::ALL, false),
        },
    };
    // The unmodified scene first: its errors keep their line numbers, which the
    // re-parse with the grid's first point cannot give. (Its --set keys are axes.)
    let super::Loaded { scene: base, src, .. } = load(a.path, &[])?;
    check_transient(a.transient, base.t_end)?;
    let spec = Spec {
        scene_src: src,
        scene_path: a.path.to_path_buf(),
        grid,
        backend: a.backend,
        transient: a.transient,
        max_steps: a.max_steps,
    };
    let jobs = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let n = shard.indices(spec.grid.len()).len();
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(n as u64),
        indicatif::ProgressDrawTarget::stderr(),
    );
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} points, {elapsed} elapsed, eta {eta}",
        )
        .expect("valid template"),
    );
    let out = a.out.unwrap_or_else(|| default_out(a.path, "-sweep"));
    if array_task {
        // Tasks of one array share OUT: each replaces its own shard directory whole.
        let t0 = std::time::Instant::now();
        let result = sweep::run(&spec, shard, jobs, &|| bar.inc(1))?;
        bar.finish_and_clear();
        let wall = t0.elapsed().as_secs_f64();
        let d = sweep::write_shard(&out, &result).map_err(Failure::write(&out))?;
        let failed = result
            .rows
            .iter()
            .filter(|r| r.cells.last().is_some_and(|c| !c.is_empty()))
            .count();
        println!(
            "swept shard {}/{} ({} points, {failed} failed) on {jobs} thread(s) in {wall:.2} s into {}",
            shard.k,
            shard.n,
            result.rows.len(),
            d.display()
        );
        return Ok(());
    }
    let dir = OutDir::create(&out)?;
    let t0 = std::time::Instant::now();
    let result = sweep::run(&spec, shard, jobs, &|| bar.inc(1))?;
    bar.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    write_sweep(&dir, &result)?;
    let failed = result
        .rows
        .iter()
        .filter(|r| !r.cells.last().is_some_and(|c| c.is_empty()))
        .count();
    let files = if shard == Shard::ALL {
        write_maps(&dir, &result, a.maps)?
    } else {
        Vec::new()
    };
    let cp = dir.dest("sweep.csv");
    dir.commit()?;
    println!(
        "swept {} of {} grid points (shard {}/{}) on {jobs} thread(s) in {wall:.2} s; {failed} failed",
        result.rows.len(),
        spec.grid.len(),
        shard.k,
        shard.n
    );
    for f in files {
        println!("map: {}", f.display());
    }
    println!("wrote {}", cp.display());
    Ok(())
}

/// The grid of the swept keys: each key once, values parsed, size within the library's
/// limit (checked before any work).
fn grid(axes: Vec<(String, String)>) -> Result<Grid, Failure> {
    if axes.is_empty() {
        return Err(Failure::NothingToSweep);
    }
    let mut grid = Grid { axes: Vec::new() };
    for (key, v) in axes {
        crate::scene::check_key(&key).map_err(|m| Failure::argument(format!("--set `{key}`"), m))?;
        if grid.axes.iter().any(|a| a.key == key) {
            return Err(Failure::SweptTwice(key));
        }
        let values = sweep::parse_values(&v).map_err(|e| Failure::argument(&key, e))?;
        grid.axes.push(Axis { key, values });
    }
    if grid.checked_len().is_none() {
        return Err(Failure::GridTooLarge {
            sizes: grid.axes.iter().map(|a| a.values.len()).collect(),
            max: sweep::MAX_GRID_POINTS,
        });
    }
    Ok(grid)
}

/// sweep.csv and sweep.json into `dir`.
pub(super) fn write_sweep(dir: &OutDir, out: &Output) -> Result<(), Failure> {
    let text = sweep::csv_text(&out.manifest.columns, &out.rows);
    write_atomic(&dir.file("sweep.csv"), text.as_bytes())
        .map_err(Failure::write(&dir.dest("sweep.csv")))?;
    write_atomic(&dir.file("sweep.json"), out.manifest.to_json().as_bytes())
        .map_err(Failure::write(&dir.dest("sweep.json")))?;
    Ok(())
}

/// The heat maps of the default metrics and `extra` ones; says on stderr why there are
/// none when extra maps were asked for but the grid does not have two varying keys.
pub(super) fn write_maps(
    dir: &OutDir,
    out: &Output,
    extra: &[String],
) -> Result<Vec<PathBuf>, Failure> {
    let metrics = maps::map_metrics(out, extra);
    match maps::write_maps(dir.staging(), out, &metrics)? {
        Maps::Written(files) => Ok(files.iter().map(|f| dir.shown(f)).collect()),
        Maps::NotTwoKeys(varying) => {
            if metrics.len() > sweep::default_metrics(&out.manifest.columns).len() {
                eprintln!(
                    "squeal: no heat maps: they need exactly two keys with several values ({varying} here)"
                );
            }
            Ok(Vec::new())
        }
    }
}
