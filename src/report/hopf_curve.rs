//! The Hopf-curve figure: the onset value of the free key against the stepped key (crossings
//! as filled dots joined by a line, undamped couplings as open squares, a jump where the
//! kind changes drawn dashed), and the frequency at the onset below.

use crate::analysis::bifurcation::hopf_curve::{Curve, CurvePoint};
use crate::analysis::stability::onset::OnsetKind;
use crate::report::plot::{e2s, keyed, legend, range, render, PlotError, Style, FAMILY, LEGEND_WIDTH, PALETTE};
use plotters::prelude::*;
use std::path::Path;

/// Draw `c` (stepped key `key`, free key `free`) into `path`.
pub fn figure(path: &Path, title: &str, key: &str, free: &str, c: &Curve) -> Result<(), PlotError> {
    let pts = &c.points;
    let x = range(pts.iter().map(|p| p.param));
    let cross = Style {
        colour: PALETTE[0],
        dash: None,
    };
    let coup = Style {
        colour: PALETTE[1],
        dash: None,
    };
    let jump = Style {
        colour: RGBColor(90, 90, 90),
        dash: Some((6, 4)),
    };
    let mut entries = vec![("crossing (Hopf)".to_string(), cross)];
    if pts.iter().any(|p| p.kind == OnsetKind::Coupling) {
        entries.push(("undamped coupling".to_string(), coup));
    }
    if !c.kind_changes.is_empty() {
        entries.push(("jump: kind changes".to_string(), jump));
    }
    render(path, (1000 + LEGEND_WIDTH + 60, 60 + 2 * 360), |root| {
        let root = root.titled(title, (FAMILY, 22)).map_err(e2s)?;
        let (main, strip) = root.split_horizontally(1000);
        let areas = main.split_evenly((2, 1));
        for (k, area) in areas.iter().enumerate() {
            let get = |p: &CurvePoint| if k == 0 { p.free } else { p.frequency_hz };
            let y = range(pts.iter().map(get));
            let (cap, desc) = if k == 0 {
                (format!("(a) onset: {free} against {key}"), free.to_string())
            } else {
                ("(b) frequency at the onset".to_string(), "frequency (Hz)".to_string())
            };
            let mut chart = ChartBuilder::on(area)
                .margin(12)
                .caption(cap, (FAMILY, 17))
                .x_label_area_size(42)
                .y_label_area_size(80)
                .build_cartesian_2d(keyed(x.0, x.1, true), keyed(y.0, y.1, false))
                .map_err(e2s)?;
            chart
                .configure_mesh()
                .x_desc(crate::report::labels::axis_label(key))
                .y_desc(desc)
                .label_style((FAMILY, 13))
                .axis_desc_style((FAMILY, 15))
                .light_line_style(WHITE.mix(0.0))
                .draw()
                .map_err(e2s)?;
            // Runs of one kind joined; a kind change drawn dashed.
            for w in pts.windows(2) {
                let seg = vec![(w[0].param, get(&w[0])), (w[1].param, get(&w[1]))];
                if w[0].kind == w[1].kind {
                    let c = if w[0].kind == OnsetKind::Crossing { cross } else { coup };
                    chart
                        .draw_series(LineSeries::new(seg, c.colour.stroke_width(2)))
                        .map_err(e2s)?;
                } else {
                    chart
                        .draw_series(DashedLineSeries::new(seg, 6, 4, jump.colour.stroke_width(1)))
                        .map_err(e2s)?;
                }
            }
            chart
                .draw_series(
                    pts.iter()
                        .filter(|p| p.kind == OnsetKind::Crossing)
                        .map(|p| Circle::new((p.param, get(p)), 3, cross.colour.filled())),
                )
                .map_err(e2s)?;
            chart
                .draw_series(pts.iter().filter(|p| p.kind == OnsetKind::Coupling).map(|p| {
                    EmptyElement::at((p.param, get(p)))
                        + Rectangle::new([(-5, -5), (5, 5)], coup.colour.stroke_width(2))
                }))
                .map_err(e2s)?;
        }
        legend(&strip, &entries)
    })
}
