//! The limit-cycle branch from a Hopf point, by pseudo-arclength continuation of the
//! shooting problem in (y0, T, param): `phi_p(y0, T) = y0`, y0 on the Poincare section
//! through the previous point (normal to the field there), and the arclength condition
//! `t . (x - x_pred) = 0` with t the branch tangent. Unknowns are scaled (state by the
//! Hopf model's flow scale, T by the Hopf period, the parameter by the grid's width), so a
//! step ds moves a comparable distance in each. The corrector is a chord Newton on the
//! Jacobian of the last converged point; every converged point gets a fresh Jacobian by
//! central differences, which gives its monodromy (Floquet stability) and the next tangent,
//! so folds (the tangent's parameter component changing sign) are passed like any point.

use super::{equilibrium_state, Hopf, Problem};
use crate::analysis::cycle::{floquet, model_flow, Flow, ModelFlow, PeriodObserver, PeriodStats};
use crate::analysis::stability::Analysis;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// Scaled amplitude of the first cycle (of the flow scale, P0/k for positions).
pub const FIRST_AMPLITUDE: f64 = 0.05;
/// Arclength steps (scaled): first, largest, smallest before the branch is given up.
pub const DS_FIRST: f64 = 0.05;
pub const DS_MAX: f64 = 0.4;
pub const DS_MIN: f64 = 1e-4;
/// Most points on one branch.
pub const MAX_POINTS: usize = 300;
/// Newton tolerance on the scaled residual and update.
pub const TOL: f64 = 1e-8;
/// Central-difference step (relative to each unknown's scale).
pub const FD_STEP: f64 = 1e-5;
const MAX_CHORD: usize = 12;
const MAX_NEWTON: usize = 20;
/// See [`CycleBranch::param_resolution`]: ten parameter difference steps.
pub const RESOLUTION: f64 = 10.0 * FD_STEP;
/// Samples per period of each point's statistics.
const SAMPLES: usize = 1000;

/// One converged cycle of a branch.
#[derive(Clone, Debug)]
pub struct CyclePoint {
    pub param: f64,
    pub period: f64,
    pub stable: bool,
    pub neutral: bool,
    /// Largest non-trivial multiplier modulus, and |trivial - 1|.
    pub max_multiplier: f64,
    pub trivial_error: f64,
    /// Statistics over one period (None when the run for them failed).
    pub stats: Option<PeriodStats>,
}

/// A fold (turning point) of a cycle branch.
#[derive(Clone, Debug, Serialize)]
pub struct Fold {
    pub param: f64,
    pub period_s: f64,
    /// Between points `index - 1` and `index` of the branch.
    pub index: usize,
}

/// A cycle branch and why it ends.
#[derive(Clone, Debug)]
pub struct CycleBranch {
    pub hopf_param: f64,
    /// Parameter differences below this are not resolved by the continuation
    /// ([`RESOLUTION`] times the parameter scale): folds and the branch direction are
    /// only read from larger excursions.
    pub param_resolution: f64,
    pub points: Vec<CyclePoint>,
    pub folds: Vec<Fold>,
    pub end: String,
}

impl CycleBranch {
    /// From the branch direction: the first point off the Hopf parameter on the
    /// equilibrium's unstable side makes it supercritical, on the stable side subcritical.
    pub fn criticality(&self, h: &Hopf) -> &'static str {
        let tol = self.param_resolution.max(1e3 * h.param_tolerance);
        for p in &self.points {
            let d = p.param - h.param;
            if d.abs() > tol {
                let up = d > 0.0;
                return if up == (h.unstable_for == "increasing") {
                    "supercritical"
                } else {
                    "subcritical"
                };
            }
        }
        "undetermined"
    }
}

/// The continuation's scaled problem.
struct Cont<'a> {
    problem: &'a Problem,
    /// Locked state components (and the Hopf equilibrium).
    base: Vec<f64>,
    n: usize,
    s: Vec<f64>,
    t_s: f64,
    p_s: f64,
    omega: f64,
}

