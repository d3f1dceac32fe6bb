//! Onsets are located on `linearise`'s Jacobian, which is exact (the mechanics' dual-number
//! Jacobian through the element laws, `matrix_error` zero for the built-in laws). This file
//! keeps the difference Jacobian it is checked against ([`richardson`]): central differences of [`System::derivative`] at steps h, 2h and 4h,
//! Richardson-extrapolated to (4 J_h - J_2h) / 3 and (4 J_2h - J_4h) / 3, whose difference
//! bounds the first's error. Its steps are 1e-2 of the contact length scale P0/k (1 um in
//! the paper's set); the stability analysis' former steps, 1 nm, left a rounding error of
//! about 1e-9 of the Jacobian, which moved a Hopf point by ~5e-6 in mu.

use crate::analysis::cycle::model_flow::length_scale;
use crate::analysis::stability::Linearisation;
use crate::laws::Friction;
use crate::mechanics::System;
use crate::model::{Model, BODY_DOF};
use nalgebra::DMatrix;

/// Step of the velocity columns, m/s (rad/s): the dashpot forces are linear in the velocities
/// and a friction curve varies over the disc speed, far above it.
const VELOCITY_STEP: f64 = 1e-4;

fn central(sys: &System, lin: &Linearisation, engaged: &[bool], steps: &[f64]) -> DMatrix<f64> {
    let coords = &lin.coords;
    let n = coords.len();
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    for i in 0..n {
        a[(i, n + i)] = 1.0;
    }
    let mut dp = vec![0.0; lin.state.len()];
    let mut dm = vec![0.0; lin.state.len()];
    for j in 0..2 * n {
        let (b, k) = coords[j % n];
        let idx = BODY_DOF * b + k + if j >= n { 3 } else { 0 };
        let (mut yp, mut ym) = (lin.state.clone(), lin.state.clone());
        yp[idx] += steps[j];
        ym[idx] -= steps[j];
        let h2 = yp[idx] - ym[idx];
        sys.derivative(&yp, engaged, &mut dp);
        sys.derivative(&ym, engaged, &mut dm);
        for (i, &(bi, ki)) in coords.iter().enumerate() {
            let r = BODY_DOF * bi + 3 + ki;
            a[(n + i, j)] = (dp[r] - dm[r]) / h2;
        }
    }
    a
}

/// `lin` with `matrix` the Richardson estimate (4 J_h - J_2h) / 3 and `matrix_error` its
/// difference from (4 J_2h - J_4h) / 3 (see the module doc): the difference Jacobian the
/// exact one is checked against.
pub fn richardson(model: &Model, friction: Friction, mut lin: Linearisation) -> Linearisation {
    let sys = System::with_friction(model, friction);
    let engaged = sys.engaged(&lin.state); // hard switches frozen as the statics decide them
    let l = 1e-2 * length_scale(model);
    let n = lin.coords.len();
    let base: Vec<f64> = (0..2 * n)
        .map(|j| {
            let (b, k) = lin.coords[j % n];
            if j >= n {
                VELOCITY_STEP
            } else if k == 2 {
                l / model.bodies[b].half_width.max(model.bodies[b].half_height).max(1e-3)
            } else {
                l
            }
        })
        .collect();
    let at = |f: f64| {
        let s: Vec<f64> = base.iter().map(|h| h * f).collect();
        central(&sys, &lin, &engaged, &s)
    };
    let (j1, j2, j4) = (at(1.0), at(2.0), at(4.0));
    let r1 = (&j1 * 4.0 - &j2) / 3.0;
    let r2 = (&j2 * 4.0 - &j4) / 3.0;
    // The kinematic rows stay exact (0 and 1).
    let keep = |mut r: DMatrix<f64>| {
        for i in 0..n {
            for j in 0..2 * n {
                r[(i, j)] = if j == n + i { 1.0 } else { 0.0 };
            }
        }
        r
    };
    let (r1, r2) = (keep(r1), keep(r2));
    lin.matrix_error = (&r1 - &r2).abs();
    lin.matrix = r1;
    lin.exactness = crate::mechanics::Exactness::Estimated;
    lin
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The exact reduced Jacobian of case4-c30 (damped, at its Hopf region) lies within the
    /// Richardson Jacobian's own error estimate of it, entry by entry (plus rounding).
    #[test]
    fn the_exact_jacobian_is_within_the_richardson_estimate() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cycle/case4-c30.toml");
        let scene = crate::Scene::load(&path).expect("bundled scene");
        let model = &scene.model;
        let lin = crate::analysis::stability::linearise(model, model.friction).expect("equilibrium");
        let exact = lin.clone();
        let rich = richardson(model, model.friction, lin);
        assert_eq!(exact.matrix_error.amax(), 0.0, "built-in laws: no error estimate");
        let err = &rich.matrix_error;
        let big = exact.matrix.amax();
        let mut worst: f64 = 0.0;
        for (i, (x, r)) in exact.matrix.iter().zip(rich.matrix.iter()).enumerate() {
            let d = (x - r).abs();
            assert!(d <= 4.0 * err[i] + 1e-9 * big, "entry {i}: exact {x}, Richardson {r} +- {}", err[i]);
            worst = worst.max(d / big);
        }
        assert!(worst < 1e-7, "largest difference {worst:e} of the largest entry");
    }
}
