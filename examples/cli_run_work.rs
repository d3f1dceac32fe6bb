//! The in-process work of `squeal run SCENE --no-csv`, timed: the run with its summary
//! observer (what summary.json's `wall_s` times), then the summary and its JSON text, as
//! src/cli/run.rs does them (no files, no progress line), buffers freed: the like-for-like
//! yardstick of python/bench_case3.py for `Scene.run()`, which does this plus the arrays.
//! `cargo run --release --example cli_run_work -- SCENE [N]`: prints one line per run,
//! `work_s wall_s` (whole work and the loop alone, s), after one untimed warm-up run.
use squeal::output::{Overrides, SummaryObserver};
use squeal::run::Sampler;
use squeal::Backend;
use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let path = args.next().expect("usage: cli_run_work SCENE [N]");
    let n: usize = args.next().map_or(7, |s| s.parse().expect("N: a count"));
    let path = Path::new(&path);
    let src = squeal::scene::read_source(path).expect("scene readable");
    let scene = squeal::Scene::parse(&src, path).expect("scene valid");
    for i in 0..=n {
        let t0 = Instant::now();
        // As cli::run: the checks, the sample count, the observer, the run, the summary text.
        squeal::simulation::check_scene(&scene, &[Backend::Ode]).expect("scene runs");
        black_box(Sampler::new(scene.t_end, scene.solver.output_dt).count());
        let mut watch = SummaryObserver::new(&scene, 0.0);
        let run = squeal::simulate(&scene, Backend::Ode, &mut watch).expect("run");
        let text = Overrides::default().finish(watch.summary(&scene, &run).to_json());
        // Freed within the timing, as the Python call frees its own (the spectra's buffers).
        drop(black_box((watch, text)));
        let work = t0.elapsed().as_secs_f64();
        if i > 0 {
            println!("{work:.9} {:.9}", run.wall_s);
        }
    }
}
