//! The right-hand side over any dual [`Scalar`], for exact derivatives: the state Jacobian
//! (one `Dual64` pass per state component), derivatives with respect to the model's numbers
//! ([`Param`], one seeded pass) and higher directional derivatives (`HyperDual64`,
//! `HyperHyperDual64` through [`System::derivative_dual`]).
//!
//! The element laws are the ones the f64 paths call (`laws`, generic over the scalar), so
//! the derivatives are those of the simulated model, exact to rounding. Jumps are decided on
//! the real part: a frozen hard switch and Coulomb's sign give the one-sided derivative of
//! the side the ODE is on (as it freezes them between events). A custom [`ContactLaw`] is
//! f64-only: its [`ContactLaw::partials`] (or Richardson differences) enter at first order.

use super::System;
use crate::laws::{richardson_partials, ContactKinematics, FrictionNumber, Scalar};
use crate::model::{Anchor, Law, Slip, BODY_DOF};
use nalgebra::DMatrix;
use num_dual::{Dual64, HyperDual64};

/// A number of the model that enters the right-hand side; indices are the model's spring,
/// contact or body order, `axis` 0 = x, 1 = y.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Param {
    SpringK(usize),
    SpringC(usize),
    SpringFreeLength(usize),
    /// Attachment point on the spring's body (body frame, m).
    SpringPoint(usize, usize),
    /// The anchor: a ground point (world, m) or a point of the anchoring body (its frame).
    SpringAnchor(usize, usize),
    ContactK(usize),
    ContactC(usize),
    ContactFreeLength(usize),
    /// `sigma` of a smooth contact switch (1/m).
    ContactSigma(usize),
    /// Contact point on the contact's body (body frame, m).
    ContactPoint(usize, usize),
    /// Level of the contact's disc face (world y, m).
    FaceLevel(usize),
    Mass(usize),
    Inertia(usize),
    /// A number of the friction law of the paper's contacts.
    Friction(FrictionNumber),
    DiscSpeed,
}

/// How exact [`System::derivative_dual`] is for a model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Exactness {
    /// Every law is generic: derivatives of every order exact to rounding.
    Exact,
    /// A custom law gives exact first partials: the Jacobian is exact, higher orders miss
    /// that law's curvature.
    FirstOrder,
    /// A custom law without partials: Richardson differences, with an error estimate.
    Estimated,
}

/// The model's numbers as scalars `D`: constants, or one of them seeded.
struct Seed<D> {
    param: Option<(Param, D)>,
    /// Custom laws' partials plus their error estimates (for the Jacobian's error).
    bump: bool,
}

impl<D: Scalar> Seed<D> {
    #[inline(always)]
    fn get(&self, p: Param, x: f64) -> D {
        match self.param {
            Some((q, v)) if q == p => v,
            _ => D::from(x),
        }
    }
    #[inline(always)]
    fn point(&self, p: impl Fn(usize) -> Param, v: nalgebra::Vector2<f64>) -> [D; 2] {
        [self.get(p(0), v.x), self.get(p(1), v.y)]
    }
}

/// Pose and velocities of one body over `D`.
#[derive(Clone, Copy)]
struct FrameD<D> {
    x: D,
    y: D,
    c: D,
    s: D,
    vx: D,
    vy: D,
    w: D,
}

impl<D: Scalar> FrameD<D> {
    fn at(y: &[D], b: usize) -> Self {
        let o = BODY_DOF * b;
        let (s, c) = y[o + 2].sin_cos();
        FrameD {
            x: y[o],
            y: y[o + 1],
            c,
            s,
            vx: y[o + 3],
            vy: y[o + 4],
            w: y[o + 5],
        }
    }
    /// Body point -> (world point, lever arm).
    fn point(&self, p: [D; 2]) -> ([D; 2], [D; 2]) {
        let r = [
            self.c * p[0] - self.s * p[1],
            self.s * p[0] + self.c * p[1],
        ];
        ([self.x + r[0], self.y + r[1]], r)
    }
    fn velocity(&self, r: [D; 2]) -> [D; 2] {
        [self.vx - self.w * r[1], self.vy + self.w * r[0]]
    }
}

#[inline(always)]
fn cross<D: Scalar>(r: [D; 2], f: [D; 2]) -> D {
    r[0] * f[1] - r[1] * f[0]
}

