//! The engine backend (rapier2d-f64 with force hooks) against exact solutions and against the
//! ODE backend.

#[allow(dead_code)]
#[path = "../examples/build_in_code.rs"]
mod build_in_code;
mod common;

use common::{paper as scene, scene_path};
use nalgebra::Vector2;
use squeal::analysis::compare::{compare, Comparison, Recorder};
use squeal::engine::EngineWorld;
use squeal::laws::{CompliantContact, ContactKinematics, ContactLaw};
use squeal::model::Model;
use squeal::settings::{EngineSettings, Scheme, Settings, SolverSettings, SpringMode};
use squeal::{Backend, Observer, Scene, Simulation};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::Arc;

// ---------------------------------------------------------------- allocation counting

struct Counting;

thread_local! {
    static ALLOCS: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCS.with(|c| c.get())
}

// ---------------------------------------------------------------- helpers

fn settings(dt: f64, springs: SpringMode, substeps: usize) -> EngineSettings {
    EngineSettings {
        dt,
        springs,
        half_step_start: true,
        substeps,
        ..EngineSettings::default()
    }
}

const K: f64 = 1.0e6;
const M: f64 = 0.2;
const A: f64 = 1.0e-4;

/// One body on one vertical spring to the ground (no contacts), released from a displacement
/// A along the spring: y(t) = A cos(w t), w = sqrt(k/m).
fn oscillator() -> Model {
    common::oscillator(K, M, Vector2::new(0.0, 1.0), A, false, 1e-4)
}

/// Run the oscillator on the engine with `set`, for `t_end`, sampled every `output_dt`.
fn run_oscillator(set: &EngineSettings, t_end: f64, output_dt: f64, obs: &mut dyn Observer) {
    let settings = Settings {
        t_end,
        solver: SolverSettings {
            output_dt,
            ..SolverSettings::default()
        },
        engine: set.clone(),
    };
    Simulation::new(&oscillator())
        .settings(settings)
        .run(Backend::Engine, obs)
        .unwrap();
}

/// Samples of (t, y, vy) of the first body.
#[derive(Default)]
struct Track(Vec<(f64, f64, f64)>);

impl Observer for Track {
    fn sample(&mut self, t: f64, s: &[f64], _: &[f64]) -> std::io::Result<()> {
        self.0.push((t, s[1], s[4]));
        Ok(())
    }
}

/// Max position and velocity error relative to the amplitude, against the exact solution.
fn oscillator_error(set: &EngineSettings, t_end: f64, output_dt: f64) -> (f64, f64) {
    let mut tr = Track::default();
    run_oscillator(set, t_end, output_dt, &mut tr);
    let w = (K / M).sqrt();
    let mut ey: f64 = 0.0;
    let mut ev: f64 = 0.0;
    for &(t, y, v) in &tr.0 {
        ey = ey.max((y - A * (w * t).cos()).abs() / A);
        ev = ev.max((v + A * w * (w * t).sin()).abs() / (A * w));
    }
    (ey, ev)
}

/// Amplitude left (fraction of A) after `t_end`, from the last sample's position and velocity.
fn amplitude_left(set: &EngineSettings, t_end: f64) -> f64 {
    let mut tr = Track::default();
    run_oscillator(set, t_end, 1e-4, &mut tr);
    let w = (K / M).sqrt();
    let &(_, y, v) = tr.0.last().unwrap();
    (y * y + (v / w) * (v / w)).sqrt() / A
}

fn check_agreement(c: &Comparison) {
    print!("{}", squeal::report::text::comparison(&c));
    for d in &c.contacts {
        assert!(
            d.max_abs < 5e-3,
            "{}: {} max |d| {:e}",
            c.scene,
            d.contact,
            d.max_abs
        );
        assert!(
            d.mean_diff.abs() < 2e-3,
            "{}: {} mean diff {:e}",
            c.scene,
            d.contact,
            d.mean_diff
        );
        assert!(
            d.pp_diff.abs() < 2e-3,
            "{}: {} pp diff {:e}",
            c.scene,
            d.contact,
            d.pp_diff
        );
    }
}

// ---------------------------------------------------------------- exact solutions

