//! The equations of motion (paper eq. 4) as a first-order system on the model's state:
//! closed-form kinematics of each body, forces from `laws`, accelerations by Newton-Euler.

use crate::laws::{ContactKinematics, Friction};
use crate::model::{Anchor, Contact, Law, Model, Slip, Spring, BODY_DOF, MAX_BODIES};
use nalgebra::Vector2;

mod dual;
mod pad;
pub use dual::{set_param, Exactness, Param};

/// Body counts up to this keep their frames in a stack array (the paper's pad, the prior
/// particle, the bundled caliper); larger models use a heap buffer per evaluation.
const FAST_BODIES: usize = 3;

/// The model's right-hand side, with per-body constants precomputed.
#[derive(Clone, Debug)]
pub struct System<'m> {
    model: &'m Model,
    inv_mass: [f64; MAX_BODIES],
    inv_inertia: [f64; MAX_BODIES],
    friction: Friction,
    /// False with friction switched off: a custom contact law's tangential force is dropped.
    slide: bool,
    /// Every contact has the paper's law: the load assembly takes the branch-free loop.
    all_paper: bool,
    /// Rayleigh damping matrix at the start state (`None` without it, or where the start
    /// state cannot be found: `Simulation` and the stability analysis report that first).
    rayleigh: Option<std::sync::Arc<super::rayleigh::Damping>>,
    /// Which right-hand side `derivative` takes, decided once here rather than per call.
    path: Path,
    /// The paper's pad's element data, when the model is one (the fast path's own copy).
    pad: Option<pad::Pad>,
}

/// The right-hand side's code path for a model.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Path {
    /// One body on ground springs with the paper's law and no dashpot: the paper's own
    /// equations, with no velocity terms in the element laws.
    Undamped,
    /// As `Undamped`, with dashpots (Kelvin-Voigt rates in every element law).
    Damped,
    /// Anything else: custom laws, more bodies, Rayleigh damping.
    General,
}

/// Pose of one body: centre, cos and sin of its angle, and the velocities friction needs.
#[derive(Clone, Copy, Debug, Default)]
struct Frame {
    x: f64,
    y: f64,
    c: f64,
    s: f64,
    vx: f64,
    vy: f64,
    w: f64,
}

impl Frame {
    #[inline(always)]
    fn at(y: &[f64], b: usize) -> Frame {
        let o = BODY_DOF * b;
        let (s, c) = y[o + 2].sin_cos();
        Frame {
            x: y[o],
            y: y[o + 1],
            c,
            s,
            vx: y[o + 3],
            vy: y[o + 4],
            w: y[o + 5],
        }
    }
    /// Body point -> (world point, lever arm from the centre).
    #[inline(always)]
    fn point(&self, p: Vector2<f64>) -> (Vector2<f64>, Vector2<f64>) {
        let r = Vector2::new(self.c * p.x - self.s * p.y, self.s * p.x + self.c * p.y);
        (Vector2::new(self.x + r.x, self.y + r.y), r)
    }
    /// Velocity of the body point with lever arm `r`: `v + omega x r`.
    #[inline(always)]
    fn velocity(&self, r: Vector2<f64>) -> Vector2<f64> {
        Vector2::new(self.vx - self.w * r.y, self.vy + self.w * r.x)
    }
}

/// Support spring `s`'s force on its body (Kelvin-Voigt: Hooke plus dashpot), the body's
/// lever arm, and the anchoring body with its lever arm if any.
#[inline(always)]
fn support<const DAMPED: bool>(
    s: &Spring,
    fr: &[Frame],
) -> (Vector2<f64>, Vector2<f64>, Option<(usize, Vector2<f64>)>) {
    let f = &fr[s.body];
    let (p, r) = f.point(s.point);
    let (a, va, ra) = match &s.anchor {
        Anchor::Ground(a) => (*a, Vector2::zeros(), None),
        Anchor::Body { body, point } => {
            let fa = &fr[*body];
            let (a, ra) = fa.point(*point);
            (a, fa.velocity(ra), Some((*body, ra)))
        }
    };
    let force = if DAMPED {
        crate::laws::spring_damper_force(p, a, f.velocity(r) - va, s.k, s.c, s.free_length)
    } else {
        crate::laws::spring_force(p, a, s.k, s.free_length)
    };
    (force, r, ra)
}

