//! `squeal sensitivity` and analysis::sensitivity: the exact eigenvalue derivatives (left and
//! right eigenvectors, the equilibrium's shift included) against Richardson-extrapolated
//! central differences of converged eigenvalues, on case 4 (undamped, unstable) and case 4
//! with contact dashpots (damped); the command's files and its bad-input exits.

mod common;

use common::cli::{repo, run, stderr, Scratch};
use nalgebra::Complex;
use squeal::analysis::sensitivity::{self, Sensitivity};
use squeal::analysis::stability;
use squeal::Scene;
use std::path::Path;

/// Every eigenvalue of the scene `src` with `key` at `value`, in stability.json's order.
fn eigs(src: &str, path: &Path, key: &str, value: f64) -> Vec<Complex<f64>> {
    let s = Scene::parse_with(src, path, &[(key.to_string(), value)]).unwrap();
    let an = stability::analyse(&s.model).unwrap();
    an.modes
        .iter()
        .map(|m| Complex::new(m.growth_rate, 2.0 * std::f64::consts::PI * m.frequency_hz))
        .collect()
}

/// Central differences of each eigenvalue (matched to the nearest at each perturbed value)
/// at steps h and h/2, Richardson-extrapolated, over relative steps 1e-2 .. 1e-7 of the
/// value; the estimate of the step whose neighbour agrees best, with that disagreement (the
/// differences' own error).
fn richardson(src: &str, path: &Path, key: &str, v: f64) -> Vec<(Complex<f64>, f64)> {
    let base = eigs(src, path, key, v);
    let near = |x: f64| {
        let e = eigs(src, path, key, x);
        base.iter()
            .map(|b| *e.iter().min_by(|p, q| (*p - b).norm().total_cmp(&(*q - b).norm())).unwrap())
            .collect::<Vec<_>>()
    };
    let steps = [1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7, 1e-7];
    let est: Vec<Vec<Complex<f64>>> = steps
        .iter()
        .map(|r| {
            let h = r * v.abs();
            let (p1, m1, p2, m2) = (near(v + h), near(v - h), near(v + h / 2.0), near(v - h / 2.0));
            (0..base.len())
                .map(|i| ((p2[i] - m2[i]) / h * 4.0 - (p1[i] - m1[i]) / (2.0 * h)) / 3.0)
                .collect()
        })
        .collect();
    (0..base.len())
        .map(|i| {
            (0..steps.len() - 1)
                .map(|s| (est[s + 1][i], (est[s + 1][i] - est[s][i]).norm()))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap()
        })
        .collect()
}

fn check(rel: &str, keys: &[&str]) -> Sensitivity {
    let path = repo(rel);
    let src = std::fs::read_to_string(&path).unwrap();
    let keys: Vec<String> = keys.iter().map(|k| k.to_string()).collect();
    let s = sensitivity::sensitivities(&src, &path, &keys).unwrap();
    assert_eq!(s.keys.len(), keys.len());
    for (ki, k) in keys.iter().enumerate() {
        let v = s.keys[ki].value;
        let fd = richardson(&src, &path, k, v);
        assert_eq!(fd.len(), s.modes.len(), "{rel}: mode count");
        for (i, m) in s.modes.iter().enumerate() {
            assert!(m.undefined.is_none(), "{rel} mode {i}: {:?}", m.undefined);
            let (name, d) = &m.d[ki];
            assert_eq!(name, k);
            let exact = Complex::new(d.growth_rate, 2.0 * std::f64::consts::PI * d.frequency_hz);
            let (diff, spread) = fd[i];
            let err = (exact - diff).norm() / exact.norm();
            eprintln!(
                "{rel} {k} mode {i}: exact {exact:.10e}, differences {diff:.10e}, rel error {err:.2e} (difference spread {:.1e})",
                spread / exact.norm()
            );
            assert!(exact.norm() > 0.0, "{rel} {k} mode {i}: a zero derivative proves nothing");
            // The differences must be converged well enough to tell (their own error).
            assert!(spread < 1e-7 * exact.norm(), "{rel} {k} mode {i}: differences unconverged ({spread:e})");
            assert!(err < 1e-6, "{rel} {k} mode {i}: relative error {err:e}");
            // The damping ratio follows from the eigenvalue's derivative (the quotient rule).
            let s0 = Complex::new(m.growth_rate, 2.0 * std::f64::consts::PI * m.frequency_hz);
            let zeta = |s: Complex<f64>| -s.re / s.norm();
            let t = 1e-7 / exact.norm() * s0.norm();
            let dz = (zeta(s0 + exact * t) - zeta(s0 - exact * t)) / (2.0 * t);
            assert!((dz - d.damping_ratio).abs() <= 1e-5 * dz.abs().max(1e-12 / v.abs()), "{rel} {k} mode {i}: damping ratio {dz} vs {}", d.damping_ratio);
        }
    }
    s
}

