//! Heat maps of sweep metrics: a sequential (viridis) scale, or for growth rates a
//! diverging scale centred on zero (stable blue, unstable red; symmetric log when the
//! range needs it), and failed points coloured by why they failed, each class in the legend.

use crate::report::axes::{self, SymLog};
use crate::report::plot::{e2s, keyed, render, with_ticks, PlotError, FAMILY};
use plotters::prelude::*;
use std::path::Path;

/// Why a grid point has no value, told apart in the legend.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum FailureClass {
    /// The point's scene failed validation.
    InvalidPoint,
    /// No rest position on the disc at all: held as plain springs, a contact would pull.
    NoRestPosition,
    /// No static equilibrium with friction (stability) or to start from.
    NoEquilibrium,
    /// The pad reaches the disc speed and Coulomb friction chatters.
    PadSticks,
    /// The solver's step budget ran out.
    StepBudget,
    /// The state blew up.
    Diverged,
    /// Anything else.
    Other,
    /// No failure, but the metric has no value (a dominant frequency of a static run).
    NoValue,
}

impl FailureClass {
    /// The class of a failure message (the sweep's `error` cell, the part for one metric).
    pub fn of(message: &str) -> FailureClass {
        let m = message.to_ascii_lowercase();
        if m.starts_with("scene:") {
            FailureClass::InvalidPoint
        } else if m.contains("sticks") {
            FailureClass::PadSticks
        } else if m.contains("no rest position") {
            FailureClass::NoRestPosition
        } else if m.contains("too many steps") {
            FailureClass::StepBudget
        } else if m.contains("equilibrium") {
            FailureClass::NoEquilibrium
        } else if m.contains("diverged") || m.contains("non-finite") {
            FailureClass::Diverged
        } else if m.trim().is_empty() {
            FailureClass::NoValue
        } else {
            FailureClass::Other
        }
    }

    /// The legend text.
    pub fn label(self) -> &'static str {
        match self {
            FailureClass::InvalidPoint => "invalid point (scene check)",
            FailureClass::NoRestPosition => "no rest position",
            FailureClass::NoEquilibrium => "no equilibrium with friction",
            FailureClass::PadSticks => "pad sticks (friction chatters)",
            FailureClass::StepBudget => "step budget exhausted",
            FailureClass::Diverged => "diverged",
            FailureClass::Other => "other failure",
            FailureClass::NoValue => "no value (static run)",
        }
    }

    /// A colour outside both colour scales.
    pub fn colour(self) -> RGBColor {
        match self {
            FailureClass::InvalidPoint => RGBColor(0, 0, 0),
            FailureClass::NoRestPosition => RGBColor(170, 170, 170),
            FailureClass::NoEquilibrium => RGBColor(150, 150, 150),
            FailureClass::PadSticks => RGBColor(120, 80, 40),
            FailureClass::StepBudget => RGBColor(200, 200, 200),
            FailureClass::Diverged => RGBColor(90, 90, 90),
            FailureClass::Other => RGBColor(235, 235, 235),
            FailureClass::NoValue => RGBColor(250, 250, 250),
        }
    }
}

/// The colour scale of a heat map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scale {
    /// Viridis from the lowest to the highest value.
    Sequential,
    /// Centred on zero: negative blue, positive red, white at 0 (for growth rates).
    Diverging,
}

