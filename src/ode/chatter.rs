//! Fail-fast detection of friction chatter: under a friction law with a jump at zero slip
//! (Coulomb, Stribeck), a pad that reaches the disc speed makes the adaptive step collapse,
//! as sign(Vrel) flips within almost every step. Rather than grind through the step budget
//! (50 million steps, tens of seconds), the run stops as soon as, within [`WINDOW`] of
//! simulated time, one contact's slip speed has changed sign [`MAX_FLIPS`] times, or the
//! steps have reached [`MAX_CRAWL`] with that slip speed at the disc speed
//! (|Vrel| <= 1e-6 |V|): the integrator crawls along zero slip. The window is simulated
//! time, not output samples, so a coarse `solver.output_dt` cannot make a real oscillation
//! look like chatter.

use crate::mechanics::System;
use crate::model::Law;
use crate::run::Diverged;

/// Simulated time over which the counts below are taken, s.
pub const WINDOW: f64 = 1e-5;

/// Sign changes of one contact's slip speed allowed within `WINDOW`. A real oscillation
/// changes it twice per period: 1000 flips in 10 us would need a 50 MHz oscillation, far
/// beyond any mode the model has; chatter reaches it within a few thousand steps.
pub const MAX_FLIPS: u32 = 1000;

/// Accepted steps within `WINDOW` after which a contact at zero slip counts as crawling:
/// a mean step below 1 ns, where smooth runs take steps of 0.1-10 us (case 1, the stiffest
/// paper case, about 6 us), so this is reached only by a collapsed step size.
pub const MAX_CRAWL: u32 = 10_000;

/// Slip-speed sign changes per contact, and accepted steps, since the window began.
pub(super) struct Chatter {
    /// Contacts watched (paper law, friction with a jump at zero slip); empty: nothing to do.
    watched: Vec<usize>,
    prev: Vec<f64>,
    flips: Vec<u32>,
    /// Accepted steps since the window began.
    steps: u32,
    /// Start of the current window, s.
    since: f64,
    /// |Vrel| at or below this is zero slip.
    zero: f64,
}

impl Chatter {
    pub(super) fn new(sys: &System) -> Chatter {
        let m = sys.model();
        let f = m.friction;
        let jump = f.mu(0.0) == 0.0 && f.mu(f64::MIN_POSITIVE) != 0.0;
        let watched: Vec<usize> = if jump {
            (0..m.contacts.len())
                .filter(|&j| m.contacts[j].law == Law::Paper)
                .collect()
        } else {
            Vec::new()
        };
        Chatter {
            prev: vec![f64::NAN; watched.len()],
            flips: vec![0; watched.len()],
            watched,
            steps: 0,
            since: 0.0,
            zero: 1e-6 * m.disc_speed.abs().max(1e-3),
        }
    }

    /// After an accepted step ending at time `t`, state `y`: the chatter, if a contact flips
    /// too often or the steps crawl along its zero slip.
    #[inline]
    pub(super) fn step(&mut self, sys: &System, t: f64, y: &[f64]) -> Option<Diverged> {
        if self.watched.is_empty() {
            return None;
        }
        if t - self.since > WINDOW {
            self.flips.iter_mut().for_each(|f| *f = 0);
            self.steps = 0;
            self.since = t;
        }
        self.steps += 1;
        for (i, &j) in self.watched.iter().enumerate() {
            let v = sys.slip_speed(j, y);
            if v * self.prev[i] < 0.0 {
                self.flips[i] += 1;
            }
            self.prev[i] = v;
            let crawl = self.steps >= MAX_CRAWL && v.abs() <= self.zero;
            if self.flips[i] >= MAX_FLIPS || crawl {
                return Some(Diverged::Chatter {
                    contact: sys.model().contacts[j].name.clone(),
                    flips: self.flips[i],
                    steps: self.steps,
                });
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::laws::Friction;
    use crate::model::builder::{BodySpec, ContactSpec, Corner, DiscFace, ModelBuilder};

    /// A particle on the disc (V = 5 m/s) under Coulomb friction, at centre slip `v`.
    fn watch(dt: f64, n: usize) -> Option<Diverged> {
        let model = ModelBuilder::new("slider")
            .pretension(100.0)
            .disc_speed(5.0)
            .friction(Friction::Coulomb { mu: 0.3 })
            .body(BodySpec::new("m", 1.0, 0.01, 0.01).locked_rotation())
            .contact(ContactSpec::new(
                "c",
                "m",
                Corner::Centre,
                DiscFace::Top,
                1e6,
                5e-3,
            ))
            .build()
            .unwrap();
        let sys = System::new(&model);
        let mut ch = Chatter::new(&sys);
        let mut y = model.reference_state();
        for i in 0..n {
            // Slip speed +-1e-3 m/s, reversing at every step.
            y[3] = 5.0 + if i % 2 == 0 { 1e-3 } else { -1e-3 };
            if let Some(d) = ch.step(&sys, i as f64 * dt, &y) {
                return Some(d);
            }
        }
        None
    }

    #[test]
    fn reversals_at_every_tiny_step_are_chatter() {
        let d = watch(1e-12, 5000).expect("chatter");
        assert!(
            matches!(
                d,
                Diverged::Chatter {
                    flips: MAX_FLIPS,
                    ..
                }
            ),
            "{d}"
        );
    }

    #[test]
    fn a_real_oscillation_is_not_chatter_however_long_the_samples() {
        // Reversals every 1e-4 s (a 5 kHz slip oscillation) for 1 s: 10 000 reversals, at
        // most one per window.
        assert_eq!(watch(1e-4, 10_000), None);
    }
}
