//! Periodic orbits (limit cycles) of a model: a transient to bring the state near the cycle,
//! then shooting on a Poincare section ([`shooting`]) through the ODE driver's own event
//! handling ([`model_flow`]), Floquet multipliers ([`mod@floquet`]) and the statistics of one
//! period (contact forces, contact states, stick).

pub mod floquet;
pub mod hybrid;
pub mod model_flow;
mod period;
pub mod settle;
pub mod shooting;

pub use floquet::{floquet, floquet_bounded, Floquet, Verdict};
pub use model_flow::{ModelFlow, STICK_TOLERANCE};
pub use period::{period_stats, PeriodObserver, PeriodStats};
use period::cycle_stats;
pub use shooting::{return_time, shoot, Flow, Orbit, ShootError, ShootOptions};

use crate::model::Model;
use crate::run::{Observer, RunError};
use crate::settings::Settings;
use std::time::Instant;

/// Default minimum transient, s: none (the transient ends when the envelope settles,
/// [`settle`]).
pub const DEFAULT_FROM: f64 = 0.0;
/// Output samples per period for the period statistics (when not written to a CSV).
pub const STAT_SAMPLES: usize = 2000;

/// Restarts of a stalled shooting, each RETRY_PERIODS periods further along the trajectory
/// and after the envelope has settled again from there.
pub const RETRIES: usize = 20;
pub const RETRY_PERIODS: f64 = 100.0;

/// What `cycle` may spend.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Budget {
    /// Simulated time of the automatic transient after `from`, s.
    pub transient_s: f64,
    /// Wall time of the whole analysis, s.
    pub wall_s: f64,
    /// Flows of the shooting (whole runs and monodromy segment runs).
    pub flows: u64,
}

impl Default for Budget {
    /// 300 s of transient (case4-c30 at mu = 0.25 settles after about 13 s), 600 s of wall
    /// time, 20 000 flows.
    fn default() -> Self {
        Budget {
            transient_s: 300.0,
            wall_s: 600.0,
            flows: 20_000,
        }
    }
}

