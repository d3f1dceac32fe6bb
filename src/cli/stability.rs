//! `squeal stability SCENE [--mu FROM:TO:STEP] [--plot]`: complex eigenvalue analysis about
//! the static equilibrium with friction, the eigenvalue loci over mu, the mode shapes drawn.

use super::{start, Failure};
use crate::analysis::stability;
use crate::analysis::sweep::parse_values;
use crate::output::write_atomic;
use crate::report::stability::StabilityReport;
use crate::report::{figures, text};
use std::path::{Path, PathBuf};

pub(super) fn stability(
    path: &Path,
    out: Option<PathBuf>,
    mu: Option<&str>,
    plot: bool,
    set: &[String],
) -> Result<(), Failure> {
    let super::Started {
        scene,
        overrides,
        dir,
        ..
    } = start(path, set, out, "")?;
    let model = &scene.model;
    let an = stability::analyse(model);
    if let (Err(error), None) = (&an, mu) {
        return Err(Failure::Stability {
            path: path.to_path_buf(),
            error: error.clone(),
        });
    }
    let mus = mu.map(mu_values).transpose()?;
    if let Some(m) = &mus {
        check_loci_size(model, m)?;
    }
    let loci = mus.as_ref().map(|m| stability::loci(model, m));
    let jp = dir.dest("stability.json");
    let report = StabilityReport::new(&scene, &an, loci.as_ref());
    write_atomic(&dir.file("stability.json"), overrides.finish(report.to_json()).as_bytes())
        .map_err(Failure::write(&jp))?;
    if let Some(l) = &loci {
        figures::loci(&dir.file("loci.svg"), &scene, l)?;
    }
    let lp = dir.dest("loci.svg");
    let mp = dir.dest("modes.svg");
    let modes = match (&an, plot) {
        (Ok(an), true) => crate::report::modes::svg(model, an),
        _ => None,
    };
    if let Some(svg) = &modes {
        write_atomic(&dir.file("modes.svg"), svg.as_bytes()).map_err(Failure::write(&mp))?;
    }
    // All files in place before anything is printed (a closed stdout ends the process).
    dir.commit()?;
    match &an {
        Ok(an) => print!("{}", text::stability(&scene.name, an)),
        Err(e) => println!("{} at the scene's friction: no analysis: {e}", scene.name),
    }
    if let Some(l) = &loci {
        print!("{}", text::loci(l));
        print!("{}", loci_changes(l));
        println!("plot: {}", lp.display());
    }
    if modes.is_some() {
        println!("mode shapes: {}", mp.display());
    } else if plot {
        println!("no mode shapes to draw (no analysis at the scene's friction)");
    }
    println!("wrote {}", jp.display());
    Ok(())
}

/// Largest stability.json the loci may write, bytes: 64 MiB (a 1e6-value --mu grid would
/// write 1.6 GB of JSON and a 735 MB SVG, and take 2.6 GB of memory).
pub(super) const MAX_LOCI_BYTES: f64 = 64.0 * 1024.0 * 1024.0;

/// Refuse, before any work, --mu grids whose stability.json would pass [`MAX_LOCI_BYTES`]:
/// one value's entry is computed and measured, and the grid's size estimated from it.
fn check_loci_size(model: &crate::model::Model, mus: &[f64]) -> Result<(), Failure> {
    let Some(&first) = mus.first() else {
        return Ok(());
    };
    let one = stability::loci(model, &[first]);
    // Pretty JSON of one entry, plus the indentation it has inside the file.
    let text = serde_json::to_string_pretty(&one.points).unwrap_or_default();
    let per_value = text.len() as f64 + 4.0 * text.lines().count() as f64;
    let estimate = per_value * mus.len() as f64;
    if estimate > MAX_LOCI_BYTES {
        let most = (MAX_LOCI_BYTES / per_value).floor();
        return Err(Failure::argument(
            "--mu",
            format!(
                "{} values would write about {} MB of stability.json ({} bytes per value): \
                 at most {} values ({} MB) of this model; use a coarser step or a \
                 narrower range",
                mus.len(),
                crate::text::num(estimate / 1e6, 3),
                crate::text::num(per_value, 3),
                most,
                crate::text::num(MAX_LOCI_BYTES / 1e6, 3)
            ),
        ));
    }
    Ok(())
}

/// The --mu values: increasing (the loci bisect the onset between neighbouring values)
/// and non-negative.
fn mu_values(range: &str) -> Result<Vec<f64>, Failure> {
    let v = parse_values(range).map_err(|e| Failure::argument("--mu", e))?;
    if v.iter().any(|m| *m < 0.0) || v.windows(2).any(|w| w[1] <= w[0]) {
        return Err(Failure::argument(
            "--mu",
            "values must be increasing and non-negative",
        ));
    }
    Ok(v)
}

/// Every change of stability the loci located (the first onset is also in `text::loci`),
/// and the intervals they could not resolve.
fn loci_changes(l: &stability::Loci) -> String {
    use crate::text::num;
    let mut o = String::new();
    for c in &l.changes {
        o.push_str(&format!(
            "loci: becomes {} at mu = {} (+- {}), {} at {} Hz{}\n",
            c.becomes,
            num(c.mu, 10),
            num(c.mu_tolerance, 2),
            c.kind,
            num(c.frequency_hz, 6),
            if c.between_grid_points { ", between grid points" } else { "" }
        ));
    }
    for u in &l.unresolved {
        o.push_str(&format!(
            "loci: unresolved between mu = {} and {}: {}\n",
            num(u.from_mu, 10),
            num(u.to_mu, 10),
            u.why
        ));
    }
    o
}
