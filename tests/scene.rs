//! The file format and the model builder: the twin caliper in a file and in code, the
//! builder's errors naming element and field, the lifted body cap, readable `describe`, and
//! regression tests for the parser defects of issue 10 (items 7, 10, 12, 13).

#[path = "../examples/build_in_code.rs"]
mod build_in_code;

use squeal::laws::Switch;
use squeal::model::builder::{BodySpec, ContactSpec, Corner, DiscFace, ModelBuilder, SpringSpec};
use squeal::model::{validate, world_point, Anchor, Element, Model};
use squeal::{Scene, SceneError};
use std::path::{Path, PathBuf};

fn scene_path(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

fn scene_text(rel: &str) -> String {
    std::fs::read_to_string(scene_path(rel)).unwrap()
}

fn parse_err(text: &str) -> SceneError {
    Scene::parse(text, Path::new("scene.toml")).unwrap_err()
}

/// 1-based line of the first line of `text` containing `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

/// Largest difference between two models' numbers; panics if their structure differs.
fn model_distance(a: &Model, b: &Model) -> f64 {
    let mut d: f64 = 0.0;
    let mut num = |x: f64, y: f64| d = d.max((x - y).abs());
    assert_eq!(a.bodies.len(), b.bodies.len());
    assert_eq!(a.springs.len(), b.springs.len());
    assert_eq!(a.contacts.len(), b.contacts.len());
    for (p, q) in a.bodies.iter().zip(&b.bodies) {
        assert_eq!((&p.name, p.locked_rotation), (&q.name, q.locked_rotation));
        for (x, y) in [
            (p.mass, q.mass),
            (p.inertia, q.inertia),
            (p.half_width, q.half_width),
            (p.half_height, q.half_height),
        ] {
            num(x, y);
        }
        for k in 0..3 {
            num(p.reference[k], q.reference[k]);
        }
    }
    for (p, q) in a.springs.iter().zip(&b.springs) {
        assert_eq!((&p.name, p.body), (&q.name, q.body));
        num(p.k, q.k);
        num(p.free_length, q.free_length);
        num((p.point - q.point).norm(), 0.0);
        match (&p.anchor, &q.anchor) {
            (Anchor::Ground(u), Anchor::Ground(v)) => num((u - v).norm(), 0.0),
            (Anchor::Body { body: i, point: u }, Anchor::Body { body: j, point: v }) => {
                assert_eq!(i, j, "spring {}", p.name);
                num((u - v).norm(), 0.0);
            }
            _ => panic!("spring {}: anchors of different kinds", p.name),
        }
    }
    for (p, q) in a.contacts.iter().zip(&b.contacts) {
        assert_eq!((&p.name, p.body), (&q.name, q.body));
        assert_eq!(p.spring.switch, q.spring.switch);
        num(p.spring.k, q.spring.k);
        num(p.spring.free_length, q.spring.free_length);
        num((p.point - q.point).norm(), 0.0);
        num(p.face.level, q.face.level);
        num(p.face.normal, q.face.normal);
    }
    assert_eq!(a.friction, b.friction);
    assert_eq!(a.slip, b.slip);
    assert_eq!(a.initial, b.initial);
    num(a.pretension, b.pretension);
    num(a.disc_speed, b.disc_speed);
    d
}

#[test]
fn twin_caliper_in_code_equals_the_scene_file() {
    let file = Scene::load(&scene_path("scenes/caliper/twin-caliper.toml")).unwrap();
    let code = build_in_code::twin_caliper().unwrap();
    let m = &file.model;
    assert!(
        m.bodies.len() >= 6 && m.contacts.len() >= 8,
        "{} bodies",
        m.bodies.len()
    );
    let d = model_distance(m, &code);
    assert!(
        d <= 1e-12,
        "the builder's model and the file's differ by {d}"
    );
    assert_eq!(code.name, file.name);
}

#[test]
fn every_twin_caliper_contact_carries_the_pretension_at_rest() {
    let m = build_in_code::twin_caliper().unwrap();
    let faces: Vec<f64> = m.contacts.iter().map(|c| c.face.normal).collect();
    assert_eq!(
        faces.iter().filter(|n| **n > 0.0).count(),
        4,
        "four on the top face"
    );
    for c in &m.contacts {
        let [x, y, th] = m.bodies[c.body].reference;
        let p = world_point(x, y, th, c.point);
        let n = c.spring.normal_force(c.face.length(p.y));
        assert!(
            (n / m.pretension - 1.0).abs() < 1e-6,
            "{}: N = {n} N at the reference configuration",
            c.name
        );
    }
}

/// A row of `n` pads on the top face, each held by two springs to ground.
fn row_of_pads(n: usize) -> ModelBuilder {
    let mut b = ModelBuilder::new("row").pretension(1000.0).disc_speed(5.0);
    for i in 0..n {
        let name = format!("pad{i}");
        let x = 0.2 * i as f64;
        b = b
            .body(BodySpec::new(&name, 0.8, 0.1, 0.06).x(x))
            .spring(
                SpringSpec::new(&format!("{name}.k1"), &name, Corner::TopLeft, 2e7, 0.05)
                    .to_ground(135.0),
            )
            .spring(
                SpringSpec::new(&format!("{name}.k2"), &name, Corner::TopRight, 2e7, 0.05)
                    .to_ground(45.0),
            )
            .contact(ContactSpec::new(
                &format!("{name}.leading"),
                &name,
                Corner::BottomLeft,
                DiscFace::Top,
                1e7,
                5e-3,
            ))
            .contact(ContactSpec::new(
                &format!("{name}.trailing"),
                &name,
                Corner::BottomRight,
                DiscFace::Top,
                1e7,
                5e-3,
            ));
    }
    b
}

#[test]
fn the_builder_takes_sixteen_bodies_and_thirty_two_contacts() {
    let m = row_of_pads(16).build().unwrap();
    assert_eq!((m.bodies.len(), m.contacts.len()), (16, 32));
    // Each pad's centre sits at h + L - P0/k above the disc.
    for b in &m.bodies {
        assert!(
            (b.reference[1] - (0.03 + 5e-3 - 1e-4)).abs() < 1e-15,
            "{}",
            b.name
        );
    }
    let e = row_of_pads(65).build().unwrap_err();
    assert_eq!(
        (e.element.clone(), e.field.as_str()),
        (Element::Model, "bodies"),
        "{e}"
    );
}

#[test]
fn builder_errors_name_the_element_and_the_field() {
    let e = row_of_pads(2)
        .spring(SpringSpec::new("k2", "pad1", Corner::Centre, -1.0, 0.05))
        .build()
        .unwrap_err();
    assert_eq!(
        e.element,
        Element::Spring {
            index: 4,
            name: "k2".into()
        }
    );
    assert_eq!(e.field, "k");
    assert!(
        e.to_string().contains("spring 4 (`k2`)") && e.to_string().contains("positive"),
        "{e}"
    );

    let e = row_of_pads(1)
        .contact(ContactSpec::new(
            "outer-leading",
            "nobody",
            Corner::TopLeft,
            DiscFace::Top,
            1e7,
            5e-3,
        ))
        .build()
        .unwrap_err();
    assert_eq!(
        (
            e.field.as_str(),
            e.to_string().contains("contact 2 (`outer-leading`)")
        ),
        ("body", true),
        "{e}"
    );

    let e = row_of_pads(1)
        .contact(ContactSpec::new(
            "pad0.leading",
            "pad0",
            Corner::TopLeft,
            DiscFace::Top,
            1e7,
            5e-3,
        ))
        .build()
        .unwrap_err();
    assert_eq!(e.field, "name", "{e}");

    let e = row_of_pads(1)
        .contact(ContactSpec::new(
            "under",
            "pad0",
            Corner::TopLeft,
            DiscFace::Bottom,
            1e7,
            5e-3,
        ))
        .build()
        .unwrap_err();
    assert_eq!(
        (e.element.clone(), e.field.as_str()),
        (Element::Model, "disc_thickness"),
        "{e}"
    );

    // The anchor given as the attachment point itself: a spring with no direction.
    let e = row_of_pads(1)
        .spring(
            SpringSpec::new("zero", "pad0", Corner::Centre, 1e6, 0.05)
                .to_ground_point([0.0, 0.0349]),
        )
        .build()
        .unwrap_err();
    assert_eq!(e.field, "free_length", "{e}");
    assert!(e.message.contains("zero length"), "{e}");

    let e = ModelBuilder::new("no P0")
        .body(BodySpec::new("m", 1.0, 0.1, 0.1).y(0.0))
        .build()
        .unwrap_err();
    assert_eq!(e.field, "pretension", "{e}");
}

#[test]
fn validation_catches_a_hand_made_model() {
    let mut m = row_of_pads(2).build().unwrap();
    validate(&m).unwrap();
    m.springs[0].body = 7;
    let e = validate(&m).unwrap_err();
    assert_eq!(
        (e.field.as_str(), e.message.contains("out of range")),
        ("body", true),
        "{e}"
    );
    let mut m = row_of_pads(1).build().unwrap();
    m.contacts[1].spring.k = 1e308;
    m.contacts[1].spring.free_length = 1e300;
    let e = validate(&m).unwrap_err();
    assert!(e.message.contains("not finite"), "{e}");
    let mut m = row_of_pads(1).build().unwrap();
    m.contacts[0].spring.switch = Switch::Smooth { sigma: f64::NAN };
    assert_eq!(validate(&m).unwrap_err().field, "sigma");
}

/// A general-form scene of `n` pads in a row (the general form's cap follows the model's).
fn general_row(n: usize) -> String {
    let mut s = String::from("model = \"general\"\nt_end = 0.01\npretension = 1000.0\n");
    for i in 0..n {
        let x = 0.2 * i as f64;
        s += &format!(
            "\n[[bodies]]\nname = \"pad{i}\"\nwidth = 0.1\nheight = 0.06\nmass = 0.8\nx = {x}\n"
        );
    }
    for i in 0..n {
        for (c, a) in [("top-left", 135.0), ("top-right", 45.0)] {
            s += &format!("\n[[springs]]\nbody = \"pad{i}\"\ncorner = \"{c}\"\nangle_deg = {a}\nk = 2.0e7\nfree_length = 0.05\n");
        }
    }
    for i in 0..n {
        for (e, c) in [("leading", "bottom-left"), ("trailing", "bottom-right")] {
            s += &format!("\n[[contacts]]\nname = \"pad{i}.{e}\"\nbody = \"pad{i}\"\ncorner = \"{c}\"\nface = \"top\"\nk = 1.0e7\nfree_length = 0.005\n");
        }
    }
    s + "\n[friction]\nmu = 0.3\n\n[disc]\nspeed = 5.0\n"
}

#[test]
fn the_general_form_takes_sixteen_bodies() {
    let s = Scene::parse(&general_row(16), Path::new("row.toml")).unwrap();
    assert_eq!((s.model.bodies.len(), s.model.contacts.len()), (16, 32));
    let e = parse_err(&general_row(65));
    assert_eq!(e.key.as_deref(), Some("bodies"), "{e}");
}

#[test]
fn a_model_rule_in_a_scene_names_the_key_and_line() {
    let text = scene_text("scenes/caliper/twin-caliper.toml");
    // The sixth spring (a.pin.trail) with a negative stiffness.
    let bad = text.replacen(
        "k = 5.0e6\nfree_length = 0.05\n\n[[springs]]\nname = \"a.bracket\"",
        "k = -5.0e6\nfree_length = 0.05\n\n[[springs]]\nname = \"a.bracket\"",
        1,
    );
    assert_ne!(bad, text);
    let e = parse_err(&bad);
    assert_eq!(e.key.as_deref(), Some("springs[5].k"), "{e}");
    assert_eq!(
        e.line.map(|l| l.0),
        Some(line_of(&bad, "k = -5.0e6")),
        "{e}"
    );
    assert!(e.message.contains("must be positive"), "{e}");
    // Two contacts of one name.
    let bad = text.replace("name = \"b.outer.trailing\"", "name = \"b.outer.leading\"");
    let e = parse_err(&bad);
    assert_eq!(e.key.as_deref(), Some("contacts[7].name"), "{e}");
    assert_eq!(
        e.line.map(|l| l.0),
        Some(
            bad.lines()
                .enumerate()
                .filter(|(_, l)| l.contains("name = \"b.outer.leading\""))
                .nth(1)
                .unwrap()
                .0
                + 1
        ),
        "{e}"
    );
}

/// Issue 10 item 7: `point = [-0.06, 0.0, 99.0]` used to pass as a 2-vector.
#[test]
fn issue_10_7_arrays_too_long_are_rejected() {
    let text = scene_text("scenes/caliper/two-pad.toml");
    for (from, to, key) in [
        (
            "point = [-0.06, 0.0]",
            "point = [-0.06, 0.0, 99.0]",
            "point",
        ),
        (
            "angle_deg = 0.0",
            "anchor_point = [0.11, -0.01, 7.0]",
            "anchor_point",
        ),
    ] {
        let bad = text.replacen(from, to, 1);
        let e = parse_err(&bad);
        assert!(e.key.as_deref().is_some_and(|k| k.ends_with(key)), "{e}");
        assert_eq!(e.line.map(|l| l.0), Some(line_of(&bad, to)), "{e}");
        assert!(
            e.message.contains("length 3") && e.message.contains("two numbers"),
            "{e}"
        );
    }
    let bad = scene_text("scenes/paper/case3.toml").replacen(
        "k = [1.0e7, 1.0e7]",
        "k = [1e7, 1e7, 1e7]",
        1,
    );
    let e = parse_err(&bad);
    assert_eq!(e.key.as_deref(), Some("contact.k"), "{e}");
    assert!(
        !e.message.contains("untagged")
            && e.message.contains("one number, or an array of two numbers"),
        "{e}"
    );
}

/// Issue 10 item 10: an override of an unknown table reported key `foo.foo`.
#[test]
fn issue_10_10_an_unknown_override_names_its_own_key() {
    let text = scene_text("scenes/paper/case3.toml");
    let e =
        Scene::parse_with(&text, Path::new("case3.toml"), &[("foo.bar".into(), 1.0)]).unwrap_err();
    assert_eq!(e.key.as_deref(), Some("foo"), "{e}");
    assert!(e.message.contains("foo.bar = 1"), "{e}");
}

/// Issue 10 item 12: messages that named no key, or echoed 5 MB.
#[test]
fn issue_10_12_messages_name_the_key_and_stay_short() {
    let text = scene_text("scenes/paper/case3.toml");
    let bad = format!("{text}\n[pad]\nwidth = 0.1\n");
    let e = parse_err(&bad);
    assert_eq!(e.key.as_deref(), Some("pad"), "{e}");
    assert!(e.message.contains("`pad`"), "{e}");
    let big = "x".repeat(5 << 20);
    let bad = text.replacen("law = \"coulomb\"", &format!("law = \"{big}\""), 1);
    let e = parse_err(&bad);
    assert!(
        e.to_string().len() < 1000,
        "{} bytes of message",
        e.to_string().len()
    );
    assert!(
        e.message.contains("bytes)"),
        "{}",
        &e.message[..200.min(e.message.len())]
    );
    assert_eq!(e.key.as_deref(), Some("friction.law"), "{e}");
}

fn temp_file(name: &str, bytes: &[u8]) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("squeal-scene-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

#[test]
fn issue_10_12_invalid_utf8_gives_the_byte_offset() {
    let mut bytes = scene_text("scenes/paper/case3.toml").into_bytes();
    let at = bytes.windows(4).position(|w| w == b"mass").unwrap();
    bytes[at] = 0xff;
    let e = Scene::load(&temp_file("utf8.toml", &bytes)).unwrap_err();
    assert!(e.message.contains(&format!("byte offset {at}")), "{e}");
    let line = bytes[..at].iter().filter(|b| **b == b'\n').count() + 1;
    assert_eq!(e.line.map(|l| l.0), Some(line), "{e}");
}

/// Issue 10 item 13: `squeal check /dev/zero` never returned.
#[test]
fn issue_10_13_only_regular_files_of_bounded_size_are_read() {
    if Path::new("/dev/zero").exists() {
        let e = Scene::load(Path::new("/dev/zero")).unwrap_err();
        assert!(e.message.contains("not a regular file"), "{e}");
    }
    let e = Scene::load(Path::new(env!("CARGO_MANIFEST_DIR"))).unwrap_err();
    assert!(e.message.contains("not a regular file"), "{e}");
    let big = format!("# {}\n", "x".repeat(1 << 20));
    let e = Scene::load(&temp_file("big.toml", big.as_bytes())).unwrap_err();
    assert!(e.message.contains("too large"), "{e}");
}

#[test]
fn describe_uses_display_names_and_readable_numbers() {
    for rel in [
        "scenes/paper/case3.toml",
        "scenes/paper/prior-case1.toml",
        "scenes/caliper/twin-caliper.toml",
    ] {
        let d = Scene::load(&scene_path(rel)).unwrap().describe();
        for debug in [
            "{",
            "Some(",
            "Smooth",
            "Coulomb {",
            "FrictionlessEquilibrium",
            "Centre",
            "Pad3",
            "Dopri5",
            "e0 ",
            "-0 ",
        ] {
            assert!(!d.contains(debug), "{rel}: `{debug}` in\n{d}");
        }
        assert!(d.contains("smooth (sigma = 1e6 1/m) switch"), "{d}");
    }
    let d = Scene::load(&scene_path("scenes/paper/case3.toml"))
        .unwrap()
        .describe();
    assert!(
        d.contains("Coulomb, mu = 0.39 friction") && d.contains("3-DOF pad"),
        "{d}"
    );
    assert!(d.contains("start at the frictionless equilibrium"), "{d}");
    assert_eq!(squeal::scene::readable(-8.694967), "-8.69497");
    assert_eq!(squeal::scene::readable(1e7), "1e7");
    assert_eq!(squeal::scene::readable(-1e-9), "-1e-9");
}

/// One caliper of the twin, alone (three bodies): at its frictionless equilibrium every one of
/// its four contacts still carries load. In the twin, mirror symmetry about x = 0 keeps the
/// calipers' x fixed and the horizontal tie bar unstretched, so each caliper sits at this same
/// equilibrium (the run on six bodies waits for the ODE backend's cap to be lifted).
#[test]
fn one_twin_caliper_clamps_all_its_contacts_at_equilibrium() {
    let b = ModelBuilder::new("caliper a")
        .pretension(1000.0)
        .disc_speed(5.0)
        .disc_thickness(0.02);
    let m = build_in_code::caliper(b, "a", -0.15).build().unwrap();
    let eq =
        squeal::mechanics::statics::equilibrium(&m, squeal::laws::Friction::Coulomb { mu: 0.0 })
            .unwrap();
    assert!(eq.residual < 1e-9, "residual {}", eq.residual);
    let mut faces = [0.0; 2]; // total N/P0 on the top and bottom faces
    for c in &m.contacts {
        let i = 6 * c.body;
        let p = world_point(eq.state[i], eq.state[i + 1], eq.state[i + 2], c.point);
        let n = c.spring.normal_force(c.face.length(p.y)) / m.pretension;
        assert!(n > 0.2 && n < 2.0, "{}: N/P0 = {n} at equilibrium", c.name);
        faces[usize::from(c.face.normal < 0.0)] += n;
    }
    // The caliper floats: the clamp on one face balances the other through it, but for the
    // soft bracket's share (1e5 N/m against 2e7 N/m pad springs).
    assert!(
        (faces[0] - faces[1]).abs() < 1e-3 * faces[0],
        "top {} vs bottom {}",
        faces[0],
        faces[1]
    );
}
