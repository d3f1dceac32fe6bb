//! Hopf points and coupling onsets located as roots (issue 21 items 2, 5, 6): the first
//! Lyapunov coefficient on fields with known answers, the undamped case-4 coupling from
//! `stability --mu` and `bifurcation` on two grids against an independent root of the
//! characteristic polynomial's discriminant, the damped case-4 Hopf point against the
//! independent figure, a coupling between grid points, and the Hopf curve over the contact
//! damping (the destabilisation paradox).

mod common;

use nalgebra::{Complex, DMatrix};
use squeal::analysis::bifurcation::hopf::first_lyapunov_with;
use squeal::analysis::bifurcation::hopf_curve::{curve, CurveProblem};
use squeal::analysis::bifurcation::{self, diagram, equilibrium_at, Problem};
use squeal::analysis::stability::{self, OnsetKind};
use squeal::laws::Friction;
use std::process::Command;

fn model(scene: &str) -> squeal::Model {
    squeal::Scene::load(&common::scene_path(scene)).unwrap().model
}

fn problem(scene: &str, key: &str, values: &str) -> Problem {
    let path = common::scene_path(scene);
    Problem {
        src: std::fs::read_to_string(&path).unwrap(),
        path,
        key: key.into(),
        values: squeal::analysis::sweep::parse_values(values).unwrap(),
    }
}

/// The planar field x' = -w y + f(x, y), y' = w x + g(x, y) at the origin.
fn planar(w: f64, f: impl Fn(f64, f64) -> f64 + Copy, g: impl Fn(f64, f64) -> f64 + Copy) -> f64 {
    let field = (2, move |x: &[f64], out: &mut [f64]| {
        out[0] = -w * x[1] + f(x[0], x[1]);
        out[1] = w * x[0] + g(x[0], x[1]);
    });
    let a = DMatrix::from_row_slice(2, 2, &[0.0, -w, w, 0.0]);
    first_lyapunov_with(&field, &a, Complex::new(0.0, w), 1e-3).unwrap()
}

/// The normal form with cubic coefficient l: x' = -w y + l r^2 x, y' = w x + l r^2 y. With
/// <q, q> = 1, q = (1, -i)/sqrt(2): C(q, q, conj q) = 4 l q, so l1 = 2 l / w.
#[test]
fn the_lyapunov_coefficient_of_the_normal_form_is_2_l_over_omega() {
    for (w, l) in [(1.0, -1.0), (3.0, 0.5), (6000.0, 2.0e3)] {
        let l1 = planar(
            w,
            |x, y| l * (x * x + y * y) * x,
            |x, y| l * (x * x + y * y) * y,
        );
        let want = 2.0 * l / w;
        assert!((l1 - want).abs() < 1e-7 * want.abs(), "w {w} l {l}: {l1} vs {want}");
    }
}

/// Quadratic and cubic terms against the Guckenheimer-Holmes formula (Nonlinear
/// Oscillations, eq. 3.4.11): a = [f_xxx + f_xyy + g_xxy + g_yyy] / 16 + [f_xy (f_xx + f_yy)
/// - g_xy (g_xx + g_yy) - f_xx g_xx + f_yy g_yy] / (16 w), and with the normalisation above
/// l1 = 2 a / w. The quadratic terms exercise the A^-1 and (2 i w - A)^-1 terms.
#[test]
fn the_lyapunov_coefficient_agrees_with_the_guckenheimer_holmes_formula() {
    let w = 2.0;
    let f = |x: f64, y: f64| {
        0.7 * x * x - 1.1 * x * y + 0.3 * y * y + 0.2 * x * x * x - 0.4 * x * y * y
    };
    let g = |x: f64, y: f64| {
        -0.5 * x * x + 0.9 * x * y + 0.6 * y * y + 0.8 * x * x * y + 0.1 * y * y * y
    };
    let (fxx, fxy, fyy, fxxx, fxyy) = (1.4, -1.1, 0.6, 1.2, -0.8);
    let (gxx, gxy, gyy, gxxy, gyyy) = (-1.0, 0.9, 1.2, 1.6, 0.6);
    let a = (fxxx + fxyy + gxxy + gyyy) / 16.0
        + (fxy * (fxx + fyy) - gxy * (gxx + gyy) - fxx * gxx + fyy * gyy) / (16.0 * w);
    let l1 = planar(w, f, g);
    assert!((l1 - 2.0 * a / w).abs() < 1e-6, "{l1} vs {}", 2.0 * a / w);
    assert!(a.abs() > 0.05, "the test field is not degenerate: a = {a}");
}

