//! The limit-cycle branch from a Hopf point, by pseudo-arclength continuation of the
//! shooting problem in (y0, T, param): `phi_p(y0, T) = y0`, y0 on the Poincare section
//! through the previous point (normal to the field there), and the arclength condition
//! `t . (x - x_pred) = 0` with t the branch tangent. Unknowns are scaled (state by the
//! Hopf model's flow scale, T by the Hopf period, the parameter by the grid's width), so a
//! step ds moves a comparable distance in each. The corrector is a chord Newton on the
//! Jacobian of the last converged point, iterated until its update stops shrinking; every
//! converged point gets a fresh Jacobian by central differences, which gives the next
//! tangent and a bound on its parameter error, and a monodromy by variational equations
//! for its Floquet stability. Folds, grazing
//! and stick onset are located between the points that bracket them (`events`).

mod branch;
mod events;
pub mod minima;

pub use branch::{CycleBranch, CyclePoint, Verdict};
pub use events::{Crossing, Fold};

use events::Pending;
use minima::{period_minima, Minima};
use super::{equilibrium_state, Hopf, Problem};
use crate::analysis::cycle::{floquet, floquet_bounded, model_flow, Flow, ModelFlow, PeriodObserver, PeriodStats};
use crate::analysis::stability::Analysis;
use nalgebra::{DMatrix, DVector};

/// Scaled amplitude of the first cycle (of the flow scale, P0/k for positions).
pub const FIRST_AMPLITUDE: f64 = 0.05;
/// Arclength steps (scaled): first, largest, smallest before the branch is given up.
pub const DS_FIRST: f64 = 0.05;
pub const DS_MAX: f64 = 0.4;
pub const DS_MIN: f64 = 1e-4;
/// Most points on one branch.
pub const MAX_POINTS: usize = 300;
/// Newton tolerance on the scaled residual.
pub const TOL: f64 = 1e-8;
/// Newton stops when its scaled update is below this, or (with the residual below [`TOL`])
/// when the update no longer shrinks: the integration's noise is reached.
pub const UPDATE_TOL: f64 = 1e-11;
/// Central-difference step (relative to each unknown's scale).
pub const FD_STEP: f64 = 1e-5;
/// The looser integration (this factor on rtol and atol) whose difference from the
/// shooting's own bounds its integration error.
const LOOSE: f64 = 10.0;
const MAX_CHORD: usize = 30;
const MAX_NEWTON: usize = 20;
/// See [`CycleBranch::param_resolution`]: ten parameter difference steps.
pub const RESOLUTION: f64 = 10.0 * FD_STEP;
/// Samples per period of each point's statistics.
const SAMPLES: usize = 1000;

/// The continuation's scaled problem.
pub(super) struct Cont<'a> {
    problem: &'a Problem,
    /// Locked state components (and the Hopf equilibrium).
    base: Vec<f64>,
    pub n: usize,
    s: Vec<f64>,
    t_s: f64,
    pub p_s: f64,
    omega: f64,
    /// Contact names (model order) and the disc speed, m/s.
    names: Vec<String>,
    disc_speed: f64,
}

/// A converged point in scaled unknowns, with what the next step needs.
#[derive(Clone)]
pub(super) struct Node {
    pub x: Vec<f64>,
    j: DMatrix<f64>,
    g: Vec<f64>,
    /// Unit tangent, oriented along the previous one.
    pub t: DVector<f64>,
}

