//! The right-hand side of the paper's pad (one body, two ground supports, two paper-law
//! contacts): the elements' numbers copied out of the model into one flat struct, so an
//! evaluation follows no pointer into the model and the laws stay those of `laws`.

use super::{cross, Frame, System};
use crate::laws::{coulomb, spring_damper_force, spring_force, ContactNumbers, Friction, Switch};
use crate::model::{Anchor, Face, Law, Model, Slip};
use nalgebra::Vector2;

/// The pad's element data, as the model has it.
#[derive(Clone, Copy, Debug)]
pub(super) struct Pad {
    support: [Support; 2],
    contact: [PadContact; 2],
    disc_speed: f64,
    slip: Slip,
    /// Coulomb's mu when the system's friction law is Coulomb's (decided here, not per call).
    coulomb: Option<f64>,
    /// The paper's own pad: smooth switches, Coulomb friction at the centre's slip; the
    /// evaluation then matches on none of them.
    pub(super) paper: bool,
    /// The switches' sigma (1/m) when `paper`.
    sigma: [f64; 2],
}

#[derive(Clone, Copy, Debug)]
struct Support {
    point: Vector2<f64>,
    anchor: Vector2<f64>,
    k: f64,
    c: f64,
    free_length: f64,
}

#[derive(Clone, Copy, Debug)]
struct PadContact {
    point: Vector2<f64>,
    face: Face,
    law: ContactNumbers<f64>,
}

impl Pad {
    /// The pad of `model`, if it is one: one body, two supports to the ground, two contacts
    /// with the paper's law.
    pub(super) fn of(model: &Model, friction: Friction) -> Option<Pad> {
        let ([s1, s2], [c1, c2]) = (&model.springs[..], &model.contacts[..]) else {
            return None;
        };
        if model.bodies.len() != 1 || [c1, c2].iter().any(|c| c.law != Law::Paper) {
            return None;
        }
        let support = |s: &crate::model::Spring| match s.anchor {
            Anchor::Ground(anchor) => Some(Support {
                point: s.point,
                anchor,
                k: s.k,
                c: s.c,
                free_length: s.free_length,
            }),
            Anchor::Body { .. } => None,
        };
        let contact = |c: &crate::model::Contact| PadContact {
            point: c.point,
            face: c.face,
            law: c.spring.numbers(),
        };
        let sigma = [c1, c2].map(|c| match c.spring.switch {
            Switch::Smooth { sigma } => Some(sigma),
            Switch::Hard => None,
        });
        let coulomb = match friction {
            Friction::Coulomb { mu } => Some(mu),
            _ => None,
        };
        Some(Pad {
            paper: coulomb.is_some()
                && model.slip == Slip::Centre
                && sigma.iter().all(Option::is_some),
            sigma: sigma.map(|s| s.unwrap_or(0.0)),
            support: [support(s1)?, support(s2)?],
            contact: [contact(c1), contact(c2)],
            disc_speed: model.disc_speed,
            slip: model.slip,
            coulomb,
        })
    }
}

