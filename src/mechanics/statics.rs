//! Static equilibria of a model (force and moment balance, paper section 3) and the
//! initial state a run starts from.

use crate::laws::Friction;
use crate::mechanics::System;
use crate::model::{Model, Start, BODY_DOF, MAX_BODIES, MAX_CONTACTS};
use nalgebra::{DMatrix, DVector};

/// An equilibrium that Newton's method could not reach.
#[derive(Debug, Clone, thiserror::Error)]
#[error("static equilibrium not found: {0}")]
pub struct EquilibriumError(pub String);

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
    let mut q = [0.0; 3 * MAX_BODIES];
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
    let mut engaged = [true; MAX_CONTACTS];
    let tol = 1e-9 * model.pretension;
    let mut seen: Vec<[bool; MAX_CONTACTS]> = Vec::new();
    let mut why = String::new();
    for _pass in 0..=2 * nc {
        seen.push(engaged);
        let eq = newton(&sys, &engaged, start).map_err(|e| diagnose(model, friction, start, e))?;
        let mut l = [0.0; MAX_CONTACTS];
        sys.contact_lengths(&eq.state, &mut l);
        let mut consistent = true;
        for (j, c) in model.contacts.iter().enumerate() {
            if c.spring.switch != crate::laws::Switch::Hard {
                continue;
            }
            let elastic = c.spring.k * (c.spring.free_length - l[j]);
            if engaged[j] && elastic < -tol {
                why += &format!(
                    "engaged, contact `{}` would pull with {:.3e} N; ",
                    c.name, -elastic
                );
                engaged[j] = false;
                consistent = false;
            } else if !engaged[j] && elastic > tol {
                why += &format!(
                    "released, contact `{}` would penetrate by {:.3e} m; ",
                    c.name,
                    elastic / c.spring.k
                );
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
    Err(EquilibriumError(format!(
        "no consistent set of engaged hard contacts ({}the equilibrium sits at a contact switch: use the smooth switch or start = \"reference\")",
        why
    )))
}

/// Explain a failed solve: if the model with every contact held as a linear spring (no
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
    let Ok(eq) = newton(&sys, &[true; MAX_CONTACTS], start) else {
        return e;
    };
    let mut l = [0.0; MAX_CONTACTS];
    sys.contact_lengths(&eq.state, &mut l);
    let pulls: Vec<String> = linear
        .contacts
        .iter()
        .enumerate()
        .filter(|(j, c)| c.spring.k * (c.spring.free_length - l[*j]) < 0.0)
        .map(|(j, c)| {
            format!(
                "contact `{}` pulls with {:.3e} N",
                c.name,
                c.spring.k * (l[j] - c.spring.free_length)
            )
        })
        .collect();
    if pulls.is_empty() {
        return e;
    }
    EquilibriumError(format!(
        "{}; held as plain springs, the contacts balance only if {}: a contact cannot pull, so the pad has no rest position on the disc here",
        e.0,
        pulls.join(" and ")
    ))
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
        let dx = jac.lu().solve(&(-&r)).ok_or_else(|| {
            EquilibriumError(format!("singular stiffness matrix at iteration {it}"))
        })?;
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
        return Err(EquilibriumError(format!(
            "residual {res:.3e} of the pretension after {it} Newton iterations"
        )));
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
