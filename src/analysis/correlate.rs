//! Eigenvalue-transient correlation (issue 9): the growth rate and frequency of the dominant
//! mode fitted from a run's contact-force history, against the complex eigenvalue analysis.
//!
//! Method: the local extrema of the force (parabolic interpolation between samples) over a
//! window; the half-cycle swings `|e[i+1] - e[i]|` of `c + A e^{st} cos(wt + p)` are exactly
//! proportional to `e^{s t_mid}`, so a least-squares line through `ln swing` against the swing's
//! mid time gives s, and a line through the extremum times against their index gives the
//! half period. Window: the second half of the run, cut at the first sample where any
//! contact's force falls to [`IN_CONTACT_THRESHOLD`] (contact lost: the linear model ends).

use super::stability::{self, Analysis, StabilityError};
use super::IN_CONTACT_THRESHOLD;
use crate::run::{Observer, RunError};
use crate::settings::Settings;
use crate::simulation::Simulation;
use crate::Backend;
use crate::Model;
use serde::Serialize;

/// Fewest extrema a fit accepts (three full cycles).
pub const MIN_EXTREMA: usize = 6;

/// A growth rate and frequency, with the window they were fitted over.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Fit {
    /// 1/s: positive grows.
    pub growth_rate: f64,
    pub frequency_hz: f64,
    /// The fitted time window, s.
    pub window_s: [f64; 2],
}

/// The eigenvalue figures of the dominant mode.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Cea {
    pub growth_rate: f64,
    pub frequency_hz: f64,
}

/// Relative differences (transient - cea) / |cea|.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RelDiff {
    pub growth_rate: f64,
    pub frequency_hz: f64,
}

/// correlate.json.
#[derive(Clone, Debug, Serialize)]
pub struct Correlation {
    pub scene: String,
    /// Whether the equilibrium is unstable (dominant unstable mode) or not (slowest decay).
    pub unstable: bool,
    /// The contact whose force was fitted (largest swing in the window).
    pub contact: String,
    pub cea: Cea,
    pub transient: Fit,
    pub rel_diff: RelDiff,
}

impl Correlation {
    /// Pretty JSON with a trailing newline.
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).expect("correlation serialises");
        s.push('\n');
        s
    }
}