/// Add every support spring's force and moment to `out` (3 per body), with the reaction on
/// the anchoring body if any (paper eq. 2). With `DAMPED` false no spring has a dashpot:
/// Hooke's law alone, no velocities (the same numbers as with `c = 0`).
#[inline(always)]
fn add_supports<const DAMPED: bool>(springs: &[Spring], fr: &[Frame], out: &mut [f64]) {
    for s in springs {
        let (f, r, ra) = support::<DAMPED>(s, fr);
        let o = 3 * s.body;
        out[o] += f.x;
        out[o + 1] += f.y;
        out[o + 2] += cross(r, f);
        if let Some((b2, ra)) = ra {
            let o = 3 * b2;
            out[o] -= f.x;
            out[o + 1] -= f.y;
            out[o + 2] -= cross(ra, f);
        }
    }
}

#[inline(always)]
fn cross(r: Vector2<f64>, f: Vector2<f64>) -> f64 {
    r.x * f.y - r.y * f.x
}

impl<'m> System<'m> {
    /// The system of `model`, with its friction law.
    pub fn new(model: &'m Model) -> Self {
        Self::with_friction(model, model.friction)
    }

    /// The system of `model` with another friction law for the paper's contacts (e.g. off,
    /// for frictionless statics; a custom law keeps its own friction unless it is off).
    pub fn with_friction(model: &'m Model, friction: Friction) -> Self {
        assert!(
            model.bodies.len() <= MAX_BODIES,
            "{} bodies: at most {MAX_BODIES}",
            model.bodies.len()
        );
        let mut inv_mass = [0.0; MAX_BODIES];
        let mut inv_inertia = [0.0; MAX_BODIES];
        for (b, body) in model.bodies.iter().enumerate() {
            inv_mass[b] = 1.0 / body.mass;
            inv_inertia[b] = if body.locked_rotation {
                0.0
            } else {
                1.0 / body.inertia
            };
        }
        let all_paper = model.contacts.iter().all(|c| c.law == Law::Paper);
        let undamped = model.springs.iter().all(|s| s.c == 0.0)
            && model.contacts.iter().all(|c| c.spring.c == 0.0);
        let rayleigh = super::rayleigh::Damping::of(model)
            .ok()
            .flatten()
            .map(std::sync::Arc::new);
        let fast = all_paper
            && model.bodies.len() == 1
            && model
                .springs
                .iter()
                .all(|s| matches!(s.anchor, Anchor::Ground(_)))
            && rayleigh.is_none();
        let path = match (fast, undamped) {
            (true, true) => Path::Undamped,
            (true, false) => Path::Damped,
            (false, _) => Path::General,
        };
        System {
            model,
            inv_mass,
            inv_inertia,
            friction,
            slide: !friction.is_off(),
            all_paper,
            rayleigh,
            path,
            pad: pad::Pad::of(model, friction),
        }
    }

