//! Eigenvalue-transient correlation (issues 9, 21, 23): the modes fitted from a run's
//! contact-force history, each matched to an eigenvalue of the analysis, and the dominant
//! eigenvalue compared with the fitted mode matched to it (the same mode on both sides).
//!
//! Fit: the matrix pencil (Hua & Sarkar) of the force decimated to about
//! [`SAMPLES_PER_PERIOD`] samples per period of the fastest mode, of order 2n + 1 (n modes
//! and the static offset) plus [`EXTRA_POLES`] (room for the harmonics a growing, slightly
//! nonlinear run carries: on case 4 the order 2n + 1 fits 8.34 1/s, -4.0 %, and the order
//! 2n + 9 8.693 1/s, -0.02 %); the poles z give s = ln(z) / h. Poles and eigenvalues are paired
//! greedily by distance in the s-plane (closest pair first), so two modes that share a
//! frequency (a coupled pair, +-8.7 1/s on case 4) are told apart by their growth rates.
//!
//! Window ([`plan`]): a coupled pair at one frequency separates only once the dominant mode
//! leads every other mode within [`PARTNER_BAND`] of its frequency by [`DOMINANCE`] in
//! amplitude (equal start amplitudes assumed): t_dom = ln(DOMINANCE) / (growth_d -
//! growth_partner). The fit runs from t_dom over as long again (at least [`MIN_PERIODS`]
//! periods), and the run ends there unless the user gave its length. The window ends where
//! any contact's force first falls to [`IN_CONTACT_THRESHOLD`] (contact lost: the linear
//! model ends); if that comes before t_dom, the window is the second half of the time in
//! contact and the lead reached is reported.

use super::stability::{self, Analysis, StabilityError};
use super::IN_CONTACT_THRESHOLD;
use crate::run::{Observer, RunError, Samples, Stopped};
use crate::settings::Settings;
use crate::simulation::Simulation;
use crate::Backend;
use crate::Model;
use nalgebra::{Complex, DMatrix};
use serde::Serialize;
use std::f64::consts::PI;

/// Samples per period of the fastest mode after decimation (the pencil is ill-conditioned
/// when oversampled).
pub const SAMPLES_PER_PERIOD: f64 = 12.0;
/// The amplitude factor by which the dominant mode must lead its partners at the window's
/// start.
pub const DOMINANCE: f64 = 10.0;
/// Modes within this fraction of the dominant mode's frequency are its partners (further
/// apart, the pencil separates them by frequency within a few periods).
pub const PARTNER_BAND: f64 = 0.05;
/// The shortest fitted window, in periods of the dominant mode.
pub const MIN_PERIODS: f64 = 40.0;
/// The longest run [`plan`] asks for, s (a slowly separating pair is cut here and says so).
pub const MAX_AUTO_T_END: f64 = 5.0;
/// Poles fitted beyond the 2n + 1 of the modes and the offset (four oscillatory pairs).
pub const EXTRA_POLES: usize = 8;
/// The pencil parameter's cap (the Hankel matrix has at most this many + 1 columns).
const MAX_PENCIL: usize = 120;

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

/// One fitted oscillatory pole and the eigenvalue it was paired with.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Matched {
    pub growth_rate: f64,
    pub frequency_hz: f64,
    /// The paired mode's index in the analysis (0-based, the stability table's order), or
    /// absent (a pole with no eigenvalue left, e.g. a harmonic of a nonlinear run).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mode: Option<usize>,
}

