//! Stick-slip friction on the model's state (the law `laws::Friction::StickSlip` with its
//! stick phase), for the ODE backend and its events (`ode::stick`).
//!
//! Each body that carries a paper-law contact is in one [`Phase`]. Slipping, each of its
//! contacts pulls with the kinetic friction `mu_k dir N_j`, the direction `dir` frozen between
//! events (so no step sees the jump of sign(Vrel)). Stuck, the body's slip speed is held at
//! zero exactly: its centre's x-acceleration is zero, and the friction is the force that makes
//! it so, `needed = -(every other x-force on the body)`, shared among its contacts in proportion
//! to their normal forces ([`crate::laws::stick_share`]). Only the centre's slip is held (the
//! paper's `Slip::Centre`; with `Slip::ContactPoint` validation asks for locked rotation, where
//! the two coincide), so the stuck body may still rotate and move along y.

use super::System;
use crate::laws::{holds, stick_share};
use crate::model::{Law, Model, BODY_DOF, MAX_BODIES, MAX_CONTACTS};
use nalgebra::Vector2;

/// Whether a body slips (with the sign of its slip speed `V - v_x`, +1 or -1) or sticks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Phase {
    Slip(f64),
    Stick,
}

/// What it takes to hold a body at zero slip: the friction `needed` (N, along +x) and the
/// total normal force of its paper-law contacts `normal` (N).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hold {
    pub needed: f64,
    pub normal: f64,
}

/// The stick-slip law bound to a model: loads, accelerations and the switch tests.
#[derive(Clone, Debug)]
pub struct StickSlip<'m> {
    /// Every force but the paper contacts' friction.
    free: System<'m>,
    model: &'m Model,
    mu_static: f64,
    mu_kinetic: f64,
    /// The bodies that carry a paper-law contact: the ones that stick or slip.
    bodies: Vec<usize>,
}

impl<'m> StickSlip<'m> {
    /// The law of `model`, or `None` when its friction is not `StickSlip`.
    pub fn new(model: &'m Model) -> Option<Self> {
        let (mu_static, mu_kinetic) = model.friction.stick_slip()?;
        let mut bodies: Vec<usize> = model
            .contacts
            .iter()
            .filter(|c| c.law == Law::Paper)
            .map(|c| c.body)
            .collect();
        bodies.sort_unstable();
        bodies.dedup();
        Some(StickSlip {
            free: System::without_paper_friction(model),
            model,
            mu_static,
            mu_kinetic,
            bodies,
        })
    }

