//! `squeal report SCENE`: one run plus the eigenvalue analysis, presented as one
//! self-contained page DIR/report.html (with DIR/summary.json and the page's SVG figures
//! beside it).

use super::progress::Progress;
use super::{check_engine_sampling, check_transient, start, Failure};
use crate::analysis::spectrum::{ForceBuffer, DEFAULT_CAP};
use crate::analysis::{stability, Statistics};
use crate::output::{write_atomic, Summary};
use crate::report::animation::Frames;
use crate::report::figures;
use crate::report::history::History;
use crate::report::html::{page, Content};
use crate::report::plot::ENVELOPE_BUCKETS;
use crate::run::{Backend, Sampler};
use std::path::{Path, PathBuf};

pub(super) fn report(
    path: &Path,
    backend: Backend,
    out: Option<PathBuf>,
    transient: f64,
    set: &[String],
) -> Result<(), Failure> {
    let super::Started {
        scene,
        overrides,
        dir,
        ..
    } = start(path, set, out, "-report")?;
    check_transient(transient, scene.t_end)?;
    if backend == Backend::Engine {
        check_engine_sampling(&scene, path)?;
    }
    let model = &scene.model;
    let samples = Sampler::new(scene.t_end, scene.solver.output_dt).count();
    let mut stats = Statistics::new(model, 0.0);
    let mut buf = ForceBuffer::new(model, scene.solver.output_dt, transient, DEFAULT_CAP);
    let mut hist = History::new(model, samples, ENVELOPE_BUCKETS);
    let mut frames = Frames::new(samples);
    let run = {
        let mut progress = Progress::new(scene.t_end);
        crate::simulate(
            &scene,
            backend,
            &mut (
                &mut stats,
                (&mut buf, (&mut hist, (&mut frames, &mut progress))),
            ),
        )
    }
    .map_err(Failure::run(path))?;
    let mut summary = Summary::new(&scene, &stats, &run);
    summary.spectrum = buf.dominant().into_iter().collect();
    write_atomic(
        &dir.file("summary.json"),
        overrides.finish(summary.to_json()).as_bytes(),
    )
    .map_err(Failure::write(&dir.dest("summary.json")))?;
    let title = format!("{} [{}]", scene.name, run.backend);
    let (fp, sp) = (dir.file("forces.svg"), dir.file("spectrum.svg"));
    figures::forces(&fp, &title, &scene, hist)?;
    figures::spectrum(&sp, &title, &buf)?;
    let read = |p: &Path| std::fs::read_to_string(p).map_err(Failure::write(p));
    let (forces_svg, spectrum_svg) = (read(&fp)?, read(&sp)?);
    let an = stability::analyse(model, model.friction);
    let description = scene.describe();
    let modes = an
        .as_ref()
        .ok()
        .and_then(|an| crate::report::modes::svg(model, an));
    let html = page(&Content {
        scene: &scene.name,
        scene_file: &scene.path.display().to_string(),
        description: &description,
        set: overrides.list(),
        summary: &summary,
        stability: an.as_ref().map_err(|e| e.to_string()),
        forces_svg: &forces_svg,
        spectrum_svg: &spectrum_svg,
        mode_shapes_svg: modes.as_deref(),
        frames: &frames.to_json(model),
    });
    let hp = dir.dest("report.html");
    write_atomic(&dir.file("report.html"), html.as_bytes()).map_err(Failure::write(&hp))?;
    dir.commit()?;
    println!(
        "{} [{}]: {} frames in the animation (every {} sample(s)), {} kB",
        scene.name,
        run.backend,
        frames.len(),
        frames.stride(),
        html.len().div_ceil(1000)
    );
    println!("wrote {}", hp.display());
    Ok(())
}
