//! The model as data: rigid bodies, support springs, contact springs, the disc, friction,
//! loading and initial state, in SI units with all geometry resolved.
//!
//! A model knows nothing of solvers. Anchors and the disc level are computed once here from
//! the reference configuration (paper eq. 1a), so no backend re-derives them. The paper's
//! 3-DOF pad and the prior 2-DOF particle are two constructors of the same data; a caliper
//! with several pads is more bodies and elements of the same kinds.

use crate::laws::{CompliantContact, ContactLaw, ContactSpring, Friction, Switch};
use nalgebra::Vector2;
use std::fmt;
use std::sync::Arc;

pub mod builder;
pub mod spec;
pub mod validate;
pub use builder::ModelBuilder;
pub use validate::{validate, Element, ModelError};

/// Most bodies a model may hold: a validation bound (the ODE backend instantiates its
/// fixed-size state for every body count up to this), not an array size.
pub const MAX_BODIES: usize = 16;
/// Most contacts a model may hold: a validation bound, not an array size.
pub const MAX_CONTACTS: usize = 64;
/// State components per body: x, y, theta, vx, vy, omega (centre, absolute, SI).
pub const BODY_DOF: usize = 6;

/// A rigid rectangle (or, with `locked_rotation`, a particle).
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    pub name: String,
    pub mass: f64,
    /// Moment of inertia about the centre, kg m^2.
    pub inertia: f64,
    /// Half width w (along x) and half height h (along y) of the rectangle, m.
    pub half_width: f64,
    pub half_height: f64,
    /// Rotation held at the reference angle (the prior model's point mass).
    pub locked_rotation: bool,
    /// Reference configuration (x0, y0, theta0) of the centre: support springs unstretched.
    pub reference: [f64; 3],
}

/// Where the far end of a support spring is held.
#[derive(Clone, Debug, PartialEq)]
pub enum Anchor {
    /// A fixed point of the ground, world frame.
    Ground(Vector2<f64>),
    /// A point of another body, in that body's frame.
    Body { body: usize, point: Vector2<f64> },
}

/// A linear spring from a body point to an anchor (paper's k1, k2), kinematically exact.
#[derive(Clone, Debug, PartialEq)]
pub struct Spring {
    pub name: String,
    pub body: usize,
    /// Attachment point in the body frame (a corner for the paper's pad).
    pub point: Vector2<f64>,
    pub anchor: Anchor,
    pub k: f64,
    pub free_length: f64,
    /// Parallel dashpot, N s/m (Kelvin-Voigt; 0: the paper's undamped spring).
    pub c: f64,
}

/// Which face of the disc a contact presses on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Face {
    /// Level of the surface, world y, m.
    pub level: f64,
    /// +1: the surface faces +y (pad above the disc); -1: faces -y (pad below).
    pub normal: f64,
}

impl Face {
    /// Length of a vertical contact spring from a point at height `y` to this face.
    #[inline]
    pub fn length(&self, y: f64) -> f64 {
        self.normal * (y - self.level)
    }
}

/// A vertical compliant contact spring between a body point and a disc face (k3, k4).
#[derive(Clone, Debug, PartialEq)]
pub struct Contact {
    pub name: String,
    pub body: usize,
    pub point: Vector2<f64>,
    pub face: Face,
    /// The contact spring: its free length and pretension fix the geometry (reference pose,
    /// disc level); with [`Law::Paper`] it is also the force law.
    pub spring: ContactSpring,
    /// How the contact's forces follow from its length, rate and slip speed.
    pub law: Law,
}

/// The force law of one contact, evaluated the same way by every consumer.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Law {
    /// The paper's law: this contact's `spring` with the model's `friction` (the fast path,
    /// no dynamic dispatch).
    #[default]
    Paper,
    /// A user law, which owns its normal and friction behaviour. The model's `friction`
    /// does not enter it; with friction switched off (the frictionless equilibrium) its
    /// tangential force is dropped.
    Custom(CustomLaw),
}

