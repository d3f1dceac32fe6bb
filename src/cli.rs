//! The `squeal` command line: argument parsing (clap derive), the commands, and the mapping
//! of failures to exit codes (0 success, 1 I/O, 2 bad input, 3 simulation failure).

use crate::analysis::{table, Statistics};
use crate::output::{write_atomic, CsvWriter, Summary};
use crate::run::Backend;
use crate::scene::Scene;
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(
    name = "squeal",
    version,
    about = "Minimal-order brake-squeal models: Sen & Singh's 3-DOF pad and its prior 2-DOF model"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run one scene: writes DIR/timeseries.csv and DIR/summary.json and prints a summary.
    Run {
        /// Scene file (TOML).
        scene: PathBuf,
        #[arg(long, default_value_t = Backend::Ode)]
        backend: Backend,
        /// Output directory [default: out/<scene file stem>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Skip the time-series CSV (summary only).
        #[arg(long)]
        no_csv: bool,
        /// Also write DIR/forces.svg (time histories, paper figs. 2-5) and DIR/spectrum.svg.
        #[arg(long)]
        plot: bool,
        /// Transient cut of the force spectra, s (samples before it are left out).
        #[arg(long, default_value_t = 0.0)]
        transient: f64,
    },
    /// Complex eigenvalue analysis about the static equilibrium with friction; writes
    /// DIR/stability.json (and DIR/loci.svg with --mu).
    Stability {
        scene: PathBuf,
        /// Output directory [default: out/<scene file stem>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Eigenvalue loci over mu, FROM:TO:STEP (Coulomb friction of that coefficient).
        #[arg(long)]
        mu: Option<String>,
    },
    /// Run a scene over a grid of parameters; writes DIR/sweep.csv, DIR/sweep.json and
    /// heat maps DIR/map-*.svg over the two varying keys.
    Sweep {
        scene: PathBuf,
        /// support.a1_deg values: FROM:TO:STEP, A,B,C or one value.
        #[arg(long)]
        a1: Option<String>,
        /// support.a2_deg values.
        #[arg(long)]
        a2: Option<String>,
        /// friction.mu values.
        #[arg(long)]
        mu: Option<String>,
        /// Any numeric scene key: KEY=FROM:TO:STEP (repeatable), e.g. contact.k[0]=1e7:2e7:5e6.
        #[arg(long = "set", value_name = "KEY=VALUES")]
        set: Vec<String>,
        /// Worker threads [default: all cores].
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..))]
        jobs: Option<u16>,
        /// Run only slice K of N of the grid (1-based), for job arrays; join with `merge`.
        #[arg(long)]
        shard: Option<String>,
        #[arg(long, default_value_t = Backend::Ode)]
        backend: Backend,
        /// Output directory [default: out/<scene file stem>-sweep].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Transient cut of the force spectra, s.
        #[arg(long, default_value_t = 0.0)]
        transient: f64,
        /// Extra heat-map metric (a sweep.csv column, or CONTACT.loss), repeatable.
        #[arg(long = "map")]
        maps: Vec<String>,
        /// Step budget per point (ODE backend; 0: the scene's own solver.max_steps).
        #[arg(long, default_value_t = crate::analysis::sweep::DEFAULT_MAX_STEPS)]
        max_steps: u64,
    },
    /// Join sweep shards (directories written by `sweep --shard K/N`) into one sweep.
    Merge {
        /// Shard output directories.
        #[arg(required = true)]
        shards: Vec<PathBuf>,
        #[arg(long)]
        out: PathBuf,
        /// Extra heat-map metric, repeatable.
        #[arg(long = "map")]
        maps: Vec<String>,
    },
    /// Reproduce the paper's Table 1 from the bundled paper scenes; writes DIR/table1.csv.
    Table {
        #[arg(long, default_value_t = Backend::Ode)]
        backend: Backend,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
    /// Validate a scene and print what it describes.
    Check { scene: PathBuf },
    /// Run one scene on both backends and compare the normalised contact forces; writes
    /// DIR/compare.json.
    Compare {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Output directory [default: out/<scene file stem>-compare].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Agreement tolerance on N/P0.
        #[arg(long, default_value_t = crate::engine::compare::DEFAULT_TOLERANCE)]
        tolerance: f64,
        /// Override the scene's engine.springs ("force" or "joint").
        #[arg(long)]
        springs: Option<String>,
        /// Override the scene's engine.dt, s.
        #[arg(long)]
        engine_dt: Option<f64>,
        /// Override the scene's engine.substeps.
        #[arg(long)]
        substeps: Option<usize>,
        /// Also write DIR/compare.svg: both backends' contact forces overlaid.
        #[arg(long)]
        plot: bool,
    },
}