impl Cont<'_> {
    pub(super) fn contact_names(&self) -> Vec<String> {
        self.names.clone()
    }

    pub(super) fn disc_speed(&self) -> f64 {
        self.disc_speed
    }

    fn flow_with(&self, p: f64, loose: f64) -> Result<ModelFlow, String> {
        let scene = self.problem.scene(p).map_err(|e| e.to_string())?;
        let st = crate::simulation::scene_settings(&scene);
        let mut set = model_flow::shooting_settings(&scene.model, &st);
        set.solver.rtol *= loose;
        set.solver.atol = set.solver.atol.scaled(loose);
        Ok(ModelFlow::new(scene.model, set, &self.base, self.omega))
    }

    fn flow_at(&self, p: f64) -> Result<ModelFlow, String> {
        self.flow_with(p, 1.0)
    }

    fn unscale(&self, x: &[f64]) -> (Vec<f64>, f64, f64) {
        let y = (0..self.n).map(|i| x[i] * self.s[i]).collect();
        (y, x[self.n] * self.t_s, x[self.n + 1] * self.p_s)
    }

    /// Scaled residual (phi - y)/s at x, with the flow's integration tolerances times `loose`.
    fn residual_with(&self, x: &[f64], loose: f64) -> Result<Vec<f64>, String> {
        let (y, t, p) = self.unscale(x);
        if !(t > 0.0) {
            return Err(format!("the period went to {t} s"));
        }
        let e = self.flow_with(p, loose)?.flow(&y, t)?;
        Ok((0..self.n).map(|i| (e[i] - y[i]) / self.s[i]).collect())
    }

    fn residual(&self, x: &[f64]) -> Result<Vec<f64>, String> {
        self.residual_with(x, 1.0)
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

    /// dR/dx (n x n+2) by central differences of the residual's own runs (the variational
    /// monodromy of the hybrid flow differs from them at the integration's error, which the
    /// nearly singular parameter direction near a Hopf point amplifies), and that monodromy.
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

    /// The node at the converged `x`: its Jacobian, section normal and the tangent (the null
    /// vector of dR with the section row, oriented by the row `orient`), and its record;
    /// `update` bounds the distance left to the solution in the parameter (scaled).
    fn node(
        &self,
        x: Vec<f64>,
        orient: &[f64],
        update: f64,
    ) -> Result<(Node, CyclePoint), String> {
        let n = self.n;
        let (j, m) = self.jacobian(&x)?;
        let g = self.normal(&x)?;
        let mut e = DVector::zeros(n + 2);
        e[n + 1] = 1.0;
        let mut t = solve(bordered(&j, &[pad(&g), orient.to_vec()]), e.clone())?;
        t /= t.norm();
        // The parameter's sensitivity to residual errors: row n+1 of the bordered inverse.
        let a = bordered(&j, &[pad(&g), t.iter().copied().collect()]);
        let w = solve(a.transpose(), e)?;
        let tight = self.residual(&x)?;
        let loose = self.residual_with(&x, LOOSE)?;
        let noise: f64 = (0..n)
            .map(|i| w[i].abs() * (tight[i].abs() + (loose[i] - tight[i]).abs()))
            .sum();
        let param_error = self.p_s * (noise + update.abs());
        let point = self.record(&x, &m, param_error)?;
        Ok((Node { x, j, g, t }, point))
    }

    /// The point's record (stability from `m`, statistics and minima from more runs).
    fn record(&self, x: &[f64], m: &DMatrix<f64>, param_error: f64) -> Result<CyclePoint, String> {
        let (y, t, p) = self.unscale(x);
        let fl = self.flow_at(p)?;
        // Stability from the variational monodromy (with its own error bound) where the
        // hybrid flow takes the model, else from the differences' `m`.
        let mut exact = fl.clone().with_saltation(None);
        let (_, mv) = crate::analysis::cycle::shooting::monodromy(&mut exact, &y, t, FD_STEP)?;
        let fq = match exact.moduli_error(&y, t, &mv) {
            Some(e) => floquet_bounded(&mv, e?)?,
            None => floquet(m)?,
        };
        let dt = t / SAMPLES as f64;
        let mut obs = PeriodObserver::new(&fl, t - 0.5 * dt);
        let stats = fl.observe(&y, t, dt, &mut obs).ok().map(|_| obs.finish());
        Ok(CyclePoint {
            param: p,
            period: t,
            stable: fq.stable,
            neutral: fq.neutral,
            max_multiplier: fq.max_nontrivial,
            multiplier_tolerance: fq.tolerance,
            trivial_error: fq.trivial_error,
            param_error,
            stats,
            minima: period_minima(&fl, &y, t).ok(),
        })
    }

    /// The point at arclength `ds` from `from` along its tangent: chord Newton on `from`'s
    /// Jacobian, then its node.
    pub(super) fn point_at(&self, from: &Node, ds: f64) -> Result<(Node, CyclePoint), String> {
        let n = self.n;
        let t: Vec<f64> = from.t.iter().copied().collect();
        let pred: Vec<f64> = (0..n + 2).map(|i| from.x[i] + ds * t[i]).collect();
        let lu = bordered(&from.j, &[pad(&from.g), t.clone()]).lu();
        let mut xn = pred.clone();
        let mut prev = f64::INFINITY;
        for k in 0..MAX_CHORD {
            let r = self.residual(&xn)?;
            let phase: f64 = (0..n).map(|i| from.g[i] * (xn[i] - from.x[i])).sum();
            let arc: f64 = (0..n + 2).map(|i| t[i] * (xn[i] - pred[i])).sum();
            let mut b = DVector::from_iterator(n + 2, r.iter().map(|v| -v).chain([0.0, 0.0]));
            b[n] = -phase;
            b[n + 1] = -arc;
            let dx = lu.solve(&b).ok_or("singular continuation matrix")?;
            for (xi, d) in xn.iter_mut().zip(dx.iter()) {
                *xi += d;
            }
            let step = dx.amax();
            let res = max_abs(&r);
            if let Some(f) = converged(res, step, prev) {
                return self.node(xn, &t, f * dx[n + 1]);
            }
            if k + 1 == MAX_CHORD && res < TOL && step < TOL.sqrt() {
                // Slow but small: the remaining distance bounded as for a rate of 0.9.
                return self.node(xn, &t, 10.0 * dx[n + 1]);
            }
            prev = step;
        }
        Err(format!(
            "the corrector did not converge in {MAX_CHORD} iterations"
        ))
    }
}

