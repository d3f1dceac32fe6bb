//! Models built in code: bodies, support springs, contacts on the disc's faces, friction and
//! loading, resolved and validated into a [`Model`] the same way a scene file is.
//!
//! Geometry is given as a scene gives it: a body's reference height may follow from its
//! contacts' pretension, a support spring's anchor from a direction (unstretched at rest).
//!
//! # Example
//! ```
//! use squeal::model::builder::{BodySpec, ContactSpec, Corner, DiscFace, ModelBuilder, SpringSpec};
//! let model = ModelBuilder::new("one pad")
//!     .pretension(1000.0)
//!     .disc_speed(5.0)
//!     .body(BodySpec::new("pad", 0.8, 0.1, 0.0614))
//!     .spring(SpringSpec::new("k1", "pad", Corner::TopLeft, 2e7, 0.05).to_ground(135.0))
//!     .spring(SpringSpec::new("k2", "pad", Corner::TopRight, 2e7, 0.05).to_ground(45.0))
//!     .contact(ContactSpec::new("leading", "pad", Corner::BottomLeft, DiscFace::Top, 1e7, 5e-3))
//!     .contact(ContactSpec::new("trailing", "pad", Corner::BottomRight, DiscFace::Top, 1e7, 5e-3))
//!     .build()
//!     .unwrap();
//! assert_eq!(model.contacts.len(), 2);
//! ```

use super::validate::{self, finite, non_negative, positive, Element, ModelError};
use super::{world_point, Anchor, Body, Contact, Face, Initial, Model, Slip, Spring, Start};
use crate::laws::{ContactKinematics, ContactLaw, ContactSpring, Friction, Switch};
use nalgebra::Vector2;

pub use super::spec::{
    AnchorSpec, At, BodySpec, ContactSpec, Corner, DiscFace, SpringSpec, DEFAULT_SIGMA,
};
pub use super::validate::{fmt_num, MAX_MODEL_BODIES, MAX_MODEL_CONTACTS, MAX_MODEL_SPRINGS};

/// A model under construction; [`ModelBuilder::build`] resolves and validates it.
#[derive(Clone, Debug)]
pub struct ModelBuilder {
    name: String,
    pretension: Option<f64>,
    disc_speed: f64,
    disc_thickness: Option<f64>,
    friction: Friction,
    slip: Slip,
    initial: Initial,
    rayleigh: Option<super::Rayleigh>,
    bodies: Vec<BodySpec>,
    springs: Vec<SpringSpec>,
    contacts: Vec<ContactSpec>,
    laws: Vec<(String, super::CustomLaw)>,
}

