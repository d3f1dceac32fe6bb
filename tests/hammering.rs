//! Hammering diagnostics (issue 14 item 4): the impacts in summary.json against the closed
//! form of a mass dropped on a contact spring, and on case 1 their robustness to the solver
//! tolerance and the agreement of both backends.

mod common;

use common::{record, scene_path, settings, settings_of, Recorder};
use squeal::analysis::impacts::ImpactStats;
use squeal::analysis::Statistics;
use squeal::laws::Switch;
use squeal::model::builder::{BodySpec, ContactSpec, Corner, DiscFace, ModelBuilder};
use squeal::model::Start;
use squeal::{Backend, Observer, Scene};

const M: f64 = 1.0;
const K: f64 = 1.0e6;
const P0: f64 = 100.0;
/// Approach speed and the gap above the contact spring's free length at the start.
const V0: f64 = 0.5;
const GAP: f64 = 1.0e-3;

/// A particle (rotation locked, no support, no friction, disc at rest) above a hard contact
/// spring, moving down at V0 from GAP above the spring's free length: it flies at V0 to the
/// spring, compresses it in a half sine of peak force V0 sqrt(k m) and flies off at V0.
fn drop() -> squeal::Model {
    ModelBuilder::new("drop")
        .pretension(P0)
        .body(BodySpec::new("mass", M, 0.01, 0.01).locked_rotation())
        .contact(
            ContactSpec::new("contact", "mass", Corner::Centre, DiscFace::Top, K, 5e-3)
                .switch(Switch::Hard),
        )
        .start(Start::Reference)
        // From the reference (compressed by P0/k) up by GAP + P0/k, moving down.
        .perturbation([0.0, GAP + P0 / K, 0.0, 0.0, -V0, 0.0])
        .build()
        .unwrap()
}

/// The impacts of every contact of a recording, over the samples with t < `until`.
fn impacts(model: &squeal::Model, r: &Recorder, until: f64) -> Vec<(String, ImpactStats)> {
    let mut s = Statistics::new(model, 0.0);
    for ((t, y), f) in r.t.iter().zip(&r.y).zip(&r.f) {
        if *t < until {
            s.sample(*t, y, f).unwrap();
        }
    }
    s.impacts()
}

#[test]
fn a_dropped_mass_gives_the_closed_form_impact_speed_and_peak_force() {
    let model = drop();
    let peak = V0 * (K * M).sqrt() / P0;
    let mut st = settings(0.01, 1e-6);
    st.solver.rtol = 1e-12;
    st.solver.atol = squeal::settings::Atol::Scalar(1e-16);
    for (backend, tol_speed, tol_peak) in
        [(Backend::Ode, 1e-6, 1e-6), (Backend::Engine, 1e-6, 1e-4)]
    {
        let (r, _) = record(&model, &st, backend);
        let imp = impacts(&model, &r, f64::INFINITY);
        let s = imp[0].1;
        eprintln!(
            "{backend}: {} impact(s), speed {:?} m/s (closed form {V0}), peak {:?} P0 (closed form {peak})",
            s.count, s.speed_max, s.peak_force_max
        );
        assert_eq!(s.count, 1, "{backend}: one impact, then it flies off");
        for v in [s.speed_mean.unwrap(), s.speed_max.unwrap()] {
            assert!((v / V0 - 1.0).abs() < tol_speed, "{backend}: speed {v}");
        }
        for p in [s.peak_force_mean.unwrap(), s.peak_force_max.unwrap()] {
            assert!(
                (p / peak - 1.0).abs() < tol_peak,
                "{backend}: peak {p} vs {peak}"
            );
        }
        assert!((s.rate_per_s - 1.0 / 0.01).abs() < 1e-9);
        assert_eq!(s.interval_mean_s, None, "a single impact has no interval");
    }
}

