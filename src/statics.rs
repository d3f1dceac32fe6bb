//! Static equilibria of a model (force and moment balance, paper section 3) and the
//! initial state a run starts from.

use crate::laws::Friction;
use crate::model::{Model, Start, BODY_DOF, MAX_BODIES, MAX_CONTACTS};
use crate::ode::System;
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

/// Free coordinates: (body, component) with component 0 = x, 1 = y, 2 = theta.
fn free_coords(model: &Model) -> Vec<(usize, usize)> {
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

/// Residual vector (forces in N, moments in N divided by the lever scale) at state `y`.
fn residual(sys: &System, coords: &[(usize, usize)], y: &[f64], scale: &[f64]) -> DVector<f64> {
    let m = sys.model();
    let mut engaged = [true; MAX_CONTACTS];
    let mut l = [0.0; MAX_CONTACTS];
    sys.contact_lengths(y, &mut l);
    for (j, c) in m.contacts.iter().enumerate() {
        engaged[j] = l[j] < c.spring.free_length;
    }
    let mut q = [0.0; 3 * MAX_BODIES];
    sys.loads(y, &engaged, &mut q);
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
    let mut r = residual(&sys, &coords, &y, &lever);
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
            let d = (residual(&sys, &coords, &yp, &lever) - residual(&sys, &coords, &ym, &lever))
                / (2.0 * h);
            jac.set_column(c, &d);
        }
        let dx = jac.lu().solve(&(-&r)).ok_or_else(|| {
            EquilibriumError(format!("singular stiffness matrix at iteration {it}"))
        })?;
        // Backtrack if the full Newton step makes the residual worse (contact switching).
        let mut lambda = 1.0;
        loop {
            let mut yn = y.clone();
            for (c, &(b, k)) in coords.iter().enumerate() {
                yn[BODY_DOF * b + k] += lambda * dx[c];
            }
            let rn = residual(&sys, &coords, &yn, &lever);
            if norm(&rn) < norm(&r) || lambda < 1e-6 {
                let stalled = norm(&rn) >= norm(&r);
                y = yn;
                r = rn;
                if stalled {
                    it = 60;
                }
                break;
            }
            lambda *= 0.5;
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