/// A diverging colour: blue (u = -1) through white (0) to red (+1).
pub fn diverging(u: f64) -> RGBColor {
    let u = if u.is_finite() {
        u.clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let (end, a) = if u < 0.0 {
        ((33.0, 102.0, 172.0), -u)
    } else {
        ((178.0, 24.0, 43.0), u)
    };
    let mix = |e: f64| (255.0 + a * (e - 255.0)).round() as u8;
    RGBColor(mix(end.0), mix(end.1), mix(end.2))
}

/// The diverging scale's mapping of values to [-1, 1]: symmetric log, linear within a
/// thousandth of the largest magnitude, so 8.7 1/s stands apart from 0 next to 550 1/s.
pub fn diverging_scale(values: impl Iterator<Item = f64>) -> SymLog {
    let m = values.map(f64::abs).fold(0.0, f64::max);
    let m = if m > 0.0 { m } else { 1.0 };
    SymLog { c: m / 1000.0, m }
}

/// Round tick values of a diverging colour bar: 0 and, each side, 1, 2 or 5 times the
/// powers of ten from the largest magnitude down to the linear range (at most 4 a side).
fn diverging_ticks(sym: &SymLog) -> Vec<f64> {
    let top = sym.m;
    let mut v = 10f64.powf(top.log10().floor());
    for f in [5.0, 2.0] {
        if f * v <= top * (1.0 + 1e-12) {
            v *= f;
            break;
        }
    }
    let mut side = Vec::new();
    while v >= sym.c && side.len() < 4 {
        side.push(v);
        v /= 10.0;
    }
    let mut out: Vec<f64> = side.iter().rev().map(|v| -v).collect();
    out.push(0.0);
    out.extend(side.iter().copied());
    out.sort_by(f64::total_cmp);
    out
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

/// One cell of a heat map: its value, or why the point failed.
pub type Cell = Result<f64, FailureClass>;

/// A heat map of `values[ix][iy]` over the grid `xs` x `ys`, with a colour bar labelled
/// `metric` on `scale` and, beside it, a legend of the failure classes present (with counts).
pub fn heat_map(
    path: &Path,
    title: &str,
    (x_label, xs): (&str, &[f64]),
    (y_label, ys): (&str, &[f64]),
    metric: &str,
    values: &[Vec<Cell>],
    scale: Scale,
) -> Result<(), PlotError> {
    let ok: Vec<f64> = values.iter().flatten().filter_map(|c| c.ok()).collect();
    let mut classes: Vec<(FailureClass, usize)> = Vec::new();
    for c in values.iter().flatten().filter_map(|c| c.err()) {
        match classes.iter_mut().find(|(k, _)| *k == c) {
            Some((_, n)) => *n += 1,
            None => classes.push((c, 1)),
        }
    }
    classes.sort();
    let (vmin, vmax) = {
        let lo = ok.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = ok.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if !lo.is_finite() {
            (0.0, 1.0)
        } else if hi - lo < 1e-300 {
            (lo - 0.5, hi + 0.5)
        } else {
            (lo, hi)
        }
    };
    let sym = diverging_scale(ok.iter().copied());
    // Colour of a value, and the colour bar's axis (unit interval of the scale).
    let colour = |v: f64| match scale {
        Scale::Sequential => viridis((v - vmin) / (vmax - vmin)),
        Scale::Diverging => diverging(sym.to_unit(v)),
    };
    render(path, (1080, 680), |root| {
        let root = root.titled(title, (FAMILY, 20)).map_err(e2s)?;
        let (main, side) = root.split_horizontally(690);
        let (bar, classes_area) = side.split_horizontally(190);
        let (ex, ey) = (edges(xs), edges(ys));
        let (x0, x1, y0, y1) = (ex[0], ex[ex.len() - 1], ey[0], ey[ey.len() - 1]);
        let mut chart = ChartBuilder::on(&main)
            .margin(14)
            .x_label_area_size(46)
            .y_label_area_size(64)
            .build_cartesian_2d(keyed(x0, x1, false), keyed(y0, y1, false))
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
                    Ok(v) => colour(*v),
                    Err(f) => f.colour(),
                };
                cells.push(Rectangle::new(
                    [(ex[i], ey[j]), (ex[i + 1], ey[j + 1])],
                    c.filled(),
                ));
            }
        }
        chart.draw_series(cells).map_err(e2s)?;
        if scale == Scale::Diverging {
            // The stability boundary, growth = 0: the cell edges between neighbours of
            // opposite sign (growing against not growing).
            let grows = |c: &Cell| c.as_ref().ok().map(|v| *v > 0.0);
            let mut edges_drawn = Vec::new();
            for i in 0..values.len() {
                for j in 0..values[i].len() {
                    let here = grows(&values[i][j]);
                    if i + 1 < values.len() {
                        if let (Some(a), Some(b)) = (here, grows(&values[i + 1][j])) {
                            if a != b {
                                edges_drawn.push([(ex[i + 1], ey[j]), (ex[i + 1], ey[j + 1])]);
                            }
                        }
                    }
                    if j + 1 < values[i].len() {
                        if let (Some(a), Some(b)) = (here, grows(&values[i][j + 1])) {
                            if a != b {
                                edges_drawn.push([(ex[i], ey[j + 1]), (ex[i + 1], ey[j + 1])]);
                            }
                        }
                    }
                }
            }
            chart
                .draw_series(
                    edges_drawn
                        .into_iter()
                        .map(|e| PathElement::new(e.to_vec(), BLACK.stroke_width(2))),
                )
                .map_err(e2s)?;
        }
        let (b0, b1) = match scale {
            Scale::Sequential => (vmin, vmax),
            Scale::Diverging => (-1.0, 1.0),
        };
        // Diverging: round values (1, 2 or 5 times a power of ten) placed where the
        // symmetric log puts them, not round positions with odd values.
        let round_values = diverging_ticks(&sym);
        let bar_ticks: Vec<f64> = match scale {
            Scale::Sequential => axes::ticks(vmin, vmax, false),
            Scale::Diverging => round_values.iter().map(|&v| sym.to_unit(v)).collect(),
        };
        let bstep = axes::step(vmin, vmax);
        let bar_label = |u: &f64| match scale {
            Scale::Sequential => axes::label(*u, bstep),
            Scale::Diverging => {
                // The round value this tick stands for (exact, not the mapping's round trip).
                let v = round_values
                    .iter()
                    .copied()
                    .min_by(|a, b| (sym.to_unit(*a) - u).abs().total_cmp(&(sym.to_unit(*b) - u).abs()))
                    .unwrap_or(0.0);
                crate::text::num(v, 2)
            }
        };
        let desc = match scale {
            Scale::Sequential => metric.to_string(),
            Scale::Diverging => format!(
                "{metric}: blue stable, red unstable (symmetric log, linear within +-{})",
                crate::text::num(sym.c, 2)
            ),
        };
        let mut cb = ChartBuilder::on(&bar)
            .margin_top(14)
            .margin_bottom(60)
            .margin_left(8)
            .margin_right(4)
            .right_y_label_area_size(120)
            .build_cartesian_2d(0.0..1.0, with_ticks(b0, b1, bar_ticks))
            .map_err(e2s)?;
        cb.configure_mesh()
            .disable_mesh()
            .disable_x_axis()
            .y_desc(desc)
            .y_label_formatter(&bar_label)
            .label_style((FAMILY, 12))
            .axis_desc_style((FAMILY, 12))
            .draw()
            .map_err(e2s)?;
        let steps = 100;
        cb.draw_series((0..steps).map(|k| {
            let a = b0 + (b1 - b0) * k as f64 / steps as f64;
            let b = b0 + (b1 - b0) * (k + 1) as f64 / steps as f64;
            let mid = 0.5 * (a + b);
            let c = match scale {
                Scale::Sequential => viridis((mid - vmin) / (vmax - vmin)),
                Scale::Diverging => diverging(mid),
            };
            Rectangle::new([(0.0, a), (1.0, b)], c.filled())
        }))
        .map_err(e2s)?;
        if !classes.is_empty() {
            classes_area
                .draw(&Text::new("points without a value:", (6, 20), (FAMILY, 13)))
                .map_err(e2s)?;
        }
        if scale == Scale::Diverging {
            let y = 44 + 24 * classes.len() as i32 + 10;
            classes_area
                .draw(&PathElement::new(vec![(6, y), (22, y)], BLACK.stroke_width(2)))
                .map_err(e2s)?;
            classes_area
                .draw(&Text::new("growth = 0 (stability", (28, y - 7), (FAMILY, 12)))
                .map_err(e2s)?;
            classes_area
                .draw(&Text::new("boundary, on cell edges)", (28, y + 7), (FAMILY, 12)))
                .map_err(e2s)?;
        }
        for (k, (class, n)) in classes.iter().enumerate() {
            let y = 44 + 24 * k as i32;
            classes_area
                .draw(&Rectangle::new(
                    [(6, y - 8), (22, y + 8)],
                    class.colour().filled(),
                ))
                .map_err(e2s)?;
            classes_area
                .draw(&Rectangle::new(
                    [(6, y - 8), (22, y + 8)],
                    BLACK.stroke_width(1),
                ))
                .map_err(e2s)?;
            classes_area
                .draw(&Text::new(
                    format!("{} ({n})", class.label()),
                    (28, y - 7),
                    (FAMILY, 12),
                ))
                .map_err(e2s)?;
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failures_are_classified_by_their_message() {
        assert_eq!(
            FailureClass::of("scene: bad key"),
            FailureClass::InvalidPoint
        );
        assert_eq!(
            FailureClass::of("static equilibrium not found: no convergence"),
            FailureClass::NoEquilibrium
        );
        assert_eq!(
            FailureClass::of(
                "simulation diverged at t = 1e-3 s: too many steps (10) before t = 2e-3 s"
            ),
            FailureClass::StepBudget
        );
        assert_eq!(
            FailureClass::of("body `pad` slides at the disc speed: it sticks"),
            FailureClass::PadSticks
        );
        assert_eq!(
            FailureClass::of("simulation diverged at t = 1 s: overflow"),
            FailureClass::Diverged
        );
    }

    #[test]
    fn the_diverging_scale_is_white_at_zero_and_tells_stable_from_unstable() {
        assert_eq!(diverging(0.0), RGBColor(255, 255, 255));
        let s = diverging_scale([-1e-9, 8.7, 550.0].into_iter());
        let (stable, weak) = (diverging(s.to_unit(-1e-9)), diverging(s.to_unit(8.7)));
        assert!(stable.0 >= 254 && stable.1 >= 254, "{stable:?}");
        // Case 4's 8.7 1/s is clearly red next to 550 1/s on the symmetric log scale.
        assert!(weak.0 > 200 && weak.1 < 170, "{weak:?}");
        assert!(diverging(-0.5).2 > diverging(-0.5).0);
    }
}
