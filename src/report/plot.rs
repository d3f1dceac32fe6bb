//! SVG plots (plotters, SVG backend): time histories of the contact forces in the layout of
//! the paper's figures 2-5, force spectra, eigenvalue loci against mu, and heat maps of
//! sweep metrics.
//!
//! Text is laid out with DejaVu Sans, embedded in the binary (`assets/DejaVuSans.ttf`,
//! license in `assets/DejaVuSans-LICENSE.txt`) and registered with plotters as
//! `sans-serif`; the SVG names that family, which every viewer resolves. Every file is
//! rendered to memory and written atomically ([`crate::output::write_atomic`]).
//!
//! Long series are reduced to a min/max envelope of at most [`ENVELOPE_BUCKETS`] buckets
//! (both extremes of each bucket, in time order), so impacts keep their peaks and a 0.3 s
//! run at 1 us does not produce a 10 MB SVG.

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

use crate::report::axes;
pub use crate::report::heat::{heat_map, viridis, FailureClass};
pub use crate::report::loci_plot::loci;

/// The embedded font.
static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
pub(crate) const FAMILY: &str = "sans-serif";
/// Buckets of the min/max envelope of a plotted series.
pub const ENVELOPE_BUCKETS: usize = 1500;

/// A plot that could not be drawn or written.
#[derive(Debug, Clone, thiserror::Error)]
#[error("plot {path}: {message}")]
pub struct PlotError {
    pub path: String,
    pub message: String,
}

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        if plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_err() {
            panic!("the embedded DejaVu Sans font does not parse");
        }
    });
}

/// Colour-blind-safe palette (Okabe-Ito), then black.
pub const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
];

pub(crate) fn render<F>(path: &Path, size: (u32, u32), draw: F) -> Result<(), PlotError>
where
    F: FnOnce(&DrawingArea<SVGBackend, Shift>) -> Result<(), String>,
{
    register_font();
    let err = |m: String| PlotError {
        path: path.display().to_string(),
        message: m,
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        draw(&root).map_err(err)?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    crate::output::write_atomic(path, svg.as_bytes()).map_err(|e| err(e.to_string()))
}

pub(crate) fn e2s<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// Min/max envelope of (t, y) in at most `buckets` buckets, points in time order.
pub fn envelope(t: &[f64], y: &[f64], buckets: usize) -> Vec<(f64, f64)> {
    let n = t.len().min(y.len());
    if n <= 2 * buckets {
        return t.iter().zip(y).map(|(a, b)| (*a, *b)).collect();
    }
    let size = n.div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets + 2);
    for s in (0..n).step_by(size) {
        let e = (s + size).min(n);
        let (mut lo, mut hi) = (s, s);
        for k in s..e {
            if y[k] < y[lo] {
                lo = k;
            }
            if y[k] > y[hi] {
                hi = k;
            }
        }
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push((t[a], y[a]));
        if b != a {
            out.push((t[b], y[b]));
        }
    }
    out
}

pub(crate) fn range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-12 * (1.0 + hi.abs()) {
        return (lo - 0.5, hi + 0.5);
    }
    let pad = 0.06 * (hi - lo);
    (lo - pad, hi + pad)
}

/// A line style: colour and dash pattern (dash, gap in px; `None`: solid).
#[derive(Clone, Copy, Debug)]
pub struct Style {
    pub colour: RGBColor,
    pub dash: Option<(u32, u32)>,
}

/// The style of the `i`-th series of a panel: one colour per series, solid then dashed.
pub fn style(i: usize) -> Style {
    const DASHES: [Option<(u32, u32)>; 3] = [None, Some((7, 4)), Some((2, 3))];
    Style {
        colour: PALETTE[i % PALETTE.len()],
        dash: DASHES[i % DASHES.len()],
    }
}

/// Width of the legend strip right of a panel, px.
pub(crate) const LEGEND_WIDTH: u32 = 190;

