//! Eigenvalue-transient correlation (issue 9): the Prony fit against a closed-form damped
//! oscillator, and `correlate` on case 4 (unstable) and on a contact-damped case 4 (stable).

mod common;

use common::{oscillator, record, scene_path, settings, settings_of};
use nalgebra::Vector2;
use squeal::analysis::correlate::{correlate, fit};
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
    st.solver.atol = 1e-16;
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
    assert_eq!(c.transient.window_s, [0.1, 0.2]);
    // Measured: -0.105 at 0.2 s (-0.383 at 0.1 s, -0.050 at 0.25 s): the growing and the
    // decaying mode of the coupled pair share a frequency, and a window of 0.1 s separates
    // them only partly.
    assert!(
        c.rel_diff.growth_rate.abs() < 0.15,
        "{}",
        c.rel_diff.growth_rate
    );
    assert!(
        c.rel_diff.frequency_hz.abs() < 1e-3,
        "{}",
        c.rel_diff.frequency_hz
    );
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
    let bad = Command::new(BIN)
        .args(["correlate", scene.to_str().unwrap(), "--t-end=0", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--t-end"));
    std::fs::remove_dir_all(&out).ok();
}
