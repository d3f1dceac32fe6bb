//! Heat maps of sweep metrics: the rows of a sweep gridded over its two varying keys, one
//! SVG per metric.

use crate::analysis::sweep::{default_metrics, metric, Output};
use crate::report::heat::{heat_map, Cell, FailureClass, Scale};
use crate::report::labels::{file_safe, label_of, short_key};
use crate::report::plot::PlotError;
use std::path::{Path, PathBuf};

/// Why a heat map could not be written.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// The metric names no sweep.csv column.
    #[error("--map `{0}`: no such sweep.csv column")]
    UnknownMetric(String),
    #[error(transparent)]
    Plot(#[from] PlotError),
}

/// What [`write_maps`] did.
#[derive(Debug)]
pub enum Maps {
    /// The files written, one per metric.
    Written(Vec<PathBuf>),
    /// None: a heat map needs exactly two keys with several values; this many vary.
    NotTwoKeys(usize),
}

/// The default metrics of the sweep's columns, then each of `extra` not already among them.
pub fn map_metrics(out: &Output, extra: &[String]) -> Vec<String> {
    let mut m = default_metrics(&out.manifest.columns);
    for e in extra {
        if !m.contains(e) {
            m.push(e.clone());
        }
    }
    m
}

/// Heat maps `dir/map-METRIC.svg` of `metrics` over the sweep's two varying keys: growth
/// rates on a diverging scale centred on zero, failed points coloured by failure class.
pub fn write_maps(dir: &Path, out: &Output, metrics: &[String]) -> Result<Maps, MapError> {
    let axes = &out.manifest.grid.axes;
    let varying: Vec<usize> = (0..axes.len())
        .filter(|&k| axes[k].values.len() > 1)
        .collect();
    let &[kx, ky] = varying.as_slice() else {
        return Ok(Maps::NotTwoKeys(varying.len()));
    };
    // Grid order is row-major over the axes: the stride of axis k is the product of the
    // sizes of the axes after it.
    let stride = |k: usize| -> usize { axes[k + 1..].iter().map(|a| a.values.len()).product() };
    let (sx, sy) = (stride(kx), stride(ky));
    let cols = &out.manifest.columns;
    let mut files = Vec::new();
    for m in metrics {
        let v = metric(cols, &out.rows, m).ok_or_else(|| MapError::UnknownMetric(m.clone()))?;
        let cell = |i: usize| -> Cell {
            v[i].ok_or_else(|| {
                let error = out.rows[i].cells.last().map_or("", |c| c.as_str());
                FailureClass::of(failure_part(error, m))
            })
        };
        let grid: Vec<Vec<Cell>> = (0..axes[kx].values.len())
            .map(|ix| {
                (0..axes[ky].values.len())
                    .map(|iy| cell(ix * sx + iy * sy))
                    .collect()
            })
            .collect();
        let scale = if m.contains("growth") {
            Scale::Diverging
        } else {
            Scale::Sequential
        };
        let p = dir.join(format!("map-{}.svg", file_safe(m)));
        heat_map(
            &p,
            &format!(
                "{} over {} x {} [{}]",
                label_of(m),
                short_key(&axes[kx].key),
                short_key(&axes[ky].key),
                out.manifest.backend
            ),
            (&label_of(&axes[kx].key), &axes[kx].values),
            (&label_of(&axes[ky].key), &axes[ky].values),
            &label_of(m),
            &grid,
            scale,
        )?;
        files.push(p);
    }
    Ok(Maps::Written(files))
}

/// The part of a sweep row's `error` cell ("scene: ...; run: ...; stability: ...") that
/// explains the missing value of metric `m`: the stability's for the growth rate, else the
/// run's (a scene failure explains every metric).
fn failure_part<'a>(error: &'a str, m: &str) -> &'a str {
    if error.starts_with("scene:") {
        return error;
    }
    let tag = if m.contains("growth") {
        "stability: "
    } else {
        "run: "
    };
    match error.find(tag) {
        Some(i) => &error[i..],
        None => error,
    }
}
