//! Stick-slip friction with a true stick phase (issue 14, item 1): the belt benchmark against
//! its closed form on both backends, no chatter at the switches, the sharing of the holding
//! force among a body's contacts, and bad input.

mod common;

use common::Recorder;
use squeal::engine::EngineWorld;
use squeal::laws::Friction;
use squeal::mechanics::stick::{Phase, StickSlip};
use squeal::ode::stick::Transition;
use squeal::{Scene, Simulation};
use std::f64::consts::PI;
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_squeal");

fn belt() -> Scene {
    Scene::load(&common::scene_path("benchmarks/belt-stick-slip.toml")).unwrap()
}

/// The belt's limit cycle in closed form.
///
/// Mass m on the belt moving at V, spring k to the ground (x = 0 unstretched), normal load N,
/// friction mu_s > mu_k. While stuck the mass moves with the belt (v = V) and friction holds the
/// spring force k x, up to mu_s N: the stick ends at x_s = mu_s N / k. Then it slips forwards of
/// the belt's motion... slower than the belt (slip speed V - v > 0), so kinetic friction +mu_k N
/// acts and m x'' = -k (x - x_k) with x_k = mu_k N / k: a harmonic arc about x_k with
/// omega = sqrt(k / m), starting at x - x_k = d = (mu_s - mu_k) N / k with v = V. Energy on the
/// arc: (x - x_k)^2 + (v / omega)^2 = A^2, so A = sqrt(d^2 + (V / omega)^2) and
/// x_max = x_k + A, x_min = x_k - A. Writing x - x_k = A cos(theta), v = -A omega sin(theta),
/// the arc starts at theta = -alpha with alpha = atan2(V / omega, d), and v = V again first at
/// theta = pi + alpha (x - x_k = -d; V - v > 0 in between, so the friction never reverses):
/// the slip lasts (pi + 2 alpha) / omega. There the spring force k (x_k - d) = (2 mu_k - mu_s) N
/// is within mu_s N (as mu_k <= mu_s), so the mass sticks again, and rides with the belt from
/// x_k - d to x_k + d: the stick lasts 2 d / V. Period T = 2 d / V + (pi + 2 alpha) / omega.
struct ClosedForm {
    period: f64,
    stick: f64,
    x_max: f64,
    x_min: f64,
}

fn closed_form(s: &Scene) -> ClosedForm {
    let m = &s.model;
    let Friction::StickSlip {
        mu_static,
        mu_kinetic,
    } = m.friction
    else {
        panic!("the belt has the stick-slip law");
    };
    let (mass, k, v) = (m.bodies[0].mass, m.springs[0].k, m.disc_speed);
    // Both jaws carry their pretension: the vertical forces cancel and N stays 2 P0.
    let n = m.pretension * m.contacts.len() as f64;
    let omega = (k / mass).sqrt();
    let d = (mu_static - mu_kinetic) * n / k;
    let xk = mu_kinetic * n / k;
    let a = d.hypot(v / omega);
    let alpha = (v / omega).atan2(d);
    ClosedForm {
        period: 2.0 * d / v + (PI + 2.0 * alpha) / omega,
        stick: 2.0 * d / v,
        x_max: xk + a,
        x_min: xk - a,
    }
}

/// Extremes of x over the samples in (t0, t1), refined by a parabola through the three
/// samples around each: (max, min).
fn extremes(t: &[f64], x: &[f64], t0: f64, t1: f64) -> (f64, f64) {
    let idx: Vec<usize> = (1..t.len() - 1)
        .filter(|&i| t[i] > t0 && t[i] < t1)
        .collect();
    let vertex = |i: usize| {
        let (a, b, c) = (x[i - 1], x[i], x[i + 1]);
        let curv = a - 2.0 * b + c;
        if curv == 0.0 {
            b
        } else {
            b - (a - c) * (a - c) / (8.0 * curv)
        }
    };
    let imax = *idx.iter().max_by(|&&i, &&j| x[i].total_cmp(&x[j])).unwrap();
    let imin = *idx.iter().min_by(|&&i, &&j| x[i].total_cmp(&x[j])).unwrap();
    (vertex(imax), vertex(imin))
}

