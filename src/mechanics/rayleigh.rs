//! Rayleigh (proportional) damping: the generalised force `-C v` with `C = alpha M + beta K`.
//!
//! `M` is the diagonal mass matrix (m, m, I per body) and `K` the elastic tangent stiffness
//! `-dQ/dq` of the model at its start state (`statics::initial_state`, at rest: friction off
//! and velocities zero, so only springs and contact springs enter; that `K` is the Hessian of
//! the elastic energy and symmetric). `v` is every body's (vx, vy, omega). A locked rotation
//! has a zero row and column. Because `C` is built from the same `M` and `K` the stability
//! analysis linearises about, each undamped mode of natural frequency omega gets the damping
//! ratio `alpha / (2 omega) + beta omega / 2` when the linearisation point is the start state.

use super::statics::{self, free_coords, EquilibriumError};
use super::System;
use crate::laws::Friction;
use crate::model::{Model, BODY_DOF};
use nalgebra::DMatrix;

/// Finite-difference steps of the stiffness: positions (m) and angles (rad), the stability
/// analysis's steps (the smooth switch varies over 1/sigma = 1 um, far above these).
pub const FD_STEP_POSITION: f64 = 1e-9;
pub const FD_STEP_ANGLE: f64 = 1e-8;

/// The damping matrix of a model, 3 generalised velocities per body (vx, vy, omega).
#[derive(Clone, Debug, PartialEq)]
pub struct Damping {
    /// 3 x bodies.
    n: usize,
    /// Row-major n x n: generalised force i per unit velocity j, N s/m (N m s/rad).
    c: Vec<f64>,
}

impl Damping {
    /// `C = alpha M + beta K` of `model` with `K` the stiffness at state `y` (see module docs).
    pub fn at(model: &Model, alpha: f64, beta: f64, y: &[f64]) -> Damping {
        let k = stiffness(model, y);
        let n = 3 * model.bodies.len();
        let mut c = vec![0.0; n * n];
        let free: Vec<usize> = free_coords(model).iter().map(|&(b, k)| 3 * b + k).collect();
        for &i in &free {
            let body = &model.bodies[i / 3];
            let m = if i % 3 == 2 { body.inertia } else { body.mass };
            for &j in &free {
                c[i * n + j] = beta * k[(i, j)] + if i == j { alpha * m } else { 0.0 };
            }
        }
        Damping { n, c }
    }

    /// The damping of `model` at its start state, `None` without Rayleigh damping (or with
    /// both coefficients zero). Fails where the start state cannot be found.
    pub fn of(model: &Model) -> Result<Option<Damping>, EquilibriumError> {
        let Some(r) = model.rayleigh.filter(|r| r.alpha != 0.0 || r.beta != 0.0) else {
            return Ok(None);
        };
        // The statics do not depend on velocity terms: solve them without the damping.
        let bare = Model {
            rayleigh: None,
            ..model.clone()
        };
        let y0 = statics::initial_state(&bare)?;
        Ok(Some(Damping::at(&bare, r.alpha, r.beta, &y0)))
    }

    /// Entry (i, j): generalised force i (3 per body) per unit generalised velocity j.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.c[i * self.n + j]
    }

    /// Add `-C v` to the loads `out` (3 per body) for the velocities of state `y`.
    #[inline]
    pub fn add_force(&self, y: &[f64], out: &mut [f64]) {
        let n = self.n;
        for (row, o) in self.c.chunks_exact(n).zip(out.iter_mut()) {
            let mut f = 0.0;
            for (j, cij) in row.iter().enumerate() {
                f += cij * y[BODY_DOF * (j / 3) + 3 + j % 3];
            }
            *o -= f;
        }
    }
}

/// Elastic tangent stiffness `K = -dQ/dq` (3 per body, friction off, at rest) at the
/// positions of state `y`, by central differences of the load assembly; hard switches
/// frozen as the gaps at `y` decide them. Locked rotations give zero rows and columns.
pub fn stiffness(model: &Model, y: &[f64]) -> DMatrix<f64> {
    let sys = System::with_friction(model, Friction::Coulomb { mu: 0.0 }.off());
    let n = 3 * model.bodies.len();
    let mut at_rest = y.to_vec();
    for b in 0..model.bodies.len() {
        at_rest[BODY_DOF * b + 3..BODY_DOF * b + 6].fill(0.0);
    }
    let engaged: Vec<bool> = sys.engaged(&at_rest);
    let mut k = DMatrix::zeros(n, n);
    let (mut qp, mut qm) = (vec![0.0; n], vec![0.0; n]);
    for (b, c) in free_coords(model) {
        let j = 3 * b + c;
        let idx = BODY_DOF * b + c;
        let h = if c == 2 {
            FD_STEP_ANGLE
        } else {
            FD_STEP_POSITION
        };
        let (mut yp, mut ym) = (at_rest.clone(), at_rest.clone());
        yp[idx] += h;
        ym[idx] -= h;
        let h2 = yp[idx] - ym[idx];
        sys.loads(&yp, &engaged, &mut qp);
        sys.loads(&ym, &engaged, &mut qm);
        for (bi, ci) in free_coords(model) {
            let i = 3 * bi + ci;
            k[(i, j)] = -(qp[i] - qm[i]) / h2;
        }
    }
    k
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::builder::{BodySpec, Corner, ModelBuilder, SpringSpec};

    /// A particle between two collinear springs: K = k1 + k2 along x, C = alpha m + beta K.
    #[test]
    fn a_particle_on_two_springs_has_the_closed_form_damping() {
        let (k1, k2, m, alpha, beta) = (3e6, 1e6, 0.25, 20.0, 1e-5);
        let model = ModelBuilder::new("particle")
            .pretension(1.0)
            .body(
                BodySpec::new("mass", m, 0.01, 0.01)
                    .y(0.0)
                    .locked_rotation(),
            )
            .spring(SpringSpec::new("k1", "mass", Corner::Centre, k1, 0.05).to_ground(180.0))
            .spring(SpringSpec::new("k2", "mass", Corner::Centre, k2, 0.05).to_ground(0.0))
            .rayleigh(alpha, beta)
            .build()
            .unwrap();
        let d = Damping::of(&model).unwrap().unwrap();
        let cx = alpha * m + beta * (k1 + k2);
        assert!(
            (d.get(0, 0) / cx - 1.0).abs() < 1e-7,
            "{} vs {cx}",
            d.get(0, 0)
        );
        // Unstretched springs carry no tension: no transverse stiffness, only alpha m.
        assert!((d.get(1, 1) / (alpha * m) - 1.0).abs() < 1e-7);
        assert_eq!(d.get(2, 2), 0.0, "locked rotation");
        let mut out = [0.0; 3];
        d.add_force(&[0.0, 0.0, 0.0, 2.0, 0.0, 0.0], &mut out);
        assert!((out[0] / (-2.0 * cx) - 1.0).abs() < 1e-7);
    }
}
