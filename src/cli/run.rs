//! `squeal run SCENE`: one run, its time series, summary and (with --plot) figures.

use super::progress::Progress;
use super::{check_transient, start, Failure};
use crate::output::{write_atomic, CsvWriter, SummaryObserver};
use crate::report::history::History;
use crate::report::plot::ENVELOPE_BUCKETS;
use crate::report::{figures, text};
use crate::run::{Backend, Observer, Sampler};
use std::path::{Path, PathBuf};

pub(super) fn run(
    path: &Path,
    backend: Backend,
    out: Option<PathBuf>,
    no_csv: bool,
    plot: bool,
    transient: f64,
    set: &[String],
) -> Result<(), Failure> {
    let super::Started {
        scene,
        overrides,
        dir,
        ..
    } = start(path, set, out, "")?;
    check_transient(transient, scene.t_end)?;
    crate::simulation::check_scene(&scene, &[backend])?;
    if backend == Backend::Ode {
        if let Ok(y0) = crate::Simulation::new(&scene.model).initial_state() {
            let w = crate::mechanics::tolerance::floor_warning(&scene.model, &y0, &scene.solver);
            w.iter().for_each(|w| eprintln!("squeal: warning: {w}"));
        }
    }
    let mut watch = SummaryObserver::new(&scene, transient);
    let samples = Sampler::new(scene.t_end, scene.solver.output_dt).count();
    let mut hist = plot.then(|| History::new(&scene.model, samples, ENVELOPE_BUCKETS));
    let csv_path = dir.file("timeseries.csv");
    let run = {
        let mut progress = Progress::new(scene.t_end);
        let mut obs = (&mut watch, (OptObs(hist.as_mut()), &mut progress));
        let r = if no_csv {
            crate::simulate(&scene, backend, &mut obs)
        } else {
            let shown = dir.dest("timeseries.csv");
            let mut csv = CsvWriter::create(&csv_path, &shown, &scene.model)
                .map_err(Failure::write(&shown))?;
            let r = crate::simulate(&scene, backend, &mut (&mut csv, &mut obs));
            if r.is_ok() {
                csv.commit().map_err(Failure::write(&shown))?;
            }
            r
        };
        progress.finish();
        r
    };
    let run = run.map_err(Failure::run(path))?;
    let summary = watch.summary(&scene, &run);
    let sum_path = dir.file("summary.json");
    write_atomic(&sum_path, overrides.finish(summary.to_json()).as_bytes())
        .map_err(Failure::write(&dir.dest("summary.json")))?;
    let plots = hist.is_some();
    if let Some(h) = hist {
        let title = format!("{} [{}]", scene.name, run.backend);
        figures::forces(&dir.file("forces.svg"), &title, &scene, h)?;
        figures::spectrum(&dir.file("spectrum.svg"), &title, watch.spectra())?;
    }
    // All files in place before anything is printed (a closed stdout ends the process).
    let (fp, sp) = (dir.dest("forces.svg"), dir.dest("spectrum.svg"));
    let shown = dir.path().to_path_buf();
    dir.commit()?;
    text::print_warnings(&summary.warnings);
    print!("{}", text::summary_table(&summary));
    if plots {
        println!("plots: {}, {}", fp.display(), sp.display());
    }
    println!("wrote {}", shown.display());
    Ok(())
}

/// An optional observer.
struct OptObs<'a, O: Observer>(Option<&'a mut O>);

impl<O: Observer> Observer for OptObs<'_, O> {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        match &mut self.0 {
            Some(o) => o.sample(t, state, forces),
            None => Ok(()),
        }
    }
}