/// A failure, with the exit code it maps to.
#[derive(Debug)]
pub enum Failure {
    /// Bad input (scene or arguments): exit code 2.
    Input(String),
    /// The simulation failed (diverged, no equilibrium): exit code 3.
    Simulation(String),
    /// Output could not be written: exit code 1.
    Io(String),
}

impl Failure {
    pub fn code(&self) -> u8 {
        match self {
            Failure::Io(_) => 1,
            Failure::Input(_) => 2,
            Failure::Simulation(_) => 3,
        }
    }
    fn message(&self) -> &str {
        match self {
            Failure::Io(m) | Failure::Input(m) | Failure::Simulation(m) => m,
        }
    }
}

impl From<crate::SceneError> for Failure {
    fn from(e: crate::SceneError) -> Self {
        Failure::Input(e.to_string())
    }
}

/// Entry point of the binary.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match dispatch(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("squeal: error: {}", f.message());
            ExitCode::from(f.code())
        }
    }
}

fn dispatch(cmd: Command) -> Result<(), Failure> {
    match cmd {
        Command::Run {
            scene,
            backend,
            out,
            no_csv,
            plot,
            transient,
        } => cmd_run(&scene, backend, out, no_csv, plot, transient),
        Command::Stability { scene, out, mu } => cmd_stability(&scene, out, mu.as_deref()),
        Command::Sweep {
            scene,
            a1,
            a2,
            mu,
            set,
            jobs,
            shard,
            backend,
            out,
            transient,
            maps,
            max_steps,
        } => {
            let mut axes = Vec::new();
            for (key, v) in [
                ("support.a1_deg", a1),
                ("support.a2_deg", a2),
                ("friction.mu", mu),
            ] {
                if let Some(v) = v {
                    axes.push((key.to_string(), v));
                }
            }
            for kv in set {
                let (k, v) = kv
                    .split_once('=')
                    .ok_or_else(|| Failure::Input(format!("--set `{kv}`: expected KEY=VALUES")))?;
                axes.push((k.trim().to_string(), v.to_string()));
            }
            cmd_sweep(
                &scene,
                axes,
                jobs.map(usize::from),
                shard.as_deref(),
                backend,
                out,
                transient,
                &maps,
                (max_steps > 0).then_some(max_steps),
            )
        }
        Command::Merge { shards, out, maps } => cmd_merge(&shards, &out, &maps),
        Command::Table { backend, out } => cmd_table(backend, &out),
        Command::Compare {
            scene,
            out,
            tolerance,
            springs,
            engine_dt,
            substeps,
            plot,
        } => cmd_compare(&scene, out, tolerance, springs, engine_dt, substeps, plot),
        Command::Check { scene } => {
            let s = Scene::load(&scene)?;
            print!("{}", s.describe());
            Ok(())
        }
    }
}

/// An output directory that is removed again on failure if this run created it (and it is
/// still empty), so a failed run leaves nothing behind.
pub struct OutDir {
    pub path: PathBuf,
    created: bool,
    keep: bool,
}

impl OutDir {
    pub fn create(path: &Path) -> Result<OutDir, Failure> {
        let created = !path.exists();
        std::fs::create_dir_all(path)
            .map_err(|e| Failure::Io(format!("cannot create {}: {e}", path.display())))?;
        Ok(OutDir {
            path: path.to_path_buf(),
            created,
            keep: false,
        })
    }
    pub fn file(&self, name: &str) -> PathBuf {
        self.path.join(name)
    }
    pub fn keep(mut self) {
        self.keep = true;
    }
}

impl Drop for OutDir {
    fn drop(&mut self) {
        if self.created && !self.keep {
            let _ = std::fs::remove_dir(&self.path);
        }
    }
}

