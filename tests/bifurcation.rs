//! Bifurcation diagrams: the Hopf point of case 4 against an independent bisection on the
//! eigenvalues, the damped case-4 cycle branch against the cycle a transient plus shooting
//! finds at the same friction, and the command's files and bad input.

mod common;

use squeal::analysis::bifurcation::{diagram, Problem};
use squeal::analysis::{cycle, stability};
use squeal::laws::Friction;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_squeal");

fn problem(scene: &str, key: &str, values: &str) -> Problem {
    let path = common::scene_path(scene);
    Problem {
        src: std::fs::read_to_string(&path).unwrap(),
        path,
        key: key.into(),
        values: squeal::analysis::sweep::parse_values(values).unwrap(),
    }
}

/// The critical mu of `model` by bisection on the eigenvalue analysis alone.
fn critical_mu(model: &squeal::Model, lo: f64, hi: f64) -> f64 {
    let stable = |mu: f64| {
        !stability::analyse_with(model, Friction::Coulomb { mu })
            .unwrap()
            .unstable
    };
    common::bisect(stable, lo, hi, 1e-11)
}

#[test]
fn the_hopf_point_of_case4_is_the_eigenvalue_analysis_critical_mu() {
    let p = problem("paper/case4.toml", "friction.mu", "0.1:0.2:0.01");
    let d = diagram(&p, 2).unwrap();
    assert_eq!(d.hopf.len(), 1, "{:?}", d.hopf);
    let h = &d.hopf[0];
    let scene = squeal::Scene::load(&p.path).unwrap();
    // A bisection on the stability flag alone lands in the band where the flag flickers:
    // at the merging point the two eigenvalues are defective (a Jordan block), so their
    // splitting is only resolved to ~sqrt(Jacobian error), about 1e-5 in mu. The located
    // onset (the root of the pair's discriminant, tests/hopf.rs) lies in or at that band.
    let mu_c = critical_mu(&scene.model, 0.11, 0.12);
    assert!(
        (h.param - mu_c).abs() < 1e-5,
        "Hopf {} vs bisection {mu_c}",
        h.param
    );
    assert!(h.param_tolerance < 1e-6, "{}", h.param_tolerance);
    // An independent exact computation (the root of the discriminant where the ~973 Hz pair
    // collides, complex-step Jacobian, issue 21) puts the onset at 0.116777 + 7e-6.
    assert!((h.param - 0.116784).abs() < 1e-6, "Hopf {}", h.param);
    assert_eq!(h.unstable_for, "increasing");
    // The frequency is the unstable mode's just past the onset.
    let an = stability::analyse_with(&scene.model, Friction::Coulomb { mu: h.param + 1e-5 }).unwrap();
    let f = an.unstable_frequency_hz.unwrap();
    assert!(
        (h.frequency_hz - f).abs() < 1e-2,
        "{} vs {f}",
        h.frequency_hz
    );
    // The equilibrium rows say stable below and unstable above.
    for e in &d.equilibria {
        assert_eq!(e.stable(), Some(e.param < h.param), "mu = {}", e.param);
    }
}

#[test]
fn the_damped_cycle_branch_passes_through_the_cycle_a_transient_finds() {
    let p = problem("cycle/case4-c30.toml", "friction.mu", "0.1:0.69:0.01");
    let d = diagram(&p, 2).unwrap();
    assert_eq!(d.hopf.len(), 1);
    let b = &d.cycles[0];
    assert!(b.points.len() > 5, "{}", b.end);
    // A branch point well past the fold, on the stable part of the branch.
    let q = b
        .points
        .iter()
        .find(|q| q.param > 0.4 && q.param < 0.69)
        .expect("a point between mu = 0.4 and 0.69");
    assert!(
        q.stable,
        "mu = {}: multiplier {}",
        q.param, q.max_multiplier
    );
    let scene = p.scene(q.param).unwrap();
    let s = squeal::simulation::scene_settings(&scene);
    let c = cycle::find_cycle(&scene.model, &s, cycle::DEFAULT_FROM).unwrap();
    assert!(
        (c.orbit.period - q.period).abs() < 1e-9 * q.period,
        "{} vs {}",
        c.orbit.period,
        q.period
    );
    let st = q.stats.as_ref().unwrap();
    for ((name, a), (_, b)) in c.stats.contacts.iter().zip(&st.contacts) {
        assert!(
            (a.pp - b.pp).abs() < 1e-3 * a.pp,
            "{name}: pp {} vs {}",
            a.pp,
            b.pp
        );
    }
}

