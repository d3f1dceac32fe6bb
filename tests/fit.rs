//! `squeal fit`: recovers case 4's mu = 0.39 from its growth rate and k3 = k4 = 1e7 from
//! the highest mode's frequency, and inside the flutter window from the unstable mode's
//! (targets as the eigenvalue analysis computes them at the
//! reference values) from starts at both ends of the bounds; fit.json and fitted.toml say
//! what was fitted; bad input exits 2.

mod common;

use common::cli::{repo, run, stderr, Scratch};
use squeal::analysis::stability;
use squeal::Scene;

/// Case 4's analysis with `key` at `value`.
fn case4(key: &str, value: f64) -> stability::Analysis {
    let path = repo("scenes/paper/case4.toml");
    let src = std::fs::read_to_string(&path).unwrap();
    let s = Scene::parse_with(&src, &path, &[(key.to_string(), value)]).unwrap();
    stability::analyse(&s.model).unwrap()
}

/// Run `fit` on case 4 with the free key started at `start`; the fitted value and fit.json.
fn fit(d: &Scratch, name: &str, free: &str, key: &str, start: f64, target: &str) -> (f64, serde_json::Value) {
    let out = d.join(name);
    let c4 = repo("scenes/paper/case4.toml");
    let set = format!("{key}={start}");
    let o = run(&[
        "fit",
        c4.to_str().unwrap(),
        "--free",
        free,
        "--target",
        target,
        "--set",
        &set,
        "--out",
        out.to_str().unwrap(),
    ]);
    // --set of a free key is refused: the start is given by a scene copy instead.
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("also a --free key"), "{}", stderr(&o));
    let src = std::fs::read_to_string(&c4).unwrap();
    let text = squeal::scene::apply_overrides(&src, &c4, &[(key.to_string(), start)]).unwrap();
    let scene = d.join(&format!("{name}.toml"));
    std::fs::write(&scene, text).unwrap();
    let o = run(&["fit", scene.to_str().unwrap(), "--free", free, "--target", target, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}\n{}", stderr(&o), String::from_utf8_lossy(&o.stdout));
    assert!(String::from_utf8_lossy(&o.stdout).contains("converged after"));
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fit.json")).unwrap()).unwrap();
    assert_eq!(j["converged"], true);
    let v = j["values"][key].as_f64().unwrap();
    // fitted.toml: the scene with the fitted value, everything else as it was.
    let fitted = std::fs::read_to_string(out.join("fitted.toml")).unwrap();
    let back = squeal::analysis::sensitivity::key_value(&fitted, key).unwrap();
    assert_eq!(back, v);
    assert!(fitted.contains("# Case 4 (a1 = a2 = 150)"), "comments kept");
    Scene::parse(&fitted, &out.join("fitted.toml")).unwrap();
    (v, j)
}

#[test]
fn fit_recovers_mu_from_case4_growth_rate_from_both_bounds() {
    let d = Scratch::new("fit-mu");
    let g = case4("friction.mu", 0.39).max_growth_rate;
    assert!(g > 8.0);
    let target = format!("growth_rate={g}");
    for start in [0.3, 0.5] {
        let (mu, j) = fit(&d, &format!("mu-{start}"), "friction.mu=0.3:0.5", "friction.mu", start, &target);
        let rel = (mu - 0.39).abs() / 0.39;
        eprintln!("start {start}: mu = {mu} (rel error {rel:.2e}), {} iterations", j["iterations"]);
        assert!(rel < 1e-6, "start {start}: mu = {mu}");
        // The start on a bound is moved inside by 1e-3 of the range, and said so.
        let s = j["start"]["friction.mu"].as_f64().unwrap();
        assert!((s - start).abs() <= 2.1e-4 && s > 0.3 && s < 0.5, "start {s}");
        // One target without an SD: no covariance, and why.
        assert!(j["covariance"].is_null());
        assert!(j["covariance_reason"].as_str().unwrap().contains("no SD"));
    }
}

