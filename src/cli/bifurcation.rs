//! `squeal bifurcation SCENE --param KEY=FROM:TO:STEP [--out DIR] [--jobs N]`: the
//! equilibrium and its stability over the parameter, Hopf points and the cycle branches born
//! there; writes bifurcation.csv, bifurcation.json and bifurcation.svg.

use super::{start, Failure};
use crate::analysis::bifurcation::{self, Problem};
use crate::output::write_atomic;
use crate::report::bifurcation::{csv, figure, BifurcationReport};
use crate::scene::Scene;
use std::path::{Path, PathBuf};

pub(super) fn bifurcation(
    path: &Path,
    param: &str,
    out: Option<PathBuf>,
    jobs: Option<usize>,
    set: &[String],
) -> Result<(), Failure> {
    let arg = || format!("--param `{param}`");
    let (key, values) = super::param_grid(param)?;
    // Read, --set and lock first: a busy or read-only --out fails before the diagram.
    let super::Started {
        scene: base,
        src,
        overrides,
        dir,
    } = start(path, set, out, "-bifurcation")?;
    if overrides.list().iter().any(|(k, _)| k == key) {
        return Err(Failure::argument(
            arg(),
            format!("`{key}` is both the parameter and a --set key"),
        ));
    }
    // An unknown key or a bad value fails here, naming the key (exit 2).
    Scene::parse_with(&src, path, &[(key.to_string(), values[0])])?;
    let problem = Problem {
        src,
        path: path.to_path_buf(),
        key: key.to_string(),
        values,
    };
    let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let t0 = std::time::Instant::now();
    let d = bifurcation::diagram(&problem, jobs).map_err(|e| Failure::argument("--jobs", e))?;
    let wall = t0.elapsed().as_secs_f64();
    let report = BifurcationReport::new(&base.name, &problem, &d);
    write_atomic(
        &dir.file("bifurcation.csv"),
        csv(&base.model, &d).as_bytes(),
    )
    .map_err(Failure::write(&dir.dest("bifurcation.csv")))?;
    write_atomic(&dir.file("bifurcation.json"), overrides.finish(report.to_json()).as_bytes())
        .map_err(Failure::write(&dir.dest("bifurcation.json")))?;
    let title = format!("{}: bifurcation diagram over {key}", base.name);
    figure(&dir.file("bifurcation.svg"), &title, &report, &d)?;
    let shown = dir.path().to_path_buf();
    dir.commit()?;
    println!(
        "{}: {} grid points of {key}, {} Hopf point(s), {} fold(s), {} grazing, {} stick onset(s), in {wall:.2} s on {jobs} thread(s)",
        base.name,
        problem.values.len(),
        report.hopf_points.len(),
        report.folds.len(),
        report.grazing.len(),
        report.stick_onset.len()
    );
    for (k, h) in report.hopf_points.iter().enumerate() {
        println!(
            "  Hopf {}: {key} = {} ({} Hz, {}, unstable for {} {key})",
            k + 1,
            crate::text::num(h.param, 10),
            crate::text::num(h.frequency_hz, 6),
            h.criticality,
            h.unstable_for
        );
    }
    let num = crate::text::num;
    for f in &report.folds {
        println!(
            "  fold (branch {}): {key} = {} (+- {}), period {} s",
            f.branch_index,
            num(f.param, 10),
            num(f.param_error, 2),
            num(f.period_s, 8)
        );
    }
    for (what, list) in [("grazing", &report.grazing), ("stick onset", &report.stick_onset)] {
        for g in list {
            println!(
                "  {what} of `{}` (branch {}): {key} = {} (+- {})",
                g.crossing.contact,
                g.branch_index,
                num(g.crossing.param, 10),
                num(g.crossing.param_error, 2)
            );
        }
    }
    let mut unresolved = Vec::new();
    for b in report.branches.iter().skip(1) {
        println!(
            "  cycle branch {}: {} points; ends: {}",
            b.index, b.points, b.end
        );
        if let Some(why) = &b.unresolved {
            println!("  cycle branch {} is unresolved: {why}", b.index);
            unresolved.push(format!("cycle branch {} is unresolved: {why}", b.index));
        }
    }
    println!("wrote {}", shown.display());
    if unresolved.is_empty() {
        Ok(())
    } else {
        Err(Failure::NoCycle {
            path: path.to_path_buf(),
            reason: unresolved.join("; "),
        })
    }
}
