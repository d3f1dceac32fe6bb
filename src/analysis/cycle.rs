//! Periodic orbits (limit cycles) of a model: a transient to bring the state near the cycle,
//! then shooting on a Poincare section ([`shooting`]) through the ODE driver's own event
//! handling ([`model_flow`]), Floquet multipliers ([`floquet`]) and the statistics of one
//! period (contact forces, contact states, stick).

pub mod floquet;
pub mod model_flow;
pub mod shooting;

pub use floquet::{floquet, Floquet};
pub use model_flow::{ModelFlow, STICK_TOLERANCE};
pub use shooting::{return_time, shoot, Flow, Orbit, ShootError, ShootOptions};

use super::{ContactStats, StateFractions, Statistics};
use crate::model::Model;
use crate::run::{Observer, RunError};
use crate::settings::Settings;
use std::collections::BTreeMap;

/// Default transient before the shooting, s: long enough for the damped case-4 scenes of
/// scenes/cycle/ to settle (their slowest growth is about 3 1/s).
pub const DEFAULT_FROM: f64 = 2.0;
/// Output samples per period for the period statistics (when not written to a CSV).
pub const STAT_SAMPLES: usize = 2000;
/// Below this scaled amplitude (of P0/k) the transient is taken to have decayed to a point.
pub const MIN_AMPLITUDE: f64 = 1e-4;

/// Restarts of a stalled shooting, each RETRY_PERIODS periods further along the trajectory
/// (20: case4-c30 from 0.5 s, still far inside its cycle, converges after 14).
pub const RETRIES: usize = 20;
pub const RETRY_PERIODS: f64 = 100.0;

/// Why no bounded cycle was found.
#[derive(Debug, thiserror::Error)]
pub enum CycleError {
    /// The transient or a shooting run failed (e.g. the pad left the disc, or stuck).
    #[error("no bounded cycle: {0}")]
    Run(#[from] RunError),
    /// The transient decayed to the equilibrium: nothing periodic to shoot on.
    #[error("no cycle: the transient decayed to a point (amplitude {amplitude:.2e} of P0/k over {window_s:.3e} s after t = {from} s)")]
    Decayed {
        amplitude: f64,
        window_s: f64,
        from: f64,
    },
    /// The trajectory did not come back to the section within the window.
    #[error(
        "no cycle: the trajectory did not return to its Poincare section within {window_s:.3e} s"
    )]
    NoReturn { window_s: f64 },
    #[error("no bounded cycle: {0}")]
    Shoot(#[from] ShootError),
    #[error("Floquet multipliers: {0}")]
    Floquet(String),
}

/// Statistics over one period of an orbit.
#[derive(Clone, Debug, PartialEq)]
pub struct PeriodStats {
    /// Per contact, by name (in model order).
    pub contacts: Vec<(String, ContactStats)>,
    /// Contact-state fractions per pad.
    pub states: BTreeMap<String, StateFractions>,
    /// Per contact: fraction of the period with |slip speed| <= STICK_TOLERANCE V.
    pub stick: Vec<(String, f64)>,
    /// Fraction of the period in which any contact sticks.
    pub stick_fraction: f64,
    /// Peak to peak of each free coordinate (names like `pad.x`) and velocity.
    pub coordinate_pp: Vec<(String, f64)>,
    pub samples: u64,
    /// Per contact, the impacts whose re-contact falls in the period (`analysis::impacts`;
    /// counted over the second of two periods, so a separation begun before the section
    /// is timed from its true start).
    pub impacts: Vec<(String, crate::analysis::impacts::ImpactStats)>,
}

/// Feeds an impact tracker over two periods and restarts its counts at the second.
struct PeriodImpacts {
    impacts: crate::analysis::impacts::Impacts,
    from: f64,
    to: f64,
    restarted: bool,
}

impl Observer for PeriodImpacts {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        if t >= self.to {
            return Ok(());
        }
        if t >= self.from && !self.restarted {
            self.impacts.restart_counts(t);
            self.restarted = true;
        }
        self.impacts.sample(t, state, forces);
        Ok(())
    }
}