impl System<'_> {
    /// Loads (Fx, Fy, moment) on the pad at state `y`, hard switches frozen at `engaged`,
    /// summed in the general assembly's order (the same numbers). With `DAMPED` false the
    /// dashpots are left out (the same numbers as with `c = 0`); with `PAPER` (only when
    /// `pad.paper`) the switches, friction law and slip are not looked at.
    #[inline(always)]
    pub(super) fn loads_pad<const DAMPED: bool, const PAPER: bool>(
        &self,
        pad: &Pad,
        y: &[f64],
        engaged: &[bool],
    ) -> [f64; 3] {
        let f = Frame::at(y, 0);
        let [s1, s2] = &pad.support;
        let (f1, m1) = support::<DAMPED>(&f, s1);
        let (f2, m2) = support::<DAMPED>(&f, s2);
        // With the slip at the centre both contacts share one friction coefficient.
        let centre = if PAPER {
            coulomb(pad.coulomb.unwrap_or(0.0), pad.disc_speed - f.vx)
        } else {
            self.mu(pad, pad.disc_speed - f.vx)
        };
        let [c3, c4] = &pad.contact;
        let [g3, g4] = pad.sigma;
        let (f3, m3) = self.pad_contact::<DAMPED, PAPER>(pad, &f, c3, centre, engaged[0], g3);
        let (f4, m4) = self.pad_contact::<DAMPED, PAPER>(pad, &f, c4, centre, engaged[1], g4);
        [
            f1.x + f2.x + f3.x + f4.x,
            f1.y + f2.y + f3.y + f4.y,
            m1 + m2 + m3 + m4,
        ]
    }

    /// Normal force (N) of the pad's two contacts at state `y` without dashpots, hard
    /// switches frozen at `engaged`: [`System::contact_forces`] on the pad's own numbers.
    #[inline(always)]
    pub(super) fn pad_normals(&self, pad: &Pad, y: &[f64], engaged: &[bool], out: &mut [f64]) {
        let f = Frame::at(y, 0);
        // The two contacts by index (a loop the compiler unrolls, bounds checked once).
        let (out, engaged) = (&mut out[..2], &engaged[..2]);
        for k in 0..2 {
            let c = &pad.contact[k];
            let l = c.face.length(f.point(c.point).0.y);
            out[k] = if pad.paper {
                c.law.normal_smooth(l, pad.sigma[k])
            } else {
                c.law.normal_frozen(l, engaged[k])
            };
        }
    }

    /// The friction coefficient at slip speed `v`: Coulomb's law without the law's match.
    #[inline(always)]
    fn mu(&self, pad: &Pad, v: f64) -> f64 {
        match pad.coulomb {
            Some(mu) => crate::laws::coulomb(mu, v),
            None => self.friction.mu(v),
        }
    }

    /// Contact `c`'s force on the pad in frame `f` and its moment (`centre`: the friction
    /// coefficient at the centre's slip; `sigma`: its switch's when `PAPER`).
    #[inline(always)]
    fn pad_contact<const DAMPED: bool, const PAPER: bool>(
        &self,
        pad: &Pad,
        f: &Frame,
        c: &PadContact,
        centre: f64,
        engaged: bool,
        sigma: f64,
    ) -> (Vector2<f64>, f64) {
        let (p, r) = f.point(c.point);
        let l = c.face.length(p.y);
        let n = match (DAMPED, PAPER) {
            (true, true) => {
                let dl_dt = c.face.normal * (f.vy + f.w * r.x);
                c.law.normal_smooth_at(l, dl_dt, sigma)
            }
            (true, false) => {
                let dl_dt = c.face.normal * (f.vy + f.w * r.x);
                c.law.normal_frozen_at(l, dl_dt, engaged)
            }
            (false, true) => c.law.normal_smooth(l, sigma),
            (false, false) => c.law.normal_frozen(l, engaged),
        };
        let mu = match pad.slip {
            _ if PAPER => centre,
            Slip::Centre => centre,
            Slip::ContactPoint => self.mu(pad, pad.disc_speed - (f.vx - f.w * r.y)),
        };
        let force = Vector2::new(mu * n, c.face.normal * n);
        (force, cross(r, force))
    }
}

/// Support `s`'s force on the pad in frame `f` and its moment.
#[inline(always)]
fn support<const DAMPED: bool>(f: &Frame, s: &Support) -> (Vector2<f64>, f64) {
    let (p, r) = f.point(s.point);
    let force = if DAMPED {
        spring_damper_force(p, s.anchor, f.velocity(r), s.k, s.c, s.free_length)
    } else {
        spring_force(p, s.anchor, s.k, s.free_length)
    };
    (force, cross(r, force))
}

#[cfg(test)]
mod tests {
    use super::super::{tests::case3, Path, System};
    use crate::laws::Switch;

    #[test]
    fn the_pad_path_equals_the_general_path_for_either_switch_and_every_contact_state() {
        let (mut model, y) = case3();
        let mut seen = Vec::new();
        for hard in [false, true] {
            if hard {
                model
                    .contacts
                    .iter_mut()
                    .for_each(|c| c.spring.switch = Switch::Hard);
            }
            for engaged in [[true, true], [true, false], [false, true], [false, false]] {
                let mut sys = System::new(&model);
                assert!(sys.pad.is_some_and(|p| p.paper != hard), "hard {hard}");
                let (mut a, mut b, mut fa, mut fb) = ([0.0; 6], [0.0; 6], [0.0; 2], [0.0; 2]);
                sys.derivative(&y, &engaged, &mut a);
                sys.contact_forces(&y, &engaged, &mut fa);
                sys.path = Path::General;
                sys.derivative(&y, &engaged, &mut b);
                sys.contact_forces(&y, &engaged, &mut fb);
                assert_eq!((a, fa), (b, fb), "hard {hard}, engaged {engaged:?}");
                seen.push(a);
            }
        }
        // The hard switch's frozen states give four different loads.
        assert!((4..8).all(|i| (4..i).all(|j| seen[i][3..] != seen[j][3..])));
    }
}