#[test]
fn force_mode_oscillator_is_second_order_with_half_step_start() {
    let dts = [4e-6, 2e-6, 1e-6];
    let errs: Vec<(f64, f64)> = dts
        .iter()
        .map(|&dt| oscillator_error(&settings(dt, SpringMode::Force, 1), 0.01, 2e-5))
        .collect();
    for (dt, (ey, ev)) in dts.iter().zip(&errs) {
        println!("force mode, half-step start, dt {dt:e}: max error/A position {ey:.3e}, velocity {ev:.3e}");
    }
    for i in 0..2 {
        let oy = (errs[i].0 / errs[i + 1].0).log2();
        let ov = (errs[i].1 / errs[i + 1].1).log2();
        println!("observed order: position {oy:.3}, velocity {ov:.3}");
        assert!((1.9..2.1).contains(&oy), "position order {oy}");
        assert!((1.9..2.1).contains(&ov), "velocity order {ov}");
    }
    assert!(errs[2].0 < 1e-4);
}

#[test]
fn force_mode_without_half_step_start_is_first_order() {
    let mut errs = Vec::new();
    for dt in [2e-6, 1e-6] {
        let mut s = settings(dt, SpringMode::Force, 1);
        s.half_step_start = false;
        errs.push(oscillator_error(&s, 0.01, 2e-5).0);
    }
    let o = (errs[0] / errs[1]).log2();
    println!("naive start: errors {errs:?}, order {o:.3}");
    assert!((0.9..1.1).contains(&o), "order {o}");
}

#[test]
fn force_mode_preserves_amplitude() {
    let a = amplitude_left(&settings(1e-6, SpringMode::Force, 1), 0.1);
    println!("force mode amplitude left after 0.1 s: {a}");
    assert!((a - 1.0).abs() < 1e-5, "amplitude {a}");
}

#[test]
fn joint_mode_damping_shrinks_with_dt_and_substeps() {
    let w2 = K / M;
    let t = 0.1;
    let mut prev = 0.0;
    let mut lns = Vec::new();
    for dt in [4e-6, 2e-6, 1e-6] {
        let a = amplitude_left(&settings(dt, SpringMode::Joint, 1), t);
        let expect = (-w2 * dt * t / 2.0).exp();
        println!("joint mode, dt {dt:e}, 1 substep: amplitude left after {t} s {a:.4} (backward Euler predicts {expect:.4})");
        assert!(a > prev, "damping must shrink with dt");
        prev = a;
        lns.push(a.ln());
    }
    for i in 0..2 {
        let r = lns[i] / lns[i + 1];
        println!("log-decrement ratio as dt halves: {r:.3}");
        assert!(
            (1.8..2.2).contains(&r),
            "damping not first order in dt: {r}"
        );
    }
    let mut prev = 0.0;
    for n in [1, 2, 4, 8] {
        let a = amplitude_left(&settings(1e-6, SpringMode::Joint, n), t);
        println!("joint mode, dt 1e-6, {n} substeps: amplitude left {a:.4}");
        assert!(a > prev);
        prev = a;
    }
}

// ---------------------------------------------------------------- the contact hook

#[test]
fn contact_hook_gives_the_exact_spring_and_friction_force() {
    let sc = scene("case3", &[]);
    let m = &sc.model;
    let set = settings(1e-6, SpringMode::Force, 1);
    let mut w = EngineWorld::new(m, &set).unwrap();
    let h = m.bodies[0].half_height;
    for (theta, gap) in [
        (0.0, 4.93e-3),
        (0.0, 5.2e-3),
        (0.004, 4.9e-3),
        (-0.01, 4.95e-3),
    ] {
        let yc = h + gap;
        let y = [0.0123, yc, theta, 0.0, 0.0, 0.0];
        w.set_state(&y);
        w.evaluate().unwrap();
        for (j, c) in m.contacts.iter().enumerate() {
            let p = squeal::model::world_point(y[0], y[1], theta, c.point);
            let l = p.y - c.face.level;
            assert!(
                (w.contact_lengths()[j] - l).abs() < 1e-16,
                "length {} vs {l}",
                w.contact_lengths()[j]
            );
            let law = CompliantContact {
                spring: c.spring,
                friction: m.friction,
            };
            let (n, f) = law.forces(&ContactKinematics {
                l,
                dl_dt: 0.0,
                v_slip: m.disc_speed,
            });
            let got = w.contact_forces()[j];
            assert!((got - n).abs() <= 1e-9 * n.abs().max(1.0), "N {got} vs {n}");
            assert!((got * 0.39 - f).abs() <= 1e-9 * f.abs().max(1.0));
        }
        // Resultant: the contacts plus the support springs, as the ODE's load sum gives.
        let sys = squeal::mechanics::System::new(m);
        let mut q = [0.0; 9];
        let engaged = [true; 8];
        sys.loads(&y, &engaged, &mut q);
        let ld = w.loads()[0];
        for k in 0..3 {
            let tol = 1e-9 * q[k].abs().max(1.0) + if k == 2 { 1e-9 } else { 0.0 };
            assert!(
                (ld[k] - q[k]).abs() <= tol,
                "load {k}: engine {} vs ode {}",
                ld[k],
                q[k]
            );
        }
    }
}