/// A failed run of the scene at `path`: output errors are I/O (exit 1), the rest simulation
/// failures (exit 3).
fn run_failure(path: &Path) -> impl Fn(crate::RunError) -> Failure + '_ {
    move |e| match e {
        crate::RunError::Output(m) => Failure::Io(m.to_string()),
        e => Failure::Simulation(format!("{}: {e}", path.display())),
    }
}

/// An output step that the engine cannot sample on is bad input (exit 2), checked before
/// any run starts.
fn check_engine_sampling(scene: &Scene, path: &Path) -> Result<(), Failure> {
    crate::engine::steps_per_sample(scene.engine.dt, scene.solver.output_dt)
        .map(|_| ())
        .map_err(|e| Failure::Input(format!("{}: {e}", path.display())))
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> Failure + '_ {
    move |e| Failure::Io(format!("cannot write {}: {e}", path.display()))
}

fn cmd_run(
    path: &Path,
    backend: Backend,
    out: Option<PathBuf>,
    no_csv: bool,
    plot: bool,
    transient: f64,
) -> Result<(), Failure> {
    use crate::analysis::spectrum::{ForceBuffer, DEFAULT_CAP};
    let scene = Scene::load(path)?;
    if backend == Backend::Engine {
        check_engine_sampling(&scene, path)?;
    }
    let dir = out.unwrap_or_else(|| Path::new("out").join(path.file_stem().unwrap_or_default()));
    let dir = OutDir::create(&dir)?;
    let mut stats = Statistics::new(&scene.model, 0.0);
    let mut buf = ForceBuffer::new(&scene.model, scene.solver.output_dt, transient, DEFAULT_CAP);
    let samples = crate::run::Sampler::new(scene.t_end, scene.solver.output_dt).count();
    let mut hist = plot
        .then(|| crate::plot::History::new(&scene.model, samples, crate::plot::ENVELOPE_BUCKETS));
    let csv_path = dir.file("timeseries.csv");
    let run = {
        let mut obs = (&mut stats, (&mut buf, OptObs(hist.as_mut())));
        if no_csv {
            crate::simulate(&scene, backend, &mut obs)
        } else {
            let mut csv = CsvWriter::create(&csv_path, &scene.model).map_err(io(&csv_path))?;
            let r = crate::simulate(&scene, backend, &mut (&mut csv, &mut obs));
            if r.is_ok() {
                csv.commit().map_err(io(&csv_path))?;
            }
            r
        }
    };
    let run = run.map_err(run_failure(path))?;
    let mut summary = Summary::new(&scene, &stats, &run);
    summary.spectrum = buf.dominant().into_iter().collect();
    let sum_path = dir.file("summary.json");
    write_atomic(&sum_path, summary.to_json().as_bytes()).map_err(io(&sum_path))?;
    print!("{}", summary_table(&summary));
    if let Some(h) = hist {
        let title = format!("{} [{}]", scene.name, run.backend);
        let fp = dir.file("forces.svg");
        plot_forces(&fp, &title, &scene, h).map_err(|e| Failure::Io(e.to_string()))?;
        let sp = dir.file("spectrum.svg");
        plot_spectrum(&sp, &title, &buf).map_err(|e| Failure::Io(e.to_string()))?;
        println!("plots: {}, {}", fp.display(), sp.display());
    }
    println!("wrote {}", dir.path.display());
    dir.keep();
    Ok(())
}

/// An optional observer.
struct OptObs<'a, O: crate::Observer>(Option<&'a mut O>);

impl<O: crate::Observer> crate::Observer for OptObs<'_, O> {
    fn sample(&mut self, t: f64, state: &[f64], forces: &[f64]) -> std::io::Result<()> {
        match &mut self.0 {
            Some(o) => o.sample(t, state, forces),
            None => Ok(()),
        }
    }
}

