//! Statistics over one period of a cycle: contact forces, contact states, impacts and, for
//! stick-slip friction, the stick fractions from the hybrid flow's event times.

use super::{hybrid, CycleError, ModelFlow, Orbit, STAT_SAMPLES, STICK_TOLERANCE};
use crate::analysis::{ContactStats, StateFractions, Statistics};
use crate::run::{Observer, RunError};
use std::collections::BTreeMap;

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
    /// The stick fractions come from event times (stick-slip friction), not samples.
    pub stick_exact: bool,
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
            stick_exact: false,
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

/// Statistics of the orbit's period; for stick-slip friction the stick fractions from the
/// hybrid flow's event times (exact to the event location, not to the sampling).
pub(super) fn cycle_stats(flow: &ModelFlow, orbit: &Orbit) -> Result<PeriodStats, CycleError> {
    let mut stats = period_stats(flow, orbit)?;
    if flow.model.friction.stick_slip().is_some() {
        let h = hybrid::Hybrid::new(flow, flow.deadline());
        let mut full = flow.full(&orbit.y0);
        let mode = h.initial_mode(&mut full);
        let tr = h
            .propagate(&full, &mode, orbit.period, true)
            .map_err(|e| CycleError::Budget {
                why: format!("the hybrid run over the period failed: {e}"),
                tried: "the stick fractions".into(),
            })?;
        stats.stick_fraction = tr.any_stuck_s / orbit.period;
        for (j, c) in flow.model.contacts.iter().enumerate() {
            if c.law == crate::model::Law::Paper {
                stats.stick[j].1 = tr.stuck_s[c.body] / orbit.period;
            }
        }
        stats.stick_exact = true;
    }
    Ok(stats)
}
