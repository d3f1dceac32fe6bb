//! DOP853 against closed-form solutions (convergence order of the step and of its dense
//! output, error against tolerance, cost against Dopri5) and against Dopri5 on case 3.

use nalgebra::{SVector, Vector2};
use squeal::laws::Switch;
use squeal::model::Start;
use squeal::ode::{Dop853, Dopri5, Options, StepError, Stepper};
use squeal::settings::Method;
use squeal::{Backend, Observer, Scene};
use std::f64::consts::PI;
use std::path::Path;

const W: f64 = 3.0;

fn osc(_t: f64, y: &SVector<f64, 2>) -> SVector<f64, 2> {
    Vector2::new(y[1], -W * W * y[0])
}

/// Exact oscillator solution from x(0) = 1, v(0) = 0.
fn exact(t: f64) -> SVector<f64, 2> {
    let (s, c) = (W * t).sin_cos();
    Vector2::new(c, -W * s)
}

/// Error in the oscillator's natural norm (x, v/w); the amplitude is 1.
fn err(y: &SVector<f64, 2>, t: f64) -> f64 {
    let e = exact(t);
    ((y[0] - e[0]).powi(2) + ((y[1] - e[1]) / W).powi(2)).sqrt()
}

fn run_to<const N: usize, S: Stepper<N>>(
    s: &mut S,
    f: &mut impl FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
    t_end: f64,
) -> Result<(), StepError> {
    while s.t() != t_end {
        s.step(f, t_end)?;
    }
    Ok(())
}

/// Five periods of the oscillator.
fn t_end() -> f64 {
    5.0 * 2.0 * PI / W
}

/// Options under which the adaptive stepper takes constant steps h: the tolerance accepts
/// every step and h_max caps the controller's growth.
fn fixed(h: f64) -> Options {
    Options {
        rtol: 1e3,
        atol: 1e3,
        h_init: Some(h),
        h_max: h,
        ..Options::default()
    }
}

fn tol(rtol: f64) -> Options {
    Options {
        rtol,
        atol: rtol * 1e-3,
        ..Options::default()
    }
}

/// Observed orders log2(e_k / e_{k+1}) of errors at halved step sizes.
fn orders(errs: &[f64]) -> Vec<f64> {
    errs.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
}

#[test]
fn global_error_at_fixed_steps_is_eighth_order() {
    let te = t_end();
    let mut errs = Vec::new();
    for n in [20u64, 40, 80, 160] {
        let mut s = Dop853::new(0.0, Vector2::new(1.0, 0.0), fixed(te / n as f64));
        run_to(&mut s, &mut osc, te).unwrap();
        assert_eq!(s.stats().steps, n, "constant steps landing on t_end");
        assert_eq!(s.stats().rejected, 0);
        // One start-up evaluation, then 11 + 1 (FSAL) + 3 (dense) per step.
        assert_eq!(s.stats().rhs_evals, 1 + 15 * n);
        errs.push(err(s.y(), te));
    }
    let p = orders(&errs);
    eprintln!("DOP853 fixed-step global errors {errs:?}, orders {p:.3?}");
    assert!(p.iter().all(|p| (7.7..8.4).contains(p)), "orders {p:?}");
}

#[test]
fn local_errors_of_step_and_dense_output() {
    // One step from the exact state: the step's local error is O(h^9) (order 8), the dense
    // output's inside the step O(h^8) (order 7).
    let (mut step, mut dense) = (Vec::new(), Vec::new());
    for h in [0.4, 0.2, 0.1, 0.05] {
        let mut s = Dop853::new(0.0, Vector2::new(1.0, 0.0), fixed(h));
        s.step(&mut osc, 10.0).unwrap();
        assert_eq!((s.t_prev(), s.t()), (0.0, h));
        // At h = 0.05 the step's error (2e-15) nears rounding: leave it out of the fit.
        if h > 0.05 {
            step.push(err(s.y(), h));
        }
        dense.push(err(&s.dense(0.5 * h), 0.5 * h));
        // The dense output reproduces both ends of the step.
        assert!((s.dense(0.0) - Vector2::new(1.0, 0.0)).norm() < 1e-15);
        assert!((s.dense(h) - s.y()).norm() < 1e-15);
    }
    let (ps, pd) = (orders(&step), orders(&dense));
    eprintln!("DOP853 local step errors {step:?}, orders {ps:.3?}");
    eprintln!("DOP853 local dense errors (midpoint) {dense:?}, orders {pd:.3?}");
    assert!(ps.iter().all(|p| (8.6..9.5).contains(p)), "step {ps:?}");
    assert!(pd.iter().all(|p| (7.6..8.5).contains(p)), "dense {pd:?}");
}

