//! Engine step cost: one step of the rapier world with the force hook, one pad (case 3) and
//! the prior particle, force and joint springs; and the engine's cost at equal accuracy with
//! each scheme against the ODE's (`engine_accuracy_case3/*`).

use criterion::{criterion_group, criterion_main, Criterion};
use squeal::engine::EngineWorld;
use squeal::run::Discard;
use squeal::settings::{Scheme, SpringMode};
use squeal::Scene;
use squeal::{Backend, Observer};
use std::path::Path;

fn step(c: &mut Criterion) {
    let mut g = c.benchmark_group("engine_step");
    // The higher-order schemes at the 40 us step they run at in `engine_accuracy_case3`
    // (one engine step is 3 or 4 rapier steps).
    for (name, mode, scheme, dt) in [
        ("case3", SpringMode::Force, Scheme::Verlet, 1e-6),
        ("case3", SpringMode::Joint, Scheme::Verlet, 1e-6),
        ("prior-case1", SpringMode::Force, Scheme::Verlet, 1e-6),
        ("case3", SpringMode::Force, Scheme::Ruth3, 4e-5),
        ("case3", SpringMode::Force, Scheme::McLachlan4, 4e-5),
    ] {
        let p = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenes/paper")
            .join(format!("{name}.toml"));
        let mut sc = Scene::load(&p).unwrap();
        sc.engine.springs = mode;
        sc.engine.scheme = scheme;
        sc.engine.dt = dt;
        let y0 = squeal::mechanics::statics::initial_state(&sc.model).unwrap();
        let mut w = EngineWorld::new(&sc.model, &sc.engine).unwrap();
        w.start(&y0).unwrap();
        let id = match scheme {
            Scheme::Verlet => format!("{name}/{mode:?}"),
            _ => format!("{name}/{mode:?}/{}", scheme.name()),
        };
        g.bench_function(id, |b| {
            b.iter(|| {
                // Restart now and then so the pad stays in its oscillation.
                if w.steps() % 100_000 == 99_999 {
                    w.start(&y0).unwrap();
                }
                w.step().unwrap()
            })
        });
    }
    // The split of the case-3 step: rapier's step alone with no body touched, and with the
    // mutable body access an engine step needs to set its forces (rapier then bumps its
    // active-set epoch and rebuilds its solver caches every step).
    let sc = Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper/case3.toml"))
        .unwrap();
    let y0 = squeal::mechanics::statics::initial_state(&sc.model).unwrap();
    let mut w = EngineWorld::new(&sc.model, &sc.engine).unwrap();
    w.start(&y0).unwrap();
    g.bench_function("case3/rapier_untouched", |b| {
        b.iter(|| w.step_rapier_only())
    });
    w.start(&y0).unwrap();
    g.bench_function("case3/rapier_touched", |b| {
        b.iter(|| w.step_rapier_touched())
    });
    g.finish();
}

/// Keeps only the normalised contact forces (for error measurement).
#[derive(Default)]
struct Forces(Vec<f64>);

impl Observer for Forces {
    fn sample(&mut self, _t: f64, _y: &[f64], f: &[f64]) -> std::io::Result<()> {
        self.0.extend_from_slice(f);
        Ok(())
    }
}

fn case3(overrides: &[(&str, f64)], scheme: Scheme) -> Scene {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper/case3.toml");
    let src = std::fs::read_to_string(&p).unwrap();
    let ov: Vec<(String, f64)> = overrides.iter().map(|(k, v)| (k.to_string(), *v)).collect();
    let mut sc = Scene::parse_with(&src, &p, &ov).unwrap();
    sc.engine.scheme = scheme;
    sc
}

fn max_error(s: &Scene, backend: Backend, reference: &[f64]) -> Option<f64> {
    let mut f = Forces::default();
    squeal::simulate(s, backend, &mut f).ok()?;
    Some(
        f.0.iter()
            .zip(reference)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max),
    )
}

/// Case 3 over its 0.01 s sampled every 40 us: for each target max force error (N/P0, against
/// an ODE reference at rtol 1e-12), the cheapest ODE tolerance and the largest engine step of
/// each scheme (40 us / 2^k) that reach it, each of those runs then timed.
fn accuracy(c: &mut Criterion) {
    const OUT: f64 = 4e-5;
    let out = ("solver.output_dt", OUT);
    let mut reference = Forces::default();
    let refs = case3(
        &[out, ("solver.rtol", 1e-12), ("solver.atol", 1e-15)],
        Scheme::Verlet,
    );
    squeal::simulate(&refs, Backend::Ode, &mut reference).unwrap();
    let ode: Vec<(f64, f64)> = (3..=11)
        .filter_map(|e| {
            let rtol = 10f64.powi(-e);
            let s = case3(
                &[out, ("solver.rtol", rtol), ("solver.atol", rtol * 1e-3)],
                Scheme::Verlet,
            );
            max_error(&s, Backend::Ode, &reference.0).map(|err| (rtol, err))
        })
        .collect();
    let engine = |scheme| -> Vec<(f64, f64)> {
        (0..=8)
            .filter_map(|k| {
                let dt = OUT / f64::from(1u32 << k);
                let s = case3(&[out, ("engine.dt", dt)], scheme);
                max_error(&s, Backend::Engine, &reference.0).map(|err| (dt, err))
            })
            .collect()
    };
    let schemes: Vec<_> = Scheme::ALL.into_iter().map(|s| (s, engine(s))).collect();
    eprintln!("case 3 (40 us samples) max |error| N/P0: ode (rtol, err) {ode:?}");
    for (scheme, e) in &schemes {
        eprintln!("case 3 (40 us samples) max |error| N/P0: engine {scheme:?} (dt, err) {e:?}");
    }
    let mut g = c.benchmark_group("engine_accuracy_case3");
    g.sample_size(10);
    for target in [1e-3, 1e-4] {
        if let Some(&(rtol, err)) = ode.iter().find(|(_, e)| *e <= target) {
            eprintln!("target {target:e}: ode rtol {rtol:e} gives {err:e}");
            let s = case3(
                &[out, ("solver.rtol", rtol), ("solver.atol", rtol * 1e-3)],
                Scheme::Verlet,
            );
            g.bench_function(format!("ode_err{target:e}"), |b| {
                b.iter(|| squeal::simulate(&s, Backend::Ode, &mut Discard).unwrap())
            });
        }
        for (scheme, e) in &schemes {
            if let Some(&(dt, err)) = e.iter().find(|(_, e)| *e <= target) {
                eprintln!("target {target:e}: engine {scheme:?} dt {dt:e} gives {err:e}");
                let s = case3(&[out, ("engine.dt", dt)], *scheme);
                g.bench_function(format!("engine_{scheme:?}_err{target:e}"), |b| {
                    b.iter(|| squeal::simulate(&s, Backend::Engine, &mut Discard).unwrap())
                });
            }
        }
    }
    g.finish();
}

criterion_group!(benches, step, accuracy);
criterion_main!(benches);
