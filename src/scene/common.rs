//! What both scene forms (the paper models and the general form) share: the friction law
//! of `[friction]`, the disc speed, the initial state, and a contact's switch. Used by
//! `build` and `general`; imports neither.

use super::checks::Checker;
use super::schema::*;
use super::SceneError;
use crate::laws::{Friction, Switch};
use crate::model::builder::DEFAULT_SIGMA;
use crate::model::{validate, Initial, Slip, Start};
use std::path::Path;

/// The friction law of `[friction]`.
fn friction(ck: &Checker, f: &File, path: &Path) -> Result<Friction, SceneError> {
    let fr = &f.friction;
    if fr.law != LawKind::Regularised {
        if let Some(v) = &fr.v_regularise {
            return Err(ck.err(
                v.span(),
                "friction.v_regularise",
                "only applies to law = \"regularised\"".into(),
            ));
        }
    }
    Ok(match fr.law {
        LawKind::Coulomb | LawKind::Regularised => {
            for (v, k) in [
                (&fr.mu_static, "friction.mu_static"),
                (&fr.mu_kinetic, "friction.mu_kinetic"),
                (&fr.v_stribeck, "friction.v_stribeck"),
            ] {
                if let Some(v) = v {
                    let laws = if k == "friction.v_stribeck" {
                        "law = \"stribeck\""
                    } else {
                        "law = \"stribeck\" or \"stick-slip\""
                    };
                    return Err(ck.err(v.span(), k, format!("only applies to {laws}")));
                }
            }
            let mu = match &fr.mu {
                Some(v) => ck.non_negative(v, "friction.mu")?,
                None => 0.0,
            };
            if fr.law == LawKind::Coulomb {
                Friction::Coulomb { mu }
            } else {
                let v_reg = match &fr.v_regularise {
                    Some(v) => ck.positive(v, "friction.v_regularise")?,
                    None => {
                        return Err(ck.err(
                            f.model.span(),
                            "friction.v_regularise",
                            "required by law = \"regularised\"".into(),
                        ))
                    }
                };
                Friction::Regularised { mu, v_reg }
            }
        }
        LawKind::StickSlip => stick_slip(ck, f, path)?,
        LawKind::Stribeck => {
            if let Some(v) = &fr.mu {
                return Err(ck.err(
                    v.span(),
                    "friction.mu",
                    "law = \"stribeck\" takes mu_static and mu_kinetic".into(),
                ));
            }
            let need = |v: &Option<Num>, k: &str| -> Result<f64, SceneError> {
                match v {
                    Some(v) => ck.non_negative(v, k),
                    None => Err(SceneError {
                        file: path.to_path_buf(),
                        line: None,
                        key: Some(k.into()),
                        message: "required by law = \"stribeck\"".into(),
                    }),
                }
            };
            let mu_static = need(&fr.mu_static, "friction.mu_static")?;
            let mu_kinetic = need(&fr.mu_kinetic, "friction.mu_kinetic")?;
            let v_stribeck = need(&fr.v_stribeck, "friction.v_stribeck")?;
            if v_stribeck <= 0.0 {
                let v = fr.v_stribeck.as_ref().unwrap();
                return Err(ck.err(
                    v.span(),
                    "friction.v_stribeck",
                    format!("must be positive (got {v_stribeck})"),
                ));
            }
            Friction::Stribeck {
                mu_static,
                mu_kinetic,
                v_stribeck,
            }
        }
    })
}

/// `law = "stick-slip"`: `mu_static >= mu_kinetic >= 0`, both required, nothing else.
fn stick_slip(ck: &Checker, f: &File, path: &Path) -> Result<Friction, SceneError> {
    let fr = &f.friction;
    for (v, k) in [
        (&fr.mu, "friction.mu"),
        (&fr.v_stribeck, "friction.v_stribeck"),
    ] {
        if let Some(v) = v {
            return Err(ck.err(
                v.span(),
                k,
                "law = \"stick-slip\" takes mu_static and mu_kinetic only".into(),
            ));
        }
    }
    let need = |v: &Option<Num>, k: &str| -> Result<(f64, Num), SceneError> {
        match v {
            Some(v) => Ok((ck.non_negative(v, k)?, v.clone())),
            None => Err(SceneError {
                file: path.to_path_buf(),
                line: None,
                key: Some(k.into()),
                message: "required by law = \"stick-slip\"".into(),
            }),
        }
    };
    let (mu_static, s) = need(&fr.mu_static, "friction.mu_static")?;
    let (mu_kinetic, _) = need(&fr.mu_kinetic, "friction.mu_kinetic")?;
    let law = Friction::StickSlip {
        mu_static,
        mu_kinetic,
    };
    validate::check_friction(&law).map_err(|e| ck.model(e, "friction.mu_static", s.span()))?;
    Ok(law)
}

/// The model-independent parts of a model: friction, slip, disc speed, initial state.
pub(super) struct Common {
    pub friction: Friction,
    pub slip: Slip,
    pub speed: f64,
    pub initial: Initial,
}

pub(super) fn common(ck: &Checker, f: &File, path: &Path) -> Result<Common, SceneError> {
    let friction = friction(ck, f, path)?;
    let slip = match f.friction.slip {
        SlipKind::Centre => Slip::Centre,
        SlipKind::ContactPoint => Slip::ContactPoint,
    };
    let speed = ck.finite(&f.disc.speed, "disc.speed")?;
    let pert = &f.initial.perturbation;
    let mut perturbation = [0.0; 6];
    for (i, (v, k)) in [
        (&pert.x, "x"),
        (&pert.y, "y"),
        (&pert.theta, "theta"),
        (&pert.vx, "vx"),
        (&pert.vy, "vy"),
        (&pert.omega, "omega"),
    ]
    .into_iter()
    .enumerate()
    {
        perturbation[i] = ck.opt(v, &format!("initial.perturbation.{k}"), 0.0, false)?;
    }
    let start = match f.initial.start {
        StartKind::Reference => Start::Reference,
        StartKind::FrictionlessEquilibrium => Start::FrictionlessEquilibrium,
        StartKind::Equilibrium => Start::Equilibrium,
    };
    Ok(Common {
        friction,
        slip,
        speed,
        initial: Initial {
            start,
            perturbation,
        },
    })
}

/// A `friction.*` rule of the resolved model placed on its key's line when the file has it.
pub(super) fn friction_line(ck: &Checker, mut e: SceneError) -> SceneError {
    if let Some(k) = e.key.as_deref().filter(|k| k.starts_with("friction.")) {
        if let Some(pos) = super::key_position(ck.src, k) {
            e.line = Some(pos);
        }
    }
    e
}

/// Contact switch from `switch` and `sigma` keys under `prefix`.
pub(super) fn parse_switch(
    ck: &Checker,
    switch: &toml::Spanned<SwitchKind>,
    sigma: &Option<Num>,
    prefix: &str,
) -> Result<Switch, SceneError> {
    Ok(match *switch.get_ref() {
        SwitchKind::Hard => {
            if let Some(s) = sigma {
                return Err(ck.err(
                    s.span(),
                    &format!("{prefix}sigma"),
                    "sigma only applies to switch = \"smooth\"".into(),
                ));
            }
            Switch::Hard
        }
        SwitchKind::Smooth => Switch::Smooth {
            sigma: ck.opt(sigma, &format!("{prefix}sigma"), DEFAULT_SIGMA, true)?,
        },
    })
}
