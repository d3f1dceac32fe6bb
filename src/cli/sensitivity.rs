//! `squeal sensitivity SCENE [--keys KEY,...] [--out DIR] [--set ...]`: every mode's
//! growth-rate, frequency and damping-ratio derivatives with respect to numeric scene keys;
//! writes sensitivity.json and sensitivity.svg and prints the table.

use super::{start, Failure};
use crate::analysis::sensitivity::{self, SensitivityError, Skipped};
use crate::output::write_atomic;
use crate::report::sensitivity::{figure, table, SensitivityReport};
use std::path::{Path, PathBuf};

pub(super) fn sensitivity(
    path: &Path,
    keys: Option<&str>,
    out: Option<PathBuf>,
    set: &[String],
) -> Result<(), Failure> {
    let super::Started {
        scene,
        src,
        overrides,
        dir,
    } = start(path, set, out, "-sensitivity")?;
    let (keys, skipped) = match keys {
        Some(list) => (given(&src, path, list)?, Vec::new()),
        None => default_keys(&src, path),
    };
    if keys.is_empty() {
        return Err(Failure::argument("--keys", "no numeric scene key enters the model"));
    }
    let sens = sensitivity::sensitivities(&src, path, &keys).map_err(|e| match e {
        SensitivityError::Stability(error) => Failure::Stability {
            path: path.to_path_buf(),
            error,
        },
        SensitivityError::Key(m) => Failure::argument("--keys", m),
        other => Failure::Analysis {
            path: path.to_path_buf(),
            reason: other.to_string(),
        },
    })?;
    let report = SensitivityReport::new(&scene, &sens, &skipped);
    let jp = dir.dest("sensitivity.json");
    write_atomic(&dir.file("sensitivity.json"), overrides.finish(report.to_json()).as_bytes())
        .map_err(Failure::write(&jp))?;
    let title = format!("{}: growth-rate sensitivities", scene.name);
    let drawn = figure(&dir.file("sensitivity.svg"), &title, &sens)?;
    let sp = dir.dest("sensitivity.svg");
    dir.commit()?;
    print!("{}", table(&scene.name, &sens));
    for s in &skipped {
        println!("left out: {}: {}", s.key, s.why);
    }
    if drawn {
        println!("plot: {}", sp.display());
    }
    println!("wrote {}", jp.display());
    Ok(())
}

/// `--keys A,B,...`: each a number of the scene that enters the model, none twice.
fn given(src: &str, path: &Path, list: &str) -> Result<Vec<String>, Failure> {
    let mut keys: Vec<String> = Vec::new();
    for k in list.split(',').map(str::trim) {
        if k.is_empty() {
            return Err(Failure::argument("--keys", format!("`{list}`: an empty key")));
        }
        if keys.iter().any(|q| q == k) {
            return Err(Failure::argument("--keys", format!("`{k}` given twice")));
        }
        sensitivity::model_key(src, path, k).map_err(|m| Failure::argument("--keys", m))?;
        keys.push(k.to_string());
    }
    Ok(keys)
}

/// Every numeric key of the scene that enters the model, and the others with why not.
fn default_keys(src: &str, path: &Path) -> (Vec<String>, Vec<Skipped>) {
    let mut keys = Vec::new();
    let mut skipped = Vec::new();
    for k in sensitivity::numeric_keys(src) {
        match sensitivity::model_key(src, path, &k) {
            Ok(_) => keys.push(k),
            Err(why) => skipped.push(Skipped { key: k, why }),
        }
    }
    (keys, skipped)
}