/// Collects [`PeriodStats`] from the samples of a run over one period (t < `t_stop`).
pub struct PeriodObserver<'a> {
    flow: &'a ModelFlow,
    stats: Statistics,
    t_stop: f64,
    min: Vec<f64>,
    max: Vec<f64>,
    stick: Vec<u64>,
    any_stick: u64,
    n: u64,
}

impl<'a> PeriodObserver<'a> {
    /// Statistics of `flow`'s samples with t < `t_stop`.
    pub fn new(flow: &'a ModelFlow, t_stop: f64) -> Self {
        let d = 2 * flow.coords.len();
        PeriodObserver {
            flow,
            stats: Statistics::new(&flow.model, 0.0),
            t_stop,
            min: vec![f64::INFINITY; d],
            max: vec![f64::NEG_INFINITY; d],
            stick: vec![0; flow.model.contacts.len()],
            any_stick: 0,
            n: 0,
        }
    }

    /// The statistics so far.
    pub fn finish(&self) -> PeriodStats {
        let m = &self.flow.model;
        let n = self.n.max(1) as f64;
        let mut names = Vec::new();
        for suffix in ["", "v"] {
            for &(b, k) in &self.flow.coords {
                let c = ["x", "y", "theta"][k];
                names.push(format!("{}.{suffix}{c}", m.bodies[b].name));
            }
        }
        PeriodStats {
            contacts: self.stats.contacts(),
            states: self.stats.states(),
            stick: m
                .contacts
                .iter()
                .zip(&self.stick)
                .map(|(c, &k)| (c.name.clone(), k as f64 / n))
                .collect(),
            stick_fraction: self.any_stick as f64 / n,
            coordinate_pp: names
                .into_iter()
                .zip(self.min.iter().zip(&self.max))
                .map(|(name, (lo, hi))| (name.replace(".vtheta", ".omega"), hi - lo))
                .collect(),
            samples: self.n,
            impacts: Vec::new(),
        }
    }
}

impl Observer for PeriodObserver<'_> {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        if t >= self.t_stop {
            return Ok(());
        }
        self.n += 1;
        self.stats.sample(t, state, forces)?;
        let y = self.flow.reduce(state);
        for (i, v) in y.iter().enumerate() {
            self.min[i] = self.min[i].min(*v);
            self.max[i] = self.max[i].max(*v);
        }
        let tol = STICK_TOLERANCE * self.flow.model.disc_speed.abs();
        let mut any = false;
        for j in 0..self.stick.len() {
            if self.flow.slip(j, state).abs() <= tol {
                self.stick[j] += 1;
                any = true;
            }
        }
        self.any_stick += any as u64;
        Ok(())
    }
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
}

/// Statistics of one period of `orbit`, sampled [`STAT_SAMPLES`] times.
pub fn period_stats(flow: &ModelFlow, orbit: &Orbit) -> Result<PeriodStats, RunError> {
    let dt = orbit.period / STAT_SAMPLES as f64;
    let mut obs = PeriodObserver::new(flow, orbit.period - 0.5 * dt);
    flow.observe(&orbit.y0, orbit.period, dt, &mut obs)?;
    let mut stats = obs.finish();
    let mut imp = PeriodImpacts {
        impacts: crate::analysis::impacts::Impacts::new(&flow.model),
        from: orbit.period - 0.5 * dt,
        to: 2.0 * orbit.period - 0.5 * dt,
        restarted: false,
    };
    flow.observe(&orbit.y0, 2.0 * orbit.period, dt, &mut imp)?;
    let names = flow.model.contacts.iter().map(|c| c.name.clone());
    stats.impacts = names.zip(imp.impacts.stats()).collect();
    Ok(stats)
}

/// Keeps every sample of a run (for the section's return time).
struct Samples<'a>(&'a ModelFlow, Vec<(f64, Vec<f64>)>);

impl Observer for Samples<'_> {
    fn sample(&mut self, t: f64, state: &[f64], _: &[f64]) -> std::io::Result<()> {
        self.1.push((t, self.0.reduce(state)));
        Ok(())
    }
}

