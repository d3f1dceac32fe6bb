//! Min-of-batches time of one RHS evaluation, undamped (case 3) and damped (case3-damped):
//! 400 batches of 20 000 calls, the fastest batch per call, which a loaded machine disturbs
//! less than criterion's mean. `cargo run --release --example rhs_min_time`; pin it with
//! `taskset -c 1` for the figures in docs/performance.md.
use squeal::mechanics::System;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

fn min_ns(mut f: impl FnMut()) -> f64 {
    let n = 20_000;
    let mut best = f64::INFINITY;
    for _ in 0..400 {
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
        if !Path::new(&p).exists() {
            continue;
        }
        let s = squeal::Scene::load(Path::new(&p)).unwrap();
        let sys = System::new(&s.model);
        let mut y = squeal::mechanics::statics::initial_state(&s.model).unwrap();
        y[4] = 0.01;
        y[5] = 0.3;
        let engaged = [true; 8];
        let mut dy = [0.0; 6];
        let t = min_ns(|| {
            sys.derivative(black_box(&y), &engaged, &mut dy);
            black_box(dy[3]);
        });
        let fl = min_ns(|| {
            let a = black_box(y[2]).sin_cos();
            black_box(a);
        });
        println!("{name}: rhs {t:.2} ns  (sin_cos {fl:.2} ns)");
    }
}
