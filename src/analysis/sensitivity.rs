//! Eigenvalue sensitivities: how each mode's growth rate, frequency and damping ratio move
//! with each numeric scene key, from exact derivatives.
//!
//! For a simple eigenvalue lambda of the reduced system matrix A (right eigenvector v, left
//! w: w^H A = lambda w^H) the derivative is d lambda / dp = w^H (dA/dp) v / (w^H v). A is the
//! Jacobian at the static equilibrium y*(p), which moves with p, so dA/dp is the total
//! derivative
//!
//! ```text
//!     dA/dp = J_p + sum_j (dJ/dy_j) dy*_j/dp,    dy*/dp = -A^-1 f_p   (f(y*, p) = 0)
//! ```
//!
//! with J_p and f_p the exact mixed and parameter derivatives of the right-hand side
//! (`System::jacobian_param`, `System::param_derivative`) and dJ/dy . dy* one hyper-dual
//! pass per column (the state Hessian along dy*). A scene key reaches the model's numbers
//! through the scene build ([`crate::analysis::scene_key::key_map`]): exact for a linear key,
//! with the map's Richardson error otherwise (carried into each derivative's `error`).
//! The eigenvectors come from inverse iteration on the balanced matrix (the formula is
//! invariant under the similarity). A repeated or defective eigenvalue (its error disc meets
//! another's, `Eigen::merging`) has no derivative: the mode says so instead of a number.

use crate::analysis::stability::{self, onset, Linearisation, StabilityError};
use crate::mechanics::{Exactness, Param, System};
use crate::model::{Model, BODY_DOF};
use nalgebra::{Complex, DMatrix, DVector};
use num_dual::HyperDual64;
use serde::Serialize;
use std::path::Path;

pub mod keys;
pub use keys::{key_value, model_key, numeric_keys, Skipped};

/// Why sensitivities could not be computed.
#[derive(Debug, Clone, thiserror::Error)]
pub enum SensitivityError {
    #[error("{0}")]
    Stability(#[from] StabilityError),
    #[error("{0}")]
    Key(String),
    #[error(
        "the equilibrium's shift cannot be solved: the stiffness matrix is singular at the \
         equilibrium (a free rigid-body motion)"
    )]
    Singular,
    #[error("sensitivities need exact second derivatives of every law: {0}")]
    NotExact(String),
}

/// The derivatives of one mode with respect to one key.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Derivative {
    /// d Re(lambda) / d key, 1/s per key unit.
    pub growth_rate: f64,
    /// d (Im(lambda) / 2 pi) / d key, Hz per key unit.
    pub frequency_hz: f64,
    /// d (-Re(lambda) / |lambda|) / d key, per key unit.
    pub damping_ratio: f64,
    /// p / |lambda| d lambda / dp as `[re, im]`: the relative sensitivity (dimensionless).
    pub normalised: [f64; 2],
    /// Bound on |d lambda / d key| from the key's map through the scene build (0 for a
    /// linear key, rounding aside), in 1/s per key unit.
    pub error: f64,
}

/// One mode with its derivatives by key (keys in the order asked), or why it has none.
#[derive(Clone, Debug, Serialize)]
pub struct ModeSensitivity {
    pub frequency_hz: f64,
    pub growth_rate: f64,
    pub damping_ratio: f64,
    /// `(key as typed, derivatives)`; empty when `undefined` says why.
    #[serde(serialize_with = "ordered")]
    pub d: Vec<(String, Derivative)>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub undefined: Option<String>,
}

/// A key's value and how it reaches the model.
#[derive(Clone, Debug, Serialize)]
pub struct KeyInfo {
    pub key: String,
    pub value: f64,
    /// The build maps the key linearly to the model's numbers (derivatives exact).
    pub linear: bool,
}

/// All modes' sensitivities at the scene's own friction.
#[derive(Clone, Debug, Serialize)]
pub struct Sensitivity {
    pub keys: Vec<KeyInfo>,
    /// In stability.json's order (by frequency, then growth rate).
    pub modes: Vec<ModeSensitivity>,
    /// Index in `modes` of the least stable mode (largest growth rate).
    pub least_stable: usize,
}

fn ordered<S: serde::Serializer>(d: &[(String, Derivative)], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeMap;
    let mut m = s.serialize_map(Some(d.len()))?;
    for (k, v) in d {
        m.serialize_entry(k, v)?;
    }
    m.end()
}

