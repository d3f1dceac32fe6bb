//! The bifurcation report: bifurcation.csv (one row per equilibrium grid point and per
//! cycle of each branch), bifurcation.json (Hopf points, folds, branch ends) and
//! bifurcation.svg (amplitude against the parameter; stable solid, unstable dashed).

use crate::analysis::bifurcation::continuation::{minima::Minima, Crossing, Verdict};
use crate::analysis::bifurcation::{Diagram, Hopf, Problem};
use crate::analysis::cycle::STICK_TOLERANCE;
use crate::analysis::IN_CONTACT_THRESHOLD;
use crate::model::Model;
use crate::report::plot::{
    e2s, keyed, legend, range, render, PlotError, Style, FAMILY, LEGEND_WIDTH, PALETTE,
};
use crate::text::num;
use plotters::prelude::*;
use serde::Serialize;
use std::path::Path;

fn cell(v: Option<f64>) -> String {
    v.map(|v| format!("{v}")).unwrap_or_default()
}

/// Column names of bifurcation.csv for `model`.
pub fn columns(model: &Model) -> Vec<String> {
    let mut c: Vec<String> = [
        "param",
        "branch",
        "branch_index",
        "stable",
        "frequency_hz",
        "period_s",
        "growth_rate",
        "max_floquet_modulus",
        "param_error",
    ]
    .map(String::from)
    .to_vec();
    for (b, k) in crate::mechanics::statics::free_coords(model) {
        c.push(format!(
            "pp.{}.{}",
            model.bodies[b].name,
            ["x", "y", "theta"][k]
        ));
    }
    for ct in &model.contacts {
        c.push(format!("pp.{}", ct.name));
    }
    for ct in &model.contacts {
        c.push(format!("in_contact.{}", ct.name));
    }
    for ct in &model.contacts {
        c.push(format!("min.{}", ct.name));
    }
    for ct in &model.contacts {
        c.push(format!("min_slip.{}", ct.name));
    }
    c.push("stick_fraction".into());
    c.push("error".into());
    c
}

/// bifurcation.csv: equilibrium rows in parameter order, then each cycle branch in
/// continuation order (branch_index k: born at Hopf point k, from 1).
pub fn csv(model: &Model, d: &Diagram) -> String {
    let cols = columns(model);
    let nq = crate::mechanics::statics::free_coords(model).len();
    let nc = model.contacts.len();
    let mut out = cols.join(",");
    out.push('\n');
    for e in &d.equilibria {
        let mut r = vec![format!("{}", e.param), "equilibrium".into(), "0".into()];
        match &e.analysis {
            Ok(a) => {
                let f = a
                    .modes
                    .iter()
                    .filter(|m| m.frequency_hz > 0.0)
                    .max_by(|x, y| x.growth_rate.total_cmp(&y.growth_rate))
                    .map(|m| m.frequency_hz);
                r.extend([
                    (!a.unstable).to_string(),
                    cell(f),
                    String::new(),
                    cell(Some(a.max_growth_rate)),
                    String::new(),
                    String::new(),
                ]);
                r.extend(std::iter::repeat_n("0".to_string(), nq + nc));
                r.extend(
                    a.contact_forces
                        .iter()
                        .map(|f| if *f > IN_CONTACT_THRESHOLD { "1" } else { "0" }.to_string()),
                );
                r.extend(a.contact_forces.iter().map(|f| cell(Some(*f))));
                let slip = model.disc_speed.abs();
                r.extend(std::iter::repeat_n(cell(Some(slip)), nc));
                let stuck = model.disc_speed.abs() <= STICK_TOLERANCE * model.disc_speed.abs();
                r.push(if stuck { "1" } else { "0" }.into());
                r.push(String::new());
            }
            Err(err) => {
                r.extend(std::iter::repeat_n(String::new(), 6 + nq + 4 * nc + 1));
                r.push(err.replace([',', '\n'], ";"));
            }
        }
        out.push_str(&r.join(","));
        out.push('\n');
    }
    for (k, b) in d.cycles.iter().enumerate() {
        for p in &b.points {
            let mut r = vec![
                format!("{}", p.param),
                "cycle".into(),
                (k + 1).to_string(),
                p.verdict().as_str().to_string(),
                cell(Some(1.0 / p.period)),
                cell(Some(p.period)),
                String::new(),
                cell(Some(p.max_multiplier)),
                cell(Some(p.param_error)),
            ];
            let mins = |f: &dyn Fn(&Minima) -> Vec<f64>| -> Vec<String> {
                match &p.minima {
                    Some(m) => f(m).into_iter().map(|v| cell(Some(v))).collect(),
                    None => vec![String::new(); nc],
                }
            };
            match &p.stats {
                Some(s) => {
                    r.extend(s.coordinate_pp.iter().take(nq).map(|(_, v)| cell(Some(*v))));
                    r.extend(s.contacts.iter().map(|(_, c)| cell(Some(c.pp))));
                    r.extend(s.contacts.iter().map(|(_, c)| cell(Some(c.in_contact))));
                    r.extend(mins(&|m| m.force.iter().map(|x| x.value).collect()));
                    r.extend(mins(&|m| m.slip.iter().map(|x| x.value).collect()));
                    r.push(cell(Some(s.stick_fraction)));
                    r.push(String::new());
                }
                None => {
                    r.extend(std::iter::repeat_n(String::new(), nq + 4 * nc + 1));
                    r.push("no period statistics".into());
                }
            }
            out.push_str(&r.join(","));
            out.push('\n');
        }
    }
    out
}

