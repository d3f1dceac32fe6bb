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

use crate::model::Model;
use crate::run::Observer;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// The embedded font.
static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";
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

fn render<F>(path: &Path, size: (u32, u32), draw: F) -> Result<(), PlotError>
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

fn e2s<E: std::fmt::Display>(e: E) -> String {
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

fn range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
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
}

/// Stacked time-history panels (the layout of the paper's figures 2-5); each panel
/// overlays every trace whose `panel` is its index, with a legend when it holds more than
/// one. Time is shown in ms. `compare --plot` overlays two backends with this.
pub fn time_histories(
    path: &Path,
    title: &str,
    panels: &[Panel],
    traces: &[Trace],
) -> Result<(), PlotError> {
    let h = 60 + 300 * panels.len() as u32;
    render(path, (1000, h), |root| {
        let root = root.titled(title, (FAMILY, 22)).map_err(e2s)?;
        let areas = root.split_evenly((panels.len().max(1), 1));
        let t_all = range(traces.iter().flat_map(|s| s.t.iter().map(|t| t * 1e3)));
        let t_range = (
            traces
                .iter()
                .flat_map(|s| s.t.first())
                .fold(f64::INFINITY, |a, &b| a.min(b * 1e3))
                .min(t_all.1),
            traces
                .iter()
                .flat_map(|s| s.t.last())
                .fold(f64::NEG_INFINITY, |a, &b| a.max(b * 1e3))
                .max(t_all.0),
        );
        for (p, (panel, area)) in panels.iter().zip(areas).enumerate() {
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
            let y = range(mine.iter().flat_map(|(_, v)| v.iter().map(|p| p.1)));
            let mut chart = ChartBuilder::on(&area)
                .margin(12)
                .caption(&panel.caption, (FAMILY, 17))
                .x_label_area_size(42)
                .y_label_area_size(70)
                .build_cartesian_2d(t_range.0..t_range.1, y.0..y.1)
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
            for (i, pts) in &mine {
                let c = PALETTE[*i % PALETTE.len()];
                chart
                    .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(1)))
                    .map_err(e2s)?
                    .label(traces[*i].label)
                    // A filled swatch, not a line: every <polyline> of a colour is a series.
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 2), (x + 20, y + 2)], c.filled())
                    });
            }
            if mine.len() > 1 {
                chart
                    .configure_series_labels()
                    .label_font((FAMILY, 13))
                    .border_style(BLACK)
                    .background_style(WHITE.mix(0.85))
                    .position(SeriesLabelPosition::UpperRight)
                    .draw()
                    .map_err(e2s)?;
            }
        }
        Ok(())
    })
}

/// Amplitude spectra, one panel each: (caption, frequencies Hz, amplitudes, dominant Hz).
/// The x axis spans 0 to `f_max` Hz.
pub fn spectra(
    path: &Path,
    title: &str,
    series: &[(String, Vec<f64>, Vec<f64>, Option<f64>)],
    f_max: f64,
) -> Result<(), PlotError> {
    let h = 60 + 260 * series.len() as u32;
    render(path, (1000, h), |root| {
        let root = root.titled(title, (FAMILY, 22)).map_err(e2s)?;
        let areas = root.split_evenly((series.len().max(1), 1));
        for (i, ((cap, f, a, dom), area)) in series.iter().zip(areas).enumerate() {
            let pts: Vec<(f64, f64)> = f
                .iter()
                .zip(a)
                .filter(|(f, _)| **f <= f_max)
                .map(|(f, a)| (*f, *a))
                .collect();
            let top = pts.iter().map(|p| p.1).fold(0.0, f64::max);
            let top = if top > 0.0 { top * 1.1 } else { 1.0 };
            let caption = match dom {
                Some(d) => format!("{cap}: dominant {d:.1} Hz"),
                None => format!("{cap}: constant"),
            };
            let mut chart = ChartBuilder::on(&area)
                .margin(12)
                .caption(caption, (FAMILY, 17))
                .x_label_area_size(42)
                .y_label_area_size(70)
                .build_cartesian_2d(0.0..f_max, 0.0..top)
                .map_err(e2s)?;
            chart
                .configure_mesh()
                .x_desc("frequency (Hz)")
                .y_desc("amplitude (N/P0)")
                .label_style((FAMILY, 13))
                .axis_desc_style((FAMILY, 15))
                .light_line_style(WHITE.mix(0.0))
                .draw()
                .map_err(e2s)?;
            let c = PALETTE[i % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(pts, c.stroke_width(1)))
                .map_err(e2s)?;
            if let Some(d) = dom {
                chart
                    .draw_series(std::iter::once(Circle::new(
                        (*d, top / 1.1),
                        4,
                        RED.filled(),
                    )))
                    .map_err(e2s)?;
            }
        }
        Ok(())
    })
}

