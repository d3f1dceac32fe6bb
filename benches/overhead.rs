//! Issue 26 items 2, 3 and 5 on case 3, each as one criterion group whose ratio is printed
//! from the medians of that same run (target/criterion/<group>/<bench>/new/estimates.json):
//! - `rhs_hand`: the library's RHS against a hand-specialised one (constants inlined), on one
//!   state and chained; target library / hand <= 1.15.
//! - `per_sample`: a sampled DOP853 run (10 001 samples) against the same run with two samples,
//!   the difference per sample against one chained RHS call; target <= 1.
//! - `engine_e2e`: the engine run per step against one engine step; target <= 1.2.
//!
//! Run with `cargo bench --bench overhead` (add `-- --warm-up-time 1 --measurement-time 3`).

use criterion::{criterion_group, criterion_main, Criterion};
use squeal::engine::EngineWorld;
use squeal::mechanics::System;
use squeal::output::SummaryObserver;
use squeal::{Backend, Scene};
use std::hint::black_box;
use std::path::{Path, PathBuf};

/// When this process started (set by the first group): older estimates are not this run's.
static STARTED: std::sync::OnceLock<std::time::SystemTime> = std::sync::OnceLock::new();

#[path = "overhead/hand.rs"]
mod hand;

/// Case 3 with `method` and the numeric overrides `ov`.
fn case3(method: &str, ov: &[(&str, f64)]) -> Scene {
    let path = format!("{}/scenes/paper/case3.toml", env!("CARGO_MANIFEST_DIR"));
    let src = std::fs::read_to_string(&path).unwrap();
    let src = src.replace("method = \"dopri5\"", &format!("method = \"{method}\""));
    let ov: Vec<(String, f64)> = ov.iter().map(|(k, v)| (k.to_string(), *v)).collect();
    Scene::parse_with(&src, Path::new(&path), &ov).unwrap()
}

/// Median (ns) of `group/bench` in this run, from criterion's estimates.json (`None` if it
/// did not run in this process: filtered out).
fn median(group: &str, bench: &str) -> Option<f64> {
    let started = *STARTED.get_or_init(std::time::SystemTime::now);
    let root = std::env::var_os("CRITERION_HOME")
        .map(PathBuf::from)
        .or_else(|| {
            std::env::var_os("CARGO_TARGET_DIR").map(|d| PathBuf::from(d).join("criterion"))
        })
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("target/criterion"));
    let p = root.join(group).join(bench).join("new/estimates.json");
    if std::fs::metadata(&p).ok()?.modified().ok()? < started {
        return None;
    }
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(p).ok()?).ok()?;
    v["median"]["point_estimate"].as_f64()
}

/// Prints `label: a / b = ratio (target)` from the medians, if both ran.
fn ratio(label: &str, group: &str, a: &str, b: &str, scale: f64, target: f64) {
    if let (Some(x), Some(y)) = (median(group, a), median(group, b)) {
        let r = x * scale / y;
        let ok = if r <= target { "met" } else { "NOT met" };
        eprintln!("ratio {label}: {group}/{a} x {scale:e} / {group}/{b} = {:.3} ns / {y:.3} ns = {r:.3} (target <= {target}: {ok})", x * scale);
    }
}

/// Fastest per-call time (ns) of each of `fs` over `rounds` rounds of one batch of `n` calls
/// each, the batches interleaved so that a load on the machine hits every side alike.
fn interleaved_min<const K: usize>(
    rounds: usize,
    n: usize,
    fs: &mut [&mut dyn FnMut(); K],
) -> [f64; K] {
    let mut best = [f64::INFINITY; K];
    for _ in 0..rounds {
        for (b, f) in best.iter_mut().zip(fs.iter_mut()) {
            let t = std::time::Instant::now();
            for _ in 0..n {
                f();
            }
            *b = b.min(t.elapsed().as_secs_f64() * 1e9 / n as f64);
        }
    }
    best
}

/// The library's derivative on the states `hand::STATES` against the hand-written one:
/// relative 1e-14 of each component's scale (the RHS's largest term in it).
fn check_hand(sys: &System) {
    for y in hand::states() {
        let (mut a, mut b) = ([0.0; 6], [0.0; 6]);
        sys.derivative(&y, &[true; 2], &mut a);
        hand::rhs(&y, &mut b);
        for i in 0..6 {
            let tol = 1e-14 * a[i].abs().max(b[i].abs()).max(1e-300);
            assert!(
                (a[i] - b[i]).abs() <= tol,
                "component {i} at {y:?}: {a:?} vs {b:?}"
            );
        }
        eprintln!("hand RHS = library RHS at {y:?}: bit-identical {}", a == b);
    }
}