#[test]
fn dense_output_between_adaptive_steps() {
    let te = t_end();
    for rtol in [1e-7, 1e-10, 1e-13] {
        let mut s = Dop853::new(0.0, Vector2::new(1.0, 0.0), tol(rtol));
        let (mut node, mut dense): (f64, f64) = (0.0, 0.0);
        while s.t() != te {
            s.step(&mut osc, te).unwrap();
            let (a, b) = (s.t_prev(), s.t());
            node = node.max(err(s.y(), b));
            for k in 1..10 {
                let t = a + (b - a) * k as f64 / 10.0;
                dense = dense.max(err(&s.dense(t), t));
            }
        }
        eprintln!("DOP853 rtol {rtol:e}: max node error {node:.3e}, max dense error {dense:.3e}");
        // The interpolant adds no more than the integration error already present.
        assert!(
            dense < 2.0 * node + 1e-15,
            "dense {dense:e} vs node {node:e}"
        );
    }
}

#[test]
fn error_tracks_tolerance_and_beats_dopri5_cost() {
    let te = t_end();
    for rtol in [1e-6, 1e-8, 1e-10, 1e-12] {
        let mut s = Dop853::new(0.0, Vector2::new(1.0, 0.0), tol(rtol));
        run_to(&mut s, &mut osc, te).unwrap();
        let mut d = Dopri5::new(0.0, Vector2::new(1.0, 0.0), tol(rtol));
        run_to(&mut d, &mut osc, te).unwrap();
        let (es, ed) = (err(s.y(), te), err(d.y(), te));
        let (ss, sd) = (s.stats(), d.stats());
        eprintln!("rtol {rtol:e}: DOP853 error {es:.3e} {ss:?}; Dopri5 error {ed:.3e} {sd:?}");
        // Tolerance proportionality: the global error follows rtol.
        assert!(es < 10.0 * rtol && es > 0.1 * rtol, "error {es:e}");
        // 1 start-up + 1 HINIT evaluation, 15 per accepted and 11 per rejected step.
        assert_eq!(ss.rhs_evals, 2 + 15 * ss.steps + 11 * ss.rejected);
        // At equal accuracy the 8th-order method needs fewer evaluations.
        assert!(es < 2.0 * ed, "DOP853 {es:e} vs Dopri5 {ed:e}");
        assert!(ss.rhs_evals < sd.rhs_evals, "{ss:?} vs {sd:?}");
    }
}