/// The linearisation (exact Jacobian) at mu (Coulomb) of `m`.
fn lin(m: &squeal::Model, mu: f64) -> stability::Linearisation {
    stability::linearise(m, Friction::Coulomb { mu }).unwrap()
}

/// The sign of the discriminant of det(kappa I - K) for a 3x3 K: > 0 three distinct real
/// eigenvalues (stable, undamped), < 0 a complex pair (coupled). Independent of the
/// eigenvalue solver and of the pair tracking.
fn cubic_discriminant(m: &squeal::Model, mu: f64) -> f64 {
    let a = lin(m, mu).matrix;
    assert_eq!(a.nrows(), 6);
    let k = a.view((3, 0), (3, 3)).clone_owned();
    // Scale to O(1) for the polynomial.
    let s = k.amax();
    let k = k / s;
    let tr = k.trace();
    let m2 = k[(0, 0)] * k[(1, 1)] - k[(0, 1)] * k[(1, 0)] + k[(0, 0)] * k[(2, 2)]
        - k[(0, 2)] * k[(2, 0)]
        + k[(1, 1)] * k[(2, 2)]
        - k[(1, 2)] * k[(2, 1)];
    let det = k.determinant();
    // kappa^3 + b kappa^2 + c kappa + d with b = -tr, c = m2, d = -det.
    let (b, c, d) = (-tr, m2, -det);
    18.0 * b * c * d - 4.0 * b * b * b * d + b * b * c * c - 4.0 * c * c * c - 27.0 * d * d
}

fn discriminant_root(m: &squeal::Model, lo: f64, hi: f64) -> f64 {
    common::bisect(|mu| cubic_discriminant(m, mu) > 0.0, lo, hi, 1e-13)
}

/// Undamped case 4: `stability --mu` (the loci's onset) and `bifurcation` (its Hopf point)
/// on the grids 0:0.3:0.02 and 0.05:0.25:0.013 give the same onset within their printed
/// bounds, which agree with an independent bisection on the cubic discriminant and with the
/// issue's independent figure (0.116777 + 7e-6). The issue asks for agreement to 1e-9: that
/// needs the exact Jacobian (with the difference Jacobian the roots scatter by ~1e-8, inside
/// their bounds of ~1e-6); the assertion tightens to 1e-9 by itself as the bounds shrink.
#[test]
fn undamped_case4_onset_is_the_same_from_stability_and_bifurcation_on_two_grids() {
    let m = model("paper/case4.toml");
    let mut found = Vec::new();
    for grid in ["0:0.3:0.02", "0.05:0.25:0.013"] {
        let mus = squeal::analysis::sweep::parse_values(grid).unwrap();
        let l = stability::loci(&m, &mus);
        let on = l.onset.as_ref().expect("an onset");
        assert_eq!(on.kind, OnsetKind::Coupling);
        found.push((format!("stability --mu {grid}"), on.critical_mu, on.mu_tolerance));
        let d = diagram(&problem("paper/case4.toml", "friction.mu", grid), 2).unwrap();
        assert_eq!(d.hopf.len(), 1, "{grid}: {:?}", d.hopf);
        let h = &d.hopf[0];
        assert_eq!(h.kind, OnsetKind::Coupling);
        assert_eq!(h.unstable_for, "increasing");
        assert!(h.first_lyapunov.is_none(), "no l1 at a coupling");
        found.push((format!("bifurcation {grid}"), h.param, h.param_tolerance));
    }
    let independent = discriminant_root(&m, 0.11, 0.12);
    for (what, mu, tol) in &found {
        eprintln!("{what}: {mu:.12} +- {tol:.2e} (discriminant bisection {independent:.12})");
        assert!(*tol < 1e-5, "{what}: bound {tol}");
        assert!((mu - independent).abs() <= tol + 1e-12, "{what}: {mu} vs {independent}");
        assert!((mu - 0.116784).abs() < 1e-6, "{what}: {mu} vs the issue's 0.116784");
        for (w2, mu2, tol2) in &found {
            assert!(
                (mu - mu2).abs() <= (tol + tol2).max(1e-9),
                "{what} {mu} vs {w2} {mu2}"
            );
        }
    }
}