impl System<'_> {
    /// dy/dt (as [`System::derivative`]) over any dual scalar `D`: seed `y` with derivative
    /// directions to get exact directional derivatives of every order the type carries
    /// (`Dual64`: first; `HyperDual64`: second, B(x, y); `HyperHyperDual64`: third,
    /// C(x, y, z)). `y` and `dy` hold 6 per body. See [`System::exactness`].
    pub fn derivative_dual<D: Scalar>(&self, y: &[D], engaged: &[bool], dy: &mut [D]) {
        self.rhs_of(y, engaged, &Seed { param: None, bump: false }, dy)
    }

    /// [`System::derivative_dual`] with the model number `p` taking the value `value`
    /// (seed its derivative part to differentiate with respect to `p`; mixed state-parameter
    /// derivatives with a hyper-dual `D`).
    pub fn derivative_param_dual<D: Scalar>(
        &self,
        y: &[D],
        engaged: &[bool],
        p: Param,
        value: D,
        dy: &mut [D],
    ) {
        let seed = Seed {
            param: Some((p, value)),
            bump: false,
        };
        self.rhs_of(y, engaged, &seed, dy)
    }

    /// The full state Jacobian d(dy/dt)/dy at `y` (6 per body, hard switches frozen at
    /// `engaged`), exact to rounding: one `Dual64` pass per state component. With a custom
    /// law it is exact only if the law gives [`crate::laws::ContactLaw::partials`]
    /// ([`System::jacobian_error`] estimates the error otherwise).
    pub fn jacobian(&self, y: &[f64], engaged: &[bool]) -> DMatrix<f64> {
        self.jacobian_seeded(y, engaged, false)
    }

    /// Entrywise error estimate of [`System::jacobian`]: zero where every law is generic or
    /// gives exact partials (rounding aside), else the change when every Richardson partial
    /// moves by its own error estimate.
    pub fn jacobian_error(&self, y: &[f64], engaged: &[bool]) -> DMatrix<f64> {
        let n = BODY_DOF * self.model.bodies.len();
        if self.exactness() != Exactness::Estimated {
            return DMatrix::zeros(n, n);
        }
        let a = self.jacobian_seeded(y, engaged, false);
        let b = self.jacobian_seeded(y, engaged, true);
        (b - a).abs()
    }

    fn jacobian_seeded(&self, y: &[f64], engaged: &[bool], bump: bool) -> DMatrix<f64> {
        let n = BODY_DOF * self.model.bodies.len();
        let mut j = DMatrix::zeros(n, n);
        let mut yd: Vec<Dual64> = y[..n].iter().map(|&v| Dual64::from(v)).collect();
        let mut dy = vec![Dual64::from(0.0); n];
        let seed = Seed { param: None, bump };
        for c in 0..n {
            yd[c].eps = 1.0;
            self.rhs_of(&yd, engaged, &seed, &mut dy);
            yd[c].eps = 0.0;
            for (r, d) in dy.iter().enumerate() {
                j[(r, c)] = d.eps;
            }
        }
        j
    }

    /// d(dy/dt)/dp at `y`: the right-hand side's derivative with respect to the model number
    /// `p`, exact (one seeded `Dual64` pass). `None` if `p` is not a number of this model.
    pub fn param_derivative(&self, y: &[f64], engaged: &[bool], p: Param) -> Option<Vec<f64>> {
        let v = self.param_value(p)?;
        let n = BODY_DOF * self.model.bodies.len();
        let yd: Vec<Dual64> = y[..n].iter().map(|&v| Dual64::from(v)).collect();
        let mut dy = vec![Dual64::from(0.0); n];
        self.derivative_param_dual(&yd, engaged, p, Dual64::new(v, 1.0), &mut dy);
        Some(dy.iter().map(|d| d.eps).collect())
    }

    /// dJ/dp at `y`: the state Jacobian's derivative with respect to the model number `p`,
    /// exact (one `HyperDual64` pass per state component). `None` if `p` is not a number of
    /// this model.
    pub fn jacobian_param(&self, y: &[f64], engaged: &[bool], p: Param) -> Option<DMatrix<f64>> {
        let v = self.param_value(p)?;
        let n = BODY_DOF * self.model.bodies.len();
        let mut j = DMatrix::zeros(n, n);
        let mut yd: Vec<HyperDual64> = y[..n].iter().map(|&v| HyperDual64::from(v)).collect();
        let mut dy = vec![HyperDual64::from(0.0); n];
        let pv = HyperDual64::new(v, 0.0, 1.0, 0.0);
        for c in 0..n {
            yd[c].eps1 = 1.0;
            self.derivative_param_dual(&yd, engaged, p, pv, &mut dy);
            yd[c].eps1 = 0.0;
            for (r, d) in dy.iter().enumerate() {
                j[(r, c)] = d.eps1eps2;
            }
        }
        Some(j)
    }

    /// How exact the dual evaluation is for this model (see [`Exactness`]).
    pub fn exactness(&self) -> Exactness {
        let probe = ContactKinematics::default();
        let mut out = Exactness::Exact;
        for ct in &self.model.contacts {
            if let Law::Custom(law) = &ct.law {
                if law.0.partials(&probe, true).is_some() {
                    out = out.max_with(Exactness::FirstOrder);
                } else {
                    out = Exactness::Estimated;
                }
            }
        }
        out
    }

    /// The current value of model number `p`, `None` if the model has no such number.
    pub fn param_value(&self, p: Param) -> Option<f64> {
        let m = self.model;
        let axis = |v: nalgebra::Vector2<f64>, a: usize| (a < 2).then(|| v[a]);
        match p {
            Param::SpringK(i) => m.springs.get(i).map(|s| s.k),
            Param::SpringC(i) => m.springs.get(i).map(|s| s.c),
            Param::SpringFreeLength(i) => m.springs.get(i).map(|s| s.free_length),
            Param::SpringPoint(i, a) => m.springs.get(i).and_then(|s| axis(s.point, a)),
            Param::SpringAnchor(i, a) => m.springs.get(i).and_then(|s| match s.anchor {
                Anchor::Ground(g) => axis(g, a),
                Anchor::Body { point, .. } => axis(point, a),
            }),
            Param::ContactK(j) => m.contacts.get(j).map(|c| c.spring.k),
            Param::ContactC(j) => m.contacts.get(j).map(|c| c.spring.c),
            Param::ContactFreeLength(j) => m.contacts.get(j).map(|c| c.spring.free_length),
            Param::ContactSigma(j) => m.contacts.get(j).and_then(|c| match c.spring.switch {
                crate::laws::Switch::Smooth { sigma } => Some(sigma),
                crate::laws::Switch::Hard => None,
            }),
            Param::ContactPoint(j, a) => m.contacts.get(j).and_then(|c| axis(c.point, a)),
            Param::FaceLevel(j) => m.contacts.get(j).map(|c| c.face.level),
            Param::Mass(b) => m.bodies.get(b).map(|b| b.mass),
            Param::Inertia(b) => m.bodies.get(b).map(|b| b.inertia),
            Param::Friction(which) => {
                let mut found = None;
                self.friction.map(|w, x| {
                    if w == which {
                        found = Some(x)
                    }
                });
                found
            }
            Param::DiscSpeed => Some(m.disc_speed),
        }
    }

    /// Every model number that enters this system's right-hand side (see [`Param`]).
    pub fn params(&self) -> Vec<Param> {
        let m = self.model;
        let mut out = Vec::new();
        for i in 0..m.springs.len() {
            out.extend([Param::SpringK(i), Param::SpringC(i), Param::SpringFreeLength(i)]);
            out.extend((0..2).map(|a| Param::SpringPoint(i, a)));
            out.extend((0..2).map(|a| Param::SpringAnchor(i, a)));
        }
        for j in 0..m.contacts.len() {
            out.extend([Param::ContactK(j), Param::ContactC(j), Param::ContactFreeLength(j)]);
            out.push(Param::ContactSigma(j));
            out.extend((0..2).map(|a| Param::ContactPoint(j, a)));
            out.push(Param::FaceLevel(j));
        }
        for b in 0..m.bodies.len() {
            out.extend([Param::Mass(b), Param::Inertia(b)]);
        }
        let mut fr = Vec::new();
        self.friction.map(|w, _| fr.push(Param::Friction(w)));
        out.extend(fr);
        out.push(Param::DiscSpeed);
        out.retain(|&p| self.param_value(p).is_some());
        out
    }

    /// The general right-hand side over `D`, model numbers from `seed`.
    fn rhs_of<D: Scalar>(&self, y: &[D], engaged: &[bool], seed: &Seed<D>, dy: &mut [D]) {
        let m = self.model;
        let nb = m.bodies.len();
        let zero = D::from(0.0);
        let fr: Vec<FrameD<D>> = (0..nb).map(|b| FrameD::at(y, b)).collect();
        let mut q = vec![zero; 3 * nb];
        // Support springs (Kelvin-Voigt), reaction on the anchoring body if any.
        for (i, s) in m.springs.iter().enumerate() {
            let f = &fr[s.body];
            let (p, r) = f.point(seed.point(|a| Param::SpringPoint(i, a), s.point));
            let (a, va, ra) = match &s.anchor {
                Anchor::Ground(g) => (seed.point(|x| Param::SpringAnchor(i, x), *g), [zero; 2], None),
                Anchor::Body { body, point } => {
                    let fa = &fr[*body];
                    let (a, ra) = fa.point(seed.point(|x| Param::SpringAnchor(i, x), *point));
                    (a, fa.velocity(ra), Some((*body, ra)))
                }
            };
            let v = f.velocity(r);
            let force = crate::laws::spring_damper_force_of(
                [p[0] - a[0], p[1] - a[1]],
                [v[0] - va[0], v[1] - va[1]],
                seed.get(Param::SpringK(i), s.k),
                seed.get(Param::SpringC(i), s.c),
                seed.get(Param::SpringFreeLength(i), s.free_length),
            );
            add(&mut q, s.body, r, force, D::from(1.0));
            if let Some((b2, ra)) = ra {
                add(&mut q, b2, ra, force, D::from(-1.0));
            }
        }
        // Contacts: the paper's law over D, or a custom law at first order.
        let friction = self.friction.map(|w, x| seed.get(Param::Friction(w), x));
        let speed = seed.get(Param::DiscSpeed, m.disc_speed);
        for (j, ct) in m.contacts.iter().enumerate() {
            let f = &fr[ct.body];
            let (p, r) = f.point(seed.point(|a| Param::ContactPoint(j, a), ct.point));
            let l = (p[1] - seed.get(Param::FaceLevel(j), ct.face.level)) * ct.face.normal;
            let vx = match m.slip {
                Slip::Centre => f.vx,
                Slip::ContactPoint => f.vx - f.w * r[1],
            };
            let dl_dt = (f.vy + f.w * r[0]) * ct.face.normal;
            let v_slip = speed - vx;
            let (n, t) = match &ct.law {
                Law::Paper => {
                    let nums = crate::laws::ContactNumbers {
                        k: seed.get(Param::ContactK(j), ct.spring.k),
                        c: seed.get(Param::ContactC(j), ct.spring.c),
                        free_length: seed.get(Param::ContactFreeLength(j), ct.spring.free_length),
                        sigma: match ct.spring.switch {
                            crate::laws::Switch::Hard => None,
                            crate::laws::Switch::Smooth { sigma } => {
                                Some(seed.get(Param::ContactSigma(j), sigma))
                            }
                        },
                    };
                    let n = nums.normal_frozen_at(l, dl_dt, engaged[j]);
                    (n, friction.mu_of(v_slip) * n)
                }
                Law::Custom(law) => {
                    let kin = ContactKinematics {
                        l: l.re(),
                        dl_dt: dl_dt.re(),
                        v_slip: v_slip.re(),
                    };
                    let (n0, t0) = law.0.forces_frozen(&kin, engaged[j]);
                    let g = match law.0.partials(&kin, engaged[j]) {
                        Some(g) => g,
                        None => {
                            let (mut g, e) = richardson_partials(law.0.as_ref(), &kin, engaged[j]);
                            if seed.bump {
                                for (gr, er) in g.iter_mut().zip(e) {
                                    gr.iter_mut().zip(er).for_each(|(x, e)| *x += e);
                                }
                            }
                            g
                        }
                    };
                    let d = [l - kin.l, dl_dt - kin.dl_dt, v_slip - kin.v_slip];
                    let lin = |v0: f64, g: [f64; 3]| {
                        d[0] * g[0] + d[1] * g[1] + d[2] * g[2] + v0
                    };
                    let t = if self.slide { lin(t0, g[1]) } else { zero };
                    (lin(n0, g[0]), t)
                }
            };
            add(&mut q, ct.body, r, [t, n * ct.face.normal], D::from(1.0));
        }
        if let Some(c) = &self.rayleigh {
            let n = 3 * nb;
            for (i, qi) in q.iter_mut().enumerate() {
                for jv in 0..n {
                    let cij = c.get(i, jv);
                    if cij != 0.0 {
                        *qi -= y[BODY_DOF * (jv / 3) + 3 + jv % 3] * cij;
                    }
                }
            }
        }
        for (b, body) in m.bodies.iter().enumerate() {
            let o = BODY_DOF * b;
            dy[o] = y[o + 3];
            dy[o + 1] = y[o + 4];
            dy[o + 2] = y[o + 5];
            let mass = seed.get(Param::Mass(b), body.mass);
            dy[o + 3] = q[3 * b] / mass;
            dy[o + 4] = q[3 * b + 1] / mass;
            dy[o + 5] = if body.locked_rotation {
                zero
            } else {
                q[3 * b + 2] / seed.get(Param::Inertia(b), body.inertia)
            };
        }
    }
}

