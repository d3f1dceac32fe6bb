//! The periodic-orbit report: cycle.json (what `squeal cycle` found) and, with --plot,
//! cycle.svg: the phase portrait of each free coordinate and the contact forces over one
//! period.

use crate::analysis::cycle::{Cycle, Decay, Fate, STICK_TOLERANCE};
use crate::analysis::{ContactStats, StateFractions};
use crate::report::plot::{e2s, keyed, range, render, PlotError, FAMILY, PALETTE};
use crate::scene::Scene;
use crate::text::num;
use plotters::prelude::*;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// How the orbit was found (section, tolerances, accuracy).
#[derive(Clone, Debug, Serialize)]
pub struct Shooting {
    /// Time of the section's reference state, s: the transient (--from) plus any periods
    /// followed after a stalled Newton.
    pub from_s: f64,
    pub section: &'static str,
    /// Final residual |phi(y0, T) - y0| relative to each component's scale (max norm).
    pub residual: f64,
    pub iterations: usize,
    pub method: &'static str,
    pub rtol: f64,
    /// |trivial multiplier - 1|: the accuracy of the monodromy.
    pub trivial_multiplier_error: f64,
    /// How the monodromy was computed.
    pub monodromy: &'static str,
    /// Flows the shooting ran (whole runs and monodromy segments).
    pub flows: u64,
    /// |phi(y0, T) - y0| / scale by the ODE driver's own run (the shooting used the hybrid
    /// flow of the monodromy): a cross-check of the two integrations.
    pub driver_residual: f64,
}

/// How the automatic transient ended.
#[derive(Clone, Debug, Serialize)]
pub struct Transient {
    /// The user's minimum transient (--from), s.
    pub min_s: f64,
    /// The transient's mean lap (the period guess from the trajectory's own returns), s.
    pub lap_s: f64,
    /// Consecutive laps whose extremes agreed within `tolerance` of the swing.
    pub laps_compared: f64,
    pub tolerance: f64,
}

/// Where a run from near an unstable cycle goes.
#[derive(Clone, Debug, Serialize)]
pub struct FateReport {
    /// "decays", "settles" or "unknown".
    pub outcome: &'static str,
    pub description: String,
}

/// The words for a [`Fate`] ("decays to the equilibrium by t = ... s", ...).
pub fn describe_fate(f: &Fate) -> String {
    match f {
        Fate::Decays { t } => format!("decays to the equilibrium (by t = {} s)", num(*t, 6)),
        Fate::Settles {
            t,
            period,
            swing,
            observable,
        } => format!(
            "settles by t = {} s onto a cycle of lap {} s ({observable} swinging {})",
            num(*t, 6),
            num(*period, 8),
            num(*swing, 4)
        ),
        Fate::Unknown(why) => format!("goes nowhere this analysis could follow: {why}"),
    }
}

/// cycle.json when the transient decays.
#[derive(Clone, Debug, Serialize)]
pub struct DecayReport {
    pub scene: String,
    pub scene_file: String,
    /// "decays": the transient decays to the equilibrium.
    pub verdict: &'static str,
    pub message: String,
    /// When every swing was below `decay_swing`, s.
    pub t_s: f64,
    /// The largest swing then (contact forces in P0, coordinates in units of P0/k).
    pub swing: f64,
    pub decay_swing: f64,
}

impl DecayReport {
    pub fn new(scene: &Scene, d: &Decay) -> DecayReport {
        DecayReport {
            scene: scene.name.clone(),
            scene_file: scene.path.display().to_string(),
            verdict: "decays",
            message: "the transient decays to the equilibrium".into(),
            t_s: d.t,
            swing: d.swing,
            decay_swing: crate::analysis::cycle::settle::DECAY_SWING,
        }
    }

    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("decay report serialises");
        s.push('\n');
        s
    }
}

/// Most rows of cycle.csv: a longer period is written at a coarser step (period / this),
/// said in cycle.json (`csv_dt_s`), so the file stays below about 150 MB.
pub const MAX_CSV_ROWS: f64 = 1e6;

/// The output step of cycle.csv for a cycle of `period` s in a scene sampled every `dt`.
pub fn csv_step(dt: f64, period: f64) -> f64 {
    dt.max(period / MAX_CSV_ROWS)
}