/// A branch's extent and end, in bifurcation.json.
#[derive(Clone, Debug, Serialize)]
pub struct BranchReport {
    pub kind: &'static str,
    /// Index of the Hopf point it is born at (cycles, from 1), 0 for the equilibrium.
    pub index: usize,
    pub points: usize,
    /// The first and last point's parameter (omitted when the branch has no point).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub param_from: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub param_to: Option<f64>,
    pub stable_points: usize,
    /// Cycle points whose largest non-trivial multiplier is 1 within its error.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unresolved_points: Option<usize>,
    /// Where and why the branch ends.
    pub end: String,
    /// Why the branch is not resolved (its folds and criticality are then not claimed).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub unresolved: Option<String>,
    /// The Hopf parameter the first small cycles extrapolate to (p = p0 + c A^2 + d A^4, A
    /// the amplitude), with c and the fit's largest residual.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub normal_form: Option<NormalForm>,
}

#[derive(Clone, Debug, Serialize)]
pub struct NormalForm {
    pub hopf_param: f64,
    pub coefficient: f64,
    pub fit_residual: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct FoldReport {
    pub branch_index: usize,
    pub param: f64,
    pub param_error: f64,
    pub period_s: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub amplitude: Option<f64>,
    /// Each contact's force peak to peak (N/P0).
    pub pp: std::collections::BTreeMap<String, f64>,
}

/// A grazing or stick onset in bifurcation.json.
#[derive(Clone, Debug, Serialize)]
pub struct CrossingReport {
    pub branch_index: usize,
    #[serde(flatten)]
    pub crossing: Crossing,
}

#[derive(Clone, Debug, Serialize)]
pub struct Change {
    pub from: f64,
    pub to: f64,
    pub what: String,
}

/// bifurcation.json.
#[derive(Clone, Debug, Serialize)]
pub struct BifurcationReport {
    pub scene: String,
    pub scene_file: String,
    pub key: String,
    /// The key's value in the scene file (omitted when the scene leaves it to its default).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scene_value: Option<f64>,
    pub grid_points: usize,
    pub hopf_points: Vec<Hopf>,
    /// Folds of resolved branches.
    pub folds: Vec<FoldReport>,
    pub grazing: Vec<CrossingReport>,
    pub stick_onset: Vec<CrossingReport>,
    pub branches: Vec<BranchReport>,
    /// Stability changes that are not Hopf points, and equilibria lost.
    pub other_changes: Vec<Change>,
}

impl BifurcationReport {
    pub fn new(name: &str, problem: &Problem, d: &Diagram) -> BifurcationReport {
        let ok: Vec<f64> = d
            .equilibria
            .iter()
            .filter(|e| e.analysis.is_ok())
            .map(|e| e.param)
            .collect();
        let mut branches = vec![BranchReport {
            kind: "equilibrium",
            index: 0,
            points: d.equilibria.len(),
            param_from: ok.first().copied(),
            param_to: ok.last().copied(),
            stable_points: d
                .equilibria
                .iter()
                .filter(|e| e.stable() == Some(true))
                .count(),
            unresolved_points: None,
            unresolved: None,
            normal_form: None,
            end: if ok.len() == d.equilibria.len() {
                "followed over the whole grid".into()
            } else {
                format!(
                    "{} of {} grid points have no equilibrium analysis",
                    d.equilibria.len() - ok.len(),
                    d.equilibria.len()
                )
            },
        }];
        let mut folds = Vec::new();
        let (mut grazing, mut stick_onset) = (Vec::new(), Vec::new());
        for (k, b) in d.cycles.iter().enumerate() {
            let count = |v: Verdict| b.points.iter().filter(|p| p.verdict() == v).count();
            branches.push(BranchReport {
                kind: "cycle",
                index: k + 1,
                points: b.points.len(),
                param_from: b.points.first().map(|p| p.param),
                param_to: b.points.last().map(|p| p.param),
                stable_points: count(Verdict::Stable),
                unresolved_points: Some(count(Verdict::Unresolved)),
                end: b.end.clone(),
                unresolved: b.unresolved.clone(),
                normal_form: b.normal_form().map(|(p0, c, r)| NormalForm {
                    hopf_param: p0,
                    coefficient: c,
                    fit_residual: r,
                }),
            });
            if b.unresolved.is_none() {
                folds.extend(b.folds.iter().map(|f| FoldReport {
                    branch_index: k + 1,
                    param: f.param,
                    param_error: f.param_error,
                    period_s: f.period_s,
                    amplitude: f.amplitude,
                    pp: f.pp.clone(),
                }));
            }
            let tag = |c: &Crossing| CrossingReport {
                branch_index: k + 1,
                crossing: c.clone(),
            };
            grazing.extend(b.grazing.iter().map(tag));
            stick_onset.extend(b.stick_onset.iter().map(tag));
        }
        BifurcationReport {
            scene: name.to_string(),
            scene_file: problem.path.display().to_string(),
            key: problem.key.clone(),
            scene_value: crate::analysis::bifurcation::scene_value(&problem.src, &problem.key),
            grid_points: problem.values.len(),
            hopf_points: d.hopf.clone(),
            folds,
            grazing,
            stick_onset,
            branches,
            other_changes: d
                .other_changes
                .iter()
                .map(|(a, b, w)| Change {
                    from: *a,
                    to: *b,
                    what: w.clone(),
                })
                .collect(),
        }
    }

    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("bifurcation report serialises");
        s.push('\n');
        s
    }
}

