//! Physics tests of the model and the direct ODE backend: analytic solutions, the paper's
//! equations term by term, static equilibrium, energy, the two contact switches and Table 1.

use nalgebra::Vector2;
use squeal::analysis::{table, Statistics};
use squeal::laws::{ContactKinematics, ContactLaw, ContactSpring, Friction, Switch};
use squeal::mechanics::System;
use squeal::model::{
    Anchor, Body, Contact, CustomLaw, Face, Initial, Law, Model, Slip, Spring, Start,
};
use squeal::settings::Method;
use squeal::{Backend, Observer, Scene, Simulation};
use std::path::Path;

mod common;

use common::{paper, record_scene as record, Recorder};

/// A particle on one spring along x: a linear oscillator x'' = -(k/m) x, released at x = A,
/// built in code, with the integration `method` and its tolerance or step.
fn oscillator(method: Method, rtol: f64, dt: f64) -> (Model, squeal::Settings, f64, f64) {
    let (k, m, a) = (4.0e6, 0.8, 1e-4);
    let model = common::oscillator(k, m, Vector2::new(1.0, 0.0), a, true, 1.0);
    let mut set = common::settings(0.01, 1e-5);
    set.solver.method = method;
    set.solver.rtol = rtol;
    set.solver.atol = squeal::settings::Atol::Scalar(rtol * 1e-6);
    set.solver.dt = dt;
    (model, set, (k / m).sqrt(), a)
}

/// Max error of x(t) against A cos(w t), relative to A, and the RHS evaluations used.
fn oscillator_error(method: Method, rtol: f64, dt: f64) -> (f64, u64) {
    let (model, set, w, a) = oscillator(method, rtol, dt);
    let (r, stats) = common::record(&model, &set, Backend::Ode);
    let err =
        r.t.iter()
            .zip(&r.y)
            .map(|(t, y)| (y[0] - a * (w * t).cos()).abs())
            .fold(0.0, f64::max);
    (err / a, stats.rhs_evals)
}

#[test]
fn linear_oscillator_rk4_converges_at_fourth_order() {
    let e: Vec<f64> = [4e-6, 2e-6, 1e-6]
        .iter()
        .map(|&h| oscillator_error(Method::Rk4, 0.0 + 1e-9, h).0)
        .collect();
    eprintln!("RK4 oscillator errors at h = 4e-6, 2e-6, 1e-6: {e:?}");
    for w in e.windows(2) {
        let order = (w[0] / w[1]).log2();
        eprintln!("RK4 observed order {order:.3}");
        assert!(
            (3.8..4.2).contains(&order),
            "RK4 observed order {order} (errors {e:?})"
        );
    }
    assert!(e[2] < 1e-6, "RK4 error at h = 1e-6: {}", e[2]);
}

#[test]
fn linear_oscillator_dopri5_converges_at_fifth_order() {
    let (e1, n1) = oscillator_error(Method::Dopri5, 1e-7, 0.0 + 1e-7);
    let (e2, n2) = oscillator_error(Method::Dopri5, 1e-11, 0.0 + 1e-7);
    // Error against work: e ~ n^-5 for a fifth-order method.
    let order = (e1 / e2).ln() / (n2 as f64 / n1 as f64).ln();
    eprintln!("Dopri5 oscillator: {e1:e} at {n1} RHS evals (rtol 1e-7), {e2:e} at {n2} (rtol 1e-11): order {order:.2}");
    assert!(
        (4.3..6.0).contains(&order),
        "Dopri5 observed order {order} ({e1:e} at {n1} evals, {e2:e} at {n2})"
    );
    assert!(e2 < 1e-9, "Dopri5 error at rtol 1e-11: {e2:e}");
}

