//! Mode-shape figures: every mode of a stability analysis drawn as the bodies' outlines at
//! eight phases of one cycle, springs and contact springs drawn, displacements exaggerated.
//!
//! The displacement at phase phi of a mode with shape u (one complex entry per free
//! coordinate, `Mode::shape`) is `a Re(u e^{i phi})` about the static equilibrium. A shape's
//! size is arbitrary, so the amplitude `a` of each mode is chosen to make the largest
//! displacement of a body point over the cycle [`SHOWN_FRACTION`] of the widest body; the
//! figure states `a` (the drawn displacement of a unit shape entry, in mm per m or rad).
//! Hand-written SVG (no font metrics needed), deterministic to the byte.

use crate::analysis::stability::{free_coords, Analysis, Mode};
use crate::model::{world_point, Anchor, Model};
use crate::text::num;
use nalgebra::Vector2;
use std::fmt::Write;

/// Phases drawn per cycle.
pub const PHASES: usize = 8;
/// The largest body-point displacement is drawn as this fraction of the widest body.
pub const SHOWN_FRACTION: f64 = 0.15;
/// Panel width in pixels (eight per row).
const PANEL_W: f64 = 124.0;
const MARGIN: f64 = 8.0;
const TITLE_H: f64 = 57.0;
/// Okabe-Ito colours, one per body.
const COLOURS: [&str; 4] = ["#0072b2", "#d55e00", "#009e73", "#cc79a7"];

/// The bodies' poses (x, y, theta; 3 per body) at the equilibrium of `an`.
pub(crate) fn equilibrium_poses(model: &Model, an: &Analysis) -> Vec<f64> {
    let mut q: Vec<f64> = model
        .bodies
        .iter()
        .flat_map(|b| b.reference.iter().copied())
        .collect();
    for (&(b, k), v) in free_coords(model).iter().zip(&an.equilibrium) {
        q[3 * b + k] = *v;
    }
    q
}

/// Displacements (3 per body) of the unit `shape` at phase `phi`.
pub(crate) fn displacement(model: &Model, shape: &[[f64; 2]], phi: f64) -> Vec<f64> {
    let mut d = vec![0.0; 3 * model.bodies.len()];
    let (s, c) = phi.sin_cos();
    for (&(b, k), u) in free_coords(model).iter().zip(shape) {
        d[3 * b + k] = u[0] * c - u[1] * s;
    }
    d
}

/// Corners of body `b` at poses `q` (3 per body), counter-clockwise.
fn outline(model: &Model, q: &[f64], b: usize) -> [Vector2<f64>; 4] {
    let body = &model.bodies[b];
    let (w, h) = (body.half_width, body.half_height);
    [(-w, -h), (w, -h), (w, h), (-w, h)]
        .map(|(x, y)| world_point(q[3 * b], q[3 * b + 1], q[3 * b + 2], Vector2::new(x, y)))
}

/// The drawn amplitude of a unit shape entry: the largest body-point displacement over the
/// cycle becomes [`SHOWN_FRACTION`] of the widest body (1 when the shape moves nothing).
pub fn amplitude(model: &Model, shape: &[[f64; 2]]) -> f64 {
    let mut big: f64 = 0.0;
    for p in 0..4 * PHASES {
        let d = displacement(
            model,
            shape,
            std::f64::consts::TAU * p as f64 / (4 * PHASES) as f64,
        );
        for (b, body) in model.bodies.iter().enumerate() {
            let r = body.half_width.hypot(body.half_height);
            big = big.max(d[3 * b].hypot(d[3 * b + 1]) + d[3 * b + 2].abs() * r);
        }
    }
    let width = model
        .bodies
        .iter()
        .map(|b| 2.0 * b.half_width)
        .fold(0.0, f64::max);
    if big > 0.0 {
        SHOWN_FRACTION * width / big
    } else {
        1.0
    }
}

