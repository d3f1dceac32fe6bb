//! From the checked schema to a [`Scene`]: the top-level sections (friction, disc, initial
//! state, solver, engine) and the paper models ([pad], [support], [contact]).
//! The general form is in `general.rs`; what both forms share (friction, disc speed,
//! initial state, the contact switch) is in `common.rs`, so the imports run
//! common <- general <- build.

use super::checks::Checker;
use super::schema::*;
use super::common::{common, friction_line, parse_switch, Common};
use super::{general, solver::settings, ModelKind, Scene, SceneError};
use crate::model::{validate, Element, Model, ModelError, PaperParams};
use std::path::Path;

/// The whole scene from its parsed file.
pub(super) fn build(ck: &Checker, f: File, path: &Path) -> Result<Scene, SceneError> {
    let kind = *f.model.get_ref();
    let t_end = ck.positive(&f.t_end, "t_end")?;
    let c = common(ck, &f, path)?;
    let (solver, engine) = settings(ck, &f, t_end)?;
    let name = f.name.clone().unwrap_or_else(|| {
        path.file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default()
    });
    let mut model = match kind {
        ModelKind::Pad3 | ModelKind::Prior2 => {
            for (present, key) in [
                (f.bodies.is_some(), "bodies"),
                (f.springs.is_some(), "springs"),
                (f.contacts.is_some(), "contacts"),
                (f.pretension.is_some(), "pretension"),
                (f.disc.thickness.is_some(), "disc.thickness"),
            ] {
                if present {
                    return Err(ck.err(f.model.span(), key, "belongs to model = \"general\"; the paper models take [pad], [support] and [contact]".into()));
                }
            }
            let need = |present: bool, key: &str| {
                if present {
                    Ok(())
                } else {
                    Err(ck.err(
                        f.model.span(),
                        key,
                        format!("missing section [{key}] (required by this model)"),
                    ))
                }
            };
            need(f.pad.is_some(), "pad")?;
            need(f.support.is_some(), "support")?;
            need(f.contact.is_some(), "contact")?;
            let params = paper_params(ck, &f, kind, c)?;
            let model = match kind {
                ModelKind::Pad3 => Model::pad3(&name, &params),
                _ => Model::prior2(&name, &params),
            };
            validate(&model).map_err(|e| paper_error(ck, &f, e))?;
            model
        }
        ModelKind::General => {
            for (present, key) in [
                (f.pad.is_some(), "pad"),
                (f.support.is_some(), "support"),
                (f.contact.is_some(), "contact"),
            ] {
                if present {
                    return Err(ck.err(f.model.span(), key, "belongs to the paper models; model = \"general\" takes [[bodies]], [[springs]] and [[contacts]]".into()));
                }
            }
            general::model(ck, &f, &name, c)?
        }
    };
    model.rayleigh = rayleigh(ck, &f)?;
    Ok(Scene {
        path: path.to_path_buf(),
        name,
        kind,
        model,
        t_end,
        solver,
        engine,
    })
}

/// Rayleigh damping of `[damping]` (`None` without the section): alpha and beta finite and
/// >= 0, each 0 when absent.
fn rayleigh(ck: &Checker, f: &File) -> Result<Option<crate::model::Rayleigh>, SceneError> {
    let Some(d) = &f.damping else {
        return Ok(None);
    };
    Ok(Some(crate::model::Rayleigh {
        alpha: ck.opt_non_negative(&d.alpha, "damping.alpha")?,
        beta: ck.opt_non_negative(&d.beta, "damping.beta")?,
    }))
}

/// The key and span in [pad], [support] or [contact] of a rule the paper model breaks.
fn paper_error(ck: &Checker, f: &File, e: ModelError) -> SceneError {
    let (pad, support, contact) = (
        f.pad.as_ref().unwrap(),
        f.support.as_ref().unwrap(),
        f.contact.as_ref().unwrap(),
    );
    let (key, span) = match (&e.element, e.field.as_str()) {
        (Element::Body { .. }, "mass") => ("pad.mass".to_string(), pad.mass.span()),
        (Element::Body { .. }, "width") => ("pad.width".to_string(), pad.width.span()),
        (Element::Body { .. }, "height") => ("pad.height".to_string(), pad.height.span()),
        (Element::Body { .. }, "inertia") => (
            "pad.inertia".to_string(),
            pad.inertia.as_ref().map_or(pad.mass.span(), |v| v.span()),
        ),
        (Element::Spring { index, .. }, "k") => (format!("support.k[{index}]"), support.k.span()),
        (Element::Spring { index, .. }, "free_length") => (
            format!("support.free_length[{index}]"),
            support.free_length.span(),
        ),
        (Element::Spring { index, .. }, "c") => (
            format!("support.c[{index}]"),
            support.c.as_ref().map_or(support.k.span(), |v| v.span()),
        ),
        (Element::Contact { index, .. }, "c") => (
            format!("contact.c[{index}]"),
            contact.c.as_ref().map_or(contact.k.span(), |v| v.span()),
        ),
        (Element::Spring { index, .. }, _) => {
            let a = [&support.a1_deg, &support.a2_deg][(*index).min(1)];
            (format!("support.a{}_deg", index + 1), a.span())
        }
        (Element::Contact { index, .. }, "k") => (format!("contact.k[{index}]"), contact.k.span()),
        (Element::Contact { index, .. }, "free_length") => (
            format!("contact.free_length[{index}]"),
            contact.free_length.span(),
        ),
        (Element::Contact { .. }, "sigma") => (
            "contact.sigma".to_string(),
            contact.sigma.as_ref().map_or(f.model.span(), |s| s.span()),
        ),
        (Element::Model, "disc_speed") => ("disc.speed".to_string(), f.disc.speed.span()),
        (Element::Model, k) if k.starts_with("friction.") => (k.to_string(), f.model.span()),
        (Element::Model, "perturbation") => ("initial.perturbation".to_string(), f.model.span()),
        _ => ("contact.pretension".to_string(), contact.pretension.span()),
    };
    friction_line(ck, ck.model(e, &key, span))
}