/// The paper's eq. 4, transcribed term by term with d and beta (theta0 = 0, both contacts
/// on the disc at y = 0), against the general assembly at many random states.
#[test]
fn equations_of_motion_match_the_papers_eq4_term_by_term() {
    let mut seed = 0x2545F4914F6CDD1Du64;
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for (a1, a2) in [
        (90.0, 180.0),
        (180.0, 90.0),
        (135.0, 135.0),
        (150.0, 150.0),
        (120.0, 100.0),
    ] {
        let s = paper("case3", &[("support.a1_deg", a1), ("support.a2_deg", a2)]);
        let m = &s.model;
        let sys = System::new(m);
        let b = &m.bodies[0];
        let (w, h) = (b.half_width, b.half_height);
        let d = w.hypot(h);
        let beta = (h / d).asin();
        let [x0, y0, _] = b.reference;
        let mu = m.friction.nominal_mu();
        let (k1, k2, l1, l2) = (
            m.springs[0].k,
            m.springs[1].k,
            m.springs[0].free_length,
            m.springs[1].free_length,
        );
        let (k3, k4) = (m.contacts[0].spring.k, m.contacts[1].spring.k);
        let (l3, l4) = (
            m.contacts[0].spring.free_length,
            m.contacts[1].spring.free_length,
        );
        let sigma = match m.contacts[0].spring.switch {
            Switch::Smooth { sigma } => sigma,
            Switch::Hard => unreachable!(),
        };
        let (e1, e2) = ((a1 as f64).to_radians(), (a2 as f64).to_radians());
        for _ in 0..200 {
            // Motion about the reference: x, y up to 0.2 mm, theta up to 5 mrad.
            let (x, y, th) = (2e-4 * rnd(), 1e-4 * rnd(), 5e-3 * rnd());
            let (vx, vy, om) = (0.5 * rnd(), 0.5 * rnd(), 20.0 * rnd());
            let state = [x0 + x, y0 + y, th, vx, vy, om];
            // Eq. 1a/1b: fixed and free ends of k1, k2 (k2 mirrored).
            let rf1 = Vector2::new(
                x0 - d * beta.cos() + l1 * e1.cos(),
                y0 + d * beta.sin() + l1 * e1.sin(),
            );
            let r1 = Vector2::new(
                x0 + x - d * (beta - th).cos(),
                y0 + y + d * (beta - th).sin(),
            );
            let rf2 = Vector2::new(
                x0 + d * beta.cos() - l2 * e2.cos(),
                y0 + d * beta.sin() + l2 * e2.sin(),
            );
            let r2 = Vector2::new(
                x0 + x + d * (beta + th).cos(),
                y0 + y + d * (beta + th).sin(),
            );
            // Eq. 2.
            let hooke = |r: Vector2<f64>, rf: Vector2<f64>, k: f64, l: f64| {
                -k * ((r - rf).norm() - l) * (r - rf) / (r - rf).norm()
            };
            let (f1, f2) = (hooke(r1, rf1, k1, l1), hooke(r2, rf2, k2, l2));
            // Contact springs: lengths of the vertical springs at C3, C4 above the disc (y = 0).
            let len3 = y0 + y - d * (beta + th).sin();
            let len4 = y0 + y - d * (beta - th).sin();
            let f3 = k3 * (l3 - len3);
            let f4 = k4 * (l4 - len4);
            // Eq. 6.
            let h3 = (1.0 - (sigma * (len3 - l3)).tanh()) / 2.0;
            let h4 = (1.0 - (sigma * (len4 - l4)).tanh()) / 2.0;
            let muv = mu * (5.0 - vx).signum();
            // Eq. 4a-c.
            let ax = (f1.x + f2.x + muv * h3 * f3 + muv * h4 * f4) / b.mass;
            let ay = (f1.y + f2.y + h3 * f3 + h4 * f4) / b.mass;
            let ath = (-f1.x * d * (beta - th).sin()
                - f1.y * d * (beta - th).cos()
                - f2.x * d * (beta + th).sin()
                + f2.y * d * (beta + th).cos()
                - h3 * f3 * d * (beta + th).cos()
                + muv * h3 * f3 * d * (beta + th).sin()
                + h4 * f4 * d * (beta - th).cos()
                + muv * h4 * f4 * d * (beta - th).sin())
                / b.inertia;
            let mut dy = [0.0; 6];
            sys.derivative(&state, &[true; 8], &mut dy);
            let scale_f = (k1 + k3) * 3e-4 / b.mass;
            for (got, want, what) in [
                (dy[3], ax, "x''"),
                (dy[4], ay, "y''"),
                (dy[5], ath, "theta''"),
            ] {
                let scale = if what == "theta''" {
                    scale_f * d * b.mass / b.inertia
                } else {
                    scale_f
                };
                assert!(
                    (got - want).abs() <= 1e-12 * scale,
                    "{what} at a1 = {a1}, a2 = {a2}: {got} vs paper {want}"
                );
            }
            assert_eq!(&dy[..3], &[vx, vy, om]);
        }
    }
}