/// A user contact law, shared between the model's copies (equal when it is the same law).
#[derive(Clone)]
pub struct CustomLaw(pub Arc<dyn ContactLaw>);

impl CustomLaw {
    pub fn new(law: impl ContactLaw + 'static) -> CustomLaw {
        CustomLaw(Arc::new(law))
    }
}

impl fmt::Debug for CustomLaw {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

impl PartialEq for CustomLaw {
    fn eq(&self, other: &CustomLaw) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

impl Contact {
    /// This contact's law as a trait object, with `friction` for the paper's law.
    pub fn law_with(&self, friction: Friction) -> Arc<dyn ContactLaw> {
        match &self.law {
            Law::Paper => Arc::new(CompliantContact {
                spring: self.spring,
                friction,
            }),
            Law::Custom(c) => c.0.clone(),
        }
    }

    /// Event gap of this contact's law at spring length `l` (`None`: no jump to locate).
    #[inline]
    pub fn gap(&self, l: f64) -> Option<f64> {
        match &self.law {
            Law::Paper => (self.spring.switch == Switch::Hard).then(|| self.spring.gap(l)),
            Law::Custom(c) => c.0.gap(l),
        }
    }
}

/// Where the sliding speed of a contact is measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slip {
    /// `V - dX/dt` of the body centre (the paper's choice).
    Centre,
    /// `V - (dP/dt)_x` of the contact point (adds the rotation's share).
    ContactPoint,
}

impl std::fmt::Display for Slip {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Slip::Centre => "the body centre",
            Slip::ContactPoint => "the contact point",
        })
    }
}

/// The state a run starts from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Start {
    /// At rest in the reference configuration (supports unstretched, contacts pretensioned).
    Reference,
    /// At rest at the static equilibrium with friction switched off (solved by Newton).
    FrictionlessEquilibrium,
    /// At rest at the static equilibrium with friction acting (the point a linear stability
    /// analysis linearises about).
    Equilibrium,
}

impl std::fmt::Display for Start {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Start::Reference => "the reference configuration",
            Start::FrictionlessEquilibrium => "the frictionless equilibrium",
            Start::Equilibrium => "the equilibrium with friction",
        })
    }
}

/// The initial state: where to start, plus a perturbation added to every free body.
#[derive(Clone, Debug, PartialEq)]
pub struct Initial {
    pub start: Start,
    /// Added to each body's (x, y, theta, vx, vy, omega); theta and omega skipped when locked.
    pub perturbation: [f64; BODY_DOF],
}

/// A complete model, ready for any backend.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub name: String,
    pub bodies: Vec<Body>,
    pub springs: Vec<Spring>,
    pub contacts: Vec<Contact>,
    /// Disc speed V along +x, m/s.
    pub disc_speed: f64,
    pub friction: Friction,
    pub slip: Slip,
    /// Pretension P0 of one contact spring, N: the actuation force and the normalisation.
    pub pretension: f64,
    pub initial: Initial,
    /// Proportional damping C = alpha M + beta K (`None`: none; see `mechanics::rayleigh`).
    pub rayleigh: Option<Rayleigh>,
}

/// Rayleigh (proportional) damping: C = alpha M + beta K on the generalised velocities, with
/// K the elastic tangent stiffness at the start state; modal damping ratio
/// alpha / (2 omega) + beta omega / 2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rayleigh {
    /// Mass-proportional coefficient, 1/s.
    pub alpha: f64,
    /// Stiffness-proportional coefficient, s.
    pub beta: f64,
}

