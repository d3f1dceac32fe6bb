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

// ---------------------------------------------------------------------------------------
// `stability` on the exact Jacobian: bounds, verdicts, refusals, mechanisms.

use squeal::analysis::stability::{self, Mechanism, StabilityError, Verdict};

fn scene_with(rel: &str, overrides: &[(&str, f64)]) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(rel);
    let src = std::fs::read_to_string(&path).unwrap();
    let ov: Vec<(String, f64)> = overrides.iter().map(|(k, v)| (k.to_string(), *v)).collect();
    Scene::parse_with(&src, &path, &ov).unwrap()
}

/// The reduced Jacobian of `lin` by Richardson differences of the f64 right-hand side.
fn richardson_reduced(model: &Model, lin: &stability::Linearisation) -> nalgebra::DMatrix<f64> {
    let sys = System::with_friction(model, model.friction);
    let e = engaged(&sys, &lin.state);
    let n = lin.coords.len();
    let idx = |j: usize| {
        let (b, k) = lin.coords[j % n];
        BODY_DOF * b + k + if j >= n { 3 } else { 0 }
    };
    let mut a = nalgebra::DMatrix::zeros(2 * n, 2 * n);
    for c in 0..2 * n {
        let col = richardson(
            |x| {
                let mut y = lin.state.clone();
                y[idx(c)] = x;
                let mut dy = vec![0.0; y.len()];
                sys.derivative(&y, &e, &mut dy);
                dy
            },
            lin.state[idx(c)],
            step(idx(c)) * 10.0,
        );
        for r in 0..2 * n {
            a[(r, c)] = col[idx(r)];
        }
    }
    a
}

#[test]
fn case4_growth_rate_is_the_exact_jacobians_and_within_its_bound() {
    let scene = scene_with("paper/case4.toml", &[]);
    let an = stability::analyse(&scene.model).unwrap();
    assert_eq!(an.verdict, Verdict::Unstable);
    assert_eq!(an.mechanism, Some(Mechanism::ModeCoupling));
    let lin = stability::linearise(&scene.model, scene.model.friction).unwrap();
    let fd = richardson_reduced(&scene.model, &lin);
    let g_fd = stability::eigenvalues_general(&fd)
        .unwrap()
        .iter()
        .map(|e| e.re)
        .fold(f64::MIN, f64::max);
    let (g, b) = (an.max_growth_rate, an.growth_threshold);
    eprintln!("case 4: growth {g} +- {b:e}; Richardson Jacobian {g_fd}; old FD 8.694967");
    assert!(b > 0.0 && b < 1e-6, "bound {b:e}");
    assert!((g - g_fd).abs() < 1e-5, "{g} vs {g_fd}");
    // The independent exact figure: 1.4e-4 1/s below the finite-difference 8.69497.
    assert!((g - (8.694967 - 1.4e-4)).abs() < 2e-5, "{g}");
}

#[test]
fn verdicts_just_either_side_of_the_onsets() {
    // Undamped case 4 couples at mu = 0.116784: neutral below, unstable above.
    let below = scene_with("paper/case4.toml", &[("friction.mu", 0.1165)]);
    let an = stability::analyse(&below.model).unwrap();
    assert_eq!(an.verdict, Verdict::Neutral, "{:?}", an.verdict_reason);
    assert!(!an.unstable && an.max_growth_rate == 0.0);
    let above = scene_with("paper/case4.toml", &[("friction.mu", 0.1170)]);
    let an = stability::analyse(&above.model).unwrap();
    assert_eq!(an.verdict, Verdict::Unstable);
    assert!(an.max_growth_rate > an.growth_threshold);
    // The damped case-4 (Hopf near mu = 0.20723): stable below, unstable above, each bound
    // far below the growth rate.
    for (mu, want) in [(0.2070, Verdict::Stable), (0.2075, Verdict::Unstable)] {
        let s = scene_with("cycle/case4-c30.toml", &[("friction.mu", mu)]);
        let an = stability::analyse(&s.model).unwrap();
        assert_eq!(an.verdict, want, "mu {mu}: {:?}", an.verdict_reason);
        assert!(an.growth_threshold < 1e-3 * an.max_growth_rate.abs(), "mu {mu}");
        assert!(an.modes.iter().all(|m| m.growth_bound.is_some()));
    }
    let s = scene_with("damping/case4-contact-damped.toml", &[]);
    let an = stability::analyse(&s.model).unwrap();
    assert_eq!(an.verdict, Verdict::Stable);
}

