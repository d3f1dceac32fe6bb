//! `sensitivity.json`, the printed sensitivity table and `sensitivity.svg`: a bar chart of
//! the least stable mode's relative growth-rate sensitivities, largest first.

use crate::analysis::sensitivity::{Sensitivity, Skipped};
use crate::report::plot::{e2s, keyed, render, with_ticks, PlotError, FAMILY, PALETTE};
use crate::text::{fixed, num};
use plotters::prelude::*;
use std::fmt::Write;
use std::path::Path;

/// How the derivatives are computed, as stated in the file.
const METHOD: &str = "d lambda/dp = w^H (dA/dp) v / (w^H v) with v, w the right and left eigenvectors (inverse iteration on the balanced matrix); dA/dp the total derivative J_p + (dJ/dy) dy*/dp, dy*/dp = -A^-1 f_p, from dual and hyper-dual numbers over the element laws; a scene key reaches the model's numbers through the scene build by Richardson differences (exact for a linear key; `error` bounds |d lambda/d key| otherwise). normalised = key / |lambda| d lambda / d key as [re, im]. A repeated or defective eigenvalue has no derivative (`undefined` says so).";

/// The contents of sensitivity.json.
#[derive(serde::Serialize)]
pub struct SensitivityReport<'a> {
    scene: &'a str,
    scene_file: String,
    method: &'static str,
    #[serde(flatten)]
    sens: &'a Sensitivity,
    /// Numeric keys of the scene left out of the default list, and why.
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    skipped: &'a [Skipped],
}

impl<'a> SensitivityReport<'a> {
    /// The report of `sens` for `scene` (with the default list's `skipped` keys).
    pub fn new(scene: &'a crate::Scene, sens: &'a Sensitivity, skipped: &'a [Skipped]) -> Self {
        SensitivityReport {
            scene: &scene.name,
            scene_file: scene.path.display().to_string(),
            method: METHOD,
            sens,
            skipped,
        }
    }

    /// Pretty JSON text, newline-terminated.
    pub fn to_json(&self) -> String {
        let mut t = serde_json::to_string_pretty(self).expect("report serialises");
        t.push('\n');
        t
    }
}

/// The least stable mode's keys by |normalised growth-rate sensitivity|, largest first.
fn ranked(s: &Sensitivity) -> Vec<(String, f64)> {
    let Some(m) = s.modes.get(s.least_stable) else {
        return Vec::new();
    };
    let mut v: Vec<(String, f64)> = m.d.iter().map(|(k, d)| (k.clone(), d.normalised[0])).collect();
    v.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()).then(a.0.cmp(&b.0)));
    v
}

/// The printed table: every mode's growth-rate and frequency derivatives per key.
pub fn table(scene: &str, s: &Sensitivity) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "{scene}: eigenvalue sensitivities (exact derivatives)");
    for (i, m) in s.modes.iter().enumerate() {
        let _ = writeln!(
            o,
            "mode {} at {} Hz, growth {} 1/s, damping ratio {}{}",
            i + 1,
            fixed(m.frequency_hz, 3),
            num(m.growth_rate, 7),
            num(m.damping_ratio, 4),
            if i == s.least_stable { " (least stable)" } else { "" }
        );
        if let Some(why) = &m.undefined {
            let _ = writeln!(o, "  no derivatives: {why}");
            continue;
        }
        let _ = writeln!(
            o,
            "  {:<24} {:>14} {:>14} {:>14} {:>12} {:>12}",
            "key", "d growth", "d freq Hz", "d damping", "p/|s| dRe", "p/|s| dIm"
        );
        for (k, d) in &m.d {
            let _ = writeln!(
                o,
                "  {:<24} {:>14} {:>14} {:>14} {:>12} {:>12}",
                k,
                num(d.growth_rate, 6),
                num(d.frequency_hz, 6),
                num(d.damping_ratio, 4),
                num(d.normalised[0], 4),
                num(d.normalised[1], 4)
            );
        }
    }
    let r = ranked(s);
    if let Some((k, v)) = r.first() {
        let _ = writeln!(
            o,
            "largest relative growth-rate sensitivity of the least stable mode: {k} ({})",
            num(*v, 4)
        );
    }
    o
}

/// Draw the least stable mode's normalised growth-rate sensitivities (p/|s| dRe(s)/dp) as
/// horizontal bars, largest magnitude on top; `false` when there is nothing to draw.
pub fn figure(path: &Path, title: &str, s: &Sensitivity) -> Result<bool, PlotError> {
    let bars = ranked(s);
    let Some(m) = s.modes.get(s.least_stable) else {
        return Ok(false);
    };
    if bars.is_empty() {
        return Ok(false);
    }
    let big = bars.iter().map(|b| b.1.abs()).fold(0.0, f64::max).max(1e-300);
    let (lo, hi) = (
        bars.iter().map(|b| b.1).fold(0.0, f64::min) - 0.08 * big,
        bars.iter().map(|b| b.1).fold(0.0, f64::max) + 0.08 * big,
    );
    let n = bars.len();
    let height = 140 + 30 * n as u32;
    let cap = format!(
        "least stable mode: {} Hz, growth {} 1/s; bar = key/|s| d Re(s)/d key",
        fixed(m.frequency_hz, 3),
        num(m.growth_rate, 6)
    );
    render(path, (1000, height.max(300)), |root| {
        let root = root.titled(title, (FAMILY, 20)).map_err(e2s)?;
        let mut chart = ChartBuilder::on(&root)
            .margin(12)
            .caption(cap, (FAMILY, 15))
            .x_label_area_size(42)
            .y_label_area_size(220)
            .build_cartesian_2d(keyed(lo, hi, false), with_ticks(-0.5, n as f64 - 0.5, (0..n).map(|i| i as f64).collect()))
            .map_err(e2s)?;
        let labels: Vec<String> = bars.iter().map(|b| b.0.clone()).collect();
        chart
            .configure_mesh()
            .x_desc("relative growth-rate sensitivity (-)")
            .y_label_formatter(&|y| {
                // Bar i (largest first) is centred at y = n - 1 - i.
                let i = n as f64 - 1.0 - y.round();
                if i >= 0.0 && (i as usize) < n {
                    labels[i as usize].clone()
                } else {
                    String::new()
                }
            })
            .label_style((FAMILY, 13))
            .axis_desc_style((FAMILY, 15))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(e2s)?;
        chart
            .draw_series(bars.iter().enumerate().map(|(i, (_, v))| {
                let y = (n - 1 - i) as f64;
                let c = if *v >= 0.0 { PALETTE[1] } else { PALETTE[0] };
                Rectangle::new([(0.0, y - 0.35), (*v, y + 0.35)], c.filled())
            }))
            .map_err(e2s)?;
        Ok(())
    })?;
    Ok(true)
}