/// The paper's parameters for one pad (3-DOF) or the prior particle (2-DOF), in its own
/// vocabulary: a1 from +x counter-clockwise, a2 mirrored (from -x clockwise), in degrees.
#[derive(Clone, Debug, PartialEq)]
pub struct PaperParams {
    /// Pad width 2w and height 2h, m (ignored by the particle).
    pub width: f64,
    pub height: f64,
    pub mass: f64,
    /// Inertia about the centre; `None`: uniform plate m((2w)^2 + (2h)^2)/12.
    pub inertia: Option<f64>,
    pub a1_deg: f64,
    pub a2_deg: f64,
    /// k1, k2 and their free lengths L1, L2.
    pub support_k: [f64; 2],
    pub support_free_length: [f64; 2],
    /// Dashpots parallel to k1, k2 (N s/m).
    pub support_c: [f64; 2],
    /// k3 (leading), k4 (trailing) and L3, L4; the prior model uses the first of each.
    pub contact_k: [f64; 2],
    pub contact_free_length: [f64; 2],
    /// Dashpots parallel to the contact springs (N s/m).
    pub contact_c: [f64; 2],
    pub pretension: f64,
    pub switch: Switch,
    pub friction: Friction,
    pub slip: Slip,
    pub disc_speed: f64,
    pub initial: Initial,
}

/// Unit vectors of the support springs from pad corner to anchor (docs/model.md): e1 from +x
/// counter-clockwise by a1, e2 mirrored about the y axis (from -x clockwise by a2).
pub fn support_directions(a1_deg: f64, a2_deg: f64) -> [Vector2<f64>; 2] {
    let (a1, a2) = (a1_deg.to_radians(), a2_deg.to_radians());
    [
        Vector2::new(a1.cos(), a1.sin()),
        Vector2::new(-a2.cos(), a2.sin()),
    ]
}

/// World position of body point `p` for a body centred at (x, y) turned by `theta`.
#[inline]
pub fn world_point(x: f64, y: f64, theta: f64, p: Vector2<f64>) -> Vector2<f64> {
    let (s, c) = theta.sin_cos();
    Vector2::new(x + c * p.x - s * p.y, y + s * p.x + c * p.y)
}

impl Model {
    /// The paper's 3-DOF pad (Fig. 1): corners C1 (-w, h) and C2 (w, h) hold k1, k2; the
    /// leading edge C3 (-w, -h) and trailing edge C4 (w, -h) hold the contact springs.
    /// The disc surface is at y = 0; the pad's reference centre at (0, h + L3 - P0/k3).
    pub fn pad3(name: &str, p: &PaperParams) -> Model {
        let (w, h) = (0.5 * p.width, 0.5 * p.height);
        let inertia = p
            .inertia
            .unwrap_or(p.mass * (p.width * p.width + p.height * p.height) / 12.0);
        let y0 = h + p.contact_free_length[0] - p.pretension / p.contact_k[0];
        let body = Body {
            name: "pad".into(),
            mass: p.mass,
            inertia,
            half_width: w,
            half_height: h,
            locked_rotation: false,
            reference: [0.0, y0, 0.0],
        };
        let e = support_directions(p.a1_deg, p.a2_deg);
        let corners = [Vector2::new(-w, h), Vector2::new(w, h)];
        let springs = (0..2)
            .map(|i| {
                let c = world_point(0.0, y0, 0.0, corners[i]);
                Spring {
                    name: format!("k{}", i + 1),
                    body: 0,
                    point: corners[i],
                    anchor: Anchor::Ground(c + e[i] * p.support_free_length[i]),
                    k: p.support_k[i],
                    free_length: p.support_free_length[i],
                    c: p.support_c[i],
                }
            })
            .collect();
        let face = Face {
            level: 0.0,
            normal: 1.0,
        };
        let edges = [
            ("leading", Vector2::new(-w, -h)),
            ("trailing", Vector2::new(w, -h)),
        ];
        let contacts = (0..2)
            .map(|j| Contact {
                name: edges[j].0.into(),
                body: 0,
                point: edges[j].1,
                face,
                spring: ContactSpring {
                    k: p.contact_k[j],
                    free_length: p.contact_free_length[j],
                    switch: p.switch,
                    c: p.contact_c[j],
                },
                law: Law::Paper,
            })
            .collect();
        Model {
            name: name.into(),
            bodies: vec![body],
            springs,
            contacts,
            disc_speed: p.disc_speed,
            friction: p.friction,
            slip: p.slip,
            pretension: p.pretension,
            initial: p.initial.clone(),
            rayleigh: None,
        }
    }

