//! Eigenvalue-transient correlation (issue 9): the growth rate and frequency of the dominant
//! mode fitted from a run's contact-force history, against the complex eigenvalue analysis.
//!
//! Method: Prony's linear prediction (least squares, SVD) of order 2n (n modes) on the first
//! difference of the force, decimated to about 12 samples per period of the fastest mode; the
//! roots z of the prediction polynomial give s = ln(z) / h, and the oscillatory root of
//! largest real part is the dominant mode. (Peak-based fits fail on case 4, whose force
//! carries a neutral mode as well as the growing one.) Window: the second half of the run, cut at the first sample where any
//! contact's force falls to [`IN_CONTACT_THRESHOLD`] (contact lost: the linear model ends).

use super::stability::{self, Analysis, StabilityError};
use super::IN_CONTACT_THRESHOLD;
use crate::run::{Observer, RunError};
use crate::settings::Settings;
use crate::simulation::Simulation;
use crate::Backend;
use crate::Model;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// Samples per period of the fastest mode after decimation (Prony's fit is ill-conditioned
/// when oversampled).
pub const SAMPLES_PER_PERIOD: f64 = 12.0;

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
    /// Too few samples in the window for a fit (run longer).
    #[error(
        "{count} decimated samples in the window {from} s to {to} s: too few for a fit, run longer"
    )]
    TooFewSamples { count: usize, from: f64, to: f64 },
    /// The linear prediction found no oscillatory root.
    #[error("the force history has no oscillatory component to fit")]
    Degenerate,
    /// The eigenvalue analysis has no mode (a model whose every coordinate is locked).
    #[error("the eigenvalue analysis has no mode to correlate")]
    NoModes,
}

/// Fit the exponentials of the samples of `x` with `from <= t <= to` (uniform step `t[1] -
/// t[0]`), decimated to `stride`, by Prony's linear prediction of order `2 * modes` on the
/// first difference (which removes the static offset); returns the oscillatory root
/// (Im > 0) of largest real part.
pub fn fit(
    t: &[f64],
    x: &[f64],
    from: f64,
    to: f64,
    modes: usize,
    stride: usize,
) -> Result<Fit, CorrelateError> {
    let lo = t.partition_point(|&s| s < from);
    let hi = t.partition_point(|&s| s <= to);
    let stride = stride.max(1);
    let xs: Vec<f64> = x[lo..hi].iter().step_by(stride).copied().collect();
    let d: Vec<f64> = xs.windows(2).map(|w| w[1] - w[0]).collect();
    let p = 2 * modes;
    let rows = d.len().saturating_sub(p);
    if modes == 0 || rows < 4 * p || t.len() < 2 {
        return Err(CorrelateError::TooFewSamples {
            count: d.len(),
            from,
            to,
        });
    }
    let h = (t[1] - t[0]) * stride as f64;
    // d[n] = sum_k a_k d[n - k], scaled to unit size for the SVD.
    let scale = d
        .iter()
        .fold(0.0_f64, |m, v| m.max(v.abs()))
        .max(f64::MIN_POSITIVE);
    let a = DMatrix::from_fn(rows, p, |r, k| d[r + p - 1 - k] / scale);
    let b = DVector::from_fn(rows, |r, _| d[r + p] / scale);
    let coef = a
        .svd(true, true)
        .solve(&b, 1e-14)
        .map_err(|_| CorrelateError::Degenerate)?;
    let companion = DMatrix::from_fn(p, p, |r, c| {
        if r == 0 {
            coef[c]
        } else if c + 1 == r {
            1.0
        } else {
            0.0
        }
    });
    let roots = stability::eigenvalues_general(&companion)?;
    let s = roots
        .iter()
        .filter(|z| z.im > 0.0)
        .map(|z| (z.norm().ln() / h, z.arg() / h))
        .fold(None::<(f64, f64)>, |best, r| match best {
            Some(b) if b.0 >= r.0 => Some(b),
            _ => Some(r),
        })
        .ok_or(CorrelateError::Degenerate)?;
    Ok(Fit {
        growth_rate: s.0,
        frequency_hz: s.1 / (2.0 * std::f64::consts::PI),
        window_s: [from, to],
    })
}

/// The dominant mode of `an`: the largest growth rate (the fastest-growing mode when unstable,
/// the slowest-decaying one when stable); among equal rates the lowest frequency. Fails
/// with [`CorrelateError::NoModes`] on an analysis without modes.
pub fn dominant(an: &Analysis) -> Result<Cea, CorrelateError> {
    let m = an
        .modes
        .iter()
        .fold(None::<&stability::Mode>, |best, m| match best {
            Some(b) if b.growth_rate >= m.growth_rate => Some(b),
            _ => Some(m),
        })
        .ok_or(CorrelateError::NoModes)?;
    Ok(Cea {
        growth_rate: m.growth_rate,
        frequency_hz: m.frequency_hz,
    })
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
    let cea = dominant(&an)?;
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
    let f_max = an.modes.iter().map(|m| m.frequency_hz).fold(0.0, f64::max);
    let dt = obs.t.get(1).map_or(1.0, |t1| t1 - obs.t[0]);
    let stride = (1.0 / (SAMPLES_PER_PERIOD * f_max.max(1e-300) * dt)).floor() as usize;
    let transient = fit(&obs.t, &obs.f[k], from, to, an.modes.len(), stride)?;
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
        let mut an = stability::analyse(&model, model.friction).unwrap();
        let top = dominant(&an).unwrap();
        assert_eq!(top.growth_rate, an.max_growth_rate);
        an.modes.clear();
        assert!(matches!(dominant(&an), Err(CorrelateError::NoModes)));
    }
}
