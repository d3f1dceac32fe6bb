//! Static equilibria of a model (force and moment balance, paper section 3) and the
//! initial state a run starts from.

use crate::laws::Friction;
use crate::mechanics::System;
use crate::model::{Model, Start, BODY_DOF};
use crate::text::readable;
use nalgebra::{DMatrix, DVector};

/// An equilibrium that could not be found, with what was seen on the way.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EquilibriumError {
    /// Newton's method stalled with this residual (relative to the pretension).
    #[error("static equilibrium not found: residual {} of the pretension after {iterations} Newton iterations", readable(*.residual))]
    Residual { residual: f64, iterations: usize },
    /// The stiffness matrix was singular at a Newton iteration.
    #[error("static equilibrium not found: singular stiffness matrix at iteration {iteration}")]
    Singular { iteration: usize },
    /// No set of engaged hard contacts is consistent with its own equilibrium.
    #[error("static equilibrium not found: no consistent set of engaged hard contacts ({}): the equilibrium sits at a contact switch; use the smooth switch or start = \"reference\"", .changes.iter().map(|c| c.to_string()).collect::<Vec<_>>().join("; "))]
    ActiveSet { changes: Vec<ActiveSetChange> },
    /// Held as plain springs, some contacts would have to pull: no rest position on the disc.
    #[error("{cause}; held as plain springs, the contacts balance only if {}: a contact cannot pull, so the pad has no rest position on the disc here", .pulls.iter().map(|(c, f)| format!("contact `{c}` pulls with {} N", readable(*f))).collect::<Vec<_>>().join(" and "))]
    ContactsPull {
        cause: Box<EquilibriumError>,
        /// Contact name and the pull (N) it would need.
        pulls: Vec<(String, f64)>,
    },
    /// Direct Newton failed, and so did continuation in mu from the frictionless state: the
    /// equilibrium branch ends (a fold) between `reached` and `failed_at`, short of `target`.
    #[error("{direct}; continuation from mu = 0 followed the equilibrium up to mu = {} and found none beyond (a fold, at {}% of the scene's mu = {}): {cause}", readable(*.reached), readable(100.0 * *.reached / *.target), readable(*.target))]
    Continuation {
        direct: Box<EquilibriumError>,
        reached: f64,
        failed_at: f64,
        target: f64,
        cause: Box<EquilibriumError>,
    },
}

/// One change of the hard-contact active set that made it inconsistent.
#[derive(Debug, Clone, PartialEq)]
pub enum ActiveSetChange {
    /// Engaged, the contact would pull with this force (N).
    Pulls { contact: String, force: f64 },
    /// Released, the contact would penetrate by this depth (m).
    Penetrates { contact: String, depth: f64 },
}

impl std::fmt::Display for ActiveSetChange {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ActiveSetChange::Pulls { contact, force } => write!(
                f,
                "engaged, contact `{contact}` would pull with {} N",
                readable(*force)
            ),
            ActiveSetChange::Penetrates { contact, depth } => write!(
                f,
                "released, contact `{contact}` would penetrate by {} m",
                readable(*depth)
            ),
        }
    }
}

/// Result of an equilibrium solve: the state (at rest) and the largest force or moment
/// residual relative to the pretension (moments divided by the body's half diagonal).
#[derive(Clone, Debug)]
pub struct Equilibrium {
    pub state: Vec<f64>,
    pub residual: f64,
    pub iterations: usize,
}

/// Free coordinates: (body, component) with component 0 = x, 1 = y, 2 = theta; locked
/// rotations dropped.
pub fn free_coords(model: &Model) -> Vec<(usize, usize)> {
    let mut v = Vec::new();
    for (b, body) in model.bodies.iter().enumerate() {
        v.push((b, 0));
        v.push((b, 1));
        if !body.locked_rotation {
            v.push((b, 2));
        }
    }
    v
}

/// Residual vector (forces in N, moments in N divided by the lever scale) at state `y`, hard
/// contacts frozen at `engaged` so that the residual is smooth for Newton.
fn residual(
    sys: &System,
    coords: &[(usize, usize)],
    y: &[f64],
    scale: &[f64],
    engaged: &[bool],
) -> DVector<f64> {
    let mut q = vec![0.0; 3 * sys.model().bodies.len()];
    sys.loads(y, engaged, &mut q);
    DVector::from_iterator(
        coords.len(),
        coords
            .iter()
            .zip(scale)
            .map(|(&(b, k), s)| q[3 * b + k] / s),
    )
}

/// Static equilibrium of `model` at rest, with `friction` acting (slip speed V), by Newton's
/// method from the reference configuration with a central-difference Jacobian.
///
/// Hard contact switches are handled by an active set: Newton solves with the set of engaged
/// contacts frozen (all engaged first); a contact in tension is then released, a released one
/// that penetrates is engaged, and the solve repeats until the set is consistent.
pub fn equilibrium(model: &Model, friction: Friction) -> Result<Equilibrium, EquilibriumError> {
    equilibrium_from(model, friction, &model.reference_state())
}