/// The largest motion over the cycle of each body corner (m per unit shape, linearised
/// about the equilibrium poses `q0`): `[bottom-left, bottom-right, top-right, top-left]` per
/// body.
pub(crate) fn corner_amplitudes(model: &Model, q0: &[f64], shape: &[[f64; 2]]) -> Vec<[f64; 4]> {
    let mut out = vec![[0.0; 4]; model.bodies.len()];
    for p in 0..4 * PHASES {
        let d = displacement(
            model,
            shape,
            std::f64::consts::TAU * p as f64 / (4 * PHASES) as f64,
        );
        for (b, body) in model.bodies.iter().enumerate() {
            let (w, h) = (body.half_width, body.half_height);
            let (s, c) = q0[3 * b + 2].sin_cos();
            for (k, (x, y)) in [(-w, -h), (w, -h), (w, h), (-w, h)].into_iter().enumerate() {
                let (rx, ry) = (c * x - s * y, s * x + c * y);
                let dx = d[3 * b] - d[3 * b + 2] * ry;
                let dy = d[3 * b + 1] + d[3 * b + 2] * rx;
                out[b][k] = f64::max(out[b][k], dx.hypot(dy));
            }
        }
    }
    out
}

/// World bounds (xmin, xmax, ymin, ymax) of the drawing: bodies, ground anchors, disc faces.
fn bounds(model: &Model, q: &[f64]) -> [f64; 4] {
    let mut pts: Vec<Vector2<f64>> = (0..model.bodies.len())
        .flat_map(|b| outline(model, q, b))
        .collect();
    for s in &model.springs {
        if let Anchor::Ground(a) = s.anchor {
            pts.push(a);
        }
    }
    for c in &model.contacts {
        let p = world_point(q[3 * c.body], q[3 * c.body + 1], q[3 * c.body + 2], c.point);
        pts.push(Vector2::new(p.x, c.face.level));
    }
    let mut b = [f64::MAX, f64::MIN, f64::MAX, f64::MIN];
    for p in pts {
        b = [b[0].min(p.x), b[1].max(p.x), b[2].min(p.y), b[3].max(p.y)];
    }
    // Room for the exaggerated motion: the largest displacement is 15 % of the widest body.
    let pad = 0.25
        * model
            .bodies
            .iter()
            .map(|b| 2.0 * b.half_width)
            .fold(0.0, f64::max);
    [b[0] - pad, b[1] + pad, b[2] - pad, b[3] + pad]
}

/// World to pixel mapping of one panel.
struct View {
    ox: f64,
    oy: f64,
    scale: f64,
    xmin: f64,
    ymax: f64,
}

impl View {
    fn px(&self, p: Vector2<f64>) -> String {
        format!(
            "{:.2},{:.2}",
            self.ox + (p.x - self.xmin) * self.scale,
            self.oy + (self.ymax - p.y) * self.scale
        )
    }
}