#[test]
fn lands_on_stops_integrates_backwards_and_restarts() {
    let mut f = |_t: f64, y: &SVector<f64, 1>| -y;
    let y0 = SVector::<f64, 1>::new(1.0);
    let mut s = Dop853::new(0.0, y0, tol(1e-10));
    for k in 1..=10 {
        let tk = 0.1 * k as f64;
        run_to(&mut s, &mut f, tk).unwrap();
        assert_eq!(s.t(), tk);
        assert!((s.y()[0] - (-tk).exp()).abs() < 1e-10 * (-tk).exp());
    }
    let before = s.stats();
    s.step(&mut f, 1.0).unwrap();
    assert_eq!(s.stats(), before, "a step to the current time is a no-op");
    run_to(&mut s, &mut f, 0.0).unwrap();
    assert_eq!(s.t(), 0.0);
    assert!((s.y()[0] - 1.0).abs() < 1e-9, "back at t = 0: {}", s.y()[0]);

    // Restart with a new right-hand side (as after an event): y' = -2y from (0.5, e^-0.5).
    let mut s = Dop853::new(0.0, y0, tol(1e-10));
    run_to(&mut s, &mut f, 0.5).unwrap();
    let ym = SVector::<f64, 1>::new((-0.5f64).exp());
    s.restart(0.5, ym);
    assert_eq!((s.t(), s.t_prev()), (0.5, 0.5));
    assert_eq!(s.dense(0.5), ym);
    let st0 = s.stats();
    let mut g = |_t: f64, y: &SVector<f64, 1>| -2.0 * y;
    s.step(&mut g, 2.0).unwrap();
    // FSAL forgotten: one fresh first stage, no new HINIT.
    let st1 = s.stats();
    let (acc, rej) = (st1.steps - st0.steps, st1.rejected - st0.rejected);
    assert_eq!(st1.rhs_evals, st0.rhs_evals + 1 + 15 * acc + 11 * rej);
    run_to(&mut s, &mut g, 2.0).unwrap();
    let want = (-0.5f64 - 3.0).exp();
    assert!(
        (s.y()[0] - want).abs() < 1e-9 * want,
        "{} vs {want}",
        s.y()[0]
    );
}

#[test]
fn blow_up_and_step_budget_are_reported() {
    // y' = y^2 from 1 blows up at t = 1.
    let mut f = |_t: f64, y: &SVector<f64, 1>| SVector::<f64, 1>::new(y[0] * y[0]);
    let mut s = Dop853::new(0.0, SVector::<f64, 1>::new(1.0), Options::default());
    let t = match run_to(&mut s, &mut f, 2.0) {
        Err(StepError::NonFinite { t }) | Err(StepError::StepSizeUnderflow { t, .. }) => t,
        other => panic!("expected a non-finite state or an underflow, got {other:?}"),
    };
    assert!(t > 0.99 && t < 1.0 + 1e-3, "reported t = {t}");
    assert_eq!(s.t(), t, "the stepper stays at the last accepted point");
    assert!(s.y()[0].is_finite());

    let opts = Options {
        max_steps: 10,
        ..Options::default()
    };
    let mut s = Dop853::new(0.0, Vector2::new(1.0, 0.0), opts);
    match run_to(&mut s, &mut osc, 1e3) {
        Err(StepError::TooManySteps { steps, .. }) => assert_eq!(steps, 10),
        other => panic!("expected too many steps, got {other:?}"),
    }
}

/// Case 3 of the paper with `method` and tolerances replaced.
fn case3(method: &str, rtol: f64, atol: f64) -> Scene {
    paper("case3", method, rtol, atol)
}

/// A paper case with `method` and tolerances replaced.
fn paper(case: &str, method: &str, rtol: f64, atol: f64) -> Scene {
    let path = format!("{}/scenes/paper/{case}.toml", env!("CARGO_MANIFEST_DIR"));
    let src = std::fs::read_to_string(&path).unwrap();
    assert!(src.contains("method = \"dopri5\""));
    let src = src.replace("method = \"dopri5\"", &format!("method = \"{method}\""));
    let ov = [
        ("solver.rtol".to_string(), rtol),
        ("solver.atol".to_string(), atol),
    ];
    Scene::parse_with(&src, Path::new(&path), &ov).unwrap()
}

/// Every sample's contact forces (N/P0).
#[derive(Default)]
struct Forces(Vec<(f64, Vec<f64>)>);

impl Observer for Forces {
    fn sample(&mut self, t: f64, _state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        self.0.push((t, forces.to_vec()));
        Ok(())
    }
}

fn forces(scene: &Scene) -> (Forces, squeal::RunStats) {
    let mut obs = Forces::default();
    let stats = squeal::simulate(scene, Backend::Ode, &mut obs).unwrap();
    (obs, stats)
}

