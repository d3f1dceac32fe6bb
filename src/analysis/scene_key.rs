//! Derivatives with respect to a numeric scene key (`friction.mu`, `contact.k`,
//! `support.a1_deg`, ...): how the key moves the model's numbers ([`KeyMap`]) chained with
//! the exact model-number derivatives of the right-hand side (`System::param_derivative`).
//!
//! A key is a scene-file number; the model's numbers follow from it through the scene build
//! (a key may set both contacts, an angle moves the anchors through cos and sin). The map's
//! derivative dp/dkey is taken by Richardson-extrapolated central differences of the build
//! (steps h and h/2) with an error estimate per number; a linear key (`contact.k`,
//! `friction.mu`, `disc.speed`) has a vanishing second difference and its derivative is
//! exact to rounding. The chained derivative is then exact for linear keys and carries the
//! map's stated error otherwise.

use crate::mechanics::{Param, System};
use crate::scene::{Scene, SceneError};
use std::path::Path;

/// How one scene key moves the model's numbers at its current value.
#[derive(Clone, Debug)]
pub struct KeyMap {
    pub key: String,
    pub value: f64,
    /// Each model number the key changes, with d(number)/d(key) and its error estimate.
    pub entries: Vec<(Param, f64, f64)>,
    /// Every second difference vanished (to rounding): the map is linear, its derivative
    /// exact to rounding.
    pub linear: bool,
}

/// The map of `key` at `value` in the scene text `src` (from `path`).
pub fn key_map(src: &str, path: &Path, key: &str, value: f64) -> Result<KeyMap, SceneError> {
    let build = |v: f64| Scene::parse_with(src, path, &[(key.to_string(), v)]).map(|s| s.model);
    let base = build(value)?;
    let sys = System::new(&base);
    let h = 1e-3 * value.abs().max(1e-3);
    let models = [build(value + h)?, build(value - h)?, build(value + 0.5 * h)?, build(value - 0.5 * h)?];
    let systems: Vec<System> = models.iter().map(System::new).collect();
    let mut entries = Vec::new();
    let mut linear = true;
    for p in sys.params() {
        let p0 = sys.param_value(p).unwrap_or(0.0);
        let v: Vec<f64> = systems.iter().map(|s| s.param_value(p).unwrap_or(p0)).collect();
        if v.iter().all(|&x| x == p0) {
            continue;
        }
        let (d1, d2) = ((v[0] - v[1]) / (2.0 * h), (v[2] - v[3]) / h);
        let r = (4.0 * d2 - d1) / 3.0;
        let scale = v.iter().fold(p0.abs(), |m, x| m.max(x.abs()));
        let rounding = 4.0 * f64::EPSILON * scale / (0.5 * h);
        let second = (v[0] - 2.0 * p0 + v[1]).abs();
        if second > 8.0 * f64::EPSILON * scale {
            linear = false;
        }
        entries.push((p, r, (r - d2).abs() + rounding));
    }
    Ok(KeyMap {
        key: key.to_string(),
        value,
        entries,
        linear,
    })
}

/// d(dy/dt)/d(key) at state `y` (6 per body, hard switches frozen at `engaged`) of the scene
/// built from `src` with `key` at `value`, and the map it went through (its `entries` carry
/// the error of each link; zero error per number for a linear key).
pub fn key_derivative(
    src: &str,
    path: &Path,
    key: &str,
    value: f64,
    y: &[f64],
    engaged: &[bool],
) -> Result<(Vec<f64>, KeyMap), SceneError> {
    let map = key_map(src, path, key, value)?;
    let model = Scene::parse_with(src, path, &[(key.to_string(), value)])?.model;
    let sys = System::new(&model);
    let mut out = vec![0.0; y.len()];
    for &(p, dp, _) in &map.entries {
        if let Some(d) = sys.param_derivative(y, engaged, p) {
            out.iter_mut().zip(d).for_each(|(o, d)| *o += dp * d);
        }
    }
    Ok((out, map))
}