#[test]
fn no_rapier_contact_impulse_acts_between_pad_and_disc() {
    let sc = scene("case3", &[]);
    let m = &sc.model;
    let dt = 1e-6;
    let set = settings(dt, SpringMode::Force, 1);
    // The pad's collider overlaps the disc's by 1 mm (its edges 1 mm inside the disc) and
    // moves into the disc at 0.5 m/s: a rigid contact would have to push back.
    let h = m.bodies[0].half_height;
    let vy0 = -0.5;
    let y = [0.0, h - 1e-3, 0.0, 0.0, vy0, 0.0];
    let mut w = EngineWorld::new(m, &set).unwrap();
    w.set_state(&y);
    w.evaluate().unwrap();
    let ld = w.loads()[0];
    assert!(w.contact_lengths()[0] < 0.0, "the edge is inside the disc");
    w.step().unwrap();
    assert_eq!(w.rapier_active_contacts(), 0);
    assert_eq!(w.rapier_contact_impulse(), 0.0);
    // The velocity change is exactly the hook's impulse.
    let mut s = [0.0; 6];
    w.raw_state(&mut s);
    let b = &m.bodies[0];
    for (got, want) in [
        (s[3], dt * ld[0] / b.mass),
        (s[4] - vy0, dt * ld[1] / b.mass),
        (s[5], dt * ld[2] / b.inertia),
    ] {
        assert!(
            (got - want).abs() <= 1e-12 * want.abs().max(1e-9),
            "{got} vs {want}"
        );
    }
    // Control: with rapier's contacts left on, the same checks see rapier's contact act.
    // (Contact law switched off, so that only rapier's contact can stop the pad.)
    #[derive(Debug)]
    struct Off;
    impl ContactLaw for Off {
        fn forces(&self, _: &ContactKinematics) -> (f64, f64) {
            (0.0, 0.0)
        }
    }
    let laws: Vec<Arc<dyn ContactLaw>> = vec![Arc::new(Off), Arc::new(Off)];
    let mut w = EngineWorld::with_laws(m, &set, laws).unwrap();
    w.enable_rapier_contacts();
    w.set_state(&y);
    let mut s2 = [0.0; 6];
    let mut seen: f64 = 0.0;
    for k in 0..3 {
        w.evaluate().unwrap();
        let ld = w.loads()[0];
        w.raw_state(&mut s2);
        let v0 = s2[4];
        w.step().unwrap();
        w.raw_state(&mut s2);
        println!(
            "control step {k}, rapier contacts on: {} active pairs, impulse {:e} N s, vy change {:e} vs hook's {:e}",
            w.rapier_active_contacts(),
            w.rapier_contact_impulse(),
            s2[4] - v0,
            dt * ld[1] / b.mass
        );
        seen = seen.max(w.rapier_contact_impulse());
    }
    assert!(w.rapier_active_contacts() > 0);
    assert!(seen > 0.0, "the control must see rapier's contact impulse");
}

