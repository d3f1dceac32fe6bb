//! Hopf curves in two parameters: the Hopf point (or undamped coupling onset) in a free key
//! followed as a second key steps over its grid, e.g. the critical mu against the contact
//! damping. At each grid value the free key's stability change nearest the value predicted
//! from the curve so far is bracketed (steps doubling outward from the prediction) and
//! located as a root ([`stability::onset`]), with its first Lyapunov coefficient.
//!
//! The curve is not continuous in general: as a dashpot tends to zero, the damped Hopf point
//! tends to a limit below the undamped coupling onset (the destabilisation paradox of
//! mode-coupling systems), so a grid that starts at zero damping shows a jump where the
//! onset's kind changes from `coupling` to `crossing`; the curve records it.

use super::hopf::{lyapunov_at, Lyapunov};
use crate::analysis::stability::onset::{self, OnsetKind};
use crate::analysis::stability::{self, Analysis};
use crate::model::Model;
use crate::scene::Scene;
use serde::Serialize;
use std::path::PathBuf;

/// Doublings of the search step on each side before the search gives up.
pub const MAX_DOUBLINGS: usize = 40;

/// The scene, the stepped key with its grid and the free key.
#[derive(Clone, Debug)]
pub struct CurveProblem {
    pub src: String,
    pub path: PathBuf,
    pub key: String,
    pub values: Vec<f64>,
    pub free: String,
    /// Where the search starts at the first grid value (the scene's own value of the free
    /// key, or 0 when the scene does not set it).
    pub free_start: f64,
}

impl CurveProblem {
    /// The model at (key = k, free = m), the error as text.
    pub fn model(&self, k: f64, m: f64) -> Result<Model, String> {
        Scene::parse_with(
            &self.src,
            &self.path,
            &[(self.key.clone(), k), (self.free.clone(), m)],
        )
        .map(|s| s.model)
        .map_err(|e| e.to_string())
    }

    fn analysis(&self, k: f64, m: f64) -> Result<Analysis, String> {
        let model = self.model(k, m)?;
        stability::analyse(&model).map_err(|e| e.to_string())
    }
}

/// One point of the curve.
#[derive(Clone, Debug, Serialize)]
pub struct CurvePoint {
    /// The stepped key's value.
    pub param: f64,
    /// The free key's value at the onset.
    pub free: f64,
    /// Bound on |free - the true onset|.
    pub free_tolerance: f64,
    pub kind: OnsetKind,
    pub frequency_hz: f64,
    /// The side of the free key where the equilibrium is unstable.
    pub unstable_for: &'static str,
    /// First Lyapunov coefficient (crossings only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub first_lyapunov: Option<Lyapunov>,
}

/// Where the onset's kind changes between neighbouring grid values.
#[derive(Clone, Debug, Serialize)]
pub struct KindChange {
    pub from_param: f64,
    pub to_param: f64,
    pub from_free: f64,
    pub to_free: f64,
    pub from_kind: OnsetKind,
    pub to_kind: OnsetKind,
    pub note: String,
}

/// The curve and why it ends.
#[derive(Clone, Debug, Serialize)]
pub struct Curve {
    pub points: Vec<CurvePoint>,
    pub kind_changes: Vec<KindChange>,
    /// `completed` when every grid value has a point, else why the curve stops there.
    pub end: String,
    /// The stepped key's value where the curve ends (the last grid value with a point).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub end_param: Option<f64>,
}

/// The stability flag at (k, m), or why there is none.
fn unstable(p: &CurveProblem, k: f64, m: f64) -> Result<bool, String> {
    p.analysis(k, m).map(|a| a.unstable)
}

