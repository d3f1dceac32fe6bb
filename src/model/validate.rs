//! Validation of a resolved [`Model`]: the rules every model obeys, however it was made (a
//! scene file, [`ModelBuilder`](super::builder::ModelBuilder) or a paper constructor).
//!
//! Each rule lives here once; a scene maps a [`ModelError`] back to the key of the element.

use super::{world_point, Anchor, Model};
use crate::laws::{spring_force, Friction, Switch};
use nalgebra::Vector2;
use std::fmt;

/// Most bodies a model may hold (the ODE backend has a fixed-size state for each count).
pub const MAX_MODEL_BODIES: usize = super::MAX_BODIES;
/// Most contacts a model may hold.
pub const MAX_MODEL_CONTACTS: usize = super::MAX_CONTACTS;
/// Most support springs a model may hold.
pub const MAX_MODEL_SPRINGS: usize = 256;

/// The element of a model an error is about.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Element {
    /// The model as a whole (pretension, disc, friction, counts).
    Model,
    Body {
        index: usize,
        name: String,
    },
    Spring {
        index: usize,
        name: String,
    },
    Contact {
        index: usize,
        name: String,
    },
}

impl fmt::Display for Element {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Element::Model => write!(f, "model"),
            Element::Body { index, name } => write!(f, "body {index} (`{name}`)"),
            Element::Spring { index, name } => write!(f, "spring {index} (`{name}`)"),
            Element::Contact { index, name } => write!(f, "contact {index} (`{name}`)"),
        }
    }
}

/// A model that breaks a rule: which element, which of its fields, and why.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{element}, field `{field}`: {message}")]
pub struct ModelError {
    pub element: Element,
    /// The field, in the scene's key spelling (`k`, `free_length`, `point`, `pretension`).
    pub field: String,
    pub message: String,
}

impl ModelError {
    pub fn new(element: Element, field: &str, message: impl Into<String>) -> Self {
        ModelError {
            element,
            field: field.to_string(),
            message: message.into(),
        }
    }
}

/// A number for a message: plain when of ordinary size, scientific otherwise (no 300-digit
/// decimals).
pub fn fmt_num(x: f64) -> String {
    crate::text::exact(x)
}

/// `x` if finite, else "must be a finite number".
pub(crate) fn finite(el: &Element, field: &str, x: f64) -> Result<f64, ModelError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(ModelError::new(
            el.clone(),
            field,
            format!("must be a finite number (got {})", fmt_num(x)),
        ))
    }
}

/// `x` if finite and > 0.
pub(crate) fn positive(el: &Element, field: &str, x: f64) -> Result<f64, ModelError> {
    finite(el, field, x)?;
    if x > 0.0 {
        Ok(x)
    } else {
        Err(ModelError::new(
            el.clone(),
            field,
            format!("must be positive (got {})", fmt_num(x)),
        ))
    }
}

/// `x` if finite and >= 0.
pub(crate) fn non_negative(el: &Element, field: &str, x: f64) -> Result<f64, ModelError> {
    finite(el, field, x)?;
    if x >= 0.0 {
        Ok(x)
    } else {
        Err(ModelError::new(
            el.clone(),
            field,
            format!("must not be negative (got {})", fmt_num(x)),
        ))
    }
}

/// A point whose coordinates are both finite.
pub(crate) fn finite_point(
    el: &Element,
    field: &str,
    p: Vector2<f64>,
) -> Result<Vector2<f64>, ModelError> {
    if p.iter().all(|v| v.is_finite()) {
        Ok(p)
    } else {
        Err(ModelError::new(el.clone(), field, "must be finite"))
    }
}

