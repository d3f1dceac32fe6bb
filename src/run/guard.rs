//! The physics rule every run obeys, checked on its samples above the backends (see
//! [`Guard`]).

use super::{Diverged, Observer, RunError, Samples, Stopped};
use crate::mechanics::System;
use crate::model::{Law, Model, Slip};
use crate::text::readable;

/// Largest contact force a run may report, in P0: the paper's hammering peaks are a few
/// P0; a thousand is a numerical blow-up, not an impact.
pub const MAX_FORCE_P0: f64 = 1e3;

/// The rule every run obeys, checked on its samples above the backends so that both obey it
/// alike: a run has left the physics when a state or force is not finite, a contact force
/// exceeds [`MAX_FORCE_P0`] times P0, or a body has moved farther from where it started
/// than its own size (its centre's displacement against twice its larger half-extent). A
/// body whose slip speed reaches zero (or changes sign) under a friction law with a jump at
/// zero slip (Coulomb, Stribeck), where the friction it can take, mu(0+) times its normal
/// forces, holds the other tangential forces on it, sticks: the model has no stick phase,
/// so the run fails there too.
pub struct Guard<'a, O: Observer + ?Sized> {
    model: &'a Model,
    /// The model without friction: the tangential forces friction would have to hold.
    frictionless: System<'a>,
    inner: &'a mut O,
    start: Option<Vec<f64>>,
    /// Slip speed of each contact at the previous sample (NaN before the first).
    prev: Vec<f64>,
    /// mu(0+) when the model's friction has a jump at zero slip.
    jump: Option<f64>,
    /// Scratch: the slip reversals (sample, contact) of a batch.
    crossings: Vec<(usize, usize)>,
    /// Why the run was stopped, if it was.
    pub failure: Option<RunError>,
}

/// mu(0+) of a friction law with a jump at zero slip (None: continuous, e.g. regularised).
fn friction_jump(f: &crate::laws::Friction) -> Option<f64> {
    if f.stick_slip().is_some() {
        return None; // the stick-slip law has its stick phase
    }
    let mu = f.mu(f64::MIN_POSITIVE);
    (mu.abs() > 0.0 && f.mu(0.0) == 0.0).then_some(mu.abs())
}

/// How far a body may move from where it started before the run has left the physics (m):
/// its size, twice its larger half-extent (one place for the batch and sample checks).
fn reach(body: &crate::model::Body) -> f64 {
    2.0 * body.half_width.max(body.half_height)
}

/// Whether the slip speed reaches zero at `s` or changes sign from `p`. `s` is finite (the
/// rule's bounds passed), `p` finite or NaN (before the first sample): the signs differ as
/// `signum()` would say, without its branches.
#[inline(always)]
fn crossed(p: f64, s: f64) -> bool {
    (s == 0.0) | ((p != 0.0) & p.is_finite() & (p.is_sign_negative() != s.is_sign_negative()))
}

/// The slip reversals (sample, `j`) of contact `j` over a batch's slip speeds `slips`, `prev`
/// the one before the batch (updated to its last). A reversal is rare: looked for first,
/// located only when there may be one. After the first sample (checked against `prev`), one
/// needs a slip at zero or both signs within the batch: a slip not above zero and one not
/// below (NaN both).
#[inline(always)]
fn reversals(
    j: usize,
    prev: &mut f64,
    slips: impl Iterator<Item = f64> + Clone,
    crossings: &mut Vec<(usize, usize)>,
) {
    let (mut p, mut nonpos, mut nonneg) = (*prev, false, false);
    for sl in slips.clone() {
        nonpos |= !(sl > 0.0);
        nonneg |= !(sl < 0.0);
        p = sl;
    }
    let first = slips.clone().next().is_some_and(|sl| crossed(*prev, sl));
    if first | (nonpos & nonneg) {
        let mut p = *prev;
        for (i, sl) in slips.enumerate() {
            if crossed(p, sl) {
                crossings.push((i, j));
            }
            p = sl;
        }
    }
    *prev = p;
}

