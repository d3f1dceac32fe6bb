//! Eigenvalue-transient correlation (issue 9): the Prony fit against a closed-form damped
//! oscillator, and `correlate` on case 4 (unstable) and on a contact-damped case 4 (stable).

mod common;

use common::{oscillator, record, scene_path, settings, settings_of};
use nalgebra::Vector2;
use squeal::analysis::correlate::{correlate, correlate_auto, fit, DOMINANCE};
use squeal::{Backend, Scene};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_squeal");

#[test]
fn fit_recovers_the_damped_oscillators_closed_form() {
    let (k, m, c) = (1.0e6, 1.0, 40.0);
    let mut model = oscillator(k, m, Vector2::new(1.0, 0.0), 1.0e-4, true, 1.0);
    model.springs[0].c = c;
    let mut st = settings(0.05, 1.0e-5);
    st.solver.rtol = 1e-10;
    st.solver.atol = squeal::settings::Atol::Scalar(1e-16);
    let (r, _) = record(&model, &st, Backend::Ode);
    let x: Vec<f64> = r.y.iter().map(|y| y[0]).collect();
    let f = fit(&r.t, &x, 0.0, 0.05, 1, 8).unwrap();
    let s = c / (2.0 * m);
    let fd = (k / m - s * s).sqrt() / (2.0 * std::f64::consts::PI);
    eprintln!(
        "oscillator: {} 1/s (exact {}), {} Hz (exact {fd})",
        f.growth_rate, -s, f.frequency_hz
    );
    assert!(
        (f.growth_rate + s).abs() < 1e-5 * s,
        "decay {}",
        f.growth_rate
    );
    assert!(
        (f.frequency_hz - fd).abs() < 1e-8 * fd,
        "frequency {}",
        f.frequency_hz
    );
}

fn run(rel: &str, t_end: f64) -> squeal::analysis::correlate::Correlation {
    let scene = Scene::load(&scene_path(rel)).unwrap();
    let mut st = settings_of(&scene);
    st.t_end = t_end;
    let c = correlate(&scene.name, &scene.model, st).unwrap();
    eprintln!("{rel}: {}", c.to_json());
    c
}

#[test]
fn case4_transient_grows_at_the_eigenvalue_rate() {
    let c = run("paper/case4.toml", 0.2);
    assert!(c.unstable);
    assert!(
        (c.cea.growth_rate - 8.695).abs() < 1e-3,
        "{}",
        c.cea.growth_rate
    );
    // The pair leads by DOMINANCE only at 0.132 s, after the run's half: the second half.
    assert_eq!(c.transient.window_s, [0.1, 0.2]);
    assert!(c.window.reason.contains("run ends before"), "{}", c.window.reason);
    // The pencil of order 2n + 9 separates the coupled pair (the same frequency, +-8.7 1/s)
    // even where the growing mode does not dominate yet.
    assert!(
        c.rel_diff.growth_rate.abs() < 0.01,
        "{}",
        c.rel_diff.growth_rate
    );
    assert!(
        c.rel_diff.frequency_hz.abs() < 1e-3,
        "{}",
        c.rel_diff.frequency_hz
    );
}

/// `squeal correlate scenes/paper/case4.toml` with no options (issue 23 item 5): the run's
/// length is chosen from the eigenvalues and the fitted mode is the eigenvalue's own.
#[test]
fn case4_without_options_picks_its_window_and_matches_the_growing_mode() {
    let scene = Scene::load(&scene_path("paper/case4.toml")).unwrap();
    let c = correlate_auto(&scene.name, &scene.model, settings_of(&scene)).unwrap();
    eprintln!("{}", c.to_json());
    // ln(10) / (8.695 - (-8.695)) = 0.1324 s, then as long again.
    let t_dom = DOMINANCE.ln() / (2.0 * c.cea.growth_rate);
    assert!((c.window.dominance_s - t_dom).abs() < 1e-9 * t_dom);
    assert!((c.transient.window_s[0] - t_dom).abs() < 1e-9 * t_dom);
    assert!((c.transient.window_s[1] - 2.0 * t_dom).abs() < 1e-9 * t_dom);
    assert!(c.window.contact_lost_s.is_none());
    assert!((c.window.lead_at_start.unwrap() - DOMINANCE).abs() < 1e-9);
    assert!(c.rel_diff.growth_rate.abs() < 0.05, "{}", c.rel_diff.growth_rate);
    // Measured: 8.6927 1/s against 8.69497 (-0.026 %).
    assert!(c.rel_diff.growth_rate.abs() < 0.005, "{}", c.rel_diff.growth_rate);
    assert!(c.rel_diff.frequency_hz.abs() < 1e-4, "{}", c.rel_diff.frequency_hz);
    // The decaying partner is fitted too and paired with the other mode of the pair.
    let partner = c
        .fitted
        .iter()
        .find(|m| m.mode.is_some() && m.growth_rate < 0.0 && (m.frequency_hz - 973.25).abs() < 1.0)
        .expect("the decaying partner is fitted");
    assert!((partner.growth_rate + 8.695).abs() < 0.1 * 8.695, "{partner:?}");
    assert_ne!(partner.mode, c.fitted.iter().find(|m| m.growth_rate > 0.0 && m.mode.is_some()).unwrap().mode);
}

#[test]
fn contact_damped_case4_decays_at_the_slowest_modes_rate() {
    let c = run("damping/case4-contact-damped.toml", 0.2);
    assert!(!c.unstable);
    assert!(
        (c.cea.growth_rate + 1.378).abs() < 1e-3,
        "{}",
        c.cea.growth_rate
    );
    assert!(
        c.rel_diff.growth_rate.abs() < 1e-4,
        "{}",
        c.rel_diff.growth_rate
    );
    assert!(
        c.rel_diff.frequency_hz.abs() < 1e-6,
        "{}",
        c.rel_diff.frequency_hz
    );
}

#[test]
fn cli_writes_correlate_json_and_rejects_a_bad_t_end() {
    let out = std::env::temp_dir().join(format!("squeal-correlate-{}", std::process::id()));
    let scene = scene_path("damping/case4-contact-damped.toml");
    let ok = Command::new(BIN)
        .args([
            "correlate",
            scene.to_str().unwrap(),
            "--t-end",
            "0.05",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("correlate.json")).unwrap()).unwrap();
    for key in ["cea", "transient", "rel_diff"] {
        assert!(json[key]["growth_rate"].is_f64(), "{key}");
        assert!(json[key]["frequency_hz"].is_f64(), "{key}");
    }
    assert_eq!(json["transient"]["window_s"][1].as_f64(), Some(0.05));
    assert!(json["window"]["reason"].is_string());
    assert!(json["fitted"].as_array().is_some_and(|f| !f.is_empty()));
    // No null in an output file: an unpaired pole has no `mode` key.
    assert!(!String::from_utf8_lossy(&std::fs::read(out.join("correlate.json")).unwrap())
        .contains("null"));
    let bad = Command::new(BIN)
        .args(["correlate", scene.to_str().unwrap(), "--t-end=0", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--t-end"));
    std::fs::remove_dir_all(&out).ok();
}
