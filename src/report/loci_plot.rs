//! The eigenvalue loci plot: modal frequencies over the whole mu range, a zoom on the two
//! modes that couple, and the growth rates, with the critical mu and the fold (where the
//! friction equilibrium is lost) marked in every panel.

use crate::analysis::stability::{Loci, Mode};
use crate::report::plot::{
    e2s, keyed, legend, range, render, PlotError, Style, FAMILY, LEGEND_WIDTH, PALETTE,
};
use crate::text::num;
use plotters::prelude::*;
use std::path::Path;

/// The zoomed frequency window around the coupling modes: their frequencies and the merge
/// frequency, widened by half their spread (at least 0.5 % of the frequency) each side.
pub fn zoom_window(l: &Loci) -> Option<(f64, f64)> {
    let on = l.onset.as_ref()?;
    let [f1, f2] = on.merging_modes_hz?;
    let lo = f1.min(f2).min(on.frequency_hz);
    let hi = f1.max(f2).max(on.frequency_hz);
    let pad = (0.5 * (hi - lo)).max(0.005 * hi).max(1e-3);
    Some((lo - pad, hi + pad))
}

/// Eigenvalue loci against mu, as points coloured by mode rank (by frequency).
pub fn loci(path: &Path, title: &str, l: &Loci) -> Result<(), PlotError> {
    let pts: Vec<(f64, &Vec<Mode>)> = l
        .points
        .iter()
        .filter_map(|p| p.modes.as_ref().map(|m| (p.mu, m)))
        .collect();
    let mu = match (l.points.first(), l.points.last()) {
        (Some(a), Some(b)) if b.mu > a.mu => (a.mu, b.mu),
        _ => range(l.points.iter().map(|p| p.mu)),
    };
    let zoom = zoom_window(l);
    let critical = l.onset.as_ref().map(|o| o.critical_mu);
    let fold = l.equilibrium_lost.as_ref().map(|e| e.last_mu_with);
    let nmodes = pts.iter().map(|p| p.1.len()).max().unwrap_or(0);
    let mut entries: Vec<(String, Style)> = (0..nmodes)
        .map(|r| {
            (
                format!("mode {}", r + 1),
                Style {
                    colour: PALETTE[r % PALETTE.len()],
                    dash: None,
                },
            )
        })
        .collect();
    let crit_style = Style {
        colour: RED,
        dash: None,
    };
    let fold_style = Style {
        colour: RGBColor(90, 90, 90),
        dash: Some((6, 4)),
    };
    if let Some(m) = critical {
        entries.push((format!("critical mu = {}", num(m, 6)), crit_style));
    }
    if let Some(m) = fold {
        entries.push((
            format!("fold: no equilibrium past mu = {}", num(m, 6)),
            fold_style,
        ));
    }
    let n_panels = if zoom.is_some() { 3 } else { 2 };
    render(
        path,
        (1000 + LEGEND_WIDTH + 60, 60 + 340 * n_panels as u32),
        |root| {
            let root = root.titled(title, (FAMILY, 22)).map_err(e2s)?;
            let (main, strip) = root.split_horizontally(1000);
            let areas = main.split_evenly((n_panels, 1));
            for (k, area) in areas.iter().enumerate() {
                let growth = k == n_panels - 1;
                let get = |m: &Mode| {
                    if growth {
                        m.growth_rate
                    } else {
                        m.frequency_hz
                    }
                };
                let y = match (k, zoom) {
                    (1, Some(z)) if !growth => z,
                    _ => range(pts.iter().flat_map(|p| p.1.iter().map(get))),
                };
                let cap = match (k, zoom) {
                    (0, _) => "(a) modal frequencies".to_string(),
                    (1, Some(z)) if !growth => format!(
                        "(b) zoom on the coupling modes: {} to {} Hz",
                        num(z.0, 6),
                        num(z.1, 6)
                    ),
                    _ => format!(
                        "({}) growth rates (real parts)",
                        if n_panels == 3 { 'c' } else { 'b' }
                    ),
                };
                let desc = if growth {
                    "growth rate (1/s)"
                } else {
                    "frequency (Hz)"
                };
                let mut chart = ChartBuilder::on(area)
                    .margin(12)
                    .caption(cap, (FAMILY, 17))
                    .x_label_area_size(42)
                    .y_label_area_size(80)
                    .build_cartesian_2d(keyed(mu.0, mu.1, true), keyed(y.0, y.1, false))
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
                for r in 0..nmodes {
                    let c = PALETTE[r % PALETTE.len()];
                    chart
                        .draw_series(
                            pts.iter()
                                .filter_map(|p| p.1.get(r).map(|m| (p.0, get(m))))
                                .filter(|xy| xy.1 >= y.0 && xy.1 <= y.1)
                                .map(|xy| Circle::new(xy, 2, c.filled())),
                        )
                        .map_err(e2s)?;
                }
                if let Some(m) = critical {
                    chart
                        .draw_series(LineSeries::new(
                            vec![(m, y.0), (m, y.1)],
                            RED.stroke_width(1),
                        ))
                        .map_err(e2s)?;
                }
                if let Some(m) = fold {
                    chart
                        .draw_series(DashedLineSeries::new(
                            vec![(m, y.0), (m, y.1)],
                            6,
                            4,
                            fold_style.colour.stroke_width(2),
                        ))
                        .map_err(e2s)?;
                }
            }
            legend(&strip, &entries)
        },
    )
}