/// One panel: disc faces, the equilibrium outlines (grey, dashed), the displaced outlines,
/// springs and contact springs at poses `q`.
fn panel(o: &mut String, model: &Model, q0: &[f64], q: &[f64], v: &View, w: f64, h: f64) {
    let _ = writeln!(
        o,
        "<rect x=\"{:.2}\" y=\"{:.2}\" width=\"{w:.2}\" height=\"{h:.2}\" fill=\"none\" stroke=\"#ddd\"/>",
        v.ox, v.oy
    );
    let mut levels: Vec<f64> = model.contacts.iter().map(|c| c.face.level).collect();
    levels.sort_by(f64::total_cmp);
    levels.dedup();
    for l in levels {
        let y = v.oy + (v.ymax - l) * v.scale;
        let _ = writeln!(
            o,
            "<line x1=\"{:.2}\" y1=\"{y:.2}\" x2=\"{:.2}\" y2=\"{y:.2}\" stroke=\"#999\" stroke-width=\"2\"/>",
            v.ox,
            v.ox + w
        );
    }
    let poly = |q: &[f64], b: usize| {
        outline(model, q, b)
            .iter()
            .map(|p| v.px(*p))
            .collect::<Vec<_>>()
            .join(" ")
    };
    for b in 0..model.bodies.len() {
        let _ = writeln!(
            o,
            "<polygon points=\"{}\" fill=\"none\" stroke=\"#bbb\" stroke-dasharray=\"3,2\"/>",
            poly(q0, b)
        );
    }
    let point = |b: usize, p: Vector2<f64>| world_point(q[3 * b], q[3 * b + 1], q[3 * b + 2], p);
    for s in &model.springs {
        let a = match &s.anchor {
            Anchor::Ground(a) => *a,
            Anchor::Body { body, point: p } => point(*body, *p),
        };
        let _ = writeln!(
            o,
            "<polyline points=\"{} {}\" fill=\"none\" stroke=\"#444\" stroke-width=\"0.8\"/>",
            v.px(point(s.body, s.point)),
            v.px(a)
        );
    }
    for c in &model.contacts {
        let p = point(c.body, c.point);
        let _ = writeln!(
            o,
            "<polyline points=\"{} {}\" fill=\"none\" stroke=\"#e69f00\" stroke-width=\"1.5\"/>",
            v.px(p),
            v.px(Vector2::new(p.x, c.face.level))
        );
    }
    for b in 0..model.bodies.len() {
        let _ = writeln!(
            o,
            "<polygon points=\"{}\" fill=\"{}\" fill-opacity=\"0.15\" stroke=\"{}\" stroke-width=\"1.5\"/>",
            poly(q, b),
            COLOURS[b % COLOURS.len()],
            COLOURS[b % COLOURS.len()]
        );
    }
}

/// A mode's caption (three lines): frequency, growth rate, damping ratio; the shape as
/// corner displacements in metres, normalised to 1 mm at the largest corner; the exaggeration.
fn caption(model: &Model, k: usize, m: &Mode, a: f64, corners: &[[f64; 4]]) -> [String; 3] {
    let big = corners.iter().flatten().copied().fold(0.0, f64::max);
    let per_mm = if big > 0.0 { 1e-3 / big } else { 1.0 };
    const NAMES: [&str; 4] = ["bottom-left", "bottom-right", "top-right", "top-left"];
    let list: Vec<String> = if model.bodies.len() <= 2 {
        model
            .bodies
            .iter()
            .zip(corners)
            .flat_map(|(b, c)| {
                c.iter().zip(NAMES).map(move |(v, n)| {
                    format!("{} {n} {}", b.name, crate::text::fixed(1e3 * v * per_mm, 3))
                })
            })
            .collect()
    } else {
        vec![format!(
            "{} bodies (largest corner 1 mm)",
            model.bodies.len()
        )]
    };
    let real = m.frequency_hz == 0.0;
    [
        format!(
            "Mode {}: {} Hz, growth rate {} 1/s, damping ratio {}",
            k + 1,
            num(m.frequency_hz, 6),
            num(m.growth_rate, 4),
            num(m.damping_ratio, 4)
        ),
        format!(
            "Corner motion amplitudes, mm per 1 mm at the largest corner: {}",
            list.join(", ")
        ),
        format!(
            "{}; the largest corner motion is drawn as {} mm, {} % of the widest body (a mode's size is arbitrary)",
            if real {
                "A real (0 Hz) mode: its static displacement, no cycle"
            } else {
                "Eight phases of one cycle"
            },
            num(1e3 * a * big, 3),
            num(SHOWN_FRACTION * 100.0, 3)
        ),
    ]
}