/// cycle.json.
#[derive(Clone, Debug, Serialize)]
pub struct CycleReport {
    pub scene: String,
    pub scene_file: String,
    /// "cycle": a cycle was found (`stability` says which kind).
    pub verdict: &'static str,
    /// "stable", "unstable", "neutral" or "unresolved" (docs/nonlinear.md).
    pub stability: &'static str,
    /// Error bound of the multipliers' moduli.
    pub floquet_tolerance: f64,
    /// For an unstable cycle: where a run from near it goes.
    pub fate: Option<FateReport>,
    pub period_s: f64,
    pub frequency_hz: f64,
    /// Eigenvalues of the monodromy, `[re, im]`, by decreasing modulus.
    pub floquet_multipliers: Vec<[f64; 2]>,
    /// Largest modulus of the non-trivial multipliers.
    pub max_nontrivial_multiplier: f64,
    /// Every non-trivial multiplier strictly inside the unit circle.
    pub stable: bool,
    /// The largest non-trivial multiplier is on the unit circle within the accuracy of the
    /// monodromy (neither attracting nor repelling at that accuracy).
    pub neutral: bool,
    /// Over one period, per contact (N/P0).
    pub contacts: BTreeMap<String, ContactStats>,
    pub contact_states: BTreeMap<String, StateFractions>,
    /// Fraction of the period in which any contact sticks (|slip speed| <= stick_tolerance).
    pub stick_fraction: f64,
    /// "events": the stick phases' own event times (stick-slip friction); "samples": the
    /// fraction of STAT_SAMPLES samples within the tolerance.
    pub stick_from: &'static str,
    pub stick: BTreeMap<String, f64>,
    /// m/s: STICK_TOLERANCE times the disc speed.
    pub stick_tolerance_m_s: f64,
    /// Peak to peak over the period of each free coordinate and velocity (SI).
    pub coordinate_pp: BTreeMap<String, f64>,
    /// Per contact, its impacts in one period (re-contacts after at least
    /// `impact_min_separation_s` of separation; see docs/analysis.md).
    pub impact_min_separation_s: f64,
    pub impacts: BTreeMap<String, crate::analysis::impacts::ImpactStats>,
    /// The start state on the section: column names as in cycle.csv, and values.
    pub start_columns: Vec<String>,
    pub start_state: Vec<f64>,
    /// Step of cycle.csv's rows, s: the scene's output_dt, or period / 1e6 when coarser.
    pub csv_dt_s: f64,
    pub transient: Transient,
    pub shooting: Shooting,
}

impl CycleReport {
    /// The report of `c`, found after a transient of `from` s.
    pub fn new(scene: &Scene, c: &Cycle, csv_dt: f64) -> CycleReport {
        let m = &scene.model;
        let cols = m.columns();
        CycleReport {
            scene: scene.name.clone(),
            scene_file: scene.path.display().to_string(),
            verdict: "cycle",
            stability: c.floquet.verdict.as_str(),
            floquet_tolerance: c.floquet.tolerance,
            fate: c.fate.as_ref().map(|f| FateReport {
                outcome: match f {
                    Fate::Decays { .. } => "decays",
                    Fate::Settles { .. } => "settles",
                    Fate::Unknown(_) => "unknown",
                },
                description: describe_fate(f),
            }),
            period_s: c.orbit.period,
            frequency_hz: 1.0 / c.orbit.period,
            floquet_multipliers: c.floquet.multipliers.iter().map(|z| [z.re, z.im]).collect(),
            max_nontrivial_multiplier: c.floquet.max_nontrivial,
            stable: c.floquet.stable,
            neutral: c.floquet.neutral,
            contacts: c.stats.contacts.iter().cloned().collect(),
            contact_states: c.stats.states.clone(),
            stick_fraction: c.stats.stick_fraction,
            stick_from: if c.stats.stick_exact {
                "events"
            } else {
                "samples"
            },
            stick: c.stats.stick.iter().cloned().collect(),
            stick_tolerance_m_s: STICK_TOLERANCE * m.disc_speed.abs(),
            coordinate_pp: c.stats.coordinate_pp.iter().cloned().collect(),
            impact_min_separation_s: crate::analysis::impacts::MIN_SEPARATION,
            impacts: c.stats.impacts.iter().cloned().collect(),
            start_columns: cols[1..=m.state_len()].to_vec(),
            start_state: c.start.clone(),
            csv_dt_s: csv_dt,
            transient: Transient {
                min_s: c.min_from,
                lap_s: c.lap_s,
                laps_compared: c.settle_change,
                tolerance: crate::analysis::cycle::settle::SETTLE_TOL,
            },
            shooting: Shooting {
                from_s: c.from,
                section: "the hyperplane normal to the (scaled) vector field through the state \
                          of the lap after from_s where that field is largest, no body stuck",
                residual: c.orbit.residual,
                iterations: c.orbit.iterations,
                method: "dop853",
                rtol: crate::analysis::cycle::model_flow::SHOOT_RTOL,
                trivial_multiplier_error: c.floquet.trivial_error,
                monodromy: "segment sensitivities (variational equations of the frozen-mode \
                            flow, exact Jacobian; a stick-slip law's by central differences of \
                            its field) times the saltation matrix of each event",
                flows: c.flows,
                driver_residual: c.driver_residual,
            },
        }
    }

    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("cycle report serialises");
        s.push('\n');
        s
    }
}