impl<'a, O: Observer + ?Sized> Guard<'a, O> {
    /// `inner` behind the rule for `model`.
    pub fn new(model: &'a Model, inner: &'a mut O) -> Self {
        Guard {
            model,
            frictionless: System::with_friction(model, model.friction.off()),
            inner,
            start: None,
            prev: vec![f64::NAN; model.contacts.len()],
            jump: friction_jump(&model.friction),
            crossings: Vec::new(),
            failure: None,
        }
    }

    /// Slip speed of contact `j` at state `y` (the model's [`crate::model::Slip`] choice).
    fn slip(&self, j: usize, y: &[f64]) -> f64 {
        self.frictionless.slip_speed(j, y)
    }

    /// Whether friction can hold body `b` at state `y` with normal forces `forces` (N/P0):
    /// (|other tangential force|, holding friction) when it can.
    pub fn holds(&self, b: usize, y: &[f64], forces: &[f64]) -> Option<(f64, f64)> {
        let mu0 = self.jump?;
        let m = self.model;
        let engaged: Vec<bool> = self.frictionless.engaged(y);
        let mut q = vec![0.0; 3 * m.bodies.len()];
        self.frictionless.loads(y, &engaged, &mut q);
        let normal: f64 = m
            .contacts
            .iter()
            .zip(forces)
            .filter(|(c, _)| c.body == b && c.law == Law::Paper)
            .map(|(_, f)| f.max(0.0) * m.pretension)
            .sum();
        let (force, holding) = (q[3 * b].abs(), mu0 * normal);
        (force <= holding).then_some((force, holding))
    }

    /// The sticking failure of body `b` at `t`, if friction holds it there.
    fn sticks(&self, t: f64, b: usize, y: &[f64], forces: &[f64]) -> Option<RunError> {
        let (force, holding) = self.holds(b, y, forces)?;
        Some(RunError::Sticks {
            t,
            body: self.model.bodies[b].name.clone(),
            force,
            holding,
        })
    }

    /// A stalled run (the ODE's steps shrink or run out) at a state where a body slides at
    /// the disc speed: that body sticks. Also the ODE's own sticking diagnosis.
    pub fn stalled(&self, e: RunError) -> RunError {
        let RunError::Diverged {
            t, reason, state, ..
        } = &e
        else {
            return e;
        };
        let stall = matches!(
            reason,
            Diverged::Sticking { .. }
                | Diverged::Chatter { .. }
                | Diverged::TooManySteps { .. }
                | Diverged::StepSizeUnderflow { .. }
        );
        if !stall || self.jump.is_none() || state.len() != self.model.state_len() {
            return e;
        }
        let v = self.model.disc_speed;
        let mut forces = vec![0.0; self.model.contacts.len()];
        let engaged = vec![true; forces.len()];
        self.frictionless
            .contact_forces(state, &engaged, &mut forces);
        for f in forces.iter_mut() {
            *f /= self.model.pretension;
        }
        for (j, c) in self.model.contacts.iter().enumerate() {
            if c.law == Law::Paper && self.slip(j, state).abs() <= 1e-6 * v.abs().max(1e-3) {
                // Only where friction can hold the body is it sticking; otherwise the step
                // error (or chatter) stands as it is, with its own numbers.
                if let Some((force, holding)) = self.holds(c.body, state, &forces) {
                    return RunError::Sticks {
                        t: *t,
                        body: self.model.bodies[c.body].name.clone(),
                        force,
                        holding,
                    };
                }
            }
        }
        e
    }

    /// The rule at one sample: the failure, if the run breaks it here.
    fn check(&mut self, t: f64, y: &[f64], forces: &[f64]) -> Option<RunError> {
        if let Some(e) = self.check_bounds(t, y, forces) {
            return Some(e);
        }
        self.check_slip(t, y, forces)
    }

    /// The rule at each of `s`: the first sample that breaks it and its failure.
    fn check_all(&mut self, s: &Samples<'_>) -> Option<(usize, RunError)> {
        if !self.within(s) {
            return (0..s.len())
                .find_map(|i| self.check(s.t[i], s.state(i), s.forces(i)).map(|f| (i, f)));
        }
        self.jump?;
        self.check_slips(s)
    }

