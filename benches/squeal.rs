//! Criterion benchmarks: right-hand side, single steps, whole runs and `squeal table`.
//! Run with `cargo bench --bench squeal`; the README reports the figures.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use nalgebra::SVector;
use squeal::mechanics::System;
use squeal::ode::{Dopri5, Options, Rk4, Stepper};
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

/// Case 3's scene, or the damped case 3 (`scenes/damping/case3-damped.toml`).
fn case3(damped: bool) -> Scene {
    if !damped {
        return paper("case3", &[]);
    }
    let path = format!(
        "{}/scenes/damping/case3-damped.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    Scene::load(Path::new(&path)).unwrap()
}

/// One RHS, two ways: `name`, calls on one state, which the CPU overlaps (throughput);
/// `name_chained`, each call on a state that depends on the previous call's result, as an
/// integrator's stages do (latency). `y + 1e-100 dy` keeps the state's value where it is
/// not zero, and keeps every product clear of subnormals.
fn bench_rhs(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    s: &Scene,
) {
    let sys = System::new(&s.model);
    let mut y = squeal::mechanics::statics::initial_state(&s.model).unwrap();
    y[4] = 0.01;
    y[5] = 0.3;
    let engaged = [true; 8];
    g.bench_function(name, |b| {
        let mut dy = [0.0; 6];
        b.iter(|| {
            sys.derivative(black_box(&y), &engaged, &mut dy);
            black_box(dy[3])
        })
    });
    g.bench_function(format!("{name}_chained"), |b| {
        let (mut z, mut dy) = (y.clone(), [0.0; 6]);
        b.iter(|| {
            sys.derivative(&z, &engaged, &mut dy);
            for i in 0..6 {
                z[i] = y[i] + 1e-100 * dy[i];
            }
        });
        black_box(&z);
    });
}

fn rhs(c: &mut Criterion) {
    let mut g = c.benchmark_group("rhs");
    bench_rhs(&mut g, "pad3", &case3(false));
    // A dashpot in every spring: the damped RHS beside the undamped one.
    bench_rhs(&mut g, "pad3_damped", &case3(true));
    bench_rhs(&mut g, "prior2", &paper("prior-case3", &[]));
    // Sixteen copies of the case-3 pad in one model (16 bodies, 32 contacts): the general
    // path beyond the stack-framed fast path.
    let s = paper("case3", &[]);
    let mut m = s.model.clone();
    m.bodies.clear();
    m.springs.clear();
    m.contacts.clear();
    for i in 0..16 {
        let shift = nalgebra::Vector2::new(0.1 * i as f64, 0.0);
        let mut b = s.model.bodies[0].clone();
        b.reference[0] += shift.x;
        m.bodies.push(b);
        for sp in &s.model.springs {
            let mut sp = sp.clone();
            sp.body = i;
            if let squeal::model::Anchor::Ground(a) = sp.anchor {
                sp.anchor = squeal::model::Anchor::Ground(a + shift);
            }
            m.springs.push(sp);
        }
        for c in &s.model.contacts {
            let mut c = c.clone();
            c.body = i;
            m.contacts.push(c);
        }
    }
    let sys = System::new(&m);
    let mut y = squeal::mechanics::statics::initial_state(&m).unwrap();
    for b in 0..16 {
        y[6 * b + 4] = 0.01;
        y[6 * b + 5] = 0.3;
    }
    let engaged = [true; 32];
    g.bench_function("pad3_x16", |b| {
        let mut dy = [0.0; 96];
        b.iter(|| {
            sys.derivative(black_box(&y), &engaged, &mut dy);
            black_box(dy[3])
        })
    });
    // The floor: only the transcendental work one pad RHS cannot avoid (one sin_cos, two
    // square roots and divisions for the support springs, two tanh for the smooth switches,
    // through `laws::tanh` as the RHS calls them: saturated in contact, so no libm call),
    // on the same magnitudes and with the RHS's data dependences, so nothing folds away.
    let (th, d1, d2, g3, g4): (f64, f64, f64, f64, f64) =
        (6.7e-4, 0.05001, 0.04999, -1.0e-4, -0.9e-4);
    g.bench_function("pad3_transcendental_floor", |b| {
        b.iter(|| {
            let (s, c) = black_box(th).sin_cos();
            let (x1, x2) = (black_box(d1) * c, black_box(d2) * c);
            let l1 = (x1 * x1 + s * s).sqrt();
            let l2 = (x2 * x2 + s * s).sqrt();
            let h3 = squeal::laws::tanh(1e6 * (black_box(g3) + 1e-3 * s));
            let h4 = squeal::laws::tanh(1e6 * (black_box(g4) - 1e-3 * s));
            black_box(h3 + h4 + 1.0 / l1 + 1.0 / l2)
        })
    });
    g.finish();
}

fn steps(c: &mut Criterion) {
    let s = paper("case3", &[]);
    let sys = System::new(&s.model);
    let y0 = SVector::<f64, 6>::from_column_slice(
        &squeal::mechanics::statics::initial_state(&s.model).unwrap(),
    );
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
    let mut g = c.benchmark_group("run_engine");
    g.sample_size(10);
    let case3 = paper("case3", &[]);
    g.bench_function("engine_case3_dt1e-6", |b| {
        b.iter(|| squeal::simulate(&case3, Backend::Engine, &mut Discard).unwrap())
    });
    g.bench_function("engine_case1_0.3s_dt1e-6", |b| {
        b.iter(|| squeal::simulate(&case1, Backend::Engine, &mut Discard).unwrap())
    });
    g.finish();
}

/// Keeps only the normalised contact forces (for error measurement).
#[derive(Default)]
struct Forces(Vec<f64>);

impl squeal::Observer for Forces {
    fn sample(&mut self, _t: f64, _y: &[f64], f: &[f64]) -> std::io::Result<()> {
        self.0.extend_from_slice(f);
        Ok(())
    }
}

fn forces(s: &Scene, backend: Backend) -> Option<Vec<f64>> {
    let mut f = Forces::default();
    squeal::simulate(s, backend, &mut f).ok().map(|_| f.0)
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Cost at equal accuracy on case 3: for each target max error in N/P0 (against an ODE
/// reference at rtol 1e-12), the cheapest ODE tolerance and the largest engine step that
/// reach it, then each of those runs timed.
fn accuracy(c: &mut Criterion) {
    const OUT: f64 = 1e-5;
    let base = |ov: &[(&str, f64)]| {
        let mut v = vec![("solver.output_dt", OUT)];
        v.extend_from_slice(ov);
        paper("case3", &v)
    };
    let reference = forces(
        &base(&[("solver.rtol", 1e-12), ("solver.atol", 1e-15)]),
        Backend::Ode,
    )
    .unwrap();
    let ode: Vec<(f64, f64)> = (3..=11)
        .map(|e| {
            let rtol = 10f64.powi(-e);
            (
                rtol,
                max_diff(
                    &forces(
                        &base(&[("solver.rtol", rtol), ("solver.atol", rtol * 1e-3)]),
                        Backend::Ode,
                    )
                    .unwrap(),
                    &reference,
                ),
            )
        })
        .collect();
    let engine: Vec<(f64, f64)> = (0..=7)
        .filter_map(|k| {
            let dt = OUT / f64::from(1u32 << k);
            forces(&base(&[("engine.dt", dt)]), Backend::Engine)
                .map(|f| (dt, max_diff(&f, &reference)))
        })
        .collect();
    eprintln!("case 3 max |error| in N/P0 vs ODE rtol 1e-12: ode (rtol, err) {ode:?}");
    eprintln!("case 3 max |error| in N/P0 vs ODE rtol 1e-12: engine (dt, err) {engine:?}");
    let mut g = c.benchmark_group("accuracy_case3");
    g.sample_size(10);
    for target in [1e-2, 1e-3, 1e-4] {
        if let Some(&(rtol, err)) = ode.iter().find(|(_, e)| *e <= target) {
            eprintln!("target {target:e}: ode rtol {rtol:e} gives {err:e}");
            let s = base(&[("solver.rtol", rtol), ("solver.atol", rtol * 1e-3)]);
            g.bench_function(format!("ode_err{target:e}"), |b| {
                b.iter(|| squeal::simulate(&s, Backend::Ode, &mut Discard).unwrap())
            });
        }
        match engine.iter().find(|(_, e)| *e <= target) {
            Some(&(dt, err)) => {
                eprintln!("target {target:e}: engine dt {dt:e} gives {err:e}");
                let s = base(&[("engine.dt", dt)]);
                g.bench_function(format!("engine_err{target:e}"), |b| {
                    b.iter(|| squeal::simulate(&s, Backend::Engine, &mut Discard).unwrap())
                });
            }
            None => eprintln!(
                "target {target:e}: no engine step down to {:e} s reaches it",
                OUT / 128.0
            ),
        }
    }
    g.finish();
}

/// `squeal cycle` and `squeal bifurcation` on the damped case 4 (scenes/cycle/case4-c30.toml),
/// in-process: the transient plus shooting, and the 60-point diagram over mu on one thread.
fn nonlinear(c: &mut Criterion) {
    let path = format!("{}/scenes/cycle/case4-c30.toml", env!("CARGO_MANIFEST_DIR"));
    let s = Scene::load(Path::new(&path)).unwrap();
    let settings = squeal::simulation::scene_settings(&s);
    let mut g = c.benchmark_group("nonlinear");
    g.sample_size(10);
    g.bench_function("cycle_case4_c30", |b| {
        b.iter(|| {
            let c = squeal::analysis::cycle::find_cycle(&s.model, &settings, 2.0).unwrap();
            black_box(c.orbit.period)
        })
    });
    let problem = squeal::analysis::bifurcation::Problem {
        src: std::fs::read_to_string(&path).unwrap(),
        path: path.clone().into(),
        key: "friction.mu".into(),
        values: squeal::analysis::sweep::parse_values("0.1:0.69:0.01").unwrap(),
    };
    g.bench_function("bifurcation_case4_c30_60pt", |b| {
        b.iter(|| {
            let d = squeal::analysis::bifurcation::diagram(&problem, 1).unwrap();
            black_box(d.cycles.len())
        })
    });
    g.finish();
}

criterion_group!(benches, rhs, steps, runs, accuracy, nonlinear);
criterion_main!(benches);