/// Why no cycle was found.
#[derive(Debug, thiserror::Error)]
pub enum CycleError {
    /// A run of the model failed (e.g. the pad left the disc, or stuck under Coulomb friction).
    #[error("the run failed: {0}")]
    Run(#[from] RunError),
    /// The transient decayed to the equilibrium (from [`find_cycle`], which wants a cycle).
    #[error("the transient decays to the equilibrium (swing {swing:.2e} of P0 at t = {t} s)")]
    Decayed { swing: f64, t: f64 },
    /// The budget ran out (transient, flows or wall time) before a cycle was found.
    #[error("no cycle found within the budget: {why}; tried: {tried}")]
    Budget { why: String, tried: String },
    #[error("Floquet multipliers: {0}")]
    Floquet(String),
}

/// A limit cycle of a model.
#[derive(Clone, Debug)]
pub struct Cycle {
    /// The orbit in the flow's reduced coordinates.
    pub orbit: Orbit,
    pub floquet: Floquet,
    /// The start state on the section, full (6 per body).
    pub start: Vec<f64>,
    /// Time of the section's reference state from the run's start, s: the transient plus
    /// any periods followed after a stalled Newton.
    pub from: f64,
    pub stats: PeriodStats,
    /// The user's minimum transient, s.
    pub min_from: f64,
    /// Laps compared to decide that the transient settled.
    pub settle_change: f64,
    /// The transient's mean lap (the period guess), s.
    pub lap_s: f64,
    /// Flows the shooting ran.
    pub flows: u64,
    /// |phi(y0, T) - y0| / scale (max norm) by the ODE driver's own run: a check of the
    /// hybrid flow the shooting used.
    pub driver_residual: f64,
    /// For an unstable cycle: where a run from near it goes.
    pub fate: Option<Fate>,
}

/// How a transient ended in the equilibrium.
#[derive(Clone, Debug, PartialEq)]
pub struct Decay {
    /// When every swing was below [`settle::DECAY_SWING`], s.
    pub t: f64,
    /// The largest swing of the last laps then (P0, or scale units).
    pub swing: f64,
}

/// Where a run from near an unstable cycle goes.
#[derive(Clone, Debug, PartialEq)]
pub enum Fate {
    /// It decays to the equilibrium.
    Decays { t: f64 },
    /// It settles onto a cycle of this lap period and swing (of `observable`).
    Settles {
        t: f64,
        period: f64,
        swing: f64,
        observable: String,
    },
    /// Neither within the budget, or the run failed: the reason.
    Unknown(String),
}

/// The outcome of `cycle`: one verdict.
#[derive(Clone, Debug)]
pub enum Outcome {
    Cycle(Box<Cycle>),
    Decays(Decay),
}

/// Run `model` (from its initial state, `settings` as the scene gives them) for at least
/// `from` s and until the transient settles, then find the periodic orbit there by shooting.
/// A transient that decays is an error here ([`analyse`] returns it as an outcome).
pub fn find_cycle(model: &Model, settings: &Settings, from: f64) -> Result<Cycle, CycleError> {
    match analyse(model, settings, from, &Budget::default())? {
        Outcome::Cycle(c) => Ok(*c),
        Outcome::Decays(d) => Err(CycleError::Decayed {
            swing: d.swing,
            t: d.t,
        }),
    }
}

/// Outcome of a transient run from `y0` (full) for at least `from` s and at most
/// `from + transient_s`, sampled every `dt`.
fn transient(
    flow: &ModelFlow,
    settings: &Settings,
    y0: &[f64],
    from: f64,
    transient_s: f64,
    deadline: Instant,
) -> Result<settle::Settled, CycleError> {
    let dt = settings.solver.output_dt;
    let mut s = settings.clone();
    s.t_end = from + transient_s;
    let mut obs = settle::Settle::new(flow, from, dt, deadline);
    let r =
        crate::Simulation::new(&flow.model)
            .settings(s)
            .run_from(crate::Backend::Ode, y0, &mut obs);
    match r {
        Ok(_) => Ok(obs.budget(format!(
            "the envelope did not settle within the transient budget of {} s (after t = {} s)",
            crate::text::num(transient_s, 6),
            crate::text::num(from, 6)
        ))),
        Err(RunError::Output(e)) if e.to_string() == settle::STOP => {
            Ok(obs.outcome.expect("a stopped transient has decided"))
        }
        Err(e) => Err(e.into()),
    }
}

/// A settled transient's (time, state, laps, observable), or how the analysis ends: the
/// transient decayed (at `t0` plus its own time) or the budget ran out.
#[allow(clippy::type_complexity)]
fn settled(
    s: settle::Settled,
    t0: f64,
) -> Result<(f64, Vec<f64>, Vec<settle::Lap>, String), Result<Outcome, CycleError>> {
    match s {
        settle::Settled::Decayed { t, swing, .. } => Err(Ok(Outcome::Decays(Decay { t: t0 + t, swing }))),
        settle::Settled::Budget { why, observable, laps, .. } => Err(Err(CycleError::Budget {
            tried: describe_laps(&observable, &laps),
            why,
        })),
        settle::Settled::Cycle { t, state, laps, observable, .. } => Ok((t, state, laps, observable)),
    }
}

/// What a failed shooting tried: the settled laps, the time it started from and its flows.
fn shooting_tried(observable: &str, laps: &[settle::Lap], t: f64, flow: &ModelFlow) -> String {
    format!(
        "{}; shooting from t = {} s, {} flows",
        describe_laps(observable, laps),
        crate::text::num(t, 6),
        flow.flows.get()
    )
}

/// The laps of a settled transient, described.
fn describe_laps(observable: &str, laps: &[settle::Lap]) -> String {
    match laps.last() {
        Some(l) => format!(
            "{observable} swinging {} over laps of {} s",
            crate::text::num(l.swing(), 4),
            crate::text::num(l.duration, 6)
        ),
        None => format!("no lap of any observable ({observable})"),
    }
}

/// Samples of a run in reduced coordinates, with the scaled field's norm (for the section).
struct Section<'a> {
    flow: &'a ModelFlow,
    h: hybrid::Hybrid<'a>,
    samples: Vec<(f64, Vec<f64>, f64)>,
}