/// Panel captions and axis labels of a contact in the paper's notation.
fn contact_panel(scene: &Scene, j: usize) -> crate::plot::Panel {
    let name = &scene.model.contacts[j].name;
    let letter = (b'a' + j as u8) as char;
    let (cap, sym) = match (scene.kind, name.as_str()) {
        (crate::scene::ModelKind::Prior2, _) => (
            "contact force of the prior 2-DOF model".to_string(),
            "Fc".to_string(),
        ),
        (_, "leading") => ("leading edge (C3)".to_string(), "N3".to_string()),
        (_, "trailing") => ("trailing edge (C4)".to_string(), "N4".to_string()),
        _ => (format!("contact {name}"), format!("N({name})")),
    };
    crate::plot::Panel {
        caption: format!("({letter}) {cap}"),
        y_label: format!("{sym} / P0 (-)"),
    }
}

/// The run's force time histories, one stacked panel per contact (paper figs. 2-5).
pub fn plot_forces(
    path: &Path,
    title: &str,
    scene: &Scene,
    hist: crate::plot::History,
) -> Result<(), crate::plot::PlotError> {
    let series = hist.series();
    let panels: Vec<_> = (0..series.len()).map(|j| contact_panel(scene, j)).collect();
    let traces: Vec<_> = series
        .iter()
        .enumerate()
        .map(|(j, (n, t, y))| crate::plot::Trace {
            label: n,
            t,
            y,
            panel: j,
        })
        .collect();
    crate::plot::time_histories(path, title, &panels, &traces)
}

/// Amplitude spectra of the buffered contact forces.
pub fn plot_spectrum(
    path: &Path,
    title: &str,
    buf: &crate::analysis::spectrum::ForceBuffer,
) -> Result<(), crate::plot::PlotError> {
    use crate::analysis::spectrum::{amplitude_spectrum, dominant};
    let mut rows = Vec::new();
    let mut fmax: f64 = 3000.0;
    let mut nyq = f64::INFINITY;
    for (name, s) in buf.series() {
        let (f, a) = amplitude_spectrum(&s.values, s.dt);
        let d = dominant(&s.values, s.dt).map(|p| p.frequency_hz);
        if let Some(d) = d {
            fmax = fmax.max(3.0 * d);
        }
        nyq = nyq.min(0.5 / s.dt);
        rows.push((format!("{name} force spectrum"), f, a, d));
    }
    crate::plot::spectra(
        path,
        &format!("{title}: contact-force spectra (Hann, mean removed)"),
        &rows,
        fmax.min(nyq),
    )
}

/// A short human-readable table of a run's summary.
pub fn summary_table(s: &Summary) -> String {
    use std::fmt::Write;
    let mut o = String::new();
    let _ = writeln!(
        o,
        "{} [{}]: t_end = {} s, {} steps, {} RHS evaluations, {:.3} s wall",
        s.scene, s.backend, s.t_end, s.steps, s.rhs_evals, s.wall_s
    );
    let _ = writeln!(
        o,
        "{:<16} {:>8} {:>8} {:>8} {:>8} {:>10}",
        "contact", "mean", "pp", "min", "max", "in_contact"
    );
    for (name, c) in &s.contacts {
        let _ = writeln!(
            o,
            "{:<16} {:>8.4} {:>8.4} {:>8.4} {:>8.4} {:>10.4}",
            name, c.mean, c.pp, c.min, c.max, c.in_contact
        );
    }
    for (body, f) in &s.body_states {
        let _ = writeln!(
            o,
            "{body} states: both {:.4}, leading only {:.4}, trailing only {:.4}, none {:.4}",
            f.both, f.leading_only, f.trailing_only, f.none
        );
    }
    o
}

