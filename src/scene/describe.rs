//! What `squeal check` prints: the scene's model and settings in words and readable numbers
//! (display names, never Rust Debug output).

use super::Scene;
use crate::model::Anchor;
use crate::settings::{Atol, Method, SpringMode};
use std::fmt::Write;

/// `x` with at most six significant digits (plain when of ordinary size, else `1.5e7`).
pub fn readable(x: f64) -> String {
    crate::text::num(x, 6)
}

/// A point `(x, y)` in readable numbers.
fn point(x: f64, y: f64) -> String {
    format!("({}, {})", readable(x), readable(y))
}

/// One paragraph: the model's elements, then its loading and both backends' settings.
pub(super) fn describe(sc: &Scene) -> String {
    let m = &sc.model;
    let r = readable;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "scene \"{}\" ({}): {} model, t_end = {} s",
        sc.name,
        sc.path.display(),
        sc.kind,
        r(sc.t_end)
    );
    for b in &m.bodies {
        let _ = writeln!(
            s,
            "  body {}: m = {} kg, I = {} kg m^2, 2w x 2h = {} x {} m{}, reference centre {} m",
            b.name,
            r(b.mass),
            r(b.inertia),
            r(2.0 * b.half_width),
            r(2.0 * b.half_height),
            if b.locked_rotation {
                ", rotation locked"
            } else {
                ""
            },
            point(b.reference[0], b.reference[1])
        );
    }
    for sp in &m.springs {
        let a = match &sp.anchor {
            Anchor::Ground(a) => format!("ground {}", point(a.x, a.y)),
            Anchor::Body { body, point: p } => {
                format!("{} {}", m.bodies[*body].name, point(p.x, p.y))
            }
        };
        let _ = writeln!(
            s,
            "  support spring {}: k = {} N/m, L = {} m{}, at {} of {}, anchored at {a}",
            sp.name,
            r(sp.k),
            r(sp.free_length),
            dashpot(sp.c),
            point(sp.point.x, sp.point.y),
            m.bodies[sp.body].name
        );
    }
    for c in &m.contacts {
        let _ = writeln!(
            s,
            "  contact {}: k = {} N/m, L = {} m{}, {} switch, at {} of {}, disc {} face y = {} m",
            c.name,
            r(c.spring.k),
            r(c.spring.free_length),
            dashpot(c.spring.c),
            c.spring.switch,
            point(c.point.x, c.point.y),
            m.bodies[c.body].name,
            if c.face.normal > 0.0 { "top" } else { "bottom" },
            r(c.face.level)
        );
    }
    let _ = writeln!(
        s,
        "  pretension P0 = {} N, disc speed V = {} m/s, {} friction (slip measured at {}), start at {}",
        r(m.pretension),
        r(m.disc_speed),
        m.friction,
        m.slip,
        m.initial.start
    );
    if let Some(ry) = &m.rayleigh {
        let _ = writeln!(
            s,
            "  Rayleigh damping C = alpha M + beta K: alpha = {} 1/s, beta = {} s (K at the start state)",
            r(ry.alpha),
            r(ry.beta)
        );
    }
    let (sv, en) = (&sc.solver, &sc.engine);
    let method = match sv.method {
        Method::Rk4 => format!("RK4, dt {} s", r(sv.dt)),
        Method::Dopri5 => format!("Dormand-Prince 5(4), rtol {}, {}", r(sv.rtol), atol(sv.atol)),
        Method::Dop853 => format!("Dormand-Prince 8(5,3), rtol {}, {}", r(sv.rtol), atol(sv.atol)),
    };
    let _ = writeln!(
        s,
        "  ode: {method}, output every {} s; engine: dt {} s, springs as {}, half-step start {}, {} substep{}",
        r(sv.output_dt),
        r(en.dt),
        match en.springs {
            SpringMode::Force => "exact forces",
            SpringMode::Joint => "rapier spring joints",
        },
        if en.half_step_start { "on" } else { "off" },
        en.substeps,
        if en.substeps == 1 { "" } else { "s" }
    );
    s
}

/// ", dashpot c = .. N s/m" for a damped element, nothing for an undamped one (so an undamped
/// scene's description is unchanged).
fn dashpot(c: f64) -> String {
    if c > 0.0 {
        format!(", dashpot c = {} N s/m", crate::text::readable(c))
    } else {
        String::new()
    }
}

/// How `describe` states the absolute tolerance.
fn atol(a: Atol) -> String {
    match a {
        Atol::Scalar(a) => format!("atol {}", readable(a)),
        Atol::Natural(c) => format!("atol {} x each state's natural size", readable(c)),
    }
}