/// A legend drawn beside the data (never over it): a line sample and a label per entry.
pub(crate) fn legend(
    area: &DrawingArea<SVGBackend, Shift>,
    entries: &[(String, Style)],
) -> Result<(), String> {
    for (k, (label, st)) in entries.iter().enumerate() {
        let y = 40 + 22 * k as i32;
        let c = st.colour;
        match st.dash {
            None => area
                .draw(&PathElement::new(vec![(6, y), (36, y)], c.stroke_width(2)))
                .map_err(e2s)?,
            Some((d, g)) => {
                let mut x = 6;
                while x < 36 {
                    let e = (x + d as i32).min(36);
                    area.draw(&PathElement::new(vec![(x, y), (e, y)], c.stroke_width(2)))
                        .map_err(e2s)?;
                    x = e + g as i32;
                }
            }
        }
        area.draw(&Text::new(label.clone(), (42, y - 7), (FAMILY, 13)))
            .map_err(e2s)?;
    }
    Ok(())
}

/// A linear f64 axis with given ticks, labelled with [`axes::label`].
#[derive(Clone, Debug)]
pub struct Ticked {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
    step: f64,
}

impl plotters::coord::ranged1d::Ranged for Ticked {
    type ValueType = f64;
    type FormatOption = plotters::coord::ranged1d::NoDefaultFormatting;

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let u = (v - self.lo) / (self.hi - self.lo);
        limit.0 + (u * (limit.1 - limit.0) as f64 + 1e-3).floor() as i32
    }

    fn key_points<H: plotters::coord::ranged1d::KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }
}

impl plotters::coord::ranged1d::ValueFormatter<f64> for Ticked {
    fn format_ext(&self, v: &f64) -> String {
        axes::label(*v, self.step)
    }
}

/// `lo..hi` with round ticks; with `end`, the last tick at `hi`.
pub(crate) fn keyed(lo: f64, hi: f64, end: bool) -> Ticked {
    Ticked {
        lo,
        hi,
        ticks: axes::ticks(lo, hi, end),
        step: axes::step(lo, hi),
    }
}

/// `lo..hi` with the given ticks and labels (the caller's formatter).
pub(crate) fn with_ticks(lo: f64, hi: f64, ticks: Vec<f64>) -> Ticked {
    Ticked {
        lo,
        hi,
        ticks,
        step: axes::step(lo, hi),
    }
}

/// One series of a time-history plot.
#[derive(Clone, Copy, Debug)]
pub struct Trace<'a> {
    /// Legend label (e.g. "ode", "engine", "n3 leading").
    pub label: &'a str,
    /// Times, s.
    pub t: &'a [f64],
    pub y: &'a [f64],
    /// Index of the panel it is drawn in.
    pub panel: usize,
}

/// One panel (stacked top to bottom).
#[derive(Clone, Debug)]
pub struct Panel {
    /// Panel caption, e.g. "(a) leading edge".
    pub caption: String,
    /// Y axis description with units, e.g. "N3 / P0 (-)".
    pub y_label: String,
    /// Height, px.
    pub height: u32,
    /// Horizontal reference lines: (label, value) pairs drawn dotted in grey.
    pub marks: Vec<(String, f64)>,
}

impl Panel {
    /// A panel of the default height without reference lines.
    pub fn new(caption: impl Into<String>, y_label: impl Into<String>) -> Panel {
        Panel {
            caption: caption.into(),
            y_label: y_label.into(),
            height: 300,
            marks: Vec::new(),
        }
    }
}

