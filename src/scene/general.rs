//! The general form: `[[bodies]]`, `[[springs]]`, `[[contacts]]` on a disc with a top face
//! at y = 0 and a bottom face at y = -thickness, built through [`ModelBuilder`] so that a
//! scene and a model built in code obey the same rules. A [`ModelError`] comes back as the
//! key and span of the element's entry.

use super::common::{friction_line, parse_switch, Common};
use super::checks::Checker;
use super::schema::{self, Corner as SceneCorner, File, Num, Vec2};
use super::SceneError;
use crate::model::builder::{
    AnchorSpec, At, BodySpec, ContactSpec, Corner, DiscFace, ModelBuilder, SpringSpec,
};
use crate::model::{Element, Model, ModelError};
use std::ops::Range;
use toml::Spanned;

/// A body point given as `point = [u, v]` or `corner = "..."` (exactly one).
fn at(
    ck: &Checker,
    point: &Option<Spanned<Vec2>>,
    corner: Option<SceneCorner>,
    key: &str,
    span: Range<usize>,
) -> Result<At, SceneError> {
    match (point, corner) {
        (Some(p), None) => Ok(At::Point(p.get_ref().0)),
        (None, Some(c)) => Ok(At::Corner(match c {
            SceneCorner::TopLeft => Corner::TopLeft,
            SceneCorner::TopRight => Corner::TopRight,
            SceneCorner::BottomLeft => Corner::BottomLeft,
            SceneCorner::BottomRight => Corner::BottomRight,
            SceneCorner::Centre => Corner::Centre,
        })),
        _ => Err(ck.err(
            span,
            key,
            "give exactly one of `point` (body frame, m) and `corner`".into(),
        )),
    }
}

/// The value of an optional number without checking it: the builder checks.
fn val(v: &Option<Num>) -> Option<f64> {
    v.as_ref().map(|v| *v.get_ref())
}

/// The model of a general-form scene.
pub(super) fn model(ck: &Checker, f: &File, name: &str, c: Common) -> Result<Model, SceneError> {
    let mut b = ModelBuilder::new(name)
        .disc_speed(c.speed)
        .friction(c.friction)
        .slip(c.slip)
        .start(c.initial.start)
        .perturbation(c.initial.perturbation);
    match &f.pretension {
        Some(p) => b = b.pretension(*p.get_ref()),
        None => {
            return Err(ck.err(
                f.model.span(),
                "pretension",
                "required by model = \"general\" (the force unit of N/P0)".into(),
            ))
        }
    }
    if let Some(t) = &f.disc.thickness {
        b = b.disc_thickness(*t.get_ref());
    }
    let bodies = f.bodies.as_deref().unwrap_or_default();
    let springs = f.springs.as_deref().unwrap_or_default();
    let contacts = f.contacts.as_deref().unwrap_or_default();
    for s in bodies {
        let mut spec = BodySpec::new(
            s.name.get_ref(),
            *s.mass.get_ref(),
            *s.width.get_ref(),
            *s.height.get_ref(),
        );
        spec.inertia = val(&s.inertia);
        spec.x = val(&s.x).unwrap_or(0.0);
        spec.y = val(&s.y);
        spec.theta_deg = val(&s.theta_deg).unwrap_or(0.0);
        spec.locked_rotation = s.locked_rotation;
        b = b.body(spec);
    }
    for (j, s) in contacts.iter().enumerate() {
        let key = format!("contacts[{j}]");
        let face = match s.face.get_ref() {
            schema::FaceKind::Top => DiscFace::Top,
            schema::FaceKind::Bottom => DiscFace::Bottom,
        };
        let mut spec = ContactSpec::new(
            s.name.get_ref(),
            s.body.get_ref(),
            at(ck, &s.point, s.corner, &key, s.name.span())?,
            face,
            *s.k.get_ref(),
            *s.free_length.get_ref(),
        )
        .switch(parse_switch(ck, &s.switch, &s.sigma, &format!("{key}."))?);
        spec.pretension = val(&s.pretension);
        spec.c = ck.opt_non_negative(&s.c, &format!("{key}.c"))?;
        b = b.contact(spec);
    }
    for (i, s) in springs.iter().enumerate() {
        let key = format!("springs[{i}]");
        let on = (s.anchor.get_ref() != "ground").then(|| s.anchor.get_ref().clone());
        let anchor = match (&s.angle_deg, &s.anchor_point) {
            (Some(a), None) => AnchorSpec::Angle {
                on,
                deg: *a.get_ref(),
            },
            (None, Some(p)) => AnchorSpec::Point {
                on,
                point: p.get_ref().0,
            },
            _ => {
                return Err(ck.err(
                    s.body.span(),
                    &key,
                    "give exactly one of `angle_deg` and `anchor_point`".into(),
                ))
            }
        };
        let sname = s
            .name
            .as_ref()
            .map_or_else(|| format!("spring{i}"), |n| n.get_ref().clone());
        let mut spec = SpringSpec::new(
            &sname,
            s.body.get_ref(),
            at(ck, &s.point, s.corner, &key, s.body.span())?,
            *s.k.get_ref(),
            *s.free_length.get_ref(),
        );
        spec.anchor = anchor;
        spec.c = ck.opt_non_negative(&s.c, &format!("{key}.c"))?;
        b = b.spring(spec);
    }
    b.build().map_err(|e| place(ck, f, e))
}