/// The cycle measured from a run: switch times (t, stick) and samples of x.
struct Measured {
    periods: Vec<f64>,
    sticks: Vec<f64>,
    maxima: Vec<f64>,
    minima: Vec<f64>,
}

fn measure(switches: &[(f64, bool)], t: &[f64], x: &[f64]) -> Measured {
    let exits: Vec<f64> = switches.iter().filter(|s| !s.1).map(|s| s.0).collect();
    let entries: Vec<f64> = switches.iter().filter(|s| s.1).map(|s| s.0).collect();
    let mut m = Measured {
        periods: exits.windows(2).map(|w| w[1] - w[0]).collect(),
        sticks: Vec::new(),
        maxima: Vec::new(),
        minima: Vec::new(),
    };
    for &te in &exits {
        // The slip arc from this exit to the next entry, and the stick after it.
        if let Some(&tn) = entries.iter().find(|&&t| t > te) {
            let (hi, lo) = extremes(t, x, te, tn);
            m.maxima.push(hi);
            m.minima.push(lo);
            if let Some(&tx) = exits.iter().find(|&&t| t > tn) {
                m.sticks.push(tx - tn);
            }
        }
    }
    m
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The ODE run of the belt: samples and the switch log.
fn ode_run(s: &Scene) -> (Recorder, Vec<Transition>) {
    let settings = common::settings_of(s);
    let y0 = Simulation::new(&s.model).initial_state().unwrap();
    let mut rec = Recorder::default();
    let mut log = Vec::new();
    squeal::ode::stick::run(&s.model, &settings, &y0, &mut rec, Some(&mut log)).unwrap();
    (rec, log)
}

/// The engine run of the belt, sampled on the scene's output grid: samples and switches.
fn engine_run(s: &Scene) -> (Recorder, Vec<(f64, bool)>) {
    let settings = common::settings_of(s);
    let y0 = Simulation::new(&s.model).initial_state().unwrap();
    let mut w = EngineWorld::new(&s.model, &settings.engine).unwrap();
    w.start(&y0).unwrap();
    let per = (settings.solver.output_dt / settings.engine.dt).round() as usize;
    let n = (settings.t_end / settings.solver.output_dt).round() as usize;
    let mut rec = Recorder::default();
    let mut y = vec![0.0; y0.len()];
    for k in 0..=n {
        if k > 0 {
            for _ in 0..per {
                w.step().unwrap();
            }
        }
        w.state(&mut y);
        rec.t.push(k as f64 * settings.solver.output_dt);
        rec.y.push(y.clone());
    }
    let sw = w.stick_switches().iter().map(|s| (s.t, s.stick)).collect();
    (rec, sw)
}

fn xs(r: &Recorder) -> Vec<f64> {
    r.y.iter().map(|y| y[0]).collect()
}

#[test]
fn belt_cycle_on_the_ode_matches_its_closed_form() {
    let s = belt();
    let cf = closed_form(&s);
    let (rec, log) = ode_run(&s);
    let sw: Vec<(f64, bool)> = log.iter().map(|t| (t.t, t.stick)).collect();
    let m = measure(&sw, &rec.t, &xs(&rec));
    eprintln!(
        "closed form: T = {} s, stick {} s, x in [{}, {}] m",
        cf.period, cf.stick, cf.x_min, cf.x_max
    );
    assert!(
        m.periods.len() >= 3,
        "{} periods in the run",
        m.periods.len()
    );
    let worst = |v: &[f64], e: f64| v.iter().map(|&a| rel(a, e)).fold(0.0, f64::max);
    let (ep, es) = (worst(&m.periods, cf.period), worst(&m.sticks, cf.stick));
    let (ex, en) = (worst(&m.maxima, cf.x_max), worst(&m.minima, cf.x_min));
    eprintln!(
        "ODE relative errors: period {ep:.2e}, stick {es:.2e}, x_max {ex:.2e}, x_min {en:.2e}"
    );
    assert!(ep < 1e-6 && es < 1e-6, "period {ep:e}, stick {es:e}");
    assert!(ex < 1e-6 && en < 1e-6, "x_max {ex:e}, x_min {en:e}");
    // While stuck the slip speed is held at zero exactly.
    let v = s.model.disc_speed;
    for w in log.windows(2).filter(|w| w[0].stick) {
        let inside = rec
            .t
            .iter()
            .zip(&rec.y)
            .filter(|(t, _)| **t > w[0].t && **t < w[1].t);
        assert!(inside.clone().count() > 100);
        for (t, y) in inside {
            assert_eq!(y[3], v, "vx at t = {t} s while stuck");
        }
    }
}

#[test]
fn belt_switches_twice_per_period_without_chatter() {
    let s = belt();
    let (_, log) = ode_run(&s);
    let (_, eng) = engine_run(&s);
    for (name, sw) in [
        (
            "ode",
            log.iter().map(|t| (t.t, t.stick)).collect::<Vec<_>>(),
        ),
        ("engine", eng),
    ] {
        // The transient sticks first (at about 1.3 ms), then the switches alternate.
        assert!(
            sw[0].1 && sw[0].0 < 2e-3,
            "{name}: first switch {:?}",
            sw[0]
        );
        for w in sw.windows(2) {
            assert_ne!(
                w[0].1, w[1].1,
                "{name}: two switches of one kind in a row: {w:?}"
            );
        }
        let exits: Vec<f64> = sw.iter().filter(|s| !s.1).map(|s| s.0).collect();
        assert!(
            exits.len() >= 4,
            "{name}: {} stick -> slip switches",
            exits.len()
        );
        for p in exits.windows(2) {
            let n = sw.iter().filter(|s| s.0 >= p[0] && s.0 < p[1]).count();
            assert_eq!(n, 2, "{name}: {n} switches in the period from {} s", p[0]);
        }
        // Nothing else in the whole run: one entry per exit, and one more if it ends stuck.
        let entries = sw.len() - exits.len();
        assert!(entries == exits.len() || (entries == exits.len() + 1 && sw[sw.len() - 1].1));
    }
}

#[test]
fn belt_cycle_on_the_engine_agrees_with_the_ode() {
    let s = belt();
    let cf = closed_form(&s);
    let (ode, log) = ode_run(&s);
    let (eng, sw) = engine_run(&s);
    assert_eq!(ode.t.len(), eng.t.len());
    let (xo, xe) = (xs(&ode), xs(&eng));
    let osw: Vec<(f64, bool)> = log.iter().map(|t| (t.t, t.stick)).collect();
    let (mo, me) = (measure(&osw, &ode.t, &xo), measure(&sw, &eng.t, &xe));
    assert_eq!(mo.periods.len(), me.periods.len());
    // The state, normalised by the cycle's peak-to-peak amplitude, sample by sample.
    let pp = cf.x_max - cf.x_min;
    let dx = xo
        .iter()
        .zip(&xe)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
        / pp;
    let pairs = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| rel(*y, *x))
            .fold(0.0, f64::max)
    };
    let (ep, es) = (
        pairs(&mo.periods, &me.periods),
        pairs(&mo.sticks, &me.sticks),
    );
    let (ex, en) = (pairs(&mo.maxima, &me.maxima), pairs(&mo.minima, &me.minima));
    eprintln!(
        "engine vs ODE: max |dx| / pp {dx:.2e}; relative: period {ep:.2e}, stick {es:.2e}, x_max {ex:.2e}, x_min {en:.2e}"
    );
    let worst = |v: &[f64], e: f64| v.iter().map(|&a| rel(a, e)).fold(0.0, f64::max);
    eprintln!(
        "engine vs closed form: period {:.2e}, stick {:.2e}, x_max {:.2e}, x_min {:.2e}",
        worst(&me.periods, cf.period),
        worst(&me.sticks, cf.stick),
        worst(&me.maxima, cf.x_max),
        worst(&me.minima, cf.x_min)
    );
    assert!(dx < 1e-3, "state difference {dx:e} of the amplitude");
    assert!(ep < 1e-3 && es < 1e-3, "period {ep:e}, stick {es:e}");
    assert!(ex < 1e-3 && en < 1e-3, "x_max {ex:e}, x_min {en:e}");
    // The stuck engine body moves with the belt exactly too, as long as the ODE's does (to a
    // sample at each switch).
    let v = s.model.disc_speed;
    let stuck = |r: &Recorder| r.y.iter().filter(|y| y[3] == v).count();
    let (so, se) = (stuck(&ode), stuck(&eng));
    assert!(so > ode.y.len() / 2, "the ODE's mass sticks {so} samples");
    assert!(
        so.abs_diff(se) <= sw.len(),
        "stuck samples: ode {so}, engine {se}"
    );
}

