//! The library's public API (issue 23 item 7): a custom contact law given through the model
//! builder is validated, and used by the statics like the paper's law.

use squeal::laws::{ContactKinematics, ContactLaw};
use squeal::model::builder::{BodySpec, ContactSpec, Corner, DiscFace, ModelBuilder, SpringSpec};
use squeal::model::Law;

/// A contact spring that stiffens: k (L - l) (1 + (L - l) / a), no friction.
#[derive(Debug)]
struct Stiffening {
    k: f64,
    free_length: f64,
    a: f64,
}

impl ContactLaw for Stiffening {
    fn forces(&self, c: &ContactKinematics) -> (f64, f64) {
        let d = (self.free_length - c.l).max(0.0);
        (self.k * d * (1.0 + d / self.a), 0.0)
    }
}

/// A law that gives no finite force.
#[derive(Debug)]
struct Broken;

impl ContactLaw for Broken {
    fn forces(&self, _: &ContactKinematics) -> (f64, f64) {
        (f64::NAN, 0.0)
    }
}

/// A law that pulls the pad onto the disc at rest.
#[derive(Debug)]
struct Glue;

impl ContactLaw for Glue {
    fn forces(&self, _: &ContactKinematics) -> (f64, f64) {
        (-10.0, 0.0)
    }
}

fn pad() -> ModelBuilder {
    ModelBuilder::new("one pad")
        .pretension(1000.0)
        .disc_speed(5.0)
        .body(BodySpec::new("pad", 0.8, 0.1, 0.0614))
        .spring(SpringSpec::new("k1", "pad", Corner::TopLeft, 2e7, 0.05).to_ground(135.0))
        .spring(SpringSpec::new("k2", "pad", Corner::TopRight, 2e7, 0.05).to_ground(45.0))
        .contact(ContactSpec::new(
            "leading",
            "pad",
            Corner::BottomLeft,
            DiscFace::Top,
            1e7,
            5e-3,
        ))
        .contact(ContactSpec::new(
            "trailing",
            "pad",
            Corner::BottomRight,
            DiscFace::Top,
            1e7,
            5e-3,
        ))
}

#[test]
fn the_builder_takes_a_custom_contact_law_and_checks_it() {
    let law = Stiffening {
        k: 1e7,
        free_length: 5e-3,
        a: 1e-3,
    };
    let m = pad().contact_law("trailing", law).build().unwrap();
    assert!(matches!(m.contacts[1].law, Law::Custom(_)));
    assert!(matches!(m.contacts[0].law, Law::Paper));
    // The law is the model's: at the rest compression (P0 / k = 1e-4 m) it gives
    // k d (1 + d / a) = 1000 * 1.1 N, the value the statics then balance.
    let f = m.contacts[1]
        .law_with(m.friction)
        .forces(&ContactKinematics {
            l: 5e-3 - 1e-4,
            dl_dt: 0.0,
            v_slip: 5.0,
        });
    assert!((f.0 - 1100.0).abs() < 1e-9, "{f:?}");

    let e = pad().contact_law("middle", Broken).build().unwrap_err();
    assert_eq!(e.field, "contact_law");
    assert!(e.message.contains("no contact named `middle`"), "{e}");
    let e = pad().contact_law("leading", Broken).build().unwrap_err();
    assert_eq!(e.field, "law");
    assert!(e.to_string().contains("leading") && e.message.contains("finite"), "{e}");
    let e = pad().contact_law("leading", Glue).build().unwrap_err();
    assert!(e.message.contains("press the pad"), "{e}");
}