impl ModelBuilder {
    /// An empty model: no friction, disc at rest, starting at the frictionless equilibrium.
    pub fn new(name: &str) -> Self {
        ModelBuilder {
            name: name.into(),
            pretension: None,
            disc_speed: 0.0,
            disc_thickness: None,
            friction: Friction::Coulomb { mu: 0.0 },
            slip: Slip::Centre,
            initial: Initial {
                start: Start::FrictionlessEquilibrium,
                perturbation: [0.0; 6],
            },
            rayleigh: None,
            bodies: Vec::new(),
            springs: Vec::new(),
            contacts: Vec::new(),
            laws: Vec::new(),
        }
    }
    /// Rayleigh damping C = alpha M + beta K (alpha 1/s, beta s; both >= 0).
    pub fn rayleigh(mut self, alpha: f64, beta: f64) -> Self {
        self.rayleigh = Some(super::Rayleigh { alpha, beta });
        self
    }
    /// P0, N: the force unit of N/P0 and every contact's default pretension (required).
    pub fn pretension(mut self, p0: f64) -> Self {
        self.pretension = Some(p0);
        self
    }
    /// V, m/s, along +x.
    pub fn disc_speed(mut self, v: f64) -> Self {
        self.disc_speed = v;
        self
    }
    /// Distance between the faces (required by contacts on the bottom face), m.
    pub fn disc_thickness(mut self, t: f64) -> Self {
        self.disc_thickness = Some(t);
        self
    }
    pub fn friction(mut self, f: Friction) -> Self {
        self.friction = f;
        self
    }
    pub fn slip(mut self, s: Slip) -> Self {
        self.slip = s;
        self
    }
    pub fn start(mut self, s: Start) -> Self {
        self.initial.start = s;
        self
    }
    /// Added to each body's (x, y, theta, vx, vy, omega) at the start.
    pub fn perturbation(mut self, p: [f64; 6]) -> Self {
        self.initial.perturbation = p;
        self
    }
    pub fn body(mut self, b: BodySpec) -> Self {
        self.bodies.push(b);
        self
    }
    pub fn spring(mut self, s: SpringSpec) -> Self {
        self.springs.push(s);
        self
    }
    pub fn contact(mut self, c: ContactSpec) -> Self {
        self.contacts.push(c);
        self
    }
    /// Give the contact named `contact` a custom force law (instead of the paper's spring
    /// and the model's friction), checked by [`ModelBuilder::build`]: the contact must exist
    /// and the law must give finite forces and press the pad (normal force > 0) at the
    /// contact's rest compression, sliding at the disc speed.
    pub fn contact_law(mut self, contact: &str, law: impl ContactLaw + 'static) -> Self {
        self.laws
            .push((contact.to_string(), super::CustomLaw::new(law)));
        self
    }