/// Prior model released from reference: Fc swings between 1 and 2 ky/(ky + k3) - 1.
#[test]
fn prior_model_matches_its_closed_form() {
    for (case, mean, pp) in [
        (1, 0.67, 0.67),
        (2, 0.67, 0.67),
        (3, 0.67, 0.67),
        (4, 0.50, 1.00),
    ] {
        let s = paper(&format!("prior-case{case}"), &[]);
        let m = &s.model;
        let r = record(&s);
        let fc: Vec<f64> = r.f.iter().map(|f| f[0]).collect();
        let a = [m.springs[0].k, m.springs[1].k];
        let sa = |deg: f64| deg.to_radians().sin().powi(2);
        let angles = [[90.0, 180.0], [180.0, 90.0], [135.0, 135.0], [150.0, 150.0]][case - 1];
        let ky = a[0] * sa(angles[0]) + a[1] * sa(angles[1]);
        let k3 = m.contacts[0].spring.k;
        let low = 2.0 * ky / (ky + k3) - 1.0;
        let (mn, mx) = fc
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        assert!((mx - 1.0).abs() < 1e-3, "case {case}: Fc max {mx}");
        assert!(
            (mn - low).abs() < 2e-3,
            "case {case}: Fc min {mn}, closed form {low}"
        );
        let avg = fc.iter().sum::<f64>() / fc.len() as f64;
        assert!(
            (avg - mean).abs() < 0.01 && (mx - mn - pp).abs() < 0.01,
            "case {case}: mean {avg}, pp {}",
            mx - mn
        );
    }
}

#[test]
fn frictionless_equilibrium_balances_forces_and_moments() {
    for case in 1..=4 {
        let s = paper(&format!("case{case}"), &[]);
        let eq = squeal::mechanics::statics::equilibrium(&s.model, s.model.friction.off()).unwrap();
        // Independent check of the residual with the assembly, mu = 0.
        let sys = System::with_friction(&s.model, Friction::Coulomb { mu: 0.0 });
        let mut q = [0.0; 9];
        sys.loads(&eq.state, &[true; 8], &mut q);
        let d = s.model.bodies[0]
            .half_width
            .hypot(s.model.bodies[0].half_height);
        let p0 = s.model.pretension;
        assert!(
            q[0].abs() < 1e-9 * p0 && q[1].abs() < 1e-9 * p0 && q[2].abs() < 1e-9 * p0 * d,
            "case {case}: residual {q:?}"
        );
        assert!(eq.residual < 1e-9);
        eprintln!(
            "case {case}: frictionless equilibrium residual {:e} P0 after {} Newton iterations",
            eq.residual, eq.iterations
        );
    }
}

/// Energy observer over a run.
struct EnergyDrift<'m> {
    sys: System<'m>,
    e0: Option<f64>,
    worst: f64,
    min_force: f64,
}

impl Observer for EnergyDrift<'_> {
    fn sample(&mut self, _t: f64, y: &[f64], f: &[f64]) -> std::io::Result<()> {
        let e = self.sys.energy(y);
        let e0 = *self.e0.get_or_insert(e);
        self.worst = self.worst.max(((e - e0) / e0).abs());
        self.min_force = f.iter().copied().fold(self.min_force, f64::min);
        Ok(())
    }
}