/// The SVG document of every mode with a shape in `an` (`None` when no mode has one): one
/// row per mode, [`PHASES`] panels per row at phases 0, 45, ..., 315 degrees.
pub fn svg(model: &Model, an: &Analysis) -> Option<String> {
    let modes: Vec<&Mode> = an.modes.iter().filter(|m| !m.shape.is_empty()).collect();
    if modes.is_empty() {
        return None;
    }
    let q0 = equilibrium_poses(model, an);
    let [xmin, xmax, ymin, ymax] = bounds(model, &q0);
    let scale = PANEL_W / (xmax - xmin);
    let ph = ((ymax - ymin) * scale).min(2.0 * PANEL_W);
    let width = MARGIN * 2.0 + PHASES as f64 * (PANEL_W + 4.0);
    let row = TITLE_H + ph + 16.0;
    let height = MARGIN * 2.0 + modes.len() as f64 * row;
    let mut o = String::new();
    let _ = writeln!(
        o,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width:.0}\" height=\"{height:.0}\" viewBox=\"0 0 {width:.0} {height:.0}\" font-family=\"sans-serif\" font-size=\"11\">"
    );
    let _ = writeln!(o, "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>");
    for (k, m) in modes.iter().enumerate() {
        let a = amplitude(model, &m.shape);
        let top = MARGIN + k as f64 * row;
        let corners = corner_amplitudes(model, &q0, &m.shape);
        for (i, line) in caption(model, k, m, a, &corners).iter().enumerate() {
            let _ = writeln!(
                o,
                "<text x=\"{MARGIN}\" y=\"{:.2}\">{line}</text>",
                top + 13.0 + 13.0 * i as f64
            );
        }
        // A real mode does not oscillate: one panel, its static displacement.
        let phases = if m.frequency_hz == 0.0 { 1 } else { PHASES };
        for p in 0..phases {
            let phi = std::f64::consts::TAU * p as f64 / PHASES as f64;
            let d = displacement(model, &m.shape, phi);
            let q: Vec<f64> = q0.iter().zip(&d).map(|(q, d)| q + a * d).collect();
            let v = View {
                ox: MARGIN + p as f64 * (PANEL_W + 4.0),
                oy: top + TITLE_H,
                scale,
                xmin,
                ymax,
            };
            panel(&mut o, model, &q0, &q, &v, PANEL_W, ph);
            let label = if phases == 1 {
                "static displacement".to_string()
            } else {
                format!("phase {} deg", 360 * p / PHASES)
            };
            let _ = writeln!(
                o,
                "<text x=\"{:.2}\" y=\"{:.2}\" fill=\"#555\">{label}</text>",
                v.ox + 2.0,
                top + TITLE_H - 4.0
            );
        }
    }
    let _ = writeln!(o, "</svg>");
    Some(o)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::BODY_DOF;

    /// A pure vertical translation of a pad: the amplitude makes its motion 15 % of 2w.
    #[test]
    fn amplitude_scales_the_largest_point_motion() {
        let p = crate::model::PaperParams {
            width: 0.1,
            height: 0.06,
            mass: 1.0,
            inertia: None,
            a1_deg: 135.0,
            a2_deg: 135.0,
            support_k: [1e7; 2],
            support_free_length: [0.05; 2],
            support_c: [0.0; 2],
            contact_k: [1e7; 2],
            contact_free_length: [0.005; 2],
            contact_c: [0.0; 2],
            pretension: 1000.0,
            switch: crate::laws::Switch::Hard,
            friction: crate::laws::Friction::Coulomb { mu: 0.0 },
            slip: crate::model::Slip::Centre,
            disc_speed: 1.0,
            initial: crate::model::Initial {
                start: crate::model::Start::Reference,
                perturbation: [0.0; BODY_DOF],
            },
        };
        let m = Model::pad3("pad", &p);
        let a = amplitude(&m, &[[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]]);
        assert!((a - 0.15 * 0.1).abs() < 1e-15, "{a}");
        let d = displacement(
            &m,
            &[[0.0, 0.0], [0.0, 1.0], [0.0, 0.0]],
            0.5 * std::f64::consts::PI,
        );
        assert_eq!(d[1], -1.0, "Re(i e^{{i pi/2}}) = -1");
    }
}