#[test]
fn fit_recovers_contact_stiffness_from_the_highest_mode_from_both_bounds() {
    // Mode 3 (by frequency) exists across 8e6..1.3e7 (bounds whose midpoint is not the answer) and its frequency rises with k; the
    // unstable pair does not: it has merged only for k in about 9.8e6..1.006e7.
    let d = Scratch::new("fit-k");
    let an = case4("contact.k", 1e7);
    let f = an.modes[2].frequency_hz;
    let target = format!("mode[3].frequency_hz={f}+-0.5");
    for start in [8e6, 1.3e7] {
        let (k, j) = fit(&d, &format!("k-{start}"), "contact.k=8e6:1.3e7", "contact.k", start, &target);
        let rel = (k - 1e7).abs() / 1e7;
        eprintln!("start {start}: k = {k} (rel error {rel:.2e}), {} iterations", j["iterations"]);
        assert!(rel < 1e-6, "start {start}: k = {k}");
        // With an SD, one target for one key: the covariance is (J^T J)^-1.
        let var = j["covariance"][0][0].as_f64().unwrap();
        assert!(var > 0.0 && var.is_finite(), "{var}");
    }
}

#[test]
fn fit_recovers_contact_stiffness_from_the_unstable_frequency_inside_the_flutter_window() {
    let d = Scratch::new("fit-k-unstable");
    let an = case4("contact.k", 1e7);
    let f = an.unstable_frequency_hz.unwrap();
    let target = format!("frequency_hz={f}+-0.5");
    for start in [9.9e6, 1.005e7] {
        let (k, j) = fit(&d, &format!("k-{start}"), "contact.k=9.9e6:1.005e7", "contact.k", start, &target);
        let rel = (k - 1e7).abs() / 1e7;
        eprintln!("start {start}: k = {k} (rel error {rel:.2e}), {} iterations", j["iterations"]);
        assert!(rel < 1e-6, "start {start}: k = {k}");
    }
}

#[test]
fn a_target_the_range_cannot_reach_ends_at_the_bound_and_says_so() {
    // From k = 8e6 the pair is split (no unstable mode); the least stable mode is then the
    // 1162 Hz one, which only falls towards 973 Hz as k falls: the fit stops at the lower
    // bound with the cost's gradient pointing outward, and fit.json says the bound decided.
    let d = Scratch::new("fit-k-bound");
    let an = case4("contact.k", 1e7);
    let f = an.unstable_frequency_hz.unwrap();
    let target = format!("frequency_hz={f}+-0.5");
    let (k, j) = fit(&d, "k-low", "contact.k=8e6:1.2e7", "contact.k", 8e6, &target);
    assert!((k - 8e6).abs() < 1.0, "k = {k}");
    assert_eq!(j["at_bound"][0], "contact.k");
    assert!(j["covariance"].is_null());
    assert!(j["covariance_reason"].as_str().unwrap().contains("at a bound"));
    assert!(j["residuals"][0]["residual"].as_f64().unwrap() > 100.0);
}

#[test]
fn bad_input_exits_2_naming_the_argument() {
    let d = Scratch::new("fit-bad");
    let c4 = repo("scenes/paper/case4.toml");
    let c4 = c4.to_str().unwrap();
    for (free, target, says) in [
        ("friction.nu=0.1:0.5", "growth_rate=8", "friction.nu"),
        ("friction.mu=0.5:0.3", "growth_rate=8", "LO must be below HI"),
        ("friction.mu=0.3:0.3", "growth_rate=8", "LO must be below HI"),
        ("friction.mu=0.3:0.5", "growth=8", "unknown target `growth`"),
        ("friction.mu=0.3:0.5", "mode[0].growth_rate=8", "numbered from 1"),
        ("friction.mu=0.3:0.5", "mode[9].growth_rate=8", "has 3 modes"),
        ("friction.mu=0.3:0.5", "rear.mean=0.4", "no contact `rear`"),
        ("friction.mu=0.3:0.5", "growth_rate=8+-0", "SD"),
        ("friction.mu=0.1:0.2", "growth_rate=8", "outside"),
        ("solver.rtol=1e-12:1e-8", "growth_rate=8", "does not enter"),
    ] {
        let out = d.join("out");
        let o = run(&["fit", c4, "--free", free, "--target", target, "--out", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{free} {target}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{free} {target}: {}", stderr(&o));
        assert!(!out.join("fit.json").exists());
    }
}