/// `stability --mu 0:100:10` on case 4 steps over the coupling (only mu = 0 has an
/// equilibrium; it is lost near 1.533): the refinement between grid points finds it, at
/// the onset of a fine grid within the bounds.
#[test]
fn a_coupling_between_grid_points_is_found() {
    let m = model("paper/case4.toml");
    let coarse = stability::loci(&m, &squeal::analysis::sweep::parse_values("0:100:10").unwrap());
    let fine = stability::loci(&m, &squeal::analysis::sweep::parse_values("0:0.3:0.01").unwrap());
    let (c, f) = (coarse.onset.expect("onset found"), fine.onset.unwrap());
    assert!(c.between_grid_points);
    assert!(!f.between_grid_points);
    assert!(
        (c.critical_mu - f.critical_mu).abs() <= c.mu_tolerance + f.mu_tolerance,
        "{} vs {}",
        c.critical_mu,
        f.critical_mu
    );
    for ch in &coarse.changes {
        eprintln!("{ch:?}");
    }
    for u in &coarse.unresolved {
        eprintln!("{u:?}");
    }
    // The equilibrium restabilises and couples again below the fold (checked on a 0.01 grid:
    // stable again at 1.35, unstable at 1.51).
    assert!(coarse.changes.len() >= 3, "{:?}", coarse.changes);
    assert_eq!(coarse.changes[1].becomes, "stable");
}

/// Case 4 with 30 N s/m contact dashpots: the Hopf point (a simple crossing) from two
/// brackets agrees with the independent 0.2072282 +- 2e-9 within its bound, and the first
/// Lyapunov coefficient is positive (subcritical, as the cycle branch turns back).
#[test]
fn the_damped_case4_hopf_point_and_its_criticality() {
    let p = problem("cycle/case4-c30.toml", "friction.mu", "0.1:0.69:0.01");
    let mut got = Vec::new();
    let mut lyap = Vec::new();
    for (a, b) in [(0.20, 0.21), (0.15, 0.25), (0.1, 0.4)] {
        let (h, _) =
            bifurcation::locate_hopf(&p, &equilibrium_at(&p, a), &equilibrium_at(&p, b)).unwrap();
        eprintln!(
            "[{a}, {b}]: mu {:.12} +- {:.2e} (bracket {:.1e}), {} Hz, l1 {:?} +- {:?}, {}",
            h.param,
            h.param_tolerance,
            h.param_bracket,
            h.frequency_hz,
            h.first_lyapunov,
            h.first_lyapunov_error,
            h.criticality
        );
        assert_eq!(h.kind, OnsetKind::Crossing);
        assert_eq!(h.unstable_for, "increasing");
        assert!(
            (h.param - 0.2072282).abs() <= h.param_tolerance + 2e-9 + 5e-8,
            "{} +- {} vs 0.2072282",
            h.param,
            h.param_tolerance
        );
        let l1 = h.first_lyapunov.unwrap();
        assert!(l1 > h.first_lyapunov_error.unwrap(), "l1 {l1}");
        assert_eq!(h.criticality, "subcritical");
        got.push((h.param, h.param_tolerance));
        lyap.push((l1, h.first_lyapunov_error.unwrap()));
    }
    for (m1, t1) in &got {
        for (m2, t2) in &got {
            assert!((m1 - m2).abs() <= t1 + t2, "{m1} vs {m2}");
        }
    }
    // The exact forms give the same l1 from every bracket, within their bounds.
    for (l1, e1) in &lyap {
        for (l2, e2) in &lyap {
            assert!((l1 - l2).abs() <= e1 + e2, "l1 {l1} +- {e1} vs {l2} +- {e2}");
        }
    }
}

/// The exact first Lyapunov coefficient (hyper-dual forms) against central differences of
/// the model's field at the damped case-4 Hopf point: within the differences' own error
/// estimate |l1(h) - l1(2h)|, which is the larger.
#[test]
fn the_exact_lyapunov_coefficient_matches_central_differences() {
    use squeal::analysis::bifurcation::hopf::{first_lyapunov, first_lyapunov_by_differences};
    let path = common::scene_path("cycle/case4-c30.toml");
    let src = std::fs::read_to_string(&path).unwrap();
    let scene = squeal::Scene::parse_with(&src, &path, &[("friction.mu".into(), 0.2072282108890)]).unwrap();
    let lin = stability::linearise(&scene.model, scene.model.friction).unwrap();
    let target = Complex::new(0.0, 2.0 * std::f64::consts::PI * 972.79);
    let s = stability::eigenvalues(&lin.matrix)
        .unwrap()
        .into_iter()
        .min_by(|a, b| (a - target).norm().total_cmp(&(b - target).norm()))
        .unwrap();
    let exact = first_lyapunov(&scene.model, &lin, s).unwrap();
    let fd = first_lyapunov_by_differences(&scene.model, &lin, s).unwrap();
    eprintln!("exact {} +- {:.1e}, differences {} +- {:.1e}", exact.value, exact.error, fd.value, fd.error);
    assert!(exact.error < 1e-3 * fd.error, "{exact:?} vs {fd:?}");
    assert!((exact.value - fd.value).abs() <= fd.error + exact.error, "{exact:?} vs {fd:?}");
}