/// Sensitivities of every mode of the scene text `src` (read from `path`, overrides
/// written in) with respect to `keys` (each a number of the scene that enters the model).
pub fn sensitivities(src: &str, path: &Path, keys: &[String]) -> Result<Sensitivity, SensitivityError> {
    let scene = crate::Scene::parse(src, path).map_err(|e| SensitivityError::Key(e.to_string()))?;
    let model = &scene.model;
    let mut maps = Vec::new();
    for k in keys {
        maps.push(model_key(src, path, k).map_err(SensitivityError::Key)?);
    }
    let lin = stability::linearise(model, model.friction)?;
    check_exact(model, &lin)?;
    let spec = stability::spectrum(&lin)?;
    let modes = stability::modes(&spec.values());
    let base = Base::new(model, &lin)?;
    // dA/d(model number) for every number a key moves, each once.
    let mut params: Vec<Param> = Vec::new();
    for m in &maps {
        for &(p, _, _) in &m.entries {
            if !params.contains(&p) {
                params.push(p);
            }
        }
    }
    let da: Vec<DMatrix<f64>> = params.iter().map(|&p| base.total(p)).collect::<Result<_, _>>()?;
    let (b, d) = stability::balance_with_scaling(&lin.matrix);
    let scaled: Vec<DMatrix<f64>> = da
        .iter()
        .map(|m| DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)] * d[j] / d[i]))
        .collect();
    let mut out = Vec::with_capacity(modes.len());
    for m in &modes {
        let s = Complex::new(m.growth_rate, m.frequency_hz * 2.0 * std::f64::consts::PI);
        let eig = spec
            .eigs
            .iter()
            .min_by(|a, b| (a.value - s).norm().total_cmp(&(b.value - s).norm()));
        let undefined = if eig.is_none_or(|e| e.merging) {
            Some(format!(
                "the eigenvalue at {} Hz is repeated or defective within its error bound \
                 (e.g. at a mode-coupling point): it has no derivative",
                crate::text::readable(m.frequency_hz)
            ))
        } else {
            None
        };
        let per_param = match undefined {
            None => eigen_derivative(&b, s, &scaled),
            Some(_) => None,
        };
        let undefined = match (&undefined, &per_param) {
            (None, None) => Some("no left or right eigenvector by inverse iteration".into()),
            _ => undefined,
        };
        let mut dmap = Vec::new();
        if let Some(dl) = &per_param {
            for (k, map) in keys.iter().zip(&maps) {
                dmap.push((k.clone(), chain(s, map, &params, dl)));
            }
        }
        out.push(ModeSensitivity {
            frequency_hz: m.frequency_hz,
            growth_rate: m.growth_rate,
            damping_ratio: m.damping_ratio,
            d: dmap,
            undefined,
        });
    }
    let least_stable = (0..modes.len())
        .max_by(|&i, &j| {
            modes[i]
                .growth_rate
                .total_cmp(&modes[j].growth_rate)
                .then(modes[i].frequency_hz.total_cmp(&modes[j].frequency_hz))
        })
        .unwrap_or(0);
    Ok(Sensitivity {
        keys: maps
            .iter()
            .zip(keys)
            .map(|(m, k)| KeyInfo {
                key: k.clone(),
                value: m.value,
                linear: m.linear,
            })
            .collect(),
        modes: out,
        least_stable,
    })
}

/// Refuse what the derivatives would get wrong: Rayleigh damping (its matrix is fixed
/// from the start state, not differentiated) and custom laws (first order at most).
fn check_exact(model: &Model, lin: &Linearisation) -> Result<(), SensitivityError> {
    if model.rayleigh.is_some() {
        return Err(SensitivityError::NotExact(
            "Rayleigh damping's matrix is not differentiated with respect to the model's \
             numbers (remove [rayleigh] or use dashpots)"
                .into(),
        ));
    }
    if lin.exactness != Exactness::Exact {
        return Err(SensitivityError::NotExact(
            "a contact has a custom law (its curvature is not known)".into(),
        ));
    }
    Ok(())
}

/// The chain rule through the key's map: d lambda / d key = sum_i dp_i/dkey d lambda/dp_i.
fn chain(
    s: Complex<f64>,
    map: &crate::analysis::scene_key::KeyMap,
    params: &[Param],
    dl: &[Complex<f64>],
) -> Derivative {
    let mut d = Complex::new(0.0, 0.0);
    let mut error = 0.0;
    for &(p, dp, e) in &map.entries {
        let i = params.iter().position(|&q| q == p).unwrap_or(0);
        d += dl[i] * dp;
        error += e * dl[i].norm();
    }
    let r = s.norm();
    let (dre, dim) = (d.re, d.im);
    let dr = if r > 0.0 { (s.re * dre + s.im * dim) / r } else { 0.0 };
    let dzeta = if r > 0.0 {
        -(dre * r - s.re * dr) / (r * r)
    } else {
        0.0
    };
    let scale = if r > 0.0 { map.value / r } else { 0.0 };
    Derivative {
        growth_rate: dre,
        frequency_hz: dim / (2.0 * std::f64::consts::PI),
        damping_ratio: dzeta,
        normalised: [scale * dre, scale * dim],
        error,
    }
}