/// Largest difference of the contact forces over all samples, N/P0.
fn max_diff(a: &Forces, b: &Forces) -> f64 {
    assert_eq!(a.0.len(), b.0.len());
    let mut m: f64 = 0.0;
    for ((ta, fa), (tb, fb)) in a.0.iter().zip(&b.0) {
        assert_eq!(ta, tb, "same sample times");
        for (x, y) in fa.iter().zip(fb) {
            m = m.max((x - y).abs());
        }
    }
    m
}

#[test]
fn case3_contact_forces_agree_with_dopri5() {
    let scene = case3("dop853", 1e-12, 1e-16);
    assert_eq!(
        scene.solver.method,
        Method::Dop853,
        "the scene selects DOP853"
    );
    let (f8, s8) = forces(&scene);
    let (f5, s5) = forces(&case3("dopri5", 1e-12, 1e-16));
    let d_tight = max_diff(&f8, &f5);
    let (f8l, _) = forces(&case3("dop853", 1e-7, 1e-16));
    let (f5l, _) = forces(&case3("dopri5", 1e-7, 1e-16));
    let d8 = max_diff(&f8, &f8l);
    let d5 = max_diff(&f5, &f5l);
    let peak =
        f5.0.iter()
            .flat_map(|(_, f)| f.iter())
            .fold(0.0f64, |m, x| m.max(x.abs()));
    eprintln!(
        "case 3 at rtol 1e-12: |F_dop853 - F_dopri5| <= {d_tight:.3e} P0 (peak {peak:.3} P0); \
         rtol 1e-7 vs 1e-12: DOP853 {d8:.3e}, Dopri5 {d5:.3e}; evals DOP853 {} Dopri5 {}",
        s8.rhs_evals, s5.rhs_evals
    );
    assert!(f8.0.len() > 10_000, "{} samples", f8.0.len());
    assert!(peak > 0.5, "the forces are of order P0");
    // Both converge to the same forces: at rtol 1e-12 they agree far better than either
    // does with itself at rtol 1e-7.
    assert!(
        d_tight < 1e-8,
        "DOP853 vs Dopri5 at rtol 1e-12: {d_tight:e}"
    );
    assert!(d_tight < 1e-3 * d5.min(d8), "{d_tight:e} vs {d5:e}, {d8:e}");
    assert!(
        s8.rhs_evals < s5.rhs_evals,
        "{} vs {}",
        s8.rhs_evals,
        s5.rhs_evals
    );
}

/// With the hard switch (eq. 5) the driver locates contact changes as events on the dense
/// output and restarts there: DOP853 and Dopri5 must find the same lift-offs and landings.
#[test]
fn case2_hard_contact_events_agree_with_dopri5() {
    let run = |method: &str, rtol: f64| {
        // Case 2 released from the reference state: the leading edge separates and lands again.
        let mut s = paper("case2", method, rtol, 1e-16);
        s.model.initial.start = Start::Reference;
        for c in &mut s.model.contacts {
            c.spring.switch = Switch::Hard;
        }
        forces(&s)
    };
    let (f8, s8) = run("dop853", 1e-11);
    let (f5, s5) = run("dopri5", 1e-11);
    let lost = f8.0.iter().filter(|(_, f)| f[0] <= 0.0).count();
    let lost5 = f5.0.iter().filter(|(_, f)| f[0] <= 0.0).count();
    let d = max_diff(&f8, &f5);
    let (f8l, _) = run("dop853", 1e-7);
    let d_loose = max_diff(&f8, &f8l);
    eprintln!(
        "case 2, hard switch: leading edge off for {lost} (DOP853) / {lost5} (Dopri5) samples; \
         |F_dop853 - F_dopri5| <= {d:.3e} P0 at rtol 1e-11 (DOP853 1e-7 vs 1e-11: {d_loose:.3e}); \
         evals {} / {}",
        s8.rhs_evals, s5.rhs_evals
    );
    assert!(
        lost > 100,
        "premise: the leading edge loses contact ({lost} samples)"
    );
    assert_eq!(lost, lost5, "the same samples out of contact");
    assert!(d < 1e-8, "DOP853 vs Dopri5 with events: {d:e}");
    assert!(d < 1e-2 * d_loose, "{d:e} vs {d_loose:e}");
}
