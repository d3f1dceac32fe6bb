//! Parameter identification: free scene keys adjusted within bounds so that the model
//! matches measured targets, by bounded nonlinear least squares.
//!
//! The optimiser is MINPACK's Levenberg-Marquardt (the `levenberg-marquardt` crate), on
//! unbounded variables u with each key x = lo + (hi - lo) (1 + sin u) / 2 (MINUIT's
//! transform: smooth, onto the closed bounds, and a long step wraps round instead of
//! saturating). A start on a bound (where dx/du = 0) is moved inside by [`START_INSET`] of
//! the range. A fitted value at a bound counts as converged only where the data push
//! outward (the projected gradient vanishes: the bound's Karush-Kuhn-Tucker condition). Residuals are (model - target) / scale, the scale the
//! target's SD when given, else |target| (a relative residual). Eigenvalue targets take
//! their derivatives from the exact sensitivities ([`crate::analysis::sensitivity`]); the
//! time-run statistics and `critical_mu` by central differences of runs or loci at a step
//! of [`DIFFERENCE_STEP`] of each key's range. The covariance (J^T J)^-1 of the keys is given
//! when every target has an SD, no key is at a bound and J has full rank; else null, with
//! the reason.

use crate::analysis::sensitivity;
use nalgebra_lm::storage::Owned;
use nalgebra_lm::{DMatrix, DVector, Dyn};
use serde::Serialize;
use std::cell::RefCell;
use std::path::Path;

pub mod targets;
pub use targets::{Quantity, Target};

/// A start on a bound is moved this fraction of the range inside (the map has no finite
/// preimage of a bound).
pub const START_INSET: f64 = 1e-3;
/// Step of the central differences of time runs and loci, as a fraction of each key's range.
pub const DIFFERENCE_STEP: f64 = 1e-4;
/// A fitted value this close to a bound (fraction of the range) is reported `at_bound`.
pub const BOUND_TOUCH: f64 = 1e-6;

/// A free key and its bounds, `KEY=LO:HI`.
#[derive(Clone, Debug, PartialEq)]
pub struct Free {
    pub key: String,
    pub lo: f64,
    pub hi: f64,
}

impl Free {
    /// Parse `KEY=LO:HI` (LO < HI, both finite).
    pub fn parse(s: &str) -> Result<Free, String> {
        let (k, r) = s.split_once('=').ok_or("expected KEY=LO:HI")?;
        let (a, b) = r.split_once(':').ok_or("expected KEY=LO:HI")?;
        let num = |t: &str| {
            t.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("`{}` is not a finite number", t.trim()))
        };
        let (lo, hi) = (num(a)?, num(b)?);
        if lo >= hi {
            return Err(format!("LO must be below HI (got {lo} >= {hi})"));
        }
        let key = k.trim();
        crate::scene::check_key(key)?;
        Ok(Free {
            key: key.to_string(),
            lo,
            hi,
        })
    }
    fn x(&self, u: f64) -> f64 {
        (self.lo + 0.5 * (self.hi - self.lo) * (1.0 + u.sin())).clamp(self.lo, self.hi)
    }
    fn dx_du(&self, u: f64) -> f64 {
        0.5 * (self.hi - self.lo) * u.cos()
    }
    fn u(&self, x: f64) -> f64 {
        (2.0 * (x - self.lo) / (self.hi - self.lo) - 1.0).asin()
    }
}

/// One target's match at the fitted values.
#[derive(Clone, Debug, Serialize)]
pub struct Residual {
    pub target: String,
    pub value: f64,
    pub model: f64,
    /// The residual's divisor: the SD, else |value| (then `residual` is relative).
    pub scale: f64,
    pub residual: f64,
    /// How its derivatives were taken.
    pub derivative: &'static str,
}

