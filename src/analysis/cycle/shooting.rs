//! Periodic orbits of an autonomous ODE by shooting: Newton on the unknowns (y0, T) of
//! `phi(y0, T) = y0`, with y0 held on a Poincare section, the hyperplane through a reference
//! point normal to the vector field there. The monodromy matrix dphi/dy0 comes from the
//! flow's variational equations when it has them, else from central differences of the flow.
//!
//! Everything is solved in scaled variables z = y / s (the flow's [`Flow::scale`]), so a
//! residual of 1e-9 means 1e-9 of each component's own scale.

use nalgebra::{DMatrix, DVector};

/// An autonomous flow map: what shooting needs of an ODE.
pub trait Flow {
    /// State dimension.
    fn dim(&self) -> usize;
    /// The vector field f(y) (dy/dt).
    fn field(&mut self, y: &[f64]) -> Result<Vec<f64>, String>;
    /// The state at time `t` from `y0` at time 0; the error says why the flow cannot go on.
    fn flow(&mut self, y0: &[f64], t: f64) -> Result<Vec<f64>, String>;
    /// The state at `t` with the monodromy dy(t)/dy0, when the flow integrates its
    /// variational equations (`None`: finite differences of [`Flow::flow`] are used).
    fn flow_with_jacobian(
        &mut self,
        _y0: &[f64],
        _t: f64,
    ) -> Option<Result<(Vec<f64>, DMatrix<f64>), String>> {
        None
    }
    /// A typical size of each component (residuals and difference steps are relative to it).
    fn scale(&self) -> Vec<f64>;
}

/// Newton's settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShootOptions {
    /// Converged when the scaled residual |phi(y0, T) - y0|/s (max norm) is below this.
    pub tol: f64,
    pub max_iter: usize,
    /// Central-difference step of the monodromy, relative to each component's scale.
    pub fd_step: f64,
}

impl Default for ShootOptions {
    fn default() -> Self {
        ShootOptions {
            tol: 1e-9,
            max_iter: 40,
            fd_step: 1e-5,
        }
    }
}

/// A periodic orbit found by shooting.
#[derive(Clone, Debug)]
pub struct Orbit {
    /// The start state on the section.
    pub y0: Vec<f64>,
    pub period: f64,
    /// dphi(y0, T)/dy0 (unscaled).
    pub monodromy: DMatrix<f64>,
    /// Final scaled residual |phi(y0, T) - y0|/s.
    pub residual: f64,
    pub iterations: usize,
}

/// Why shooting failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ShootError {
    /// The flow could not be integrated (e.g. the model left the physics).
    #[error("{0}")]
    Flow(String),
    /// Newton did not bring the residual below the tolerance.
    #[error("the shooting did not converge: residual {residual:.3e} (tolerance {tol:.1e}, relative to the orbit's size) after {iterations} Newton iterations")]
    NoConvergence {
        residual: f64,
        tol: f64,
        iterations: usize,
    },
    /// Newton converged to an equilibrium (a fixed point of the flow), not an orbit.
    #[error(
        "the shooting converged to an equilibrium, not a cycle (|f| T = {motion:.1e} of the scale)"
    )]
    Point { motion: f64 },
    /// The Newton matrix is singular (e.g. the orbit is an equilibrium).
    #[error("the shooting matrix is singular (is the orbit a point, or a multiplier 1 double?)")]
    Singular,
}

/// Monodromy of `flow` at (y0, T): from its variational equations, else central differences
/// with steps `fd_step * scale`. Returns phi(y0, T) too.
pub fn monodromy(
    flow: &mut dyn Flow,
    y0: &[f64],
    t: f64,
    fd_step: f64,
) -> Result<(Vec<f64>, DMatrix<f64>), String> {
    if let Some(r) = flow.flow_with_jacobian(y0, t) {
        return r;
    }
    let n = flow.dim();
    let s = flow.scale();
    let end = flow.flow(y0, t)?;
    let mut m = DMatrix::zeros(n, n);
    for j in 0..n {
        let h = fd_step * s[j];
        let mut yp = y0.to_vec();
        let mut ym = y0.to_vec();
        yp[j] += h;
        ym[j] -= h;
        let h2 = yp[j] - ym[j];
        let p = flow.flow(&yp, t)?;
        let q = flow.flow(&ym, t)?;
        for i in 0..n {
            m[(i, j)] = (p[i] - q[i]) / h2;
        }
    }
    Ok((end, m))
}

/// A converged start point whose field moves it less than this (scaled, over a period) is
/// an equilibrium.
const POINT_MOTION: f64 = 1e-6;

/// Step halvings of Newton's line search.
const LINE_SEARCH: usize = 12;

fn max_scaled(r: &[f64], s: &[f64]) -> f64 {
    r.iter()
        .zip(s)
        .map(|(a, b)| (a / b).abs())
        .fold(0.0, f64::max)
}

