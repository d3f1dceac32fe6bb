//! Criterion benchmarks: right-hand side, single steps, whole runs and `squeal table`.
//! Run with `cargo bench --bench squeal`; the README reports the figures.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use nalgebra::SVector;
use squeal::ode::{Dopri5, Options, Rk4, Stepper, System};
use squeal::run::Discard;
use squeal::{Backend, Scene};
use std::hint::black_box;
use std::path::Path;

fn paper(name: &str, overrides: &[(&str, f64)]) -> Scene {
    let path = format!("{}/scenes/paper/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let src = std::fs::read_to_string(&path).unwrap();
    let ov: Vec<(String, f64)> = overrides.iter().map(|(k, v)| (k.to_string(), *v)).collect();
    Scene::parse_with(&src, Path::new(&path), &ov).unwrap()
}

fn rhs(c: &mut Criterion) {
    let mut g = c.benchmark_group("rhs");
    for name in ["case3", "prior-case3"] {
        let s = paper(name, &[]);
        let sys = System::new(&s.model);
        let mut y = squeal::statics::initial_state(&s.model).unwrap();
        y[4] = 0.01;
        y[5] = 0.3;
        let engaged = [true; 8];
        g.bench_function(if name == "case3" { "pad3" } else { "prior2" }, |b| {
            let mut dy = [0.0; 6];
            b.iter(|| {
                sys.derivative(black_box(&y), &engaged, &mut dy);
                black_box(dy[3])
            })
        });
    }
    g.finish();
}

fn steps(c: &mut Criterion) {
    let s = paper("case3", &[]);
    let sys = System::new(&s.model);
    let y0 =
        SVector::<f64, 6>::from_column_slice(&squeal::statics::initial_state(&s.model).unwrap());
    let engaged = [true; 8];
    let mut f = |_t: f64, y: &SVector<f64, 6>| {
        let mut dy = SVector::<f64, 6>::zeros();
        sys.derivative(y.as_slice(), &engaged, dy.as_mut_slice());
        dy
    };
    let mut g = c.benchmark_group("step");
    const N: u64 = 1000;
    g.throughput(Throughput::Elements(N));
    g.bench_function("ode_rk4_1e-7_x1000", |b| {
        b.iter_batched(
            || Rk4::new(0.0, y0, 1e-7, Options::default()),
            |mut st| {
                for _ in 0..N {
                    st.step(&mut f, 1.0).unwrap();
                }
                black_box(st.t())
            },
            BatchSize::SmallInput,
        )
    });
    g.bench_function("ode_dopri5_rtol1e-9_x1000", |b| {
        b.iter_batched(
            || {
                Dopri5::new(
                    0.0,
                    y0,
                    Options {
                        rtol: 1e-9,
                        atol: 1e-13,
                        ..Options::default()
                    },
                )
            },
            |mut st| {
                for _ in 0..N {
                    st.step(&mut f, 1.0).unwrap();
                }
                black_box(st.t())
            },
            BatchSize::SmallInput,
        )
    });
    g.finish();
}

fn runs(c: &mut Criterion) {
    let mut g = c.benchmark_group("run");
    g.sample_size(20);
    let case3 = paper("case3", &[("solver.rtol", 1e-9)]);
    g.bench_function("ode_case3_rtol1e-9", |b| {
        b.iter(|| squeal::simulate(&case3, Backend::Ode, &mut Discard).unwrap())
    });
    let case1 = paper("case1", &[]);
    g.bench_function("ode_case1_0.3s", |b| {
        b.iter(|| squeal::simulate(&case1, Backend::Ode, &mut Discard).unwrap())
    });
    g.bench_function("table_ode", |b| {
        b.iter(|| squeal::analysis::table::reproduce(Backend::Ode).unwrap())
    });
    g.finish();
}

criterion_group!(benches, rhs, steps, runs);
criterion_main!(benches);
