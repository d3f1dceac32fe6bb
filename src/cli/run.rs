//! `squeal run SCENE`: one run, its time series, summary and (with --plot) figures.

use super::{check_engine_sampling, default_out, Failure, OutDir};
use crate::analysis::spectrum::{ForceBuffer, DEFAULT_CAP};
use crate::analysis::Statistics;
use crate::output::{write_atomic, CsvWriter, Summary};
use crate::report::history::History;
use crate::report::plot::ENVELOPE_BUCKETS;
use crate::report::{figures, text};
use crate::run::{Backend, Observer, Sampler};
use crate::scene::Scene;
use std::path::{Path, PathBuf};

pub(super) fn run(
    path: &Path,
    backend: Backend,
    out: Option<PathBuf>,
    no_csv: bool,
    plot: bool,
    transient: f64,
) -> Result<(), Failure> {
    let scene = Scene::load(path)?;
    if backend == Backend::Engine {
        check_engine_sampling(&scene, path)?;
    }
    let dir = OutDir::create(&out.unwrap_or_else(|| default_out(path, "")))?;
    let mut stats = Statistics::new(&scene.model, 0.0);
    let mut buf = ForceBuffer::new(&scene.model, scene.solver.output_dt, transient, DEFAULT_CAP);
    let samples = Sampler::new(scene.t_end, scene.solver.output_dt).count();
    let mut hist = plot.then(|| History::new(&scene.model, samples, ENVELOPE_BUCKETS));
    let csv_path = dir.file("timeseries.csv");
    let run = {
        let mut obs = (&mut stats, (&mut buf, OptObs(hist.as_mut())));
        if no_csv {
            crate::simulate(&scene, backend, &mut obs)
        } else {
            let mut csv =
                CsvWriter::create(&csv_path, &scene.model).map_err(Failure::write(&csv_path))?;
            let r = crate::simulate(&scene, backend, &mut (&mut csv, &mut obs));
            if r.is_ok() {
                csv.commit().map_err(Failure::write(&csv_path))?;
            }
            r
        }
    };
    let run = run.map_err(Failure::run(path))?;
    let mut summary = Summary::new(&scene, &stats, &run);
    summary.spectrum = buf.dominant().into_iter().collect();
    let sum_path = dir.file("summary.json");
    write_atomic(&sum_path, summary.to_json().as_bytes()).map_err(Failure::write(&sum_path))?;
    print!("{}", text::summary_table(&summary));
    if let Some(h) = hist {
        let title = format!("{} [{}]", scene.name, run.backend);
        let fp = dir.file("forces.svg");
        figures::forces(&fp, &title, &scene, h)?;
        let sp = dir.file("spectrum.svg");
        figures::spectrum(&sp, &title, &buf)?;
        println!("plots: {}, {}", fp.display(), sp.display());
    }
    println!("wrote {}", dir.path.display());
    dir.keep();
    Ok(())
}

/// An optional observer.
struct OptObs<'a, O: Observer>(Option<&'a mut O>);

impl<O: Observer> Observer for OptObs<'_, O> {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> Result<(), String> {
        match &mut self.0 {
            Some(o) => o.sample(t, state, forces),
            None => Ok(()),
        }
    }
}