impl Observer for Section<'_> {
    fn sample(&mut self, t: f64, state: &[f64], _: &[f64]) -> std::io::Result<()> {
        let mut full = state.to_vec();
        let mode = self.h.initial_mode(&mut full);
        let mut dy = vec![0.0; full.len()];
        self.h.rhs(&full, &mode, &mut dy);
        let s = self.flow.scale_red();
        let f = self.flow.reduce(&dy);
        let stuck = mode.phases.contains(&crate::mechanics::stick::Phase::Stick);
        let norm = if stuck {
            -1.0
        } else {
            f.iter()
                .zip(s)
                .map(|(a, b)| (a / b).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        self.samples.push((t, self.flow.reduce(state), norm));
        Ok(())
    }
}

/// The section's reference state and the return time nearest `t_guess`: the sample of the
/// first lap where the scaled field is largest (no body stuck), and the trajectory's
/// crossings of the hyperplane there normal to the field.
fn section(flow: &ModelFlow, y: &[f64], t_guess: f64) -> Result<(Vec<f64>, f64), CycleError> {
    let n = STAT_SAMPLES;
    let dt = t_guess / n as f64;
    let mut obs = Section {
        flow,
        h: hybrid::Hybrid::new(flow, None),
        samples: Vec::with_capacity(3 * n),
    };
    flow.observe(&flow.reduce(y), 2.6 * t_guess, dt, &mut obs)?;
    let samples = obs.samples;
    let (i, best) = samples
        .iter()
        .enumerate()
        .take(n)
        .max_by(|a, b| a.1 .2.total_cmp(&b.1 .2))
        .map(|(i, x)| (i, x.2))
        .unwrap_or((0, -1.0));
    let no_section = |why: &str| CycleError::Budget {
        why: format!("no Poincare section: {why}"),
        tried: format!("a lap of {} s", crate::text::num(t_guess, 6)),
    };
    if !(best > 0.0) {
        return Err(no_section(
            "the trajectory is stuck or at rest over a whole lap",
        ));
    }
    let (t_ref, y_ref) = (samples[i].0, samples[i].1.clone());
    let s = flow.scale_red();
    let mut h = hybrid::Hybrid::new(flow, None);
    let _ = &mut h;
    let mut full = flow.full(&y_ref);
    let mode = h.initial_mode(&mut full);
    let mut dy = vec![0.0; full.len()];
    h.rhs(&full, &mode, &mut dy);
    let f = flow.reduce(&dy);
    let side = |z: &[f64]| -> f64 {
        z.iter()
            .zip(&y_ref)
            .zip(f.iter().zip(s))
            .map(|((a, b), (f, s))| (a - b) * f / (s * s))
            .sum()
    };
    // Upward crossings after the reference, the one whose time is nearest the lap's.
    let mut best_t: Option<f64> = None;
    let mut prev: Option<(f64, f64)> = None;
    for (t, z, _) in &samples[i + 1..] {
        let d = side(z);
        if let Some((tp, dp)) = prev {
            if dp < 0.0 && d >= 0.0 {
                let tc = tp + (t - tp) * (-dp) / (d - dp) - t_ref;
                if best_t.is_none_or(|b| (tc - t_guess).abs() < (b - t_guess).abs()) {
                    best_t = Some(tc);
                }
            }
        }
        prev = Some((*t, d));
    }
    let t0 = best_t.ok_or_else(|| no_section("the trajectory did not return to it"))?;
    Ok((y_ref, t0))
}

/// The one outcome of `model` from its initial state: the transient (at least `from` s, then
/// until it settles or decays), then shooting from where it settled, Floquet multipliers
/// with saltation matrices, and for an unstable cycle where a run from near it goes.
pub fn analyse(
    model: &Model,
    settings: &Settings,
    from: f64,
    budget: &Budget,
) -> Result<Outcome, CycleError> {
    let started = Instant::now();
    let deadline = started + std::time::Duration::from_secs_f64(budget.wall_s);
    let sim = crate::Simulation::new(model);
    let y_init = sim.initial_state()?;
    let probe = ModelFlow::new(
        model.clone(),
        model_flow::shooting_settings(model, settings),
        &y_init,
        1.0,
    );
    let first = transient(&probe, settings, &y_init, from, budget.transient_s, deadline)?;
    let (t_settle, mut state, mut laps, mut observable) = match settled(first, 0.0) {
        Ok(v) => v,
        Err(end) => return end,
    };
    // Newton from a state still off the cycle can stall short of the tolerance, and an
    // envelope at a turning (a decaying beat over a slowly growing mode) can pass for a
    // settled one: then the trajectory is followed RETRY_PERIODS more periods, the
    // envelope left to settle again from there, and the shooting restarted.
    let mut extra = 0.0;
    let mut attempt = 0;
    let mut spent = 0;
    let (mut flow, orbit, lap) = loop {
        let lap = laps.iter().map(|l| l.duration).sum::<f64>() / laps.len() as f64;
        let mut flow = ModelFlow::new(
            model.clone(),
            model_flow::shooting_settings(model, settings),
            &state,
            std::f64::consts::TAU / lap,
        )
        .with_saltation(Some(deadline));
        flow.flows.set(spent);
        let tried = |flow: &ModelFlow, extra: f64| shooting_tried(&observable, &laps, t_settle + extra, flow);
        let (y_ref, t0) = section(&flow, &state, lap)?;
        let over = |flow: &ModelFlow| flow.flows.get() > budget.flows || Instant::now() > deadline;
        match shoot(&mut flow, &y_ref, t0, &ShootOptions::default()) {
            Ok(o) => break (flow, o, lap),
            Err(
                ShootError::NoConvergence { .. } | ShootError::Point { .. } | ShootError::Singular,
            ) if attempt < RETRIES && !over(&flow) => {
                let dt = (RETRY_PERIODS * t0 / lap).round().max(1.0) * lap;
                let y = flow.flow(&y_ref, dt).map_err(|e| CycleError::Budget {
                    why: format!("a run between the shooting's attempts failed: {e}"),
                    tried: tried(&flow, extra),
                })?;
                extra += dt;
                attempt += 1;
                spent = flow.flows.get();
                let left = budget.transient_s - (t_settle + extra - from);
                let again = transient(&probe, settings, &flow.full_from(&state, &y), 0.0, left.max(0.0), deadline)?;
                let t;
                (t, state, laps, observable) = match settled(again, t_settle + extra) {
                    Ok(v) => v,
                    Err(end) => return end,
                };
                extra += t;
            }
            Err(e) => {
                let why = if over(&flow) {
                    format!(
                        "the budget ({} flows, {} s of wall time) ran out; last: {e}",
                        budget.flows, budget.wall_s
                    )
                } else {
                    format!("the shooting failed: {e}")
                };
                return Err(CycleError::Budget {
                    why,
                    tried: tried(&flow, extra),
                });
            }
        }
    };
    let tried = |flow: &ModelFlow, extra: f64| shooting_tried(&observable, &laps, t_settle + extra, flow);
    let floor = match flow.moduli_error(&orbit.y0, orbit.period, &orbit.monodromy) {
        Some(e) => e.map_err(|e| CycleError::Budget {
            why: format!("the check run of the monodromy failed: {e}"),
            tried: tried(&flow, extra),
        })?,
        None => floquet::DIFFERENCES_FLOOR,
    };
    let fl = floquet_bounded(&orbit.monodromy, floor).map_err(CycleError::Floquet)?;
    let stats = cycle_stats(&flow, &orbit)?;
    // The ODE driver's own run over the period (the shooting used the hybrid flow).
    let back = flow
        .flow(&orbit.y0, orbit.period)
        .map_err(|e| CycleError::Budget {
            why: format!("the driver's run over the period failed: {e}"),
            tried: tried(&flow, extra),
        })?;
    let driver_residual = back
        .iter()
        .zip(&orbit.y0)
        .zip(flow.scale_red())
        .map(|((a, b), s)| ((a - b) / s).abs())
        .fold(0.0, f64::max);
    let fate = if fl.verdict == Verdict::Unstable {
        Some(fate(&flow, settings, &orbit, budget, deadline))
    } else {
        None
    };
    Ok(Outcome::Cycle(Box::new(Cycle {
        from: t_settle + extra,
        start: flow.full(&orbit.y0),
        settle_change: laps.len() as f64,
        min_from: from,
        lap_s: lap,
        flows: flow.flows.get(),
        driver_residual,
        orbit,
        floquet: fl,
        stats,
        fate,
    })))
}

/// Where a run from near the unstable `orbit` goes: its start pushed by 1e-3 of the scale
/// along the monodromy's dominant direction, then the automatic transient.
fn fate(
    flow: &ModelFlow,
    settings: &Settings,
    orbit: &Orbit,
    budget: &Budget,
    deadline: Instant,
) -> Fate {
    let n = orbit.y0.len();
    let s = flow.scale_red();
    // Dominant direction by power iteration on the scaled monodromy.
    let mut v = vec![1.0; n];
    for _ in 0..50 {
        let w: Vec<f64> = (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| orbit.monodromy[(i, j)] * s[j] * v[j])
                    .sum::<f64>()
                    / s[i]
            })
            .collect();
        let norm = w.iter().map(|x| x * x).sum::<f64>().sqrt();
        if !(norm > 0.0) {
            break;
        }
        v = w.iter().map(|x| x / norm).collect();
    }
    let y: Vec<f64> = (0..n).map(|i| orbit.y0[i] + 1e-3 * s[i] * v[i]).collect();
    match transient(
        flow,
        settings,
        &flow.full(&y),
        0.0,
        budget.transient_s,
        deadline,
    ) {
        Ok(settle::Settled::Decayed { t, .. }) => Fate::Decays { t },
        Ok(settle::Settled::Cycle {
            t,
            laps,
            observable,
            ..
        }) => Fate::Settles {
            t,
            period: laps.iter().map(|l| l.duration).sum::<f64>() / laps.len() as f64,
            swing: laps.last().map_or(0.0, settle::Lap::swing),
            observable,
        },
        Ok(settle::Settled::Budget { why, .. }) => Fate::Unknown(why),
        Err(e) => Fate::Unknown(e.to_string()),
    }
}