/// As [`equilibrium`], with Newton started from the state `start` (e.g. the equilibrium at a
/// nearby friction coefficient, for continuation).
pub fn equilibrium_from(
    model: &Model,
    friction: Friction,
    start: &[f64],
) -> Result<Equilibrium, EquilibriumError> {
    let sys = System::with_friction(model, friction);
    let nc = model.contacts.len();
    let mut engaged = vec![true; nc];
    let tol = 1e-9 * model.pretension;
    let mut seen: Vec<Vec<bool>> = Vec::new();
    let mut changes = Vec::new();
    let mut gaps = vec![None; nc];
    let mut held = vec![0.0; nc];
    for _pass in 0..=2 * nc {
        seen.push(engaged.clone());
        let eq = newton(&sys, &engaged, start).map_err(|e| diagnose(model, friction, start, e))?;
        sys.contact_gaps(&eq.state, &mut gaps);
        // The normal force each contact would carry engaged (k (L - l) for the paper's law).
        sys.contact_forces(&eq.state, &vec![true; nc], &mut held);
        let mut consistent = true;
        for (j, c) in model.contacts.iter().enumerate() {
            let Some(gap) = gaps[j] else { continue };
            if engaged[j] && held[j] < -tol {
                changes.push(ActiveSetChange::Pulls {
                    contact: c.name.clone(),
                    force: -held[j],
                });
                engaged[j] = false;
                consistent = false;
            } else if !engaged[j] && held[j] > tol {
                changes.push(ActiveSetChange::Penetrates {
                    contact: c.name.clone(),
                    depth: -gap,
                });
                engaged[j] = true;
                consistent = false;
            }
        }
        if consistent {
            return Ok(eq);
        }
        if seen.contains(&engaged) {
            break;
        }
    }
    Err(EquilibriumError::ActiveSet { changes })
}

/// Explain a failed solve: if the model with every paper contact held as a linear spring (no
/// switch) has an equilibrium in which some contact pulls, no equilibrium with contact loss
/// exists (the smooth switch can pull at most about 0.14 k/sigma).
fn diagnose(
    model: &Model,
    friction: Friction,
    start: &[f64],
    e: EquilibriumError,
) -> EquilibriumError {
    let mut linear = model.clone();
    for c in &mut linear.contacts {
        c.spring.switch = crate::laws::Switch::Hard;
    }
    let sys = System::with_friction(&linear, friction);
    let nc = model.contacts.len();
    let all = vec![true; nc];
    let Ok(eq) = newton(&sys, &all, start) else {
        return e;
    };
    let mut n = vec![0.0; nc];
    sys.contact_forces(&eq.state, &all, &mut n);
    let pulls: Vec<(String, f64)> = linear
        .contacts
        .iter()
        .enumerate()
        .filter(|&(j, _)| n[j] < 0.0)
        .map(|(j, c)| (c.name.clone(), -n[j]))
        .collect();
    if pulls.is_empty() {
        return e;
    }
    EquilibriumError::ContactsPull {
        cause: Box::new(e),
        pulls,
    }
}

/// Newton's method from `start` with the hard contacts frozen at `engaged`.
fn newton(sys: &System, engaged: &[bool], start: &[f64]) -> Result<Equilibrium, EquilibriumError> {
    let model = sys.model();
    let coords = free_coords(model);
    let lever: Vec<f64> = coords
        .iter()
        .map(|&(b, k)| {
            let body = &model.bodies[b];
            if k == 2 {
                body.half_width.hypot(body.half_height)
            } else {
                1.0
            }
        })
        .collect();
    let mut y = start.to_vec();
    let p0 = model.pretension;
    let norm = |r: &DVector<f64>| r.amax() / p0;
    let mut r = residual(sys, &coords, &y, &lever, engaged);
    let mut it = 0;
    while norm(&r) > 1e-13 && it < 60 {
        it += 1;
        let n = coords.len();
        let mut jac = DMatrix::zeros(n, n);
        for (c, &(b, k)) in coords.iter().enumerate() {
            let h = if k == 2 { 1e-8 } else { 1e-9 };
            let i = BODY_DOF * b + k;
            let mut yp = y.clone();
            yp[i] += h;
            let mut ym = y.clone();
            ym[i] -= h;
            let d = (residual(sys, &coords, &yp, &lever, engaged)
                - residual(sys, &coords, &ym, &lever, engaged))
                / (2.0 * h);
            jac.set_column(c, &d);
        }
        let dx = jac
            .lu()
            .solve(&(-&r))
            .ok_or(EquilibriumError::Singular { iteration: it })?;
        // Backtrack if the full Newton step makes the residual worse (contact switching);
        // stop when no step improves it (the round-off floor, about 1e-13 P0).
        let mut lambda = 1.0;
        let mut improved = false;
        while lambda >= 1e-6 {
            let mut yn = y.clone();
            for (c, &(b, k)) in coords.iter().enumerate() {
                yn[BODY_DOF * b + k] += lambda * dx[c];
            }
            let rn = residual(sys, &coords, &yn, &lever, engaged);
            if norm(&rn) < norm(&r) {
                y = yn;
                r = rn;
                improved = true;
                break;
            }
            lambda *= 0.5;
        }
        if !improved {
            break;
        }
    }
    let res = norm(&r);
    if !(res < 1e-9) {
        return Err(EquilibriumError::Residual {
            residual: res,
            iterations: it,
        });
    }
    Ok(Equilibrium {
        state: y,
        residual: res,
        iterations: it,
    })
}

/// The state a run of `model` starts from (its `initial` settings), at rest plus perturbation.
pub fn initial_state(model: &Model) -> Result<Vec<f64>, EquilibriumError> {
    let mut y = match model.initial.start {
        Start::Reference => model.reference_state(),
        Start::FrictionlessEquilibrium => equilibrium(model, model.friction.off())?.state,
        Start::Equilibrium => equilibrium(model, model.friction)?.state,
    };
    for (b, body) in model.bodies.iter().enumerate() {
        for k in 0..BODY_DOF {
            if body.locked_rotation && (k == 2 || k == 5) {
                continue;
            }
            y[BODY_DOF * b + k] += model.initial.perturbation[k];
        }
    }
    Ok(y)
}