/// The engine's own code allocates nothing per step. rapier 0.36 itself allocates two small
/// blocks per step through its public API: `PhysicsPipeline::step` builds a `StageSync` (one
/// Vec) in the staged solver every step, and any mutable access to a body (needed to reset and
/// set its user force) pushes it onto the modified-bodies list, which the pipeline takes and
/// drops every step. This test pins that count, so any allocation of ours would show.
#[test]
fn the_step_loop_allocates_nothing_beyond_rapiers_own_two_per_step() {
    let sc = scene("case3", &[]);
    let y0 = squeal::mechanics::statics::initial_state(&sc.model).unwrap();
    let mut w = EngineWorld::new(&sc.model, &sc.engine).unwrap();
    w.start(&y0).unwrap();
    let mut state = [0.0; 6];
    let mut forces = [0.0; 2];
    for _ in 0..100 {
        w.step().unwrap();
    }
    let n = 2000;
    // A bare rapier step, no body touched.
    let before = allocations();
    for _ in 0..n {
        w.step_rapier_only();
    }
    let bare = allocations() - before;
    // The engine step with its hook and a sample read-out.
    let before = allocations();
    for _ in 0..n {
        w.step().unwrap();
        w.state(&mut state);
        w.normalised_contact_forces(&mut forces);
    }
    let full = allocations() - before;
    println!("allocations in {n} steps: bare rapier step {bare}, engine step {full}");
    assert_eq!(bare, n, "rapier's solver: one StageSync per step");
    assert_eq!(
        full,
        2 * n,
        "plus rapier's modified-body list; nothing of ours"
    );
}

#[test]
fn output_step_must_be_a_multiple_of_the_engine_step() {
    let sc = scene("case3", &[("engine.dt", 3e-7)]);
    let e = squeal::simulate(&sc, Backend::Engine, &mut squeal::run::Discard).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("whole multiple"), "{msg}");
    let mut sc = scene("case3", &[]);
    sc.engine.substeps = 4;
    let e = squeal::simulate(&sc, Backend::Engine, &mut squeal::run::Discard).unwrap_err();
    assert!(e.to_string().contains("substeps"), "{e}");
}

#[test]
fn divergence_is_reported_with_time_and_state() {
    // A step far beyond the stability limit of the contact springs (w dt >> 2).
    let sc = scene(
        "case3",
        &[
            ("engine.dt", 1e-3),
            ("solver.output_dt", 1e-3),
            ("t_end", 5.0),
        ],
    );
    // The backend itself: `Simulation::run` refuses this step before it runs (issue 10
    // item 3), and this test is about how the engine reports a divergence.
    let y0 = squeal::mechanics::statics::initial_state(&sc.model).unwrap();
    let settings = squeal::simulation::scene_settings(&sc);
    match squeal::engine::run(&sc.model, &settings, &y0, &mut squeal::run::Discard) {
        Err(e @ squeal::RunError::Diverged { .. }) => {
            let msg = e.to_string();
            println!("{msg}");
            let squeal::RunError::Diverged {
                t, state, bodies, ..
            } = e
            else {
                unreachable!()
            };
            assert!(t > 0.0 && state.len() == 6 && bodies == ["pad"]);
            assert!(msg.contains("pad: x = ") && !msg.contains("e0"), "{msg}");
        }
        other => panic!("expected divergence, got {other:?}"),
    }
}

// ---------------------------------------------------------------- against the ODE

#[test]
fn engine_agrees_with_ode_on_cases_2_3_4() {
    for c in ["case2", "case3", "case4"] {
        check_agreement(&compare(&scene(c, &[]), 5e-3).unwrap());
    }
}

#[test]
fn engine_agrees_with_ode_on_the_prior_model() {
    for c in ["prior-case1", "prior-case2", "prior-case3", "prior-case4"] {
        check_agreement(&compare(&scene(c, &[]), 5e-3).unwrap());
    }
}

#[test]
fn case1_agrees_over_the_first_20_ms() {
    let c = compare(&scene("case1", &[("t_end", 0.03)]), 5e-3).unwrap();
    print!("{}", squeal::report::text::comparison(&c));
    assert!(
        c.agree_until >= 0.02,
        "agrees only up to {} s",
        c.agree_until
    );
}

#[test]
fn halving_the_engine_step_cuts_the_difference_by_3_or_more_on_case3() {
    let a = compare(&scene("case3", &[]), 5e-3).unwrap().max_abs;
    let b = compare(&scene("case3", &[("engine.dt", 5e-7)]), 5e-3)
        .unwrap()
        .max_abs;
    println!(
        "case 3 max |d|: dt 1e-6 {a:e}, dt 5e-7 {b:e}, ratio {:.3}",
        a / b
    );
    assert!(a / b >= 3.0, "ratio {}", a / b);
}