    /// The model this system integrates.
    pub fn model(&self) -> &'m Model {
        self.model
    }

    /// Every force but the paper contacts' friction (custom laws keep theirs): what the
    /// stick-slip law (`mechanics::stick`) adds its phase-dependent friction to.
    pub(super) fn without_paper_friction(model: &'m Model) -> Self {
        let mut s = Self::with_friction(model, Friction::Coulomb { mu: 0.0 });
        s.slide = true;
        s
    }

    /// Lever arm and normal force of each contact at state `y`, hard switches frozen at
    /// `engaged` (for `mechanics::stick`).
    pub(super) fn contact_arms(
        &self,
        y: &[f64],
        engaged: &[bool],
        out: &mut [(Vector2<f64>, f64)],
    ) {
        self.with_frames(y, |fr| {
            for (j, ct) in self.model.contacts.iter().enumerate() {
                let (r, n, _) = self.contact(ct, &fr[ct.body], engaged[j]);
                out[j] = (r, n);
            }
        })
    }

    /// Every body's frame at state `y` (one sin_cos per body, however many points it holds),
    /// handed to `f`: on the stack up to [`FAST_BODIES`] bodies.
    #[inline(always)]
    fn with_frames<R>(&self, y: &[f64], f: impl FnOnce(&[Frame]) -> R) -> R {
        let nb = self.model.bodies.len();
        if nb <= FAST_BODIES {
            let mut fr = [Frame::default(); FAST_BODIES];
            for (b, fb) in fr.iter_mut().enumerate().take(nb) {
                *fb = Frame::at(y, b);
            }
            f(&fr[..nb])
        } else {
            let fr: Vec<Frame> = (0..nb).map(|b| Frame::at(y, b)).collect();
            f(&fr)
        }
    }

    /// Contact `ct`'s lever arm and (normal, tangential) force on its body with frame `f`,
    /// hard switches frozen at `engaged`: the one place every consumer evaluates a contact.
    #[inline(always)]
    fn contact(&self, ct: &Contact, f: &Frame, engaged: bool) -> (Vector2<f64>, f64, f64) {
        let m = self.model;
        let (p, r) = f.point(ct.point);
        let l = ct.face.length(p.y);
        let vx = match m.slip {
            Slip::Centre => f.vx,
            Slip::ContactPoint => f.vx - f.w * r.y,
        };
        let dl_dt = ct.face.normal * (f.vy + f.w * r.x);
        match &ct.law {
            Law::Paper => {
                let n = ct.spring.normal_force_frozen_at(l, dl_dt, engaged);
                (r, n, self.friction.mu(m.disc_speed - vx) * n)
            }
            Law::Custom(law) => {
                let kin = ContactKinematics {
                    l,
                    dl_dt,
                    v_slip: m.disc_speed - vx,
                };
                let (n, t) = law.0.forces_frozen(&kin, engaged);
                (r, n, if self.slide { t } else { 0.0 })
            }
        }
    }

    /// Slip speed `V - v_x` of contact `j` at state `y` (the model's [`Slip`] choice): the
    /// argument of the friction law.
    #[inline(always)]
    pub fn slip_speed(&self, j: usize, y: &[f64]) -> f64 {
        let m = self.model;
        let ct = &m.contacts[j];
        match m.slip {
            Slip::Centre => self.centre_slip(ct.body, y),
            Slip::ContactPoint => {
                let f = Frame::at(y, ct.body);
                m.disc_speed - (f.vx - f.w * f.point(ct.point).1.y)
            }
        }
    }

    /// Slip speed `V - v_x` of body `body`'s centre at state `y`: every contact's under
    /// [`Slip::Centre`].
    #[inline(always)]
    pub fn centre_slip(&self, body: usize, y: &[f64]) -> f64 {
        self.model.disc_speed - y[BODY_DOF * body + 3]
    }

    /// Spring length of each contact at state `y`.
    #[inline]
    pub fn contact_lengths(&self, y: &[f64], out: &mut [f64]) {
        self.with_frames(y, |fr| {
            for (j, ct) in self.model.contacts.iter().enumerate() {
                let (p, _) = fr[ct.body].point(ct.point);
                out[j] = ct.face.length(p.y);
            }
        })
    }

    /// Which contacts are engaged at `y`: a negative gap, or a law with no jump (a hard
    /// switch frozen on the side the state is on).
    pub fn engaged(&self, y: &[f64]) -> Vec<bool> {
        let mut gaps = vec![None; self.model.contacts.len()];
        self.contact_gaps(y, &mut gaps);
        gaps.iter().map(|g| g.is_none_or(|g| g < 0.0)).collect()
    }

    /// Event gap of each contact's law at state `y` (`None`: no jump, no events).
    pub fn contact_gaps(&self, y: &[f64], out: &mut [Option<f64>]) {
        self.with_frames(y, |fr| {
            for (j, ct) in self.model.contacts.iter().enumerate() {
                let (p, _) = fr[ct.body].point(ct.point);
                out[j] = ct.gap(ct.face.length(p.y));
            }
        })
    }

    /// Normal force of each contact at state `y` (N), hard switches frozen at `engaged`.
    #[inline]
    pub fn contact_forces(&self, y: &[f64], engaged: &[bool], out: &mut [f64]) {
        if self.path == Path::Undamped {
            // One body, no dashpot: the rate does not enter (the same bits as below).
            if let Some(pad) = &self.pad {
                return self.pad_normals(pad, y, engaged, out);
            }
            let f = Frame::at(y, 0);
            for ((ct, o), &e) in self.model.contacts.iter().zip(out).zip(engaged) {
                let (p, _) = f.point(ct.point);
                *o = ct.spring.normal_force_frozen(ct.face.length(p.y), e);
            }
            return;
        }
        if self.all_paper {
            return self.with_frames(y, |fr| {
                for (j, ct) in self.model.contacts.iter().enumerate() {
                    let f = &fr[ct.body];
                    let (p, r) = f.point(ct.point);
                    let dl_dt = ct.face.normal * (f.vy + f.w * r.x);
                    out[j] =
                        ct.spring
                            .normal_force_frozen_at(ct.face.length(p.y), dl_dt, engaged[j]);
                }
            });
        }
        self.with_frames(y, |fr| {
            for (j, ct) in self.model.contacts.iter().enumerate() {
                out[j] = self.contact(ct, &fr[ct.body], engaged[j]).1;
            }
        })
    }

    /// [`System::contact_forces`] of consecutive states (`dim` values each) into `out` (one
    /// force per contact each): the model's path decided once for all of them, and the
    /// pad's evaluation inlined in the loop.
    pub fn contact_forces_each(
        &self,
        states: &[f64],
        dim: usize,
        engaged: &[bool],
        out: &mut [f64],
    ) {
        let nc = self.model.contacts.len();
        if nc == 0 {
            return;
        }
        let each = states.chunks_exact(dim).zip(out.chunks_exact_mut(nc));
        match &self.pad {
            Some(pad) if self.path == Path::Undamped => {
                for (y, f) in each {
                    self.pad_normals(pad, y, engaged, f);
                }
            }
            _ => {
                for (y, f) in each {
                    self.contact_forces(y, engaged, f);
                }
            }
        }
    }

    /// Generalised forces (Fx, Fy, moment) on every body at state `y`, written into `out`
    /// (3 per body). Hard switches are frozen at `engaged` (see `laws::ContactLaw`).
    pub fn loads(&self, y: &[f64], engaged: &[bool], out: &mut [f64]) {
        self.with_frames(y, |fr| self.assemble(fr, engaged, out));
        // Rayleigh damping -C v (mechanics::rayleigh), off the fast path.
        if let Some(c) = &self.rayleigh {
            c.add_force(y, out);
        }
    }

    /// Load assembly on the frames `fr`.
    #[inline(always)]
    fn assemble(&self, fr: &[Frame], engaged: &[bool], out: &mut [f64]) {
        let m = self.model;
        out[..3 * fr.len()].fill(0.0);
        // Support springs (paper eq. 2), reaction on the anchoring body if any.
        add_supports::<true>(&m.springs, &fr[..], out);
        // Contact springs (eqs. 5, 6) and friction (eq. 3) at the contact points: the paper's
        // law inline when every contact has it (no per-contact branch), else through `contact`.
        if self.all_paper {
            for (j, ct) in m.contacts.iter().enumerate() {
                let f = &fr[ct.body];
                let (p, r) = f.point(ct.point);
                let dl_dt = ct.face.normal * (f.vy + f.w * r.x);
                let n = ct
                    .spring
                    .normal_force_frozen_at(ct.face.length(p.y), dl_dt, engaged[j]);
                let vx = match m.slip {
                    Slip::Centre => f.vx,
                    Slip::ContactPoint => f.vx - f.w * r.y,
                };
                let force =
                    Vector2::new(self.friction.mu(m.disc_speed - vx) * n, ct.face.normal * n);
                let o = 3 * ct.body;
                out[o] += force.x;
                out[o + 1] += force.y;
                out[o + 2] += cross(r, force);
            }
            return;
        }
        for (j, ct) in m.contacts.iter().enumerate() {
            let (r, n, t) = self.contact(ct, &fr[ct.body], engaged[j]);
            let force = Vector2::new(t, ct.face.normal * n);
            let o = 3 * ct.body;
            out[o] += force.x;
            out[o + 1] += force.y;
            out[o + 2] += cross(r, force);
        }
    }

    /// dy/dt at state `y` (paper eq. 4): velocities, then accelerations. Small enough to
    /// inline into an integrator's stages: only the paper-law fast path is inline, the
    /// general paths are one call away.
    #[inline(always)]
    pub fn derivative(&self, y: &[f64], engaged: &[bool], dy: &mut [f64]) {
        if self.path == Path::General {
            return self.derivative_general(y, engaged, dy);
        }
        // One body: six components each way, checked once here rather than at every index.
        let (Some(y), Some(dy)) = (
            y.first_chunk::<BODY_DOF>(),
            dy.first_chunk_mut::<BODY_DOF>(),
        ) else {
            panic!("the state of one body has {BODY_DOF} components")
        };
        let q = match self.path {
            Path::Undamped => self.loads_one::<false>(y, engaged),
            _ => self.loads_one::<true>(y, engaged),
        };
        dy[..3].copy_from_slice(&y[3..6]);
        dy[3] = q[0] * self.inv_mass[0];
        dy[4] = q[1] * self.inv_mass[0];
        dy[5] = q[2] * self.inv_inertia[0];
    }

    /// [`System::derivative`] off the paper-law fast path.
    #[inline(never)]
    fn derivative_general(&self, y: &[f64], engaged: &[bool], dy: &mut [f64]) {
        let nb = self.model.bodies.len();
        if nb <= FAST_BODIES {
            let mut q = [0.0; 3 * FAST_BODIES];
            self.loads(y, engaged, &mut q);
            self.accelerate(y, &q, dy);
        } else {
            let mut q = vec![0.0; 3 * nb];
            self.loads(y, engaged, &mut q);
            self.accelerate(y, &q, dy);
        }
    }

    /// [`System::loads`] for the fast path (one body, supports to the ground, every contact
    /// with the paper's law): the frame and the three load sums stay in registers, the law
    /// inline. With `DAMPED` false no element has a dashpot and the velocity terms are left
    /// out (the same numbers as with `c = 0`, at the undamped cost). The sums run in the
    /// general assembly's order, so the results are the same bits.
    #[inline(always)]
    fn loads_one<const DAMPED: bool>(&self, y: &[f64], engaged: &[bool]) -> [f64; 3] {
        let m = self.model;
        // The paper's pad (two supports, two contacts) on its own copy of the numbers.
        if let Some(pad) = &self.pad {
            return if pad.paper {
                self.loads_pad::<DAMPED, true>(pad, y, engaged)
            } else {
                self.loads_pad::<DAMPED, false>(pad, y, engaged)
            };
        }
        if let (Ok(springs), Ok(contacts)) = (
            <&[Spring; 2]>::try_from(&m.springs[..]),
            <&[Contact; 2]>::try_from(&m.contacts[..]),
        ) {
            return self.loads_of::<DAMPED>(y, springs, contacts, engaged);
        }
        self.loads_of::<DAMPED>(y, &m.springs, &m.contacts, engaged)
    }

    /// [`System::loads_one`] on these springs and contacts (fixed-size when the caller knows).
    #[inline(always)]
    fn loads_of<const DAMPED: bool>(
        &self,
        y: &[f64],
        springs: &[Spring],
        contacts: &[Contact],
        engaged: &[bool],
    ) -> [f64; 3] {
        let m = self.model;
        let f = Frame::at(y, 0);
        let (mut fx, mut fy, mut mz) = (0.0, 0.0, 0.0);
        for s in springs {
            let Anchor::Ground(a) = s.anchor else {
                unreachable!("the fast path has only ground anchors")
            };
            let (p, r) = f.point(s.point);
            let force = if DAMPED {
                crate::laws::spring_damper_force(p, a, f.velocity(r), s.k, s.c, s.free_length)
            } else {
                crate::laws::spring_force(p, a, s.k, s.free_length)
            };
            fx += force.x;
            fy += force.y;
            mz += cross(r, force);
        }
        for (ct, &engaged) in contacts.iter().zip(engaged) {
            let (p, r) = f.point(ct.point);
            let l = ct.face.length(p.y);
            let n = if DAMPED {
                let dl_dt = ct.face.normal * (f.vy + f.w * r.x);
                ct.spring.normal_force_frozen_at(l, dl_dt, engaged)
            } else {
                ct.spring.normal_force_frozen(l, engaged)
            };
            let vx = match m.slip {
                Slip::Centre => f.vx,
                Slip::ContactPoint => f.vx - f.w * r.y,
            };
            let force = Vector2::new(self.friction.mu(m.disc_speed - vx) * n, ct.face.normal * n);
            fx += force.x;
            fy += force.y;
            mz += cross(r, force);
        }
        [fx, fy, mz]
    }

    /// dy/dt from the loads `q` (3 per body): velocities, then Newton-Euler accelerations.
    #[inline(always)]
    pub(super) fn accelerate(&self, y: &[f64], q: &[f64], dy: &mut [f64]) {
        for b in 0..self.model.bodies.len() {
            let o = BODY_DOF * b;
            dy[o] = y[o + 3];
            dy[o + 1] = y[o + 4];
            dy[o + 2] = y[o + 5];
            dy[o + 3] = q[3 * b] * self.inv_mass[b];
            dy[o + 4] = q[3 * b + 1] * self.inv_mass[b];
            dy[o + 5] = q[3 * b + 2] * self.inv_inertia[b];
        }
    }

    /// Kinetic plus elastic energy (J): conserved when mu = 0 and no contact switches.
    pub fn energy(&self, y: &[f64]) -> f64 {
        let m = self.model;
        let mut e = 0.0;
        for (b, body) in m.bodies.iter().enumerate() {
            let o = BODY_DOF * b;
            e += 0.5 * body.mass * (y[o + 3] * y[o + 3] + y[o + 4] * y[o + 4]);
            if !body.locked_rotation {
                e += 0.5 * body.inertia * y[o + 5] * y[o + 5];
            }
        }
        for s in &m.springs {
            let (p, _) = Frame::at(y, s.body).point(s.point);
            let a = match &s.anchor {
                Anchor::Ground(a) => *a,
                Anchor::Body { body, point } => Frame::at(y, *body).point(*point).0,
            };
            e += crate::laws::spring_energy((p - a).norm(), s.k, s.free_length);
        }
        for ct in &m.contacts {
            let (p, _) = Frame::at(y, ct.body).point(ct.point);
            e += ct.spring.energy(ct.face.length(p.y));
        }
        e
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The case-3 pad (paper Table 1) at a moving, tilted state near its equilibrium.
    pub(super) fn case3() -> (Model, Vec<f64>) {
        use crate::laws::Switch;
        use crate::model::{Initial, PaperParams, Start};
        let p = PaperParams {
            width: 0.1,
            height: 0.0614,
            mass: 0.8,
            inertia: Some(7.5276e-4),
            a1_deg: 135.0,
            a2_deg: 135.0,
            support_k: [2e7, 2e7],
            support_free_length: [0.05, 0.05],
            support_c: [0.0, 0.0],
            contact_k: [1e7, 1e7],
            contact_free_length: [0.005, 0.005],
            contact_c: [0.0, 0.0],
            pretension: 1000.0,
            switch: Switch::Smooth { sigma: 1e6 },
            friction: Friction::Coulomb { mu: 0.39 },
            slip: Slip::Centre,
            disc_speed: 5.0,
            initial: Initial {
                start: Start::Reference,
                perturbation: [0.0; BODY_DOF],
            },
        };
        let model = Model::pad3("case 3", &p);
        let b = &model.bodies[0];
        let y = vec![
            b.reference[0] + 2e-5,
            b.reference[1] - 1e-4,
            b.reference[2] + 1e-3,
            -0.2,
            0.01,
            0.3,
        ];
        (model, y)
    }

    #[test]
    fn the_undamped_fast_path_equals_the_damped_and_general_paths_with_zero_dashpots() {
        let (model, y) = case3();
        let engaged = [true; 2];
        let mut sys = System::new(&model);
        assert_eq!(sys.path, Path::Undamped);
        let mut want = [0.0; 6];
        sys.derivative(&y, &engaged, &mut want);
        for path in [Path::Damped, Path::General] {
            sys.path = path;
            let mut got = [0.0; 6];
            sys.derivative(&y, &engaged, &mut got);
            assert_eq!(got, want, "{path:?}");
        }
    }

    #[test]
    fn a_dashpot_selects_the_damped_path_and_changes_the_loads() {
        let (mut model, y) = case3();
        model.springs[0].c = 50.0;
        let sys = System::new(&model);
        assert_eq!(sys.path, Path::Damped);
        let (mut a, mut b) = ([0.0; 6], [0.0; 6]);
        sys.derivative(&y, &[true; 2], &mut a);
        let mut general = sys.clone();
        general.path = Path::General;
        general.derivative(&y, &[true; 2], &mut b);
        assert_eq!(a, b);
        let bare_model = model_without_dashpots(&model);
        let bare = System::new(&bare_model);
        let mut c = [0.0; 6];
        bare.derivative(&y, &[true; 2], &mut c);
        assert_ne!(a[3..], c[3..]);
    }

    #[test]
    fn the_fast_paths_equal_the_general_path_under_every_friction_law_and_slip() {
        let laws = [
            Friction::Coulomb { mu: 0.39 },
            Friction::Stribeck {
                mu_static: 0.5,
                mu_kinetic: 0.3,
                v_stribeck: 2.0,
            },
            Friction::Regularised {
                mu: 0.39,
                v_reg: 1.0,
            },
            Friction::StickSlip {
                mu_static: 0.5,
                mu_kinetic: 0.35,
            },
        ];
        let (base, y) = case3();
        for slip in [Slip::Centre, Slip::ContactPoint] {
            for c in [0.0, 20.0] {
                let mut model = base.clone();
                model.slip = slip;
                model.springs.iter_mut().for_each(|s| s.c = c);
                model.contacts.iter_mut().for_each(|ct| ct.spring.c = c);
                let mut seen: Vec<[f64; 6]> = Vec::new();
                for law in laws {
                    let mut sys = System::with_friction(&model, law);
                    let fast = if c == 0.0 {
                        Path::Undamped
                    } else {
                        Path::Damped
                    };
                    assert_eq!(sys.path, fast);
                    let (mut a, mut b) = ([0.0; 6], [0.0; 6]);
                    sys.derivative(&y, &[true; 2], &mut a);
                    sys.path = Path::General;
                    sys.derivative(&y, &[true; 2], &mut b);
                    assert_eq!(a, b, "{law:?}, {slip:?}, c = {c}");
                    // Each law gives its own loads: the fast path uses the law it is given.
                    assert!(seen.iter().all(|s| s[3..] != a[3..]), "{law:?}, {slip:?}");
                    seen.push(a);
                }
            }
        }
    }

    fn model_without_dashpots(m: &Model) -> Model {
        let mut m = m.clone();
        m.springs.iter_mut().for_each(|s| s.c = 0.0);
        m
    }
}