/// Add `sign` times force `f` at lever arm `r` to body `b`'s loads.
#[inline(always)]
fn add<D: Scalar>(q: &mut [D], b: usize, r: [D; 2], f: [D; 2], sign: D) {
    q[3 * b] += f[0] * sign;
    q[3 * b + 1] += f[1] * sign;
    q[3 * b + 2] += cross(r, f) * sign;
}

impl Exactness {
    fn max_with(self, other: Exactness) -> Exactness {
        use Exactness::*;
        match (self, other) {
            (Estimated, _) | (_, Estimated) => Estimated,
            (FirstOrder, _) | (_, FirstOrder) => FirstOrder,
            _ => Exact,
        }
    }
}

/// Set model number `p` of `model` to `value` (the inverse of [`System::param_value`], for
/// differences and continuation); false if the model has no such number. `Param::Friction`
/// sets the model's own friction law.
pub fn set_param(model: &mut crate::model::Model, p: Param, value: f64) -> bool {
    let set_axis = |v: &mut nalgebra::Vector2<f64>, a: usize| {
        if a < 2 {
            v[a] = value;
        }
        a < 2
    };
    match p {
        Param::SpringK(i) => model.springs.get_mut(i).map(|s| s.k = value).is_some(),
        Param::SpringC(i) => model.springs.get_mut(i).map(|s| s.c = value).is_some(),
        Param::SpringFreeLength(i) => {
            model.springs.get_mut(i).map(|s| s.free_length = value).is_some()
        }
        Param::SpringPoint(i, a) => model.springs.get_mut(i).is_some_and(|s| set_axis(&mut s.point, a)),
        Param::SpringAnchor(i, a) => model.springs.get_mut(i).is_some_and(|s| match &mut s.anchor {
            Anchor::Ground(g) => set_axis(g, a),
            Anchor::Body { point, .. } => set_axis(point, a),
        }),
        Param::ContactK(j) => model.contacts.get_mut(j).map(|c| c.spring.k = value).is_some(),
        Param::ContactC(j) => model.contacts.get_mut(j).map(|c| c.spring.c = value).is_some(),
        Param::ContactFreeLength(j) => model
            .contacts
            .get_mut(j)
            .map(|c| c.spring.free_length = value)
            .is_some(),
        Param::ContactSigma(j) => model.contacts.get_mut(j).is_some_and(|c| match &mut c.spring.switch {
            crate::laws::Switch::Smooth { sigma } => {
                *sigma = value;
                true
            }
            crate::laws::Switch::Hard => false,
        }),
        Param::ContactPoint(j, a) => model.contacts.get_mut(j).is_some_and(|c| set_axis(&mut c.point, a)),
        Param::FaceLevel(j) => model.contacts.get_mut(j).map(|c| c.face.level = value).is_some(),
        Param::Mass(b) => model.bodies.get_mut(b).map(|b| b.mass = value).is_some(),
        Param::Inertia(b) => model.bodies.get_mut(b).map(|b| b.inertia = value).is_some(),
        Param::Friction(which) => {
            let mut hit = false;
            model.friction = model.friction.map(|w, x| {
                if w == which {
                    hit = true;
                    value
                } else {
                    x
                }
            });
            hit
        }
        Param::DiscSpeed => {
            model.disc_speed = value;
            true
        }
    }
}
