//! `squeal compare SCENE`: run both backends and compare the normalised contact forces;
//! exit 4 when they disagree beyond the tolerance, so a script can use it as a check.

use super::{check_engine_sampling, default_out, load, Failure, OutDir};
use crate::analysis::compare::compare_recorded;
use crate::output::write_atomic;
use crate::report::{figures, text};
use crate::scene::Scene;
use crate::settings::SpringMode;
use std::path::{Path, PathBuf};

/// Engine settings given on the command line in place of the scene's.
pub(super) struct Overrides {
    pub springs: Option<String>,
    pub engine_dt: Option<f64>,
    pub substeps: Option<usize>,
}

pub(super) fn compare(
    path: &Path,
    out: Option<PathBuf>,
    tolerance: f64,
    o: Overrides,
    plot: bool,
    set: &[String],
) -> Result<(), Failure> {
    let super::Loaded {
        mut scene,
        src,
        overrides,
    } = load(path, set)?;
    if !(tolerance > 0.0 && tolerance.is_finite()) {
        return Err(Failure::argument(
            "--tolerance",
            format!("must be positive (got {tolerance})"),
        ));
    }
    if let Some(s) = o.springs {
        scene.engine.springs = match s.as_str() {
            "force" => SpringMode::Force,
            "joint" => SpringMode::Joint,
            _ => {
                return Err(Failure::argument(
                    "--springs",
                    format!("must be \"force\" or \"joint\" (got \"{s}\")"),
                ))
            }
        };
    }
    // Numeric engine settings go through the scene's own validation, as keys.
    let mut keys = Vec::new();
    if let Some(dt) = o.engine_dt {
        keys.push(("engine.dt".to_string(), dt));
    }
    if let Some(n) = o.substeps {
        keys.push(("engine.substeps".to_string(), n as f64));
    }
    if !keys.is_empty() {
        let s = Scene::parse_with(&src, path, &keys)?;
        scene.engine.dt = s.engine.dt;
        scene.engine.substeps = s.engine.substeps;
    }
    check_engine_sampling(&scene, path)?;
    let dir = OutDir::create(&out.unwrap_or_else(|| default_out(path, "-compare")))?;
    let (cmp, ode, eng) = compare_recorded(&scene, tolerance).map_err(Failure::run(path))?;
    write_atomic(&dir.file("compare.json"), overrides.finish(cmp.to_json()).as_bytes())
        .map_err(Failure::write(&dir.dest("compare.json")))?;
    if plot {
        figures::overlay(&dir.file("compare.svg"), &scene, &cmp, &ode, &eng)?;
    }
    let (p, fp) = (dir.dest("compare.json"), dir.dest("compare.svg"));
    dir.commit()?;
    print!("{}", text::comparison(&cmp));
    if plot {
        println!("plot: {}", fp.display());
    }
    println!("wrote {}", p.display());
    if !cmp.agree {
        return Err(Failure::Disagree {
            path: path.to_path_buf(),
            tolerance,
            agree_until: cmp.agree_until,
            max_abs: cmp.max_abs,
        });
    }
    Ok(())
}