/// A short separation is chatter, not an impact: the same drop from a gap crossed in less
/// than MIN_SEPARATION is not counted.
#[test]
fn a_separation_shorter_than_the_minimum_is_not_an_impact() {
    let mut model = drop();
    let gap = 0.5 * squeal::analysis::impacts::MIN_SEPARATION * V0;
    model.initial.perturbation[1] = gap + P0 / K;
    let mut st = settings(0.01, 1e-6);
    st.solver.rtol = 1e-12;
    st.solver.atol = squeal::settings::Atol::Scalar(1e-16);
    let (r, _) = record(&model, &st, Backend::Ode);
    assert_eq!(impacts(&model, &r, f64::INFINITY)[0].1.count, 0);
}

/// Case 1 hammers (the pad flies off and strikes again): the impact counts and rates do not
/// change when the tolerances are halved, and the two backends agree on them over the span
/// where their forces agree within 1e-3 P0 (and, measured, over the whole run).
#[test]
fn case1_impacts_are_robust_to_the_tolerance_and_agree_across_backends() {
    let scene = Scene::load(&scene_path("paper/case1.toml")).unwrap();
    let model = &scene.model;
    let st = settings_of(&scene);
    let (ode, _) = record(model, &st, Backend::Ode);
    let mut fine = st.clone();
    fine.solver.rtol *= 0.5;
    fine.solver.atol = fine.solver.atol.scaled(0.5);
    let (ode2, _) = record(model, &fine, Backend::Ode);
    let a = impacts(model, &ode, f64::INFINITY);
    let b = impacts(model, &ode2, f64::INFINITY);
    let total: u64 = a.iter().map(|(_, s)| s.count).sum();
    assert!(total >= 3, "case 1 hammers: {a:?}");
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        eprintln!(
            "case 1 {name}: {} impacts at {} 1/s; halved tolerance {} at {} 1/s",
            x.count, x.rate_per_s, y.count, y.rate_per_s
        );
        assert_eq!(x.count, y.count, "{name}");
        assert_eq!(x.rate_per_s, y.rate_per_s, "{name}");
        if x.count > 0 {
            let (v, w) = (x.speed_max.unwrap(), y.speed_max.unwrap());
            assert!((v / w - 1.0).abs() < 1e-4, "{name}: speed {v} vs {w}");
        }
    }
    let (eng, _) = record(model, &st, Backend::Engine);
    let agree = ode
        .t
        .iter()
        .zip(ode.f.iter().zip(&eng.f))
        .find(|(_, (p, q))| p.iter().zip(q.iter()).any(|(x, y)| (x - y).abs() > 1e-3))
        .map_or(scene.t_end, |(t, _)| *t);
    let x = impacts(model, &ode, agree);
    let y = impacts(model, &eng, agree);
    let in_span: u64 = x.iter().map(|(_, s)| s.count).sum();
    eprintln!("case 1: forces agree within 1e-3 P0 until {agree} s, {in_span} impact(s) there");
    assert!(
        in_span >= 1,
        "no impact in the span where the backends agree"
    );
    for ((name, p), (_, q)) in x.iter().zip(&y) {
        eprintln!("  {name}: ODE {p:?}\n  {name}: engine {q:?}");
        assert_eq!(p.count, q.count, "{name}");
        assert_eq!(p.rate_per_s, q.rate_per_s, "{name}");
        if p.count == 1 {
            // The diagnostics add nothing to the backends' own difference. The speed is
            // v_p (1 + r) - v_pp r with v_p, v_pp the normal velocities at the last two free
            // samples and r in [0, 1], so the speeds differ by at most 3 times the largest
            // difference of the states' normal velocities around the impact; the peaks by no
            // more than the forces in the span.
            let j = model.contacts.iter().position(|c| &c.name == name).unwrap();
            // The sample where the contact force returns (the last crossing in the span).
            let k = (1..ode.t.len())
                .rev()
                .find(|&i| ode.t[i] < agree && ode.f[i][j] > 1e-3 && ode.f[i - 1][j] <= 1e-3)
                .unwrap();
            let dl = |y: &[f64]| {
                let c = &model.contacts[j];
                let o = 6 * c.body;
                let (s, co) = y[o + 2].sin_cos();
                c.face.normal * (y[o + 4] + y[o + 5] * (co * c.point.x - s * c.point.y))
            };
            let state_diff = (k - 3..=k)
                .map(|i| (dl(&ode.y[i]) - dl(&eng.y[i])).abs())
                .fold(0.0, f64::max);
            let (v, w) = (p.speed_max.unwrap(), q.speed_max.unwrap());
            eprintln!(
                "  {name}: speed difference {:e} m/s, the states' {state_diff:e} m/s",
                (v - w).abs()
            );
            assert!(
                (v - w).abs() <= 3.0 * state_diff,
                "{name}: speed {v} vs {w}"
            );
            let (f, g) = (p.peak_force_max.unwrap(), q.peak_force_max.unwrap());
            assert!((f - g).abs() <= 1e-3 * 1.05, "{name}: peak {f} vs {g} P0");
        }
    }
    let whole_ode = impacts(model, &ode, f64::INFINITY);
    let whole_eng = impacts(model, &eng, f64::INFINITY);
    for ((name, p), (_, q)) in whole_ode.iter().zip(&whole_eng) {
        assert_eq!(p.count, q.count, "{name}, whole run");
    }
}

