//! Damping (issue 9): Kelvin-Voigt dashpots on both backends against closed forms, statics
//! unchanged by damping, the backends' agreement on the damped scenes, the stability figures
//! of MODEL.md, and bad damping input rejected with the key and line.

mod common;

use common::{max_force_difference, oscillator, record, scene_path, settings, settings_of};
use nalgebra::Vector2;
use squeal::analysis::stability;
use squeal::mechanics::statics;
use squeal::settings::EngineSettings;
use squeal::{Backend, Scene};

const K: f64 = 1.0e6;
const M: f64 = 1.0;
const C: f64 = 40.0;
const A: f64 = 1.0e-4;
const T_END: f64 = 0.05;

/// Closed-form free decay from rest at displacement A: `A e^{-st} (cos wd t + s/wd sin wd t)`,
/// s = c / 2m, wd = sqrt(k/m - s^2).
fn exact(t: f64) -> f64 {
    let s = C / (2.0 * M);
    let wd = (K / M - s * s).sqrt();
    A * (-s * t).exp() * ((wd * t).cos() + s / wd * (wd * t).sin())
}

/// The damped oscillator: one particle on one spring with a dashpot along x.
fn damped() -> squeal::Model {
    let mut m = oscillator(K, M, Vector2::new(1.0, 0.0), A, true, 1.0);
    m.springs[0].c = C;
    m
}

/// Decay rate and damped angular frequency from the successive maxima of `x` (parabolic
/// peak interpolation): the maxima of a damped sinusoid are exactly one period apart.
fn fit_peaks(t: &[f64], x: &[f64]) -> (f64, f64) {
    let mut peaks = Vec::new();
    for i in 1..x.len() - 1 {
        if x[i] > x[i - 1] && x[i] >= x[i + 1] {
            let (a, b, c) = (x[i - 1], x[i], x[i + 1]);
            let d = 0.5 * (a - c) / (a - 2.0 * b + c);
            let h = t[i + 1] - t[i];
            peaks.push((t[i] + d * h, b - 0.25 * (a - c) * d));
        }
    }
    assert!(peaks.len() >= 5, "{} peaks", peaks.len());
    let (t0, x0) = peaks[0];
    let (t1, x1) = *peaks.last().unwrap();
    let periods = (peaks.len() - 1) as f64;
    (
        (x0 / x1).ln() / (t1 - t0),
        2.0 * std::f64::consts::PI * periods / (t1 - t0),
    )
}

fn closed_form() -> (f64, f64) {
    let s = C / (2.0 * M);
    (s, (K / M - s * s).sqrt())
}

fn engine_run(dt: f64) -> (Vec<f64>, Vec<f64>) {
    let mut st = settings(T_END, 2.0e-5);
    st.engine = EngineSettings {
        dt,
        ..EngineSettings::default()
    };
    let (r, _) = record(&damped(), &st, Backend::Engine);
    (r.t, r.y.iter().map(|y| y[0]).collect())
}

fn max_error(t: &[f64], x: &[f64]) -> f64 {
    t.iter()
        .zip(x)
        .map(|(&t, &x)| (x - exact(t)).abs())
        .fold(0.0, f64::max)
}

#[test]
fn damped_oscillator_on_the_ode_matches_the_closed_form() {
    let mut st = settings(T_END, 1.0e-5);
    st.solver.rtol = 1e-10;
    st.solver.atol = squeal::settings::Atol::Scalar(1e-16);
    let (r, _) = record(&damped(), &st, Backend::Ode);
    let x: Vec<f64> = r.y.iter().map(|y| y[0]).collect();
    let err = max_error(&r.t, &x);
    assert!(err < 1e-7 * A, "ODE error {err:e} m");
    let (s, wd) = fit_peaks(&r.t, &x);
    let (s0, wd0) = closed_form();
    eprintln!("ODE: decay {s} (exact {s0}) 1/s, wd {wd} (exact {wd0}) rad/s");
    assert!((s - s0).abs() < 1e-4 * s0, "decay {s} vs {s0}");
    assert!((wd - wd0).abs() < 1e-6 * wd0, "wd {wd} vs {wd0}");
}