#[test]
fn energy_is_conserved_without_friction_while_in_contact() {
    for case in [3, 4] {
        let mut s = paper(
            &format!("case{case}"),
            &[
                ("friction.mu", 0.0),
                ("initial.perturbation.vy", 0.02),
                ("initial.perturbation.omega", 2.0),
                ("solver.rtol", 1e-12),
            ],
        );
        // Hard switch: the stored energy is exactly the springs' while compressed.
        for c in &mut s.model.contacts {
            c.spring.switch = Switch::Hard;
        }
        let model = s.model.clone();
        let mut obs = EnergyDrift {
            sys: System::new(&model),
            e0: None,
            worst: 0.0,
            min_force: f64::INFINITY,
        };
        squeal::simulate(&s, Backend::Ode, &mut obs).unwrap();
        assert!(
            obs.min_force > 0.05,
            "case {case}: the premise (always in contact) fails: min N/P0 {}",
            obs.min_force
        );
        eprintln!(
            "case {case}, mu = 0: relative energy drift over 0.01 s {:e}",
            obs.worst
        );
        assert!(
            obs.worst < 1e-8,
            "case {case}: relative energy drift {:e}",
            obs.worst
        );
    }
}

/// The smooth switch (eq. 6) tends to the hard one (eq. 5, events) as sigma grows.
#[test]
fn smooth_switch_converges_to_hard_switch_with_events() {
    // Case 2 released from reference: the leading edge separates and lands again.
    let base = [("friction.mu", 0.39)];
    let mut hard = paper("case2", &base);
    hard.model.initial.start = Start::Reference;
    for c in &mut hard.model.contacts {
        c.spring.switch = Switch::Hard;
    }
    let h = record(&hard);
    let lost = h.f.iter().filter(|f| f[0] <= 0.0).count();
    assert!(
        lost > 100,
        "premise: the leading edge must lose contact (lost for {lost} samples)"
    );
    let mut diffs = Vec::new();
    for sigma in [1e4, 1e5, 1e6, 1e7] {
        // Set on the model: sigma = 1e4 and 1e5 are wider than a scene accepts (1/sigma at
        // most 0.1 P0/k); this study is where that rule's factor comes from.
        let mut s = paper("case2", &base);
        for c in &mut s.model.contacts {
            c.spring.switch = Switch::Smooth { sigma };
        }
        s.model.initial.start = Start::Reference;
        let r = record(&s);
        let d =
            r.f.iter()
                .zip(&h.f)
                .flat_map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).abs()))
                .fold(0.0, f64::max);
        diffs.push(d);
    }
    eprintln!("max |n_smooth - n_hard| for sigma = 1e4, 1e5, 1e6, 1e7: {diffs:?}");
    for w in diffs.windows(2) {
        assert!(
            w[1] < 0.7 * w[0],
            "no convergence as sigma grows: {diffs:?}"
        );
    }
    assert!(diffs[3] < 1e-2, "sigma = 1e7 still differs by {}", diffs[3]);
}

#[test]
fn table1_reproduces_the_paper() {
    let rows = table::reproduce(Backend::Ode).unwrap();
    for (r, p) in rows.iter().zip(table::PAPER_TABLE1.iter()) {
        if r.case == 1 {
            assert!(
                r.trailing.max > 3.0,
                "case 1: trailing peak {}",
                r.trailing.max
            );
            assert!(
                r.leading.max > 0.5,
                "case 1: leading impacts {}",
                r.leading.max
            );
            assert!(
                r.leading.in_contact < 0.5 && r.trailing.in_contact < 0.5,
                "case 1: contact most of the time"
            );
        } else {
            for (ours, theirs, what) in [
                (r.leading.mean, p.leading_mean.unwrap(), "n3 mean"),
                (r.leading.pp, p.leading_pp, "n3 pp"),
                (r.trailing.mean, p.trailing_mean.unwrap(), "n4 mean"),
                (r.trailing.pp, p.trailing_pp, "n4 pp"),
            ] {
                assert!(
                    (ours - theirs).abs() < 0.02,
                    "case {}: {what} {ours} vs paper {theirs}",
                    r.case
                );
            }
        }
        assert!(
            (r.prior.mean - p.prior_mean).abs() < 0.02 && (r.prior.pp - p.prior_pp).abs() < 0.02,
            "prior case {}",
            r.case
        );
    }
}

