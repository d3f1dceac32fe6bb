//! `squeal propensity SCENE --dist KEY=DIST ... --samples N --seed S`: the probability that
//! a design squeals (is linearly unstable) when its keys scatter, by Monte Carlo over the
//! eigenvalue analysis; shards and Slurm array tasks as for `sweep`.

use super::{default_out, load, Failure, OutDir};
use crate::analysis::propensity::{self, Dist, Output, Param, Spec, MAX_SAMPLES};
use crate::analysis::sweep::Shard;
use crate::output::write_atomic;
use std::path::{Path, PathBuf};

/// The propensity command's arguments.
pub(super) struct Args<'a> {
    pub path: &'a Path,
    pub dists: &'a [String],
    pub samples: usize,
    pub seed: u64,
    pub jobs: Option<usize>,
    pub shard: Option<&'a str>,
    pub out: Option<PathBuf>,
    pub set: &'a [String],
    pub figures: bool,
}

/// `--dist KEY=DIST` arguments: each key a key path, given once, not also a `--set` key.
fn params(dists: &[String], set: &[(String, f64)]) -> Result<Vec<Param>, Failure> {
    if dists.is_empty() {
        return Err(Failure::argument("--dist", "give at least one KEY=DIST"));
    }
    let mut out: Vec<Param> = Vec::new();
    for kv in dists {
        let arg = || format!("--dist `{}`", crate::scene::shorten(kv));
        let (k, d) = kv
            .split_once('=')
            .ok_or_else(|| Failure::argument(arg(), "expected KEY=DIST"))?;
        let key = k.trim();
        crate::scene::check_key(key).map_err(|m| Failure::argument(arg(), m))?;
        if out.iter().any(|p| p.key == key) {
            return Err(Failure::argument(arg(), format!("key `{key}` drawn twice")));
        }
        if set.iter().any(|(s, _)| s == key) {
            return Err(Failure::argument(arg(), format!("`{key}` is both drawn and a --set key")));
        }
        let dist = Dist::parse(d).map_err(|m| Failure::argument(arg(), m))?;
        out.push(Param {
            key: key.to_string(),
            dist,
        });
    }
    Ok(out)
}

pub(super) fn propensity(a: Args) -> Result<(), Failure> {
    if a.samples == 0 || a.samples > MAX_SAMPLES {
        return Err(Failure::argument(
            "--samples",
            format!("must be from 1 to {MAX_SAMPLES} (got {})", a.samples),
        ));
    }
    let (shard, array_task) = match a.shard {
        Some(s) => (Shard::parse(s).map_err(|e| Failure::argument("--shard", e))?, false),
        None => match Shard::from_env().map_err(|e| Failure::argument("Slurm array task", e))? {
            Some(s) => (s, true),
            None => (Shard::ALL, false),
        },
    };
    let loaded = load(a.path, a.set)?;
    let spec = Spec {
        scene_src: loaded.src,
        scene_path: a.path.to_path_buf(),
        params: params(a.dists, loaded.overrides.list())?,
        samples: a.samples,
        seed: a.seed,
        overrides: loaded.overrides.list().to_vec(),
    };
    // Unknown or non-numeric keys, or a distribution's mean the scene rejects: exit 2.
    propensity::prepare(&spec).map_err(|e| prepare_failure(&spec, e))?;
    let jobs = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let n = shard.indices(spec.samples).len();
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(n as u64),
        indicatif::ProgressDrawTarget::stderr(),
    );
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} draws, {elapsed} elapsed, eta {eta}")
            .expect("valid template"),
    );
    let out = a.out.unwrap_or_else(|| default_out(a.path, "-propensity"));
    let dir = if array_task { None } else { Some(OutDir::create(&out)?) };
    let t0 = std::time::Instant::now();
    let result = propensity::run(&spec, shard, jobs, &|| bar.inc(1))
        .map_err(|e| prepare_failure(&spec, e))?;
    bar.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    let Some(dir) = dir else {
        // Tasks of one array share OUT: each replaces its own shard directory whole.
        let d = propensity::write_shard(&out, &result).map_err(Failure::write(&out))?;
        println!(
            "drew shard {}/{} ({} draws) on {jobs} thread(s) in {wall:.2} s into {}",
            shard.k,
            shard.n,
            result.draws.len(),
            d.display()
        );
        return Ok(());
    };
    let figures = write(&dir, &result, a.figures && shard == Shard::ALL)?;
    let shown = dir.dest("propensity.json");
    dir.commit()?;
    println!(
        "{} draws (shard {}/{}) on {jobs} thread(s) in {wall:.2} s ({:.0} draws/s)",
        result.draws.len(),
        shard.k,
        shard.n,
        result.draws.len() as f64 / wall.max(1e-9)
    );
    print!("{}", summary(&result));
    for f in figures {
        println!("figure: {}", f.display());
    }
    println!("wrote {}", shown.display());
    Ok(())
}

fn prepare_failure(spec: &Spec, (key, e): (Option<String>, crate::SceneError)) -> Failure {
    match key {
        None => Failure::Scene(e),
        Some(k) => {
            let d = spec.params.iter().find(|p| p.key == k).map(|p| p.dist.mean());
            Failure::argument(
                format!("--dist `{k}`"),
                format!(
                    "the scene at the distribution's mean ({}): {}",
                    d.map(crate::text::exact).unwrap_or_default(),
                    e.message
                ),
            )
        }
    }
}

/// propensity.csv, propensity.json and (with `figures`) the figures, staged in `dir`;
/// returns the figures' shown paths. `merge` writes a merged study with it too.
pub(super) fn write(dir: &OutDir, result: &Output, figures: bool) -> Result<Vec<PathBuf>, Failure> {
    let m = &result.manifest;
    let csv = propensity::csv_text(&m.columns, &result.draws, m.modes);
    write_atomic(&dir.file("propensity.csv"), csv.as_bytes())
        .map_err(Failure::write(&dir.dest("propensity.csv")))?;
    write_atomic(&dir.file("propensity.json"), result.to_json().as_bytes())
        .map_err(Failure::write(&dir.dest("propensity.json")))?;
    if !figures {
        return Ok(Vec::new());
    }
    let files = crate::report::propensity::figures(dir.staging(), result)?;
    Ok(files.iter().map(|f| dir.shown(f)).collect())
}

/// What is printed after a study: p with its interval, what was left out, mechanisms.
pub(super) fn summary(o: &Output) -> String {
    use crate::text::num;
    let r = &o.results;
    let mut s = String::new();
    match r.p_unstable {
        Some(p) => s.push_str(&format!(
            "p_unstable = {} (95% Wilson interval [{}, {}]): {} unstable of {} resolved draws\n",
            num(p, 4),
            num(r.p_unstable_ci95[0], 4),
            num(r.p_unstable_ci95[1], 4),
            r.unstable,
            r.resolved
        )),
        None => s.push_str("no draw has a linear verdict: no probability of instability\n"),
    }
    let left = r.draws - r.resolved;
    if left > 0 {
        s.push_str(&format!(
            "left out of p: {} unresolved, {} without equilibrium, {} invalid, {} failed \
             (over all draws p is between {} and {})\n",
            r.unresolved,
            r.no_equilibrium,
            r.invalid,
            r.failed,
            num(r.p_unstable_if_left_out[0], 4),
            num(r.p_unstable_if_left_out[1], 4)
        ));
    }
    for (m, n) in &r.mechanisms {
        s.push_str(&format!("mechanism {m}: {n} draws\n"));
    }
    s
}
