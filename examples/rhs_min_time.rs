//! Min-of-batches cost of one RHS evaluation, undamped (case 3) and damped (case3-damped),
//! three ways: calls on one state (the CPU overlaps them: throughput), calls chained through
//! the state as an integrator's stages are (latency), and whole `squeal::simulate` calls
//! (the scene's solver, two output samples, set-up included) divided by their RHS
//! evaluations. The fastest batch is taken, which a
//! loaded machine disturbs less than criterion's mean.
//! `cargo run --release --example rhs_min_time`; pin it with `taskset -c 1` for the figures
//! in docs/performance.md and docs/damping.md.
use squeal::mechanics::System;
use squeal::run::Discard;
use squeal::Backend;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

/// Fastest of `batches` batches of `n` calls, per call, in ns.
fn min_ns(batches: usize, n: usize, mut f: impl FnMut()) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..batches {
        let t = Instant::now();
        for _ in 0..n {
            f();
        }
        best = best.min(t.elapsed().as_secs_f64() * 1e9 / n as f64);
    }
    best
}

fn main() {
    let dir = env!("CARGO_MANIFEST_DIR");
    for name in [
        "scenes/paper/case3.toml",
        "scenes/damping/case3-damped.toml",
    ] {
        let p = format!("{dir}/{name}");
        let src = std::fs::read_to_string(&p).unwrap();
        // Two output samples: the run is the integrator's, not the observers'.
        let ov = [("solver.output_dt".to_string(), 0.01)];
        let s = squeal::Scene::parse_with(&src, Path::new(&p), &ov).unwrap();
        let sys = System::new(&s.model);
        let mut y = squeal::mechanics::statics::initial_state(&s.model).unwrap();
        y[4] = 0.01;
        y[5] = 0.3;
        let engaged = [true; 8];
        let mut dy = [0.0; 6];
        let independent = min_ns(400, 20_000, || {
            sys.derivative(black_box(&y), &engaged, &mut dy);
            black_box(dy[3]);
        });
        // Each call on `y + 1e-100 dy` of the previous one: the state keeps its value where
        // it is not zero, and no product comes near the subnormals.
        let mut z = y.clone();
        let chained = min_ns(400, 20_000, || {
            sys.derivative(&z, &engaged, &mut dy);
            for i in 0..6 {
                z[i] = y[i] + 1e-100 * dy[i];
            }
        });
        black_box(&z);
        let evals = squeal::simulate(&s, Backend::Ode, &mut Discard)
            .unwrap()
            .rhs_evals;
        let run = min_ns(60, 1, || {
            black_box(squeal::simulate(&s, Backend::Ode, &mut Discard).unwrap());
        });
        println!(
            "{name}: rhs {independent:.2} ns independent, {chained:.2} ns chained; \
             run {:.1} ns per evaluation ({evals} evaluations)",
            run / evals as f64
        );
    }
}