impl Cont<'_> {
    fn flow_at(&self, p: f64) -> Result<ModelFlow, String> {
        let scene = self.problem.scene(p).map_err(|e| e.to_string())?;
        let st = crate::simulation::scene_settings(&scene);
        let set = model_flow::shooting_settings(&scene.model, &st);
        Ok(ModelFlow::new(scene.model, set, &self.base, self.omega))
    }

    fn unscale(&self, x: &[f64]) -> (Vec<f64>, f64, f64) {
        let y = (0..self.n).map(|i| x[i] * self.s[i]).collect();
        (y, x[self.n] * self.t_s, x[self.n + 1] * self.p_s)
    }

    /// Scaled residual (phi - y)/s at x.
    fn residual(&self, x: &[f64]) -> Result<Vec<f64>, String> {
        let (y, t, p) = self.unscale(x);
        if !(t > 0.0) {
            return Err(format!("the period went to {t} s"));
        }
        let e = self.flow_at(p)?.flow(&y, t)?;
        Ok((0..self.n).map(|i| (e[i] - y[i]) / self.s[i]).collect())
    }

    /// Scaled field at x's state (unit length), the section normal.
    fn normal(&self, x: &[f64]) -> Result<Vec<f64>, String> {
        let (y, _, p) = self.unscale(x);
        let f = self.flow_at(p)?.field(&y)?;
        let mut g: Vec<f64> = (0..self.n).map(|i| f[i] / self.s[i]).collect();
        let norm = g.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(norm > 0.0) {
            return Err("the cycle shrank to a point".into());
        }
        g.iter_mut().for_each(|v| *v /= norm);
        Ok(g)
    }

    /// dR/dx (n x n+2) by central differences, and the monodromy (unscaled).
    fn jacobian(&self, x: &[f64]) -> Result<(DMatrix<f64>, DMatrix<f64>), String> {
        let n = self.n;
        let (y, t, p) = self.unscale(x);
        let mut fl = self.flow_at(p)?;
        let mut j = DMatrix::zeros(n, n + 2);
        let (end, m) = crate::analysis::cycle::shooting::monodromy(&mut fl, &y, t, FD_STEP)?;
        for r in 0..n {
            for c in 0..n {
                j[(r, c)] = m[(r, c)] * self.s[c] / self.s[r] - if r == c { 1.0 } else { 0.0 };
            }
        }
        let fe = fl.field(&end)?;
        for r in 0..n {
            j[(r, n)] = fe[r] * self.t_s / self.s[r];
        }
        let h = FD_STEP * self.p_s;
        let up = self.flow_at(p + h)?.flow(&y, t)?;
        let dn = self.flow_at(p - h)?.flow(&y, t)?;
        for r in 0..n {
            j[(r, n + 1)] = (up[r] - dn[r]) / (2.0 * h) * self.p_s / self.s[r];
        }
        Ok((j, m))
    }

    /// The point's record (stability from `m`, statistics from one more run).
    fn record(&self, x: &[f64], m: &DMatrix<f64>) -> Result<CyclePoint, String> {
        let (y, t, p) = self.unscale(x);
        let fq = floquet(m)?;
        let fl = self.flow_at(p)?;
        let dt = t / SAMPLES as f64;
        let mut obs = PeriodObserver::new(&fl, t - 0.5 * dt);
        let stats = fl.observe(&y, t, dt, &mut obs).ok().map(|_| obs.finish());
        Ok(CyclePoint {
            param: p,
            period: t,
            stable: fq.stable,
            neutral: fq.neutral,
            max_multiplier: fq.max_nontrivial,
            trivial_error: fq.trivial_error,
            stats,
        })
    }
}

fn solve(a: DMatrix<f64>, b: DVector<f64>) -> Result<DVector<f64>, String> {
    a.lu()
        .solve(&b)
        .ok_or_else(|| "singular continuation matrix".to_string())
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |a, b| a.max(b.abs()))
}

/// Stack dR (n x n+2) with extra rows.
fn bordered(j: &DMatrix<f64>, rows: &[Vec<f64>]) -> DMatrix<f64> {
    let (n, m) = j.shape();
    let mut a = DMatrix::zeros(n + rows.len(), m);
    a.view_mut((0, 0), (n, m)).copy_from(j);
    for (k, r) in rows.iter().enumerate() {
        for c in 0..m {
            a[(n + k, c)] = r[c];
        }
    }
    a
}