/// How the window was chosen ([`plan`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WindowPlan {
    /// Time at which the dominant mode leads its partners by [`DOMINANCE`], s (0 without a
    /// partner).
    pub dominance_s: f64,
    /// The run's length [`plan`] asks for, s.
    pub t_end: f64,
    /// The amplitude lead of the dominant mode over its partners at the fitted window's
    /// start (`DOMINANCE` or more unless contact was lost or the run ended first; absent
    /// without a partner).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lead_at_start: Option<f64>,
    /// Time of the first sample out of contact, s (absent: in contact throughout).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_lost_s: Option<f64>,
    /// Why the window is what it is, in one sentence.
    pub reason: String,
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
    /// The fitted mode paired with the dominant eigenvalue.
    pub transient: Fit,
    pub rel_diff: RelDiff,
    pub window: WindowPlan,
    /// Every fitted oscillatory pole with its paired eigenvalue.
    pub fitted: Vec<Matched>,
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
    /// Too few samples in the window for a fit (run longer).
    #[error(
        "{count} decimated samples in the window {from} s to {to} s: too few for a fit, run longer"
    )]
    TooFewSamples { count: usize, from: f64, to: f64 },
    /// Contact is lost at the first sample: there is no window in which the linear model holds.
    #[error("contact lost at t = {0} s: no window in contact to fit")]
    ContactLostAtStart(f64),
    /// The fit found no oscillatory pole.
    #[error("the force history has no oscillatory component to fit")]
    Degenerate,
    /// No fitted pole pairs with the dominant eigenvalue.
    #[error("no fitted mode is comparable with the dominant eigenvalue ({growth} 1/s at {hz} Hz): the nearest fitted pole is paired with another mode or is more than {band} of its frequency away", band = PARTNER_BAND)]
    NotComparable { growth: f64, hz: f64 },
    /// The eigenvalue analysis has no mode (a model whose every coordinate is locked).
    #[error("the eigenvalue analysis has no mode to correlate")]
    NoModes,
}

/// The poles s (1/s, Im >= 0 and real poles) of the matrix pencil of order `order` of the
/// samples `y` taken every `h` seconds.
pub fn pencil(y: &[f64], h: f64, order: usize) -> Result<Vec<Complex<f64>>, CorrelateError> {
    let n = y.len();
    let l = (n / 3).min(MAX_PENCIL).max(order);
    if order == 0 || n < l + 1 + 2 * order {
        return Err(CorrelateError::Degenerate);
    }
    let scale = y
        .iter()
        .fold(0.0_f64, |m, v| m.max(v.abs()))
        .max(f64::MIN_POSITIVE);
    let hankel = DMatrix::from_fn(n - l, l + 1, |r, c| y[r + c] / scale);
    let svd = hankel.svd(false, true);
    let vt = svd.v_t.ok_or(CorrelateError::Degenerate)?;
    // nalgebra's SVD does not sort: take the right singular vectors of the `order` largest.
    let mut idx: Vec<usize> = (0..svd.singular_values.len()).collect();
    idx.sort_by(|&a, &b| svd.singular_values[b].total_cmp(&svd.singular_values[a]));
    let m = order.min(idx.len());
    // W: (l + 1) x m, its columns the leading right singular vectors.
    let w = DMatrix::from_fn(l + 1, m, |r, c| vt[(idx[c], r)]);
    let w1 = w.rows(0, l).into_owned();
    let w2 = w.rows(1, l).into_owned();
    let a = w1
        .pseudo_inverse(1e-14)
        .map_err(|_| CorrelateError::Degenerate)?
        * w2;
    let z = stability::eigenvalues_general(&a)?;
    Ok(z.iter()
        .filter(|z| z.im >= 0.0 && z.norm() > 0.0)
        .map(|z| Complex::new(z.norm().ln() / h, z.arg() / h))
        .collect())
}

/// Fit the exponentials of the samples of `x` with `from <= t <= to` (uniform step `t[1] -
/// t[0]`), decimated to `stride`, by the matrix pencil of order `2 * modes + 1`; returns the
/// oscillatory pole of largest real part.
pub fn fit(
    t: &[f64],
    x: &[f64],
    from: f64,
    to: f64,
    modes: usize,
    stride: usize,
) -> Result<Fit, CorrelateError> {
    let poles = window_poles(t, x, from, to, 2 * modes + 1, stride)?;
    let s = poles
        .iter()
        .filter(|s| s.im > 0.0)
        .fold(None::<Complex<f64>>, |b, &s| match b {
            Some(b) if b.re >= s.re => Some(b),
            _ => Some(s),
        })
        .ok_or(CorrelateError::Degenerate)?;
    Ok(Fit {
        growth_rate: s.re,
        frequency_hz: s.im / (2.0 * PI),
        window_s: [from, to],
    })
}