#[test]
fn damped_oscillator_on_the_engine_matches_the_closed_form_at_first_order() {
    let (s0, wd0) = closed_form();
    let (t, x) = engine_run(1e-6);
    let (s, wd) = fit_peaks(&t, &x);
    eprintln!("engine dt 1e-6: decay {s} (exact {s0}) 1/s, wd {wd} (exact {wd0}) rad/s");
    assert!((s - s0).abs() < 1e-4 * s0, "decay {s} vs {s0}");
    // The dashpot force lags by dt/2 (half-step velocity): -c v(t - dt/2) = -c v - c dt/2 a,
    // an added stiffness c dt k / 2m, so wd rises by c dt / 4m relative (1e-5 here).
    let lag = C * 1e-6 / (4.0 * M);
    let rel = (wd - wd0) / wd0;
    assert!(
        (rel - lag).abs() < 0.2 * lag,
        "wd {wd} vs {wd0}: {rel:e} vs {lag:e}"
    );
    // Observed order: the dashpot sees the stored half-step velocity, a first-order lag.
    let e: Vec<f64> = [4e-6, 2e-6, 1e-6]
        .iter()
        .map(|&dt| {
            let (t, x) = engine_run(dt);
            max_error(&t, &x)
        })
        .collect();
    let p1 = (e[0] / e[1]).log2();
    let p2 = (e[1] / e[2]).log2();
    eprintln!("engine errors {e:?} m, observed orders {p1:.3}, {p2:.3}");
    for p in [p1, p2] {
        assert!((0.8..1.3).contains(&p), "observed order {p}");
    }
}

#[test]
fn statics_do_not_depend_on_damping() {
    for rel in [
        "damping/case3-damped.toml",
        "damping/case4-contact-damped.toml",
        "damping/case4-k1-dashpot.toml",
    ] {
        let damped = Scene::load(&scene_path(rel)).unwrap().model;
        let mut bare = damped.clone();
        bare.springs.iter_mut().for_each(|s| s.c = 0.0);
        bare.contacts.iter_mut().for_each(|c| c.spring.c = 0.0);
        assert_ne!(damped, bare, "{rel} has no damping");
        for fr in [damped.friction, damped.friction.off()] {
            let a = statics::equilibrium(&damped, fr).unwrap();
            let b = statics::equilibrium(&bare, fr).unwrap();
            assert_eq!(a.state, b.state, "{rel}");
        }
    }
}

#[test]
fn engine_and_ode_agree_on_the_damped_scenes() {
    for rel in [
        "damping/case3-damped.toml",
        "damping/case4-contact-damped.toml",
        "damping/case4-k1-dashpot.toml",
    ] {
        let scene = Scene::load(&scene_path(rel)).unwrap();
        let st = settings_of(&scene);
        let (ode, _) = record(&scene.model, &st, Backend::Ode);
        let (eng, _) = record(&scene.model, &st, Backend::Engine);
        let d = max_force_difference(&ode, &eng);
        eprintln!("{rel}: max |N_engine - N_ode| = {d:e} P0");
        assert!(d < 1e-3, "{rel}: {d}");
    }
}

/// MODEL.md: on case 4 a 60 N s/m dashpot on k1 alone raises the growth rate from 8.7 to
/// about 66 1/s; 40 N s/m in each contact lowers it to about 0.8 1/s.
#[test]
fn case4_growth_rates_follow_the_dashpots() {
    let base = Scene::load(&scene_path("paper/case4.toml")).unwrap().model;
    let growth = |m: &squeal::Model| stability::analyse(m).unwrap().max_growth_rate;
    let g0 = growth(&base);
    let mut k1 = base.clone();
    k1.springs[0].c = 60.0;
    let mut contact = base.clone();
    contact.contacts.iter_mut().for_each(|c| c.spring.c = 40.0);
    let (g1, g2) = (growth(&k1), growth(&contact));
    eprintln!("case 4 growth: undamped {g0}, k1 dashpot 60 {g1}, contacts 40 {g2} 1/s");
    assert!((g0 - 8.7).abs() < 0.1, "{g0}");
    assert!((g1 - 66.0).abs() < 1.0, "{g1}");
    assert!((g2 - 0.8).abs() < 0.1, "{g2}");
}