/// Stacked time-history panels (the layout of the paper's figures 2-5); each panel
/// overlays every trace whose `panel` is its index, each in its own colour and dash (the
/// same trace label keeps its style in every panel), with a legend beside the data when it
/// holds more than one. Time is shown in ms, with a tick at the span's end.
pub fn time_histories(
    path: &Path,
    title: &str,
    panels: &[Panel],
    traces: &[Trace],
) -> Result<(), PlotError> {
    let h = 60 + panels.iter().map(|p| p.height).sum::<u32>();
    let legends = panels.iter().enumerate().any(|(p, _)| {
        traces.iter().filter(|s| s.panel == p).count() > 1 || !panels[p].marks.is_empty()
    });
    let width = 1000 + if legends { LEGEND_WIDTH } else { 0 };
    let mut labels: Vec<&str> = Vec::new();
    for t in traces {
        if !labels.contains(&t.label) {
            labels.push(t.label);
        }
    }
    let style_of = |label: &str| style(labels.iter().position(|l| *l == label).unwrap_or(0));
    render(path, (width, h), |root| {
        let root = root.titled(title, (FAMILY, 22)).map_err(e2s)?;
        let t0 = traces
            .iter()
            .flat_map(|s| s.t.first())
            .fold(f64::INFINITY, |a, &b| a.min(b * 1e3));
        let t1 = traces
            .iter()
            .flat_map(|s| s.t.last())
            .fold(f64::NEG_INFINITY, |a, &b| a.max(b * 1e3));
        let (t0, t1) = if t0.is_finite() && t1 > t0 {
            (t0, t1)
        } else {
            (0.0, 1.0)
        };
        let mut rest = root;
        for (p, panel) in panels.iter().enumerate() {
            let (area, below) = rest.split_vertically(panel.height);
            rest = below;
            let (area, strip) = if legends {
                area.split_horizontally(1000)
            } else {
                (area.clone(), area.clone())
            };
            let mine: Vec<(usize, Vec<(f64, f64)>)> = traces
                .iter()
                .enumerate()
                .filter(|(_, s)| s.panel == p)
                .map(|(i, s)| {
                    (
                        i,
                        envelope(s.t, s.y, ENVELOPE_BUCKETS)
                            .into_iter()
                            .map(|(t, y)| (t * 1e3, y))
                            .collect(),
                    )
                })
                .collect();
            let y = range(
                mine.iter()
                    .flat_map(|(_, v)| v.iter().map(|p| p.1))
                    .chain(panel.marks.iter().map(|m| m.1)),
            );
            let mut chart = ChartBuilder::on(&area)
                .margin(12)
                .caption(&panel.caption, (FAMILY, 17))
                .x_label_area_size(42)
                .y_label_area_size(70)
                .build_cartesian_2d(keyed(t0, t1, true), keyed(y.0, y.1, false))
                .map_err(e2s)?;
            chart
                .configure_mesh()
                .x_desc("time (ms)")
                .y_desc(panel.y_label.as_str())
                .label_style((FAMILY, 13))
                .axis_desc_style((FAMILY, 15))
                .light_line_style(WHITE.mix(0.0))
                .draw()
                .map_err(e2s)?;
            let mut entries = Vec::new();
            let single = mine.len() == 1;
            for (i, pts) in &mine {
                let mut st = style_of(traces[*i].label);
                // A panel's only trace is solid (dashes hide spikes and turn dense
                // signals to fuzz).
                if single {
                    st.dash = None;
                }
                let line = st.colour.stroke_width(1);
                match st.dash {
                    None => chart.draw_series(LineSeries::new(pts.iter().copied(), line)),
                    Some((d, g)) => {
                        chart.draw_series(DashedLineSeries::new(pts.iter().copied(), d, g, line))
                    }
                }
                .map_err(e2s)?;
                entries.push((traces[*i].label.to_string(), st));
            }
            for (k, (label, v)) in panel.marks.iter().enumerate() {
                let st = Style {
                    colour: RGBColor(120, 120, 120),
                    dash: Some((2, 4)),
                };
                chart
                    .draw_series(DashedLineSeries::new(
                        [(t0, *v), (t1, *v)],
                        2,
                        4,
                        st.colour.stroke_width(1),
                    ))
                    .map_err(e2s)?;
                if k == 0 {
                    entries.push((label.clone(), st));
                }
            }
            if legends && entries.len() > 1 {
                legend(&strip, &entries)?;
            }
        }
        Ok(())
    })
}

