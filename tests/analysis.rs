//! Tests of the analyses: complex eigenvalues, spectra, sweeps, plots.

use nalgebra::{Complex, DMatrix};
use squeal::analysis::stability;
use squeal::Scene;
use std::path::Path;

/// The normalised 2-DOF mode-coupling model of Hoffmann et al. (2002): x'' + K x = 0 with
/// K = [[2, 1], [1 - D, 2]] (unit masses and stiffnesses, a symmetric coupling 1 and a
/// friction-induced non-symmetric term -D). Eigenvalues: s^2 = -2 -+ sqrt(1 - D).
fn hoffmann(d: f64) -> DMatrix<f64> {
    let k = [[2.0, 1.0], [1.0 - d, 2.0]];
    let mut a = DMatrix::zeros(4, 4);
    a[(0, 2)] = 1.0;
    a[(1, 3)] = 1.0;
    for i in 0..2 {
        for j in 0..2 {
            a[(2 + i, j)] = -k[i][j];
        }
    }
    a
}

fn hoffmann_closed_form(d: f64) -> Vec<Complex<f64>> {
    let root = Complex::new(1.0 - d, 0.0).sqrt();
    let mut v = Vec::new();
    for s2 in [
        Complex::new(-2.0, 0.0) + root,
        Complex::new(-2.0, 0.0) - root,
    ] {
        let s = s2.sqrt();
        v.push(s);
        v.push(-s);
    }
    v
}

#[test]
fn hoffmann_eigenvalues_match_the_closed_form() {
    for &d in &[0.0, 0.3, 0.9, 0.99, 1.0, 1.01, 1.5, 3.0, 10.0] {
        let got = stability::eigenvalues(&hoffmann(d)).unwrap();
        let want = hoffmann_closed_form(d);
        for w in &want {
            let err = got
                .iter()
                .map(|g| (g - w).norm())
                .fold(f64::INFINITY, f64::min);
            eprintln!("D = {d}: closed form {w}, error {err:e}");
            assert!(
                err < 1e-9,
                "D = {d}: eigenvalue {w} missed by {err:e} (got {got:?})"
            );
        }
    }
}