fn rhs_hand(c: &mut Criterion) {
    STARTED.get_or_init(std::time::SystemTime::now);
    let s = case3("dopri5", &[]);
    let sys = System::new(&s.model);
    check_hand(&sys);
    let y = hand::bench_state();
    // A cross-check of criterion's ratios less exposed to other load on the machine.
    let engaged = [true; 2];
    let (mut z1, mut z2, mut d1, mut d2, mut d3, mut d4) =
        (y, y, [0.0; 6], [0.0; 6], [0.0; 6], [0.0; 6]);
    let best = interleaved_min(
        200,
        20_000,
        &mut [
            &mut || sys.derivative(black_box(&y), &engaged, black_box(&mut d1)),
            &mut || hand::rhs(black_box(&y), black_box(&mut d2)),
            &mut || {
                sys.derivative(&z1, &engaged, &mut d3);
                for i in 0..6 {
                    z1[i] = y[i] + 1e-100 * d3[i];
                }
            },
            &mut || {
                hand::rhs(&z2, &mut d4);
                for i in 0..6 {
                    z2[i] = y[i] + 1e-100 * d4[i];
                }
            },
        ],
    );
    black_box((&z1, &z2));
    eprintln!(
        "interleaved min of batches: library {:.2} ns, hand {:.2} ns (ratio {:.3}); chained \
         library {:.2} ns, hand {:.2} ns (ratio {:.3})",
        best[0],
        best[1],
        best[0] / best[1],
        best[2],
        best[3],
        best[2] / best[3]
    );
    let mut g = c.benchmark_group("rhs_hand");
    let engaged = [true; 2];
    g.bench_function("library", |b| {
        let mut dy = [0.0; 6];
        b.iter(|| {
            sys.derivative(black_box(&y), &engaged, &mut dy);
            black_box(dy[3])
        })
    });
    g.bench_function("hand", |b| {
        let mut dy = [0.0; 6];
        b.iter(|| {
            hand::rhs(black_box(&y), &mut dy);
            black_box(dy[3])
        })
    });
    // Chained as an integrator's stages (see benches/squeal.rs `bench_rhs`).
    g.bench_function("library_chained", |b| {
        let (mut z, mut dy) = (y, [0.0; 6]);
        b.iter(|| {
            sys.derivative(&z, &engaged, &mut dy);
            for i in 0..6 {
                z[i] = y[i] + 1e-100 * dy[i];
            }
        });
        black_box(&z);
    });
    g.bench_function("hand_chained", |b| {
        let (mut z, mut dy) = (y, [0.0; 6]);
        b.iter(|| {
            hand::rhs(&z, &mut dy);
            for i in 0..6 {
                z[i] = y[i] + 1e-100 * dy[i];
            }
        });
        black_box(&z);
    });
    g.finish();
    ratio(
        "item 2, one state",
        "rhs_hand",
        "library",
        "hand",
        1.0,
        1.15,
    );
    ratio(
        "item 2, chained",
        "rhs_hand",
        "library_chained",
        "hand_chained",
        1.0,
        1.15,
    );
}

/// A run of `s` through the CLI's observers (summary statistics, spectra, validity), with
/// the guard `simulate` puts in front of them.
fn summarised(s: &Scene, backend: Backend) -> squeal::RunStats {
    let mut obs = SummaryObserver::new(s, 0.0);
    squeal::simulate(s, backend, &mut obs).unwrap()
}

fn per_sample(c: &mut Criterion) {
    // The setting: DOP853, rtol 1e-9 (atol the scene's), 10 001 samples or 2.
    let sampled = case3("dop853", &[("solver.rtol", 1e-9)]);
    let bare = case3(
        "dop853",
        &[("solver.rtol", 1e-9), ("solver.output_dt", 0.01)],
    );
    let (a, b) = (
        summarised(&sampled, Backend::Ode),
        summarised(&bare, Backend::Ode),
    );
    assert_eq!(
        (a.steps, a.rhs_evals),
        (b.steps, b.rhs_evals),
        "sampling changed the steps"
    );
    eprintln!(
        "per_sample: {} steps, {} RHS evaluations either way",
        a.steps, a.rhs_evals
    );
    let sys = System::new(&sampled.model);
    let y = hand::bench_state();
    let mut g = c.benchmark_group("per_sample");
    g.bench_function("rhs_chained", |b| {
        let (mut z, mut dy) = (y, [0.0; 6]);
        b.iter(|| {
            sys.derivative(&z, &[true; 2], &mut dy);
            for i in 0..6 {
                z[i] = y[i] + 1e-100 * dy[i];
            }
        });
        black_box(&z);
    });
    g.sample_size(30);
    g.bench_function("run_10001_samples", |b| {
        b.iter(|| summarised(&sampled, Backend::Ode))
    });
    g.bench_function("run_2_samples", |b| {
        b.iter(|| summarised(&bare, Backend::Ode))
    });
    g.finish();
    if let (Some(x), Some(y), Some(r)) = (
        median("per_sample", "run_10001_samples"),
        median("per_sample", "run_2_samples"),
        median("per_sample", "rhs_chained"),
    ) {
        let per = (x - y) / 9999.0;
        let ok = if per <= r { "met" } else { "NOT met" };
        eprintln!(
            "ratio item 3: (run_10001_samples {x:.0} ns - run_2_samples {y:.0} ns) / 9999 = \
             {per:.2} ns per sample / rhs_chained {r:.2} ns = {:.3} (target <= 1: {ok})",
            per / r
        );
    }
}

fn engine_e2e(c: &mut Criterion) {
    let s = case3("dopri5", &[]);
    let steps = summarised(&s, Backend::Engine).steps;
    let y0 = squeal::mechanics::statics::initial_state(&s.model).unwrap();
    let mut w = EngineWorld::new(&s.model, &s.engine).unwrap();
    w.start(&y0).unwrap();
    let mut g = c.benchmark_group("engine_e2e");
    g.bench_function("step", |b| {
        b.iter(|| {
            // Restart now and then so the pad stays in its oscillation (benches/engine.rs).
            if w.steps() % 100_000 == 99_999 {
                w.start(&y0).unwrap();
            }
            w.step().unwrap()
        })
    });
    g.sample_size(20);
    g.bench_function("run", |b| b.iter(|| summarised(&s, Backend::Engine)));
    g.finish();
    let per = 1.0 / steps as f64;
    ratio(
        "item 5, run per step / step",
        "engine_e2e",
        "run",
        "step",
        per,
        1.2,
    );
}

criterion_group!(benches, rhs_hand, per_sample, engine_e2e);
criterion_main!(benches);