fn pad(g: &[f64]) -> Vec<f64> {
    let mut v = g.to_vec();
    v.extend([0.0, 0.0]);
    v
}

/// The cycle branch born at `h` (its unstable-side analysis `an` gives the critical mode).
pub fn from_hopf(problem: &Problem, h: &Hopf, an: &Analysis) -> CycleBranch {
    let mut branch = CycleBranch {
        hopf_param: h.param,
        param_resolution: 0.0,
        points: Vec::new(),
        folds: Vec::new(),
        end: String::new(),
    };
    if let Err(e) = follow(problem, h, an, &mut branch) {
        branch.end = e;
    }
    branch
}

fn follow(problem: &Problem, h: &Hopf, an: &Analysis, br: &mut CycleBranch) -> Result<(), String> {
    let model = problem.model(h.param)?;
    // The equilibrium and critical mode at the Hopf point.
    let eq = super::equilibrium_at(problem, h.param)
        .analysis
        .unwrap_or_else(|_| an.clone());
    let base = equilibrium_state(&model, &eq);
    let omega = 2.0 * std::f64::consts::PI * h.frequency_hz;
    let template = ModelFlow::new(
        model.clone(),
        crate::settings::Settings::default(),
        &base,
        omega,
    );
    let n = template.dim();
    let nq = n / 2;
    let (lo, hi) = problem.bounds();
    let step = if problem.values.len() > 1 {
        (hi - lo) / (problem.values.len() - 1) as f64
    } else {
        0.0
    };
    let c = Cont {
        problem,
        base: base.clone(),
        n,
        s: template.scale(),
        t_s: 1.0 / h.frequency_hz,
        p_s: (hi - lo).max(h.param.abs() * 1e-3).max(1e-12),
        omega,
    };
    br.param_resolution = RESOLUTION * c.p_s;
    // Parameter of the last turning candidate and the direction before it.
    let mut turn: Option<(usize, f64)> = None;
    let mode = eq
        .modes
        .iter()
        .chain(an.modes.iter())
        .filter(|m| m.frequency_hz > 0.0 && !m.shape.is_empty())
        .min_by(|a, b| {
            (a.frequency_hz - h.frequency_hz)
                .abs()
                .total_cmp(&(b.frequency_hz - h.frequency_hz).abs())
        })
        .ok_or("no critical mode shape at the Hopf point")?;
    // Eigenvector (u, i omega u), its real part in scaled units, unit length.
    let y_h = template.reduce(&base);
    let mut a = vec![0.0; n];
    for i in 0..nq {
        let [re, im] = mode.shape[i];
        a[i] = re / c.s[i];
        a[nq + i] = -omega * im / c.s[nq + i];
    }
    let an_norm = a.iter().map(|v| v * v).sum::<f64>().sqrt();
    a.iter_mut().for_each(|v| *v /= an_norm);
    let z_h: Vec<f64> = (0..n).map(|i| y_h[i] / c.s[i]).collect();
    let mut x: Vec<f64> = (0..n).map(|i| z_h[i] + FIRST_AMPLITUDE * a[i]).collect();
    x.extend([1.0, h.param / c.p_s]);
    // First cycle: amplitude fixed along a, section through the guess.
    let g0 = c.normal(&x)?;
    let x_guess = x.clone();
    let mut converged = false;
    let mut last_res = f64::INFINITY;
    for _ in 0..MAX_NEWTON {
        let r = c.residual(&x)?;
        let (j, _) = c.jacobian(&x)?;
        let phase: f64 = (0..n).map(|i| g0[i] * (x[i] - x_guess[i])).sum();
        let amp: f64 = (0..n).map(|i| a[i] * (x[i] - z_h[i])).sum::<f64>() - FIRST_AMPLITUDE;
        let mut b = DVector::from_iterator(n + 2, r.iter().map(|v| -v).chain([0.0, 0.0]));
        b[n] = -phase;
        b[n + 1] = -amp;
        let dx = solve(bordered(&j, &[pad(&g0), pad(&a)]), b)?;
        for (xi, d) in x.iter_mut().zip(dx.iter()) {
            *xi += d;
        }
        last_res = max_abs(&r);
        if last_res < TOL && dx.amax() < TOL.sqrt() {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(format!(
            "no first cycle near the Hopf point: residual {last_res:.2e}"
        ));
    }
    let (mut j, m) = c.jacobian(&x)?;
    br.points.push(c.record(&x, &m)?);
    let mut g = c.normal(&x)?;
    let mut t = solve(bordered(&j, &[pad(&g), pad(&a)]), {
        let mut e = DVector::zeros(n + 2);
        e[n + 1] = 1.0;
        e
    })?;
    t /= t.norm();
    let mut ds = DS_FIRST;
    while br.points.len() < MAX_POINTS {
        let pred: Vec<f64> = (0..n + 2).map(|i| x[i] + ds * t[i]).collect();
        let lu = bordered(&j, &[pad(&g), t.iter().copied().collect()]).lu();
        let mut xn = pred.clone();
        let mut ok = false;
        let mut why = String::new();
        for _ in 0..MAX_CHORD {
            let r = match c.residual(&xn) {
                Ok(r) => r,
                Err(e) => {
                    why = e;
                    break;
                }
            };
            let phase: f64 = (0..n).map(|i| g[i] * (xn[i] - x[i])).sum();
            let arc: f64 = (0..n + 2).map(|i| t[i] * (xn[i] - pred[i])).sum();
            let mut b = DVector::from_iterator(n + 2, r.iter().map(|v| -v).chain([0.0, 0.0]));
            b[n] = -phase;
            b[n + 1] = -arc;
            let Some(dx) = lu.solve(&b) else {
                why = "singular continuation matrix".into();
                break;
            };
            for (xi, d) in xn.iter_mut().zip(dx.iter()) {
                *xi += d;
            }
            if max_abs(&r) < TOL && dx.amax() < TOL.sqrt() {
                ok = true;
                break;
            }
            why = format!(
                "the corrector did not converge (residual {:.2e})",
                max_abs(&r)
            );
        }
        if !ok {
            ds *= 0.5;
            if ds < DS_MIN {
                br.end = format!(
                    "{why} at step ds = {ds:.1e} after param = {}",
                    x[n + 1] * c.p_s
                );
                return Ok(());
            }
            continue;
        }
        let (jn, mn) = match c.jacobian(&xn) {
            Ok(v) => v,
            Err(e) => {
                br.end = e;
                return Ok(());
            }
        };
        let gn = c.normal(&xn)?;
        let mut tn = solve(bordered(&jn, &[pad(&gn), t.iter().copied().collect()]), {
            let mut e = DVector::zeros(n + 2);
            e[n + 1] = 1.0;
            e
        })?;
        tn /= tn.norm();
        let point = c.record(&xn, &mn)?;
        // A fold: the parameter turns, by more than the resolution on both sides.
        if tn[n + 1] * t[n + 1] < 0.0 {
            let prev = br.points.last().map_or(point.param, |q| q.param);
            turn = Some((br.points.len(), prev));
        }
        if let Some((i, at)) = turn {
            let before = br.points[..i]
                .iter()
                .map(|q| (q.param - at).abs())
                .fold(0.0, f64::max);
            if (point.param - at).abs() > br.param_resolution && before > br.param_resolution {
                let q = &br.points[i - 1];
                br.folds.push(Fold {
                    param: q.param,
                    period_s: q.period,
                    index: i - 1,
                });
                turn = None;
            }
        }
        let p = point.param;
        let small = point.stats.as_ref().is_some_and(|s| {
            s.contacts
                .iter()
                .all(|(_, c)| c.pp < 1e-3 * FIRST_AMPLITUDE)
        });
        br.points.push(point);
        (x, j, g, t) = (xn, jn, gn, tn);
        ds = (ds * 1.5).min(DS_MAX);
        if p < lo - step || p > hi + step {
            br.end = format!("left the parameter range at {} = {p}", problem.key);
            return Ok(());
        }
        if small {
            br.end = format!(
                "the cycle shrinks back to the equilibrium at {} = {p}",
                problem.key
            );
            return Ok(());
        }
        if x[n] > 10.0 {
            br.end = format!(
                "the period grew past 10 Hopf periods at {} = {p}",
                problem.key
            );
            return Ok(());
        }
    }
    br.end = format!("the step budget of {MAX_POINTS} points was used");
    Ok(())
}