    /// The sticking part of the rule over `s` (within its bounds), one contact at a time:
    /// the slip reversals first, then, in sample and contact order, the first where friction
    /// holds the body (what [`Guard::check_slip`] finds sample by sample).
    fn check_slips(&mut self, s: &Samples<'_>) -> Option<(usize, RunError)> {
        let mut crossings = std::mem::take(&mut self.crossings);
        crossings.clear();
        let (sys, m) = (&self.frictionless, self.model);
        let states = || s.states.chunks_exact(s.dim);
        // At the centre, the contacts of one body share their slips, so a contact with the
        // same body and previous slip as the last one looked at has its reversals: (body,
        // previous slip's bits, its reversals in `crossings`, its last slip).
        let mut shared: Option<(usize, u64, std::ops::Range<usize>, f64)> = None;
        for (j, prev) in self.prev.iter_mut().enumerate() {
            if m.slip == Slip::Centre {
                let body = m.contacts[j].body;
                if let Some((_, _, found, last)) = shared
                    .as_ref()
                    .filter(|(b, bits, ..)| (*b, *bits) == (body, prev.to_bits()))
                {
                    for n in found.clone() {
                        crossings.push((crossings[n].0, j));
                    }
                    *prev = *last;
                    continue;
                }
                // `slip_speed` at the centre, its choice and the contact's body decided here.
                let (bits, from) = (prev.to_bits(), crossings.len());
                let slips = states().map(|y| sys.centre_slip(body, y));
                reversals(j, prev, slips, &mut crossings);
                shared = Some((body, bits, from..crossings.len(), *prev));
            } else {
                reversals(
                    j,
                    prev,
                    states().map(|y| sys.slip_speed(j, y)),
                    &mut crossings,
                );
            }
        }
        crossings.sort_unstable();
        let failure = crossings.iter().find_map(|&(i, j)| {
            let c = &m.contacts[j];
            (c.law == Law::Paper)
                .then(|| self.sticks(s.t[i], c.body, s.state(i), s.forces(i)))
                .flatten()
                .map(|f| (i, f))
        });
        self.crossings = crossings;
        failure
    }

    /// Whether every sample of `s` is within the bounds of [`Guard::check_bounds`], in one
    /// branch-free pass (the start taken from the first sample, as the samples' check would).
    fn within(&mut self, s: &Samples<'_>) -> bool {
        let finite = s.states.iter().fold(true, |a, v| a & v.is_finite())
            & s.forces
                .iter()
                .fold(true, |a, f| a & (f.abs() <= MAX_FORCE_P0));
        if !finite || s.is_empty() {
            return finite;
        }
        let start = self.start.get_or_insert_with(|| s.state(0).to_vec());
        let mut inside = true;
        for (b, body) in self.model.bodies.iter().enumerate() {
            let o = crate::model::BODY_DOF * b;
            let size = reach(body);
            let (x0, y0, size2) = (start[o], start[o + 1], size * size);
            for y in s.states.chunks_exact(s.dim) {
                let (dx, dy) = (y[o] - x0, y[o + 1] - y0);
                inside &= dx * dx + dy * dy <= size2;
            }
        }
        inside
    }

    /// The rule's bounds at one sample: finite, forces within [`MAX_FORCE_P0`], bodies
    /// within their size of where they started.
    fn check_bounds(&mut self, t: f64, y: &[f64], forces: &[f64]) -> Option<RunError> {
        let m = self.model;
        if !(y.iter().all(|v| v.is_finite()) && forces.iter().all(|v| v.is_finite())) {
            return Some(RunError::diverged(m, t, Diverged::NonFinite, y));
        }
        for (c, f) in m.contacts.iter().zip(forces) {
            if f.abs() > MAX_FORCE_P0 {
                return Some(RunError::LeftPhysics {
                    t,
                    what: format!(
                        "contact `{}` carries N = {} P0, more than {} P0",
                        c.name,
                        readable(*f),
                        readable(MAX_FORCE_P0)
                    ),
                });
            }
        }
        let start = self.start.get_or_insert_with(|| y.to_vec());
        for (b, body) in m.bodies.iter().enumerate() {
            let o = crate::model::BODY_DOF * b;
            let (dx, dy) = (y[o] - start[o], y[o + 1] - start[o + 1]);
            let size = reach(body);
            // Squared lengths per sample (no hypot); the distance only for the message.
            if dx * dx + dy * dy > size * size {
                let moved = dx.hypot(dy);
                return Some(RunError::LeftPhysics {
                    t,
                    what: format!(
                        "body `{}` has moved {} m from where it started, more than its size {} m",
                        body.name,
                        readable(moved),
                        readable(size)
                    ),
                });
            }
        }
        None
    }