/// One spectrum panel.
#[derive(Clone, Debug)]
pub struct SpectrumPanel {
    pub caption: String,
    /// Frequencies, Hz, and amplitudes, N/P0.
    pub f: Vec<f64>,
    pub a: Vec<f64>,
    /// The dominant peak (Hz, amplitude), drawn as a dot on the curve.
    pub peak: Option<(f64, f64)>,
}

/// Amplitude spectra, one panel each, the x axis from 0 to `f_max` Hz; `marks` (Hz, whether
/// the mode grows) drawn as vertical dashed lines (red: growing), each labelled; with `log`
/// the amplitude is drawn as log10 (6 decades below the panel's peak).
pub fn spectra(
    path: &Path,
    title: &str,
    series: &[SpectrumPanel],
    f_max: f64,
    marks: &[(f64, bool)],
    log: bool,
) -> Result<(), PlotError> {
    let h = 60 + 260 * series.len() as u32;
    render(path, (1000, h), |root| {
        let root = root.titled(title, (FAMILY, 22)).map_err(e2s)?;
        let areas = root.split_evenly((series.len().max(1), 1));
        for (i, (p, area)) in series.iter().zip(areas).enumerate() {
            let raw_top = p
                .f
                .iter()
                .zip(&p.a)
                .filter(|(f, _)| **f <= f_max)
                .map(|(_, a)| *a)
                .fold(0.0, f64::max);
            let floor = raw_top * 1e-6;
            let tr = |a: f64| if log { a.max(floor).max(f64::MIN_POSITIVE).log10() } else { a };
            let pts: Vec<(f64, f64)> = p
                .f
                .iter()
                .zip(&p.a)
                .filter(|(f, _)| **f <= f_max)
                .map(|(f, a)| (*f, tr(*a)))
                .collect();
            let (lo, top) = if log {
                let hi = tr(raw_top);
                (hi - 6.0, hi + 0.3)
            } else {
                (0.0, if raw_top > 0.0 { raw_top * 1.1 } else { 1.0 })
            };
            let caption = match p.peak {
                Some((d, _)) => format!("{}: dominant {} Hz", p.caption, crate::text::fixed(d, 1)),
                None => format!("{}: no oscillation", p.caption),
            };
            let mut chart = ChartBuilder::on(&area)
                .margin(12)
                .caption(caption, (FAMILY, 17))
                .x_label_area_size(42)
                .y_label_area_size(70)
                .build_cartesian_2d(keyed(0.0, f_max, false), keyed(lo, top, false))
                .map_err(e2s)?;
            chart
                .configure_mesh()
                .x_desc("frequency (Hz)")
                .y_desc(if log { "log10 amplitude (N/P0)" } else { "amplitude (N/P0)" })
                .label_style((FAMILY, 13))
                .axis_desc_style((FAMILY, 15))
                .light_line_style(WHITE.mix(0.0))
                .draw()
                .map_err(e2s)?;
            for (k, &(hz, grows)) in marks.iter().enumerate() {
                if !(hz > 0.0 && hz <= f_max) {
                    continue;
                }
                let c = if grows { RED } else { RGBColor(120, 120, 120) };
                chart
                    .draw_series(DashedLineSeries::new(
                        [(hz, lo), (hz, top)],
                        5,
                        4,
                        c.stroke_width(1),
                    ))
                    .map_err(e2s)?;
                // Labels stagger down the panel so neighbouring modes do not overlap.
                let y = top - (top - lo) * (0.06 + 0.09 * (k % 4) as f64);
                chart
                    .draw_series(std::iter::once(Text::new(
                        format!("{} Hz", crate::text::fixed(hz, 0)),
                        (hz, y),
                        (FAMILY, 12).into_font().color(&c),
                    )))
                    .map_err(e2s)?;
            }
            let c = PALETTE[i % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(pts, c.stroke_width(1)))
                .map_err(e2s)?;
            if let Some((d, a)) = p.peak {
                chart
                    .draw_series(std::iter::once(Circle::new((d, tr(a)), 4, RED.filled())))
                    .map_err(e2s)?;
            }
        }
        Ok(())
    })
}