fn cmd_compare(
    path: &Path,
    out: Option<PathBuf>,
    tolerance: f64,
    springs: Option<String>,
    engine_dt: Option<f64>,
    substeps: Option<usize>,
    plot: bool,
) -> Result<(), Failure> {
    use crate::settings::SpringMode;
    let mut scene = Scene::load(path)?;
    if !(tolerance > 0.0 && tolerance.is_finite()) {
        return Err(Failure::Input(format!(
            "--tolerance must be positive (got {tolerance})"
        )));
    }
    if let Some(s) = springs {
        scene.engine.springs = match s.as_str() {
            "force" => SpringMode::Force,
            "joint" => SpringMode::Joint,
            _ => {
                return Err(Failure::Input(format!(
                    "--springs must be \"force\" or \"joint\" (got {s:?})"
                )))
            }
        };
    }
    if let Some(dt) = engine_dt {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(Failure::Input(format!(
                "--engine-dt must be positive (got {dt})"
            )));
        }
        scene.engine.dt = dt;
    }
    if let Some(n) = substeps {
        if !(1..=64).contains(&n) {
            return Err(Failure::Input(format!(
                "--substeps must be between 1 and 64 (got {n})"
            )));
        }
        scene.engine.substeps = n;
    }
    check_engine_sampling(&scene, path)?;
    let (cmp, ode, eng) =
        crate::engine::compare::compare_recorded(&scene, tolerance).map_err(run_failure(path))?;
    let dir = out.unwrap_or_else(|| {
        Path::new("out").join(format!(
            "{}-compare",
            path.file_stem().unwrap_or_default().to_string_lossy()
        ))
    });
    let dir = OutDir::create(&dir)?;
    let p = dir.file("compare.json");
    write_atomic(&p, cmp.to_json().as_bytes()).map_err(io(&p))?;
    print!("{}", cmp.table());
    if plot {
        let panels: Vec<_> = (0..scene.model.contacts.len())
            .map(|j| contact_panel(&scene, j))
            .collect();
        let traces: Vec<_> = (0..panels.len())
            .flat_map(|j| {
                [("ode", &ode), ("engine", &eng)].map(|(label, r)| crate::plot::Trace {
                    label,
                    t: &r.t,
                    y: &r.forces[j],
                    panel: j,
                })
            })
            .collect();
        let title = format!(
            "{}: ode vs engine (dt {:e} s, springs {})",
            scene.name, scene.engine.dt, cmp.engine_springs
        );
        let fp = dir.file("compare.svg");
        crate::plot::time_histories(&fp, &title, &panels, &traces)
            .map_err(|e| Failure::Io(e.to_string()))?;
        println!("plot: {}", fp.display());
    }
    println!("wrote {}", p.display());
    dir.keep();
    Ok(())
}

fn cmd_table(backend: Backend, out: &Path) -> Result<(), Failure> {
    let t0 = std::time::Instant::now();
    let rows = table::reproduce(backend).map_err(|e| match e {
        table::TableError::Scene(s) => Failure::Input(s.to_string()),
        e => Failure::Simulation(e.to_string()),
    })?;
    let dir = OutDir::create(out)?;
    let p = dir.file("table1.csv");
    write_atomic(&p, table::csv(&rows).as_bytes()).map_err(io(&p))?;
    println!(
        "Table 1 reproduced on the {backend} backend ({:.2} s wall):\n",
        t0.elapsed().as_secs_f64()
    );
    print!("{}", table::markdown(&rows));
    println!("wrote {}", p.display());
    dir.keep();
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Analysis commands: stability, sweep, merge.

/// stability.json: the analysis at the scene's friction, and the loci over mu if asked.
#[derive(serde::Serialize)]
struct StabilityReport<'a> {
    scene: &'a str,
    scene_file: String,
    method: &'static str,
    fd_steps: [f64; 3],
    growth_tolerance: f64,
    /// The analysis at the scene's own friction law (null when it failed, see `error`).
    analysis: Option<&'a crate::analysis::stability::Analysis>,
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    loci: Option<&'a crate::analysis::stability::Loci>,
}

