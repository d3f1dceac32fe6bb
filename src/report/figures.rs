//! Figures assembled from a run or an analysis: the force time histories (paper figs. 2-5),
//! the force spectra, the two backends overlaid, and the eigenvalue loci. The drawing
//! primitives are in [`crate::report::plot`].

use crate::analysis::compare::{Comparison, Recorder};
use crate::analysis::spectrum::{dominant, padded_amplitude_spectrum, resolution, ForceBuffer};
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

/// Spectra are drawn zero-padded to this factor (the resolution is the run's, the curve
/// smoother).
pub const SPECTRUM_PADDING: usize = 8;

/// Amplitude spectra of the buffered contact forces, up to 3x the highest dominant
/// frequency (at least 3 kHz, at most Nyquist).
pub fn spectrum(path: &Path, title: &str, buf: &ForceBuffer) -> Result<(), PlotError> {
    spectrum_marked(path, title, buf, &[], false)
}

/// The highest frequency a spectrum of `buf` shows: 3x the highest dominant frequency or
/// eigenfrequency mark (at least 3 kHz), at most Nyquist.
pub fn spectrum_f_max(buf: &ForceBuffer, marks: &[(f64, bool)]) -> f64 {
    let mut fmax: f64 = SPECTRUM_MIN_F_MAX;
    let mut nyq = f64::INFINITY;
    for (_, s) in buf.series() {
        if let Some(d) = dominant(&s.values, s.dt) {
            fmax = fmax.max(3.0 * d.frequency_hz);
        }
        nyq = nyq.min(0.5 / s.dt);
    }
    for &(hz, _) in marks {
        fmax = fmax.max(1.2 * hz);
    }
    fmax.min(nyq)
}

/// [`spectrum`] with eigenfrequencies marked (Hz, whether the mode grows) and optionally a
/// log amplitude axis; the whole buffered run, zero-padded x[`SPECTRUM_PADDING`], the
/// resolution 1 / (n dt) stated.
pub fn spectrum_marked(
    path: &Path,
    title: &str,
    buf: &ForceBuffer,
    marks: &[(f64, bool)],
    log: bool,
) -> Result<(), PlotError> {
    let mut rows = Vec::new();
    let mut res = 0.0;
    let mut span = 0.0;
    for (name, s) in buf.series() {
        let (f, a) = padded_amplitude_spectrum(&s.values, s.dt, SPECTRUM_PADDING);
        let peak = dominant(&s.values, s.dt).map(|p| (p.frequency_hz, p.amplitude));
        res = resolution(s.values.len(), s.dt);
        span = s.values.len() as f64 * s.dt;
        rows.push(plot::SpectrumPanel {
            caption: format!("{name} force spectrum"),
            f,
            a,
            peak,
        });
    }
    for r in &mut rows {
        r.caption = format!(
            "{} ({} ms, resolution {} Hz)",
            r.caption,
            num(1e3 * span, 4),
            num(res, 3)
        );
    }
    // One mark per frequency: a coupled pair shares one (the growing member's colour wins).
    let mut shown: Vec<(f64, bool)> = Vec::new();
    for &(hz, grows) in marks {
        match shown.iter_mut().find(|m| (m.0 - hz).abs() <= 1e-3 * hz) {
            Some(m) => m.1 |= grows,
            None => shown.push((hz, grows)),
        }
    }
    plot::spectra(
        path,
        &format!(
            "{title}: contact-force spectra (Hann){}",
            if shown.is_empty() { "" } else { "; dashed: eigenfrequencies" }
        ),
        &rows,
        spectrum_f_max(buf, &shown),
        &shown,
        log,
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
    let peak = diffs
        .iter()
        .flat_map(|d| d.iter().map(|v| v.abs()))
        .fold(0.0, f64::max);
    // The band is drawn only when it fits the data's scale (within 20x of the largest
    // difference); otherwise the caption states both, so a small difference is not drawn
    // as a flat line at the band's scale.
    let band_shown = cmp.tolerance <= 20.0 * peak;
    let band = |caption: String| {
        if band_shown {
            (
                caption,
                vec![
                    (format!("tolerance +-{}", num(cmp.tolerance, 3)), cmp.tolerance),
                    (String::new(), -cmp.tolerance),
                ],
            )
        } else {
            (
                format!(
                    "{caption} (max |d| {} = {} % of the tolerance +-{}, off this scale)",
                    num(peak, 3),
                    num(100.0 * peak / cmp.tolerance, 2),
                    num(cmp.tolerance, 3)
                ),
                Vec::new(),
            )
        }
    };
    let mut panels = Vec::new();
    let mut traces = Vec::new();
    let all = contact_panels(scene);
    // More than two contacts: the forces one panel each (shorter), and every contact's
    // difference in one panel, instead of two panels per contact in one long column.
    let compact = all.len() > 2;
    for (j, p) in all.iter().enumerate() {
        let sym = p.y_label.trim_end_matches(" (-)").to_string();
        panels.push(Panel {
            height: if compact { 200 } else { 260 },
            ..p.clone()
        });
        if !compact {
            let (caption, marks) = band(format!("{}: difference engine - ode", p.caption));
            panels.push(Panel {
                caption,
                y_label: format!("d {sym} (-)"),
                height: 190,
                marks,
            });
        }
        let at = panels.len() - if compact { 1 } else { 2 };
        for (label, r) in [("ode", ode), ("engine", engine)] {
            traces.push(Trace {
                label,
                t: &r.t,
                y: &r.forces[j],
                panel: at,
            });
        }
        if !compact {
            traces.push(Trace {
                label: "engine - ode",
                t: &ode.t[..n],
                y: &diffs[j],
                panel: at + 1,
            });
        }
    }
    let names: Vec<String> = scene.model.contacts.iter().map(|c| c.name.clone()).collect();
    if compact {
        let (caption, marks) = band("difference engine - ode, every contact".to_string());
        panels.push(Panel {
            caption,
            y_label: "d N/P0 (-)".to_string(),
            height: 300,
            marks,
        });
        for (j, name) in names.iter().enumerate() {
            traces.push(Trace {
                label: name,
                t: &ode.t[..n],
                y: &diffs[j],
                panel: panels.len() - 1,
            });
        }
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
