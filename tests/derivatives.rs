//! Exact derivatives (mechanics::System::jacobian and friends) against independent
//! Richardson-extrapolated central differences of the f64 right-hand side, on every bundled
//! scene (scenes/**/*.toml), at the start state and at a moving state near it.

use num_dual::{Dual64, HyperDual64};
use squeal::laws::{ContactKinematics, ContactLaw, Friction};
use squeal::mechanics::{set_param, statics, Exactness, Param, System};
use squeal::model::{CustomLaw, Law, Model, BODY_DOF};
use squeal::Scene;
use std::path::{Path, PathBuf};

/// Every bundled scene file, sorted.
fn scenes() -> Vec<PathBuf> {
    fn walk(d: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|x| x == "toml") {
                out.push(p);
            }
        }
    }
    let mut out = Vec::new();
    walk(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes"), &mut out);
    out.sort();
    assert!(out.len() >= 16, "{} scenes", out.len());
    out
}

/// Hard switches as the gaps at `y` decide them.
fn engaged(sys: &System, y: &[f64]) -> Vec<bool> {
    let mut gaps = vec![None; sys.model().contacts.len()];
    sys.contact_gaps(y, &mut gaps);
    gaps.iter().map(|g| g.is_none_or(|g| g < 0.0)).collect()
}

/// The start state, and the same moving: small velocities of every body (slip stays on the
/// side it is on: 1 % of the disc speed at most).
fn states(model: &Model) -> Vec<Vec<f64>> {
    let y0 = statics::initial_state(model).unwrap();
    let mut y1 = y0.clone();
    let v = 0.01 * model.disc_speed.abs().max(1e-3);
    for b in 0..model.bodies.len() {
        let o = BODY_DOF * b;
        y1[o + 3] -= 0.7 * v;
        y1[o + 4] += 0.3 * v;
        if !model.bodies[b].locked_rotation {
            y1[o + 5] += 2.0 * v;
        }
    }
    vec![y0, y1]
}

/// Richardson-extrapolated central difference (steps h, h/2; O(h^4)) of `f` at `x`.
fn richardson(f: impl Fn(f64) -> Vec<f64>, x: f64, h: f64) -> Vec<f64> {
    let d = |h: f64| -> Vec<f64> {
        let (p, m) = (f(x + h), f(x - h));
        p.iter().zip(&m).map(|(a, b)| (a - b) / (2.0 * h)).collect()
    };
    let (a, b) = (d(h), d(0.5 * h));
    a.iter().zip(&b).map(|(a, b)| (4.0 * b - a) / 3.0).collect()
}

/// Steps: positions 1e-8 m, angles 1e-7 rad, velocities 1e-5 m/s (the smooth switch varies
/// over 1 um; truncation after extrapolation ~ (h / 1 um)^4, rounding ~1e-12).
fn step(i: usize) -> f64 {
    match i % BODY_DOF {
        0 | 1 => 1e-8,
        2 => 1e-7,
        _ => 1e-5,
    }
}

/// Largest row-relative difference between `a` and `b` (rows scaled by `a`'s largest entry).
fn row_rel(a: &nalgebra::DMatrix<f64>, b: &nalgebra::DMatrix<f64>) -> f64 {
    let mut worst: f64 = 0.0;
    for r in 0..a.nrows() {
        let scale = (0..a.ncols()).map(|c| a[(r, c)].abs()).fold(0.0, f64::max);
        if scale == 0.0 {
            assert!((0..a.ncols()).all(|c| b[(r, c)].abs() < 1e-9), "row {r}");
            continue;
        }
        for c in 0..a.ncols() {
            worst = worst.max((a[(r, c)] - b[(r, c)]).abs() / scale);
        }
    }
    worst
}

/// Relative agreement the exact Jacobian must show with the Richardson differences: the
/// differences' own error is ~1e-9 (measured worst below ~1e-8 on the bundled scenes).
const JACOBIAN_REL: f64 = 1e-6;

#[test]
fn the_exact_jacobian_matches_richardson_differences_on_every_bundled_scene() {
    let mut report = Vec::new();
    for path in scenes() {
        let scene = Scene::load(&path).unwrap();
        let model = &scene.model;
        let sys = System::new(model);
        assert_eq!(sys.exactness(), Exactness::Exact, "{}", path.display());
        for y in states(model) {
            let e = engaged(&sys, &y);
            let n = y.len();
            let j = sys.jacobian(&y, &e);
            let mut fd = nalgebra::DMatrix::zeros(n, n);
            for c in 0..n {
                let col = richardson(
                    |x| {
                        let mut yy = y.clone();
                        yy[c] = x;
                        let mut dy = vec![0.0; n];
                        sys.derivative(&yy, &e, &mut dy);
                        dy
                    },
                    y[c],
                    step(c),
                );
                for r in 0..n {
                    fd[(r, c)] = col[r];
                }
            }
            let rel = row_rel(&j, &fd);
            report.push(format!("{}: {rel:.1e}", path.display()));
            assert!(rel < JACOBIAN_REL, "{}: {rel:e}\n{j}\n{fd}", path.display());
            // The kinematic rows are exact: identity on the velocities.
            for b in 0..model.bodies.len() {
                for k in 0..3 {
                    let r = BODY_DOF * b + k;
                    for c in 0..n {
                        assert_eq!(j[(r, c)], if c == r + 3 { 1.0 } else { 0.0 });
                    }
                }
            }
        }
    }
    eprintln!("{}", report.join("\n"));
}