fn squeal(args: &[&str]) -> std::process::Output {
    Command::new(BIN).args(args).output().unwrap()
}

#[test]
fn bad_parameters_exit_2_naming_them() {
    let scene = common::scene_path("paper/case4.toml");
    let scene = scene.to_str().unwrap();
    let out = std::env::temp_dir().join(format!("squeal-bif-bad-{}", std::process::id()));
    let out = out.to_str().unwrap();
    for (param, says) in [
        ("friction.muu=0.1:0.2:0.01", "friction.muu"),
        ("friction.mu=0.3:0.2:0.01", "friction.mu"),
        ("friction.mu", "KEY=FROM:TO:STEP"),
        ("=0.1:0.2:0.1", "empty"),
    ] {
        let o = squeal(&["bifurcation", scene, "--param", param, "--out", out]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{param}: {err}");
        assert!(err.contains(says), "{param}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn the_command_writes_its_three_files_and_the_same_bytes_on_any_thread_count() {
    let scene = common::scene_path("cycle/case4-c30.toml");
    let base = std::env::temp_dir().join(format!("squeal-bif-{}", std::process::id()));
    let mut csvs = Vec::new();
    for jobs in ["1", "2"] {
        let dir = base.join(jobs);
        let o = squeal(&[
            "bifurcation",
            scene.to_str().unwrap(),
            "--param",
            "friction.mu=0.15:0.45:0.05",
            "--out",
            dir.to_str().unwrap(),
            "--jobs",
            jobs,
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let csv = std::fs::read_to_string(dir.join("bifurcation.csv")).unwrap();
        let header = csv.lines().next().unwrap();
        assert!(
            header.starts_with("param,branch,branch_index,stable,frequency_hz"),
            "{header}"
        );
        for col in [
            "pp.pad.x",
            "pp.leading",
            "in_contact.trailing",
            "stick_fraction",
        ] {
            assert!(header.split(',').any(|c| c == col), "{col} in {header}");
        }
        assert!(csv
            .lines()
            .any(|l| l.split(',').nth(1) == Some("equilibrium")));
        assert!(csv.lines().any(|l| l.split(',').nth(1) == Some("cycle")));
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("bifurcation.json")).unwrap())
                .unwrap();
        assert_eq!(json["scene_value"], 0.39);
        let text = std::fs::read_to_string(dir.join("bifurcation.json")).unwrap();
        assert!(!text.contains("null"), "{text}");
        assert_eq!(json["hopf_points"].as_array().unwrap().len(), 1);
        assert!(json["branches"][1]["end"].as_str().unwrap().len() > 5);
        let svg = std::fs::read_to_string(dir.join("bifurcation.svg")).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("Hopf"));
        csvs.push(csv);
    }
    assert_eq!(csvs[0], csvs[1]);
    std::fs::remove_dir_all(&base).ok();
}

// ---- Cycle branches: folds, rows near the Hopf point, unresolved branches, grazing and
// stick onset (issue 21 items 2 and 4).

/// The damped case-4 diagram over mu on `grid`.
fn damped(grid: &str) -> (Problem, squeal::analysis::bifurcation::Diagram) {
    let p = problem("cycle/case4-c30.toml", "friction.mu", grid);
    let d = diagram(&p, 2).unwrap();
    (p, d)
}

/// The turning point of the case4-c30 branch by an independent computation (its own
/// model implementation, shooting and extended system): mu = 0.2068072, pp 0.4456 N/P0.
const FOLD_MU: f64 = 0.2068072;
/// The Hopf point of case4-c30 by the same independent computation (+- 2e-9).
const HOPF_MU: f64 = 0.2072282;

#[test]
fn the_fold_of_the_damped_branch_is_located_as_its_turning_point_on_any_grid() {
    let mut found = Vec::new();
    for grid in ["0.1:0.69:0.01", "0.15:0.45:0.013"] {
        let (_, d) = damped(grid);
        let b = &d.cycles[0];
        assert!(b.unresolved.is_none(), "{grid}: {:?}", b.unresolved);
        assert_eq!(b.folds.len(), 1, "{grid}: {:?}", b.folds);
        let f = &b.folds[0];
        eprintln!(
            "{grid}: fold at {} +- {:.1e}, period {} s, pp {:?}",
            f.param, f.param_error, f.period_s, f.amplitude
        );
        // The reference carries 7 digits (+- 5e-8).
        assert!(f.param_error < 1e-6, "{grid}: bound {}", f.param_error);
        assert!(
            (f.param - FOLD_MU).abs() <= f.param_error + 5e-8,
            "{grid}: fold {} +- {} vs {FOLD_MU}",
            f.param,
            f.param_error
        );
        // The reference's pp is the leading edge's force peak to peak.
        let pp = f.pp["leading"];
        assert!((pp - 0.4456).abs() < 5e-4, "{grid}: pp {pp}");
        // The turning point is a minimum of mu along the branch: every point is above it.
        for q in &b.points {
            assert!(q.param >= f.param - f.param_error - q.param_error, "{}", q.param);
        }
        found.push((f.param, f.param_error));
    }
    // The same turning point on both grids, within the two bounds.
    let ((a, ea), (b, eb)) = (found[0], found[1]);
    assert!((a - b).abs() <= ea + eb, "{found:?}");
}

#[test]
fn rows_near_the_hopf_point_follow_the_normal_form_and_small_cycles_are_unstable() {
    let (_, d) = damped("0.1:0.69:0.01");
    let b = &d.cycles[0];
    let fold = b.folds[0].index;
    // Subcritical: no cycle above the Hopf point (beyond a row's own error bound).
    for q in &b.points[..fold] {
        assert!(
            q.param <= HOPF_MU + q.param_error + 2e-9,
            "a cycle at {} (+- {:.1e}) above the Hopf point {HOPF_MU}",
            q.param,
            q.param_error
        );
    }
    // Before the fold the parameter falls monotonically as the amplitude grows.
    for w in b.points[..fold].windows(2) {
        assert!(
            w[1].param < w[0].param + w[0].param_error + w[1].param_error,
            "{} then {}",
            w[0].param,
            w[1].param
        );
        assert!(w[1].amplitude().unwrap() > w[0].amplitude().unwrap());
    }
    // The normal form's extrapolation of the small cycles to zero amplitude is the Hopf
    // point; its coefficient is negative (subcritical: the cycles lie below it).
    let (p0, c, res) = b.normal_form().unwrap();
    eprintln!("normal form: p0 = {p0}, c = {c}, fit residual {res:.1e}");
    let bound = b.points[..4].iter().map(|q| q.param_error).fold(0.0, f64::max);
    assert!(c < 0.0, "{c}");
    assert!(
        (p0 - HOPF_MU).abs() < 3.0 * bound + 2e-9,
        "normal form {p0} vs {HOPF_MU} (row bound {bound:.1e})"
    );
    // A multiplier within its error of 1 is unresolved, never stable or unstable; the
    // variational monodromy's bound is below half the differences' floor of 1e-6.
    let worst = b.points.iter().map(|q| q.multiplier_tolerance).fold(0.0, f64::max);
    eprintln!("largest multiplier tolerance {worst:.1e}");
    use squeal::analysis::bifurcation::continuation::Verdict;
    for q in &b.points {
        let within = (q.max_multiplier - 1.0).abs() <= q.multiplier_tolerance;
        assert_eq!(q.verdict() == Verdict::Unresolved, within, "{}", q.param);
        assert!(q.multiplier_tolerance >= 10.0 * q.trivial_error, "{}", q.param);
        assert!(
            q.multiplier_tolerance < 0.5 * squeal::analysis::cycle::floquet::DIFFERENCES_FLOOR,
            "{}: {:.1e}",
            q.param,
            q.multiplier_tolerance
        );
    }
    // Subcritical: the small cycles between the Hopf point and the fold are unstable, each
    // multiplier above 1 by O(amplitude^2) ~ (mu_H - mu); where resolved they say so.
    let resolved: Vec<_> = b.points[..fold]
        .iter()
        .filter(|q| q.verdict() != Verdict::Unresolved)
        .collect();
    assert!(resolved.len() >= fold / 2, "{} of {fold} resolved", resolved.len());
    for q in &resolved {
        assert_eq!(q.verdict(), Verdict::Unstable, "{}", q.param);
    }
    let mu_h = d.hopf[0].param;
    assert!((mu_h - HOPF_MU).abs() < 2e-9 + 5e-8, "{mu_h}");
    let slope: Vec<f64> = b.points[..4]
        .iter()
        .map(|q| (q.max_multiplier - 1.0) / (mu_h - q.param))
        .collect();
    eprintln!("(multiplier - 1) / (mu_H - mu) of the first four: {slope:?}");
    for (q, k) in b.points[..4].iter().zip(&slope) {
        let dmu = mu_h - q.param;
        let err = (q.multiplier_tolerance
            + (q.max_multiplier - 1.0).abs() * (q.param_error + 1e-9) / dmu)
            / dmu;
        assert!((k - slope[3]).abs() < 0.2 * slope[3] + err, "{k} vs {} +- {err:.1e}", slope[3]);
    }
    // Past the fold the cycles are stable.
    let q = b.points.iter().find(|q| q.param > 0.3).unwrap();
    assert_eq!(q.verdict(), Verdict::Stable);
}

#[test]
fn the_undamped_case4_branch_is_unresolved_on_every_grid_and_exits_3() {
    let scene = common::scene_path("paper/case4.toml");
    for grid in ["0.05:0.25:0.013", "0.1:0.15:0.005", "0.1:0.2:0.01", "0:0.3:0.02"] {
        let dir = std::env::temp_dir().join(format!(
            "squeal-bif-undamped-{}-{}",
            std::process::id(),
            grid.replace(':', "_")
        ));
        let o = squeal(&[
            "bifurcation",
            scene.to_str().unwrap(),
            "--param",
            &format!("friction.mu={grid}"),
            "--out",
            dir.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(3), "{grid}: {err}");
        assert!(err.contains("unresolved"), "{grid}: {err}");
        // The files are written whole, the branch marked, no fold or criticality claimed.
        let text = std::fs::read_to_string(dir.join("bifurcation.json")).unwrap();
        let json: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert!(json["branches"][1]["unresolved"].as_str().unwrap().len() > 10);
        assert_eq!(json["folds"].as_array().unwrap().len(), 0, "{grid}");
        // No criticality claimed: "unresolved" (the branch) or "not defined (undamped
        // coupling)" (no first Lyapunov coefficient at a coupling), never sub- or supercritical.
        let crit = json["hopf_points"][0]["criticality"].as_str().unwrap();
        assert!(
            crit == "unresolved" || crit.starts_with("not defined"),
            "{grid}: {crit}"
        );
        assert!(!text.contains("null"), "{text}");
        std::fs::remove_dir_all(&dir).ok();
    }
}

#[test]
fn the_trailing_edge_grazes_contact_loss_past_the_fold_in_pretension() {
    let p = problem("cycle/case4-c30.toml", "contact.pretension", "200:2000:100");
    let d = diagram(&p, 2).unwrap();
    assert_eq!(d.hopf.len(), 1, "{:?}", d.hopf);
    let b = &d.cycles[0];
    eprintln!("end: {}; unresolved: {:?}; folds {:?}", b.end, b.unresolved, b.folds);
    assert!(b.unresolved.is_none(), "{:?}", b.unresolved);
    assert_eq!(b.grazing.len(), 1, "{:?}", b.grazing);
    let g = &b.grazing[0];
    eprintln!("grazing: {g:?}");
    assert_eq!(g.contact, "trailing");
    // 1e-6 in the parameter (N) or better.
    assert!(g.param_error < 1e-6 * g.param.abs().max(1.0), "{}", g.param_error);
    let thr = squeal::analysis::IN_CONTACT_THRESHOLD;
    assert!((g.minimum - thr).abs() < 1e-7, "{}", g.minimum);
    // The branch's own points on either side bracket the threshold.
    let i = g.index;
    let min = |q: &squeal::analysis::bifurcation::CyclePoint| q.minima.as_ref().unwrap().force[1].value;
    let (a, c) = (&b.points[i - 1], &b.points[i]);
    assert!((min(a) - thr) * (min(c) - thr) < 0.0, "{} {}", min(a), min(c));
    assert!(g.param > a.param.min(c.param) && g.param < a.param.max(c.param));
    // The sampled statistics (1000 samples a period) never go below the refined minimum.
    for q in [a, c] {
        let s = q.stats.as_ref().unwrap();
        assert!(s.contacts[1].1.min >= min(q) - 1e-12, "{}", q.param);
    }
}

#[test]
fn stick_onset_at_a_low_disc_speed_ends_the_coulomb_branch() {
    let mut p = problem("cycle/case4-c30.toml", "friction.mu", "0.1:0.69:0.01");
    let fast = p.clone();
    p.src = p.src.replace("speed = 5.0", "speed = 1.2");
    let d = diagram(&p, 2).unwrap();
    let b = &d.cycles[0];
    eprintln!("end: {}; stick: {:?}", b.end, b.stick_onset);
    assert_eq!(b.stick_onset.len(), 1, "{}", b.end);
    let s = &b.stick_onset[0];
    assert!(b.end.contains("stick onset"), "{}", b.end);
    assert!(s.param_error < 1e-6, "{}", s.param_error);
    assert!(s.minimum.abs() < 1e-4, "{}", s.minimum);
    // While it slides, a Coulomb cycle does not depend on the disc speed (the slip enters
    // only through its sign), so the onset at V = 1.2 lies where the V = 5 branch's minimum
    // slip speed passes 5 - 1.2 = 3.8 m/s: between the two V = 5 points that bracket it.
    assert!(s.param > HOPF_MU + 1e-3, "{}", s.param);
    let fast = diagram(&fast, 2).unwrap();
    let pts: Vec<(f64, f64)> = fast.cycles[0]
        .points
        .iter()
        .map(|q| (q.param, q.minima.as_ref().unwrap().slip[0].value - 3.8))
        .collect();
    let k = (1..pts.len())
        .find(|&k| pts[k - 1].1 * pts[k].1 <= 0.0 && pts[k].0 > HOPF_MU)
        .expect("the V = 5 branch passes min slip 3.8");
    let (a, c) = (pts[k - 1], pts[k]);
    let lin = a.0 - a.1 * (c.0 - a.0) / (c.1 - a.1);
    eprintln!(
        "stick onset {} +- {:.1e}; V = 5 bracket [{}, {}], interpolated {lin}",
        s.param, s.param_error, a.0, c.0
    );
    assert!(s.param > a.0.min(c.0) && s.param < a.0.max(c.0), "{} vs [{}, {}]", s.param, a.0, c.0);
    let _ = lin; // (the curve bends near the fold: the interpolation is no bound)
    // Before the onset the two branches are the same cycles: same parameters, minimum slip
    // 3.8 m/s apart, up to the first V = 5 point past the onset (where the V = 1.2 step
    // fails and is halved), through the fold.
    let before = fast.cycles[0]
        .points
        .iter()
        .take_while(|r| r.param < s.param)
        .count();
    let fold = fast.cycles[0].folds[0].index;
    eprintln!("{before} points before the onset, fold at point {fold}");
    assert!(before > fold, "{before} points before the onset, fold at {fold}");
    for (q, r) in b.points.iter().zip(&fast.cycles[0].points).take(before) {
        assert!((q.param - r.param).abs() < 1e-9, "{} vs {}", q.param, r.param);
        let (u, v) = (
            q.minima.as_ref().unwrap().slip[0].value,
            r.minima.as_ref().unwrap().slip[0].value,
        );
        assert!((v - u - 3.8).abs() < 1e-6, "{} vs {}", u, v);
    }
}