/// One period's samples for the figure.
#[derive(Clone, Debug, Default)]
pub struct PeriodSamples {
    pub t: Vec<f64>,
    /// Full states (6 per body).
    pub y: Vec<Vec<f64>>,
    /// Contact forces N/P0.
    pub f: Vec<Vec<f64>>,
}

impl crate::run::Observer for PeriodSamples {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        self.t.push(t);
        self.y.push(state.to_vec());
        self.f.push(forces.to_vec());
        Ok(())
    }
}

/// cycle.svg: one phase portrait (displacement from the period mean against velocity) per
/// free coordinate, then the contact forces over the period.
pub fn figure(
    path: &Path,
    scene: &Scene,
    coords: &[(usize, usize)],
    s: &PeriodSamples,
    period: f64,
) -> Result<(), PlotError> {
    let m = &scene.model;
    let n = coords.len();
    let title = format!(
        "{}: limit cycle, period {} ms",
        scene.name,
        num(period * 1e3, 6)
    );
    render(path, (1100, 380 * (n as u32).div_ceil(3) + 420), |root| {
        let root = root.titled(&title, (FAMILY, 20)).map_err(e2s)?;
        let rows = (n.div_ceil(3)) as u32;
        let (top, bottom) = root.split_vertically(380 * rows);
        let cells = top.split_evenly((rows as usize, 3));
        for (i, &(b, k)) in coords.iter().enumerate() {
            let idx = crate::model::BODY_DOF * b + k;
            let mean = s.y.iter().map(|y| y[idx]).sum::<f64>() / s.y.len().max(1) as f64;
            let (unit, f) = if k == 2 { ("mrad", 1e3) } else { ("um", 1e6) };
            let (vunit, vf) = if k == 2 { ("rad/s", 1.0) } else { ("m/s", 1.0) };
            let pts: Vec<(f64, f64)> =
                s.y.iter()
                    .map(|y| ((y[idx] - mean) * f, y[idx + 3] * vf))
                    .collect();
            let xr = range(pts.iter().map(|p| p.0));
            let yr = range(pts.iter().map(|p| p.1));
            let name = format!("{}.{}", m.bodies[b].name, ["x", "y", "theta"][k]);
            let mut chart = ChartBuilder::on(&cells[i])
                .margin(12)
                .caption(
                    format!("({}) phase portrait of {name}", (b'a' + i as u8) as char),
                    (FAMILY, 16),
                )
                .x_label_area_size(40)
                .y_label_area_size(70)
                .build_cartesian_2d(keyed(xr.0, xr.1, true), keyed(yr.0, yr.1, false))
                .map_err(e2s)?;
            chart
                .configure_mesh()
                .x_desc(format!("{name} - mean ({unit})"))
                .y_desc(format!("velocity ({vunit})"))
                .label_style((FAMILY, 12))
                .axis_desc_style((FAMILY, 13))
                .light_line_style(WHITE.mix(0.0))
                .draw()
                .map_err(e2s)?;
            let mut closed = pts.clone();
            if let Some(p) = pts.first() {
                closed.push(*p);
            }
            chart
                .draw_series(LineSeries::new(closed, PALETTE[0].stroke_width(2)))
                .map_err(e2s)?;
        }
        let yr = range(s.f.iter().flatten().copied().chain([0.0]));
        let mut chart = ChartBuilder::on(&bottom)
            .margin(12)
            .caption(
                format!(
                    "({}) contact forces over one period",
                    (b'a' + n as u8) as char
                ),
                (FAMILY, 16),
            )
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(keyed(0.0, period * 1e3, true), keyed(yr.0, yr.1, false))
            .map_err(e2s)?;
        chart
            .configure_mesh()
            .x_desc("time from the section (ms)")
            .y_desc("N / P0")
            .label_style((FAMILY, 12))
            .axis_desc_style((FAMILY, 13))
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(e2s)?;
        for (j, c) in m.contacts.iter().enumerate() {
            let col = PALETTE[j % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(
                    s.t.iter().zip(&s.f).map(|(t, f)| (t * 1e3, f[j])),
                    col.stroke_width(2),
                ))
                .map_err(e2s)?
                .label(c.name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .label_font((FAMILY, 13))
            .border_style(BLACK)
            .background_style(WHITE.mix(0.9))
            .draw()
            .map_err(e2s)?;
        Ok(())
    })
}