/// The paper models' parameters from [pad], [support] and [contact].
fn paper_params(
    ck: &Checker,
    f: &File,
    kind: ModelKind,
    c: Common,
) -> Result<PaperParams, SceneError> {
    let (pad, support, contact) = (
        f.pad.as_ref().unwrap(),
        f.support.as_ref().unwrap(),
        f.contact.as_ref().unwrap(),
    );
    let width = ck.positive(&pad.width, "pad.width")?;
    let height = ck.positive(&pad.height, "pad.height")?;
    let mass = ck.positive(&pad.mass, "pad.mass")?;
    let inertia = match &pad.inertia {
        Some(v) => Some(ck.positive(v, "pad.inertia")?),
        None => None,
    };
    let a1 = ck.finite(&support.a1_deg, "support.a1_deg")?;
    let a2 = ck.finite(&support.a2_deg, "support.a2_deg")?;
    let support_k = ck.pair_positive(&support.k, "support.k")?;
    let support_l = ck.pair_positive(&support.free_length, "support.free_length")?;
    let contact_k = ck.pair_positive(&contact.k, "contact.k")?;
    let contact_l = ck.pair_positive(&contact.free_length, "contact.free_length")?;
    let support_c = ck.pair_non_negative(&support.c, "support.c")?;
    let contact_c = ck.pair_non_negative(&contact.c, "contact.c")?;
    let p0 = ck.positive(&contact.pretension, "contact.pretension")?;
    if kind == ModelKind::Prior2 {
        if let Some(v) = &contact.c {
            let p = v.get_ref().get();
            if p[0] != p[1] {
                return Err(ck.err(
                    v.span(),
                    "contact.c",
                    "the prior model has one contact spring: give a single number".into(),
                ));
            }
        }
        for (v, key) in [
            (&contact.k, "contact.k"),
            (&contact.free_length, "contact.free_length"),
        ] {
            let p = v.get_ref().get();
            if p[0] != p[1] {
                return Err(ck.err(
                    v.span(),
                    key,
                    "the prior model has one contact spring: give a single number".into(),
                ));
            }
        }
    }
    for j in 0..2 {
        let delta0 = p0 / contact_k[j];
        if delta0 >= contact_l[j] {
            return Err(ck.err(
                contact.pretension.span(),
                "contact.pretension",
                format!(
                    "pretension {p0} N compresses contact spring {} by {delta0:e} m, past its free length {} m (zero or negative length)",
                    j + 3,
                    contact_l[j]
                ),
            ));
        }
    }
    // Both contacts rest on one flat disc: L3 - P0/k3 must equal L4 - P0/k4 (docs/model.md).
    let gap = |j: usize| contact_l[j] - p0 / contact_k[j];
    if kind == ModelKind::Pad3 && (gap(0) - gap(1)).abs() > 1e-12 * contact_l[0].max(contact_l[1]) {
        return Err(ck.err(
            contact.free_length.span(),
            "contact.free_length",
            format!(
                "the pretensioned contact springs must have equal lengths on a flat disc: L3 - P0/k3 = {:e} m but L4 - P0/k4 = {:e} m",
                gap(0),
                gap(1)
            ),
        ));
    }
    let switch = parse_switch(ck, &contact.switch, &contact.sigma, "contact.")?;
    Ok(PaperParams {
        width,
        height,
        mass,
        inertia,
        a1_deg: a1,
        a2_deg: a2,
        support_k,
        support_free_length: support_l,
        support_c,
        contact_k,
        contact_free_length: contact_l,
        contact_c,
        pretension: p0,
        switch,
        friction: c.friction,
        slip: c.slip,
        disc_speed: c.speed,
        initial: c.initial,
    })
}