/// The friction law's parameters: coefficients >= 0, speeds > 0.
pub(crate) fn check_friction(f: &Friction) -> Result<(), ModelError> {
    let el = Element::Model;
    match *f {
        Friction::Coulomb { mu } => non_negative(&el, "friction.mu", mu).map(|_| ()),
        Friction::Regularised { mu, v_reg } => {
            non_negative(&el, "friction.mu", mu)?;
            positive(&el, "friction.v_regularise", v_reg).map(|_| ())
        }
        Friction::Stribeck {
            mu_static,
            mu_kinetic,
            v_stribeck,
        } => {
            non_negative(&el, "friction.mu_static", mu_static)?;
            non_negative(&el, "friction.mu_kinetic", mu_kinetic)?;
            positive(&el, "friction.v_stribeck", v_stribeck).map(|_| ())
        }
        Friction::StickSlip {
            mu_static,
            mu_kinetic,
        } => {
            non_negative(&el, "friction.mu_static", mu_static)?;
            non_negative(&el, "friction.mu_kinetic", mu_kinetic)?;
            if mu_static < mu_kinetic {
                return Err(ModelError::new(
                    el,
                    "friction.mu_static",
                    format!(
                        "must be at least mu_kinetic = {} (got {}): a body that can slide \
                         against more friction than holds it at rest has no stick phase",
                        fmt_num(mu_kinetic),
                        fmt_num(mu_static)
                    ),
                ));
            }
            Ok(())
        }
    }
}

/// Stick-slip with the slip measured at the contact point needs every body with a contact to
/// have its rotation locked: the stick constraint is on the centre's x-velocity only.
fn check_stick_slip(m: &Model) -> Result<(), ModelError> {
    if m.friction.stick_slip().is_none() || m.slip != super::Slip::ContactPoint {
        return Ok(());
    }
    match m
        .contacts
        .iter()
        .find(|c| !m.bodies[c.body].locked_rotation)
    {
        Some(c) => Err(ModelError::new(
            Element::Model,
            "friction.slip",
            format!(
                "law = \"stick-slip\" with slip = \"contact-point\" needs every body with a \
                 contact to have its rotation locked (body `{}` rotates): the stick phase \
                 holds the centre's slip speed; use slip = \"centre\"",
                m.bodies[c.body].name
            ),
        )),
        None => Ok(()),
    }
}

/// `name` is not empty and not taken by an earlier element of the same kind.
fn unique<'a>(
    el: &Element,
    kind: &str,
    name: &str,
    mut earlier: impl Iterator<Item = &'a str>,
) -> Result<(), ModelError> {
    if name.is_empty() {
        return Err(ModelError::new(el.clone(), "name", "must not be empty"));
    }
    if earlier.any(|o| o == name) {
        return Err(ModelError::new(
            el.clone(),
            "name",
            format!("{kind} name `{name}` used twice"),
        ));
    }
    Ok(())
}

