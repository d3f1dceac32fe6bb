//! `squeal fit SCENE --free KEY=LO:HI ... --target NAME=VALUE[+-SD] ... [--out DIR]`:
//! bounded least squares of free scene keys to targets; writes fit.json and, when the fit
//! converged, fitted.toml (the scene with the fitted values written in, re-read and checked).

use super::{start, Failure};
use crate::analysis::fit::{self, FitError, FitResult, Free, Target};
use crate::output::write_atomic;
use crate::text::num;
use std::path::{Path, PathBuf};

/// fit.json.
#[derive(serde::Serialize)]
struct Report<'a> {
    scene: &'a str,
    scene_file: String,
    method: &'static str,
    /// Fitted value by key as typed.
    #[serde(serialize_with = "by_key")]
    values: (&'a [String], &'a [f64]),
    /// Start by key (a start on a bound moved inside).
    #[serde(serialize_with = "by_key")]
    start: (&'a [String], &'a [f64]),
    #[serde(serialize_with = "by_key")]
    bounds: (&'a [String], &'a [[f64; 2]]),
    /// The free keys in the covariance's order.
    keys: &'a [String],
    #[serde(flatten)]
    fit: &'a FitResult,
}

const METHOD: &str = "Levenberg-Marquardt (MINPACK, levenberg-marquardt crate) on u with key = lo + (hi - lo) (1 + sin u) / 2; a start on a bound moved inside by 1e-3 of the range; a value at a bound is converged only where the cost gradient points outward; residual = (model - target) / (SD, else |target|); eigenvalue targets with exact derivatives (eigenvalue sensitivities), time-run statistics and critical_mu by central differences (step 1e-4 of each key's range); covariance (J^T J)^-1 in the keys' units when every target has an SD and J has full rank.";

fn by_key<S: serde::Serializer, T: serde::Serialize>(v: &(&[String], &[T]), s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeMap;
    let mut m = s.serialize_map(Some(v.0.len()))?;
    for (k, x) in v.0.iter().zip(v.1) {
        m.serialize_entry(k, x)?;
    }
    m.end()
}

pub(super) fn fit(
    path: &Path,
    free: &[String],
    targets: &[String],
    out: Option<PathBuf>,
    set: &[String],
) -> Result<(), Failure> {
    let free: Vec<Free> = free
        .iter()
        .map(|f| Free::parse(f).map_err(|m| Failure::argument(format!("--free `{f}`"), m)))
        .collect::<Result<_, _>>()?;
    let targets: Vec<Target> = targets
        .iter()
        .map(|t| Target::parse(t).map_err(|m| Failure::argument(format!("--target `{t}`"), m)))
        .collect::<Result<_, _>>()?;
    if free.is_empty() || targets.is_empty() {
        return Err(Failure::argument("--free/--target", "give at least one of each"));
    }
    let super::Started {
        scene,
        src,
        overrides,
        dir,
    } = start(path, set, out, "-fit")?;
    if let Some((k, _)) = overrides.list().iter().find(|(k, _)| free.iter().any(|f| &f.key == k)) {
        return Err(Failure::argument("--set", format!("`{k}` is also a --free key")));
    }
    let r = fit::fit(&src, path, &free, &targets).map_err(|e| match e {
        FitError::Input { arg, message } => Failure::argument(arg, message),
        FitError::Failed(reason) => Failure::Analysis {
            path: path.to_path_buf(),
            reason,
        },
    })?;
    let report = Report {
        scene: &scene.name,
        scene_file: scene.path.display().to_string(),
        method: METHOD,
        values: (&r.keys, &r.values),
        start: (&r.keys, &r.start),
        bounds: (&r.keys, &r.bounds),
        keys: &r.keys,
        fit: &r,
    };
    let mut json = serde_json::to_string_pretty(&report).expect("report serialises");
    json.push('\n');
    let jp = dir.dest("fit.json");
    write_atomic(&dir.file("fit.json"), overrides.finish(json).as_bytes()).map_err(Failure::write(&jp))?;
    let tp = dir.dest("fitted.toml");
    if r.converged {
        let text = fitted_text(&src, path, &r)?;
        write_atomic(&dir.file("fitted.toml"), text.as_bytes()).map_err(Failure::write(&tp))?;
    }
    dir.commit()?;
    for (k, (v, s)) in r.keys.iter().zip(r.values.iter().zip(&r.start)) {
        println!("{k} = {} (start {})", crate::text::exact(*v), num(*s, 6));
    }
    for res in &r.residuals {
        println!(
            "{}: model {} target {} residual {}",
            res.target,
            num(res.model, 10),
            num(res.value, 10),
            num(res.residual, 3)
        );
    }
    println!(
        "{} after {} iterations ({} evaluations): {}",
        if r.converged { "converged" } else { "NOT CONVERGED" },
        r.iterations,
        r.evaluations,
        r.termination
    );
    if !r.at_bound.is_empty() {
        println!("at a bound (decided by the bound, not the data): {}", r.at_bound.join(", "));
    }
    println!("wrote {}", jp.display());
    if !r.converged {
        return Err(Failure::Analysis {
            path: path.to_path_buf(),
            reason: format!("the fit did not converge: {}", r.termination),
        });
    }
    println!("wrote {}", tp.display());
    Ok(())
}

/// The scene text with the fitted values written over the free keys (every other line as
/// it was), re-read: it must parse and give back each fitted value exactly.
fn fitted_text(src: &str, path: &Path, r: &FitResult) -> Result<String, Failure> {
    let ov: Vec<(String, f64)> = r.keys.iter().cloned().zip(r.values.iter().copied()).collect();
    let text = crate::scene::apply_overrides(src, path, &ov)?;
    crate::Scene::parse(&text, path)?;
    for (k, v) in &ov {
        if crate::analysis::sensitivity::key_value(&text, k) != Some(*v) {
            return Err(Failure::Analysis {
                path: path.to_path_buf(),
                reason: format!("fitted.toml does not read back `{k}` = {v}"),
            });
        }
    }
    Ok(text)
}
