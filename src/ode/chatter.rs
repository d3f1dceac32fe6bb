//! Fail-fast detection of friction chatter: under a friction law with a jump at zero slip
//! (Coulomb, Stribeck), a pad that reaches the disc speed makes the adaptive step collapse,
//! as sign(Vrel) flips within almost every step. Rather than grind through the step budget
//! (50 million steps, tens of seconds), the run stops as soon as, between two output
//! samples, one contact's slip speed has changed sign [`MAX_FLIPS`] times, or the steps have
//! reached [`MAX_CRAWL`] with that slip speed at the disc speed (|Vrel| <= 1e-6 |V|): the
//! integrator crawls along zero slip.

use crate::mechanics::System;
use crate::model::Law;
use crate::run::Diverged;

/// Sign changes of one contact's slip speed allowed between two output samples. A real
/// oscillation changes it twice per period: 1000 flips in one sample interval would need a
/// 500-period oscillation there (50 MHz at the default 1 us), far beyond any mode the
/// model has; chatter reaches it within a few thousand steps.
pub const MAX_FLIPS: u32 = 1000;

/// Accepted steps between two output samples after which a contact at zero slip counts as
/// crawling. Smooth runs take a few steps per sample (case 1, the stiffest paper case,
/// about 5 per microsecond), so this is reached only by a collapsed step size.
pub const MAX_CRAWL: u32 = 10_000;

/// Slip-speed sign changes per contact since the last output sample.
pub(super) struct Chatter {
    /// Contacts watched (paper law, friction with a jump at zero slip); empty: nothing to do.
    watched: Vec<usize>,
    prev: Vec<f64>,
    flips: Vec<u32>,
    /// Accepted steps since the last output sample.
    steps: u32,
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
            zero: 1e-6 * m.disc_speed.abs().max(1e-3),
        }
    }

    /// After an accepted step ending at state `y`: the chatter, if a contact flips too often
    /// or the steps crawl along its zero slip.
    #[inline]
    pub(super) fn step(&mut self, sys: &System, y: &[f64]) -> Option<Diverged> {
        if self.watched.is_empty() {
            return None;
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

    /// An output sample was emitted: the counts start again.
    #[inline]
    pub(super) fn sampled(&mut self) {
        self.flips.iter_mut().for_each(|f| *f = 0);
        self.steps = 0;
    }
}