#[test]
fn zero_slip_is_refused_not_judged() {
    for v in [0.0, 1e-9, -1e-7] {
        let s = scene_with("paper/case3.toml", &[("disc.speed", v)]);
        match stability::analyse(&s.model) {
            Err(StabilityError::ZeroSlip { slip, .. }) => assert_eq!(slip, v),
            other => panic!("speed {v}: {other:?}"),
        }
    }
    // Away from zero the analysis runs (a slow disc is still a verdict).
    let s = scene_with("paper/case3.toml", &[("disc.speed", 1e-3)]);
    assert!(stability::analyse(&s.model).is_ok());
    // The CLI exits 3 with the reason and writes nothing.
    let dir = std::env::temp_dir().join(format!("squeal-zero-slip-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let src = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper/case3.toml"),
    )
    .unwrap()
    .replace("speed = 5.0", "speed = 0.0");
    let scene = dir.join("still.toml");
    std::fs::write(&scene, src).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_squeal"))
        .args(["stability", scene.to_str().unwrap(), "--out"])
        .arg(dir.join("out"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(err.contains("slip speed") && err.contains("zero slip"), "{err}");
    assert!(!dir.join("out/stability.json").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn stribeck_reports_its_slope_and_a_strengthening_law_is_never_negative_damping() {
    let base = scene_with("paper/case4.toml", &[]).model;
    let falling = Friction::Stribeck {
        mu_static: 0.6,
        mu_kinetic: 0.39,
        v_stribeck: 4.0,
    };
    let mut m = base.clone();
    m.friction = falling;
    let an = stability::analyse_with(&m, falling).unwrap();
    let (mu, dmu) = falling.slope(5.0).unwrap();
    assert_eq!(an.friction.len(), 2);
    assert!((an.friction[0].mu - mu).abs() < 1e-15 && (an.friction[0].dmu_dv - dmu).abs() < 1e-15);
    assert!(dmu < 0.0);
    // The header's mu is the operating one, not mu_kinetic.
    assert!((an.mu - (0.39 + 0.21 * (-1.25_f64).exp())).abs() < 1e-14, "{}", an.mu);
    assert_eq!(an.verdict, Verdict::Unstable);
    // A rising curve (velocity strengthening): its slope damps; never "negative damping".
    let rising = Friction::Stribeck {
        mu_static: 0.2,
        mu_kinetic: 0.39,
        v_stribeck: 4.0,
    };
    let mut m = base.clone();
    m.friction = rising;
    let an = stability::analyse_with(&m, rising).unwrap();
    assert!(an.friction.iter().all(|f| f.dmu_dv > 0.0));
    assert_ne!(an.mechanism, Some(Mechanism::NegativeDamping), "{:?}", an.mechanism);
    if an.unstable {
        assert!(an.mechanism.is_some());
    }
}

/// A custom law whose friction rises with slip speed (exact partials).
#[derive(Debug)]
struct Strengthening;

impl ContactLaw for Strengthening {
    fn forces(&self, k: &ContactKinematics) -> (f64, f64) {
        let n = 1e7 * (5e-3 - k.l);
        (n, (0.3 + 0.02 * k.v_slip) * n)
    }
    fn partials(&self, k: &ContactKinematics, _e: bool) -> Option<[[f64; 3]; 2]> {
        let n = 1e7 * (5e-3 - k.l);
        let mu = 0.3 + 0.02 * k.v_slip;
        Some([[-1e7, 0.0, 0.0], [-1e7 * mu, 0.0, 0.02 * n]])
    }
}

#[test]
fn a_velocity_strengthening_custom_law_reports_its_positive_slope() {
    let mut m = scene_with("paper/case4.toml", &[]).model;
    let law = CustomLaw::new(Strengthening);
    m.contacts.iter_mut().for_each(|c| c.law = Law::Custom(law.clone()));
    let an = stability::analyse(&m).unwrap();
    assert_eq!(an.jacobian, Exactness::FirstOrder);
    assert_eq!(an.friction.len(), 2);
    for f in &an.friction {
        assert!((f.mu - 0.4).abs() < 1e-12, "{}", f.mu);
        assert!((f.dmu_dv - 0.02).abs() < 1e-12, "{}", f.dmu_dv);
    }
    assert_ne!(an.mechanism, Some(Mechanism::NegativeDamping));
}

#[test]
fn scene_key_derivatives_chain_the_build_with_the_exact_parameter_derivatives() {
    use squeal::analysis::scene_key::{key_derivative, key_map};
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper/case4.toml");
    let src = std::fs::read_to_string(&path).unwrap();
    let model = Scene::parse(&src, &path).unwrap().model;
    let y = &states(&model)[1];
    let sys = System::new(&model);
    let e = engaged(&sys, y);
    // A linear key: exact, coefficient 1 on the one number it sets.
    let m = key_map(&src, &path, "friction.mu", 0.39).unwrap();
    assert!(m.linear);
    assert_eq!(m.entries.len(), 1);
    assert!((m.entries[0].1 - 1.0).abs() < 1e-9);
    // contact.k sets both k with coefficient 1, but also the disc face levels (the pretension
    // compresses the contacts by P0 / k): not linear.
    let m = key_map(&src, &path, "contact.k", 1e7).unwrap();
    assert!(!m.linear);
    let ks: Vec<f64> = m
        .entries
        .iter()
        .filter(|e| matches!(e.0, Param::ContactK(_)))
        .map(|e| e.1)
        .collect();
    assert_eq!(ks.len(), 2);
    assert!(ks.iter().all(|d| (d - 1.0).abs() < 1e-9));
    // A nonlinear key (an angle moves the anchors): against differences of the whole chain.
    for (key, v) in [("support.a1_deg", 150.0), ("friction.mu", 0.39), ("contact.k", 1e7)] {
        let (d, map) = key_derivative(&src, &path, key, v, y, &e).unwrap();
        let fd = richardson(
            |x| {
                let m = Scene::parse_with(&src, &path, &[(key.to_string(), x)]).unwrap().model;
                let mut dy = vec![0.0; y.len()];
                System::new(&m).derivative(y, &e, &mut dy);
                dy
            },
            v,
            1e-4 * v.abs(),
        );
        let scale = fd.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        assert!(scale > 0.0, "{key}");
        for (a, b) in d.iter().zip(&fd) {
            assert!((a - b).abs() <= 1e-6 * scale, "{key}: {a:e} vs {b:e}");
        }
        eprintln!("{key}: linear {}, {} numbers, largest map error {:e}", map.linear, map.entries.len(),
            map.entries.iter().map(|e| e.2).fold(0.0, f64::max));
    }
}