/// What a fit found, and whether it converged.
#[derive(Clone, Debug, Serialize)]
pub struct FitResult {
    /// Free keys in the order given (the covariance's order), with start, fitted value and
    /// bounds (fit.json writes these by key).
    #[serde(skip)]
    pub keys: Vec<String>,
    #[serde(skip)]
    pub start: Vec<f64>,
    #[serde(skip)]
    pub values: Vec<f64>,
    #[serde(skip)]
    pub bounds: Vec<[f64; 2]>,
    pub residuals: Vec<Residual>,
    /// 0.5 sum of squared residuals at `values`.
    pub cost: f64,
    /// Covariance of the fitted values (keys' order), or null with `covariance_reason`.
    pub covariance: Option<Vec<Vec<f64>>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub covariance_reason: Option<String>,
    /// Jacobian evaluations (one per accepted Levenberg-Marquardt step, plus the start).
    pub iterations: usize,
    /// Residual evaluations.
    pub evaluations: usize,
    /// Why the optimiser stopped, in its words.
    pub termination: String,
    /// The optimiser met its convergence test (ftol, xtol, gtol or zero residuals).
    pub converged: bool,
    /// Keys whose fitted value is at a bound (the bound, not the data, decides them).
    pub at_bound: Vec<String>,
}

/// Why a fit could not start (bad input) or failed.
#[derive(Debug, Clone, thiserror::Error)]
pub enum FitError {
    #[error("{arg}: {message}")]
    Input { arg: String, message: String },
    #[error("{0}")]
    Failed(String),
}

/// The model's values and derivatives (d value / d x, keys' order) at one point.
#[derive(Clone, Debug)]
struct Eval {
    model: Vec<f64>,
    deriv: Vec<Vec<f64>>,
}

/// Values of every target at scene text `src` (free keys written in), and the eigenvalue
/// targets' exact derivatives (`None` for the others).
fn values(src: &str, path: &Path, free: &[Free], targets: &[Target]) -> Result<(Vec<f64>, Vec<Option<Vec<f64>>>), String> {
    let scene = crate::Scene::parse(src, path).map_err(|e| e.to_string())?;
    let keys: Vec<String> = free.iter().map(|f| f.key.clone()).collect();
    let sens = if targets.iter().any(Target::is_eigen) {
        Some(sensitivity::sensitivities(src, path, &keys).map_err(|e| e.to_string())?)
    } else {
        None
    };
    let stats = if targets.iter().any(Target::needs_run) {
        Some(targets::run_statistics(&scene)?)
    } else {
        None
    };
    let mut v = Vec::new();
    let mut d = Vec::new();
    for t in targets {
        if let Some(r) = sens.as_ref().and_then(|s| targets::eigen(t, s)) {
            let (x, g) = r?;
            v.push(x);
            d.push(Some(g));
        } else if t.quantity == Quantity::CriticalMu {
            v.push(targets::critical_mu(&scene)?);
            d.push(None);
        } else {
            v.push(targets::from_run(t, stats.as_deref().unwrap_or(&[]))?);
            d.push(None);
        }
    }
    Ok((v, d))
}

fn text_at(src: &str, path: &Path, free: &[Free], x: &[f64]) -> Result<String, String> {
    let ov: Vec<(String, f64)> = free.iter().zip(x).map(|(f, &v)| (f.key.clone(), v)).collect();
    crate::scene::apply_overrides(src, path, &ov).map_err(|e| e.to_string())
}

/// Values and derivatives at `x`: exact for eigenvalue targets, central differences of the
/// runs or loci (step DIFFERENCE_STEP of the range) for the others.
fn evaluate(src: &str, path: &Path, free: &[Free], targets: &[Target], x: &[f64]) -> Result<Eval, String> {
    let (model, exact) = values(&text_at(src, path, free, x)?, path, free, targets)?;
    let n = free.len();
    let mut deriv: Vec<Vec<f64>> = exact.iter().map(|e| e.clone().unwrap_or_else(|| vec![0.0; n])).collect();
    if exact.iter().any(Option::is_none) {
        let others: Vec<Target> = targets.iter().zip(&exact).filter(|(_, e)| e.is_none()).map(|(t, _)| t.clone()).collect();
        let idx: Vec<usize> = (0..targets.len()).filter(|&i| exact[i].is_none()).collect();
        for (k, f) in free.iter().enumerate() {
            let h = DIFFERENCE_STEP * (f.hi - f.lo);
            let at = |s: f64| {
                let mut y = x.to_vec();
                y[k] += s;
                values(&text_at(src, path, free, &y)?, path, free, &others).map(|v| v.0)
            };
            let (p, m) = (at(h)?, at(-h)?);
            for (j, &i) in idx.iter().enumerate() {
                deriv[i][k] = (p[j] - m[j]) / (2.0 * h);
            }
        }
    }
    Ok(Eval { model, deriv })
}