    /// Resolve the geometry (body heights from the contacts, anchors from directions) and
    /// check the result with [`validate::validate`].
    pub fn build(self) -> Result<Model, ModelError> {
        let el = Element::Model;
        let p0 = match self.pretension {
            Some(p) => positive(&el, "pretension", p)?,
            None => {
                return Err(ModelError::new(
                    el,
                    "pretension",
                    "required (the force unit of N/P0)",
                ))
            }
        };
        let thickness = match self.disc_thickness {
            Some(t) => Some(positive(&el, "disc_thickness", t)?),
            None => None,
        };
        if self.bodies.is_empty() || self.bodies.len() > MAX_MODEL_BODIES {
            return Err(ModelError::new(
                el,
                "bodies",
                format!("give 1 to {MAX_MODEL_BODIES} bodies"),
            ));
        }
        if self.contacts.len() > MAX_MODEL_CONTACTS {
            return Err(ModelError::new(
                el,
                "contacts",
                format!("at most {MAX_MODEL_CONTACTS} contacts"),
            ));
        }
        let mut bodies = self.resolve_bodies()?;
        let names: Vec<String> = bodies.iter().map(|b| b.name.clone()).collect();
        let find = |el: &Element, field: &str, name: &str| {
            names.iter().position(|b| b == name).ok_or_else(|| {
                ModelError::new(el.clone(), field, format!("no body named `{name}`"))
            })
        };
        // Contacts: each compressed by its own pretension (default P0) at rest.
        let mut contacts = Vec::new();
        let mut implied: Vec<(usize, f64)> = Vec::new(); // body, centre height
        for (j, c) in self.contacts.iter().enumerate() {
            let el = Element::Contact {
                index: j,
                name: c.name.clone(),
            };
            if self.contacts[..j].iter().any(|o| o.name == c.name) {
                return Err(ModelError::new(
                    el,
                    "name",
                    format!("contact name `{}` used twice", c.name),
                ));
            }
            let b = find(&el, "body", &c.body)?;
            let point = body_point(&el, c.at, &bodies[b])?;
            let k = positive(&el, "k", c.k)?;
            let free_length = positive(&el, "free_length", c.free_length)?;
            let damping = non_negative(&el, "c", c.c)?;
            let p = match c.pretension {
                Some(p) => positive(&el, "pretension", p)?,
                None => p0,
            };
            if p / k >= free_length {
                return Err(ModelError::new(
                    el,
                    "pretension",
                    format!(
                        "pretension {} N compresses the spring by {:e} m, past its free length {} m",
                        fmt_num(p),
                        p / k,
                        fmt_num(free_length)
                    ),
                ));
            }
            let face = match (c.face, thickness) {
                (DiscFace::Top, _) => Face {
                    level: 0.0,
                    normal: 1.0,
                },
                (DiscFace::Bottom, Some(t)) => Face {
                    level: -t,
                    normal: -1.0,
                },
                (DiscFace::Bottom, None) => {
                    return Err(ModelError::new(
                        Element::Model,
                        "disc_thickness",
                        "required by contacts on the bottom face",
                    ))
                }
            };
            if let Switch::Smooth { sigma } = c.switch {
                positive(&el, "sigma", sigma)?;
            }
            // Centre height that gives this contact length L - P/k at the reference angle.
            let th = bodies[b].reference[2];
            let rel_y = point.x * th.sin() + point.y * th.cos();
            implied.push((b, face.level + face.normal * (free_length - p / k) - rel_y));
            contacts.push(Contact {
                name: c.name.clone(),
                body: b,
                point,
                face,
                spring: ContactSpring {
                    k,
                    free_length,
                    switch: c.switch,
                    c: damping,
                },
                law: Default::default(),
            });
        }
        for (i, (b, spec)) in bodies.iter_mut().zip(&self.bodies).enumerate() {
            let first = implied.iter().position(|r| r.0 == i);
            let y = match (spec.y, first) {
                (Some(y), _) => finite(&body_el(i, spec), "y", y)?,
                (None, Some(r)) => implied[r].1,
                (None, None) => {
                    return Err(ModelError::new(
                        body_el(i, spec),
                        "y",
                        "required for a body without contacts",
                    ))
                }
            };
            for (j, r) in implied.iter().enumerate().filter(|r| r.1 .0 == i) {
                if (r.1 - y).abs() > 1e-12 * (1.0 + y.abs()) {
                    return Err(ModelError::new(
                        Element::Contact {
                            index: j,
                            name: contacts[j].name.clone(),
                        },
                        "pretension",
                        format!(
                            "inconsistent with body `{}`: its pretension puts the centre at y = {:e} m, not {:e} m",
                            b.name, r.1, y
                        ),
                    ));
                }
            }
            b.reference[1] = y;
        }
        let mut springs = Vec::new();
        for (i, sp) in self.springs.iter().enumerate() {
            let el = Element::Spring {
                index: i,
                name: sp.name.clone(),
            };
            let b = find(&el, "body", &sp.body)?;
            let point = body_point(&el, sp.at, &bodies[b])?;
            let k = positive(&el, "k", sp.k)?;
            let free_length = positive(&el, "free_length", sp.free_length)?;
            let damping = non_negative(&el, "c", sp.c)?;
            let [x, y, th] = bodies[b].reference;
            let p = world_point(x, y, th, point);
            let (on, anchor_world) = match &sp.anchor {
                AnchorSpec::Angle { on, deg } => {
                    let a = finite(&el, "angle_deg", *deg)?.to_radians();
                    (on, p + Vector2::new(a.cos(), a.sin()) * free_length)
                }
                AnchorSpec::Point { on, point: q } => {
                    let q = validate::finite_point(&el, "anchor_point", Vector2::new(q[0], q[1]))?;
                    let w = match on {
                        None => q,
                        Some(o) => {
                            let [ox, oy, oth] = bodies[find(&el, "anchor", o)?].reference;
                            world_point(ox, oy, oth, q)
                        }
                    };
                    (on, w)
                }
            };
            let anchor = match on {
                None => Anchor::Ground(anchor_world),
                Some(o) => {
                    let o = find(&el, "anchor", o)?;
                    if o == b {
                        return Err(ModelError::new(
                            el,
                            "anchor",
                            "a spring cannot join a body to itself",
                        ));
                    }
                    let [ox, oy, oth] = bodies[o].reference;
                    let d = anchor_world - Vector2::new(ox, oy);
                    let (s, c) = oth.sin_cos();
                    Anchor::Body {
                        body: o,
                        point: Vector2::new(c * d.x + s * d.y, -s * d.x + c * d.y),
                    }
                }
            };
            springs.push(Spring {
                name: sp.name.clone(),
                body: b,
                point,
                anchor,
                k,
                free_length,
                c: damping,
            });
        }
        for (name, law) in &self.laws {
            let Some(j) = contacts.iter().position(|c| &c.name == name) else {
                return Err(ModelError::new(
                    Element::Model,
                    "contact_law",
                    format!("no contact named `{name}`"),
                ));
            };
            let el = Element::Contact {
                index: j,
                name: name.clone(),
            };
            let sp = &contacts[j].spring;
            let p = self.contacts[j].pretension.unwrap_or(p0);
            let rest = ContactKinematics {
                l: sp.free_length - p / sp.k,
                dl_dt: 0.0,
                v_slip: self.disc_speed,
            };
            let (n, t) = law.0.forces(&rest);
            if !(n.is_finite() && t.is_finite() && n > 0.0) {
                return Err(ModelError::new(
                    el,
                    "law",
                    format!(
                        "the custom law gives (normal, tangential) = ({}, {}) N at its rest compression (l = {:e} m, sliding at {} m/s): it must be finite and press the pad (normal > 0)",
                        fmt_num(n),
                        fmt_num(t),
                        rest.l,
                        fmt_num(self.disc_speed)
                    ),
                ));
            }
            contacts[j].law = super::Law::Custom(law.clone());
        }
        let model = Model {
            name: self.name,
            bodies,
            springs,
            contacts,
            disc_speed: self.disc_speed,
            friction: self.friction,
            slip: self.slip,
            pretension: p0,
            initial: self.initial,
            rayleigh: self.rayleigh,
        };
        validate::validate(&model)?;
        Ok(model)
    }

