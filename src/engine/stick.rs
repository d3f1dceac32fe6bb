//! Stick-slip friction in the engine's force hook: the same switch as the ODE's events
//! (`mechanics::stick`), in the engine's own terms, from the laws only.
//!
//! Each body with a paper-law contact slips (kinetic friction `mu_k dir N` at each contact,
//! `dir` the sign of its slip speed) or sticks. The hook evaluates the contacts with their
//! friction left out, then per body:
//! - stuck: the friction is the holding force `needed = -(other x-forces)`, shared by normal
//!   force ([`laws::stick_share`]), so the x-acceleration is exactly zero and the stored
//!   velocity stays V; where `|needed| > mu_s N` the body breaks loose, slipping the way
//!   `needed` points;
//! - slipping: where the slip speed of the synchronised velocity `v + dt/2 a` has crossed zero
//!   since the last step, the body sticks if `|needed| <= mu_s N` (a velocity constraint: the
//!   stored x-velocity is set to V), else it slips on the other way.
//!
//! A switch is taken at the step where it is seen, so the stick-slip cycle carries a first-order
//! timing error (at most one step per switch); the hard contact switch is handled the same way.
//! Needs `springs = "force"` (the holding force must see every other force) and the Verlet scheme.

use super::EngineWorld;
use crate::laws::{holds, stick_share};
use crate::model::{Law, Model};
use crate::run::RunError;
use crate::settings::{EngineSettings, Scheme, SpringMode};
use rapier2d_f64::prelude::*;

/// Whether a body slips (sign of its slip speed) or sticks.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Phase {
    Slip(f64),
    Stick,
}

/// One switch between slip and stick seen by the engine: time (s), body, and true for
/// slip -> stick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StickSwitch {
    pub t: f64,
    pub body: usize,
    pub stick: bool,
}

/// The stick-slip state of an engine world.
#[derive(Clone, Debug)]
pub(super) struct Stick {
    mu_static: f64,
    mu_kinetic: f64,
    disc_speed: f64,
    /// Bodies with a paper-law contact, and which contacts have the paper law.
    bodies: Vec<usize>,
    pub(super) paper: Vec<bool>,
    /// Lever arm's y of each contact at the last evaluation (for the friction's moment).
    pub(super) lever_y: Vec<f64>,
    /// Phase of every body; `None` until decided at the first evaluation after a state is set.
    phases: Vec<Option<Phase>>,
    switches: Vec<StickSwitch>,
}

impl Stick {
    /// The stick-slip state of `model`, `None` for another friction law; an error for engine
    /// settings that cannot carry it.
    pub(super) fn new(model: &Model, settings: &EngineSettings) -> Result<Option<Stick>, RunError> {
        let Some((mu_static, mu_kinetic)) = model.friction.stick_slip() else {
            return Ok(None);
        };
        if settings.springs != SpringMode::Force || settings.scheme != Scheme::Verlet {
            return Err(RunError::Settings(
                "friction law = \"stick-slip\" on the engine needs engine.springs = \"force\" \
                 (the holding force must see every other force) and engine.scheme = \"verlet\""
                    .into(),
            ));
        }
        let paper: Vec<bool> = model.contacts.iter().map(|c| c.law == Law::Paper).collect();
        let mut bodies: Vec<usize> = model
            .contacts
            .iter()
            .zip(&paper)
            .filter(|(_, p)| **p)
            .map(|(c, _)| c.body)
            .collect();
        bodies.sort_unstable();
        bodies.dedup();
        Ok(Some(Stick {
            mu_static,
            mu_kinetic,
            disc_speed: model.disc_speed,
            bodies,
            lever_y: vec![0.0; paper.len()],
            paper,
            phases: vec![None; model.bodies.len()],
            switches: Vec::new(),
        }))
    }

    /// Forget the phases (a new state was set): they are decided at the next evaluation.
    pub(super) fn reset(&mut self) {
        self.phases.iter_mut().for_each(|p| *p = None);
    }
}

impl EngineWorld {
    /// The slip/stick switches seen so far (empty unless the friction law is stick-slip).
    pub fn stick_switches(&self) -> &[StickSwitch] {
        self.stick.as_ref().map_or(&[], |s| &s.switches)
    }

    /// Add the stick-slip friction to the loads (the contacts' own friction was left out),
    /// switching phases where the hook sees a switch (module docs).
    pub(super) fn apply_stick(&mut self) {
        let Some(mut st) = self.stick.take() else {
            return;
        };
        let t = self.time();
        let hdt = if self.half_step {
            self.half_kick()
        } else {
            0.0
        };
        for bi in 0..st.bodies.len() {
            let b = st.bodies[bi];
            let other = self.loads[b][0];
            let normal: f64 = (0..st.paper.len())
                .filter(|&j| st.paper[j] && self.contacts[j].body == b)
                .map(|j| self.normal[j])
                .sum();
            let needed = -other;
            let rb = self.bodies[b];
            let v = self.world.bodies[rb].linvel();
            let phase = match st.phases[b] {
                None => {
                    let s = st.disc_speed - v.x;
                    if s != 0.0 {
                        Phase::Slip(s.signum())
                    } else if holds(needed, normal, st.mu_static) {
                        Phase::Stick
                    } else {
                        Phase::Slip(needed.signum())
                    }
                }
                Some(Phase::Stick) if !holds(needed, normal, st.mu_static) => {
                    Phase::Slip(needed.signum())
                }
                Some(Phase::Stick) => Phase::Stick,
                Some(Phase::Slip(dir)) => {
                    // Synchronised velocity with the kinetic friction of this direction.
                    let a = (other + st.mu_kinetic * dir * normal) * self.inv_mass[b];
                    let s = st.disc_speed - (v.x + hdt * a);
                    if dir * s > 0.0 {
                        Phase::Slip(dir)
                    } else if holds(needed, normal, st.mu_static) {
                        Phase::Stick
                    } else {
                        Phase::Slip(needed.signum())
                    }
                }
            };
            if let Some(old) = st.phases[b] {
                if (old == Phase::Stick) != (phase == Phase::Stick) {
                    st.switches.push(StickSwitch {
                        t,
                        body: b,
                        stick: phase == Phase::Stick,
                    });
                }
                if phase == Phase::Stick && old != Phase::Stick {
                    // The velocity constraint: the stuck body moves with the disc.
                    self.world.bodies[rb].set_linvel(Vector::new(st.disc_speed, v.y), true);
                }
            }
            st.phases[b] = Some(phase);
            for j in 0..st.paper.len() {
                if !st.paper[j] || self.contacts[j].body != b {
                    continue;
                }
                let n = self.normal[j];
                let f = match phase {
                    Phase::Slip(dir) => st.mu_kinetic * dir * n,
                    Phase::Stick => stick_share(needed, n, normal),
                };
                let l = &mut self.loads[b];
                l[0] += f;
                l[2] -= st.lever_y[j] * f;
            }
            if phase == Phase::Stick {
                self.loads[b][0] = 0.0;
            }
        }
        self.stick = Some(st);
    }
}

/// Contact `j`'s tangential force `t` from its law as the hook applies it: dropped for a
/// paper-law contact under stick-slip (with its lever arm's `lever_y` kept), the friction being
/// added by [`EngineWorld::apply_stick`].
#[inline]
pub(super) fn own_friction(stick: &mut Option<Stick>, j: usize, lever_y: f64, t: f64) -> f64 {
    match stick {
        Some(s) if s.paper[j] => {
            s.lever_y[j] = lever_y;
            0.0
        }
        _ => t,
    }
}