/// The least-squares problem in the unbounded variables u.
struct Problem<'a> {
    src: &'a str,
    path: &'a Path,
    free: &'a [Free],
    targets: &'a [Target],
    u: DVector<f64>,
    eval: Result<Eval, String>,
    jacobians: RefCell<usize>,
    /// The last evaluation failure met by the optimiser.
    failure: RefCell<Option<String>>,
}

impl Problem<'_> {
    fn x(&self) -> Vec<f64> {
        self.free.iter().zip(self.u.iter()).map(|(f, &u)| f.x(u)).collect()
    }
}

impl levenberg_marquardt::LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, u: &DVector<f64>) {
        self.u.copy_from(u);
        self.eval = evaluate(self.src, self.path, self.free, self.targets, &self.x());
        if let Err(e) = &self.eval {
            *self.failure.borrow_mut() = Some(e.clone());
        }
    }

    fn params(&self) -> DVector<f64> {
        self.u.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let e = self.eval.as_ref().ok()?;
        Some(DVector::from_iterator(
            self.targets.len(),
            self.targets.iter().zip(&e.model).map(|(t, m)| (m - t.value) / t.scale()),
        ))
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let e = self.eval.as_ref().ok()?;
        *self.jacobians.borrow_mut() += 1;
        let (m, n) = (self.targets.len(), self.free.len());
        Some(DMatrix::from_fn(m, n, |i, k| {
            e.deriv[i][k] / self.targets[i].scale() * self.free[k].dx_du(self.u[k])
        }))
    }
}

