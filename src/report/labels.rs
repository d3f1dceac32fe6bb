//! Names for people: panel captions in the paper's notation, axis labels of swept keys and
//! metrics, and display names of library enums that have no `Display` of their own.

use crate::analysis::stability::Mechanism;
use crate::report::plot::Panel;
use crate::scene::{ModelKind, Scene};

/// Panel caption and y-axis label of contact `j` in the paper's notation ((a) leading edge
/// (C3), N3 / P0; the prior model's single contact force Fc).
pub fn contact_panel(scene: &Scene, j: usize) -> Panel {
    let name = &scene.model.contacts[j].name;
    let letter = panel_letter(j);
    let (cap, sym) = match (scene.kind, name.as_str()) {
        (ModelKind::Prior2, _) => (
            "contact force of the prior 2-DOF model".to_string(),
            "Fc".to_string(),
        ),
        (_, "leading") => ("leading edge (C3)".to_string(), "N3".to_string()),
        (_, "trailing") => ("trailing edge (C4)".to_string(), "N4".to_string()),
        _ => (format!("contact {name}"), format!("N({name})")),
    };
    Panel::new(format!("({letter}) {cap}"), format!("{sym} / P0 (-)"))
}

/// Every contact's panel, in model order.
pub fn contact_panels(scene: &Scene) -> Vec<Panel> {
    (0..scene.model.contacts.len())
        .map(|j| contact_panel(scene, j))
        .collect()
}

/// `a`, `b`, ... for panels 0, 1, ...; past `z` the panel number (a model may have more
/// than 26 contacts).
fn panel_letter(j: usize) -> String {
    match u8::try_from(j) {
        Ok(k) if k < 26 => char::from(b'a' + k).to_string(),
        _ => (j + 1).to_string(),
    }
}

/// Axis label of a swept key or a sweep metric, with its unit.
pub fn label_of(key: &str) -> String {
    match key {
        "support.a1_deg" => "a1 (deg)".into(),
        "support.a2_deg" => "a2 (deg)".into(),
        "friction.mu" => "mu (-)".into(),
        "max_growth_rate" => "largest linear growth rate (1/s)".into(),
        k => {
            if let Some(c) = k.strip_suffix(".loss") {
                format!("{c} contact-loss fraction (-)")
            } else if let Some(c) = k.strip_suffix(".pp") {
                format!("{c} N/P0 peak to peak (-)")
            } else if let Some(c) = k.strip_suffix(".mean") {
                format!("{c} N/P0 mean (-)")
            } else if let Some(c) = k.strip_suffix(".dominant_hz") {
                format!("{c} dominant frequency (Hz)")
            } else {
                match unit_of(k) {
                    Some(u) => format!("{k} ({u})"),
                    None => k.to_string(),
                }
            }
        }
    }
}

/// Axis label of a swept scene key: its name for people with the unit, and the key itself
/// so a reader can set it again (`mu (-), key friction.mu`); a key with no better name
/// than itself is shown with its unit only.
pub fn axis_label(key: &str) -> String {
    let l = label_of(key);
    if l.starts_with(key) {
        l
    } else {
        format!("{l}, key {key}")
    }
}

/// The unit of a numeric scene key (its last segment, an index `[i]` dropped), when known.
pub fn unit_of(key: &str) -> Option<&'static str> {
    let k = key.split('[').next().unwrap_or(key);
    let last = k.rsplit('.').next().unwrap_or(k);
    Some(match last {
        "c" => "N s/m",
        "k" => "N/m",
        "free_length" | "width" | "height" | "x" | "y" | "disc_thickness" | "thickness" => "m",
        "pretension" => "N",
        "speed" | "disc_speed" | "v_stribeck" | "vs" => "m/s",
        "mass" => "kg",
        "inertia" => "kg m^2",
        "sigma" => "1/m",
        "t_end" | "output_dt" | "dt" | "beta" => "s",
        "alpha" => "1/s",
        "mu" | "mu_static" | "mu_kinetic" | "mu_s" | "mu_k" => "-",
        s if s.ends_with("_deg") => "deg",
        _ => return None,
    })
}

/// The last segment of a dotted key (`support.a1_deg` -> `a1_deg`).
pub fn short_key(key: &str) -> &str {
    key.rsplit('.').next().unwrap_or_default()
}

/// A metric name as a file-name fragment: letters, digits, `_` and `.` kept, the rest `_`.
pub fn file_safe(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Display name of an instability mechanism (written here: `Mechanism` has no `Display`).
pub fn mechanism(m: Mechanism) -> &'static str {
    match m {
        Mechanism::ModeCoupling => "mode coupling",
        Mechanism::Divergence => "divergence",
        Mechanism::NegativeDamping => "negative damping",
        Mechanism::DampingInduced => "damping-induced",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_carry_units_and_file_names_are_safe() {
        assert_eq!(label_of("friction.mu"), "mu (-)");
        assert_eq!(label_of("trailing.pp"), "trailing N/P0 peak to peak (-)");
        // Keys carry their unit (issue 23: heat-map axes named `contact.c` had none).
        assert_eq!(label_of("contact.k[0]"), "contact.k[0] (N/m)");
        assert_eq!(label_of("contact.c"), "contact.c (N s/m)");
        assert_eq!(label_of("some.unknown_key"), "some.unknown_key");
        // Bifurcation and Hopf-curve axes (issue 23: the key name alone, no unit).
        assert_eq!(axis_label("friction.mu"), "mu (-), key friction.mu");
        assert_eq!(axis_label("contact.c"), "contact.c (N s/m)");
        assert_eq!(file_safe("contact.k[0]"), "contact.k_0_");
        assert_eq!(short_key("support.a1_deg"), "a1_deg");
        assert_eq!(panel_letter(1), "b");
        assert_eq!(panel_letter(26), "27");
        assert_eq!(mechanism(Mechanism::ModeCoupling), "mode coupling");
    }
}
