//! Criterion benchmarks of DOP853 against Dopri5 on case 3 (10 001 output samples) at rtol
//! 1e-6, 1e-9 and 1e-12, with atol 1e-16 (nearly pure relative control) and the scene's 1e-13.
//! Before timing, it prints each run's RHS evaluations, steps and its contact-force error
//! against a DOP853 reference at rtol 1e-14, atol 1e-16.
//! Run with `cargo bench --bench dop853 -- --warm-up-time 1 --measurement-time 2`.

use criterion::{criterion_group, criterion_main, Criterion};
use squeal::run::Discard;
use squeal::{Backend, Observer, Scene};
use std::path::Path;

/// Case 3 with the given method and tolerances, sampled every `output_dt`.
fn case3(method: &str, rtol: f64, atol: f64, output_dt: f64) -> Scene {
    let path = format!("{}/scenes/paper/case3.toml", env!("CARGO_MANIFEST_DIR"));
    let src = std::fs::read_to_string(&path).unwrap();
    let src = src.replace("method = \"dopri5\"", &format!("method = \"{method}\""));
    let ov = [
        ("solver.rtol".to_string(), rtol),
        ("solver.atol".to_string(), atol),
        ("solver.output_dt".to_string(), output_dt),
    ];
    Scene::parse_with(&src, Path::new(&path), &ov).unwrap()
}

/// The scene's output step: 10 001 samples over t_end = 0.01 s.
const SAMPLED: f64 = 1e-6;

/// Keeps the normalised contact forces of every sample.
#[derive(Default)]
struct Forces(Vec<f64>);

impl Observer for Forces {
    fn sample(&mut self, _t: f64, _y: &[f64], f: &[f64]) -> std::io::Result<()> {
        self.0.extend_from_slice(f);
        Ok(())
    }
}

fn forces(scene: &Scene) -> (Vec<f64>, squeal::RunStats) {
    let mut obs = Forces::default();
    let stats = squeal::simulate(scene, Backend::Ode, &mut obs).unwrap();
    (obs.0, stats)
}

/// Max |F - F_ref| over all samples, N/P0.
fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

/// Prints, per target force accuracy, the RHS evaluations of each method at the loosest
/// decade of rtol (atol = 1e-3 rtol, as the `accuracy_case3` benchmark) that reaches it.
fn equal_accuracy(reference: &[f64]) {
    let runs = |method: &str| -> Vec<(f64, f64, u64)> {
        (3..=13)
            .map(|e| {
                let rtol = 10f64.powi(-e);
                let (f, st) = forces(&case3(method, rtol, 1e-3 * rtol, SAMPLED));
                (rtol, max_diff(&f, reference), st.rhs_evals)
            })
            .collect()
    };
    let (r5, r8) = (runs("dopri5"), runs("dop853"));
    for (name, r) in [("dopri5", &r5), ("dop853", &r8)] {
        for (rtol, err, evals) in r.iter() {
            let atol = 1e-3 * rtol;
            eprintln!(
                "{name} rtol {rtol:e} atol {atol:.0e}: max |F - F_ref| = {err:.2e} P0, \
                 {evals} RHS evaluations"
            );
        }
    }
    for target in [1e-2, 1e-3, 1e-4, 1e-6, 1e-8, 1e-10] {
        let pick = |r: &[(f64, f64, u64)]| r.iter().find(|x| x.1 <= target).copied();
        if let (Some(a), Some(b)) = (pick(&r5), pick(&r8)) {
            eprintln!(
                "accuracy {target:e} P0: dopri5 rtol {:e} {} evaluations, dop853 rtol {:e} {} \
                 evaluations (ratio {:.2})",
                a.0,
                a.2,
                b.0,
                b.2,
                a.2 as f64 / b.2 as f64
            );
        }
    }
}

fn dop853_vs_dopri5(c: &mut Criterion) {
    let (reference, _) = forces(&case3("dop853", 1e-14, 1e-16, SAMPLED));
    equal_accuracy(&reference);
    let mut g = c.benchmark_group("dop853_case3");
    g.sample_size(20);
    for (atol, rtol) in [1e-16, 1e-13]
        .into_iter()
        .flat_map(|a| [1e-6, 1e-9, 1e-12].map(|r| (a, r)))
    {
        for method in ["dopri5", "dop853"] {
            let s = case3(method, rtol, atol, SAMPLED);
            let (f, st) = forces(&s);
            let err = max_diff(&f, &reference);
            eprintln!(
                "{method} rtol {rtol:e} atol {atol:e}: {} RHS evaluations, {} steps, {} rejected, \
                 max |F - F_ref| = {err:.2e} P0",
                st.rhs_evals, st.steps, st.rejected
            );
            g.bench_function(format!("{method}_rtol{rtol:e}_atol{atol:e}"), |b| {
                b.iter(|| squeal::simulate(&s, Backend::Ode, &mut Discard).unwrap())
            });
            // The integration alone: two samples (t = 0 and t_end), no dense sampling.
            let s = case3(method, rtol, atol, 0.01);
            g.bench_function(
                format!("{method}_rtol{rtol:e}_atol{atol:e}_unsampled"),
                |b| b.iter(|| squeal::simulate(&s, Backend::Ode, &mut Discard).unwrap()),
            );
        }
    }
    g.finish();
}

criterion_group!(benches, dop853_vs_dopri5);
criterion_main!(benches);
