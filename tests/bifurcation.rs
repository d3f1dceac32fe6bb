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
fn critical_mu(model: &squeal::Model, mut lo: f64, mut hi: f64) -> f64 {
    let unstable = |mu: f64| {
        stability::analyse(model, Friction::Coulomb { mu })
            .unwrap()
            .unstable
    };
    assert!(!unstable(lo) && unstable(hi));
    while hi - lo > 1e-11 {
        let mid = 0.5 * (lo + hi);
        if unstable(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn the_hopf_point_of_case4_is_the_eigenvalue_analysis_critical_mu() {
    let p = problem("paper/case4.toml", "friction.mu", "0.1:0.2:0.01");
    let d = diagram(&p, 2).unwrap();
    assert_eq!(d.hopf.len(), 1, "{:?}", d.hopf);
    let h = &d.hopf[0];
    let scene = squeal::Scene::load(&p.path).unwrap();
    // The grid's bracket [0.11, 0.12], bisected on the eigenvalues alone.
    let mu_c = critical_mu(&scene.model, 0.11, 0.12);
    assert!(
        (h.param - mu_c).abs() < 1e-6,
        "Hopf {} vs bisection {mu_c}",
        h.param
    );
    // At the merging point the two eigenvalues are defective (a Jordan block), so their
    // splitting is only resolved to ~sqrt(Jacobian error): the stability flag flickers over
    // mu in [0.116777, 0.116786], and a bisection started from another bracket lands
    // elsewhere in that band. It stays within 1e-5.
    let wide = critical_mu(&scene.model, 0.1, 0.2);
    assert!(
        (h.param - wide).abs() < 1e-5,
        "Hopf {} vs bisection of [0.1, 0.2] {wide}",
        h.param
    );
    // The exact Jacobian's onset; an independent exact computation (the root of the
    // discriminant where the ~973 Hz pair collides, complex-step Jacobian, issue 21) puts it
    // at 0.116777 + 7e-6 = 0.116784 (the finite-difference Jacobian gave 0.116779).
    assert!((h.param - 0.116784).abs() < 1e-6, "Hopf {}", h.param);
    assert!(h.param_tolerance <= 1e-9);
    assert_eq!(h.unstable_for, "increasing");
    // The frequency is the unstable mode's just past the onset.
    let an = stability::analyse(&scene.model, Friction::Coulomb { mu: mu_c + 1e-6 }).unwrap();
    let f = an.unstable_frequency_hz.unwrap();
    assert!(
        (h.frequency_hz - f).abs() < 1e-2,
        "{} vs {f}",
        h.frequency_hz
    );
    // The equilibrium rows say stable below and unstable above.
    for e in &d.equilibria {
        assert_eq!(e.stable(), Some(e.param < mu_c), "mu = {}", e.param);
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
        ("=0.1:0.2:0.1", "empty key"),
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
        assert_eq!(json["hopf_points"].as_array().unwrap().len(), 1);
        assert!(json["branches"][1]["end"].as_str().unwrap().len() > 5);
        let svg = std::fs::read_to_string(dir.join("bifurcation.svg")).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("Hopf"));
        csvs.push(csv);
    }
    assert_eq!(csvs[0], csvs[1]);
    std::fs::remove_dir_all(&base).ok();
}