/// Newton has converged when the residual is below [`TOL`] and the update below
/// [`UPDATE_TOL`], or below sqrt(TOL) and no longer shrinking by a tenth (the integration's
/// noise is reached); the factor on the last update that bounds the distance left to the
/// solution, if so.
fn converged(res: f64, step: f64, prev: f64) -> Option<f64> {
    if !(res < TOL && step < TOL.sqrt()) {
        return None;
    }
    let rate = step / prev;
    if step < UPDATE_TOL {
        Some(2.0)
    } else if rate >= 1.0 {
        Some(2.0)
    } else if rate > 0.9 {
        // Geometric convergence at this rate leaves rate / (1 - rate) updates.
        Some((rate / (1.0 - rate)).min(100.0))
    } else {
        None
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
        grazing: Vec::new(),
        stick_onset: Vec::new(),
        end: String::new(),
        unresolved: None,
    };
    if let Err(e) = follow(problem, h, an, &mut branch) {
        branch.end = e;
    }
    events::check_consistency(&mut branch, h);
    branch
}

/// The first cycle near the Hopf point: the critical eigenvector's real part at
/// [`FIRST_AMPLITUDE`] on the Hopf equilibrium, solved by Newton with that amplitude held.
fn first_cycle(
    c: &Cont,
    h: &Hopf,
    an: &Analysis,
    eq: &Analysis,
    template: &ModelFlow,
) -> Result<(Node, CyclePoint), String> {
    let n = c.n;
    let nq = n / 2;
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
    let y_h = template.reduce(&c.base);
    let mut a = vec![0.0; n];
    for i in 0..nq {
        let [re, im] = mode.shape[i];
        a[i] = re / c.s[i];
        a[nq + i] = -c.omega * im / c.s[nq + i];
    }
    let an_norm = a.iter().map(|v| v * v).sum::<f64>().sqrt();
    a.iter_mut().for_each(|v| *v /= an_norm);
    let z_h: Vec<f64> = (0..n).map(|i| y_h[i] / c.s[i]).collect();
    let mut x: Vec<f64> = (0..n).map(|i| z_h[i] + FIRST_AMPLITUDE * a[i]).collect();
    x.extend([1.0, h.param / c.p_s]);
    let g0 = c.normal(&x)?;
    let x_guess = x.clone();
    let mut last_res = f64::INFINITY;
    let mut prev = f64::INFINITY;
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
        let step = dx.amax();
        if let Some(f) = converged(last_res, step, prev) {
            return c.node(x, &pad(&a), f * dx[n + 1]);
        }
        prev = step;
    }
    Err(format!(
        "no first cycle near the Hopf point: residual {last_res:.2e}"
    ))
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
    let (lo, hi) = problem.bounds();
    let step = if problem.values.len() > 1 {
        (hi - lo) / (problem.values.len() - 1) as f64
    } else {
        0.0
    };
    let c = Cont {
        problem,
        base: base.clone(),
        n: template.dim(),
        s: template.scale(),
        t_s: 1.0 / h.frequency_hz,
        p_s: (hi - lo).max(h.param.abs() * 1e-3).max(1e-12),
        omega,
        names: model.contacts.iter().map(|k| k.name.clone()).collect(),
        disc_speed: model.disc_speed,
    };
    let n = c.n;
    br.param_resolution = RESOLUTION * c.p_s;
    let (mut node, first) = first_cycle(&c, h, an, &eq, &template)?;
    br.points.push(first);
    let mut pending: Option<Pending> = None;
    let mut ds = DS_FIRST;
    while br.points.len() < MAX_POINTS {
        let (next, point) = match c.point_at(&node, ds) {
            Ok(v) => v,
            Err(why) => {
                ds *= 0.5;
                if ds < DS_MIN {
                    let last = br.points.last().expect("the first point").clone();
                    let stop = events::stick_at_end(&c, &node, &last, br, &why, 2.0 * ds);
                    br.end = stop.unwrap_or_else(|| {
                        format!(
                            "{why} at step ds = {ds:.1e} after param = {}",
                            node.x[n + 1] * c.p_s
                        )
                    });
                    events::close_pending(&mut pending, br);
                    return Ok(());
                }
                continue;
            }
        };
        let prev = br.points.last().expect("the first point").clone();
        events::between(&c, &node, &prev, &next, &point, ds, br, &mut pending);
        let p = point.param;
        let small = point.stats.as_ref().is_some_and(|s| {
            s.contacts
                .iter()
                .all(|(_, c)| c.pp < 1e-3 * FIRST_AMPLITUDE)
        });
        br.points.push(point);
        node = next;
        ds = (ds * 1.5).min(DS_MAX);
        let end = if p < lo - step || p > hi + step {
            Some(format!("left the parameter range at {} = {p}", problem.key))
        } else if small {
            Some(format!(
                "the cycle shrinks back to the equilibrium at {} = {p}",
                problem.key
            ))
        } else if node.x[n] > 10.0 {
            Some(format!(
                "the period grew past 10 Hopf periods at {} = {p}",
                problem.key
            ))
        } else {
            None
        };
        if let Some(end) = end {
            br.end = end;
            events::close_pending(&mut pending, br);
            return Ok(());
        }
    }
    br.end = format!("the step budget of {MAX_POINTS} points was used");
    events::close_pending(&mut pending, br);
    Ok(())
}