#[test]
fn a_user_contact_law_plugs_in() {
    /// Twice the paper's contact stiffness, no friction.
    #[derive(Debug)]
    struct Stiff(squeal::laws::ContactSpring);
    impl ContactLaw for Stiff {
        fn forces(&self, k: &ContactKinematics) -> (f64, f64) {
            (2.0 * self.0.normal_force(k.l), 0.0)
        }
    }
    let sc = scene("case3", &[]);
    let laws: Vec<Arc<dyn ContactLaw>> = sc
        .model
        .contacts
        .iter()
        .map(|c| Arc::new(Stiff(c.spring)) as Arc<dyn ContactLaw>)
        .collect();
    let mut w = EngineWorld::with_laws(&sc.model, &sc.engine, laws).unwrap();
    let y = squeal::mechanics::statics::initial_state(&sc.model).unwrap();
    w.set_state(&y);
    w.evaluate().unwrap();
    let mut r = Recorder::new(&sc.model);
    r.sample(0.0, &y, w.contact_forces()).unwrap();
    let sys = squeal::mechanics::System::new(&sc.model);
    let mut n = [0.0; 8];
    sys.contact_forces(&y, &[true; 8], &mut n);
    assert!((r.forces[0][0] - 2.0 * n[0]).abs() < 1e-9 * n[0]);
    assert!((r.forces[1][0] - 2.0 * n[1]).abs() < 1e-9 * n[1]);
}

/// Engine step cost, force mode, one pad (run with --ignored --nocapture; timing is noisy).
#[test]
#[ignore]
fn step_cost() {
    for (name, springs) in [
        ("case3", SpringMode::Force),
        ("case3", SpringMode::Joint),
        ("prior-case1", SpringMode::Force),
    ] {
        let mut sc = scene(name, &[("t_end", 0.2), ("solver.output_dt", 1e-3)]);
        sc.engine.springs = springs;
        let mut best = f64::INFINITY;
        for _ in 0..3 {
            let st = squeal::simulate(&sc, Backend::Engine, &mut squeal::run::Discard).unwrap();
            best = best.min(st.wall_s / st.steps as f64);
        }
        println!(
            "{name} {springs:?}: {:.3} us/step (best of 3, 200k steps)",
            best * 1e6
        );
    }
    // Split: the hook alone and a bare rapier step (forces left as set), case 3, force mode.
    let sc = scene("case3", &[]);
    let y0 = squeal::mechanics::statics::initial_state(&sc.model).unwrap();
    let mut w = EngineWorld::new(&sc.model, &sc.engine).unwrap();
    w.start(&y0).unwrap();
    let n = 200_000;
    let t = std::time::Instant::now();
    for _ in 0..n {
        w.evaluate().unwrap();
    }
    let hook = t.elapsed().as_secs_f64() / n as f64;
    let t = std::time::Instant::now();
    for _ in 0..n {
        w.step_rapier_only();
    }
    let bare = t.elapsed().as_secs_f64() / n as f64;
    println!(
        "case3 force: hook evaluation {:.3} us, bare rapier step {:.3} us",
        hook * 1e6,
        bare * 1e6
    );
}

/// Three bodies, springs anchored to another body, contacts on both disc faces: the general
/// model runs on the engine and agrees with the ODE like the paper's pad.
#[test]
fn engine_agrees_with_ode_on_the_two_pad_caliper() {
    let s = Scene::load(&scene_path("caliper/two-pad.toml")).unwrap();
    check_agreement(&compare(&s, 5e-3).unwrap());
}

/// The twin caliper (six bodies, eight contacts on both faces), from its scene file and from
/// the builder in `examples/build_in_code.rs`: the backends agree within 1e-3 of P0.
#[test]
fn engine_agrees_with_ode_on_the_twin_caliper_scene_and_built_in_code() {
    let s = Scene::load(&scene_path("caliper/twin-caliper.toml")).unwrap();
    assert!(s.model.bodies.len() >= 6 && s.model.contacts.len() >= 8);
    let c = compare(&s, 5e-3).unwrap();
    assert!(
        c.max_abs < 1e-3,
        "scene: max |ode - engine| = {:e}",
        c.max_abs
    );
    let built = build_in_code::twin_caliper().unwrap();
    let settings = common::settings_of(&s);
    let (c, _, _) = squeal::analysis::compare::compare_model(&built, &settings, 5e-3).unwrap();
    assert!(
        c.max_abs < 1e-3,
        "built: max |ode - engine| = {:e}",
        c.max_abs
    );
}