/// The frequency (Hz) of the least stable oscillating mode of the linearisation, as the
/// scale of the period search; `None` when the analysis fails.
pub fn linear_frequency(model: &Model) -> Option<f64> {
    let a = super::stability::analyse(model, model.friction).ok()?;
    a.modes
        .iter()
        .filter(|m| m.frequency_hz > 0.0)
        .max_by(|x, y| x.growth_rate.total_cmp(&y.growth_rate))
        .map(|m| m.frequency_hz)
}

/// Run `model` (from its initial state, `settings` as the scene gives them) to `from`, then
/// find the periodic orbit through the state reached there by shooting.
pub fn find_cycle(model: &Model, settings: &Settings, from: f64) -> Result<Cycle, CycleError> {
    let sim = crate::Simulation::new(model);
    let y_init = sim.initial_state()?;
    let f_lin = linear_frequency(model).unwrap_or(1000.0);
    let flow = ModelFlow::new(
        model.clone(),
        model_flow::shooting_settings(model, settings),
        &y_init,
        2.0 * std::f64::consts::PI * f_lin,
    );
    // The transient at the scene's own settings.
    let y_from = if from > 0.0 {
        let mut s = settings.clone();
        s.t_end = from;
        s.solver.output_dt = from;
        let mut last = Samples(&flow, Vec::new());
        crate::Simulation::new(model).settings(s).run_from(
            crate::Backend::Ode,
            &y_init,
            &mut last,
        )?;
        last.1
            .pop()
            .map(|x| x.1)
            .unwrap_or_else(|| flow.reduce(&y_init))
    } else {
        flow.reduce(&y_init)
    };
    cycle_from(flow, &y_from, f_lin, from)
}

/// The cycle through the section at the reduced state `y_ref` of `flow`, the period searched
/// over four periods of `f_guess` (Hz); `from` is only named in messages.
pub fn cycle_from(
    mut flow: ModelFlow,
    y_ref: &[f64],
    f_guess: f64,
    from: f64,
) -> Result<Cycle, CycleError> {
    let window = 4.0 / f_guess;
    let mut samples = Samples(&flow, Vec::new());
    flow.observe(y_ref, window, 1.0 / (f_guess * 400.0), &mut samples)?;
    let samples = samples.1;
    let s = flow.scale();
    let amplitude = (0..flow.dim())
        .map(|i| {
            let (lo, hi) = samples
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |a, x| {
                    (a.0.min(x.1[i]), a.1.max(x.1[i]))
                });
            (hi - lo) / s[i]
        })
        .fold(0.0, f64::max);
    if amplitude < MIN_AMPLITUDE {
        return Err(CycleError::Decayed {
            amplitude,
            window_s: window,
            from,
        });
    }
    let f_ref = flow
        .field(y_ref)
        .map_err(|e| CycleError::Shoot(ShootError::Flow(e)))?;
    let fz: Vec<f64> = f_ref.iter().zip(&s).map(|(f, s)| f / (s * s)).collect();
    let t0 = return_time(&samples, y_ref, &fz).ok_or(CycleError::NoReturn { window_s: window })?;
    // Newton from a state still far from the cycle can stall short of the tolerance (or
    // slide onto the unstable equilibrium, also a fixed point of the flow): then
    // the trajectory is followed RETRY_PERIODS more periods (nearer an attracting cycle)
    // and the shooting restarted there, at most RETRIES times.
    let mut y_ref = y_ref.to_vec();
    let mut extra = 0.0;
    let mut attempt = 0;
    let orbit = loop {
        match shoot(&mut flow, &y_ref, t0, &ShootOptions::default()) {
            Ok(o) => break o,
            Err(ShootError::NoConvergence { .. } | ShootError::Point { .. })
                if attempt < RETRIES =>
            {
                let dt = RETRY_PERIODS * t0;
                y_ref = flow
                    .flow(&y_ref, dt)
                    .map_err(|e| CycleError::Shoot(ShootError::Flow(e)))?;
                extra += dt;
                attempt += 1;
            }
            Err(e) => return Err(e.into()),
        }
    };
    let fl = floquet(&orbit.monodromy).map_err(CycleError::Floquet)?;
    let stats = period_stats(&flow, &orbit)?;
    Ok(Cycle {
        from: from + extra,
        start: flow.full(&orbit.y0),
        orbit,
        floquet: fl,
        stats,
    })
}