    /// The model.
    pub fn model(&self) -> &'m Model {
        self.model
    }

    /// The bodies that stick or slip (those with a paper-law contact), in model order.
    pub fn bodies(&self) -> &[usize] {
        &self.bodies
    }

    /// Slip speed `V - v_x` of body `b`'s centre at state `y`.
    #[inline]
    pub fn slip_speed(&self, y: &[f64], b: usize) -> f64 {
        self.model.disc_speed - y[BODY_DOF * b + 3]
    }

    /// Forces without the paper friction (into `q`, 3 per body) and each contact's arm and
    /// normal force (into `arms`).
    fn base(&self, y: &[f64], engaged: &[bool], q: &mut [f64], arms: &mut [(Vector2<f64>, f64)]) {
        self.free.loads(y, engaged, q);
        self.free.contact_arms(y, engaged, arms);
    }

    /// Total normal force of body `b`'s paper-law contacts.
    fn normal(&self, b: usize, arms: &[(Vector2<f64>, f64)]) -> f64 {
        self.model
            .contacts
            .iter()
            .zip(arms)
            .filter(|(c, _)| c.body == b && c.law == Law::Paper)
            .map(|(_, a)| a.1)
            .sum()
    }

    /// What holds body `b` at zero slip at state `y`.
    pub fn hold(&self, y: &[f64], engaged: &[bool], b: usize) -> Hold {
        let (mut q, mut arms) = scratch();
        self.base(y, engaged, &mut q, &mut arms);
        Hold {
            needed: -q[3 * b],
            normal: self.normal(b, &arms),
        }
    }

    /// `|needed| - mu_s N` of body `b` at `y`: stuck, the body breaks loose where this turns
    /// positive (the stick -> slip event function).
    pub fn margin(&self, y: &[f64], engaged: &[bool], b: usize) -> f64 {
        let h = self.hold(y, engaged, b);
        h.needed.abs() - self.mu_static * h.normal
    }

    /// The phase of body `b` where its slip speed reaches zero: the centre's x-velocity is set
    /// to the disc speed exactly, and the body sticks if friction can hold it there, else it
    /// slips on in the direction the other forces drive it.
    pub fn at_zero_slip(&self, y: &mut [f64], engaged: &[bool], b: usize) -> Phase {
        y[BODY_DOF * b + 3] = self.model.disc_speed;
        let h = self.hold(y, engaged, b);
        if holds(h.needed, h.normal, self.mu_static) {
            Phase::Stick
        } else {
            Phase::Slip(h.needed.signum())
        }
    }

    /// The phase of body `b` once it breaks loose at `y`: slipping the way the holding force
    /// would have to push (the friction then opposes the other forces).
    pub fn broken_loose(&self, y: &[f64], engaged: &[bool], b: usize) -> Phase {
        Phase::Slip(self.hold(y, engaged, b).needed.signum())
    }

    /// The phase of every body at the start state `y` (bodies without a paper contact: any).
    pub fn initial_phases(&self, y: &mut [f64], engaged: &[bool]) -> Vec<Phase> {
        let mut phases = vec![Phase::Slip(1.0); self.model.bodies.len()];
        for &b in &self.bodies {
            let s = self.slip_speed(y, b);
            phases[b] = if s == 0.0 {
                self.at_zero_slip(y, engaged, b)
            } else {
                Phase::Slip(s.signum())
            };
        }
        phases
    }

    /// Generalised forces (Fx, Fy, moment; 3 per body) at `y` in `phases`: a stuck body's
    /// x-force is exactly zero, its friction shared by normal force (module docs).
    pub fn loads(&self, y: &[f64], engaged: &[bool], phases: &[Phase], out: &mut [f64]) {
        let (_, mut arms) = scratch();
        self.base(y, engaged, out, &mut arms);
        for &b in &self.bodies {
            let stick = phases[b] == Phase::Stick;
            let (needed, normal) = if stick {
                (-out[3 * b], self.normal(b, &arms))
            } else {
                (0.0, 0.0)
            };
            for (c, &(r, n)) in self.model.contacts.iter().zip(arms.iter()) {
                if c.body != b || c.law != Law::Paper {
                    continue;
                }
                let t = match phases[b] {
                    Phase::Slip(dir) => self.mu_kinetic * dir * n,
                    Phase::Stick => stick_share(needed, n, normal),
                };
                out[3 * b] += t;
                out[3 * b + 2] -= r.y * t;
            }
            if stick {
                out[3 * b] = 0.0;
            }
        }
    }

    /// Friction force (N, along +x) of each contact at `y` in `phases` (custom laws: 0).
    pub fn friction_forces(&self, y: &[f64], engaged: &[bool], phases: &[Phase], out: &mut [f64]) {
        let (mut q, mut arms) = scratch();
        self.base(y, engaged, &mut q, &mut arms);
        for (j, c) in self.model.contacts.iter().enumerate() {
            let n = arms[j].1;
            out[j] = match (c.law == Law::Paper, phases[c.body]) {
                (false, _) => 0.0,
                (true, Phase::Slip(dir)) => self.mu_kinetic * dir * n,
                (true, Phase::Stick) => stick_share(-q[3 * c.body], n, self.normal(c.body, &arms)),
            };
        }
    }

    /// dy/dt at `y` in `phases`: velocities, then accelerations.
    pub fn derivative(&self, y: &[f64], engaged: &[bool], phases: &[Phase], dy: &mut [f64]) {
        let mut q = [0.0; 3 * MAX_BODIES];
        self.loads(y, engaged, phases, &mut q);
        self.free.accelerate(y, &q, dy);
    }
}

/// Stack scratch for the loads (3 per body) and the contacts' arms and normal forces.
#[inline]
fn scratch() -> ([f64; 3 * MAX_BODIES], [(Vector2<f64>, f64); MAX_CONTACTS]) {
    (
        [0.0; 3 * MAX_BODIES],
        [(Vector2::zeros(), 0.0); MAX_CONTACTS],
    )
}