/// The largest contact-force peak to peak (N/P0) of a cycle point: the diagram's amplitude.
fn amplitude(p: &crate::analysis::bifurcation::CyclePoint) -> Option<f64> {
    p.amplitude()
}

/// bifurcation.svg: amplitude (largest contact-force peak to peak) against the parameter.
pub fn figure(
    path: &Path,
    title: &str,
    r: &BifurcationReport,
    d: &Diagram,
) -> Result<(), PlotError> {
    let xs = d.equilibria.iter().map(|e| e.param).chain(
        d.cycles
            .iter()
            .flat_map(|b| b.points.iter().map(|p| p.param)),
    );
    let xr = range(xs);
    let yr = range(
        d.cycles
            .iter()
            .flat_map(|b| b.points.iter().filter_map(amplitude))
            .chain([0.0]),
    );
    let entries = vec![
        (
            "equilibrium".to_string(),
            Style {
                colour: PALETTE[6],
                dash: None,
            },
        ),
        (
            "cycles".to_string(),
            Style {
                colour: PALETTE[0],
                dash: None,
            },
        ),
        (
            "stable: solid".to_string(),
            Style {
                colour: PALETTE[6],
                dash: None,
            },
        ),
        (
            "unstable, unresolved: dashed".to_string(),
            Style {
                colour: PALETTE[6],
                dash: Some((6, 4)),
            },
        ),
        (
            "Hopf point".to_string(),
            Style {
                colour: PALETTE[1],
                dash: None,
            },
        ),
        (
            "fold (x)".to_string(),
            Style {
                colour: PALETTE[2],
                dash: None,
            },
        ),
        (
            "grazing (triangle)".to_string(),
            Style {
                colour: PALETTE[3],
                dash: None,
            },
        ),
        (
            "stick onset (square)".to_string(),
            Style {
                colour: PALETTE[4],
                dash: None,
            },
        ),
        (
            "scene's value".to_string(),
            Style {
                colour: RGBColor(150, 150, 150),
                dash: None,
            },
        ),
    ];
    render(path, (1000 + LEGEND_WIDTH + 40, 560), |root| {
        let root = root.titled(title, (FAMILY, 20)).map_err(e2s)?;
        let (main, strip) = root.split_horizontally(1000);
        let mut chart = ChartBuilder::on(&main)
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(80)
            .build_cartesian_2d(keyed(xr.0, xr.1, true), keyed(yr.0, yr.1, false))
            .map_err(e2s)?;
        chart
            .configure_mesh()
            .x_desc(crate::report::labels::axis_label(&r.key))
            .y_desc("amplitude: largest contact-force peak to peak (N/P0)")
            .label_style((FAMILY, 13))
            .axis_desc_style((FAMILY, 15))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(e2s)?;
        let mut seg =
            |a: (f64, f64), b: (f64, f64), stable: bool, c: RGBColor| -> Result<(), String> {
                if stable {
                    chart
                        .draw_series(LineSeries::new(vec![a, b], c.stroke_width(2)))
                        .map_err(e2s)?;
                } else {
                    chart
                        .draw_series(DashedLineSeries::new(vec![a, b], 6, 4, c.stroke_width(2)))
                        .map_err(e2s)?;
                }
                Ok(())
            };
        for w in d.equilibria.windows(2) {
            if let (Some(a), Some(b)) = (w[0].stable(), w[1].stable()) {
                seg((w[0].param, 0.0), (w[1].param, 0.0), a && b, PALETTE[6])?;
            }
        }
        for (k, b) in d.cycles.iter().enumerate() {
            let col = PALETTE[k % 6];
            for w in b.points.windows(2) {
                if let (Some(ya), Some(yb)) = (amplitude(&w[0]), amplitude(&w[1])) {
                    seg(
                        (w[0].param, ya),
                        (w[1].param, yb),
                        [&w[0], &w[1]].iter().all(|q| q.verdict() == Verdict::Stable),
                        col,
                    )?;
                }
            }
        }
        if let Some(v) = r.scene_value.filter(|v| *v >= xr.0 && *v <= xr.1) {
            chart
                .draw_series(LineSeries::new(
                    vec![(v, yr.0), (v, yr.1)],
                    RGBColor(150, 150, 150).stroke_width(1),
                ))
                .map_err(e2s)?;
        }
        chart
            .draw_series(
                r.hopf_points
                    .iter()
                    .map(|h| Circle::new((h.param, 0.0), 5, PALETTE[1].filled())),
            )
            .map_err(e2s)?;
        chart
            .draw_series(r.hopf_points.iter().map(|h| {
                // Above and right of the point, clear of the equilibrium line and the axis.
                EmptyElement::at((h.param, 0.0))
                    + Text::new(format!("Hopf {} Hz", num(h.frequency_hz, 5)), (8, -20), (FAMILY, 12))
            }))
            .map_err(e2s)?;
        let at = |a: Option<f64>| a.unwrap_or(0.0);
        chart
            .draw_series(
                r.folds
                    .iter()
                    .map(|f| Cross::new((f.param, at(f.amplitude)), 6, PALETTE[2].stroke_width(2))),
            )
            .map_err(e2s)?;
        chart
            .draw_series(r.grazing.iter().map(|g| {
                TriangleMarker::new(
                    (g.crossing.param, at(g.crossing.amplitude)),
                    7,
                    PALETTE[3].filled(),
                )
            }))
            .map_err(e2s)?;
        chart
            .draw_series(r.stick_onset.iter().map(|g| {
                let (x, y) = (g.crossing.param, at(g.crossing.amplitude));
                EmptyElement::at((x, y))
                    + Rectangle::new([(-5, -5), (5, 5)], PALETTE[4].filled())
            }))
            .map_err(e2s)?;
        legend(&strip, &entries)
    })
}