/// Regression: the disc colliders are finite; a disc that travels further than their length
/// (here 1e7 m/s for 10 ms = 1e5 m) must not slide out from under the pad.
#[test]
fn a_fast_disc_never_runs_off_its_colliders() {
    let s = scene("case3", &[("disc.speed", 1.0e7)]);
    check_agreement(&compare(&s, 5e-3).unwrap());
}

/// No small cap: sixteen case-3 pads side by side on one disc (16 bodies, 32 contacts) run on
/// both backends, and every pad's history is the single pad's (the pads do not interact).
#[test]
fn sixteen_pads_in_one_model_run_as_sixteen_single_pads() {
    let sc = scene("case3", &[]);
    let set = common::settings_of(&sc);
    let many = common::replicate(&sc.model, 16, 0.1);
    assert_eq!((many.bodies.len(), many.contacts.len()), (16, 32));
    for (backend, tol) in [(Backend::Ode, 1e-6), (Backend::Engine, 1e-9)] {
        let (one, _) = common::record(&sc.model, &set, backend);
        let (all, _) = common::record(&many, &set, backend);
        assert_eq!(one.t, all.t);
        let mut worst: f64 = 0.0;
        for (a, b) in one.f.iter().zip(&all.f) {
            for (i, pair) in b.chunks(2).enumerate() {
                for j in 0..2 {
                    worst = worst.max((pair[j] - a[j]).abs());
                }
                assert_eq!(pair.len(), 2, "pad {i}");
            }
        }
        println!("{backend}: 16 pads vs one, max |d N/P0| = {worst:e}");
        assert!(worst < tol, "{backend}: {worst:e}");
    }
}

/// The stability analysis of sixteen independent case-4 pads (pad i 1 % heavier than pad
/// i - 1, so no eigenvalue repeats) finds every single pad's modes (the 96 x 96 Jacobian
/// takes the heap path of the eigenvalue solver).
#[test]
fn sixteen_pads_have_the_single_pads_modes() {
    use squeal::analysis::stability::analyse;
    let sc = scene("case4", &[]);
    // All at x = 0 (the pads never touch each other): the shift would cost the Jacobian digits
    // in the spring vectors, which the growth rate near mode coupling (the square root of a
    // small discriminant) amplifies.
    let mut many = common::replicate(&sc.model, 16, 0.0);
    let mut singles = Vec::new();
    for i in 0..16 {
        let mut one = sc.model.clone();
        one.bodies[0].mass *= 1.0 + 0.01 * i as f64;
        one.bodies[0].inertia *= 1.0 + 0.01 * i as f64;
        many.bodies[i].mass = one.bodies[0].mass;
        many.bodies[i].inertia = one.bodies[0].inertia;
        singles.push(analyse(&one).unwrap());
    }
    let all = analyse(&many).unwrap();
    let mut want: Vec<_> = singles.iter().flat_map(|a| a.modes.clone()).collect();
    want.sort_by(|x, y| x.frequency_hz.total_cmp(&y.frequency_hz));
    assert_eq!(all.modes.len(), want.len());
    let mut worst: f64 = 0.0;
    for (a, b) in all.modes.iter().zip(&want) {
        let scale = b.frequency_hz * std::f64::consts::TAU;
        worst = worst
            .max((a.frequency_hz - b.frequency_hz).abs() * std::f64::consts::TAU / scale)
            .max((a.growth_rate - b.growth_rate).abs() / scale);
    }
    let top = singles
        .iter()
        .map(|a| a.max_growth_rate)
        .fold(f64::MIN, f64::max);
    println!(
        "16 pads: max growth {:e} vs singles {top:e} 1/s; worst mode difference {worst:e} of |s|",
        all.max_growth_rate
    );
    assert!(all.unstable);
    assert!(worst < 1e-10, "{worst:e}");
    assert!(
        (all.max_growth_rate - top).abs() < 1e-6 * top,
        "{} vs {top}",
        all.max_growth_rate
    );
}

// ---------------------------------------------------------------- higher-order schemes

