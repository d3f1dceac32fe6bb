//! `squeal cycle SCENE [--from T] [--out DIR] [--plot]`: the limit cycle the scene settles
//! into, by shooting after a transient of T s; writes cycle.json and cycle.csv (one period).

use super::{start, Failure};
use crate::analysis::cycle::{self, model_flow, ModelFlow};
use crate::output::{write_atomic, CsvWriter};
use crate::report::cycle::{figure, CycleReport, PeriodSamples};
use crate::run::Observer;
use std::path::{Path, PathBuf};

/// Forwards the samples before `t_stop` (one period, its end left out: it is the start).
struct Before<'a>(f64, &'a mut dyn Observer);

impl Observer for Before<'_> {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        if t < self.0 {
            self.1.sample(t, state, forces)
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
    crate::simulation::check_scene(&scene, &[crate::Backend::Ode])?;
    let settings = crate::simulation::scene_settings(&scene);
    let t0 = std::time::Instant::now();
    let c = cycle::find_cycle(&scene.model, &settings, from).map_err(|e| Failure::NoCycle {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    let wall = t0.elapsed().as_secs_f64();
    let model = &scene.model;
    let flow = ModelFlow::new(
        model.clone(),
        model_flow::shooting_settings(model, &settings),
        &c.start,
        2.0 * std::f64::consts::PI / c.orbit.period,
    );
    let period = c.orbit.period;
    let shown = dir.dest("cycle.csv");
    let mut csv =
        CsvWriter::create(&dir.file("cycle.csv"), &shown, model).map_err(Failure::write(&shown))?;
    let mut samples = PeriodSamples::default();
    {
        let mut both = (&mut csv, &mut samples);
        let mut obs = Before(period, &mut both);
        flow.observe(
            &flow.reduce(&c.start),
            period,
            scene.solver.output_dt,
            &mut obs,
        )
        .map_err(Failure::run(path))?;
    }
    csv.commit().map_err(Failure::write(&shown))?;
    let report = CycleReport::new(&scene, &c);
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
        "{}: limit cycle after {} s: period {} s ({} Hz), {} (largest non-trivial Floquet multiplier {}), found in {wall:.2} s",
        scene.name,
        crate::text::num(c.from, 6),
        crate::text::num(period, 8),
        crate::text::num(1.0 / period, 8),
        match (c.floquet.stable, c.floquet.neutral) {
            (_, true) => "neutral",
            (true, _) => "stable",
            _ => "unstable",
        },
        crate::text::num(c.floquet.max_nontrivial, 6),
    );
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
        crate::text::num(c.stats.stick_fraction, 4)
    );
    if plot {
        println!("plot: {}", svg.display());
    }
    println!("wrote {}", shown_dir.display());
    Ok(())
}
