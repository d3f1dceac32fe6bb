//! Engine step cost: one step of the rapier world with the force hook, one pad (case 3) and
//! the prior particle, force and joint springs.

use criterion::{criterion_group, criterion_main, Criterion};
use squeal::engine::EngineWorld;
use squeal::settings::SpringMode;
use squeal::Scene;
use std::path::Path;

fn step(c: &mut Criterion) {
    let mut g = c.benchmark_group("engine_step");
    for (name, mode) in [
        ("case3", SpringMode::Force),
        ("case3", SpringMode::Joint),
        ("prior-case1", SpringMode::Force),
    ] {
        let p = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenes/paper")
            .join(format!("{name}.toml"));
        let mut sc = Scene::load(&p).unwrap();
        sc.engine.springs = mode;
        let y0 = squeal::mechanics::statics::initial_state(&sc.model).unwrap();
        let mut w = EngineWorld::new(&sc.model, &sc.engine).unwrap();
        w.start(&y0).unwrap();
        g.bench_function(format!("{name}/{mode:?}"), |b| {
            b.iter(|| {
                // Restart now and then so the pad stays in its oscillation.
                if w.steps() % 100_000 == 99_999 {
                    w.start(&y0).unwrap();
                }
                w.step().unwrap()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, step);
criterion_main!(benches);