    /// The prior 2-DOF model (paper ref. 10): a point mass (a body with its rotation locked)
    /// held by k1, k2 at the same angles, on one contact spring k3 named `contact`.
    pub fn prior2(name: &str, p: &PaperParams) -> Model {
        let y0 = p.contact_free_length[0] - p.pretension / p.contact_k[0];
        let body = Body {
            name: "mass".into(),
            mass: p.mass,
            inertia: p
                .inertia
                .unwrap_or(p.mass * (p.width * p.width + p.height * p.height) / 12.0),
            half_width: 0.5 * p.width,
            half_height: 0.5 * p.height,
            locked_rotation: true,
            reference: [0.0, y0, 0.0],
        };
        let e = support_directions(p.a1_deg, p.a2_deg);
        let origin = Vector2::new(0.0, y0);
        let springs = (0..2)
            .map(|i| Spring {
                name: format!("k{}", i + 1),
                body: 0,
                point: Vector2::zeros(),
                anchor: Anchor::Ground(origin + e[i] * p.support_free_length[i]),
                k: p.support_k[i],
                free_length: p.support_free_length[i],
                c: p.support_c[i],
            })
            .collect();
        let contacts = vec![Contact {
            name: "contact".into(),
            body: 0,
            point: Vector2::zeros(),
            face: Face {
                level: 0.0,
                normal: 1.0,
            },
            spring: ContactSpring {
                k: p.contact_k[0],
                free_length: p.contact_free_length[0],
                switch: p.switch,
                c: p.contact_c[0],
            },
            law: Law::Paper,
        }];
        Model {
            name: name.into(),
            bodies: vec![body],
            springs,
            contacts,
            disc_speed: p.disc_speed,
            friction: p.friction,
            slip: p.slip,
            pretension: p.pretension,
            initial: p.initial.clone(),
            rayleigh: None,
        }
    }

    /// The smallest contact compression P0/k (m), the length that sets the contact forces;
    /// infinite without contacts.
    pub fn contact_compression(&self) -> f64 {
        self.contacts
            .iter()
            .map(|c| self.pretension / c.spring.k)
            .fold(f64::INFINITY, f64::min)
    }

    /// Number of state components (6 per body).
    pub fn state_len(&self) -> usize {
        BODY_DOF * self.bodies.len()
    }

    /// The reference state: every body at rest at its reference pose.
    pub fn reference_state(&self) -> Vec<f64> {
        let mut y = vec![0.0; self.state_len()];
        for (b, body) in self.bodies.iter().enumerate() {
            y[BODY_DOF * b..BODY_DOF * b + 3].copy_from_slice(&body.reference);
        }
        y
    }

    /// Indices of the contacts on each body, in model order (the first two of a pad are
    /// its leading and trailing edges).
    pub fn contacts_of(&self, body: usize) -> Vec<usize> {
        (0..self.contacts.len())
            .filter(|&c| self.contacts[c].body == body)
            .collect()
    }

    /// Whether any contact's law has a jump (the hard switch): the ODE then locates events.
    pub fn has_hard_contacts(&self) -> bool {
        self.contacts
            .iter()
            .any(|c| c.gap(c.spring.free_length).is_some())
    }

    /// Names of the time-series columns: `t`, each body's state, each contact's N/P0.
    pub fn columns(&self) -> Vec<String> {
        let mut cols = vec!["t".to_string()];
        for b in &self.bodies {
            for s in ["x", "y", "theta", "vx", "vy", "omega"] {
                cols.push(format!("{}.{}", b.name, s));
            }
        }
        cols.extend(self.contacts.iter().map(|c| c.name.clone()));
        cols
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mirrored_a2_gives_a_symmetric_v() {
        let e = support_directions(135.0, 135.0);
        assert!((e[0].x + e[1].x).abs() < 1e-15 && (e[0].y - e[1].y).abs() < 1e-15);
        let e = support_directions(90.0, 180.0);
        assert!(
            (e[1] - Vector2::new(1.0, 0.0)).norm() < 1e-15,
            "k2 horizontal, pointing to +x"
        );
    }
}