#[test]
fn a_stuck_pad_shares_its_holding_force_by_normal_force() {
    // Case 3's pad (two contacts, rotating) near its frictionless equilibrium, moving with the
    // disc; turned a little so that the contacts carry unequal loads.
    let mut s = common::paper("case3", &[]);
    s.model.friction = Friction::StickSlip {
        mu_static: 0.6,
        mu_kinetic: 0.39,
    };
    let m = &s.model;
    let law = StickSlip::new(m).unwrap();
    let mut y = Simulation::new(m).initial_state().unwrap();
    y[0] += 2e-6; // the supports pull back along x: friction must hold them
    y[2] += 5e-5;
    y[3] = m.disc_speed;
    let engaged = vec![true; 2];
    let phases = [Phase::Stick];
    let mut dy = vec![0.0; 6];
    law.derivative(&y, &engaged, &phases, &mut dy);
    assert_eq!(dy[3], 0.0, "the stuck pad's slip acceleration");
    let hold = law.hold(&y, &engaged, 0);
    assert!(hold.needed > 1.0, "needed {}", hold.needed);
    let mut f = vec![0.0; 2];
    law.friction_forces(&y, &engaged, &phases, &mut f);
    let mut n = vec![0.0; 2];
    squeal::mechanics::System::new(m).contact_forces(&y, &engaged, &mut n);
    assert!((n[0] - n[1]).abs() > 0.05 * n[0], "unequal loads: {n:?}");
    assert!(
        rel(f[0] + f[1], hold.needed) < 1e-12,
        "{f:?} vs {}",
        hold.needed
    );
    assert!(rel(f[0] / f[1], n[0] / n[1]) < 1e-12, "{f:?} vs {n:?}");
    // The same state slipping: kinetic friction mu_k N at each contact, x-acceleration free.
    law.friction_forces(&y, &engaged, &[Phase::Slip(1.0)], &mut f);
    assert!(rel(f[0], 0.39 * n[0]) < 1e-12 && rel(f[1], 0.39 * n[1]) < 1e-12);
}

