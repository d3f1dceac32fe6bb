//! `squeal cycle SCENE [--from T] [--out DIR] [--plot]`: the limit cycle the scene settles
//! into, by shooting after a transient of T s; writes cycle.json and cycle.csv (one period).

use super::{start, Failure};
use crate::analysis::cycle::{self, ModelFlow};
use crate::output::{write_atomic, CsvWriter};
use crate::report::cycle::{csv_step, figure, CycleReport, DecayReport, PeriodSamples, MAX_CSV_ROWS};
use crate::run::Observer;
use std::path::{Path, PathBuf};

/// Most points per curve of cycle.svg (the samples are thinned evenly beyond it).
pub const MAX_PLOT_POINTS: usize = 20_000;

/// Keeps every k-th sample for the figure.
struct Thin<'a>(u64, u64, &'a mut PeriodSamples);

impl Observer for Thin<'_> {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        let keep = self.1 % self.0 == 0;
        self.1 += 1;
        if keep {
            self.2.sample(t, state, forces)
        } else {
            Ok(())
        }
    }
}

pub(super) fn cycle(
    path: &Path,
    from: Option<f64>,
    out: Option<PathBuf>,
    plot: bool,
    set: &[String],
) -> Result<(), Failure> {
    // Read, --set and lock first: a busy or read-only --out fails before the search.
    let super::Started {
        scene,
        overrides,
        dir,
        ..
    } = start(path, set, out, "-cycle")?;
    let from = from.unwrap_or(cycle::DEFAULT_FROM);
    if !(from.is_finite() && from >= 0.0) {
        return Err(Failure::argument(
            "--from",
            format!("{from} s: the transient must be a finite time >= 0"),
        ));
    }
    let dt = scene.solver.output_dt;
    if from / dt > crate::scene::MAX_SAMPLES {
        return Err(Failure::argument(
            "--from",
            format!(
                "{from} s over the output step {dt:e} s is {:.3e} samples of transient; at most {:e} (as for t_end)",
                from / dt,
                crate::scene::MAX_SAMPLES
            ),
        ));
    }
    crate::simulation::check_scene(&scene, &[crate::Backend::Ode])?;
    let settings = crate::simulation::scene_settings(&scene);
    let t0 = std::time::Instant::now();
    let no_cycle = |e: cycle::CycleError| Failure::NoCycle {
        path: path.to_path_buf(),
        reason: e.to_string(),
    };
    let outcome = cycle::analyse(&scene.model, &settings, from, &cycle::Budget::default())
        .map_err(no_cycle)?;
    let wall = t0.elapsed().as_secs_f64();
    let c = match outcome {
        cycle::Outcome::Decays(d) => {
            let report = DecayReport::new(&scene, &d);
            write_atomic(&dir.file("cycle.json"), overrides.finish(report.to_json()).as_bytes())
                .map_err(Failure::write(&dir.dest("cycle.json")))?;
            let shown_dir = dir.path().to_path_buf();
            dir.commit()?;
            println!(
                "{}: the transient decays to the equilibrium (every swing below {} of P0 at t = {} s), found in {wall:.2} s",
                scene.name,
                crate::text::num(cycle::settle::DECAY_SWING, 2),
                crate::text::num(d.t, 6)
            );
            println!("wrote {}", shown_dir.display());
            return Ok(());
        }
        cycle::Outcome::Cycle(c) => c,
    };
    let model = &scene.model;
    let period = c.orbit.period;
    let csv_dt = csv_step(dt, period);
    let shown = dir.dest("cycle.csv");
    let mut csv =
        CsvWriter::create(&dir.file("cycle.csv"), &shown, model).map_err(Failure::write(&shown))?;
    let mut samples = PeriodSamples::default();
    let flow = {
        let every = if plot {
            ((period / csv_dt) as u64 / MAX_PLOT_POINTS as u64).max(1)
        } else {
            u64::MAX
        };
        let mut thin = Thin(every, 0, &mut samples);
        let mut both = (&mut csv, &mut thin);
        ModelFlow::period(model, &settings, &c, csv_dt, &mut both).map_err(Failure::run(path))?
    };
    csv.commit().map_err(Failure::write(&shown))?;
    let report = CycleReport::new(&scene, &c, csv_dt);
    write_atomic(&dir.file("cycle.json"), overrides.finish(report.to_json()).as_bytes())
        .map_err(Failure::write(&dir.dest("cycle.json")))?;
    if plot {
        figure(
            &dir.file("cycle.svg"),
            &scene,
            &flow.coords,
            &samples,
            period,
        )?;
    }
    let svg = dir.dest("cycle.svg");
    let shown_dir = dir.path().to_path_buf();
    dir.commit()?;
    println!(
        "{}: cycle found after {} s: period {} s ({} Hz), {} (largest non-trivial Floquet multiplier {} +- {}), found in {wall:.2} s",
        scene.name,
        crate::text::num(c.from, 6),
        crate::text::num(period, 8),
        crate::text::num(1.0 / period, 8),
        c.floquet.verdict.as_str(),
        crate::text::num(c.floquet.max_nontrivial, 6),
        crate::text::num(c.floquet.tolerance, 2),
    );
    if let Some(f) = &c.fate {
        println!(
            "  a run from near it {}",
            crate::report::cycle::describe_fate(f)
        );
    }
    for (name, s) in &c.stats.contacts {
        println!(
            "  {name}: mean {} pp {} min {} max {} in contact {}",
            crate::text::num(s.mean, 4),
            crate::text::num(s.pp, 4),
            crate::text::num(s.min, 4),
            crate::text::num(s.max, 4),
            crate::text::num(s.in_contact, 4)
        );
    }
    println!(
        "  stick fraction {}",
        crate::text::num(c.stats.stick_fraction, 7)
    );
    if csv_dt > dt {
        println!(
            "  cycle.csv at {} s per row (the period over {} rows), not the scene's {} s",
            crate::text::num(csv_dt, 6),
            MAX_CSV_ROWS,
            crate::text::num(dt, 6)
        );
    }
    if plot {
        println!("plot: {}", svg.display());
    }
    println!("wrote {}", shown_dir.display());
    Ok(())
}