    /// The bodies with their parameters checked; reference y left NaN for `build` to fill.
    fn resolve_bodies(&self) -> Result<Vec<Body>, ModelError> {
        let mut bodies: Vec<Body> = Vec::new();
        for (i, b) in self.bodies.iter().enumerate() {
            let el = body_el(i, b);
            if b.name == "ground" || b.name.is_empty() || bodies.iter().any(|o| o.name == b.name) {
                return Err(ModelError::new(
                    el,
                    "name",
                    format!("body name `{}` is empty, reserved or used twice", b.name),
                ));
            }
            let width = positive(&el, "width", b.width)?;
            let height = positive(&el, "height", b.height)?;
            let mass = positive(&el, "mass", b.mass)?;
            let inertia = match b.inertia {
                Some(v) => positive(&el, "inertia", v)?,
                None => mass * (width * width + height * height) / 12.0,
            };
            bodies.push(Body {
                name: b.name.clone(),
                mass,
                inertia,
                half_width: 0.5 * width,
                half_height: 0.5 * height,
                locked_rotation: b.locked_rotation,
                reference: [
                    finite(&el, "x", b.x)?,
                    f64::NAN,
                    finite(&el, "theta_deg", b.theta_deg)?.to_radians(),
                ],
            });
        }
        Ok(bodies)
    }
}

fn body_el(i: usize, b: &BodySpec) -> Element {
    Element::Body {
        index: i,
        name: b.name.clone(),
    }
}

/// A body point in the body frame from a corner or coordinates.
fn body_point(el: &Element, at: At, body: &Body) -> Result<Vector2<f64>, ModelError> {
    let (w, h) = (body.half_width, body.half_height);
    Ok(match at {
        At::Point(p) => validate::finite_point(el, "point", Vector2::new(p[0], p[1]))?,
        At::Corner(c) => match c {
            Corner::TopLeft => Vector2::new(-w, h),
            Corner::TopRight => Vector2::new(w, h),
            Corner::BottomLeft => Vector2::new(-w, -h),
            Corner::BottomRight => Vector2::new(w, -h),
            Corner::Centre => Vector2::zeros(),
        },
    })
}