/// summary.json carries the impacts of every contact and the minimum separation.
#[test]
fn summary_json_reports_the_impacts() {
    let dir = std::env::temp_dir().join(format!("squeal-hammer-{}", std::process::id()));
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_squeal"))
        .args([
            "run",
            "scenes/paper/case3.toml",
            "--set",
            "t_end=0.002",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        s["impact_min_separation_s"].as_f64(),
        Some(squeal::analysis::impacts::MIN_SEPARATION)
    );
    for c in ["leading", "trailing"] {
        // Case 3 keeps both edges on the disc: no impact.
        assert_eq!(s["impacts"][c]["count"].as_u64(), Some(0), "{c}");
        // No impact: the speed, peak and interval fields are left out (summary.json has no
        // null).
        assert!(s["impacts"][c].get("speed_max").is_none(), "{c}");
        assert_eq!(s["impacts"][c]["rate_per_s"].as_f64(), Some(0.0), "{c}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// A window's impacts (as `squeal cycle` counts one period after a period of priming): the
/// tracker keeps each contact's state across `restart_counts`, so a separation begun before
/// the window is timed from its true start, and an impact before the window is not counted.
#[test]
fn restarted_counts_keep_the_contact_state_from_before_the_window() {
    use squeal::analysis::impacts::Impacts;
    let model = drop();
    let mut st = settings(0.01, 1e-6);
    st.solver.rtol = 1e-12;
    st.solver.atol = squeal::settings::Atol::Scalar(1e-16);
    let (r, _) = record(&model, &st, Backend::Ode);
    // The mass re-contacts at GAP / V0 = 2 ms, after 2 ms of separation.
    let window = |restart: f64, fresh: bool| {
        let mut imp = Impacts::new(&model);
        let mut restarted = false;
        for ((t, y), f) in r.t.iter().zip(&r.y).zip(&r.f) {
            if *t >= restart && !restarted {
                if fresh {
                    imp = Impacts::new(&model);
                } else {
                    imp.restart_counts(*t);
                }
                restarted = true;
            }
            imp.sample(*t, y, f);
        }
        imp.stats()[0]
    };
    let whole = window(0.0, false);
    assert_eq!(whole.count, 1);
    // Restarted 5 us before the re-contact: still the impact of a 2 ms separation.
    let primed = window(1.995e-3, false);
    assert_eq!(primed.count, 1);
    assert_eq!(primed.speed_max, whole.speed_max);
    assert_eq!(primed.peak_force_max, whole.peak_force_max);
    // A fresh tracker there sees only 5 us of separation: below the 10 us an impact needs.
    assert_eq!(window(1.995e-3, true).count, 0);
    // Restarted after the impact: none in the window.
    assert_eq!(window(3e-3, false).count, 0);
}
