//! The figures of a propensity study: the unstable-mode map (every mode's growth rate
//! against its frequency, unstable modes marked), histograms of the largest growth rate and
//! of each drawn key (all resolved draws and the unstable ones), and each key's
//! point-biserial correlation with instability.

use crate::analysis::propensity::{Draw, Output};
use crate::report::plot::{e2s, keyed, legend, range, render, PlotError, Style, FAMILY, LEGEND_WIDTH, PALETTE};
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// Draws shown on the mode map at most (the first by index), so that 1e6 draws do not make
/// a 100 MB SVG; the caption says when fewer than all are shown.
pub const MAX_MAP_DRAWS: usize = 5000;
/// Histogram bins.
const BINS: usize = 40;

const GREY: RGBColor = RGBColor(150, 150, 150);

fn solid(colour: RGBColor) -> Style {
    Style { colour, dash: None }
}

/// Write the three figures into `dir`; returns their paths.
pub fn figures(dir: &Path, o: &Output) -> Result<Vec<PathBuf>, PlotError> {
    let title = &o.manifest.scene_name;
    let files = [
        dir.join("propensity-modes.svg"),
        dir.join("propensity-histograms.svg"),
        dir.join("propensity-correlation.svg"),
    ];
    mode_map(&files[0], title, &o.draws)?;
    histograms(&files[1], title, o)?;
    correlation(&files[2], title, o)?;
    Ok(files.to_vec())
}

/// Growth rate against frequency of every mode of the first [`MAX_MAP_DRAWS`] draws.
fn mode_map(path: &Path, title: &str, draws: &[Draw]) -> Result<(), PlotError> {
    let shown = &draws[..draws.len().min(MAX_MAP_DRAWS)];
    let (mut stable, mut unstable) = (Vec::new(), Vec::new());
    for d in shown {
        for m in &d.modes {
            let p = (m.frequency_hz, m.growth_rate);
            if m.growth_bound.is_some_and(|b| m.growth_rate > b) {
                unstable.push(p);
            } else {
                stable.push(p);
            }
        }
    }
    let all = || stable.iter().chain(&unstable);
    let x = range(all().map(|p| p.0));
    let y = range(all().map(|p| p.1));
    let caption = if shown.len() < draws.len() {
        format!("growth rate against frequency, every mode of the first {} of {} draws", shown.len(), draws.len())
    } else {
        format!("growth rate against frequency, every mode of {} draws", draws.len())
    };
    render(path, (1000 + LEGEND_WIDTH, 640), |root| {
        let root = root.titled(&format!("{title}: unstable-mode map"), (FAMILY, 22)).map_err(e2s)?;
        let (main, strip) = root.split_horizontally(1000);
        let mut chart = ChartBuilder::on(&main)
            .margin(12)
            .caption(caption, (FAMILY, 16))
            .x_label_area_size(42)
            .y_label_area_size(80)
            .build_cartesian_2d(keyed(x.0, x.1, false), keyed(y.0, y.1, false))
            .map_err(e2s)?;
        chart
            .configure_mesh()
            .x_desc("frequency (Hz)")
            .y_desc("growth rate (1/s)")
            .label_style((FAMILY, 13))
            .axis_desc_style((FAMILY, 15))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(e2s)?;
        chart
            .draw_series(stable.iter().map(|p| Circle::new(*p, 2, GREY.filled())))
            .map_err(e2s)?;
        chart
            .draw_series(unstable.iter().map(|p| Circle::new(*p, 2, PALETTE[1].filled())))
            .map_err(e2s)?;
        legend(
            &strip,
            &[
                ("unstable mode".to_string(), solid(PALETTE[1])),
                ("not unstable".to_string(), solid(GREY)),
            ],
        )
    })
}

/// Counts of `x` in [`BINS`] equal bins over `lo..hi`.
fn bin(x: impl Iterator<Item = f64>, lo: f64, hi: f64) -> Vec<usize> {
    let mut c = vec![0; BINS];
    for v in x {
        let k = ((v - lo) / (hi - lo) * BINS as f64).floor();
        c[(k.max(0.0) as usize).min(BINS - 1)] += 1;
    }
    c
}