#[test]
fn case1_loses_contact_most_of_the_time() {
    let s = paper("case1", &[]);
    let mut st = Statistics::new(&s.model, 0.0);
    squeal::simulate(&s, Backend::Ode, &mut st).unwrap();
    let f = st.states()["pad"];
    assert!(
        f.none > 0.5,
        "case 1: both edges off the disc only {} of the time",
        f.none
    );
    assert!((f.both + f.leading_only + f.trailing_only + f.none - 1.0).abs() < 1e-12);
}

#[test]
fn case3_stays_in_contact_with_leading_above_trailing() {
    let s = paper("case3", &[]);
    let mut st = Statistics::new(&s.model, 0.0);
    squeal::simulate(&s, Backend::Ode, &mut st).unwrap();
    let (l, t) = (
        st.contact("leading").unwrap(),
        st.contact("trailing").unwrap(),
    );
    assert_eq!(st.states()["pad"].both, 1.0);
    assert!(l.mean > t.mean && l.min > 0.0 && t.min > 0.0);
}

#[test]
fn contact_point_slip_changes_little_in_the_paper_cases() {
    // MODEL.md: Vrel stays above 2.5 m/s, so where slip is measured does not matter.
    let a = record(&paper("case3", &[]));
    let mut s = paper("case3", &[]);
    s.model.slip = Slip::ContactPoint;
    let b = record(&s);
    let d =
        a.f.iter()
            .zip(&b.f)
            .flat_map(|(x, y)| x.iter().zip(y).map(|(p, q)| (p - q).abs()))
            .fold(0.0, f64::max);
    assert!(d < 1e-9, "slip point changed the forces by {d}");
    let vmin = a.y.iter().map(|y| 5.0 - y[3]).fold(f64::INFINITY, f64::min);
    assert!(vmin > 2.5, "Vrel fell to {vmin}");
}

#[test]
fn same_scene_same_numbers() {
    let a = record(&paper("case2", &[]));
    let b = record(&paper("case2", &[]));
    assert_eq!(a.y, b.y);
    assert_eq!(a.f, b.f);
}

#[test]
fn contact_spring_laws_are_those_of_the_paper() {
    let c = ContactSpring {
        k: 1e7,
        free_length: 5e-3,
        switch: Switch::Smooth { sigma: 1e6 },
        c: 0.0,
    };
    let l = 4.95e-3;
    assert!((c.normal_force(l) - 1e7 * 5e-5 * (1.0 - (1e6f64 * -5e-5).tanh()) / 2.0).abs() < 1e-9);
}

