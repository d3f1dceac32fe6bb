//! Correctness of the performance work (issue 12): what was made cheaper still computes the
//! same thing. No timings here: those are criterion benches (docs/performance.md).

mod common;

use common::{max_force_difference, paper, record, settings_of};
use squeal::analysis::spectrum::{amplitude_spectrum, dominant};
use squeal::engine::EngineWorld;
use squeal::settings::{Scheme, SpringMode};
use squeal::Backend;

/// A tone of `f_hz` and amplitude `a` on a mean of 0.5, `n` samples `dt` apart.
fn tone(n: usize, dt: f64, f_hz: f64, a: f64) -> Vec<f64> {
    (0..n)
        .map(|i| 0.5 + a * (2.0 * std::f64::consts::PI * f_hz * i as f64 * dt).sin())
        .collect()
}

#[test]
fn cached_fft_plans_and_windows_give_the_same_spectrum_as_the_first_call() {
    // 10 001 samples (a Bluestein length) then a power of two then 10 001 again: the window
    // cached for one length must not leak into another, and a reused plan must give the same
    // bits as the first.
    let dt = 1e-6;
    // Both tones on a bin (k / (n dt)), so the Hann peak carries the full amplitude.
    let (fa, fb) = (32.0 / (10_001.0 * dt), 50.0 / (4_096.0 * dt));
    let x = tone(10_001, dt, fa, 0.02);
    let y = tone(4_096, dt, fb, 0.01);
    let (fx, ax) = amplitude_spectrum(&x, dt);
    let (_, ay) = amplitude_spectrum(&y, dt);
    let (fx2, ax2) = amplitude_spectrum(&x, dt);
    assert_eq!(fx, fx2);
    assert_eq!(ax, ax2, "a reused plan changed the spectrum");
    // Each spectrum still finds its own tone: frequency within a tenth of a bin, amplitude
    // within 1 % (on a bin, only the other side band's leakage is left).
    for (s, f, a) in [(&x, fa, 0.02), (&y, fb, 0.01)] {
        let p = dominant(s, dt).expect("a tone");
        let df = 1.0 / (s.len() as f64 * dt);
        assert!(
            (p.frequency_hz - f).abs() < 0.1 * df,
            "{} vs {f}",
            p.frequency_hz
        );
        assert!(
            (p.amplitude / a - 1.0).abs() < 0.01,
            "{} vs {a}",
            p.amplitude
        );
    }
    // The power-of-two spectrum is not the 10 001 one cut short.
    assert_ne!(ay.len(), ax.len());
}

#[test]
fn the_engine_world_holds_no_collider_unless_rapier_contacts_are_asked_for() {
    let sc = paper("case3", &[]);
    let y0 = squeal::mechanics::statics::initial_state(&sc.model).unwrap();
    let mut w = EngineWorld::new(&sc.model, &sc.engine).unwrap();
    w.start(&y0).unwrap();
    assert_eq!(w.physics().colliders.len(), 0);
    // The gaps still come from the parry query on the disc face's shape: the normal forces
    // equal the ODE mechanics' closed-form ones at the same state.
    let sys = squeal::mechanics::System::new(&sc.model);
    let mut want = vec![0.0; sc.model.contacts.len()];
    sys.contact_forces(&y0, &vec![true; want.len()], &mut want);
    for (got, want) in w.contact_forces().iter().zip(&want) {
        assert!(
            (got - want).abs() <= 1e-9 * want.abs(),
            "engine {got} N vs closed form {want} N"
        );
        assert!(*want > 0.0, "the contacts are loaded at equilibrium");
    }
    w.step().unwrap();
    assert_eq!(w.physics().colliders.len(), 0);
    // On request, one collider per body and one per disc face.
    w.enable_rapier_contacts();
    assert_eq!(w.physics().colliders.len(), 2);
}

/// Largest contact-force difference (N/P0) of case 3 on the engine with `scheme` and step `dt`
/// against an ODE reference at rtol 1e-12, over 2 ms sampled every 8 us.
fn engine_error(scheme: Scheme, dt: f64, reference: &common::Recorder) -> f64 {
    let sc = paper("case3", &[]);
    let mut s = settings_of(&sc);
    s.t_end = 2e-3;
    s.solver.output_dt = 8e-6;
    s.engine.dt = dt;
    s.engine.scheme = scheme;
    let (r, _) = record(&sc.model, &s, Backend::Engine);
    max_force_difference(&r, reference)
}

#[test]
fn yoshida4_is_fourth_order_and_verlet_second() {
    let sc = paper("case3", &[]);
    let mut s = settings_of(&sc);
    s.t_end = 2e-3;
    s.solver.output_dt = 8e-6;
    s.solver.rtol = 1e-12;
    s.solver.atol = squeal::settings::Atol::Scalar(1e-16);
    let (reference, _) = record(&sc.model, &s, Backend::Ode);
    let order = |scheme, dt: f64| {
        let (e1, e2) = (
            engine_error(scheme, dt, &reference),
            engine_error(scheme, 0.5 * dt, &reference),
        );
        ((e1 / e2).log2(), e2)
    };
    let (p_verlet, e_verlet) = order(Scheme::Verlet, 2e-6);
    let (p_yoshida, e_yoshida) = order(Scheme::Yoshida4, 4e-6);
    eprintln!(
        "order: Verlet {p_verlet:.3} (error {e_verlet:.3e} at dt 1e-6), \
         Yoshida4 {p_yoshida:.3} (error {e_yoshida:.3e} at dt 2e-6)"
    );
    assert!((p_verlet - 2.0).abs() < 0.3, "Verlet order {p_verlet}");
    assert!((p_yoshida - 4.0).abs() < 0.5, "Yoshida order {p_yoshida}");
    // Still far above the reference's own error, so the order is the scheme's.
    assert!(e_yoshida > 1e-9, "{e_yoshida}");
}

#[test]
fn yoshida4_needs_force_springs_and_the_half_step_start() {
    let sc = paper("case3", &[]);
    let mut e = sc.engine.clone();
    e.scheme = Scheme::Yoshida4;
    assert!(EngineWorld::new(&sc.model, &e).is_ok());
    for (springs, half) in [(SpringMode::Joint, true), (SpringMode::Force, false)] {
        let mut e = e.clone();
        e.springs = springs;
        e.half_step_start = half;
        let msg = EngineWorld::new(&sc.model, &e)
            .err()
            .expect("refused")
            .to_string();
        assert!(msg.contains("yoshida4"), "{msg}");
    }
}
