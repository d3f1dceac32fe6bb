//! The engine step: rapier steps with the hook's forces, one per drift of the scheme's
//! splitting (`engine::scheme`: one for Verlet, three for Yoshida's composition, ...), and
//! the bookkeeping after each.

use super::{EngineWorld, DISC_HALF_LENGTH};
use crate::run::{Diverged, RunError};
use rapier2d_f64::prelude::*;

impl EngineWorld {
    /// The closing kick after the last drift of a step, s (merged into the next step's first
    /// kick): dt/2 for Verlet, w1 dt/2 for Yoshida's composition, zero for the splittings
    /// that end on a drift. The stored velocity is `v - half_kick a`.
    pub(super) fn half_kick(&self) -> f64 {
        self.splitting.closing * self.dt
    }

    /// One engine step: for each drift of the scheme, the hook's forces at the current pose
    /// (evaluated if not yet) kick the velocities, then one rapier step drifts the bodies;
    /// afterwards the hook is evaluated at the new pose. The first kick of a step includes the
    /// closing kick of the previous one (the stored velocity is `v - half_kick a`).
    pub fn step(&mut self) -> Result<(), RunError> {
        if self.rayleigh.is_none() && self.model.rayleigh.is_some() {
            return Err(RunError::Settings(
                "Rayleigh damping's matrix is built at the start state by EngineWorld::start: \
                 call it before stepping"
                    .into(),
            ));
        }
        if !self.fresh {
            self.evaluate()?;
        }
        // Counted first, so a divergence inside the step reports the step's end time.
        self.steps += 1;
        let (sp, dt) = (self.splitting, self.dt);
        for (i, (&a, &b)) in sp.drifts.iter().zip(sp.kicks).enumerate() {
            let kick = if i == 0 { b + sp.closing } else { b };
            self.substep(a * dt, kick * dt)?;
        }
        Ok(())
    }

    /// Kick the velocities by `kick` times the hook's accelerations (evaluated at the current
    /// pose), then drift the positions by `h` in one rapier step, and evaluate the hook at the
    /// new pose. rapier skips a step of dt <= 0, so a negative `h` drifts through a step of
    /// |h| with the velocities reversed around it (the kinematic disc then moves on by |h| V,
    /// which the x-uniform face does not see).
    fn substep(&mut self, h: f64, kick: f64) -> Result<(), RunError> {
        let back = h < 0.0;
        // rapier's step adds |h| F/m: scale the force to give kick a (exactly F at kick = h).
        let scale = if back { -kick / h.abs() } else { kick / h };
        if self.splitting.stages() > 1 {
            self.world.integration_parameters.dt = h.abs();
        }
        for (b, &bh) in self.bodies.iter().enumerate() {
            let [fx, fy, m] = self.loads[b];
            let rb = &mut self.world.bodies[bh];
            if back {
                rb.set_linvel(-rb.linvel(), true);
                rb.set_angvel(-rb.angvel(), true);
            }
            rb.reset_forces(false);
            rb.reset_torques(false);
            rb.add_force(Vector::new(fx * scale, fy * scale), false);
            if !self.locked[b] {
                rb.add_torque(m * scale, false);
                if self.exact_turn {
                    // rapier turns a body by atan(w |h|) in a drift; start it from the angular
                    // velocity whose tangent turn is w |h| exactly, w being the kicked one.
                    let (u, dt) = (rb.angvel(), h.abs());
                    let w = u + dt * (m * scale) * self.inv_inertia[b];
                    rb.set_angvel(u + ((w * dt).tan() / dt - w), true);
                    self.turn[b] = w;
                }
            }
        }
        self.world.step();
        if self.exact_turn {
            for (b, &bh) in self.bodies.iter().enumerate() {
                if !self.locked[b] {
                    self.world.bodies[bh].set_angvel(self.turn[b], true);
                }
            }
        }
        if back {
            for &bh in &self.bodies {
                let rb = &mut self.world.bodies[bh];
                rb.set_linvel(-rb.linvel(), true);
                rb.set_angvel(-rb.angvel(), true);
            }
        }
        self.fresh = false;
        // The disc face is uniform along x: once the disc has travelled half a collider
        // half-length, move it back by that much (velocity unchanged), so a long or fast run
        // never slides off the end of its face shapes.
        let shift = 0.5 * DISC_HALF_LENGTH;
        let x = self.world.bodies[self.disc].translation().x;
        if x.abs() > shift {
            let d = &mut self.world.bodies[self.disc];
            let p = d.translation();
            d.set_translation(Vector::new(p.x - shift * p.x.signum(), p.y), true);
        }
        if !self.world.quarantine().is_empty() {
            return Err(self.diverged(Diverged::Quarantined));
        }
        for (b, &h) in self.bodies.iter().enumerate() {
            let rb = &self.world.bodies[h];
            let p = rb.translation();
            let v = rb.linvel();
            if !(p.x + p.y + v.x + v.y + rb.angvel()).is_finite() {
                return Err(self.diverged(Diverged::NonFinite));
            }
            // Unwrap the angle (the change per step is far below pi).
            let a = rb.rotation().angle();
            let mut d = a - self.last_angle[b];
            if d > std::f64::consts::PI {
                d -= std::f64::consts::TAU;
            } else if d < -std::f64::consts::PI {
                d += std::f64::consts::TAU;
            }
            self.theta[b] += d;
            self.last_angle[b] = a;
        }
        self.evaluate()
    }
}

impl EngineWorld {
    /// One bare rapier step after the same mutable access to every body that an engine step
    /// makes (user forces reset and set again, unchanged; no hook): for measurements of what
    /// rapier's modified-body tracking costs (compare [`EngineWorld::step_rapier_only`]).
    #[doc(hidden)]
    pub fn step_rapier_touched(&mut self) {
        for (b, &bh) in self.bodies.iter().enumerate() {
            let [fx, fy, m] = self.loads[b];
            let rb = &mut self.world.bodies[bh];
            rb.reset_forces(false);
            rb.reset_torques(false);
            rb.add_force(Vector::new(fx, fy), false);
            if !self.locked[b] {
                rb.add_torque(m, false);
            }
        }
        self.world.step();
    }
}