#[test]
fn bad_damping_is_rejected_with_key_and_line() {
    let src = std::fs::read_to_string(scene_path("paper/case3.toml")).unwrap();
    let dir = std::env::temp_dir().join(format!("squeal-damping-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cases = [
        (
            "a1_deg = 135\n",
            "a1_deg = 135\nc = [-1.0, 0.0]\n",
            "support.c[0]",
        ),
        ("a1_deg = 135\n", "a1_deg = 135\nc = nan\n", "support.c[0]"),
        (
            "pretension = 1000.0",
            "c = [0.0, inf]\npretension = 1000.0",
            "contact.c[1]",
        ),
        (
            "pretension = 1000.0",
            "c = -inf\npretension = 1000.0",
            "contact.c[0]",
        ),
    ];
    for (i, (from, to, key)) in cases.iter().enumerate() {
        let text = src.replacen(from, to, 1);
        assert_ne!(text, src);
        let line = text.lines().position(|l| l.starts_with("c = ")).unwrap() + 1;
        let path = dir.join(format!("bad{i}.toml"));
        std::fs::write(&path, &text).unwrap();
        let o = common::cli::bin()
            .arg("check")
            .arg(&path)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{to}: {err}");
        assert!(err.contains(key), "{to}: {err}");
        assert!(
            err.contains(&format!(":{line}:")),
            "{to}: line {line}: {err}"
        );
    }
    // General form: a `c` on a [[springs]] entry.
    let general = std::fs::read_to_string(scene_path("caliper/two-pad.toml")).unwrap();
    let text = general.replacen("[[springs]]\n", "[[springs]]\nc = -2.0\n", 1);
    assert_ne!(text, general);
    let path = dir.join("bad-general.toml");
    std::fs::write(&path, &text).unwrap();
    let o = common::cli::bin()
        .arg("check")
        .arg(&path)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("springs[0].c"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

/// Damped 2-DOF mode-coupling model: x'' + C x' + K x = 0 with K = [[k1, 1], [1 - D, k2]]
/// (unit masses, symmetric coupling 1, friction-induced term -D) and C = diag(c1, c2).
fn coupled(k1: f64, k2: f64, c1: f64, c2: f64, d: f64) -> nalgebra::DMatrix<f64> {
    let k = [[k1, 1.0], [1.0 - d, k2]];
    let c = [c1, c2];
    let mut a = nalgebra::DMatrix::zeros(4, 4);
    a[(0, 2)] = 1.0;
    a[(1, 3)] = 1.0;
    for i in 0..2 {
        for j in 0..2 {
            a[(2 + i, j)] = -k[i][j];
        }
        a[(2 + i, 2 + i)] = -c[i];
    }
    a
}

/// Closed-form boundary from Routh-Hurwitz on the characteristic quartic
/// s^4 + a3 s^3 + a2 s^2 + a1 s + a0 (stable iff a3 a2 a1 > a1^2 + a3^2 a0): the critical D.
fn critical_d(k1: f64, k2: f64, c1: f64, c2: f64) -> f64 {
    let (a3, a2, a1) = (c1 + c2, k1 + k2 + c1 * c2, c1 * k2 + c2 * k1);
    (a3 * a2 * a1 - a1 * a1) / (a3 * a3) - (k1 * k2 - 1.0)
}

/// The critical D where the largest eigenvalue real part crosses zero, by bisection.
fn critical_d_numeric(k1: f64, k2: f64, c1: f64, c2: f64) -> f64 {
    let growth = |d: f64| {
        stability::eigenvalues(&coupled(k1, k2, c1, c2, d))
            .unwrap()
            .iter()
            .map(|e| e.re)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let (mut lo, mut hi) = (0.0, 10.0);
    assert!(growth(lo) < 0.0 && growth(hi) > 0.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if growth(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn damped_mode_coupling_boundary_matches_routh_hurwitz() {
    let (k1, k2) = (2.0, 3.0);
    // Undamped: the frequencies merge at D0 = 1 + (k1 - k2)^2 / 4.
    let d0 = 1.0 + (k1 - k2) * (k1 - k2) / 4.0;
    for (c1, c2) in [
        (0.01, 0.0),
        (0.0, 0.01),
        (0.01, 0.01),
        (0.01, 0.015),
        (0.2, 0.05),
    ] {
        let want = critical_d(k1, k2, c1, c2);
        let got = critical_d_numeric(k1, k2, c1, c2);
        eprintln!("c = ({c1}, {c2}): critical D {got} (Routh-Hurwitz {want}, undamped {d0})");
        assert!(
            (got - want).abs() < 1e-6,
            "c = ({c1}, {c2}): {got} vs {want}"
        );
    }
    // The destabilisation paradox: damping on the softer coordinate only lowers the
    // critical D below the undamped value; a suitable distribution raises it.
    assert!(critical_d(k1, k2, 0.01, 0.0) < d0 - 0.2);
    assert!(critical_d(k1, k2, 0.01, 0.01) > d0);
}

/// Friction power on the pad and dashpot dissipation (W) at state `y`, from the laws and the
/// contact forces the model's own right-hand side applies.
fn powers(sys: &squeal::mechanics::System, m: &squeal::Model, y: &[f64]) -> (f64, f64) {
    let engaged = vec![true; m.contacts.len()];
    let mut n = vec![0.0; m.contacts.len()];
    sys.contact_forces(y, &engaged, &mut n);
    let point = |b: usize, p: Vector2<f64>| {
        let o = 6 * b;
        let (s, c) = y[o + 2].sin_cos();
        let r = Vector2::new(c * p.x - s * p.y, s * p.x + c * p.y);
        let pos = Vector2::new(y[o] + r.x, y[o + 1] + r.y);
        let vel = Vector2::new(y[o + 3] - y[o + 5] * r.y, y[o + 4] + y[o + 5] * r.x);
        (pos, vel)
    };
    let (mut friction, mut dashpot) = (0.0, 0.0);
    for (j, ct) in m.contacts.iter().enumerate() {
        let (p, v) = point(ct.body, ct.point);
        let o = 6 * ct.body;
        let mu = m.friction.mu(m.disc_speed - y[o + 3]);
        friction += mu * n[j] * v.x;
        dashpot += ct
            .spring
            .dashpot_power(ct.face.length(p.y), ct.face.normal * v.y);
    }
    for s in &m.springs {
        let (p, v) = point(s.body, s.point);
        let squeal::model::Anchor::Ground(a) = s.anchor else {
            panic!("ground anchors only")
        };
        let rate = (p - a).dot(&v) / (p - a).norm();
        dashpot += s.c * rate * rate;
    }
    (friction, dashpot)
}

/// Energy balance with damping and friction: over a run of the damped case 3 (hard switch,
/// both edges stay in contact), the change of kinetic plus elastic energy equals the friction
/// work minus the dashpot dissipation, within 1e-6 of the work done. The motion comes from
/// the model's right-hand side (classical RK4, dt = 1e-7 s, with the two powers integrated
/// alongside).
#[test]
fn energy_balance_with_damping_and_friction() {
    let mut m = Scene::load(&scene_path("damping/case3-damped.toml"))
        .unwrap()
        .model;
    m.contacts
        .iter_mut()
        .for_each(|c| c.spring.switch = squeal::laws::Switch::Hard);
    let sys = squeal::mechanics::System::new(&m);
    let engaged = vec![true; m.contacts.len()];
    let mut y = statics::initial_state(&m).unwrap();
    y[4] = 0.05; // a kick, so that every dashpot works
    y.extend([0.0, 0.0]); // friction work, dashpot dissipation
    let f = |y: &[f64]| {
        let mut d = vec![0.0; y.len()];
        sys.derivative(&y[..6], &engaged, &mut d[..6]);
        let (pf, pd) = powers(&sys, &m, &y[..6]);
        d[6] = pf;
        d[7] = pd;
        d
    };
    let e0 = sys.energy(&y[..6]);
    let dt = 1e-7;
    let mut min_n = f64::INFINITY;
    for _ in 0..20_000 {
        let k1 = f(&y);
        let y2: Vec<f64> = y.iter().zip(&k1).map(|(a, k)| a + 0.5 * dt * k).collect();
        let k2 = f(&y2);
        let y3: Vec<f64> = y.iter().zip(&k2).map(|(a, k)| a + 0.5 * dt * k).collect();
        let k3 = f(&y3);
        let y4: Vec<f64> = y.iter().zip(&k3).map(|(a, k)| a + dt * k).collect();
        let k4 = f(&y4);
        for i in 0..y.len() {
            y[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        let mut n = vec![0.0; m.contacts.len()];
        sys.contact_forces(&y[..6], &engaged, &mut n);
        min_n = n.iter().copied().fold(min_n, f64::min);
    }
    assert!(min_n > 0.0, "a contact let go (N = {min_n})");
    let de = sys.energy(&y[..6]) - e0;
    let (wf, wd) = (y[6], y[7]);
    let err = (de - (wf - wd)).abs() / wf.abs().max(wd);
    eprintln!(
        "energy: dE {de:e} J, friction work {wf:e} J, dashpot dissipation {wd:e} J, rel {err:e}"
    );
    assert!(wd > 1e-3 * wf.abs(), "dashpots did no work: {wd}");
    assert!(err < 1e-6, "{err}");
}

/// Every mode of a damped and an undamped scene carries its shape: one `[re, im]` per
/// coordinate, the largest exactly `[1, 0]`, and `[u; s u]` an eigenvector of the system
/// matrix (relative residual below 1e-6).
#[test]
fn mode_shapes_are_normalised_eigenvectors() {
    use nalgebra::{Complex, DVector};
    for rel in ["paper/case4.toml", "damping/case4-k1-dashpot.toml"] {
        let m = Scene::load(&scene_path(rel)).unwrap().model;
        let an = stability::analyse(&m).unwrap();
        let lin = stability::linearise(&m, m.friction).unwrap();
        let n = an.coordinates.len();
        assert_eq!(an.modes.len(), n, "{rel}");
        for mode in &an.modes {
            assert_eq!(mode.shape.len(), n, "{rel}");
            let big = mode
                .shape
                .iter()
                .map(|v| v[0].hypot(v[1]))
                .fold(0.0, f64::max);
            assert!(
                mode.shape.contains(&[1.0, 0.0]) && big == 1.0,
                "{rel}: {:?}",
                mode.shape
            );
            let s = Complex::new(mode.growth_rate, mode.frequency_hz * std::f64::consts::TAU);
            let u: Vec<Complex<f64>> = mode
                .shape
                .iter()
                .map(|v| Complex::new(v[0], v[1]))
                .collect();
            let x = DVector::from_fn(2 * n, |i, _| if i < n { u[i] } else { s * u[i - n] });
            let a = lin.matrix.map(|v| Complex::new(v, 0.0));
            let r = (&a * &x - &x * s).norm() / (a.norm() * x.norm());
            assert!(r < 1e-6, "{rel}: residual {r:e}");
        }
    }
}

/// Below case 4's flutter threshold (mu = 0.1 is stable undamped), the k1 dashpot alone makes
/// the pad unstable: classified as damping-induced. At mu = 0.39 (unstable undamped) the same
/// dashpot keeps the undamped mechanism, mode coupling.
#[test]
fn a_support_dashpot_alone_destabilises_case4_below_its_threshold() {
    let damped = Scene::load(&scene_path("damping/case4-k1-dashpot.toml"))
        .unwrap()
        .model;
    let mut bare = damped.clone();
    bare.springs[0].c = 0.0;
    let low = squeal::laws::Friction::Coulomb { mu: 0.1 };
    let b = stability::analyse_with(&bare, low).unwrap();
    assert!(!b.unstable, "undamped at mu = 0.1: {}", b.max_growth_rate);
    let d = stability::analyse_with(&damped, low).unwrap();
    eprintln!(
        "case 4, mu = 0.1, c1 = 60: growth {} 1/s",
        d.max_growth_rate
    );
    assert!(
        d.unstable && d.max_growth_rate > 10.0,
        "{}",
        d.max_growth_rate
    );
    assert_eq!(d.mechanism, Some(stability::Mechanism::DampingInduced));
    let d = stability::analyse(&damped).unwrap();
    assert_eq!(d.mechanism, Some(stability::Mechanism::ModeCoupling));
}

/// The damped oscillator with Rayleigh damping instead of the dashpot: along the spring
/// C = alpha m + beta k, so alpha = C / m or beta = C / k gives the dashpot's closed form.
fn rayleigh_oscillator(alpha: f64, beta: f64) -> squeal::Model {
    let mut m = oscillator(K, M, Vector2::new(1.0, 0.0), A, true, 1.0);
    m.rayleigh = Some(squeal::model::Rayleigh { alpha, beta });
    m
}

#[test]
fn rayleigh_damped_oscillator_matches_the_closed_form_on_both_backends() {
    let (s0, wd0) = closed_form();
    for (alpha, beta) in [(C / M, 0.0), (0.0, C / K)] {
        let model = rayleigh_oscillator(alpha, beta);
        let mut st = settings(T_END, 1.0e-5);
        st.solver.rtol = 1e-10;
        st.solver.atol = squeal::settings::Atol::Scalar(1e-16);
        let (r, _) = record(&model, &st, Backend::Ode);
        let x: Vec<f64> = r.y.iter().map(|y| y[0]).collect();
        let err = max_error(&r.t, &x);
        let (s, wd) = fit_peaks(&r.t, &x);
        eprintln!("rayleigh alpha {alpha} beta {beta}: ODE error {err:e} m, decay {s}, wd {wd}");
        assert!(err < 1e-7 * A, "ODE error {err:e} m");
        assert!((s - s0).abs() < 1e-4 * s0, "decay {s} vs {s0}");
        assert!((wd - wd0).abs() < 1e-6 * wd0, "wd {wd} vs {wd0}");
        let mut st = settings(T_END, 2.0e-5);
        st.engine.dt = 1e-6;
        let (r, _) = record(&model, &st, Backend::Engine);
        let x: Vec<f64> = r.y.iter().map(|y| y[0]).collect();
        let (s, wd) = fit_peaks(&r.t, &x);
        eprintln!("rayleigh alpha {alpha} beta {beta}: engine decay {s}, wd {wd}");
        assert!((s - s0).abs() < 1e-4 * s0, "engine decay {s} vs {s0}");
        // The same half-step lag as the dashpot's: wd rises by c dt / 4m relative.
        let lag = C * 1e-6 / (4.0 * M);
        let rel = (wd - wd0) / wd0;
        assert!(
            (rel - lag).abs() < 0.2 * lag,
            "engine wd: {rel:e} vs {lag:e}"
        );
        // Rayleigh's force is the dashpot's: the engine's two runs agree to rounding.
        let (t_d, x_d) = engine_run(1e-6);
        assert_eq!(t_d, r.t);
        let d = x
            .iter()
            .zip(&x_d)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(d < 1e-9 * A, "engine Rayleigh vs dashpot {d:e} m");
    }
}

/// Proportional damping of a frictionless pad: every mode's damping ratio is
/// alpha / (2 omega) + beta omega / 2 with omega = |s| its undamped natural frequency.
#[test]
fn rayleigh_damping_ratios_follow_the_proportional_closed_form() {
    let scene = Scene::load(&scene_path("damping/case3-rayleigh.toml")).unwrap();
    for (alpha, beta) in [(20.0, 1.0e-6), (300.0, 0.0), (0.0, 4.0e-6)] {
        let mut m = scene.model.clone();
        m.rayleigh = Some(squeal::model::Rayleigh { alpha, beta });
        let off = m.friction.off();
        let an = stability::analyse_with(&m, off).unwrap();
        assert!(!an.unstable && !an.undamped);
        assert_eq!(an.modes.len(), 3);
        for mode in &an.modes {
            let s =
                nalgebra::Complex::new(mode.growth_rate, mode.frequency_hz * std::f64::consts::TAU);
            let w = s.norm();
            let zeta = alpha / (2.0 * w) + beta * w / 2.0;
            eprintln!(
                "alpha {alpha} beta {beta}: {:.2} Hz, zeta {:e} (closed form {zeta:e})",
                mode.frequency_hz, mode.damping_ratio
            );
            assert!(
                (mode.damping_ratio / zeta - 1.0).abs() < 1e-6,
                "{} vs {zeta}",
                mode.damping_ratio
            );
        }
    }
}

#[test]
fn engine_and_ode_agree_with_rayleigh_damping() {
    let scene = Scene::load(&scene_path("damping/case3-rayleigh.toml")).unwrap();
    let st = settings_of(&scene);
    let (ode, _) = record(&scene.model, &st, Backend::Ode);
    let (eng, _) = record(&scene.model, &st, Backend::Engine);
    let d = max_force_difference(&ode, &eng);
    let mut bare = scene.model.clone();
    bare.rayleigh = None;
    let (undamped, _) = record(&bare, &st, Backend::Ode);
    let effect = max_force_difference(&ode, &undamped);
    eprintln!("case 3 Rayleigh: engine vs ODE {d:e} P0, damping's own effect {effect:e} P0");
    assert!(d < 1e-3, "{d}");
    assert!(
        effect > 10.0 * d,
        "the damping changes the forces by {effect}"
    );
}

#[test]
fn bad_rayleigh_damping_is_rejected_with_key_and_line() {
    let src = std::fs::read_to_string(scene_path("damping/case3-rayleigh.toml")).unwrap();
    let dir = std::env::temp_dir().join(format!("squeal-rayleigh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (i, (from, to, key)) in [
        ("alpha = 20.0", "alpha = -1.0", "damping.alpha"),
        ("alpha = 20.0", "alpha = nan", "damping.alpha"),
        ("beta = 1.0e-6", "beta = inf", "damping.beta"),
        ("beta = 1.0e-6", "beta = -1e-6", "damping.beta"),
    ]
    .iter()
    .enumerate()
    {
        let text = src.replacen(from, to, 1);
        assert_ne!(text, src);
        let line = text.lines().position(|l| l.starts_with(to)).unwrap() + 1;
        let path = dir.join(format!("bad{i}.toml"));
        std::fs::write(&path, &text).unwrap();
        let o = common::cli::bin()
            .arg("check")
            .arg(&path)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{to}: {err}");
        assert!(err.contains(key), "{to}: {err}");
        assert!(
            err.contains(&format!(":{line}:")),
            "{to}: line {line}: {err}"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// `squeal stability --plot` draws every mode at eight phases, states the exaggeration, and
/// writes the same bytes twice; report.html carries the same figure.
#[test]
fn stability_plot_draws_every_mode_shape() {
    let scene = scene_path("damping/case4-k1-dashpot.toml");
    let base = std::env::temp_dir().join(format!("squeal-modes-{}", std::process::id()));
    let mut svgs = Vec::new();
    for k in 0..2 {
        let dir = base.join(format!("run{k}"));
        let o = common::cli::bin()
            .arg("stability")
            .arg(&scene)
            .arg("--plot")
            .arg("--out")
            .arg(&dir)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(String::from_utf8_lossy(&o.stdout).contains("modes.svg"));
        svgs.push(std::fs::read_to_string(dir.join("modes.svg")).unwrap());
    }
    assert_eq!(svgs[0], svgs[1], "deterministic");
    let svg = &svgs[0];
    let model = Scene::load(&scene).unwrap().model;
    let an = stability::analyse(&model).unwrap();
    assert_eq!(an.modes.len(), 3);
    // One filled outline per mode and phase (one body), a line per spring and contact.
    assert_eq!(svg.matches("fill-opacity").count(), 3 * 8);
    assert_eq!(svg.matches("<polyline").count(), 3 * 8 * 4);
    assert_eq!(svg.matches("the largest corner motion is drawn as").count(), 3);
    for (k, m) in an.modes.iter().enumerate() {
        let f = squeal::text::num(m.frequency_hz, 6);
        assert!(svg.contains(&format!("Mode {}: {f} Hz", k + 1)), "mode {k}");
    }
    // Without --plot no figure.
    let dir = base.join("noplot");
    let o = common::cli::bin()
        .arg("stability")
        .arg(&scene)
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(!dir.join("modes.svg").exists());
    // report.html draws the modes in place of its former placeholder.
    let dir = base.join("report");
    let o = common::cli::bin()
        .arg("report")
        .arg(&scene)
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let page = std::fs::read_to_string(dir.join("report.html")).unwrap();
    let i = page
        .find("id=\"mode-shapes\"")
        .expect("mode-shapes section");
    let figure = &page[i..];
    assert!(figure.contains("<svg") && figure.contains("the largest corner motion is drawn as"));
    assert!(!page.contains("Not shown yet"));
    std::fs::remove_dir_all(&base).ok();
}

/// The step check counts the dashpots: an RK4 step fine for the spring alone
/// (h sqrt(k/m) = 0.02) is refused when a dashpot makes the fast rate c/m = 1e4 1/s
/// (h |lambda| = 2 > 0.5 x 2.83).
#[test]
fn the_step_check_counts_dashpot_rates() {
    use squeal::settings::Method;
    let mut model = oscillator(1e4, 1.0, Vector2::new(1.0, 0.0), 1e-4, true, 1.0);
    let mut st = settings(0.01, 2e-4);
    st.solver.method = Method::Rk4;
    st.solver.dt = 2e-4;
    let sim = |m: &squeal::Model| {
        squeal::Simulation::new(m)
            .settings(st.clone())
            .check(Backend::Ode)
    };
    assert!(sim(&model).is_ok());
    model.springs[0].c = 1e4;
    let err = sim(&model).unwrap_err().to_string();
    assert!(err.contains("solver.dt"), "{err}");
}

/// Two particles in a chain: `a` on a ground spring, `b` on a spring with a dashpot to `a`
/// (an `Anchor::Body` dashpot), released together from a displacement along the chain.
fn chain(c: f64) -> squeal::Model {
    use squeal::model::builder::{BodySpec, Corner, ModelBuilder, SpringSpec};
    ModelBuilder::new("chain")
        .pretension(1.0)
        .body(BodySpec::new("a", 1.0, 0.01, 0.01).y(0.0).locked_rotation())
        .body(
            BodySpec::new("b", 1.0, 0.01, 0.01)
                .x(0.05)
                .y(0.0)
                .locked_rotation(),
        )
        .spring(SpringSpec::new("ka", "a", Corner::Centre, 1.0e4, 0.05).to_ground(180.0))
        .spring(
            SpringSpec::new("kb", "b", Corner::Centre, 2.0e4, 0.05)
                .to_body("a", 180.0)
                .damping(c),
        )
        .perturbation([A, 0.0, 0.0, 0.0, 0.0, 0.0])
        .start(squeal::model::Start::Reference)
        .build()
        .unwrap()
}

/// The body-to-body dashpot on the engine, in force mode (the hook, with the anchor body's
/// point velocity) and in joint mode (rapier's spring joint with damping), against the ODE.
/// Joint mode integrates the joint by backward Euler at the substep h = dt / substeps, whose
/// numerical damping of a mode of angular frequency w over T is about w^2 h T / 2 of the
/// amplitude: that bound, not the ODE, limits its agreement.
#[test]
fn a_body_to_body_dashpot_agrees_across_backends_and_spring_modes() {
    use squeal::settings::SpringMode;
    let model = chain(20.0);
    let t_end = 0.1;
    let mut st = settings(t_end, 1.0e-4);
    st.solver.rtol = 1e-11;
    st.solver.atol = squeal::settings::Atol::Scalar(1e-16);
    let (ode, _) = record(&model, &st, Backend::Ode);
    let xb = |r: &common::Recorder| -> Vec<f64> { r.y.iter().map(|y| y[6]).collect() };
    let diff = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max)
    };
    // The dashpot acts: the undamped chain differs by far more than the tolerances below.
    let (bare, _) = record(&chain(0.0), &st, Backend::Ode);
    let effect = diff(&xb(&ode), &xb(&bare));
    // Force mode: leapfrog plus the dashpot's dt/2 lag.
    st.engine.dt = 1e-6;
    let (force, _) = record(&model, &st, Backend::Engine);
    let d_force = diff(&xb(&force), &xb(&ode));
    // Joint mode, 4 substeps.
    st.engine.springs = SpringMode::Joint;
    st.engine.half_step_start = false;
    st.engine.substeps = 4;
    let (joint, _) = record(&model, &st, Backend::Engine);
    let d_joint = diff(&xb(&joint), &xb(&ode));
    // The chain's higher mode: w^2 = the larger eigenvalue of [[3e4, -2e4], [-2e4, 2e4]].
    let w2 = 2.5e4 + (0.5e4f64.powi(2) + 4e8).sqrt();
    let bound = w2 * (1e-6 / 4.0) * t_end / 2.0 * A;
    eprintln!(
        "chain: dashpot effect {effect:e} m; engine force mode {d_force:e} m, joint mode \
         {d_joint:e} m (backward-Euler bound {bound:e} m)"
    );
    assert!(effect > 1e-2 * A, "{effect}");
    assert!(d_force < 1e-4 * A, "force mode {d_force:e}");
    assert!(d_joint < bound, "joint mode {d_joint:e} vs {bound:e}");
    assert!(d_joint < 1e-2 * effect);
}

#[test]
fn an_engine_stepped_by_hand_needs_start_for_rayleigh_damping() {
    // Rayleigh's C is built at the start state: stepping without `start` would silently run
    // undamped, so it is refused; after `start` the same world steps.
    let model = rayleigh_oscillator(40.0, 0.0);
    let set = EngineSettings::default();
    let y0 = model.reference_state();
    let mut w = squeal::engine::EngineWorld::new(&model, &set).unwrap();
    w.set_state(&y0);
    let e = w.step().unwrap_err();
    assert!(e.to_string().contains("EngineWorld::start"), "{e}");
    w.start(&y0).unwrap();
    w.step().unwrap();
    let undamped = {
        let mut m = model.clone();
        m.rayleigh = None;
        m
    };
    let mut w = squeal::engine::EngineWorld::new(&undamped, &set).unwrap();
    w.set_state(&y0);
    w.step().unwrap();
}

#[test]
fn the_joint_mode_step_check_sees_rayleigh_damping_of_the_supports() {
    // In joint mode rapier holds the support spring implicitly, so the step check leaves its
    // stiffness out; Rayleigh's -C v, C = beta k here, is an explicit kick in the hook all
    // the same, unstable past c dt / m = 2. beta = 1e-3 s gives c / m = 1e3 1/s: 4 ms is
    // refused, 0.1 ms passes.
    let model = rayleigh_oscillator(0.0, 1.0e-3);
    let check = |dt: f64| {
        let mut st = settings(0.04, dt);
        st.engine.dt = dt;
        st.engine.springs = squeal::settings::SpringMode::Joint;
        st.engine.half_step_start = false;
        squeal::Simulation::new(&model)
            .settings(st)
            .check(Backend::Engine)
    };
    let e = check(4.0e-3).unwrap_err();
    assert!(e.to_string().contains("engine.dt"), "{e}");
    check(1.0e-4).unwrap();
}