#[test]
fn the_dual_evaluation_has_the_f64_right_hand_side_as_its_value() {
    for path in scenes() {
        let scene = Scene::load(&path).unwrap();
        let sys = System::new(&scene.model);
        for y in states(&scene.model) {
            let e = engaged(&sys, &y);
            let mut want = vec![0.0; y.len()];
            sys.derivative(&y, &e, &mut want);
            let yd: Vec<Dual64> = y.iter().map(|&v| Dual64::from(v)).collect();
            let mut got = vec![Dual64::from(0.0); y.len()];
            sys.derivative_dual(&yd, &e, &mut got);
            let scale = want.iter().fold(1.0_f64, |m, v| m.max(v.abs()));
            for (g, w) in got.iter().zip(&want) {
                assert!(
                    (g.re - w).abs() <= 1e-12 * scale,
                    "{}: {} vs {w}",
                    path.display(),
                    g.re
                );
            }
        }
    }
}

#[test]
fn parameter_derivatives_match_richardson_differences_on_every_bundled_scene() {
    let mut checked = 0;
    for path in scenes() {
        let scene = Scene::load(&path).unwrap();
        let model = &scene.model;
        let sys = System::new(model);
        // Rayleigh's C is fixed at the start state (its dependence on the other numbers
        // through K is not differentiated): compare at rest, where C v = 0.
        let ys = states(model);
        let y = if model.rayleigh.is_some() { &ys[0] } else { &ys[1] };
        let e = engaged(&sys, y);
        for p in sys.params() {
            let v = sys.param_value(p).unwrap();
            let exact = sys.param_derivative(y, &e, p).unwrap();
            let h = 1e-6 * v.abs().max(1e-3);
            let fd = richardson(
                |x| {
                    let mut m = model.clone();
                    assert!(set_param(&mut m, p, x), "{p:?}");
                    let s = System::new(&m);
                    let mut dy = vec![0.0; y.len()];
                    s.derivative(y, &e, &mut dy);
                    dy
                },
                v,
                h,
            );
            let mut dy = vec![0.0; y.len()];
            sys.derivative(y, &e, &mut dy);
            // Scale: the right-hand side's own size per unit relative change of p.
            let scale = dy.iter().fold(0.0_f64, |m, x| m.max(x.abs())) / v.abs().max(1e-3);
            for (a, b) in exact.iter().zip(&fd) {
                assert!(
                    (a - b).abs() <= 1e-6 * scale.max(a.abs()) + 1e-9,
                    "{} {p:?}: exact {a:e} vs differences {b:e}",
                    path.display()
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 200, "{checked} parameters");
}

#[test]
fn the_jacobian_parameter_derivative_and_the_second_derivative_match_differences() {
    let scene = Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/cycle/case4-c30.toml"))
        .unwrap();
    let model = &scene.model;
    let sys = System::new(model);
    let y = &states(model)[1];
    let e = engaged(&sys, y);
    let n = y.len();
    for p in [Param::ContactK(0), Param::Friction(squeal::laws::FrictionNumber::Mu), Param::ContactC(1)] {
        let v = sys.param_value(p).unwrap();
        let exact = sys.jacobian_param(y, &e, p).unwrap();
        let fd = richardson(
            |x| {
                let mut m = model.clone();
                set_param(&mut m, p, x);
                System::new(&m).jacobian(y, &e).iter().copied().collect()
            },
            v,
            1e-5 * v.abs(),
        );
        let fd = nalgebra::DMatrix::from_column_slice(n, n, &fd);
        let rel = row_rel(&exact, &fd);
        assert!(rel < 1e-6, "{p:?}: {rel:e}");
    }
    // B(u, w) = d^2 f / dy^2 [u, w] with a hyper-dual, against a difference of J w along u.
    let u: Vec<f64> = (0..n).map(|i| [1e-3, -2e-3, 1e-2, 0.5, -0.3, 20.0][i % 6]).collect();
    let w: Vec<f64> = (0..n).map(|i| [2e-3, 1e-3, -1e-2, -0.2, 0.4, 10.0][i % 6]).collect();
    let yd: Vec<HyperDual64> = (0..n).map(|i| HyperDual64::new(y[i], u[i], w[i], 0.0)).collect();
    let mut out = vec![HyperDual64::from(0.0); n];
    sys.derivative_dual(&yd, &e, &mut out);
    let jw = |t: f64| {
        let yt: Vec<f64> = (0..n).map(|i| y[i] + t * u[i]).collect();
        let j = sys.jacobian(&yt, &e);
        (0..n).map(|r| (0..n).map(|c| j[(r, c)] * w[c]).sum()).collect::<Vec<f64>>()
    };
    let fd = richardson(jw, 0.0, 1e-5);
    let scale = fd.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    assert!(scale > 0.0);
    for (a, b) in out.iter().zip(&fd) {
        assert!((a.eps1eps2 - b).abs() <= 1e-6 * scale, "{} vs {b}", a.eps1eps2);
    }
}

/// A stiffening contact with Stribeck-like friction, f64-only (no partials given).
#[derive(Debug)]
struct Cubic {
    exact: bool,
}

impl Cubic {
    fn f(k: &ContactKinematics) -> (f64, f64) {
        let x = (5e-3 - k.l).max(0.0);
        let n = 1e7 * x + 1e11 * x * x * x - 5.0 * k.dl_dt;
        (n, (0.3 + 0.1 * (-k.v_slip / 2.0).exp()) * n)
    }
}

impl ContactLaw for Cubic {
    fn forces(&self, k: &ContactKinematics) -> (f64, f64) {
        Cubic::f(k)
    }
    fn partials(&self, k: &ContactKinematics, _e: bool) -> Option<[[f64; 3]; 2]> {
        if !self.exact {
            return None;
        }
        let x = (5e-3 - k.l).max(0.0);
        let dn = [-(1e7 + 3e11 * x * x), -5.0, 0.0];
        let (n, _) = Cubic::f(k);
        let mu = 0.3 + 0.1 * (-k.v_slip / 2.0).exp();
        let dmu = -0.05 * (-k.v_slip / 2.0).exp();
        Some([dn, [mu * dn[0], mu * dn[1], dmu * n]])
    }
}

#[test]
fn a_custom_law_is_exact_with_partials_and_estimated_without() {
    let base = Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper/case3.toml"))
        .unwrap()
        .model;
    let y = &states(&base)[1];
    let mut jacobians = Vec::new();
    for exact in [true, false] {
        let mut model = base.clone();
        let law = CustomLaw::new(Cubic { exact });
        model.contacts.iter_mut().for_each(|c| c.law = Law::Custom(law.clone()));
        let sys = System::new(&model);
        assert_eq!(
            sys.exactness(),
            if exact { Exactness::FirstOrder } else { Exactness::Estimated }
        );
        let e = engaged(&sys, y);
        let j = sys.jacobian(y, &e);
        let err = sys.jacobian_error(y, &e);
        if exact {
            assert!(err.iter().all(|&x| x == 0.0));
        } else {
            assert!(err.iter().any(|&x| x > 0.0));
        }
        jacobians.push((j, err));
    }
    // The Richardson Jacobian is within its own error estimate (x 10) of the exact one.
    let (exact, _) = &jacobians[0];
    let (approx, err) = &jacobians[1];
    let rel = row_rel(exact, approx);
    assert!(rel < 1e-6, "{rel:e}");
    for i in 0..exact.len() {
        let d = (exact[i] - approx[i]).abs();
        assert!(d <= 10.0 * err[i] + 1e-12 * exact.amax(), "{i}: {d:e} vs estimate {:e}", err[i]);
    }
    let _ = Friction::Coulomb { mu: 0.0 };
}

#[test]
fn coulomb_gives_the_one_sided_derivative_and_stribeck_its_slope() {
    let c = Friction::Coulomb { mu: 0.4 };
    assert_eq!(c.slope(2.0), Some((0.4, 0.0)));
    assert_eq!(c.slope(-2.0), Some((-0.4, 0.0)));
    assert_eq!(c.slope(0.0), None);
    let s = Friction::Stribeck {
        mu_static: 0.5,
        mu_kinetic: 0.3,
        v_stribeck: 2.0,
    };
    let (mu, dmu) = s.slope(1.0).unwrap();
    let e = (-0.5_f64).exp();
    assert!((mu - (0.3 + 0.2 * e)).abs() < 1e-15);
    assert!((dmu + 0.1 * e).abs() < 1e-15, "{dmu}");
    let r = Friction::Regularised { mu: 0.4, v_reg: 0.1 };
    let (mu0, d0) = r.slope(0.0).unwrap();
    assert_eq!(mu0, 0.0);
    assert!((d0 - 4.0).abs() < 1e-14);
}
