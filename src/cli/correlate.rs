//! `squeal correlate SCENE [--t-end T] [--out DIR]`: the eigenvalue analysis's dominant mode
//! against the growth rate and frequency fitted from the transient; writes DIR/correlate.json.

use super::{start, Failure};
use crate::analysis::correlate::{self, CorrelateError};
use crate::output::write_atomic;
use crate::simulation::scene_settings;
use crate::text::num;
use std::path::{Path, PathBuf};

pub(super) fn correlate(
    path: &Path,
    out: Option<PathBuf>,
    t_end: Option<f64>,
    set: &[String],
) -> Result<(), Failure> {
    let super::Started {
        scene,
        overrides,
        dir,
        ..
    } = start(path, set, out, "-correlate")?;
    let mut settings = scene_settings(&scene);
    if let Some(t) = t_end {
        if !(t.is_finite() && t > 0.0) {
            return Err(Failure::argument(
                "--t-end",
                "must be a positive number of seconds",
            ));
        }
        settings.t_end = t;
    }
    let run = match t_end {
        Some(_) => correlate::correlate,
        None => correlate::correlate_auto,
    };
    let c = run(&scene.name, &scene.model, settings).map_err(|e| match e {
        CorrelateError::Stability(error) => Failure::Stability {
            path: path.to_path_buf(),
            error,
        },
        CorrelateError::Run(error) => Failure::run(path)(error),
        e => Failure::argument(format!("{} (--t-end)", path.display()), e.to_string()),
    })?;
    let jp = dir.dest("correlate.json");
    write_atomic(&dir.file("correlate.json"), overrides.finish(c.to_json()).as_bytes())
        .map_err(Failure::write(&jp))?;
    // All files in place before anything is printed (a closed stdout ends the process).
    dir.commit()?;
    let w = c.transient.window_s;
    println!(
        "{}: {} mode, contact {}, window {} s to {} s",
        c.scene,
        if c.unstable {
            "dominant unstable"
        } else {
            "slowest decaying"
        },
        c.contact,
        num(w[0], 6),
        num(w[1], 6)
    );
    println!("  window: {}", c.window.reason);
    println!("             growth rate (1/s)   frequency (Hz)");
    println!(
        "  eigenvalue {:>18} {:>16}",
        num(c.cea.growth_rate, 6),
        num(c.cea.frequency_hz, 6)
    );
    println!(
        "  transient  {:>18} {:>16}",
        num(c.transient.growth_rate, 6),
        num(c.transient.frequency_hz, 6)
    );
    println!(
        "  rel. diff. {:>18} {:>16}",
        num(c.rel_diff.growth_rate, 3),
        num(c.rel_diff.frequency_hz, 3)
    );
    println!("wrote {}", jp.display());
    Ok(())
}