/// A bracket [lo, hi] of a stability change in the free key at `k`, nearest `guess`, with
/// the search starting at step `step`.
fn bracket(p: &CurveProblem, k: f64, guess: f64, step: f64) -> Result<(f64, f64), String> {
    let s0 = unstable(p, k, guess)?;
    // Per side: the last value with the start's stability, the next trial, and the first
    // value without an analysis (the search then halves towards it instead of stepping on).
    let mut last = [guess, guess];
    let mut bad: [Option<(f64, String)>; 2] = [None, None];
    let mut h = step;
    let mut trial = [guess - h, guess + h];
    for _ in 0..2 * MAX_DOUBLINGS {
        for side in 0..2 {
            let m = trial[side];
            if !m.is_finite() || (bad[side].is_some() && (m - last[side]).abs() <= 1e-12 * m.abs().max(1e-12)) {
                continue;
            }
            match unstable(p, k, m) {
                Ok(s) if s != s0 => {
                    return Ok(if m < last[side] { (m, last[side]) } else { (last[side], m) });
                }
                Ok(_) => last[side] = m,
                Err(e) => bad[side] = Some((m, e)),
            }
            let dir = if side == 0 { -1.0 } else { 1.0 };
            trial[side] = match &bad[side] {
                Some((b, _)) => 0.5 * (last[side] + b),
                None => last[side] + dir * h,
            };
        }
        h *= 2.0;
    }
    let reach = |side: usize| match &bad[side] {
        Some((b, e)) => format!("{} = {b}: {e}", p.free),
        None => format!("{} reached {}", p.free, last[side]),
    };
    Err(format!(
        "no change of stability in {} around {guess} at {} = {k} (below: {}; above: {})",
        p.free,
        p.key,
        reach(0),
        reach(1)
    ))
}

/// The onset in the free key at `k` inside [lo, hi].
fn point(p: &CurveProblem, k: f64, lo: f64, hi: f64) -> Result<CurvePoint, String> {
    let lin_at = |m: f64| {
        let model = p.model(k, m)?;
        stability::linearise(&model, model.friction)
            .map_err(|e| e.to_string())
    };
    let (root, lin) = onset::locate(lin_at, lo, hi)?;
    let first_lyapunov = match root.kind {
        OnsetKind::Crossing => Some(lyapunov_at(&p.model(k, root.param)?, &lin, root.frequency_hz)?),
        OnsetKind::Coupling => None,
    };
    Ok(CurvePoint {
        param: k,
        free: root.param,
        free_tolerance: root.bound,
        kind: root.kind,
        frequency_hz: root.frequency_hz,
        unstable_for: root.unstable_for,
        first_lyapunov,
    })
}

/// The Hopf curve of `p`, in the grid's order.
pub fn curve(p: &CurveProblem) -> Curve {
    let mut points: Vec<CurvePoint> = Vec::new();
    let mut end = "completed".to_string();
    for &k in &p.values {
        let (mut guess, step) = match points.as_slice() {
            [] => (p.free_start, 0.05 * p.free_start.abs().max(0.02)),
            [.., a, b] if a.kind == b.kind && b.param != a.param => {
                let slope = (b.free - a.free) / (b.param - a.param);
                let g = b.free + slope * (k - b.param);
                (g, (g - b.free).abs().max(1e-3 * b.free.abs().max(1e-3)))
            }
            [.., b] => (b.free, 1e-3 * b.free.abs().max(1e-3)),
        };
        // An extrapolation the scene rejects (or without an equilibrium) falls back to the
        // last point's value.
        if let Some(b) = points.last() {
            if p.analysis(k, guess).is_err() {
                guess = b.free;
            }
        }
        let r = bracket(p, k, guess, step).and_then(|(lo, hi)| point(p, k, lo, hi));
        match r {
            Ok(pt) => points.push(pt),
            Err(e) => {
                end = e;
                break;
            }
        }
    }
    let kind_changes = points
        .windows(2)
        .filter(|w| w[0].kind != w[1].kind)
        .map(|w| KindChange {
            from_param: w[0].param,
            to_param: w[1].param,
            from_free: w[0].free,
            to_free: w[1].free,
            from_kind: w[0].kind,
            to_kind: w[1].kind,
            note: format!(
                "the onset is an undamped coupling on one side and a damped crossing on the \
                 other: as the damping tends to zero the damped Hopf point need not tend to \
                 the undamped coupling onset (the destabilisation paradox of mode-coupling \
                 systems), so the curve jumps from {} = {} to {} between {} = {} and {}",
                p.free, w[0].free, w[1].free, p.key, w[0].param, w[1].param
            ),
        })
        .collect();
    let end_param = points.last().map(|q| q.param);
    Curve {
        points,
        kind_changes,
        end,
        end_param,
    }
}