/// w^H dB v / (w^H v) for each dB, with v, w the right and left eigenvectors of `b` at `s`.
fn eigen_derivative(b: &DMatrix<f64>, s: Complex<f64>, db: &[DMatrix<f64>]) -> Option<Vec<Complex<f64>>> {
    let v = onset::eigenvector(b, s)?;
    // b^T u = s u: the left eigenvector is w = conj(u), so w^H = u^T.
    let u = onset::eigenvector(&b.transpose(), s)?;
    let uv: Complex<f64> = u.iter().zip(v.iter()).map(|(a, c)| a * c).sum();
    if uv.norm() == 0.0 {
        return None;
    }
    Some(
        db.iter()
            .map(|m| {
                let mv: DVector<Complex<f64>> = m.map(|x| Complex::new(x, 0.0)) * &v;
                u.iter().zip(mv.iter()).map(|(a, c)| a * c).sum::<Complex<f64>>() / uv
            })
            .collect(),
    )
}

/// The equilibrium and what every total derivative needs there.
struct Base<'m> {
    sys: System<'m>,
    state: Vec<f64>,
    engaged: Vec<bool>,
    coords: Vec<(usize, usize)>,
    lu: nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>,
}

impl<'m> Base<'m> {
    fn new(model: &'m Model, lin: &Linearisation) -> Result<Base<'m>, SensitivityError> {
        let sys = System::with_friction(model, model.friction);
        // Hard switches frozen at their equilibrium state, as `linearise` decides them.
        let engaged = sys.engaged(&lin.state);
        let lu = lin.matrix.clone().lu();
        if !lu.is_invertible() {
            return Err(SensitivityError::Singular);
        }
        Ok(Base {
            sys,
            state: lin.state.clone(),
            engaged,
            coords: lin.coords.clone(),
            lu,
        })
    }

    /// Index in the full state of reduced coordinate `i` (positions, then velocities).
    fn full(&self, i: usize) -> usize {
        let n = self.coords.len();
        let (b, k) = self.coords[i % n];
        BODY_DOF * b + k + if i >= n { 3 } else { 0 }
    }

    fn reduce(&self, full: &DMatrix<f64>) -> DMatrix<f64> {
        let m = 2 * self.coords.len();
        DMatrix::from_fn(m, m, |i, j| full[(self.full(i), self.full(j))])
    }

    /// dA/dp, the equilibrium's shift included.
    fn total(&self, p: Param) -> Result<DMatrix<f64>, SensitivityError> {
        let none = || SensitivityError::Key(format!("{p:?} is not a number of this model"));
        let fp = self.sys.param_derivative(&self.state, &self.engaged, p).ok_or_else(none)?;
        let jp = self.sys.jacobian_param(&self.state, &self.engaged, p).ok_or_else(none)?;
        let m = 2 * self.coords.len();
        let rhs = DVector::from_fn(m, |i, _| -fp[self.full(i)]);
        let dz = self.lu.solve(&rhs).ok_or(SensitivityError::Singular)?;
        let mut dy = vec![0.0; self.state.len()];
        for i in 0..m {
            dy[self.full(i)] = dz[i];
        }
        Ok(self.reduce(&jp) + self.reduce(&self.hessian_along(&dy)))
    }

    /// sum_j dJ/dy_j dy_j: one hyper-dual pass per column (eps1 the column, eps2 along dy).
    fn hessian_along(&self, dir: &[f64]) -> DMatrix<f64> {
        let n = self.state.len();
        let mut out = DMatrix::zeros(n, n);
        let mut y: Vec<HyperDual64> = self
            .state
            .iter()
            .zip(dir)
            .map(|(&v, &d)| HyperDual64::new(v, 0.0, d, 0.0))
            .collect();
        let mut dy = vec![HyperDual64::from(0.0); n];
        for c in 0..n {
            y[c].eps1 = 1.0;
            self.sys.derivative_dual(&y, &self.engaged, &mut dy);
            y[c].eps1 = 0.0;
            for (r, d) in dy.iter().enumerate() {
                out[(r, c)] = d.eps1eps2;
            }
        }
        out
    }
}