fn cmd_stability(path: &Path, out: Option<PathBuf>, mu: Option<&str>) -> Result<(), Failure> {
    use crate::analysis::stability;
    let scene = Scene::load(path)?;
    let model = &scene.model;
    let an = stability::analyse(model, model.friction);
    if let (Err(e), None) = (&an, mu) {
        return Err(Failure::Simulation(format!("{}: {e}", path.display())));
    }
    let mus = match mu {
        Some(r) => {
            let v = crate::analysis::sweep::parse_values(r)
                .map_err(|e| Failure::Input(format!("--mu {e}")))?;
            if v.iter().any(|m| *m < 0.0) || v.windows(2).any(|w| w[1] <= w[0]) {
                return Err(Failure::Input(
                    "--mu: values must be increasing and non-negative".into(),
                ));
            }
            Some(v)
        }
        None => None,
    };
    let loci = mus.as_ref().map(|m| stability::loci(model, m));
    let dir = out.unwrap_or_else(|| Path::new("out").join(path.file_stem().unwrap_or_default()));
    let dir = OutDir::create(&dir)?;
    let report = StabilityReport {
        scene: &scene.name,
        scene_file: scene.path.display().to_string(),
        method: "central finite differences of the first-order system at the static equilibrium with friction (Richardson error estimate from steps h and 2h); balanced real Schur (half size s^2 = eig(K) when the damping block is zero)",
        fd_steps: [
            stability::FD_STEP_POSITION,
            stability::FD_STEP_ANGLE,
            stability::FD_STEP_VELOCITY,
        ],
        growth_tolerance: stability::GROWTH_TOLERANCE,
        analysis: an.as_ref().ok(),
        error: an.as_ref().err().map(|e| e.to_string()),
        loci: loci.as_ref(),
    };
    let jp = dir.file("stability.json");
    let mut text = serde_json::to_string_pretty(&report).expect("report serialises");
    text.push('\n');
    write_atomic(&jp, text.as_bytes()).map_err(io(&jp))?;
    match &an {
        Ok(an) => print_analysis(&scene, an),
        Err(e) => println!("{} at the scene's friction: no analysis: {e}", scene.name),
    }
    if let Some(l) = &loci {
        match &l.onset {
            Some(o) => println!(
                "loci: first instability at critical mu = {:.6} (+- {:.1e}), {:?} at {:.2} Hz{}",
                o.critical_mu,
                o.mu_tolerance,
                o.mechanism,
                o.frequency_hz,
                o.merging_modes_hz
                    .map(|m| format!(", merging the modes at {:.2} and {:.2} Hz", m[0], m[1]))
                    .unwrap_or_default()
            ),
            None if l.unstable_from_start => println!("loci: unstable from the first mu"),
            None => println!("loci: no mode coupling over the mu range"),
        }
        if let Some(e) = &l.equilibrium_lost {
            println!(
                "loci: the friction equilibrium is lost between mu = {:.6} and {:.6}; lowest mode there {:.2} Hz (growth {:.3e} 1/s)",
                e.last_mu_with, e.first_mu_without, e.lowest_frequency_hz, e.growth_rate_there
            );
        }
        let pts: Vec<_> = l
            .points
            .iter()
            .filter_map(|p| p.modes.clone().map(|m| (p.mu, m)))
            .collect();
        let lp = dir.file("loci.svg");
        crate::plot::loci(
            &lp,
            &format!(
                "{}: eigenvalue loci against mu (linearised, ode model)",
                scene.name
            ),
            &pts,
            l.onset.as_ref().map(|o| o.critical_mu),
        )
        .map_err(|e| Failure::Io(e.to_string()))?;
        let bad = l.points.iter().filter(|p| p.error.is_some()).count();
        if bad > 0 {
            println!("loci: {bad} mu values without an equilibrium (see stability.json)");
        }
        println!("plot: {}", lp.display());
    }
    println!("wrote {}", jp.display());
    dir.keep();
    Ok(())
}

fn print_analysis(scene: &Scene, an: &crate::analysis::stability::Analysis) {
    println!(
        "{} at mu = {}: equilibrium residual {:.1e} P0, contact forces N/P0 {:?}",
        scene.name,
        an.mu,
        an.equilibrium_residual,
        an.contact_forces
            .iter()
            .map(|f| (f * 1e4).round() / 1e4)
            .collect::<Vec<_>>()
    );
    println!(
        "{:>6} {:>14} {:>16} {:>14}",
        "mode", "frequency Hz", "growth 1/s", "damping ratio"
    );
    for (i, m) in an.modes.iter().enumerate() {
        println!(
            "{:>6} {:>14.3} {:>16.6e} {:>14.3e}",
            i + 1,
            m.frequency_hz,
            m.growth_rate,
            m.damping_ratio
        );
    }
    match an.mechanism {
        Some(mech) => println!(
            "UNSTABLE: growth rate {:.4} 1/s at {:.3} Hz ({mech:?})",
            an.max_growth_rate,
            an.unstable_frequency_hz.unwrap_or(0.0)
        ),
        None => println!(
            "stable: largest real part {:.3e} 1/s (threshold {:.1e})",
            an.max_growth_rate, an.growth_threshold
        ),
    }
    println!(
        "Jacobian relative error (Richardson) {:.1e}; eigenvalue change h vs 2h {:.1e} 1/s",
        an.jacobian_rel_error, an.eigenvalue_fd_change
    );
}