#[test]
fn case4_sensitivities_match_richardson_differences_of_the_eigenvalues() {
    let s = check(
        "scenes/paper/case4.toml",
        &["friction.mu", "contact.k", "support.a1_deg", "support.k[0]", "pad.mass", "pad.inertia"],
    );
    // The unstable coupled pair is the least stable mode, and friction drives it apart.
    let m = &s.modes[s.least_stable];
    assert!(m.growth_rate > 8.0, "{}", m.growth_rate);
    assert!(m.d[0].1.growth_rate > 0.0);
    // Coulomb friction away from zero slip: the disc speed does not enter the linearisation.
    let path = repo("scenes/paper/case4.toml");
    let src = std::fs::read_to_string(&path).unwrap();
    let v = sensitivity::sensitivities(&src, &path, &["disc.speed".to_string()]).unwrap();
    for m in &v.modes {
        assert_eq!(m.d[0].1.growth_rate, 0.0);
        assert_eq!(m.d[0].1.frequency_hz, 0.0);
    }
}

#[test]
fn damped_case4_sensitivities_match_richardson_differences_of_the_eigenvalues() {
    check(
        "scenes/damping/case4-contact-damped.toml",
        &["friction.mu", "contact.c", "contact.k", "support.a2_deg", "pad.mass"],
    );
}

#[test]
fn the_command_writes_json_and_svg_and_refuses_bad_keys() {
    let d = Scratch::new("sensitivity-cli");
    let out = d.join("out");
    let case4 = repo("scenes/paper/case4.toml");
    let c4 = case4.to_str().unwrap();
    let o = run(&["sensitivity", c4, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("least stable"), "{text}");
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sensitivity.json")).unwrap()).unwrap();
    let st = run(&["stability", c4, "--out", d.join("st").to_str().unwrap()]);
    assert!(st.status.success());
    let sj: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("st/stability.json")).unwrap()).unwrap();
    let modes = j["modes"].as_array().unwrap();
    let smodes = sj["analysis"]["modes"].as_array().unwrap();
    assert_eq!(modes.len(), smodes.len());
    for (m, sm) in modes.iter().zip(smodes) {
        assert_eq!(m["frequency_hz"], sm["frequency_hz"]);
        assert_eq!(m["growth_rate"], sm["growth_rate"]);
        // Default keys: the model's numbers, by key as written (contact.k both contacts).
        for k in ["friction.mu", "contact.k", "support.a1_deg", "pad.mass"] {
            assert!(m["d"][k]["growth_rate"].is_number(), "{k}: {m}");
        }
        assert!(m["d"].get("solver.rtol").is_none());
    }
    // A solver setting is listed as left out, with why.
    let skipped = j["skipped"].as_array().unwrap();
    assert!(skipped.iter().any(|s| s["key"] == "solver.rtol"), "{skipped:?}");
    let svg = std::fs::read_to_string(out.join("sensitivity.svg")).unwrap();
    assert!(svg.contains("<svg") && svg.contains("friction.mu"));
    // Byte-identical when run again.
    let out2 = d.join("out2");
    assert!(run(&["sensitivity", c4, "--out", out2.to_str().unwrap()]).status.success());
    assert_eq!(
        std::fs::read(out.join("sensitivity.json")).unwrap(),
        std::fs::read(out2.join("sensitivity.json")).unwrap()
    );

    for (keys, says) in [
        ("friction.nu", "friction.nu"),
        ("solver.rtol", "does not enter"),
        ("friction.mu,friction.mu", "twice"),
        ("contact.k[0]", "contact.k[0]"),
    ] {
        let bad = d.join("bad");
        let o = run(&["sensitivity", c4, "--keys", keys, "--out", bad.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{keys}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{keys}: {}", stderr(&o));
        assert!(!bad.join("sensitivity.json").exists());
    }
    // Rayleigh damping is not differentiated: refused, not a wrong number.
    let o = run(&["sensitivity", repo("scenes/damping/case3-rayleigh.toml").to_str().unwrap(), "--keys", "friction.mu", "--out", d.join("ray").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("Rayleigh"), "{}", stderr(&o));
}