    /// The rule's sticking part at one sample (after its bounds): a slip speed that reaches
    /// zero or changes sign where friction holds the body.
    fn check_slip(&mut self, t: f64, y: &[f64], forces: &[f64]) -> Option<RunError> {
        self.jump?;
        let m = self.model;
        let mut failure = None;
        for j in 0..m.contacts.len() {
            let s = self.slip(j, y);
            let p = self.prev[j];
            self.prev[j] = s;
            if crossed(p, s) && failure.is_none() && m.contacts[j].law == Law::Paper {
                failure = self.sticks(t, m.contacts[j].body, y, forces);
            }
        }
        failure
    }
}

impl<O: Observer + ?Sized> Observer for Guard<'_, O> {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        if let Some(f) = self.check(t, state, forces) {
            self.failure = Some(f);
            return Err(std::io::Error::other("the run broke the physics rule"));
        }
        self.inner.sample(t, state, forces)
    }

    /// The rule at each sample, then the samples before the first that breaks it to `inner`.
    fn samples(&mut self, s: &Samples<'_>) -> Result<(), Stopped> {
        let broken = self.check_all(s);
        let n = broken.as_ref().map_or(s.len(), |b| b.0);
        // An inner failure before the broken sample stops the run first, as sample by sample.
        self.inner.samples(&s.prefix(n))?;
        match broken {
            None => Ok(()),
            Some((at, f)) => {
                self.failure = Some(f);
                Err(Stopped {
                    at,
                    error: std::io::Error::other("the run broke the physics rule"),
                })
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::Discard;

    fn case3() -> crate::Scene {
        let p = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/paper/case3.toml");
        crate::Scene::load(std::path::Path::new(p)).unwrap()
    }

    /// Samples at rest in the reference state with `edit` applied to the second one.
    fn second_sample(model: &Model, edit: impl Fn(&mut [f64], &mut [f64])) -> Option<RunError> {
        let mut inner = Discard;
        let mut g = Guard::new(model, &mut inner);
        let mut y = model.reference_state();
        y[3] = 0.5 * model.disc_speed;
        let mut f = vec![1.0; model.contacts.len()];
        g.sample(0.0, &y, &f).unwrap();
        edit(&mut y, &mut f);
        g.sample(1e-6, &y, &f).err()?;
        g.failure
    }

    /// Counts the samples it takes, failing at the `fail_at`-th if given.
    struct Count(usize, Option<usize>);

    impl Observer for Count {
        fn sample(&mut self, _: f64, _: &[f64], _: &[f64]) -> std::io::Result<()> {
            if self.1 == Some(self.0) {
                return Err(std::io::Error::other("inner"));
            }
            self.0 += 1;
            Ok(())
        }
    }

    /// Ten samples at rest in the reference state, sample 6's force at `f6` and its slip
    /// speed times `slip6`, each to the guard on its own and as one batch, with `inner`
    /// failing at its `fail_at`-th: what the inner observer took, where it stopped and the
    /// guard's failure, both ways.
    fn both_ways(
        f6: f64,
        slip6: f64,
        fail_at: Option<usize>,
    ) -> [(usize, Option<String>, String); 2] {
        let s = case3();
        let m = &s.model;
        let (dim, nc) = (m.state_len(), m.contacts.len());
        let mut y = m.reference_state();
        y[3] = 0.5 * m.disc_speed;
        let mut states: Vec<f64> = (0..10).flat_map(|_| y.clone()).collect();
        states[6 * dim + 3] = m.disc_speed * (1.0 - 0.5 * slip6);
        let mut forces = vec![1.0; 10 * nc];
        forces[6 * nc] = f6;
        let t: Vec<f64> = (0..10).map(|i| i as f64 * 1e-6).collect();
        let batch = Samples {
            t: &t,
            states: &states,
            forces: &forces,
            dim,
            nc,
        };
        let one = {
            let mut inner = (Count(0, fail_at), Count(0, None));
            let mut g = Guard::new(m, &mut inner);
            let stop = (0..10).find(|&i| g.sample(t[i], batch.state(i), batch.forces(i)).is_err());
            let failure = g.failure.take().map(|f| f.to_string());
            (inner.1 .0, failure, format!("{stop:?}"))
        };
        let many = {
            let mut inner = (Count(0, fail_at), Count(0, None));
            let mut g = Guard::new(m, &mut inner);
            let stop = g.samples(&batch).err().map(|s| s.at);
            let failure = g.failure.take().map(|f| f.to_string());
            (inner.1 .0, failure, format!("{stop:?}"))
        };
        [one, many]
    }

    #[test]
    fn a_batch_stops_where_single_samples_stop() {
        let [one, many] = both_ways(1.0, 1.0, None);
        assert_eq!(one, (10, None, "None".into()));
        assert_eq!(many, one);
        // The guard stops at sample 6: the chain behind it took samples 0 to 5.
        let [one, many] = both_ways(2000.0, 1.0, None);
        assert_eq!(one.0, 6);
        assert!(
            one.1.as_ref().unwrap().contains("carries N = 2000 P0"),
            "{one:?}"
        );
        assert_eq!(many, one);
        // The chain's first observer fails at sample 3, before the guard would: the second
        // took samples 0 to 2, and the guard reports nothing.
        let [one, many] = both_ways(2000.0, 1.0, Some(3));
        assert_eq!(one, (3, None, "Some(3)".into()));
        assert_eq!(many, one);
        // ... and after it: the guard's failure stands.
        let [one, many] = both_ways(2000.0, 1.0, Some(8));
        assert_eq!(one.0, 6);
        assert!(one.1.is_some());
        assert_eq!(many, one);
        // A slip reversal at sample 6 where friction holds the pad: it sticks there.
        let [one, many] = both_ways(1.0, -0.02, None);
        assert_eq!(one.0, 6);
        assert!(
            one.1.as_ref().unwrap().contains("slides at the disc speed"),
            "{one:?}"
        );
        assert_eq!(many, one);
    }

    #[test]
    fn the_rule_stops_forces_and_displacements_beyond_the_physics() {
        let s = case3();
        let m = &s.model;
        assert!(second_sample(m, |_, f| f[1] = 999.0).is_none());
        let e = second_sample(m, |_, f| f[1] = 1001.0).unwrap();
        assert!(
            e.to_string().contains("`trailing` carries N = 1001 P0"),
            "{e}"
        );
        // The pad is 0.1 m wide: 0.09 m away is within its size, 0.11 m is not.
        assert!(second_sample(m, |y, _| y[0] += 0.09).is_none());
        let e = second_sample(m, |y, _| y[0] += 0.11).unwrap();
        assert!(e.to_string().contains("body `pad` has moved 0.11 m"), "{e}");
        let e = second_sample(m, |y, _| y[4] = f64::NAN).unwrap();
        assert!(
            matches!(
                e,
                RunError::Diverged {
                    reason: Diverged::NonFinite,
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn a_slip_reversal_passes_and_a_held_body_sticks() {
        let s = case3();
        let m = &s.model;
        // At the reference state the supports are unstretched: nothing but friction acts
        // along x, so friction holds a pad that reaches the disc speed.
        let e = second_sample(m, |y, _| y[3] = 1.01 * m.disc_speed).unwrap();
        assert!(matches!(e, RunError::Sticks { .. }), "{e}");
        // Pulled 1 mm along x the supports push with ~2e4 N, more than mu N = 780 N:
        // the slip reverses and the run goes on.
        assert!(second_sample(m, |y, _| {
            y[3] = 1.01 * m.disc_speed;
            y[0] += 1e-3;
        })
        .is_none());
    }
}