/// The belt scene with the line starting `from` replaced by `to` (or removed).
fn belt_edited(from: &str, to: Option<&str>) -> String {
    let src =
        std::fs::read_to_string(common::scene_path("benchmarks/belt-stick-slip.toml")).unwrap();
    assert!(src.lines().any(|l| l.starts_with(from)), "{from}");
    src.lines()
        .filter_map(|l| {
            if l.starts_with(from) {
                to.map(String::from)
            } else {
                Some(l.to_string())
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// `squeal check` on `text`: (exit code, stderr).
fn check(name: &str, text: &str) -> (i32, String) {
    let d = std::env::temp_dir().join(format!("squeal-stick-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let p = d.join("scene.toml");
    std::fs::write(&p, text).unwrap();
    let o = Command::new(BIN).arg("check").arg(&p).output().unwrap();
    let _ = std::fs::remove_dir_all(&d);
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

fn line_of(text: &str, starts: &str) -> usize {
    text.lines().position(|l| l.starts_with(starts)).unwrap() + 1
}

#[test]
fn bad_stick_slip_input_exits_2_naming_the_key_and_line() {
    let cases = [
        (
            "below",
            "mu_static = ",
            Some("mu_static = 0.3"),
            "friction.mu_static",
            "must be at least mu_kinetic = 0.4",
        ),
        (
            "negative",
            "mu_kinetic = ",
            Some("mu_kinetic = -0.1"),
            "friction.mu_kinetic",
            "must not be negative",
        ),
        (
            "nan",
            "mu_static = ",
            Some("mu_static = nan"),
            "friction.mu_static",
            "finite",
        ),
        (
            "mu",
            "slip = ",
            Some("mu = 0.5"),
            "friction.mu",
            "takes mu_static and mu_kinetic only",
        ),
    ];
    for (name, from, to, key, reason) in cases {
        let text = belt_edited(from, to);
        let (code, err) = check(name, &text);
        assert_eq!(code, 2, "{name}: {err}");
        let line = line_of(&text, to.unwrap());
        assert!(
            err.contains(&format!("scene.toml:{line}:")),
            "{name}: line {line}: {err}"
        );
        assert!(err.contains(key) && err.contains(reason), "{name}: {err}");
    }
    let (code, err) = check("missing", &belt_edited("mu_kinetic = ", None));
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("friction.mu_kinetic") && err.contains("required by law = \"stick-slip\""),
        "{err}"
    );
    // The contact-point slip of a rotating pad is refused where the slip is chosen.
    let src = std::fs::read_to_string(common::scene_path("paper/case3.toml")).unwrap();
    let text: String = src
        .lines()
        .map(|l| match l {
            l if l.starts_with("law = ") => "law = \"stick-slip\"\nmu_static = 0.6".to_string(),
            l if l.starts_with("mu = ") => "mu_kinetic = 0.39".to_string(),
            l if l.starts_with("slip = ") => "slip = \"contact-point\"".to_string(),
            l => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    let (code, err) = check("contact-point", &text);
    assert_eq!(code, 2, "{err}");
    let line = line_of(&text, "slip = ");
    assert!(
        err.contains(&format!("scene.toml:{line}:")) && err.contains("friction.slip"),
        "{err}"
    );
    assert!(err.contains("rotation locked"), "{err}");
    // With centre slip the same pad is accepted.
    let ok = text.replace("slip = \"contact-point\"", "slip = \"centre\"");
    assert_eq!(check("centre", &ok).0, 0);
}

#[test]
fn the_engine_holds_a_stuck_pad_as_the_ode_does() {
    // Case 3's pad turned and pulled as above, moving with the disc: both backends stick it,
    // with the same holding force, shares and moments (each from its own kinematics).
    let mut s = common::paper("case3", &[]);
    s.model.friction = Friction::StickSlip {
        mu_static: 0.6,
        mu_kinetic: 0.39,
    };
    let m = &s.model;
    let law = StickSlip::new(m).unwrap();
    let mut y = Simulation::new(m).initial_state().unwrap();
    y[0] += 2e-6;
    y[2] += 5e-5;
    y[3] = m.disc_speed;
    let mut q = vec![0.0; 3];
    law.loads(&y, &[true; 2], &[Phase::Stick], &mut q);
    let mut w = EngineWorld::new(m, &s.engine).unwrap();
    w.set_state(&y);
    w.evaluate().unwrap();
    let e = w.loads()[0];
    eprintln!("stuck pad loads: ode {q:?}, engine {e:?}");
    assert_eq!(e[0], 0.0, "the engine's stuck x-force");
    assert_eq!(q[0], 0.0, "the ODE's stuck x-force");
    assert!(q[2].abs() > 1.0, "a moment to compare: {}", q[2]);
    for i in 1..3 {
        assert!(
            rel(e[i], q[i]) < 1e-8,
            "load {i}: engine {} vs ode {}",
            e[i],
            q[i]
        );
    }
    // Pulled farther than mu_s N can hold, the engine lets go the same way.
    y[0] += 2e-4;
    assert!(law.margin(&y, &[true; 2], 0) > 0.0);
    w.set_state(&y);
    w.evaluate().unwrap();
    law.loads(
        &y,
        &[true; 2],
        &[law.broken_loose(&y, &[true; 2], 0)],
        &mut q,
    );
    let e = w.loads()[0];
    for i in 0..3 {
        assert!(
            rel(e[i], q[i]) < 1e-8,
            "slipping load {i}: engine {} vs ode {}",
            e[i],
            q[i]
        );
    }
}