/// The general scene form, written out for case 3 (one body, the paper's corners and angles,
/// a2 = 135 mirrored is 45 from +x), gives the same model and the same run as `model = "pad3"`.
#[test]
fn general_form_reproduces_the_pad3_model() {
    let pad3 = paper("case3", &[]);
    let src = std::fs::read_to_string(format!(
        "{}/scenes/paper/case3.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let tail = &src[src.find("[friction]").unwrap()..];
    let general = format!(
        r#"model = "general"
t_end = 0.01
pretension = 1000.0
[[bodies]]
name = "pad"
width = 0.100
height = 0.0614
mass = 0.80
inertia = 7.5276e-4
[[springs]]
name = "k1"
body = "pad"
corner = "top-left"
angle_deg = 135.0
k = 2.0e7
free_length = 0.05
[[springs]]
name = "k2"
body = "pad"
corner = "top-right"
angle_deg = 45.0
k = 2.0e7
free_length = 0.05
[[contacts]]
name = "leading"
body = "pad"
corner = "bottom-left"
face = "top"
k = 1.0e7
free_length = 0.005
sigma = 1.0e6
[[contacts]]
name = "trailing"
body = "pad"
corner = "bottom-right"
face = "top"
k = 1.0e7
free_length = 0.005
sigma = 1.0e6
{tail}"#
    );
    let g = Scene::parse(&general, Path::new("general-case3.toml")).unwrap();
    assert_eq!(g.model.bodies[0].reference, pad3.model.bodies[0].reference);
    for (a, b) in g.model.springs.iter().zip(&pad3.model.springs) {
        let (Anchor::Ground(p), Anchor::Ground(q)) = (&a.anchor, &b.anchor) else {
            panic!("ground anchors")
        };
        assert!((p - q).norm() < 1e-15, "anchor {p} vs {q}");
    }
    assert_eq!(g.model.contacts, pad3.model.contacts);
    let (a, b) = (record(&g), record(&pad3));
    let d =
        a.f.iter()
            .zip(&b.f)
            .flat_map(|(x, y)| x.iter().zip(y).map(|(p, q)| (p - q).abs()))
            .fold(0.0, f64::max);
    assert!(d < 1e-9, "general and pad3 forms differ by {d}");
}

#[test]
fn two_pad_caliper_scene_runs_and_balances() {
    let path = format!("{}/scenes/caliper/two-pad.toml", env!("CARGO_MANIFEST_DIR"));
    let s = Scene::load(Path::new(&path)).unwrap();
    assert_eq!(s.model.bodies.len(), 3);
    let eq =
        squeal::mechanics::statics::equilibrium(&s.model, Friction::Coulomb { mu: 0.0 }).unwrap();
    assert!(eq.residual < 1e-9);
    let mut st = Statistics::new(&s.model, 0.0);
    squeal::simulate(&s, Backend::Ode, &mut st).unwrap();
    // The caliper is free in y but for a soft bracket: the two pads' clamping forces balance
    // through it, so the inner and outer pads carry (nearly) the same total force.
    let total = |names: [&str; 2]| {
        names
            .iter()
            .map(|n| st.contact(n).unwrap().mean)
            .sum::<f64>()
    };
    let (inner, outer) = (
        total(["inner.leading", "inner.trailing"]),
        total(["outer.leading", "outer.trailing"]),
    );
    assert!(
        (inner - outer).abs() < 1e-3 * inner,
        "inner {inner} vs outer {outer}"
    );
    assert_eq!(st.states().len(), 2);
}

#[test]
fn integer_keys_can_be_overridden() {
    let s = paper(
        "case3",
        &[("engine.substeps", 4.0), ("solver.max_steps", 1000.0)],
    );
    assert_eq!(s.engine.substeps, 4);
    assert_eq!(s.solver.max_steps, 1000);
    let src = std::fs::read_to_string(format!(
        "{}/scenes/paper/case3.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let e = Scene::parse_with(
        &src,
        Path::new("case3.toml"),
        &[("engine.substeps".into(), 2.5)],
    )
    .unwrap_err();
    assert_eq!(e.key.as_deref(), Some("engine.substeps"), "{e}");
}

#[test]
fn regularised_coulomb_equals_coulomb_while_sliding_fast() {
    // Vrel stays above 2.5 m/s in case 3, where tanh(Vrel / 1e-4) is 1 to the last bit.
    let src = std::fs::read_to_string(format!(
        "{}/scenes/paper/case3.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    let reg = src.replace(
        "law = \"coulomb\"",
        "law = \"regularised\"\nv_regularise = 1.0e-4",
    );
    let a = record(&Scene::parse(&reg, Path::new("reg.toml")).unwrap());
    let b = record(&paper("case3", &[]));
    assert_eq!(a.f, b.f);
    assert_eq!(
        Friction::Regularised {
            mu: 0.4,
            v_reg: 0.01
        }
        .mu(0.005),
        0.4 * 0.5f64.tanh()
    );
}

/// Regression: a loose tolerance with the default atol used to fail at t = 0 (Hairer's
/// first-step guess fell below the step floor because x and vx start at zero).
#[test]
fn loose_tolerances_start_and_finish() {
    for rtol in [1e-2, 1e-3, 1e-5] {
        let s = paper("case3", &[("solver.rtol", rtol)]);
        let mut st = Statistics::new(&s.model, 0.0);
        squeal::simulate(&s, Backend::Ode, &mut st).unwrap_or_else(|e| panic!("rtol {rtol}: {e}"));
        let l = st.contact("leading").unwrap();
        assert!(
            (l.mean - 0.5447).abs() < 0.05,
            "rtol {rtol}: leading mean {}",
            l.mean
        );
    }
}

// ---------------------------------------------------------------- a custom contact law

/// A contact that stiffens with compression d = L - l: N = k d + k3 d^3 while in contact, zero
/// once off (a hard switch, so the ODE locates its events), friction mu(v) N.
#[derive(Debug)]
struct Stiffening {
    k: f64,
    k3: f64,
    free_length: f64,
    friction: Friction,
}

impl ContactLaw for Stiffening {
    fn forces(&self, c: &ContactKinematics) -> (f64, f64) {
        self.forces_frozen(c, c.l < self.free_length)
    }
    fn gap(&self, l: f64) -> Option<f64> {
        Some(l - self.free_length)
    }
    fn forces_frozen(&self, c: &ContactKinematics, engaged: bool) -> (f64, f64) {
        let d = self.free_length - c.l;
        let n = if engaged {
            self.k * d + self.k3 * d * d * d
        } else {
            0.0
        };
        (n, self.friction.mu(c.v_slip) * n)
    }
}

/// Numbers of the particle on one contact (SI): contact k, k3, L; vertical support ks, L1,
/// compressed by 0.02 m + (the contact's compression); horizontal support k2, unstretched at
/// the stiffening law's equilibrium; mass.
const PK: f64 = 1.0e7;
const PK3: f64 = 1.0e15;
const PL: f64 = 0.005;
const PKS: f64 = 1.0e5;
const PL1: f64 = 0.05;
const PK2: f64 = 1.0e5;
const PM: f64 = 0.5;
/// Compression at which k d = k3 d^3 (= 1000 N each): the stiffening law's equilibrium.
const PD: f64 = 1.0e-4;

/// A particle pressed onto the disc by a vertical support spring (anchor above it), held in x
/// by a horizontal one, on one contact with the paper's law or (`stiffening`) the cubic one.
fn particle_on_one_contact(stiffening: bool) -> Model {
    let y_eq = PL - PD;
    // Support length at y_eq: L1 - 0.02, so ks 0.02 = 2000 N = k PD + k3 PD^3.
    let ya = y_eq + PL1 - 0.02;
    let spring = ContactSpring {
        k: PK,
        free_length: PL,
        switch: Switch::Hard,
        c: 0.0,
    };
    let law = if stiffening {
        Law::Custom(CustomLaw::new(Stiffening {
            k: PK,
            k3: PK3,
            free_length: PL,
            friction: Friction::Coulomb { mu: 0.3 },
        }))
    } else {
        Law::Paper
    };
    Model {
        name: "particle".into(),
        bodies: vec![Body {
            name: "mass".into(),
            mass: PM,
            inertia: 1.0,
            half_width: 0.01,
            half_height: 0.01,
            locked_rotation: true,
            reference: [0.0, PL - 1.5e-4, 0.0],
        }],
        springs: vec![
            Spring {
                name: "ks".into(),
                body: 0,
                point: Vector2::zeros(),
                anchor: Anchor::Ground(Vector2::new(0.0, ya)),
                k: PKS,
                free_length: PL1,
                c: 0.0,
            },
            Spring {
                name: "k2".into(),
                body: 0,
                point: Vector2::zeros(),
                anchor: Anchor::Ground(Vector2::new(0.05, y_eq)),
                k: PK2,
                free_length: 0.05,
                c: 0.0,
            },
        ],
        contacts: vec![Contact {
            name: "contact".into(),
            body: 0,
            point: Vector2::zeros(),
            face: Face {
                level: 0.0,
                normal: 1.0,
            },
            spring,
            law,
        }],
        disc_speed: 1.0,
        friction: Friction::Coulomb { mu: 0.3 },
        slip: Slip::Centre,
        pretension: 2000.0,
        initial: Initial {
            start: Start::FrictionlessEquilibrium,
            perturbation: [0.0; 6],
        },
        rayleigh: None,
    }
}

#[test]
fn a_custom_contact_law_moves_the_static_equilibrium_as_its_force_law_predicts() {
    use squeal::mechanics::statics::equilibrium;
    // Hand calculation, frictionless: ks (c - d) = N(d), with c = 0.02 + PD the support's
    // compression plus the contact's at the stiffening equilibrium. Cubic law: d = PD exactly
    // (ks 0.02 = 2000 = k PD + k3 PD^3); paper's linear law: d = ks c / (ks + k).
    let cubic = particle_on_one_contact(true);
    let eq = equilibrium(&cubic, cubic.friction.off()).unwrap();
    let d = PL - eq.state[1];
    println!("cubic law: d = {d:e} m (hand: {PD:e})");
    assert!((d - PD).abs() < 1e-12, "d = {d:e}");
    assert!(eq.state[0].abs() < 1e-12, "no friction, no x offset");
    let linear = particle_on_one_contact(false);
    let eq = equilibrium(&linear, linear.friction.off()).unwrap();
    let d_lin = PL - eq.state[1];
    let hand = PKS * (0.02 + PD) / (PKS + PK);
    println!("paper law: d = {d_lin:e} m (hand: {hand:e})");
    // The horizontal spring tilts by PD - d at this equilibrium: a 2e-12 m effect.
    assert!((d_lin - hand).abs() < 1e-11, "d = {d_lin:e}");
    // The linear law sits twice as deep: the stiffening law really is what the statics see.
    assert!(d_lin > 1.9 * d);
}

#[test]
fn stability_linearises_a_custom_contact_law() {
    use squeal::analysis::stability::{eigenvalues, linearise};
    // Vertical stiffness at the frictionless equilibrium: support ks plus the law's slope
    // dN/dd = k + 3 k3 d^2 (the horizontal spring carries no tension there).
    for (stiffening, slope) in [(true, PK + 3.0 * PK3 * PD * PD), (false, PK)] {
        let m = particle_on_one_contact(stiffening);
        let lin = linearise(&m, m.friction.off()).unwrap();
        let w_max = eigenvalues(&lin.matrix)
            .unwrap()
            .iter()
            .map(|s| s.im)
            .fold(0.0, f64::max);
        let want = ((PKS + slope) / PM).sqrt();
        println!("stiffening {stiffening}: omega {w_max:e} vs hand {want:e}");
        assert!((w_max - want).abs() < 1e-6 * want, "{w_max} vs {want}");
    }
}

/// Case 3 with the stiffening law at both contacts (half as stiff again at the pretension).
fn case3_stiffening() -> (Model, squeal::Settings) {
    let s = paper("case3", &[]);
    let mut m = s.model.clone();
    for c in &mut m.contacts {
        let d0 = m.pretension / c.spring.k;
        c.law = Law::Custom(CustomLaw::new(Stiffening {
            k: c.spring.k,
            k3: 0.5 * c.spring.k / (d0 * d0),
            free_length: c.spring.free_length,
            friction: m.friction,
        }));
    }
    (m, squeal::simulation::scene_settings(&s))
}

#[test]
fn a_custom_contact_law_gives_the_same_history_on_both_backends() {
    let (m, set) = case3_stiffening();
    let mut ode = Recorder::default();
    Simulation::new(&m)
        .settings(set.clone())
        .run(Backend::Ode, &mut ode)
        .unwrap();
    let mut eng = Recorder::default();
    Simulation::new(&m)
        .settings(set.clone())
        .run(Backend::Engine, &mut eng)
        .unwrap();
    let paper_run = record(&paper("case3", &[]));
    let diff = common::max_force_difference;
    let backends = diff(&ode, &eng);
    let law = diff(&ode, &paper_run);
    println!(
        "stiffening case 3: max |ode - engine| = {backends:e}, max |stiffening - paper| = {law:e}"
    );
    // The engine's agreement at its default step, as for the paper's law.
    assert!(backends < 5e-3, "{backends:e}");
    // The law changes the history far more than the backends differ: both really use it.
    assert!(law > 100.0 * backends, "{law:e} vs {backends:e}");
}