/// Eigenvalue loci against mu: frequencies (Hz) and growth rates (1/s) of every mode at
/// each mu, as points coloured by mode rank (by frequency); a vertical line at the
/// critical mu when given.
pub fn loci(
    path: &Path,
    title: &str,
    points: &[(f64, Vec<crate::analysis::stability::Mode>)],
    critical_mu: Option<f64>,
) -> Result<(), PlotError> {
    render(path, (1000, 760), |root| {
        let root = root.titled(title, (FAMILY, 22)).map_err(e2s)?;
        let areas = root.split_evenly((2, 1));
        let mu = range(points.iter().map(|p| p.0));
        let mu = if points.len() > 1 {
            (points[0].0, points[points.len() - 1].0)
        } else {
            mu
        };
        for (k, area) in areas.iter().enumerate() {
            let get = |m: &crate::analysis::stability::Mode| {
                if k == 0 {
                    m.frequency_hz
                } else {
                    m.growth_rate
                }
            };
            let y = range(points.iter().flat_map(|p| p.1.iter().map(get)));
            let (cap, desc) = if k == 0 {
                ("(a) modal frequencies", "frequency (Hz)")
            } else {
                ("(b) growth rates (real parts)", "growth rate (1/s)")
            };
            let mut chart = ChartBuilder::on(area)
                .margin(12)
                .caption(cap, (FAMILY, 17))
                .x_label_area_size(42)
                .y_label_area_size(80)
                .build_cartesian_2d(mu.0..mu.1, y.0..y.1)
                .map_err(e2s)?;
            chart
                .configure_mesh()
                .x_desc("friction coefficient mu (-)")
                .y_desc(desc)
                .label_style((FAMILY, 13))
                .axis_desc_style((FAMILY, 15))
                .light_line_style(WHITE.mix(0.0))
                .draw()
                .map_err(e2s)?;
            let nmodes = points.iter().map(|p| p.1.len()).max().unwrap_or(0);
            for r in 0..nmodes {
                let c = PALETTE[r % PALETTE.len()];
                chart
                    .draw_series(
                        points
                            .iter()
                            .filter_map(|p| p.1.get(r).map(|m| (p.0, get(m))))
                            .map(|xy| Circle::new(xy, 2, c.filled())),
                    )
                    .map_err(e2s)?
                    .label(format!("mode {}", r + 1))
                    .legend(move |(x, y)| Circle::new((x + 10, y), 3, c.filled()));
            }
            if let Some(m) = critical_mu {
                chart
                    .draw_series(LineSeries::new(
                        vec![(m, y.0), (m, y.1)],
                        RED.stroke_width(1),
                    ))
                    .map_err(e2s)?
                    .label(format!("critical mu = {m:.4}"))
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 1), (x + 20, y + 1)], RED.filled())
                    });
            }
            chart
                .configure_series_labels()
                .label_font((FAMILY, 13))
                .border_style(BLACK)
                .background_style(WHITE.mix(0.85))
                .position(SeriesLabelPosition::UpperLeft)
                .draw()
                .map_err(e2s)?;
        }
        Ok(())
    })
}

/// Viridis colour map (five anchors, linear between them), `u` in [0, 1].
pub fn viridis(u: f64) -> RGBColor {
    const A: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let u = if u.is_finite() {
        u.clamp(0.0, 1.0)
    } else {
        0.0
    } * 4.0;
    let i = (u.floor() as usize).min(3);
    let f = u - i as f64;
    let mix = |a: f64, b: f64| (a + f * (b - a)).round() as u8;
    RGBColor(
        mix(A[i].0, A[i + 1].0),
        mix(A[i].1, A[i + 1].1),
        mix(A[i].2, A[i + 1].2),
    )
}

/// Cell edges around sorted centres (midpoints, the ends extended by half a step).
fn edges(c: &[f64]) -> Vec<f64> {
    let n = c.len();
    if n == 1 {
        return vec![c[0] - 0.5, c[0] + 0.5];
    }
    let mut e = Vec::with_capacity(n + 1);
    e.push(c[0] - 0.5 * (c[1] - c[0]));
    for k in 0..n - 1 {
        e.push(0.5 * (c[k] + c[k + 1]));
    }
    e.push(c[n - 1] + 0.5 * (c[n - 1] - c[n - 2]));
    e
}