/// One histogram panel: bars of `all` in grey, of `marked` over them in orange.
fn histogram(
    area: &DrawingArea<SVGBackend, plotters::coord::Shift>,
    caption: &str,
    x_desc: &str,
    all: &[f64],
    marked: &[f64],
) -> Result<(), String> {
    let (lo, hi) = range(all.iter().copied());
    let ca = bin(all.iter().copied(), lo, hi);
    let cm = bin(marked.iter().copied(), lo, hi);
    let top = ca.iter().copied().max().unwrap_or(1).max(1) as f64 * 1.08;
    let w = (hi - lo) / BINS as f64;
    let mut chart = ChartBuilder::on(area)
        .margin(12)
        .caption(caption, (FAMILY, 16))
        .x_label_area_size(42)
        .y_label_area_size(70)
        .build_cartesian_2d(keyed(lo, hi, false), keyed(0.0, top, false))
        .map_err(e2s)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc("draws")
        .label_style((FAMILY, 13))
        .axis_desc_style((FAMILY, 15))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(e2s)?;
    for (counts, colour) in [(&ca, GREY), (&cm, PALETTE[1])] {
        chart
            .draw_series(counts.iter().enumerate().filter(|(_, c)| **c > 0).map(|(k, c)| {
                let x0 = lo + k as f64 * w;
                Rectangle::new([(x0, 0.0), (x0 + w, *c as f64)], colour.filled())
            }))
            .map_err(e2s)?;
    }
    Ok(())
}

/// The largest growth rate over the draws with a spectrum, then each key over the resolved
/// draws, the unstable ones marked.
fn histograms(path: &Path, title: &str, o: &Output) -> Result<(), PlotError> {
    let keys: Vec<&str> = o.manifest.params.iter().map(|p| p.key.as_str()).collect();
    let growth: Vec<f64> = o.draws.iter().filter_map(|d| d.max_growth_rate).collect();
    let growth_u: Vec<f64> = o
        .draws
        .iter()
        .filter(|d| d.is_unstable())
        .filter_map(|d| d.max_growth_rate)
        .collect();
    let panels = 1 + keys.len();
    render(path, (1000 + LEGEND_WIDTH, 60 + 320 * panels as u32), |root| {
        let root = root.titled(&format!("{title}: propensity histograms"), (FAMILY, 22)).map_err(e2s)?;
        let (main, strip) = root.split_horizontally(1000);
        let areas = main.split_evenly((panels, 1));
        histogram(&areas[0], "(a) largest growth rate of each draw", "max growth rate (1/s)", &growth, &growth_u)?;
        for (j, key) in keys.iter().enumerate() {
            let res = o.draws.iter().filter(|d| d.is_resolved());
            let all: Vec<f64> = res.clone().map(|d| d.values[j]).collect();
            let un: Vec<f64> = res.filter(|d| d.is_unstable()).map(|d| d.values[j]).collect();
            let cap = format!("({}) {key}, resolved draws", (b'b' + j as u8 % 24) as char);
            histogram(&areas[1 + j], &cap, key, &all, &un)?;
        }
        legend(
            &strip,
            &[
                ("unstable draws".to_string(), solid(PALETTE[1])),
                ("all (resolved) draws".to_string(), solid(GREY)),
            ],
        )
    })
}

/// Each key's point-biserial correlation with instability, as horizontal bars.
fn correlation(path: &Path, title: &str, o: &Output) -> Result<(), PlotError> {
    let c = &o.results.correlations;
    let n = c.len().max(1);
    render(path, (900, 120 + 44 * n as u32), |root| {
        let root = root
            .titled(&format!("{title}: correlation with instability"), (FAMILY, 22))
            .map_err(e2s)?;
        let mut chart = ChartBuilder::on(&root)
            .margin(12)
            .caption("point-biserial correlation of each key with the unstable indicator (resolved draws)", (FAMILY, 14))
            .x_label_area_size(42)
            .y_label_area_size(220)
            .build_cartesian_2d(keyed(-1.0, 1.0, true), (0..n).into_segmented())
            .map_err(e2s)?;
        let names: Vec<String> = c.iter().map(|x| x.key.clone()).collect();
        chart
            .configure_mesh()
            .x_desc("r (point-biserial)")
            .y_label_formatter(&|v| match v {
                SegmentValue::CenterOf(k) => names.get(*k).cloned().unwrap_or_default(),
                _ => String::new(),
            })
            .label_style((FAMILY, 13))
            .axis_desc_style((FAMILY, 15))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(e2s)?;
        chart
            .draw_series(c.iter().enumerate().filter_map(|(k, x)| {
                let r = x.point_biserial?;
                let colour = if r >= 0.0 { PALETTE[1] } else { PALETTE[0] };
                Some(Rectangle::new(
                    [(0.0, SegmentValue::Exact(k)), (r, SegmentValue::Exact(k + 1))],
                    colour.filled(),
                ))
            }))
            .map_err(e2s)?;
        Ok(())
    })
}