/// Check every rule a model must obey: counts, names, indices, positive finite parameters,
/// no support spring of zero length and finite forces in the reference configuration.
pub fn validate(m: &Model) -> Result<(), ModelError> {
    let el = Element::Model;
    if m.bodies.is_empty() || m.bodies.len() > MAX_MODEL_BODIES {
        return Err(ModelError::new(
            el,
            "bodies",
            format!(
                "give 1 to {MAX_MODEL_BODIES} bodies (got {})",
                m.bodies.len()
            ),
        ));
    }
    if m.contacts.len() > MAX_MODEL_CONTACTS {
        return Err(ModelError::new(
            el,
            "contacts",
            format!(
                "at most {MAX_MODEL_CONTACTS} contacts (got {})",
                m.contacts.len()
            ),
        ));
    }
    if m.springs.len() > MAX_MODEL_SPRINGS {
        return Err(ModelError::new(
            el,
            "springs",
            format!(
                "at most {MAX_MODEL_SPRINGS} springs (got {})",
                m.springs.len()
            ),
        ));
    }
    positive(&el, "pretension", m.pretension)?;
    finite(&el, "disc_speed", m.disc_speed)?;
    check_friction(&m.friction)?;
    if let Some(r) = &m.rayleigh {
        non_negative(&el, "alpha", r.alpha)?;
        non_negative(&el, "beta", r.beta)?;
    }
    if !m.initial.perturbation.iter().all(|v| v.is_finite()) {
        return Err(ModelError::new(el, "perturbation", "must be finite"));
    }
    for (i, b) in m.bodies.iter().enumerate() {
        let el = Element::Body {
            index: i,
            name: b.name.clone(),
        };
        unique(
            &el,
            "body",
            &b.name,
            m.bodies[..i].iter().map(|o| o.name.as_str()),
        )?;
        if b.name == "ground" {
            return Err(ModelError::new(
                el,
                "name",
                "body name `ground` is reserved",
            ));
        }
        positive(&el, "mass", b.mass)?;
        positive(&el, "inertia", b.inertia)?;
        positive(&el, "width", 2.0 * b.half_width)?;
        positive(&el, "height", 2.0 * b.half_height)?;
        for (v, f) in b.reference.iter().zip(["x", "y", "theta_deg"]) {
            finite(&el, f, *v)?;
        }
    }
    let nb = m.bodies.len();
    let in_range = |el: &Element, field: &str, b: usize| {
        if b < nb {
            Ok(())
        } else {
            Err(ModelError::new(
                el.clone(),
                field,
                format!("body index {b} out of range (the model has {nb} bodies)"),
            ))
        }
    };
    let anchor_world = |a: &Anchor| match a {
        Anchor::Ground(p) => *p,
        Anchor::Body { body, point } => {
            let [x, y, th] = m.bodies[*body].reference;
            world_point(x, y, th, *point)
        }
    };
    for (i, sp) in m.springs.iter().enumerate() {
        let el = Element::Spring {
            index: i,
            name: sp.name.clone(),
        };
        unique(
            &el,
            "spring",
            &sp.name,
            m.springs[..i].iter().map(|o| o.name.as_str()),
        )?;
        in_range(&el, "body", sp.body)?;
        finite_point(&el, "point", sp.point)?;
        positive(&el, "k", sp.k)?;
        positive(&el, "free_length", sp.free_length)?;
        non_negative(&el, "c", sp.c)?;
        match &sp.anchor {
            Anchor::Ground(p) => {
                finite_point(&el, "anchor_point", *p)?;
            }
            Anchor::Body { body, point } => {
                in_range(&el, "anchor", *body)?;
                if *body == sp.body {
                    return Err(ModelError::new(
                        el,
                        "anchor",
                        "a spring cannot join a body to itself",
                    ));
                }
                finite_point(&el, "anchor_point", *point)?;
            }
        }
        let [x, y, th] = m.bodies[sp.body].reference;
        let p = world_point(x, y, th, sp.point);
        // The spring's direction is undefined if its ends coincide.
        let l = (p - anchor_world(&sp.anchor)).norm();
        if l.is_nan() || l <= 1e-9 * sp.free_length.max(1e-300) {
            return Err(ModelError::new(
                el,
                "free_length",
                format!(
                    "spring `{}` has (numerically) zero length in the reference configuration",
                    sp.name
                ),
            ));
        }
    }
    for (j, c) in m.contacts.iter().enumerate() {
        let el = Element::Contact {
            index: j,
            name: c.name.clone(),
        };
        unique(
            &el,
            "contact",
            &c.name,
            m.contacts[..j].iter().map(|o| o.name.as_str()),
        )?;
        in_range(&el, "body", c.body)?;
        finite_point(&el, "point", c.point)?;
        positive(&el, "k", c.spring.k)?;
        positive(&el, "free_length", c.spring.free_length)?;
        non_negative(&el, "c", c.spring.c)?;
        if let Switch::Smooth { sigma } = c.spring.switch {
            positive(&el, "sigma", sigma)?;
        }
        finite(&el, "face", c.face.level)?;
        if c.face.normal.abs() != 1.0 {
            return Err(ModelError::new(
                el,
                "face",
                "the face normal must be +1 or -1",
            ));
        }
    }
    reference_forces_are_finite(m)?;
    check_stick_slip(m)?;
    contacts_are_resolved(m)
}

/// Smallest pretension compression P0/k accepted, as a fraction of the contact's length
/// scale (its free length, its body's size and reference position): positions carry a
/// round-off of 2.2e-16 of that scale, so a compression of 1e-9 of it is resolved to 2e-7,
/// and the default rtol of 1e-10 to 10 %. Below it the contact force is round-off.
pub const MIN_COMPRESSION: f64 = 1e-9;
/// Largest smooth-switch width 1/sigma accepted, as a fraction of the pretension's
/// compression P0/k. The README's smooth-vs-hard table (case 2, P0/k = 1e-4 m) measures the
/// largest difference to the hard switch at 1.02 P0 for 1/sigma = P0/k, 0.21 P0 at 0.1 P0/k
/// and 2e-3 P0 at 0.01 P0/k: a wider switch is another contact law, not a smoothed one.
pub const MAX_SWITCH_WIDTH: f64 = 0.1;

