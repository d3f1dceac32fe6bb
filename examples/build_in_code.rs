//! A twin floating caliper built in code with `ModelBuilder`: the same brake as
//! `scenes/caliper/twin-caliper.toml` (two calipers on one disc, each with an inner pad on the
//! top face and an outer pad on the bottom face, joined by a tie bar), no TOML involved.
//!
//! Run: `cargo run --release --example build_in_code`. It prints the model's bodies, springs
//! and contacts, runs it on both backends (0.01 s, default settings) and prints as its last line
//! the largest difference of the normalised contact forces between them.

use squeal::analysis::compare::{compare_model, DEFAULT_TOLERANCE};
use squeal::laws::Friction;
use squeal::model::builder::{BodySpec, ContactSpec, Corner, DiscFace, ModelBuilder, SpringSpec};
use squeal::model::{Anchor, Model, ModelError, Start};
use squeal::settings::Settings;

/// Pad size (m), mass (kg) and inertia (kg m^2): the paper scenes' reference pad.
const PAD: (f64, f64, f64, f64) = (0.100, 0.0614, 0.80, 7.5276e-4);

/// One floating caliper named `tag` at `x`: two pads, the caliper body, seven springs and
/// four contacts, added to `b`.
pub fn caliper(b: ModelBuilder, tag: &str, x: f64) -> ModelBuilder {
    let (w, h, m, i) = PAD;
    let n = |s: &str| format!("{tag}.{s}");
    let (inner, outer, body) = (n("inner"), n("outer"), n("caliper"));
    let pad = |name: &str| BodySpec::new(name, m, w, h).inertia(i).x(x);
    let mut b = b
        .body(pad(&inner))
        .body(pad(&outer))
        .body(BodySpec::new(&body, 2.0, 0.12, 0.20).x(x).y(-0.01));
    // Piston side (a symmetric V above the inner pad) and fingers (its mirror image below).
    for (s, on, corner, deg) in [
        ("inner.k1", &inner, Corner::TopLeft, 135.0),
        ("inner.k2", &inner, Corner::TopRight, 45.0),
        ("outer.k1", &outer, Corner::BottomLeft, 225.0),
        ("outer.k2", &outer, Corner::BottomRight, 315.0),
    ] {
        b = b.spring(SpringSpec::new(&n(s), on, corner, 2.0e7, 0.05).to_body(&body, deg));
    }
    b = b
        .spring(SpringSpec::new(&n("pin.lead"), &body, [-0.06, 0.0], 5.0e6, 0.05).to_ground(180.0))
        .spring(SpringSpec::new(&n("pin.trail"), &body, [0.06, 0.0], 5.0e6, 0.05).to_ground(0.0))
        .spring(SpringSpec::new(&n("bracket"), &body, Corner::Centre, 1.0e5, 0.2).to_ground(90.0));
    for (pad, face, corners) in [
        (
            &inner,
            DiscFace::Top,
            [Corner::BottomLeft, Corner::BottomRight],
        ),
        (
            &outer,
            DiscFace::Bottom,
            [Corner::TopLeft, Corner::TopRight],
        ),
    ] {
        for (edge, corner) in ["leading", "trailing"].into_iter().zip(corners) {
            let name = format!("{pad}.{edge}");
            b = b.contact(ContactSpec::new(&name, pad, corner, face, 1.0e7, 0.005));
        }
    }
    b
}

/// The twin caliper: calipers `a` (x = -0.15 m) and `b` (x = +0.15 m) and the tie bar.
pub fn twin_caliper() -> Result<Model, ModelError> {
    let b = ModelBuilder::new("Twin floating caliper")
        .pretension(1000.0)
        .disc_speed(5.0)
        .disc_thickness(0.02)
        .friction(Friction::Coulomb { mu: 0.39 })
        .start(Start::FrictionlessEquilibrium);
    let b = caliper(caliper(b, "a", -0.15), "b", 0.15);
    b.spring(
        SpringSpec::new("tie", "a.caliper", [0.06, 0.0], 1.0e6, 0.18).to_body("b.caliper", 0.0),
    )
    .build()
}

#[allow(dead_code)] // the tests include this file for `twin_caliper` only
fn main() {
    let model = match twin_caliper() {
        Ok(m) => m,
        Err(e) => {
            eprintln!("build_in_code: {e}");
            std::process::exit(2);
        }
    };
    println!(
        "{}: {} bodies, {} springs, {} contacts",
        model.name,
        model.bodies.len(),
        model.springs.len(),
        model.contacts.len()
    );
    for b in &model.bodies {
        let [x, y, _] = b.reference;
        println!(
            "  body {}: m = {} kg, centre ({x:.6}, {y:.6}) m",
            b.name, b.mass
        );
    }
    for s in &model.springs {
        let to = match &s.anchor {
            Anchor::Ground(_) => "ground".to_string(),
            Anchor::Body { body, .. } => model.bodies[*body].name.clone(),
        };
        println!(
            "  spring {}: {} to {to}, k = {:e} N/m",
            s.name, model.bodies[s.body].name, s.k
        );
    }
    for c in &model.contacts {
        let face = if c.face.normal > 0.0 { "top" } else { "bottom" };
        println!(
            "  contact {}: {} on the {face} face, k = {:e} N/m",
            c.name, model.bodies[c.body].name, c.spring.k
        );
    }
    let settings = Settings {
        t_end: 0.01,
        ..Settings::default()
    };
    match compare_model(&model, &settings, DEFAULT_TOLERANCE) {
        Ok((cmp, _, _)) => {
            println!(
                "ode: {} steps in {:.3} s; engine: {} steps in {:.3} s",
                cmp.ode.steps, cmp.ode.wall_s, cmp.engine.steps, cmp.engine.wall_s
            );
            println!("max |ode - engine| = {:.3e}", cmp.max_abs);
        }
        Err(e) => {
            eprintln!("build_in_code: {e}");
            std::process::exit(3);
        }
    }
}