/// The general (unstructured) Schur route on the same matrices: simple eigenvalues to
/// 1e-9; at the defective double eigenvalue D = 1 a general eigensolver can only reach
/// ~sqrt(eps) (measured 8.0e-9), so there it is checked against that bound, 2e-8. This is
/// why [`stability::eigenvalues`] solves undamped systems in half size.
#[test]
fn hoffmann_general_schur_route() {
    for &d in &[0.0, 0.3, 0.9, 0.99, 1.0, 1.01, 1.5, 3.0, 10.0] {
        let got = stability::eigenvalues_general(&hoffmann(d)).unwrap();
        let tol = if d == 1.0 { 2e-8 } else { 1e-9 };
        for w in &hoffmann_closed_form(d) {
            let err = got
                .iter()
                .map(|g| (g - w).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(err < tol, "D = {d}: eigenvalue {w} missed by {err:e}");
        }
    }
}

#[test]
fn hoffmann_flutters_beyond_d_1() {
    for &(d, unstable) in &[(0.5, false), (1.0, false), (1.2, true), (4.0, true)] {
        let e = stability::eigenvalues(&hoffmann(d)).unwrap();
        let (g, _, u, mech, _) = stability::classify(&e);
        assert_eq!(u, unstable, "D = {d}: growth {g}");
        if unstable {
            assert_eq!(mech, Some(stability::Mechanism::ModeCoupling));
            // s^2 = -2 - i sqrt(D - 1): growth rate Re sqrt(-2 + i sqrt(D - 1)).
            let want = Complex::new(-2.0, (d - 1.0f64).sqrt()).sqrt().re.abs();
            assert!((g - want).abs() < 1e-12, "D = {d}: growth {g} vs {want}");
        }
    }
}

// ---------------------------------------------------------------------------------------
// The 3-DOF pad at mu = 0: conservative, and its eigenfrequencies are what a run shows.

/// Records x, y, theta of the first body.
struct Pose(Vec<[f64; 3]>);

impl squeal::Observer for Pose {
    fn sample(&mut self, _t: f64, s: &[f64], _f: &[f64]) -> std::io::Result<()> {
        self.0.push([s[0], s[1], s[2]]);
        Ok(())
    }
}

fn scene_with(path: &str, over: &[(&str, f64)]) -> Scene {
    let src = std::fs::read_to_string(path).unwrap();
    let over: Vec<(String, f64)> = over.iter().map(|(k, v)| (k.to_string(), *v)).collect();
    Scene::parse_with(&src, Path::new(path), &over).unwrap()
}

#[test]
fn pad_at_mu_0_is_conservative_and_matches_a_perturbed_run() {
    for case in [
        "scenes/paper/case2.toml",
        "scenes/paper/case3.toml",
        "scenes/paper/case4.toml",
    ] {
        // Small perturbation about the frictionless equilibrium: 1 nm, 10 nrad. Small against
        // the smooth switch's width 1/sigma = 1 um, which matters in case 2, whose leading edge
        // rests exactly at its free length at mu = 0 (0.1 um gives a 2 % frequency shift
        // there). 0.2 s: FFT resolution 5 Hz.
        let t_end = 0.2;
        let scene = scene_with(
            case,
            &[
                ("friction.mu", 0.0),
                ("t_end", t_end),
                ("solver.output_dt", 1e-5),
                ("initial.perturbation.x", 1e-9),
                ("initial.perturbation.y", 1e-9),
                ("initial.perturbation.theta", 1e-8),
            ],
        );
        let an = stability::analyse(&scene.model).unwrap();
        assert_eq!(an.modes.len(), 3);
        for m in &an.modes {
            assert!(
                m.growth_rate.abs() <= an.growth_threshold,
                "{case}: mode at {} Hz has real part {}",
                m.frequency_hz,
                m.growth_rate
            );
        }
        assert!(!an.unstable);
        // The general Schur route agrees that the spectrum is (numerically) imaginary.
        let lin = stability::linearise(&scene.model, scene.model.friction).unwrap();
        for e in stability::eigenvalues_general(&lin.matrix).unwrap() {
            assert!(
                e.re.abs() <= an.growth_threshold,
                "{case}: general route {e}"
            );
        }
        let mut pose = Pose(Vec::new());
        squeal::simulate(&scene, squeal::Backend::Ode, &mut pose).unwrap();
        let dt = scene.solver.output_dt;
        let df = squeal::analysis::spectrum::resolution(pose.0.len(), dt);
        let mut peaks = Vec::new();
        for c in 0..3 {
            let x: Vec<f64> = pose.0.iter().map(|p| p[c]).collect();
            peaks.extend(squeal::analysis::spectrum::peaks(&x, dt, 3));
        }
        for m in &an.modes {
            let near = peaks
                .iter()
                .map(|p| (p.frequency_hz - m.frequency_hz).abs())
                .fold(f64::INFINITY, f64::min);
            eprintln!("{case}: eigenfrequency {:.3} Hz, nearest run peak off by {near:.3} Hz (resolution {df:.3} Hz)", m.frequency_hz);
            assert!(
                near <= df,
                "{case}: mode {} Hz: no spectral peak within {df} Hz",
                m.frequency_hz
            );
        }
    }
}

#[test]
fn case_4_has_a_weak_mode_coupling_instability() {
    let scene = Scene::load(Path::new("scenes/paper/case4.toml")).unwrap();
    let an = stability::analyse(&scene.model).unwrap();
    assert!(an.unstable);
    assert_eq!(an.mechanism, Some(stability::Mechanism::ModeCoupling));
    assert!(
        an.max_growth_rate > 5.0 && an.max_growth_rate < 15.0,
        "{}",
        an.max_growth_rate
    );
}

// ---------------------------------------------------------------------------------------
// Sweeps through the binary.

fn squeal(args: &[&str]) -> std::process::Output {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_squeal"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "squeal {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn tmp(name: &str) -> std::path::PathBuf {
    let p = std::env::temp_dir().join(format!("squeal-analysis-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&p);
    p
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn sweep_is_deterministic_across_jobs_and_shards() {
    let grid = [
        "--a1",
        "90:180:45",
        "--a2",
        "120:150:30",
        "--mu",
        "0.3,0.39",
    ];
    let one = tmp("jobs1");
    let two = tmp("jobs2");
    let s = |d: &Path, extra: &[&str]| {
        let mut a = vec!["sweep", "scenes/paper/case3.toml"];
        a.extend(grid);
        a.extend(extra);
        a.extend(["--out", d.to_str().unwrap()]);
        squeal(&a);
    };
    s(&one, &["--jobs", "1"]);
    s(&two, &["--jobs", "2"]);
    let csv1 = read(&one.join("sweep.csv"));
    assert_eq!(csv1, read(&two.join("sweep.csv")));
    assert_eq!(read(&one.join("sweep.json")), read(&two.join("sweep.json")));
    assert_eq!(String::from_utf8_lossy(&csv1).lines().count(), 1 + 12);
    let mut shard_dirs = Vec::new();
    for k in 1..=3 {
        let d = tmp(&format!("shard{k}"));
        s(&d, &["--jobs", "2", "--shard", &format!("{k}/3")]);
        shard_dirs.push(d);
    }
    let merged = tmp("merged");
    let mut a = vec!["merge"];
    // Given out of order on purpose.
    for k in [2, 0, 1] {
        a.push(shard_dirs[k].to_str().unwrap());
    }
    a.extend(["--out", merged.to_str().unwrap()]);
    squeal(&a);
    assert_eq!(csv1, read(&merged.join("sweep.csv")));
    assert_eq!(
        read(&one.join("sweep.json")),
        read(&merged.join("sweep.json"))
    );
    // A missing shard is refused.
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_squeal"))
        .args([
            "merge",
            shard_dirs[0].to_str().unwrap(),
            "--out",
            tmp("bad").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    for d in [one, two, merged].iter().chain(&shard_dirs) {
        let _ = std::fs::remove_dir_all(d);
    }
}

fn csv_rows(p: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(p).unwrap();
    let h = r.headers().unwrap().iter().map(String::from).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(String::from).collect())
        .collect();
    (h, rows)
}

#[test]
fn sweep_reproduces_the_paper_runs_exactly() {
    // One 7 x 7 sweep of the case-3 scene holds the angle pairs of cases 2, 3 and 4 (same
    // scene otherwise); case 1 differs in t_end, so it is a one-point sweep of its own scene.
    let sw = tmp("paper-sweep");
    squeal(&[
        "sweep",
        "scenes/paper/case3.toml",
        "--a1",
        "90:180:15",
        "--a2",
        "90:180:15",
        "--out",
        sw.to_str().unwrap(),
    ]);
    let sw1 = tmp("paper-sweep1");
    squeal(&[
        "sweep",
        "scenes/paper/case1.toml",
        "--a1",
        "90",
        "--a2",
        "180",
        "--out",
        sw1.to_str().unwrap(),
    ]);
    let (h, rows) = csv_rows(&sw.join("sweep.csv"));
    let (h1, rows1) = csv_rows(&sw1.join("sweep.csv"));
    assert_eq!(h, h1);
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    for (case, a1, a2) in [
        (1, 90.0, 180.0),
        (2, 180.0, 90.0),
        (3, 135.0, 135.0),
        (4, 150.0, 150.0),
    ] {
        let run = tmp(&format!("paper-run{case}"));
        squeal(&[
            "run",
            &format!("scenes/paper/case{case}.toml"),
            "--no-csv",
            "--out",
            run.to_str().unwrap(),
        ]);
        let sum: serde_json::Value =
            serde_json::from_slice(&read(&run.join("summary.json"))).unwrap();
        let pool = if case == 1 { &rows1 } else { &rows };
        let row = pool
            .iter()
            .find(|r| {
                r[col("support.a1_deg")].parse::<f64>().unwrap() == a1
                    && r[col("support.a2_deg")].parse::<f64>().unwrap() == a2
            })
            .unwrap_or_else(|| panic!("case {case}: no sweep row"));
        if case == 1 {
            // The run is fine; the linear analysis is not possible (no static equilibrium
            // with friction: the branch ends in a fold at mu = 0.0027, see docs/analysis.md).
            assert!(
                row[col("error")].starts_with("stability: static equilibrium not found"),
                "{}",
                row[col("error")]
            );
            assert_eq!(row[col("max_growth_rate")], "");
        } else {
            assert_eq!(row[col("error")], "", "case {case}");
        }
        for c in ["leading", "trailing"] {
            for s in ["mean", "pp", "min", "max", "in_contact"] {
                let want = sum["contacts"][c][s].as_f64().unwrap();
                let got: f64 = row[col(&format!("{c}.{s}"))].parse().unwrap();
                assert_eq!(got, want, "case {case}: {c}.{s}");
            }
            let want = sum["spectrum"][c]["dominant_hz"].as_f64().unwrap();
            let got: f64 = row[col(&format!("{c}.dominant_hz"))].parse().unwrap();
            assert_eq!(got, want, "case {case}: {c}.dominant_hz");
        }
        for s in ["both", "leading_only", "trailing_only", "none"] {
            let want = sum["states"][s].as_f64().unwrap();
            let got: f64 = row[col(&format!("pad.{s}"))].parse().unwrap();
            assert_eq!(got, want, "case {case}: state {s}");
        }
        let _ = std::fs::remove_dir_all(run);
    }
    for m in [
        "map-leading.loss.svg",
        "map-trailing.pp.svg",
        "map-max_growth_rate.svg",
    ] {
        assert_svg(&sw.join(m));
    }
    let _ = std::fs::remove_dir_all(sw);
    let _ = std::fs::remove_dir_all(sw1);
}

// ---------------------------------------------------------------------------------------
// Plots.

/// Well-formed enough: one <svg> root, every tag closed in order (no XML parser in the
/// dependency tree, so a tag-balance check).
fn assert_svg(p: &Path) -> String {
    let text = String::from_utf8(read(p)).unwrap();
    assert!(
        text.trim_start().starts_with("<svg"),
        "{}: no <svg> root",
        p.display()
    );
    assert!(
        text.trim_end().ends_with("</svg>"),
        "{}: not closed",
        p.display()
    );
    let mut stack: Vec<String> = Vec::new();
    let mut rest = text.as_str();
    while let Some(i) = rest.find('<') {
        let j = rest[i..].find('>').expect("unterminated tag") + i;
        let tag = &rest[i + 1..j];
        if let Some(name) = tag.strip_prefix('/') {
            assert_eq!(
                stack.pop().as_deref(),
                Some(name.trim()),
                "{}: mismatched </{name}>",
                p.display()
            );
        } else if !tag.ends_with('/') && !tag.starts_with('?') && !tag.starts_with('!') {
            stack.push(tag.split_whitespace().next().unwrap().to_string());
        }
        rest = &rest[j + 1..];
    }
    assert!(stack.is_empty(), "{}: unclosed {stack:?}", p.display());
    assert!(text.contains("<text"), "{}: no text (font)", p.display());
    text
}