/// The ODE's case 3 over its first 4 ms at rtol 1e-12, sampled every `output_dt`: the
/// reference of [`scheme_error`] (about 1e-11 N/P0 off the exact solution).
fn scheme_reference(output_dt: f64) -> common::Recorder {
    let sc = scene("case3", &[]);
    let mut s = common::settings_of(&sc);
    s.t_end = 4e-3;
    s.solver.output_dt = output_dt;
    s.solver.rtol = 1e-12;
    s.solver.atol = squeal::settings::Atol::Scalar(1e-16);
    common::record(&sc.model, &s, Backend::Ode).0
}

/// Largest contact-force difference (N/P0) of case 3 over its first 4 ms, sampled every
/// `output_dt`, between the engine with `scheme` at step `dt` and `reference`.
fn scheme_error(scheme: Scheme, dt: f64, output_dt: f64, reference: &common::Recorder) -> f64 {
    let sc = scene("case3", &[]);
    let mut s = common::settings_of(&sc);
    s.t_end = 4e-3;
    s.solver.output_dt = output_dt;
    s.engine.dt = dt;
    s.engine.scheme = scheme;
    let (r, _) = common::record(&sc.model, &s, Backend::Engine);
    common::max_force_difference(&r, reference)
}

/// The measured convergence order of each splitting on case 3 (log2 of the error ratio per
/// halving of dt), each at steps where its error stands well above the reference's own
/// (ODE at rtol 1e-12, about 1e-11 N/P0).
#[test]
fn each_scheme_converges_at_its_order() {
    let out = 1.6e-4;
    let reference = scheme_reference(out);
    for (scheme, dt, order, tol) in [
        (Scheme::Verlet, 1e-5, 2.0, 0.3),
        (Scheme::Ruth3, 4e-5, 3.0, 0.3),
        (Scheme::Yoshida4, 2e-5, 4.0, 0.5),
        (Scheme::McLachlan4, 4e-5, 4.0, 0.5),
        (Scheme::BlanesMoan6, 8e-5, 6.0, 0.5),
    ] {
        let (e1, e2) = (
            scheme_error(scheme, dt, out, &reference),
            scheme_error(scheme, 0.5 * dt, out, &reference),
        );
        let p = (e1 / e2).log2();
        eprintln!("{scheme:?}: error {e1:.3e} at dt {dt:e}, {e2:.3e} at half: order {p:.2}");
        assert!(
            e2 > 2e-10,
            "{scheme:?}: {e2:e} too close to the reference's error"
        );
        assert!(
            (p - order).abs() < tol,
            "{scheme:?} order {p} (expected {order})"
        );
    }
}

/// `engine.scheme` names each splitting in a scene file (a bad name lists the good ones), and
/// every scheme but Verlet needs force springs and the half-step start.
#[test]
fn scheme_names_parse_and_need_force_springs() {
    let path = scene_path("paper/case3.toml");
    let src = std::fs::read_to_string(&path).unwrap();
    let with = |name: &str| {
        let s = src.replace(
            "half_step_start = true",
            &format!("half_step_start = true\nscheme = \"{name}\""),
        );
        Scene::parse(&s, &path)
    };
    for scheme in Scheme::ALL {
        let sc = with(scheme.name()).unwrap();
        assert_eq!(sc.engine.scheme, scheme);
        if scheme == Scheme::Verlet {
            continue;
        }
        let mut e = sc.engine.clone();
        e.springs = SpringMode::Joint;
        let msg = EngineWorld::new(&sc.model, &e)
            .err()
            .expect("refused")
            .to_string();
        assert!(msg.contains(scheme.name()), "{msg}");
    }
    let msg = with("rk4").expect_err("refused").to_string();
    assert!(
        msg.contains("engine.scheme") && msg.contains("blanes-moan6"),
        "{msg}"
    );
}

/// A higher-order scheme at the output step agrees with the ODE on case 3 far better than
/// Verlet at a step 4 times smaller, for the same number of force evaluations.
#[test]
fn mclachlan4_at_40_us_beats_verlet_at_10_us_on_case3() {
    let out = 4e-5;
    let reference = scheme_reference(out);
    let e_m = scheme_error(Scheme::McLachlan4, out, out, &reference);
    let e_v = scheme_error(Scheme::Verlet, 0.25 * out, out, &reference);
    eprintln!("case 3, 4 ms: mclachlan4 at 40 us {e_m:.3e}, verlet at 10 us {e_v:.3e} N/P0");
    assert!(e_m < 1e-4 && e_m < 0.01 * e_v, "{e_m:e} vs {e_v:e}");
}