/// The diagram's Hopf entry cross-checks l1's sign against the branch direction.
#[test]
fn the_lyapunov_criticality_agrees_with_the_branch_direction() {
    let d = diagram(&problem("cycle/case4-c30.toml", "friction.mu", "0.15:0.45:0.05"), 2).unwrap();
    let h = &d.hopf[0];
    eprintln!("{h:?}");
    assert_eq!(h.criticality, "subcritical");
    if h.branch_criticality != "undetermined" {
        assert_eq!(h.criticality_agrees, Some(true), "{h:?}");
    }
}

/// The Hopf curve of case 4 in mu against the contact damping: at c = 0 the undamped
/// coupling onset; for c > 0 a damped crossing far below it (near mu = 0.03 at c = 0.01: the
/// destabilisation paradox), rising with c; at c = 30 the case4-c30 Hopf point.
#[test]
fn the_hopf_curve_over_the_contact_damping_shows_the_destabilisation_paradox() {
    let path = common::scene_path("paper/case4.toml");
    let p = CurveProblem {
        src: std::fs::read_to_string(&path).unwrap(),
        path,
        key: "contact.c".into(),
        values: vec![0.0, 0.01, 0.1, 1.0, 10.0, 30.0, 60.0],
        free: "friction.mu".into(),
        free_start: 0.39,
    };
    let c = curve(&p);
    for q in &c.points {
        eprintln!("{q:?}");
    }
    assert_eq!(c.end, "completed");
    assert_eq!(c.points.len(), 7);
    let undamped = &c.points[0];
    assert_eq!(undamped.kind, OnsetKind::Coupling);
    assert!((undamped.free - 0.116784).abs() < 1e-6, "{}", undamped.free);
    let small = &c.points[1];
    assert_eq!(small.kind, OnsetKind::Crossing);
    assert!(small.free > 0.01 && small.free < 0.06, "c = 0.01: mu {}", small.free);
    assert!(small.free < 0.5 * undamped.free);
    assert_eq!(c.kind_changes.len(), 1);
    let c30 = &c.points[5];
    assert!((c30.free - 0.2072282).abs() <= c30.free_tolerance + 5e-8, "{}", c30.free);
    for q in &c.points[1..] {
        assert_eq!(q.kind, OnsetKind::Crossing);
        assert_eq!(q.unstable_for, "increasing");
        assert!(q.first_lyapunov.is_some());
    }
}

#[test]
fn the_hopf_curve_command_writes_its_files_and_refuses_bad_keys() {
    let bin = env!("CARGO_BIN_EXE_squeal");
    let scene = common::scene_path("paper/case4.toml");
    let dir = std::env::temp_dir().join(format!("squeal-hopf-curve-{}", std::process::id()));
    let o = Command::new(bin)
        .args(["hopf-curve", scene.to_str().unwrap(), "--param", "contact.c=0,0.01,30"])
        .args(["--free", "friction.mu", "--out", dir.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(dir.join("hopf_curve.csv")).unwrap();
    assert!(csv.starts_with("contact.c,friction.mu,frequency_hz,first_lyapunov,"), "{csv}");
    assert_eq!(csv.lines().count(), 4, "{csv}");
    let json = std::fs::read_to_string(dir.join("hopf_curve.json")).unwrap();
    for text in [&csv, &json] {
        assert!(!text.contains("NaN") && !text.contains("null") && !text.contains("inf"));
    }
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["end"], "completed");
    assert!(v["kind_changes"][0]["note"].as_str().unwrap().contains("destabilisation paradox"));
    let svg = std::fs::read_to_string(dir.join("hopf_curve.svg")).unwrap();
    assert!(svg.starts_with("<svg"));
    std::fs::remove_dir_all(&dir).ok();
    for args in [
        ["--param", "contact.cc=0:1:1", "--free", "friction.mu"],
        ["--param", "contact.c=0:1:1", "--free", "friction.muu"],
        ["--param", "contact.c", "--free", "friction.mu"],
        ["--param", "contact.c=0:1:1", "--free", "contact.c"],
    ] {
        let o = Command::new(bin)
            .args(["hopf-curve", scene.to_str().unwrap()])
            .args(args)
            .args(["--out", dir.to_str().unwrap()])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}