/// The pencil's poles (of order `order`) of the window `from..=to` of `x`, decimated by
/// `stride`.
fn window_poles(
    t: &[f64],
    x: &[f64],
    from: f64,
    to: f64,
    order: usize,
    stride: usize,
) -> Result<Vec<Complex<f64>>, CorrelateError> {
    let lo = t.partition_point(|&s| s < from);
    let hi = t.partition_point(|&s| s <= to);
    let stride = stride.max(1);
    let xs: Vec<f64> = x[lo..hi].iter().step_by(stride).copied().collect();
    if order < 2 || t.len() < 2 || xs.len() < 8 * order {
        return Err(CorrelateError::TooFewSamples {
            count: xs.len(),
            from,
            to,
        });
    }
    pencil(&xs, (t[1] - t[0]) * stride as f64, order)
}

/// Pair the oscillatory `poles` with the modes of `an` one to one, closest pair (in the
/// s-plane) first; a pole is paired only within [`PARTNER_BAND`] of the mode's frequency.
pub fn pair(poles: &[Complex<f64>], an: &Analysis) -> Vec<Matched> {
    let osc: Vec<Complex<f64>> = poles.iter().copied().filter(|s| s.im > 0.0).collect();
    let eig: Vec<Complex<f64>> = an
        .modes
        .iter()
        .map(|m| Complex::new(m.growth_rate, 2.0 * PI * m.frequency_hz))
        .collect();
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (i, s) in osc.iter().enumerate() {
        for (j, e) in eig.iter().enumerate() {
            if e.im > 0.0 && (s.im - e.im).abs() <= PARTNER_BAND * e.im {
                pairs.push(((s - e).norm(), i, j));
            }
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let mut of_pole = vec![None; osc.len()];
    let mut taken = vec![false; eig.len()];
    for (_, i, j) in pairs {
        if of_pole[i].is_none() && !taken[j] {
            of_pole[i] = Some(j);
            taken[j] = true;
        }
    }
    osc.iter()
        .zip(of_pole)
        .map(|(s, mode)| Matched {
            growth_rate: s.re,
            frequency_hz: s.im / (2.0 * PI),
            mode,
        })
        .collect()
}

/// The dominant mode of `an` with its index: the largest growth rate (the fastest-growing
/// mode when unstable, the slowest-decaying one when stable); among equal rates the lowest
/// frequency. Fails with [`CorrelateError::NoModes`] on an analysis without modes.
fn dominant_index(an: &Analysis) -> Result<usize, CorrelateError> {
    (0..an.modes.len())
        .fold(None::<usize>, |best, i| match best {
            Some(b) if an.modes[b].growth_rate >= an.modes[i].growth_rate => Some(b),
            _ => Some(i),
        })
        .ok_or(CorrelateError::NoModes)
}

/// The dominant mode of `an`: the largest growth rate, the lowest frequency among equals.
pub fn dominant(an: &Analysis) -> Result<Cea, CorrelateError> {
    let m = &an.modes[dominant_index(an)?];
    Ok(Cea {
        growth_rate: m.growth_rate,
        frequency_hz: m.frequency_hz,
    })
}

/// The time at which the dominant mode leads its partners (other modes within
/// [`PARTNER_BAND`] of its frequency) by `factor`, and the growth-rate gap to the nearest
/// partner (infinite without a partner: the lead is immediate).
fn dominance(an: &Analysis, d: usize, factor: f64) -> (f64, f64) {
    let md = &an.modes[d];
    let gap = an
        .modes
        .iter()
        .enumerate()
        .filter(|(i, m)| {
            *i != d
                && (m.frequency_hz - md.frequency_hz).abs()
                    <= PARTNER_BAND * md.frequency_hz.max(f64::MIN_POSITIVE)
        })
        .map(|(_, m)| md.growth_rate - m.growth_rate)
        .fold(f64::INFINITY, f64::min);
    let t = if gap.is_infinite() {
        0.0
    } else if gap > 0.0 {
        factor.ln() / gap
    } else {
        f64::INFINITY
    };
    (t, gap)
}

/// The run's length the window needs: the dominance time plus as long again (at least
/// [`MIN_PERIODS`] periods of the dominant mode), capped at [`MAX_AUTO_T_END`].
pub fn plan(an: &Analysis) -> Result<f64, CorrelateError> {
    let d = dominant_index(an)?;
    let (t_dom, _) = dominance(an, d, DOMINANCE);
    let periods = MIN_PERIODS / an.modes[d].frequency_hz.max(1.0 / MAX_AUTO_T_END);
    Ok((t_dom + t_dom.max(periods)).min(MAX_AUTO_T_END))
}

/// Every `stride`-th sample's contact forces, and the first time any contact is lost.
struct Forces {
    stride: usize,
    seen: usize,
    t: Vec<f64>,
    f: Vec<Vec<f64>>,
    lost: Option<f64>,
}

impl Observer for Forces {
    fn sample(&mut self, t: f64, _: &[f64], forces: &[f64]) -> std::io::Result<()> {
        if self.lost.is_none() && forces.iter().any(|&n| n <= IN_CONTACT_THRESHOLD) {
            self.lost = Some(t);
        }
        if self.seen.is_multiple_of(self.stride) && self.lost.is_none() {
            self.t.push(t);
            for (k, &n) in forces.iter().enumerate() {
                self.f[k].push(n);
            }
        }
        self.seen += 1;
        Ok(())
    }

    fn samples(&mut self, s: &Samples<'_>) -> Result<(), Stopped> {
        for i in 0..s.len() {
            let _ = self.sample(s.t[i], s.state(i), s.forces(i));
        }
        Ok(())
    }
}

/// Run `model` on the ODE backend for `settings.t_end` and correlate its force history with
/// the eigenvalue analysis at the model's friction; the window within the run as [`plan`]
/// describes.
pub fn correlate(
    name: &str,
    model: &Model,
    settings: Settings,
) -> Result<Correlation, CorrelateError> {
    correlate_with(name, model, settings, false)
}

/// [`correlate`] with the run's length chosen by [`plan`] (`squeal correlate` without
/// `--t-end`).
pub fn correlate_auto(
    name: &str,
    model: &Model,
    settings: Settings,
) -> Result<Correlation, CorrelateError> {
    correlate_with(name, model, settings, true)
}

fn correlate_with(
    name: &str,
    model: &Model,
    mut settings: Settings,
    auto: bool,
) -> Result<Correlation, CorrelateError> {
    if model.contacts.is_empty() {
        return Err(CorrelateError::NoContacts);
    }
    let an = stability::analyse(model)?;
    let d = dominant_index(&an)?;
    let cea = dominant(&an)?;
    let wanted = plan(&an)?;
    if auto {
        settings.t_end = wanted;
    }
    let f_max = an.modes.iter().map(|m| m.frequency_hz).fold(0.0, f64::max);
    let dt = settings.solver.output_dt;
    let stride = ((1.0 / (SAMPLES_PER_PERIOD * f_max.max(1e-300) * dt)).floor() as usize).max(1);
    let mut obs = Forces {
        stride,
        seen: 0,
        t: Vec::new(),
        f: vec![Vec::new(); model.contacts.len()],
        lost: None,
    };
    let t_end = settings.t_end;
    let run = Simulation::new(model)
        .settings(settings)
        .run(Backend::Ode, &mut obs);
    // A run that fails after contact was lost (a stick, say) still has its window.
    match (run, obs.lost) {
        (Ok(_), _) => {}
        (Err(_), Some(_)) => {}
        (Err(e), None) => return Err(e.into()),
    }
    if obs.t.is_empty() {
        return Err(CorrelateError::ContactLostAtStart(obs.lost.unwrap_or(0.0)));
    }
    let end = obs.lost.unwrap_or(t_end).min(t_end);
    let (t_dom, gap) = dominance(&an, d, DOMINANCE);
    let (from, reason) = if t_dom <= 0.5 * end {
        let why = if t_dom == 0.0 {
            "no other mode within 5 % of the dominant mode's frequency: the window is the second half of the run in contact".to_string()
        } else {
            format!(
                "from the time the dominant mode leads its partner by a factor {} (growth-rate gap {} 1/s)",
                DOMINANCE,
                crate::text::num(gap, 4)
            )
        };
        (if t_dom == 0.0 { 0.5 * end } else { t_dom }, why)
    } else if let Some(l) = obs.lost.filter(|&l| l < t_end) {
        (
            0.5 * end,
            format!(
                "contact lost at t = {} s, before the dominant mode leads its partner by a factor {}: the second half of the time in contact",
                crate::text::num(l, 6),
                DOMINANCE
            ),
        )
    } else {
        (
            0.5 * end,
            format!(
                "the run ends before the dominant mode leads its partner by a factor {} (at {} s): the second half of the run",
                DOMINANCE,
                crate::text::num(t_dom, 4)
            ),
        )
    };
    let reason = match obs.lost.filter(|&l| l < t_end && l > from) {
        Some(l) if t_dom <= 0.5 * end => format!(
            "{reason}, to where contact is lost at t = {} s",
            crate::text::num(l, 6)
        ),
        _ => reason,
    };
    let lead_at_start = gap.is_finite().then(|| (gap * from).exp());
    let lo = obs.t.partition_point(|&s| s < from);
    let swing = |f: &Vec<f64>| {
        let w = &f[lo..];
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
    // Samples are stored already decimated: the window's stride is 1.
    let order = 2 * an.modes.len() + 1 + EXTRA_POLES;
    let poles = window_poles(&obs.t, &obs.f[k], from, end, order, 1)?;
    if !poles.iter().any(|s| s.im > 0.0) {
        return Err(CorrelateError::Degenerate);
    }
    let fitted = pair(&poles, &an);
    let same = fitted
        .iter()
        .find(|m| m.mode == Some(d))
        .ok_or(CorrelateError::NotComparable {
            growth: cea.growth_rate,
            hz: cea.frequency_hz,
        })?;
    let transient = Fit {
        growth_rate: same.growth_rate,
        frequency_hz: same.frequency_hz,
        window_s: [from, end],
    };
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
        window: WindowPlan {
            dominance_s: t_dom,
            t_end: wanted,
            lead_at_start,
            contact_lost_s: obs.lost,
            reason,
        },
        fitted,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_analysis_without_modes_is_an_error_not_a_panic() {
        let model = crate::model::Model::pad3(
            "pad",
            &crate::model::PaperParams {
                width: 0.1,
                height: 0.06,
                mass: 1.0,
                inertia: None,
                a1_deg: 135.0,
                a2_deg: 135.0,
                support_k: [1e7; 2],
                support_free_length: [0.05; 2],
                support_c: [0.0; 2],
                contact_k: [1e7; 2],
                contact_free_length: [0.005; 2],
                contact_c: [0.0; 2],
                pretension: 1000.0,
                switch: crate::laws::Switch::Smooth { sigma: 1e6 },
                friction: crate::laws::Friction::Coulomb { mu: 0.1 },
                slip: crate::model::Slip::Centre,
                disc_speed: 1.0,
                initial: crate::model::Initial {
                    start: crate::model::Start::FrictionlessEquilibrium,
                    perturbation: [0.0; 6],
                },
            },
        );
        let mut an = stability::analyse(&model).unwrap();
        let top = dominant(&an).unwrap();
        assert_eq!(top.growth_rate, an.max_growth_rate);
        an.modes.clear();
        assert!(matches!(dominant(&an), Err(CorrelateError::NoModes)));
    }
}