/// A heat map of `values[ix][iy]` (None: failed point, drawn grey) over the grid
/// `xs` x `ys`, with a colour bar labelled `metric`.
pub fn heat_map(
    path: &Path,
    title: &str,
    (x_label, xs): (&str, &[f64]),
    (y_label, ys): (&str, &[f64]),
    metric: &str,
    values: &[Vec<Option<f64>>],
) -> Result<(), PlotError> {
    render(path, (860, 680), |root| {
        let root = root.titled(title, (FAMILY, 20)).map_err(e2s)?;
        let (main, bar) = root.split_horizontally(690);
        let (vmin, vmax) = {
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for v in values.iter().flatten().flatten() {
                lo = lo.min(*v);
                hi = hi.max(*v);
            }
            if !lo.is_finite() {
                (0.0, 1.0)
            } else if hi - lo < 1e-300 {
                (lo - 0.5, hi + 0.5)
            } else {
                (lo, hi)
            }
        };
        let (ex, ey) = (edges(xs), edges(ys));
        let mut chart = ChartBuilder::on(&main)
            .margin(14)
            .x_label_area_size(46)
            .y_label_area_size(64)
            .build_cartesian_2d(ex[0]..ex[ex.len() - 1], ey[0]..ey[ey.len() - 1])
            .map_err(e2s)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .label_style((FAMILY, 13))
            .axis_desc_style((FAMILY, 15))
            .draw()
            .map_err(e2s)?;
        let mut cells = Vec::new();
        for (i, col) in values.iter().enumerate() {
            for (j, v) in col.iter().enumerate() {
                let c = match v {
                    Some(v) => viridis((v - vmin) / (vmax - vmin)),
                    None => RGBColor(170, 170, 170),
                };
                cells.push(Rectangle::new(
                    [(ex[i], ey[j]), (ex[i + 1], ey[j + 1])],
                    c.filled(),
                ));
            }
        }
        chart.draw_series(cells).map_err(e2s)?;
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(14)
            .margin_bottom(60)
            .margin_left(8)
            .margin_right(4)
            .right_y_label_area_size(105)
            .build_cartesian_2d(0.0..1.0, vmin..vmax)
            .map_err(e2s)?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(metric)
            .label_style((FAMILY, 12))
            .axis_desc_style((FAMILY, 13))
            .draw()
            .map_err(e2s)?;
        let steps = 100;
        cb.draw_series((0..steps).map(|k| {
            let a = vmin + (vmax - vmin) * k as f64 / steps as f64;
            let b = vmin + (vmax - vmin) * (k + 1) as f64 / steps as f64;
            Rectangle::new(
                [(0.0, a), (1.0, b)],
                viridis((k as f64 + 0.5) / steps as f64).filled(),
            )
        }))
        .map_err(e2s)?;
        Ok(())
    })
}

/// An observer keeping a bounded min/max envelope of every contact force for plotting:
/// at most `2 * buckets` points per contact whatever the run length.
#[derive(Clone, Debug)]
pub struct History {
    names: Vec<String>,
    bucket: u64,
    k: u64,
    cur: Vec<Option<((f64, f64), (f64, f64))>>,
    pts: Vec<Vec<(f64, f64)>>,
}

impl History {
    /// For `model`'s contacts over a run of `samples` output samples.
    pub fn new(model: &Model, samples: u64, buckets: usize) -> History {
        let nc = model.contacts.len();
        History {
            names: model.contacts.iter().map(|c| c.name.clone()).collect(),
            bucket: samples.div_ceil(buckets.max(1) as u64).max(1),
            k: 0,
            cur: vec![None; nc],
            pts: vec![Vec::new(); nc],
        }
    }

    fn flush(&mut self) {
        for (c, p) in self.cur.iter_mut().zip(&mut self.pts) {
            if let Some((lo, hi)) = c.take() {
                let (a, b) = if lo.0 <= hi.0 { (lo, hi) } else { (hi, lo) };
                p.push(a);
                if b.0 != a.0 {
                    p.push(b);
                }
            }
        }
    }

    /// The envelope of each contact: (name, times, values).
    pub fn series(mut self) -> Vec<(String, Vec<f64>, Vec<f64>)> {
        self.flush();
        self.names
            .into_iter()
            .zip(self.pts)
            .map(|(n, p)| {
                (
                    n,
                    p.iter().map(|x| x.0).collect(),
                    p.iter().map(|x| x.1).collect(),
                )
            })
            .collect()
    }
}

impl Observer for History {
    fn sample(&mut self, t: f64, _state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        for (c, &f) in self.cur.iter_mut().zip(forces) {
            *c = Some(match *c {
                None => ((t, f), (t, f)),
                Some((lo, hi)) => (
                    if f < lo.1 { (t, f) } else { lo },
                    if f > hi.1 { (t, f) } else { hi },
                ),
            });
        }
        self.k += 1;
        if self.k % self.bucket == 0 {
            self.flush();
        }
        Ok(())
    }
}