/// The periodic orbit through the section at `y_ref` (normal to f(y_ref)), by Newton from
/// (`y_ref`, `t_guess`). Each iteration costs one monodromy (2 dim + 1 flows by differences).
pub fn shoot(
    flow: &mut dyn Flow,
    y_ref: &[f64],
    t_guess: f64,
    opt: &ShootOptions,
) -> Result<Orbit, ShootError> {
    let n = flow.dim();
    let s = flow.scale();
    let f_ref = flow.field(y_ref).map_err(ShootError::Flow)?;
    // Section normal in scaled coordinates, unit length.
    let mut g: Vec<f64> = f_ref.iter().zip(&s).map(|(f, s)| f / s).collect();
    let gn = g.iter().map(|v| v * v).sum::<f64>().sqrt();
    if !(gn > 0.0) {
        return Err(ShootError::Singular);
    }
    g.iter_mut().for_each(|v| *v /= gn);
    let (mut y, mut t) = (y_ref.to_vec(), t_guess);
    let mut last = f64::INFINITY;
    let mut last_tol = opt.tol;
    for it in 0..opt.max_iter {
        let (end, m) = monodromy(flow, &y, t, opt.fd_step).map_err(ShootError::Flow)?;
        let r: Vec<f64> = end.iter().zip(&y).map(|(a, b)| a - b).collect();
        let res = max_scaled(&r, &s);
        last = res;
        // The tolerance is relative to the orbit's size (|f| T / 2 pi, scaled) when that is
        // below 1, so a slowly decaying spiral of tiny amplitude is not taken for a cycle.
        let f0 = flow.field(&y).map_err(ShootError::Flow)?;
        let moves = f0
            .iter()
            .zip(&s)
            .map(|(f, s)| (f * t / s).abs())
            .fold(0.0, f64::max);
        last_tol = opt.tol * (moves / std::f64::consts::TAU).min(1.0);
        if res < last_tol {
            // A fixed point of the flow is a solution too: refuse it.
            if moves < POINT_MOTION {
                return Err(ShootError::Point { motion: moves });
            }
            return Ok(Orbit {
                y0: y,
                period: t,
                monodromy: m,
                residual: res,
                iterations: it,
            });
        }
        let f_end = flow.field(&end).map_err(ShootError::Flow)?;
        // Scaled Newton matrix [[S^-1 (M - I) S, S^-1 f(end)], [g^T, 0]].
        let mut a = DMatrix::zeros(n + 1, n + 1);
        let mut b = DVector::zeros(n + 1);
        for i in 0..n {
            for j in 0..n {
                a[(i, j)] = (m[(i, j)] - if i == j { 1.0 } else { 0.0 }) * s[j] / s[i];
            }
            a[(i, n)] = f_end[i] / s[i] * t;
            a[(n, i)] = g[i];
            b[i] = -r[i] / s[i];
        }
        let phase: f64 = (0..n).map(|i| g[i] * (y[i] - y_ref[i]) / s[i]).sum();
        b[n] = -phase;
        let dx = a.lu().solve(&b).ok_or(ShootError::Singular)?;
        // Damped step: the period may not change by more than half of itself, and the step
        // is halved (up to LINE_SEARCH times) while the flow fails or the residual grows.
        let dt_rel = dx[n];
        let mut damp = if dt_rel.abs() > 0.5 {
            0.5 / dt_rel.abs()
        } else {
            1.0
        };
        let mut accepted = None;
        let mut why = String::new();
        for _ in 0..LINE_SEARCH {
            let yt: Vec<f64> = (0..n).map(|i| y[i] + damp * dx[i] * s[i]).collect();
            let tt = t * (1.0 + damp * dt_rel);
            match flow.flow(&yt, tt) {
                Ok(e) => {
                    let rt: Vec<f64> = e.iter().zip(&yt).map(|(a, b)| a - b).collect();
                    if max_scaled(&rt, &s) < res {
                        accepted = Some((yt, tt));
                        break;
                    }
                }
                Err(e) => why = e,
            }
            damp *= 0.5;
        }
        match accepted {
            Some((yt, tt)) => (y, t) = (yt, tt),
            None if !why.is_empty() => return Err(ShootError::Flow(why)),
            None => {
                return Err(ShootError::NoConvergence {
                    residual: res,
                    tol: last_tol,
                    iterations: it + 1,
                })
            }
        }
    }
    Err(ShootError::NoConvergence {
        residual: last,
        tol: last_tol,
        iterations: opt.max_iter,
    })
}

/// First return time to the section through `y_ref` (normal `f_ref`, crossed in the same
/// direction) in sampled states `(t, y)` starting at `y_ref`, by linear interpolation between
/// the samples that bracket it; `None` when the samples never return.
pub fn return_time(samples: &[(f64, Vec<f64>)], y_ref: &[f64], f_ref: &[f64]) -> Option<f64> {
    let side = |y: &[f64]| -> f64 {
        y.iter()
            .zip(y_ref)
            .zip(f_ref)
            .map(|((a, b), f)| (a - b) * f)
            .sum()
    };
    // Skip the start: wait until the trajectory has left to the negative side.
    let mut armed = false;
    let mut prev: Option<(f64, f64)> = None;
    for (t, y) in samples {
        let d = side(y);
        if d < 0.0 {
            armed = true;
        }
        if let Some((tp, dp)) = prev {
            if armed && dp < 0.0 && d >= 0.0 {
                return Some(tp + (t - tp) * (-dp) / (d - dp));
            }
        }
        prev = Some((*t, d));
    }
    None
}