/// Human-readable label of a swept key or a metric.
fn label_of(key: &str) -> String {
    match key {
        "support.a1_deg" => "a1 (deg)".into(),
        "support.a2_deg" => "a2 (deg)".into(),
        "friction.mu" => "mu (-)".into(),
        "max_growth_rate" => "largest linear growth rate (1/s)".into(),
        k => {
            if let Some(c) = k.strip_suffix(".loss") {
                format!("{c} contact-loss fraction (-)")
            } else if let Some(c) = k.strip_suffix(".pp") {
                format!("{c} N/P0 peak to peak (-)")
            } else if let Some(c) = k.strip_suffix(".mean") {
                format!("{c} N/P0 mean (-)")
            } else if let Some(c) = k.strip_suffix(".dominant_hz") {
                format!("{c} dominant frequency (Hz)")
            } else {
                k.to_string()
            }
        }
    }
}

/// Heat maps of `metrics` over the sweep's two varying keys; returns the files written.
fn write_maps(
    dir: &Path,
    out: &crate::analysis::sweep::Output,
    metrics: &[String],
) -> Result<Vec<PathBuf>, Failure> {
    use crate::analysis::sweep::metric;
    let axes = &out.manifest.grid.axes;
    let varying: Vec<usize> = (0..axes.len())
        .filter(|&k| axes[k].values.len() > 1)
        .collect();
    if varying.len() != 2 {
        if metrics.len() > crate::analysis::sweep::default_metrics(&out.manifest.columns).len() {
            eprintln!(
                "squeal: no heat maps: they need exactly two keys with several values ({} here)",
                varying.len()
            );
        }
        return Ok(Vec::new());
    }
    let (kx, ky) = (varying[0], varying[1]);
    let stride = |k: usize| -> usize { axes[k + 1..].iter().map(|a| a.values.len()).product() };
    let (sx, sy) = (stride(kx), stride(ky));
    let cols = &out.manifest.columns;
    let mut files = Vec::new();
    for m in metrics {
        let Some(v) = metric(cols, &out.rows, m) else {
            return Err(Failure::Input(format!(
                "--map `{m}`: no such sweep.csv column"
            )));
        };
        let grid: Vec<Vec<Option<f64>>> = (0..axes[kx].values.len())
            .map(|ix| {
                (0..axes[ky].values.len())
                    .map(|iy| v[ix * sx + iy * sy])
                    .collect()
            })
            .collect();
        let safe: String = m
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '_' || c == '.' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        let p = dir.join(format!("map-{safe}.svg"));
        crate::plot::heat_map(
            &p,
            &format!(
                "{} over {} x {} [{}; grey: failed]",
                label_of(m),
                axes[kx].key.rsplit('.').next().unwrap_or_default(),
                axes[ky].key.rsplit('.').next().unwrap_or_default(),
                out.manifest.backend
            ),
            (&label_of(&axes[kx].key), &axes[kx].values),
            (&label_of(&axes[ky].key), &axes[ky].values),
            &label_of(m),
            &grid,
        )
        .map_err(|e| Failure::Io(e.to_string()))?;
        files.push(p);
    }
    Ok(files)
}

fn write_sweep(dir: &OutDir, out: &crate::analysis::sweep::Output) -> Result<(), Failure> {
    let cp = dir.file("sweep.csv");
    let text = crate::analysis::sweep::csv_text(&out.manifest.columns, &out.rows);
    write_atomic(&cp, text.as_bytes()).map_err(io(&cp))?;
    let mp = dir.file("sweep.json");
    write_atomic(&mp, out.manifest.to_json().as_bytes()).map_err(io(&mp))?;
    Ok(())
}

fn map_metrics(out: &crate::analysis::sweep::Output, extra: &[String]) -> Vec<String> {
    let mut m = crate::analysis::sweep::default_metrics(&out.manifest.columns);
    for e in extra {
        if !m.contains(e) {
            m.push(e.clone());
        }
    }
    m
}

