//! Figures assembled from a run or an analysis: the force time histories (paper figs. 2-5),
//! the force spectra, the two backends overlaid, and the eigenvalue loci. The drawing
//! primitives are in [`crate::report::plot`].

use crate::analysis::compare::{Comparison, Recorder};
use crate::analysis::spectrum::{amplitude_spectrum, dominant, ForceBuffer};
use crate::analysis::stability::Loci;
use crate::report::history::History;
use crate::report::labels::{contact_panel, contact_panels};
use crate::report::plot::{self, Panel, PlotError, Trace};
use crate::scene::Scene;
use crate::text::num;
use std::path::Path;

/// The lowest upper frequency of a spectrum plot, Hz (raised to 3x the dominant peak).
const SPECTRUM_MIN_F_MAX: f64 = 3000.0;

/// The run's force time histories, one stacked panel per contact (paper figs. 2-5).
pub fn forces(path: &Path, title: &str, scene: &Scene, hist: History) -> Result<(), PlotError> {
    let series = hist.series();
    let panels: Vec<_> = (0..series.len()).map(|j| contact_panel(scene, j)).collect();
    let traces: Vec<_> = series
        .iter()
        .enumerate()
        .map(|(j, (n, t, y))| Trace {
            label: n,
            t,
            y,
            panel: j,
        })
        .collect();
    plot::time_histories(path, title, &panels, &traces)
}

/// Amplitude spectra of the buffered contact forces, up to 3x the highest dominant
/// frequency (at least 3 kHz, at most Nyquist).
pub fn spectrum(path: &Path, title: &str, buf: &ForceBuffer) -> Result<(), PlotError> {
    let mut rows = Vec::new();
    let mut fmax: f64 = SPECTRUM_MIN_F_MAX;
    let mut nyq = f64::INFINITY;
    for (name, s) in buf.series() {
        let (f, a) = amplitude_spectrum(&s.values, s.dt);
        let d = dominant(&s.values, s.dt).map(|p| p.frequency_hz);
        if let Some(d) = d {
            fmax = fmax.max(3.0 * d);
        }
        nyq = nyq.min(0.5 / s.dt);
        rows.push((format!("{name} force spectrum"), f, a, d));
    }
    plot::spectra(
        path,
        &format!("{title}: contact-force spectra (Hann, mean removed)"),
        &rows,
        fmax.min(nyq),
    )
}

/// Both backends' contact forces overlaid, one panel per contact, each followed by a panel
/// of their difference engine - ode with the tolerance band (`compare --plot`).
pub fn overlay(
    path: &Path,
    scene: &Scene,
    cmp: &Comparison,
    ode: &Recorder,
    engine: &Recorder,
) -> Result<(), PlotError> {
    let n = ode.t.len().min(engine.t.len());
    let diffs: Vec<Vec<f64>> = (0..scene.model.contacts.len())
        .map(|j| {
            (0..n)
                .map(|k| engine.forces[j][k] - ode.forces[j][k])
                .collect()
        })
        .collect();
    let mut panels = Vec::new();
    let mut traces = Vec::new();
    for (j, p) in contact_panels(scene).into_iter().enumerate() {
        let sym = p.y_label.trim_end_matches(" (-)").to_string();
        panels.push(Panel {
            height: 260,
            ..p.clone()
        });
        panels.push(Panel {
            caption: format!("{}: difference engine - ode", p.caption),
            y_label: format!("d {sym} (-)"),
            height: 190,
            marks: vec![
                (
                    format!("tolerance +-{}", num(cmp.tolerance, 3)),
                    cmp.tolerance,
                ),
                (String::new(), -cmp.tolerance),
            ],
        });
        for (label, r) in [("ode", ode), ("engine", engine)] {
            traces.push(Trace {
                label,
                t: &r.t,
                y: &r.forces[j],
                panel: 2 * j,
            });
        }
        traces.push(Trace {
            label: "engine - ode",
            t: &ode.t[..n],
            y: &diffs[j],
            panel: 2 * j + 1,
        });
    }
    let title = format!(
        "{}: ode vs engine (dt {} s, springs {}); max |d| {}",
        scene.name,
        num(scene.engine.dt, 6),
        cmp.engine_springs,
        num(cmp.max_abs, 3)
    );
    plot::time_histories(path, &title, &panels, &traces)
}

/// Eigenvalue loci against mu with a zoom on the coupling modes, the critical mu and the
/// fold marked.
pub fn loci(path: &Path, scene: &Scene, l: &Loci) -> Result<(), PlotError> {
    plot::loci(
        path,
        &format!(
            "{}: eigenvalue loci against mu (linearised, ode model)",
            scene.name
        ),
        l,
    )
}