/// The contact springs resolve their pretension: P0/k not lost in round-off
/// ([`MIN_COMPRESSION`]), and a smooth switch narrower than it ([`MAX_SWITCH_WIDTH`]).
fn contacts_are_resolved(m: &Model) -> Result<(), ModelError> {
    for (j, c) in m.contacts.iter().enumerate() {
        let el = Element::Contact {
            index: j,
            name: c.name.clone(),
        };
        let delta = m.pretension / c.spring.k;
        let b = &m.bodies[c.body];
        let scale = [
            c.spring.free_length,
            b.half_width,
            b.half_height,
            b.reference[0].abs(),
            b.reference[1].abs(),
        ]
        .into_iter()
        .fold(0.0, f64::max);
        if !(delta >= MIN_COMPRESSION * scale) {
            return Err(ModelError::new(
                Element::Model,
                "pretension",
                format!(
                    "the pretension compresses contact `{}` by P0/k = {} m, below {} of its \
                     length scale {} m: the contact force would be lost in round-off",
                    c.name,
                    fmt_num(delta),
                    fmt_num(MIN_COMPRESSION),
                    fmt_num(scale)
                ),
            ));
        }
        if let Switch::Smooth { sigma } = c.spring.switch {
            if !(1.0 / sigma <= MAX_SWITCH_WIDTH * delta) {
                return Err(ModelError::new(
                    el,
                    "sigma",
                    format!(
                        "the smooth switch's width 1/sigma = {} m must be at most {} of the \
                         pretension's compression P0/k = {} m (sigma >= {} 1/m): a wider \
                         switch changes the contact force itself",
                        fmt_num(1.0 / sigma),
                        fmt_num(MAX_SWITCH_WIDTH),
                        fmt_num(delta),
                        crate::text::readable(1.0 / (MAX_SWITCH_WIDTH * delta))
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The forces in the reference configuration, element by element through the laws: a
/// stiffness, length or pretension out of range overflows here (paper eqs. 2, 3, 5, 6).
fn reference_forces_are_finite(m: &Model) -> Result<(), ModelError> {
    let pose = |b: usize| m.bodies[b].reference;
    let torque = |r: Vector2<f64>, f: Vector2<f64>| r.x * f.y - r.y * f.x;
    let not_finite = |el: Element| {
        ModelError::new(
            el,
            "k",
            "the forces in the reference configuration are not finite: a stiffness, length or pretension is out of range",
        )
    };
    for (i, sp) in m.springs.iter().enumerate() {
        let [x, y, th] = pose(sp.body);
        let p = world_point(x, y, th, sp.point);
        let a = match &sp.anchor {
            Anchor::Ground(a) => *a,
            Anchor::Body { body, point } => {
                let [x, y, th] = pose(*body);
                world_point(x, y, th, *point)
            }
        };
        let f = spring_force(p, a, sp.k, sp.free_length);
        if !(f.iter().all(|v| v.is_finite()) && torque(p - Vector2::new(x, y), f).is_finite()) {
            return Err(not_finite(Element::Spring {
                index: i,
                name: sp.name.clone(),
            }));
        }
    }
    for (j, c) in m.contacts.iter().enumerate() {
        let [x, y, th] = pose(c.body);
        let p = world_point(x, y, th, c.point);
        let n = c.spring.normal_force(c.face.length(p.y));
        // At rest the sliding speed is the disc speed.
        let mu = m.friction.mu(m.disc_speed);
        let f = Vector2::new(mu * n, c.face.normal * n);
        if n.is_finite() && !(mu * n).is_finite() {
            // A finite normal force times the friction coefficient: the coefficient's fault.
            return Err(ModelError::new(
                Element::Model,
                "friction.mu",
                format!(
                    "the friction force mu N at contact `{}` is not finite (mu = {}, N = {} N): \
                     the friction coefficient is out of range",
                    c.name,
                    fmt_num(mu),
                    fmt_num(n)
                ),
            ));
        }
        if !(f.iter().all(|v| v.is_finite()) && torque(p - Vector2::new(x, y), f).is_finite()) {
            return Err(not_finite(Element::Contact {
                index: j,
                name: c.name.clone(),
            }));
        }
    }
    Ok(())
}