/// Why no correlation could be made.
#[derive(Debug, thiserror::Error)]
pub enum CorrelateError {
    #[error(transparent)]
    Stability(#[from] StabilityError),
    #[error(transparent)]
    Run(#[from] RunError),
    /// The model has no contacts, so there is no force history to fit.
    #[error("the model has no contacts: no force history to fit")]
    NoContacts,
    /// Too few extrema in the window for a fit (run longer).
    #[error("{count} force extrema in the window {from} s to {to} s, at least {MIN_EXTREMA} needed: run longer")]
    TooFewExtrema { count: usize, from: f64, to: f64 },
}

/// The local extrema `(t, x)` of samples `x` at times `t`, vertices of the parabola through
/// each extremal sample and its neighbours; plateaus count once.
pub fn extrema(t: &[f64], x: &[f64]) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for i in 1..x.len().saturating_sub(1) {
        let (a, b, c) = (x[i - 1], x[i], x[i + 1]);
        let is_max = b > a && b >= c;
        let is_min = b < a && b <= c;
        if !(is_max || is_min) {
            continue;
        }
        let den = a - 2.0 * b + c;
        let d = if den != 0.0 { 0.5 * (a - c) / den } else { 0.0 };
        let h = t[i + 1] - t[i];
        out.push((t[i] + d * h, b - 0.25 * (a - c) * d));
    }
    out
}

/// Least-squares slope of `y` against `x`.
fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// Fit growth rate and frequency to the samples of `x` with `from <= t <= to` (see the
/// module comment for the method).
pub fn fit(t: &[f64], x: &[f64], from: f64, to: f64) -> Result<Fit, CorrelateError> {
    let lo = t.partition_point(|&s| s < from);
    let hi = t.partition_point(|&s| s <= to);
    let e = extrema(&t[lo..hi], &x[lo..hi]);
    if e.len() < MIN_EXTREMA {
        return Err(CorrelateError::TooFewExtrema {
            count: e.len(),
            from,
            to,
        });
    }
    let mids: Vec<f64> = e.windows(2).map(|w| 0.5 * (w[0].0 + w[1].0)).collect();
    let swings: Vec<f64> = e.windows(2).map(|w| (w[1].1 - w[0].1).abs().ln()).collect();
    let index: Vec<f64> = (0..e.len()).map(|i| i as f64).collect();
    let times: Vec<f64> = e.iter().map(|p| p.0).collect();
    Ok(Fit {
        growth_rate: slope(&mids, &swings),
        frequency_hz: 0.5 / slope(&index, &times),
        window_s: [from, to],
    })
}

/// The dominant mode of `an`: the largest growth rate (the fastest-growing mode when unstable,
/// the slowest-decaying one when stable); among equal rates the lowest frequency.
pub fn dominant(an: &Analysis) -> Cea {
    let m = an
        .modes
        .iter()
        .fold(None::<&stability::Mode>, |best, m| match best {
            Some(b) if b.growth_rate >= m.growth_rate => Some(b),
            _ => Some(m),
        })
        .expect("a model has modes");
    Cea {
        growth_rate: m.growth_rate,
        frequency_hz: m.frequency_hz,
    }
}

/// Contact forces of every sample.
struct Forces {
    t: Vec<f64>,
    f: Vec<Vec<f64>>,
}

impl Observer for Forces {
    fn sample(&mut self, t: f64, _: &[f64], forces: &[f64]) -> std::io::Result<()> {
        self.t.push(t);
        for (k, &n) in forces.iter().enumerate() {
            self.f[k].push(n);
        }
        Ok(())
    }
}

/// Run `model` with `settings` on the ODE backend and correlate its force history with the
/// eigenvalue analysis at the model's friction.
pub fn correlate(
    name: &str,
    model: &Model,
    settings: Settings,
) -> Result<Correlation, CorrelateError> {
    if model.contacts.is_empty() {
        return Err(CorrelateError::NoContacts);
    }
    let an = stability::analyse(model, model.friction)?;
    let cea = dominant(&an);
    let mut obs = Forces {
        t: Vec::new(),
        f: vec![Vec::new(); model.contacts.len()],
    };
    let t_end = settings.t_end;
    Simulation::new(model)
        .settings(settings)
        .run(Backend::Ode, &mut obs)?;
    let lost = (0..obs.t.len())
        .find(|&i| obs.f.iter().any(|f| f[i] <= IN_CONTACT_THRESHOLD))
        .map_or(t_end, |i| obs.t[i]);
    let (from, to) = (0.5 * lost, lost);
    let lo = obs.t.partition_point(|&s| s < from);
    let hi = obs.t.partition_point(|&s| s <= to);
    let swing = |f: &Vec<f64>| {
        let w = &f[lo..hi];
        w.iter().copied().fold(f64::NEG_INFINITY, f64::max)
            - w.iter().copied().fold(f64::INFINITY, f64::min)
    };
    let k = (0..obs.f.len()).fold(0, |b, k| {
        if swing(&obs.f[k]) > swing(&obs.f[b]) {
            k
        } else {
            b
        }
    });
    let transient = fit(&obs.t, &obs.f[k], from, to)?;
    let rel = |a: f64, b: f64| (a - b) / b.abs();
    Ok(Correlation {
        scene: name.to_string(),
        unstable: an.unstable,
        contact: model.contacts[k].name.clone(),
        rel_diff: RelDiff {
            growth_rate: rel(transient.growth_rate, cea.growth_rate),
            frequency_hz: rel(transient.frequency_hz, cea.frequency_hz),
        },
        cea,
        transient,
    })
}
