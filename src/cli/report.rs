//! `squeal report SCENE`: one run plus the eigenvalue analysis, presented as one
//! self-contained page DIR/report.html (with DIR/summary.json and the page's SVG figures
//! beside it).

use super::progress::Progress;
use super::{check_engine_sampling, check_transient, start, Failure};
use crate::analysis::spectrum::ForceBuffer;
use crate::analysis::{stability, Statistics};
use crate::output::{write_atomic, Summary};
use crate::analysis::table::{PaperRow, PAPER_SCENES, PAPER_TABLE1};
use crate::analysis::validity::Validity;
use crate::report::animation::{mode_json, Frames};
use crate::report::spectrogram;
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
    let mut buf = ForceBuffer::for_scene(&scene, transient);
    let mut hist = History::new(model, samples, ENVELOPE_BUCKETS);
    let mut frames = Frames::new(samples);
    let mut valid = Validity::new(model);
    let run = {
        let mut progress = Progress::new(scene.t_end);
        crate::simulate(
            &scene,
            backend,
            &mut (
                &mut stats,
                (&mut buf, (&mut hist, (&mut frames, (&mut valid, &mut progress)))),
            ),
        )
    }
    .map_err(Failure::run(path))?;
    let mut summary = Summary::new(&scene, &stats, &run);
    summary.spectrum = buf.dominant().into_iter().collect();
    summary.warnings = valid.warnings();
    write_atomic(
        &dir.file("summary.json"),
        overrides.finish(summary.to_json()).as_bytes(),
    )
    .map_err(Failure::write(&dir.dest("summary.json")))?;
    let an = stability::analyse(model);
    let marks: Vec<(f64, bool)> = an.as_ref().map_or(Vec::new(), |an| {
        an.modes
            .iter()
            .filter(|m| m.frequency_hz > 0.0)
            .map(|m| (m.frequency_hz, an.unstable && m.growth_rate > an.growth_threshold))
            .fold(Vec::new(), |mut v: Vec<(f64, bool)>, (hz, grows)| {
                // A coupled pair shares its frequency: one mark, red when a member grows.
                match v.iter_mut().find(|m| (m.0 - hz).abs() <= 1e-3 * hz) {
                    Some(m) => m.1 |= grows,
                    None => v.push((hz, grows)),
                }
                v
            })
    });
    let title = format!("{} [{}]", scene.name, run.backend);
    let (fp, sp, lp) = (
        dir.file("forces.svg"),
        dir.file("spectrum.svg"),
        dir.file("spectrum-log.svg"),
    );
    figures::forces(&fp, &title, &scene, hist)?;
    figures::spectrum_marked(&sp, &title, &buf, &marks, false)?;
    figures::spectrum_marked(&lp, &title, &buf, &marks, true)?;
    let series = buf.series();
    let spectrogram = spectrogram::svg(
        &format!("{title}: contact-force spectrograms"),
        &series,
        figures::spectrum_f_max(&buf, &marks),
        &marks
            .iter()
            .map(|&(hz, unstable)| spectrogram::Mark { hz, unstable })
            .collect::<Vec<_>>(),
    );
    if let Some(svg) = &spectrogram {
        let p = dir.file("spectrogram.svg");
        write_atomic(&p, svg.as_bytes()).map_err(Failure::write(&dir.dest("spectrogram.svg")))?;
    }
    let read = |p: &Path| std::fs::read_to_string(p).map_err(Failure::write(p));
    let (forces_svg, spectrum_svg, log_svg) = (read(&fp)?, read(&sp)?, read(&lp)?);
    let description = scene.describe();
    let modes = an
        .as_ref()
        .ok()
        .and_then(|an| crate::report::modes::svg(model, an));
    let mut frames_json = frames.to_json(model);
    if let Some(m) = an.as_ref().ok().and_then(|an| mode_json(model, an)) {
        frames_json["mode"] = m;
    }
    let html = page(&Content {
        scene: &scene.name,
        scene_file: &scene.path.display().to_string(),
        description: &description,
        set: overrides.list(),
        summary: &summary,
        stability: an.as_ref().map_err(|e| e.to_string()),
        paper: paper_row(&scene.path),
        swing_change: swing_change(&series),
        forces_svg: &forces_svg,
        spectrum_svg: &spectrum_svg,
        spectrum_log_svg: &log_svg,
        spectrogram_svg: spectrogram.as_deref(),
        mode_shapes_svg: modes.as_deref(),
        frames: &frames_json,
    });
    let hp = dir.dest("report.html");
    write_atomic(&dir.file("report.html"), html.as_bytes()).map_err(Failure::write(&hp))?;
    dir.commit()?;
    crate::report::text::print_warnings(&summary.warnings);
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

/// The paper's Table-1 row of a bundled paper scene (3-DOF `caseN` or prior `prior-caseN`),
/// and whether it is the prior model's.
fn paper_row(path: &Path) -> Option<(PaperRow, bool)> {
    let i = PAPER_SCENES.iter().position(|(p, _)| path.ends_with(p))?;
    Some((PAPER_TABLE1[i % 4], i >= 4))
}

/// The largest relative change of a contact force's swing (max - min) between the third
/// and the last quarter of the buffered run; `None` with fewer than 64 samples.
fn swing_change(series: &[(String, crate::analysis::spectrum::Series)]) -> Option<f64> {
    let swing = |v: &[f64]| {
        v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            - v.iter().copied().fold(f64::INFINITY, f64::min)
    };
    let mut worst: Option<f64> = None;
    for (_, s) in series {
        let n = s.values.len();
        if n < 64 {
            return None;
        }
        let (a, b) = (swing(&s.values[n / 2..3 * n / 4]), swing(&s.values[3 * n / 4..]));
        let ch = if a > 0.0 { (b - a) / a } else if b > 0.0 { 1.0 } else { 0.0 };
        if worst.is_none_or(|w| ch.abs() > w.abs()) {
            worst = Some(ch);
        }
    }
    worst
}
