//! Absolute tolerances per state component: each state's natural size, and the floor below
//! which an embedded pair's error estimate is the rounding noise of the force sums.
//!
//! Natural sizes: positions by the smallest contact compression `d0 = P0/k`, angles by
//! `d0` over the body's half-width, velocities by those times the highest natural
//! frequency `omega` ([`super::limits::highest_frequency`]).
//!
//! Floor: a force term of a spring is `k (L - L0)` with `L` computed from coordinates of the
//! size of the spring, so each acceleration carries a rounding noise of about
//! `delta_a = eps sum_j |J_ij| (|y_j| + l)` (J the exact state Jacobian, `l` the largest
//! length in the model). At the step `h` the tolerance asks for, `h omega ~ rtol^(1/p)` for
//! a method of order p, the error estimate of a velocity carries about `w h delta_a` of
//! noise and that of a position `w h^2 delta_a`, with `w` = [`ESTIMATE_WEIGHT`] the size of
//! the estimate's stage weights: an absolute tolerance below these lets the controller chase
//! rounding noise instead of accuracy. The floor is an estimate; on case 3 (DOP853, rtol
//! 1e-9, scalar atol; tests/tolerance.rs) it marks the knee: from 100 times the floor down
//! to it the force error halves for 1.29x the evaluations, from the floor to a tenth of it
//! the cost grows 2.1x for an error 3 % smaller, to a hundredth 7.2x.

use super::System;
use crate::model::{Model, BODY_DOF};
use crate::settings::{Atol, Method, SolverSettings};

/// Weight of the stage noise in an embedded error estimate: the 2-norm of Dormand-Prince
/// 5(4)'s error weights e_j is 0.08.
pub const ESTIMATE_WEIGHT: f64 = 0.1;

/// Each state component's natural size at `y` (6 per body: x, y, theta, vx, vy, omega).
pub fn natural_sizes(model: &Model, y: &[f64]) -> Vec<f64> {
    sizes(model, frequency(model, y))
}

/// [`natural_sizes`] with the highest natural frequency `omega` given.
fn sizes(model: &Model, omega: f64) -> Vec<f64> {
    let d0 = compression(model);
    let mut s = Vec::with_capacity(model.state_len());
    for b in &model.bodies {
        let pos = [d0, d0, d0 / b.half_width];
        s.extend_from_slice(&pos);
        s.extend(pos.iter().map(|p| p * omega));
    }
    s
}

/// The rounding floor of each component's absolute tolerance at `y`, for a method of
/// `order` at relative tolerance `rtol` (module docs).
pub fn rounding_floor(model: &Model, y: &[f64], rtol: f64, order: f64) -> Vec<f64> {
    floor(model, y, rtol, order, frequency(model, y))
}

/// [`rounding_floor`] with the highest natural frequency `omega` given.
fn floor(model: &Model, y: &[f64], rtol: f64, order: f64, omega: f64) -> Vec<f64> {
    let n = model.state_len();
    let sys = System::new(model);
    let engaged: Vec<bool> = sys.engaged(y);
    let jac = sys.jacobian(y, &engaged);
    let l = longest(model);
    let size: Vec<f64> = (0..n)
        .map(|j| y[j].abs() + if j % BODY_DOF < 3 { l } else { 0.0 })
        .collect();
    let h = rtol.powf(1.0 / order) / omega;
    let mut floor = vec![0.0; n];
    for b in 0..model.bodies.len() {
        for c in 0..3 {
            let i = BODY_DOF * b + 3 + c;
            let noise: f64 = (0..n).map(|j| jac[(i, j)].abs() * size[j]).sum::<f64>();
            let da = ESTIMATE_WEIGHT * f64::EPSILON * noise;
            floor[i] = h * da;
            floor[i - 3] = h * h * da;
        }
    }
    floor
}

/// The absolute tolerance of each component a run integrates with: the scalar for every
/// component, or the natural sizes times the factor and at least the rounding floor.
pub fn absolute_tolerances(model: &Model, y: &[f64], atol: Atol, rtol: f64, m: Method) -> Vec<f64> {
    match atol {
        Atol::Scalar(a) => vec![a; model.state_len()],
        Atol::Natural(c) => {
            // One frequency (an eigenproblem) for both.
            let omega = frequency(model, y);
            let floor = floor(model, y, rtol, order(m), omega);
            sizes(model, omega)
                .iter()
                .zip(&floor)
                .map(|(s, f)| (c * s).max(*f))
                .collect()
        }
    }
}

/// The warning for a scalar `atol` below the rounding floor of some components (naming
/// each and its floor), for the ODE's adaptive methods; `None` otherwise.
pub fn floor_warning(model: &Model, y: &[f64], solver: &SolverSettings) -> Option<String> {
    let Atol::Scalar(a) = solver.atol else {
        return None;
    };
    if solver.method == Method::Rk4 {
        return None;
    }
    let r = crate::text::readable;
    let floor = rounding_floor(model, y, solver.rtol, order(solver.method));
    let names = model.columns();
    let units = ["m", "m", "rad", "m/s", "m/s", "rad/s"];
    let below: Vec<String> = (0..floor.len())
        .filter(|&i| a < floor[i])
        .map(|i| format!("`{}` {} {}", names[i + 1], r(floor[i]), units[i % BODY_DOF]))
        .collect();
    (!below.is_empty()).then(|| {
        format!(
            "solver.atol = {} is below the estimated rounding floor at rtol {} of {}, where \
             the steps can follow the rounding noise of the force sums instead of accuracy \
             (costing evaluations, buying none); omit solver.atol (per-state tolerances) or \
             raise it",
            r(a),
            r(solver.rtol),
            below.join(", ")
        )
    })
}

/// One absolute tolerance standing for `atol` where a single number is needed: the scalar,
/// or the factor times the smallest natural size of a position or an angle.
pub fn scalar(model: &Model, atol: Atol) -> f64 {
    match atol {
        Atol::Scalar(a) => a,
        Atol::Natural(c) => {
            let w = model.bodies.iter().map(|b| b.half_width).fold(1.0, f64::max);
            c * compression(model) / w
        }
    }
}

/// Order of the method's error control (the exponent of the floor's step estimate).
pub fn order(m: Method) -> f64 {
    match m {
        Method::Dop853 => 8.0,
        Method::Dopri5 | Method::Rk4 => 5.0,
    }
}

/// The smallest contact compression P0/k, or without contacts a thousandth of the smallest
/// body half-extent.
fn compression(model: &Model) -> f64 {
    let d0 = model.contact_compression();
    if d0.is_finite() && d0 > 0.0 {
        return d0;
    }
    1e-3 * model
        .bodies
        .iter()
        .map(|b| b.half_width.min(b.half_height))
        .fold(f64::INFINITY, f64::min)
}

/// The highest natural frequency at `y`, rad/s; 1 rad/s for a model with no stiffness.
fn frequency(model: &Model, y: &[f64]) -> f64 {
    let w = super::limits::highest_frequency(model, y, true);
    if w.is_finite() && w > 0.0 {
        w
    } else {
        1.0
    }
}

/// The largest length in the model: springs' free lengths and bodies' half-extents.
fn longest(model: &Model) -> f64 {
    let springs = model.springs.iter().map(|s| s.free_length);
    let contacts = model.contacts.iter().map(|c| c.spring.free_length);
    let bodies = model.bodies.iter().map(|b| b.half_width.max(b.half_height));
    springs.chain(contacts).chain(bodies).fold(0.0, f64::max)
}