#[allow(clippy::too_many_arguments)]
fn cmd_sweep(
    path: &Path,
    axes: Vec<(String, String)>,
    jobs: Option<usize>,
    shard: Option<&str>,
    backend: Backend,
    out: Option<PathBuf>,
    transient: f64,
    maps: &[String],
    max_steps: Option<u64>,
) -> Result<(), Failure> {
    use crate::analysis::sweep::{self, Axis, Grid, Shard, Spec};
    if axes.is_empty() {
        return Err(Failure::Input(
            "nothing to sweep: give --a1, --a2, --mu or --set KEY=VALUES".into(),
        ));
    }
    let mut grid = Grid { axes: Vec::new() };
    for (key, v) in axes {
        if grid.axes.iter().any(|a| a.key == key) {
            return Err(Failure::Input(format!("key `{key}` swept twice")));
        }
        let values = sweep::parse_values(&v).map_err(|e| Failure::Input(format!("{key}: {e}")))?;
        grid.axes.push(Axis { key, values });
    }
    if grid.checked_len().is_none() {
        let sizes: Vec<String> = grid
            .axes
            .iter()
            .map(|a| a.values.len().to_string())
            .collect();
        return Err(Failure::Input(format!(
            "a grid of {} points is too large (at most {})",
            sizes.join(" x "),
            sweep::MAX_GRID_POINTS
        )));
    }
    let shard = match shard {
        Some(s) => Shard::parse(s).map_err(|e| Failure::Input(format!("--shard {e}")))?,
        None => Shard::ALL,
    };
    let src = std::fs::read_to_string(path)
        .map_err(|e| Failure::Input(format!("{}: cannot read: {e}", path.display())))?;
    Scene::parse(&src, path)?;
    let spec = Spec {
        scene_src: src,
        scene_path: path.to_path_buf(),
        grid,
        backend,
        transient,
        max_steps,
    };
    let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let n = shard.indices(spec.grid.len()).len();
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(n as u64),
        indicatif::ProgressDrawTarget::stderr(),
    );
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} points, {elapsed} elapsed, eta {eta}",
        )
        .expect("valid template"),
    );
    let t0 = std::time::Instant::now();
    let result = sweep::run(&spec, shard, jobs, &|| bar.inc(1))?;
    bar.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    let dir = out.unwrap_or_else(|| {
        Path::new("out").join(format!(
            "{}-sweep",
            path.file_stem().unwrap_or_default().to_string_lossy()
        ))
    });
    let dir = OutDir::create(&dir)?;
    write_sweep(&dir, &result)?;
    let failed = result
        .rows
        .iter()
        .filter(|r| !r.cells.last().is_some_and(|c| c.is_empty()))
        .count();
    let files = if shard == Shard::ALL {
        write_maps(&dir.path, &result, &map_metrics(&result, maps))?
    } else {
        Vec::new()
    };
    println!(
        "swept {} of {} grid points (shard {}/{}) on {jobs} thread(s) in {wall:.2} s; {failed} failed",
        result.rows.len(),
        spec.grid.len(),
        shard.k,
        shard.n
    );
    for f in files {
        println!("map: {}", f.display());
    }
    println!("wrote {}", dir.file("sweep.csv").display());
    dir.keep();
    Ok(())
}

fn cmd_merge(shards: &[PathBuf], out: &Path, maps: &[String]) -> Result<(), Failure> {
    use crate::analysis::sweep;
    let parts = shards
        .iter()
        .map(|d| sweep::read_dir(d))
        .collect::<Result<Vec<_>, _>>()
        .map_err(Failure::Input)?;
    let merged = sweep::merge(parts).map_err(Failure::Input)?;
    let dir = OutDir::create(out)?;
    write_sweep(&dir, &merged)?;
    let files = write_maps(&dir.path, &merged, &map_metrics(&merged, maps))?;
    println!(
        "merged {} shards: {} grid points",
        shards.len(),
        merged.rows.len()
    );
    for f in files {
        println!("map: {}", f.display());
    }
    println!("wrote {}", dir.file("sweep.csv").display());
    dir.keep();
    Ok(())
}