/// Fit `free` keys of scene text `src` (read from `path`) to `targets`.
pub fn fit(src: &str, path: &Path, free: &[Free], targets: &[Target]) -> Result<FitResult, FitError> {
    let input = |arg: &str, message: String| FitError::Input {
        arg: arg.to_string(),
        message,
    };
    let scene = crate::Scene::parse(src, path).map_err(|e| input("SCENE", e.to_string()))?;
    let mut start = Vec::new();
    for (i, f) in free.iter().enumerate() {
        if free[..i].iter().any(|g| g.key == f.key) {
            return Err(input("--free", format!("`{}` given twice", f.key)));
        }
        sensitivity::model_key(src, path, &f.key).map_err(|m| input("--free", m))?;
        let v = sensitivity::key_value(src, &f.key).unwrap_or(f.lo);
        if !(f.lo..=f.hi).contains(&v) {
            return Err(input(
                "--free",
                format!("`{}`: the scene's value {v} (the start) is outside [{}, {}]", f.key, f.lo, f.hi),
            ));
        }
        let inset = START_INSET * (f.hi - f.lo);
        start.push(v.clamp(f.lo + inset, f.hi - inset));
    }
    // The number of modes (for mode[K] targets) needs an equilibrium; time-run targets do
    // not (case 1 has none).
    let modes = if targets.iter().any(Target::is_eigen) {
        let lin = crate::analysis::stability::linearise(&scene.model, scene.model.friction)
            .map_err(|e| FitError::Failed(format!("at the start: {e}")))?;
        let spec = crate::analysis::stability::spectrum(&lin)
            .map_err(|e| FitError::Failed(format!("at the start: {e}")))?;
        crate::analysis::stability::modes(&spec.values()).len()
    } else {
        0
    };
    targets::check(targets, &scene, modes).map_err(|m| input("--target", m))?;
    let u0 = DVector::from_iterator(free.len(), free.iter().zip(&start).map(|(f, &x)| f.u(x)));
    let first = evaluate(src, path, free, targets, &start).map_err(|e| FitError::Failed(format!("at the start: {e}")))?;
    let problem = Problem {
        src,
        path,
        free,
        targets,
        u: u0,
        eval: Ok(first),
        jacobians: RefCell::new(0),
        failure: RefCell::new(None),
    };
    let lm = levenberg_marquardt::LevenbergMarquardt::new()
        .with_stepbound(1.0)
        .with_ftol(1e-14)
        .with_xtol(1e-13)
        .with_gtol(1e-14)
        .with_patience(200);
    let (mut p, report) = lm.minimize(problem);
    let mut converged = report.termination.was_successful();
    let mut termination = format!("{:?}", report.termination);
    if let Some(f) = p.failure.borrow().as_ref().filter(|_| !converged) {
        termination.push_str(&format!(" (last failed evaluation: {f})"));
    }
    // The reported point: re-evaluated at the optimiser's final parameters.
    let u = p.u.clone();
    levenberg_marquardt::LeastSquaresProblem::set_params(&mut p, &u);
    let x = p.x();
    let e = p.eval.clone().map_err(FitError::Failed)?;
    let residuals: Vec<Residual> = targets
        .iter()
        .zip(&e.model)
        .map(|(t, &m)| Residual {
            target: t.name.clone(),
            value: t.value,
            model: m,
            scale: t.scale(),
            residual: (m - t.value) / t.scale(),
            derivative: if t.is_eigen() {
                "exact (eigenvalue sensitivities)"
            } else if t.quantity == Quantity::CriticalMu {
                "central differences of the Coulomb loci"
            } else {
                "central differences of ODE runs"
            },
        })
        .collect();
    let at_bound: Vec<String> = free
        .iter()
        .zip(&x)
        .filter(|(f, &v)| (v - f.lo).min(f.hi - v) <= BOUND_TOUCH * (f.hi - f.lo))
        .map(|(f, _)| f.key.clone())
        .collect();
    // At a bound the optimiser's gradient in u vanishes whatever the data say: converged
    // only if the x-gradient of the cost points out of the box there.
    for (k, f) in free.iter().enumerate() {
        if !at_bound.contains(&f.key) {
            continue;
        }
        let g: f64 = residuals
            .iter()
            .zip(&e.deriv)
            .zip(targets)
            .map(|((r, d), t)| r.residual * d[k] / t.scale())
            .sum();
        let lower = x[k] - f.lo <= f.hi - x[k];
        let outward = if lower { g >= 0.0 } else { g <= 0.0 };
        if !outward && converged {
            converged = false;
            termination.push_str(&format!(
                "; but `{}` stopped at its {} bound with the data pulling it inside (gradient {g:e}): not a minimum",
                f.key,
                if lower { "lower" } else { "upper" }
            ));
        }
    }
    let (covariance, covariance_reason) = covariance(targets, &e, &at_bound);
    let iterations = *p.jacobians.borrow();
    Ok(FitResult {
        keys: free.iter().map(|f| f.key.clone()).collect(),
        start,
        values: x,
        bounds: free.iter().map(|f| [f.lo, f.hi]).collect(),
        cost: 0.5 * residuals.iter().map(|r| r.residual * r.residual).sum::<f64>(),
        residuals,
        covariance,
        covariance_reason,
        iterations,
        evaluations: report.number_of_evaluations,
        termination,
        converged,
        at_bound,
    })
}

/// (J^T J)^-1 with J the SD-weighted Jacobian in the keys' own units, when well-posed.
fn covariance(targets: &[Target], e: &Eval, at_bound: &[String]) -> (Option<Vec<Vec<f64>>>, Option<String>) {
    if let Some(t) = targets.iter().find(|t| t.sd.is_none()) {
        return (None, Some(format!(
            "target `{}` has no SD (NAME=VALUE+-SD): no measurement scatter to propagate",
            t.name
        )));
    }
    if let Some(k) = at_bound.first() {
        return (None, Some(format!("`{k}` is at a bound: the bound, not the data, decides it")));
    }
    let n = e.deriv.first().map_or(0, Vec::len);
    let j = nalgebra::DMatrix::from_fn(targets.len(), n, |i, k| e.deriv[i][k] / targets[i].scale());
    let sv = j.clone().svd(false, false).singular_values;
    let (big, small) = (sv.max(), sv.min());
    if targets.len() < n || !(small > 1e-12 * big) {
        return (None, Some(format!(
            "the targets do not determine every free key (Jacobian rank below {n}; singular values {:.3e} to {:.3e})",
            big, small
        )));
    }
    match (j.transpose() * &j).try_inverse() {
        Some(c) => (Some((0..n).map(|r| (0..n).map(|k| c[(r, k)]).collect()).collect()), None),
        None => (None, Some("J^T J is not invertible".into())),
    }
}