/// The key and span of the entry whose rule `e` breaks.
fn place(ck: &Checker, f: &File, e: ModelError) -> SceneError {
    let whole = f.model.span();
    let num = |v: &Num| v.span();
    let opt = |v: &Option<Num>, or: Range<usize>| v.as_ref().map_or(or, |v| v.span());
    let (key, span) = match &e.element {
        Element::Model => {
            let key = match e.field.as_str() {
                "disc_speed" => "disc.speed".to_string(),
                "disc_thickness" => "disc.thickness".to_string(),
                "perturbation" => "initial.perturbation".to_string(),
                k => k.to_string(),
            };
            let span = match e.field.as_str() {
                "pretension" => opt(&f.pretension, whole),
                "disc_speed" => num(&f.disc.speed),
                "disc_thickness" => opt(&f.disc.thickness, whole),
                _ => whole,
            };
            (key, span)
        }
        Element::Body { index, .. } => {
            let s = &f.bodies.as_deref().unwrap_or_default()[*index];
            let span = match e.field.as_str() {
                "mass" => num(&s.mass),
                "width" => num(&s.width),
                "height" => num(&s.height),
                "inertia" => opt(&s.inertia, s.name.span()),
                "x" => opt(&s.x, s.name.span()),
                "y" => opt(&s.y, s.name.span()),
                "theta_deg" => opt(&s.theta_deg, s.name.span()),
                _ => s.name.span(),
            };
            (format!("bodies[{index}].{}", e.field), span)
        }
        Element::Spring { index, .. } => {
            let s = &f.springs.as_deref().unwrap_or_default()[*index];
            let span = match e.field.as_str() {
                "k" => num(&s.k),
                "free_length" => num(&s.free_length),
                "c" => opt(&s.c, num(&s.k)),
                "angle_deg" => opt(&s.angle_deg, s.body.span()),
                "anchor" => s.anchor.span(),
                "anchor_point" => s.anchor_point.as_ref().map_or(s.body.span(), |p| p.span()),
                "point" => s.point.as_ref().map_or(s.body.span(), |p| p.span()),
                "name" => s.name.as_ref().map_or(s.body.span(), |n| n.span()),
                _ => s.body.span(),
            };
            (format!("springs[{index}].{}", e.field), span)
        }
        Element::Contact { index, .. } => {
            let s = &f.contacts.as_deref().unwrap_or_default()[*index];
            let span = match e.field.as_str() {
                "k" => num(&s.k),
                "free_length" => num(&s.free_length),
                "pretension" => opt(&s.pretension, num(&s.k)),
                "c" => opt(&s.c, num(&s.k)),
                "sigma" => opt(&s.sigma, s.name.span()),
                "body" => s.body.span(),
                "face" => s.face.span(),
                "point" => s.point.as_ref().map_or(s.name.span(), |p| p.span()),
                _ => s.name.span(),
            };
            (format!("contacts[{index}].{}", e.field), span)
        }
    };
    friction_line(ck, ck.model(e, &key, span))
}
