//! Rayleigh damping on the engine backend: the generalised force `-C v`, `C = alpha M + beta K`,
//! applied in the force hook with rapier's stored velocities (like the dashpots: a first-order
//! error in dt, see the module docs of `engine`).
//!
//! `K` is found with the engine's own kinematics, not the ODE's: central differences of the
//! force hook of a frictionless force-mode copy of the world (rapier poses, parry gaps) at the
//! run's start state, at rest. The definition is the ODE backend's (`mechanics::rayleigh`).

use super::EngineWorld;
use crate::laws::{ContactKinematics, ContactLaw};
use crate::model::{Model, BODY_DOF, MAX_BODIES};
use crate::run::RunError;
use crate::settings::EngineSettings;
use rapier2d_f64::prelude::{RigidBodyHandle, RigidBodySet};
use std::sync::Arc;

/// Finite-difference steps of the stiffness: positions (m), angles (rad).
const STEP_POSITION: f64 = 1e-9;
const STEP_ANGLE: f64 = 1e-8;

/// A contact law without its tangential force (the frictionless stiffness).
#[derive(Debug)]
struct NormalOnly(Arc<dyn ContactLaw>);

impl ContactLaw for NormalOnly {
    fn forces(&self, k: &ContactKinematics) -> (f64, f64) {
        (self.0.forces(k).0, 0.0)
    }
}

/// The damping matrix, 3 generalised velocities (vx, vy, omega) per body, row-major.
#[derive(Clone, Debug)]
pub(super) struct Damping {
    n: usize,
    c: Vec<f64>,
}

impl Damping {
    /// `C` of `model` at state `y0`, or `None` without Rayleigh damping.
    pub(super) fn of(model: &Model, y0: &[f64]) -> Result<Option<Damping>, RunError> {
        let Some(r) = model.rayleigh.filter(|r| r.alpha != 0.0 || r.beta != 0.0) else {
            return Ok(None);
        };
        let bare = Model {
            rayleigh: None,
            ..model.clone()
        };
        let laws = bare
            .contacts
            .iter()
            .map(|c| Arc::new(NormalOnly(c.law_with(bare.friction.off()))) as Arc<dyn ContactLaw>)
            .collect();
        let mut w = EngineWorld::with_laws(&bare, &EngineSettings::default(), laws)?;
        let nb = model.bodies.len();
        let n = 3 * nb;
        let mut at_rest = y0.to_vec();
        for b in 0..nb {
            at_rest[BODY_DOF * b + 3..BODY_DOF * b + 6].fill(0.0);
        }
        let mut c = vec![0.0; n * n];
        for j in 0..n {
            let body = &model.bodies[j / 3];
            if j % 3 == 2 && body.locked_rotation {
                continue;
            }
            let h = if j % 3 == 2 {
                STEP_ANGLE
            } else {
                STEP_POSITION
            };
            let idx = BODY_DOF * (j / 3) + j % 3;
            let mut load = |d: f64| -> Result<Vec<f64>, RunError> {
                let mut y = at_rest.clone();
                y[idx] += d;
                w.set_state(&y);
                w.evaluate()?;
                Ok(w.loads().iter().flatten().copied().collect())
            };
            let (qp, qm) = (load(h)?, load(-h)?);
            let h2 = (at_rest[idx] + h) - (at_rest[idx] - h);
            for i in 0..n {
                if i % 3 == 2 && model.bodies[i / 3].locked_rotation {
                    continue;
                }
                c[i * n + j] = -r.beta * (qp[i] - qm[i]) / h2;
            }
            c[j * n + j] += r.alpha * if j % 3 == 2 { body.inertia } else { body.mass };
        }
        Ok(Some(Damping { n, c }))
    }

    /// Add `-C v` to `loads` with `v` the stored velocities of `bodies` (no allocation).
    pub(super) fn add_force(
        &self,
        set: &RigidBodySet,
        bodies: &[RigidBodyHandle],
        loads: &mut [[f64; 3]],
    ) {
        let mut v = [0.0; 3 * MAX_BODIES];
        for (b, &h) in bodies.iter().enumerate() {
            let rb = &set[h];
            v[3 * b] = rb.linvel().x;
            v[3 * b + 1] = rb.linvel().y;
            v[3 * b + 2] = rb.angvel();
        }
        let n = self.n;
        for i in 0..n {
            let row = &self.c[i * n..(i + 1) * n];
            let f: f64 = row.iter().zip(&v[..n]).map(|(c, v)| c * v).sum();
            loads[i / 3][i % 3] -= f;
        }
    }
}
